"""Tensor operations and the N-mode SVD (HOSVD) on the OpenCL device.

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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._core import fibre_gram as _c_fibre_gram
from ._core import fold as _c_fold
from ._core import hosvd as _c_hosvd
from ._core import mode_dot as _c_mode_dot
from ._core import multi_mode_dot as _c_multi_mode_dot
from ._core import unfold as _c_unfold
from ._core import unfolding_gram as _c_unfolding_gram
from .device import Context
from .options import FACTOR_METHODS, UNFOLD_ORDERS, choose

__all__ = [
    "HOSVDResult",
    "fibre_gram",
    "fold",
    "hosvd",
    "mode_dot",
    "multi_mode_dot",
    "unfold",
    "unfolding_gram",
]


def _real(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as an ndarray of reals (no copy when it already is one); complex is an error."""
    arr = np.asarray(x)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name}: expected real values, got dtype {arr.dtype} shape {arr.shape}")
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ValueError(f"{name}: expected numbers, got dtype {arr.dtype} shape {arr.shape}")
    return arr


def _index(value: Any, name: str) -> int:
    try:
        return operator.index(value)
    except TypeError:
        raise TypeError(f"{name}: expected an int, got {type(value).__name__}") from None


def _hosvd_rank(rank: Any, order: int) -> list[int] | None:
    """hosvd's ``rank`` (None, one int, or one int-or-None per mode) as C's per-mode ranks.

    The one parse of ``rank``: ``None`` entries become 0 (the numerical rank); the upper bound
    ``rank[n] <= min(I_n, J_n)`` is the C library's to check (``MCT_ERR_RANK``).
    """
    if rank is None:
        return None
    if np.ndim(rank) == 0:
        r = _index(rank, "rank")
        if r < 1:
            raise ValueError(f"rank: expected an int >= 1, got {r}")
        return [r] * order
    rank = list(rank)
    if len(rank) != order:
        raise ValueError(f"rank: expected {order} entries (one per mode of x), got {len(rank)}")
    out = []
    for k, r in enumerate(rank):
        if r is not None:
            r = _index(r, f"rank[{k}]")
            if r < 1:
                raise ValueError(f"rank[{k}]: expected an int >= 1 or None, got {r}")
        out.append(0 if r is None else r)
    return out


# ---------------------------------------------------------------------------
# unfoldings and mode products
# ---------------------------------------------------------------------------


def unfold(x: ArrayLike, mode: int, order: str = "numpy", *, context: Context | None = None) -> np.ndarray:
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
    code = choose(UNFOLD_ORDERS, order, "order")
    return _c_unfold(_real(x, "x"), _index(mode, "mode"), code, context)


def fold(
    mat: ArrayLike, mode: int, shape: Sequence[int], order: str = "numpy", *, context: Context | None = None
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
    code = choose(UNFOLD_ORDERS, order, "order")
    return _c_fold(_real(mat, "mat"), _index(mode, "mode"), shape, code, context)


def mode_dot(
    x: ArrayLike, matrix: ArrayLike, mode: int, transpose: bool = False, *, context: Context | None = None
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
    return _c_mode_dot(
        _real(x, "x"), _real(matrix, "matrix"), _index(mode, "mode"), bool(transpose), context
    )


def multi_mode_dot(
    x: ArrayLike,
    matrices: Sequence[ArrayLike],
    modes: Sequence[int] | None = None,
    transpose: bool = False,
    *,
    context: Context | None = None,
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
    return _c_multi_mode_dot(_real(x, "x"), mats, modes, bool(transpose), context)


def unfolding_gram(x: ArrayLike, mode: int, *, context: Context | None = None) -> np.ndarray:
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
    return _c_unfolding_gram(_real(x, "x"), _index(mode, "mode"), context)


def fibre_gram(x: ArrayLike, mode: int, *, context: Context | None = None) -> np.ndarray:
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
    return _c_fibre_gram(_real(x, "x"), _index(mode, "mode"), context)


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

    _singular_values: list | None

    def __new__(  # noqa: PYI034 - typing.Self is Python 3.11's
        cls,
        core: np.ndarray,
        factors: Sequence[np.ndarray],
        singular_values: Sequence[np.ndarray] | None = None,
    ) -> HOSVDResult:
        self = super().__new__(cls, (core, list(factors)))
        self._singular_values = None if singular_values is None else list(singular_values)
        return self

    def __reduce__(self) -> tuple[type, tuple[Any, ...]]:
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
    x: ArrayLike,
    rank: int | Sequence[int | None] | None = None,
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
        ``> tol * sigma_1`` (``0 <= tol < 1``). By default (None or 0) the numerical rank
        ``sigma > max(I_n, J_n) * eps * sigma_1`` (SVD route) or
        ``sqrt(I_n * eps) * sigma_1`` (Gram route, which cannot resolve less).
    method : {"auto", "gram", "svd"}, optional
        How each factor is computed: eigenvectors of a Gram matrix ("gram": the
        smaller side of ``X_(n)`` on a CPU device, ``X_(n) X_(n)^T`` on others),
        thin SVD of ``X_(n)`` ("svd"), or by cost ("auto"): on a CPU device the
        Gram of the smaller side refined to the SVD's accuracy, and the SVD for
        a mode whose Gram cannot be trusted (values too spread or too close to
        the rank threshold); on other devices "gram" for wide unfoldings
        (``J_n >= 4 I_n``) and "svd" otherwise. Every method is correct for
        tensors of any magnitude (1e-300 to 1e300): the tensor is scaled by a
        power of two before any Gram is formed.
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
        For a 0-d, empty, complex or non-finite ``x``, a rank out of range, a bad
        ``tol`` or ``method``, or a result past the range of float64 (singular
        values of an ``x`` near 1e308).
    """
    x = _real(x, "x")
    rank = _hosvd_rank(rank, x.ndim)
    tol = None if tol is None else float(tol)
    code = choose(FACTOR_METHODS, method, "method")
    core, factors, svals = _c_hosvd(x, rank, tol, code, context)
    return HOSVDResult(core, factors, svals)
