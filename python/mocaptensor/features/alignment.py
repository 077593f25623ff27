"""Phase alignment of feature matrices (step 5): circular shifts and dynamic time warping."""

from __future__ import annotations

import numpy as np

from .spec import FeatureSpec

__all__ = ["dtw_path", "dtw_warp"]


def _phase_shift(matrix: np.ndarray, spec: FeatureSpec, channels: list[str]) -> int:
    """Circular shift (in samples) that puts the first harmonic of `phase_channel` at phase 0."""
    if spec.phase_channel not in channels:
        raise ValueError(f"phase_channel {spec.phase_channel!r} is not a selected channel")
    x = matrix[:, channels.index(spec.phase_channel)]
    phi = np.angle(np.fft.fft(x - x.mean())[1])
    return int(np.round(-phi * matrix.shape[0] / (2.0 * np.pi))) % matrix.shape[0]


def _xcorr_shift(matrix: np.ndarray, reference: np.ndarray | None) -> int:
    """Circular shift s maximizing sum_t <matrix[t + s] - mean, reference[t] - mean>."""
    if reference is None:
        raise ValueError("phase='xcorr' needs a reference feature matrix")
    ref = np.asarray(reference, dtype=np.float64)
    if ref.size != matrix.size:
        raise ValueError(f"reference: expected {matrix.size} values, got {ref.size}")
    ref = ref.reshape(matrix.shape)
    a = np.fft.fft(matrix - matrix.mean(axis=0), axis=0)
    b = np.fft.fft(ref - ref.mean(axis=0), axis=0)
    corr = np.fft.ifft(a * np.conj(b), axis=0).real.sum(axis=1)
    # Rounding makes ties (e.g. a constant motion) resolve to the smallest shift.
    scale = max(float(np.abs(corr).max()), 1e-300)
    return int(np.argmax(np.round(corr / scale, 9)))



def _reference_matrix(reference: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    if reference is None:
        raise ValueError("phase='dtw' needs a reference feature matrix")
    ref = np.asarray(reference, dtype=np.float64)
    if ref.size % shape[1] or ref.size == 0:
        raise ValueError(f"reference: expected a multiple of {shape[1]} values, got {ref.size}")
    return ref.reshape(-1, shape[1])


# --------------------------------------------------------------------------------- DTW
def _band_width(n: int, m: int, band: float | None) -> int:
    if band is None:
        return max(n, m)
    return max(int(np.ceil(band * max(n, m))), abs(n - m))


def dtw_path(x: np.ndarray, y: np.ndarray, band: float | None = None) -> tuple[np.ndarray, float]:
    """Dynamic time warping of two feature matrices.

    The path minimizes the sum of squared Euclidean distances between matched rows, over
    monotone paths from (0, 0) to (n - 1, m - 1) with steps (1, 0), (0, 1) and (1, 1) that stay
    within the band ``|i - j| <= w``, ``w = ceil(band * max(n, m))`` (at least ``|n - m|``).

    Parameters
    ----------
    x : ndarray, shape (n, D)
    y : ndarray, shape (m, D)
    band : float or None
        Sakoe-Chiba band as a fraction of the longer length; None: unconstrained.

    Returns
    -------
    path : ndarray of int, shape (L, 2)
        Matched (row of x, row of y) pairs in order.
    cost : float
        Sum of the squared distances along the path.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1] or not len(x) or not len(y):
        raise ValueError(f"dtw_path: expected (n, D) and (m, D) matrices, got {x.shape}, {y.shape}")
    n, m = len(x), len(y)
    c = (x**2).sum(1)[:, None] + (y**2).sum(1)[None, :] - 2.0 * x @ y.T
    c = np.maximum(c, 0.0)
    w = _band_width(n, m, band)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        lo, hi = max(1, i - w), min(m, i + w)
        diag = np.minimum(acc[i - 1, lo - 1 : hi], acc[i - 1, lo : hi + 1])
        row = acc[i]
        for j in range(lo, hi + 1):  # the (0, 1) step makes the row sequential
            row[j] = c[i - 1, j - 1] + min(diag[j - lo], row[j - 1])
    i, j, path = n, m, []
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        step = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return np.array(path[::-1], dtype=np.intp), float(acc[n, m])


def dtw_warp(x: np.ndarray, reference: np.ndarray, band: float | None = None) -> np.ndarray:
    """Warp the rows of `x` onto the time axis of `reference` by :func:`dtw_path`.

    Row j of the result is the mean of the rows of `x` matched to row j of `reference`.

    Parameters
    ----------
    x : ndarray, shape (n, D)
    reference : ndarray, shape (m, D)
    band : float or None
        See :func:`dtw_path`.

    Returns
    -------
    ndarray, shape (m, D)
    """
    x = np.asarray(x, dtype=np.float64)
    path, _ = dtw_path(x, reference, band)
    out = np.zeros((len(reference), x.shape[1]))
    count = np.zeros(len(reference))
    np.add.at(out, path[:, 1], x[path[:, 0]])
    np.add.at(count, path[:, 1], 1.0)
    return out / count[:, None]

