"""Tensor operations, HOSVD and the recognizer scores on the OpenCL device.

Thin, documented wrappers over the compiled :mod:`mocaptensor._core`: every
function takes array_like input (converted to float64 C order; arrays that
already are float64 C-contiguous are passed without a copy), returns new
float64 arrays, and releases the GIL while the device works.

Errors: a bad argument raises :class:`ValueError` naming the argument and its
shape; a device or library failure raises :class:`mocaptensor.Error`.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from . import _core

__all__ = [
    "Context",
    "Error",
    "HOSVDResult",
    "LOSOTensorResult",
    "device_info",
    "fibre_gram",
    "fold",
    "hosvd",
    "leave_one_subject_out_tensor",
    "list_devices",
    "mode_dot",
    "multi_mode_dot",
    "recognition_scores",
    "unfold",
    "unfolding_gram",
]

Error = _core.Error
Context = _core.Context


def _real(x, name: str) -> np.ndarray:
    """``x`` as an ndarray of reals (no copy when it already is one); complex is an error."""
    arr = np.asarray(x)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name}: expected real values, got dtype {arr.dtype} shape {arr.shape}")
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"{name}: expected numbers, got dtype {arr.dtype} shape {arr.shape}")
    return arr


def _index(value, name: str) -> int:
    try:
        return operator.index(value)
    except TypeError:
        raise TypeError(f"{name}: expected an int, got {type(value).__name__}") from None


# ---------------------------------------------------------------------------
# devices
# ---------------------------------------------------------------------------


def device_info(context: Context | None = None) -> dict:
    """Describe the device that the computations run on.

    Parameters
    ----------
    context : Context, optional
        Defaults to the process-wide context (created on first use; the
        environment variable ``MCT_DEVICE`` = ``"platform:device"`` or
        ``"device"`` selects it by name substrings).

    Returns
    -------
    dict
        ``platform``, ``device``, ``version``, ``driver`` (str),
        ``compute_units``, ``global_mem_bytes`` (int), ``is_cpu`` (bool).

    Raises
    ------
    Error
        If no OpenCL device with fp64 can be opened.
    """
    ctx = _core.default_context() if context is None else context
    return ctx.info()


def list_devices() -> list:
    """Every OpenCL device of every platform, including those without fp64.

    Returns
    -------
    list of dict
        One :func:`device_info`-style dict per device.
    """
    return _core.list_devices()


# ---------------------------------------------------------------------------
# unfoldings and mode products
# ---------------------------------------------------------------------------


def unfold(x, mode: int, order: str = "numpy", *, context: Context | None = None) -> np.ndarray:
    """Mode-``mode`` unfolding (matricization) of a tensor.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``1 <= N <= 8``, no empty mode.
    mode : int
        Mode whose fibres become the columns (``-N <= mode < N``).
    order : {"numpy", "cyclic"}, optional
        Column ordering. ``"numpy"`` (default, same as :func:`tensorly.unfold`):
        ``np.moveaxis(x, mode, 0).reshape(I_mode, -1)``. ``"cyclic"`` (De
        Lathauwer et al. 2000, Fig. 1 of the paper): the remaining modes taken
        cyclically ``mode+1, ..., N-1, 0, ..., mode-1``, the cyclic successor
        slowest.
    context : Context, optional
        Device to use; defaults to the process-wide context.

    Returns
    -------
    ndarray, shape (I_mode, prod_{k != mode} I_k)
    """
    return _core.unfold(_real(x, "x"), _index(mode, "mode"), order, context)


def fold(
    mat, mode: int, shape: Sequence[int], order: str = "numpy", *, context: Context | None = None
) -> np.ndarray:
    """Inverse of :func:`unfold`.

    Parameters
    ----------
    mat : array_like, shape (shape[mode], prod_{k != mode} shape[k])
        An unfolding in the given ``order``.
    mode : int
        Mode that was unfolded.
    shape : sequence of int
        Shape ``(I_0, ..., I_{N-1})`` of the tensor to rebuild.
    order : {"numpy", "cyclic"}, optional
        Column ordering of the unfolding (see :func:`unfold`).
    context : Context, optional
        Device to use.

    Returns
    -------
    ndarray, shape ``shape``
        The tensor ``x`` with ``unfold(x, mode, order) == mat``.
    """
    shape = [_index(s, "shape") for s in shape]
    return _core.fold(_real(mat, "mat"), _index(mode, "mode"), shape, order, context)


def mode_dot(
    x, matrix, mode: int, transpose: bool = False, *, context: Context | None = None
) -> np.ndarray:
    """n-mode product ``x x_mode matrix`` (TensorLy's :func:`tensorly.tenalg.mode_dot`).

    ``y[..., j, ...] = sum_i matrix[j, i] * x[..., i, ...]`` with ``j`` and ``i``
    at position ``mode``.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``1 <= N <= 8``.
    matrix : array_like, shape (J, I_mode), or (I_mode, J) when ``transpose``
        Matrix to multiply with.
    mode : int
        Mode to contract (``-N <= mode < N``).
    transpose : bool, optional
        Compute ``x x_mode matrix^T`` instead.
    context : Context, optional
        Device to use.

    Returns
    -------
    ndarray, shape (I_0, ..., J, ..., I_{N-1})
        ``J`` at position ``mode``.
    """
    return _core.mode_dot(
        _real(x, "x"), _real(matrix, "matrix"), _index(mode, "mode"), bool(transpose), context
    )


def multi_mode_dot(
    x, matrices, modes=None, transpose: bool = False, *, context: Context | None = None
) -> np.ndarray:
    """Chain of n-mode products ``x x_{modes[0]} matrices[0] x_{modes[1]} matrices[1] ...``.

    The intermediates stay on the device.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``1 <= N <= 8``.
    matrices : sequence of array_like
        ``matrices[k]`` has shape ``(J_k, I_{modes[k]})``, or ``(I_{modes[k]}, J_k)``
        when ``transpose``.
    modes : sequence of int, optional
        Distinct modes, one per matrix; defaults to ``range(len(matrices))``.
    transpose : bool, optional
        Transpose every matrix.
    context : Context, optional
        Device to use.

    Returns
    -------
    ndarray
        ``x``'s shape with ``I_{modes[k]}`` replaced by ``J_k``.
    """
    mats = [_real(m, f"matrices[{k}]") for k, m in enumerate(matrices)]
    if modes is not None:
        modes = [_index(m, f"modes[{k}]") for k, m in enumerate(modes)]
    return _core.multi_mode_dot(_real(x, "x"), mats, modes, bool(transpose), context)


def unfolding_gram(x, mode: int, *, context: Context | None = None) -> np.ndarray:
    """Gram matrix of the mode-``mode`` unfolding, ``X_(n) X_(n)^T``.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``1 <= N <= 8``.
    mode : int
        Mode (``-N <= mode < N``).
    context : Context, optional
        Device to use.

    Returns
    -------
    ndarray, shape (I_mode, I_mode)
        Symmetric; independent of the unfolding's column order.
    """
    return _core.unfolding_gram(_real(x, "x"), _index(mode, "mode"), context)


def fibre_gram(x, mode: int, *, context: Context | None = None) -> np.ndarray:
    """Inner products of all mode-``mode`` fibres, ``X_(n)^T X_(n)`` (numpy unfolding order).

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``1 <= N <= 8``.
    mode : int
        Mode (``-N <= mode < N``).
    context : Context, optional
        Device to use.

    Returns
    -------
    ndarray, shape (F, F)
        ``F = prod_{k != mode} I_k``; entry ``(p, q)`` is ``<fibre_p, fibre_q>``
        with the fibres numbered in C order of the remaining indices.
    """
    return _core.fibre_gram(_real(x, "x"), _index(mode, "mode"), context)


# ---------------------------------------------------------------------------
# HOSVD
# ---------------------------------------------------------------------------


class HOSVDResult(tuple):
    """``(core, factors)`` of a HOSVD, with the singular values as an attribute.

    Unpacks into exactly two names, like TensorLy's Tucker tensors::

        core, factors = mocaptensor.hosvd(x)

    Attributes
    ----------
    core : ndarray, shape (r_0, ..., r_{N-1})
        ``x x_0 U_0^T ... x_{N-1} U_{N-1}^T``.
    factors : list of ndarray
        ``factors[n]`` has shape ``(I_n, r_n)``, orthonormal columns.
    singular_values : list of ndarray
        ``singular_values[n]`` has shape ``(min(I_n, J_n),)``, all singular
        values of the mode-``n`` unfolding, non-increasing (not truncated).
    rank : tuple of int
        ``core.shape``.
    """

    def __new__(cls, core, factors, singular_values=None):
        self = super().__new__(cls, (core, list(factors)))
        self._singular_values = None if singular_values is None else list(singular_values)
        return self

    def __reduce__(self):
        return (type(self), (self[0], self[1], self._singular_values))

    @property
    def core(self) -> np.ndarray:
        return self[0]

    @property
    def factors(self) -> list:
        return self[1]

    @property
    def singular_values(self) -> list | None:
        return self._singular_values

    @property
    def rank(self) -> tuple:
        return tuple(self[0].shape)

    def to_tensor(self, *, context: Context | None = None) -> np.ndarray:
        """Reconstruction ``core x_0 U_0 ... x_{N-1} U_{N-1}``.

        Returns
        -------
        ndarray, shape (I_0, ..., I_{N-1})
            Equal to the decomposed tensor up to rounding when no rank was dropped.
        """
        return multi_mode_dot(self[0], self[1], context=context)

    def __repr__(self) -> str:
        shape = tuple(f.shape[0] for f in self[1])
        return f"HOSVDResult(shape={shape}, rank={self.rank})"


def hosvd(
    x,
    rank=None,
    tol: float | None = None,
    method: str = "auto",
    *,
    context: Context | None = None,
) -> HOSVDResult:
    """Higher-order SVD (N-mode SVD, De Lathauwer et al. 2000).

    ``x ~= core x_0 U_0 x_1 U_1 ... x_{N-1} U_{N-1}``, exact when no rank is dropped.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Real tensor of order ``1 <= N <= 8``, no empty mode.
    rank : int or sequence of (int or None), optional
        Columns kept in each factor (one int for every mode, or one entry per
        mode; ``None`` entries use the numerical rank). Each must satisfy
        ``1 <= rank[n] <= min(I_n, J_n)``, ``J_n = prod_{k != n} I_k``.
    tol : float, optional
        For the modes without an explicit rank: keep the singular values
        ``> tol * sigma_1`` (``0 < tol < 1``). By default the numerical rank
        ``sigma > max(I_n, J_n) * eps * sigma_1`` (SVD route) or
        ``sqrt(I_n * eps) * sigma_1`` (Gram route, which cannot resolve less).
    method : {"auto", "gram", "svd"}, optional
        How each factor is computed: eigenvectors of ``X_(n) X_(n)^T`` ("gram"),
        thin SVD of ``X_(n)`` ("svd"), or "gram" for wide unfoldings
        (``J_n >= 4 I_n``) and "svd" otherwise ("auto").
    context : Context, optional
        Device to use.

    Returns
    -------
    HOSVDResult
        Unpacks as ``core, factors``: ``core`` of shape ``(r_0, ..., r_{N-1})``,
        ``factors[n]`` of shape ``(I_n, r_n)`` with orthonormal columns, the
        entry of largest magnitude of each column positive. Also
        ``.singular_values`` (``singular_values[n]``: all ``min(I_n, J_n)``
        singular values of ``X_(n)``) and ``.to_tensor()``.

    Raises
    ------
    ValueError
        For a 0-d, empty or complex ``x``, a rank out of range, a bad ``tol``
        or ``method``.
    """
    if rank is not None and np.ndim(rank) == 0:
        rank = _index(rank, "rank")
    elif rank is not None:
        rank = [None if r is None else _index(r, f"rank[{k}]") for k, r in enumerate(rank)]
    tol = None if tol is None else float(tol)
    core, factors, svals = _core.hosvd(_real(x, "x"), rank, tol, method, context)
    return HOSVDResult(core, factors, svals)


# ---------------------------------------------------------------------------
# recognizer (tensor level)
# ---------------------------------------------------------------------------


def recognition_scores(
    D,
    queries,
    criterion: str = "relative",
    path: str = "fast",
    floor: float = 1e-12,
    rank_tol: float = 1e-10,
    *,
    context: Context | None = None,
) -> np.ndarray:
    """Core-tensor differences ``E_ij`` of the paper's recognizer.

    Each query is substituted into every cell ``(i, j)`` of the database, the
    core of the modified database is recomputed (factors truncated to the
    database's numerical ranks, column signs aligned with the database's
    factors) and compared with the database's core. The spec is
    :func:`mocaptensor.reference.recognition_scores`.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database: ``M`` people, ``N`` actions, ``T`` samples per motion;
        finite, not all zero.
    queries : array_like, shape (Q, T) or (T,)
        Motions to recognize.
    criterion : {"relative", "frobenius"}, optional
        ``"relative"``: ``sum |Z - Z'| / |Z|`` over the core entries with
        ``|Z| > floor * max|Z|``; ``"frobenius"``: ``||Z - Z'||_F / ||Z||_F``.
    path : {"fast", "svd", "literal"}, optional
        ``"fast"``: exact compression to the span of the database and the
        query, then every candidate's factors by secular-equation SVD updates
        (O((MN)^2) each) and its core by a few small matrix products;
        ``"svd"``: the same compression with three LAPACK SVDs per candidate
        (slower, the fast path's accuracy reference); ``"literal"``: a full
        HOSVD of every substituted tensor (slowest, the paper's algorithm as
        written). All three agree to about 1e-12 on well-conditioned data.
    floor : float, optional
        Relative threshold of the ``"relative"`` criterion (``>= 0``).
    rank_tol : float, optional
        Singular values below ``rank_tol * sigma_1`` are dropped from the
        database's ranks (``0 <= rank_tol < 1``).
    context : Context, optional
        Device to use.

    Returns
    -------
    E : ndarray, shape (Q, M, N), or (M, N) for a 1-d ``queries``
        ``E[q, i, j]``: small means query ``q`` looks like person ``i``
        performing action ``j``; 0 when the query equals ``D[i, j]``.
    """
    rec = _core.Recognizer(_real(D, "D"), criterion, path, float(floor), float(rank_tol), context)
    scores, _ = rec.recognize(_real(queries, "queries"))
    return scores


class LOSOTensorResult(NamedTuple):
    """Result of :func:`leave_one_subject_out_tensor`; unpacks into three names.

    Attributes
    ----------
    accuracy : float
        Correct action recognitions divided by ``M * N``.
    confusion : ndarray of int64, shape (N, N)
        ``confusion[j, k]`` counts queries of true action ``j`` recognized as ``k``.
    predicted : ndarray of int64, shape (M, N, 2)
        ``predicted[p, j] = (i_star, j_star)`` for query ``D[p, j]``, ``i_star``
        numbered among all ``M`` subjects (never ``p``).
    """

    accuracy: float
    confusion: np.ndarray
    predicted: np.ndarray


def leave_one_subject_out_tensor(
    D,
    criterion: str = "relative",
    path: str = "fast",
    floor: float = 1e-12,
    rank_tol: float = 1e-10,
    *,
    context: Context | None = None,
) -> LOSOTensorResult:
    """Leave-one-subject-out validation on a database tensor, in the C library.

    For each subject ``p`` a recognizer built from the other ``M - 1``
    subjects is queried with ``D[p, j]``, ``j = 0..N-1``; a query is correct
    when the recognized action is ``j``. The spec is
    :func:`mocaptensor.reference.leave_one_subject_out`.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database with ``M >= 2`` subjects.
    criterion, path, floor, rank_tol, context
        As in :func:`recognition_scores`.

    Returns
    -------
    LOSOTensorResult
        ``(accuracy, confusion (N, N), predicted (M, N, 2))``.
    """
    acc, conf, pred = _core.leave_one_subject_out(
        _real(D, "D"), criterion, path, float(floor), float(rank_tol), context
    )
    return LOSOTensorResult(float(acc), conf, pred)
