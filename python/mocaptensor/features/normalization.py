"""Per-channel z-score of feature vectors, fitted on training vectors only."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .spec import COMBINED, FeatureSpec, feature_rows

__all__ = ["FeatureNormalizer"]


class FeatureNormalizer:
    """Per-channel z-score of feature vectors, with statistics of the training vectors only.

    Every channel (column of :func:`feature_matrix`) gets one mean and one scale, computed over
    all frames of all training vectors: for trajectories the mean and standard deviation of its
    values; for ``summary`` vectors the same numbers recovered from the rows (the mean of the
    means, and the square root of the mean of ``std**2 + (mean - grand mean)**2``), so that
    ``transform(features(m, spec))`` equals the summary of the z-scored trajectory. With a
    temporal ``pyramid`` the statistics come from the whole-clip block, and every block's mean
    row is centred.
    :meth:`transform` subtracts the mean from trajectory and ``mean`` rows and divides every
    row by the scale. Channels constant over the training set (scale <= ``tol`` times the
    largest scale) are set to 0.
    With ``representation="quaternion+positions"`` the z-scored channels are then weighted by
    block (``weight_``): the positions block's active channels by ``sqrt(share A / A_p)``, the
    quaternions' by ``sqrt((1 - share) A / A_q)`` (``A_p``, ``A_q`` their active channels,
    ``A`` both, ``share`` the spec's ``position_share``), so that each block carries its share
    of the vector's energy whatever the skeleton's joint counts; every other representation has
    weight 1.

    Parameters
    ----------
    spec : FeatureSpec, optional
        The spec the vectors were made with (its ``n_frames`` and ``summary`` give the layout);
        default ``FeatureSpec()``.
    tol : float, optional
        Relative threshold of a constant channel [1e-8].

    Attributes
    ----------
    mean_ : ndarray, shape (D,)
    scale_ : ndarray, shape (D,)
        Standard deviation of each channel over the training frames.
    active_ : ndarray of bool, shape (D,)
        Channels that vary in the training set.
    weight_ : ndarray, shape (D,)
        Each channel's block weight, applied after the z-score (1 outside the combined
        representation).

    Examples
    --------
    >>> norm = FeatureNormalizer(spec).fit(X_train)          # doctest: +SKIP
    >>> Z_train, Z_test = norm.transform(X_train), norm.transform(X_test)  # doctest: +SKIP
    """

    def __init__(self, spec: FeatureSpec | None = None, tol: float = 1e-8):
        self.spec = spec
        self.tol = tol

    def _rows(self, X: ArrayLike, what: str) -> np.ndarray:
        spec = FeatureSpec() if self.spec is None else self.spec
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        rows = feature_rows(spec)
        if X.ndim != 2 or X.shape[1] == 0 or X.shape[1] % rows or X.shape[0] == 0:
            raise ValueError(
                f"{what}: expected shape (K, {rows} * D) for {rows} rows per vector, got "
                f"{np.shape(X)}"
            )
        if hasattr(self, "mean_") and X.shape[1] != rows * self.mean_.size:
            raise ValueError(
                f"{what}: expected {rows * self.mean_.size} values per vector, got {X.shape[1]}"
            )
        return X.reshape(X.shape[0], rows, -1)

    def fit(self, X: ArrayLike) -> FeatureNormalizer:
        """Learn the per-channel statistics.

        Parameters
        ----------
        X : array_like, shape (K, T)
            Training feature vectors of ``self.spec``.

        Returns
        -------
        FeatureNormalizer
            ``self``.
        """
        for name in ("mean_", "scale_", "active_", "weight_"):
            self.__dict__.pop(name, None)
        spec = FeatureSpec() if self.spec is None else self.spec
        R = self._rows(X, "X")
        if spec.summary is None:
            flat = R.reshape(-1, R.shape[2])
            mean, var = flat.mean(axis=0), flat.var(axis=0)
        else:
            mean = R[:, 0].mean(axis=0)
            var = np.mean(R[:, 1] ** 2 + (R[:, 0] - mean) ** 2, axis=0)
        scale = np.sqrt(var)
        self.mean_ = mean
        self.scale_ = scale
        self.active_ = scale > self.tol * max(float(scale.max()), 1e-300)
        self.weight_ = _block_weights(spec, self.active_)
        return self

    def transform(self, X: ArrayLike) -> np.ndarray:
        """Z-score feature vectors with the fitted statistics.

        Parameters
        ----------
        X : array_like, shape (K, T) or (T,)

        Returns
        -------
        ndarray, same shape as `X`
        """
        if not hasattr(self, "mean_"):
            raise ValueError("this FeatureNormalizer is not fitted yet; call fit() first")
        spec = FeatureSpec() if self.spec is None else self.spec
        shape = np.shape(X)
        R = self._rows(X, "X").copy()
        inv = np.where(self.active_, 1.0 / np.where(self.active_, self.scale_, 1.0), 0.0)
        inv = inv * self.__dict__.get("weight_", 1.0)  # (one set up by hand without it: 1)
        block = 2 if spec.summary == "stats" else 3  # rows per pyramid block: mean first
        centred = slice(None) if spec.summary is None else slice(0, None, block)
        R[:, centred] -= self.mean_
        R *= inv
        return R.reshape(shape)

    def __setstate__(self, state: dict) -> None:
        """Unpickling: a normalizer fitted before ``weight_`` existed gets weight 1."""
        self.__dict__.update(state)
        if "mean_" in state and "weight_" not in state:
            self.weight_ = np.ones(np.shape(state["mean_"]))

    def fit_transform(self, X: ArrayLike) -> np.ndarray:
        """``fit(X).transform(X)``."""
        return self.fit(X).transform(X)


def _block_weights(spec: FeatureSpec, active: np.ndarray) -> np.ndarray:
    """Per-channel block weights of the combined representation (7 channels per joint, the last
    3 its position: channels.py's layout), 1 elsewhere or where a block has no active channel."""
    weight = np.ones(active.size)
    if spec.representation != COMBINED:
        return weight
    if active.size % 7:
        raise ValueError(
            f"X: representation {COMBINED!r} has 7 channels per joint, got {active.size} channels"
        )
    pos = np.arange(active.size) % 7 >= 4
    a_p, a_q = int(np.sum(active & pos)), int(np.sum(active & ~pos))
    if a_p and a_q:
        share = float(spec.position_share)
        weight[pos] = np.sqrt(share * (a_p + a_q) / a_p)
        weight[~pos] = np.sqrt((1.0 - share) * (a_p + a_q) / a_q)
    return weight
