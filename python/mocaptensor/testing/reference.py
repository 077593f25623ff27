"""Plain NumPy reference of the Kalanov-Ohya-Ogata-Takada motion recognizer.

This module is the independent reference that the OpenCL C library is tested
against.  It depends on NumPy only and imports nothing else from the package,
so it can also be loaded as a standalone file (for example with
:func:`importlib.util.spec_from_file_location`).

Notation follows the paper: the motion database is a tensor ``D`` of shape
``(M, N, T)`` (``M`` people, ``N`` actions, ``T`` samples per motion, i.e.
joint angles times frames).  Its higher-order SVD ``D = Z x_1 U1 x_2 U2 x_3 U3``
is computed from the SVDs of the three unfoldings.  A query motion ``d`` of
length ``T`` is substituted into every cell ``(i, j)`` of the database in
turn, the core ``Z'`` of the modified database is recomputed, and the cell
whose core differs least from ``Z`` is the recognized (person, action).

Conventions (the C library implements exactly the same):

* Unfoldings used by the decompositions are in *numpy order*:
  ``np.moveaxis(x, mode, 0).reshape(x.shape[mode], -1)``.  The singular values
  and left singular vectors do not depend on the column order, so the cyclic
  order of the paper's Fig. 1 (De Lathauwer et al. 2000) gives the same HOSVD;
  it is available through ``order="cyclic"`` for completeness.
* Factors are thin (at most ``min(I_n, prod_{k != n} I_k)`` columns) and, in
  :func:`hosvd`, every column has its entry of largest magnitude positive (the
  first such entry on ties).
* In the recognizer, the factors of each modified database are truncated to
  the database's numerical ranks and each column's sign is aligned with the
  corresponding column of the database factor.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence

import numpy as np

__all__ = [
    "CRITERIA",
    "fold",
    "hosvd",
    "leave_one_subject_out",
    "mode_dot",
    "multi_mode_dot",
    "recognition_scores",
    "recognize",
    "unfold",
]

#: Names accepted by the ``criterion`` argument of the recognizer.
CRITERIA = ("relative", "frobenius")

_ORDERS = ("numpy", "cyclic")


# ---------------------------------------------------------------------------
# argument checking helpers
# ---------------------------------------------------------------------------


def _check_order(order: str) -> str:
    if order not in _ORDERS:
        raise ValueError(f"order must be one of {_ORDERS}, got {order!r}")
    return order


def _check_mode(mode, ndim: int, name: str = "mode") -> int:
    """Return ``mode`` as a non-negative int in ``range(ndim)``."""
    try:
        m = operator.index(mode)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(mode).__name__}") from None
    if not -ndim <= m < ndim:
        raise ValueError(f"{name}={mode} is out of range for a tensor of order {ndim}")
    return m % ndim


def _as_real_array(x, name: str) -> np.ndarray:
    """Convert to a float64 array, rejecting complex and non-finite input."""
    arr = np.asarray(x)
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got dtype {arr.dtype}")
    try:
        arr = arr.astype(np.float64, copy=False)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got dtype {arr.dtype}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values (shape {arr.shape})")
    return arr


def _permutation(ndim: int, mode: int, order: str) -> tuple[int, ...]:
    """Axis order whose C-order flattening gives the columns of the unfolding."""
    if order == "numpy":
        return (mode,) + tuple(k for k in range(ndim) if k != mode)
    return tuple(range(mode, ndim)) + tuple(range(mode))


# ---------------------------------------------------------------------------
# unfoldings and n-mode products
# ---------------------------------------------------------------------------


def unfold(x, mode: int, order: str = "numpy") -> np.ndarray:
    """Mode-``mode`` unfolding (matricization) of a tensor.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``N >= 1``.
    mode : int
        Mode whose fibres become the columns (``-N <= mode < N``).
    order : {"numpy", "cyclic"}, optional
        Column ordering.

        ``"numpy"`` (default, same as :func:`tensorly.unfold`):
        ``np.moveaxis(x, mode, 0).reshape(I_mode, -1)``; the remaining modes
        keep their natural order, the last one varying fastest.

        ``"cyclic"`` (De Lathauwer et al. 2000, Fig. 1 of the paper): the
        remaining modes are taken cyclically ``mode+1, ..., N-1, 0, ...,
        mode-1`` with the cyclic successor varying slowest and the
        predecessor fastest.  For order 3 and 0-based indices the column of
        ``x[i1, i2, i3]`` is ``i2*I3 + i3`` in ``A_(1)``, ``i3*I1 + i1`` in
        ``A_(2)`` and ``i1*I2 + i2`` in ``A_(3)``.

    Returns
    -------
    ndarray, shape (I_mode, prod_{k != mode} I_k)
        A new C-contiguous array.

    Raises
    ------
    ValueError
        If ``x`` is 0-dimensional, ``mode`` is out of range or ``order`` is
        unknown.
    """
    x = np.asarray(x)
    _check_order(order)
    if x.ndim == 0:
        raise ValueError("x must have at least one dimension, got a 0-d array")
    mode = _check_mode(mode, x.ndim)
    perm = _permutation(x.ndim, mode, order)
    return np.ascontiguousarray(x.transpose(perm).reshape(x.shape[mode], -1))


def fold(mat, mode: int, shape: Sequence[int], order: str = "numpy") -> np.ndarray:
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
        Column ordering used by the unfolding (see :func:`unfold`).

    Returns
    -------
    ndarray, shape ``shape``
        The tensor ``x`` with ``unfold(x, mode, order) == mat``.

    Raises
    ------
    ValueError
        If ``mat`` does not have the shape of such an unfolding.
    """
    mat = np.asarray(mat)
    _check_order(order)
    shape = tuple(operator.index(s) for s in shape)
    if len(shape) == 0:
        raise ValueError("shape must have at least one dimension, got ()")
    if any(s < 0 for s in shape):
        raise ValueError(f"shape must be non-negative, got {shape}")
    mode = _check_mode(mode, len(shape))
    rest = 1
    for k, s in enumerate(shape):
        if k != mode:
            rest *= s
    if mat.shape != (shape[mode], rest):
        raise ValueError(
            f"mat has shape {mat.shape}; the mode-{mode} unfolding of a tensor of shape "
            f"{shape} has shape {(shape[mode], rest)}"
        )
    perm = _permutation(len(shape), mode, order)
    tensor = mat.reshape(tuple(shape[k] for k in perm))
    return np.ascontiguousarray(tensor.transpose(np.argsort(perm)))


def mode_dot(x, u, mode: int, transpose: bool = False) -> np.ndarray:
    """n-mode product of a tensor with a matrix.

    ``y = x x_mode U``, i.e. ``y[..., r, ...] = sum_i U[r, i] * x[..., i, ...]``
    where ``r`` and ``i`` sit at position ``mode``.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``N >= 1``.
    u : array_like, shape (R, I_mode), or (I_mode, R) if ``transpose``
        Matrix to multiply with.
    mode : int
        Mode to contract (``-N <= mode < N``).
    transpose : bool, optional
        If true, compute ``x x_mode U^T`` instead (``u`` has shape
        ``(I_mode, R)``).

    Returns
    -------
    ndarray, shape (I_0, ..., R, ..., I_{N-1})
        ``R`` at position ``mode``.

    Raises
    ------
    ValueError
        If ``u`` is not 2-d or its shape does not match ``x.shape[mode]``.
    """
    x = np.asarray(x)
    u = np.asarray(u)
    if x.ndim == 0:
        raise ValueError("x must have at least one dimension, got a 0-d array")
    mode = _check_mode(mode, x.ndim)
    if u.ndim != 2:
        raise ValueError(f"u must be a 2-d matrix, got shape {u.shape}")
    axis = 0 if transpose else 1
    if u.shape[axis] != x.shape[mode]:
        raise ValueError(
            f"u has shape {u.shape} but u.shape[{axis}] must equal x.shape[{mode}] = "
            f"{x.shape[mode]} (x has shape {x.shape}, transpose={transpose})"
        )
    if transpose:
        u = u.T
    new_shape = list(x.shape)
    new_shape[mode] = u.shape[0]
    return fold(u @ unfold(x, mode), mode, new_shape)


def multi_mode_dot(x, matrices, modes=None, transpose: bool = False) -> np.ndarray:
    """Chain of n-mode products ``x x_{m_0} U_0 x_{m_1} U_1 ...``.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Tensor of order ``N >= 1``.
    matrices : sequence of array_like
        ``matrices[k]`` has shape ``(R_k, I_{modes[k]})`` (or the transpose if
        ``transpose``).
    modes : sequence of int, optional
        Distinct modes to contract, one per matrix.  Defaults to
        ``range(len(matrices))``.
    transpose : bool, optional
        If true, every matrix is transposed before the product.

    Returns
    -------
    ndarray
        ``x`` with ``I_{modes[k]}`` replaced by ``R_k``.

    Raises
    ------
    ValueError
        If the numbers of matrices and modes differ, a mode repeats, or a
        matrix shape does not fit (see :func:`mode_dot`).
    """
    y = np.asarray(x)
    matrices = list(matrices)
    modes = list(range(len(matrices))) if modes is None else list(modes)
    if len(modes) != len(matrices):
        raise ValueError(
            f"got {len(matrices)} matrices but {len(modes)} modes; give one mode per matrix"
        )
    if y.ndim == 0:
        raise ValueError("x must have at least one dimension, got a 0-d array")
    normalized = [_check_mode(m, y.ndim, "modes[k]") for m in modes]
    if len(set(normalized)) != len(normalized):
        raise ValueError(f"modes must be distinct, got {modes}")
    for u, m in zip(matrices, normalized):
        y = mode_dot(y, u, m, transpose=transpose)
    return y


# ---------------------------------------------------------------------------
# HOSVD
# ---------------------------------------------------------------------------


def _sign_fix(u: np.ndarray) -> np.ndarray:
    """Flip columns so that each one's entry of largest magnitude is positive."""
    if u.shape[1] == 0:
        return u
    idx = np.argmax(np.abs(u), axis=0)  # first index on ties
    signs = np.where(u[idx, np.arange(u.shape[1])] < 0, -1.0, 1.0)
    return u * signs


def _numerical_rank(s: np.ndarray, tol: float) -> int:
    """Number of singular values ``> tol * s[0]``; at least 1."""
    if s.size == 0:
        return 0
    return max(1, int(np.count_nonzero(s > tol * s[0])))


def hosvd(x, rank=None, tol=None):
    """Higher-order SVD (Tucker decomposition by N-mode SVD).

    ``x ~= core x_0 U_0 x_1 U_1 ... x_{N-1} U_{N-1}``, exact when no rank is
    dropped.

    Parameters
    ----------
    x : array_like, shape (I_0, ..., I_{N-1})
        Real tensor of order ``N >= 1``.
    rank : int or sequence of int, optional
        Number of columns kept in each factor (one int for all modes, or one
        per mode); each must satisfy ``1 <= rank[n] <= min(I_n, J_n)`` with
        ``J_n = prod_{k != n} I_k`` (factors are thin).  Mutually exclusive
        with ``tol``.
    tol : float, optional
        Keep, in every mode, the singular values ``> tol * sigma_1`` of that
        unfolding.  If neither ``rank`` nor ``tol`` is given the numerical rank
        ``sigma > max(I_n, J_n) * eps * sigma_1`` is used.  At least one column
        is always kept (an all-zero tensor gives rank 1 and a zero core).

    Returns
    -------
    core : ndarray, shape (r_0, ..., r_{N-1})
        ``x x_0 U_0^T ... x_{N-1} U_{N-1}^T``.
    factors : list of ndarray
        ``factors[n]`` has shape ``(I_n, r_n)`` with orthonormal columns: the
        leading left singular vectors of the numpy-order unfolding
        ``unfold(x, n)``, each column with its entry of largest magnitude
        positive (the first such entry on ties).
    singular_values : list of ndarray
        ``singular_values[n]`` has shape ``(min(I_n, J_n),)``: all singular
        values of ``unfold(x, n)`` in non-increasing order (not truncated).

    Raises
    ------
    ValueError
        For a 0-d, empty, complex or non-finite ``x``, both ``rank`` and
        ``tol`` given, a negative ``tol``, or a rank out of range.
    """
    x = _as_real_array(x, "x")
    if x.ndim == 0:
        raise ValueError("x must have at least one dimension, got a 0-d array")
    if x.size == 0:
        raise ValueError(f"x must not be empty, got shape {x.shape}")
    if rank is not None and tol is not None:
        raise ValueError("give at most one of rank and tol")
    if tol is not None and not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    ndim = x.ndim
    if rank is not None:
        ranks = [rank] * ndim if np.ndim(rank) == 0 else list(rank)
        if len(ranks) != ndim:
            raise ValueError(
                f"rank has {len(ranks)} entries but x has {ndim} modes (shape {x.shape})"
            )
        ranks = [operator.index(r) for r in ranks]
    factors, singular_values = [], []
    for n in range(ndim):
        a = unfold(x, n)
        u, s, _ = np.linalg.svd(a, full_matrices=False)
        if rank is not None:
            r = ranks[n]
            if not 1 <= r <= s.size:
                raise ValueError(
                    f"rank[{n}]={r} must be between 1 and min(I_n, J_n) = {s.size} "
                    f"(mode-{n} unfolding has shape {a.shape})"
                )
        else:
            t = tol if tol is not None else max(a.shape) * np.finfo(np.float64).eps
            r = _numerical_rank(s, t)
        factors.append(_sign_fix(u[:, :r]))
        singular_values.append(s)
    core = multi_mode_dot(x, factors, transpose=True)
    return core, factors, singular_values


# ---------------------------------------------------------------------------
# recognition
# ---------------------------------------------------------------------------


def _check_database(D) -> np.ndarray:
    D = _as_real_array(D, "D")
    if D.ndim != 3:
        raise ValueError(f"D must be a 3-d (M, N, T) tensor, got shape {D.shape}")
    if D.size == 0:
        raise ValueError(f"D must not be empty, got shape {D.shape}")
    if not np.any(D):
        raise ValueError(f"D is all zeros (shape {D.shape}); its core tensor would be zero")
    return D


def _check_queries(queries, T: int) -> tuple[np.ndarray, bool]:
    q = _as_real_array(queries, "queries")
    single = q.ndim == 1
    if q.ndim not in (1, 2) or q.shape[-1] != T or q.shape[0] == 0:
        raise ValueError(
            f"queries must have shape (T,) or (Q, T) with T = {T} (the last axis of D), "
            f"got shape {q.shape}"
        )
    return q.reshape(-1, T), single


def _check_criterion(criterion: str) -> str:
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    return criterion


def _check_nonneg(value, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def _database_model(D: np.ndarray, rank_tol: float):
    """Factors, ranks and core of the database (step (a) of the spec)."""
    factors, ranks = [], []
    for n in range(3):
        u, s, _ = np.linalg.svd(unfold(D, n), full_matrices=False)
        r = int(np.count_nonzero(s > rank_tol * s[0]))
        ranks.append(r)
        factors.append(_sign_fix(u[:, :r]))
    core = multi_mode_dot(D, factors, transpose=True)
    return factors, ranks, core


def _aligned_core(Dp: np.ndarray, factors, ranks) -> np.ndarray:
    """Core of ``Dp`` with factors truncated to ``ranks`` and signs aligned to ``factors``."""
    new = []
    for n in range(3):
        u = np.linalg.svd(unfold(Dp, n), full_matrices=False)[0][:, : ranks[n]]
        dots = np.einsum("ic,ic->c", factors[n], u)
        new.append(u * np.where(dots < 0, -1.0, 1.0))
    return multi_mode_dot(Dp, new, transpose=True)


def recognition_scores(D, queries, criterion="relative", floor=1e-12, rank_tol=1e-10):
    """Core-tensor differences ``E_ij`` of the paper's recognizer.

    For every cell ``(i, j)`` the motion ``D[i, j, :]`` is replaced by the
    query and the core of the modified database is compared with the
    database's core; small ``E_ij`` means the query looks like person ``i``
    performing action ``j``.

    Algorithm (the C library implements exactly this):

    (a) HOSVD of ``D`` from the SVDs of its three numpy-order unfoldings.  The
        rank ``r_n`` of mode ``n`` is the number of singular values
        ``> rank_tol * sigma_1`` of that unfolding (so ``r_3 <= min(T, M*N)``).
        The factors ``U_n`` (``I_n x r_n``) have the entry of largest magnitude
        of every column positive; ``Z = D x_1 U1^T x_2 U2^T x_3 U3^T`` has
        shape ``(r1, r2, r3)``.
    (b) For each cell: ``D' = D`` with ``D'[i, j, :] = d``; the leading
        ``r_n`` left singular vectors ``U'_n`` of the unfoldings of ``D'``;
        each column ``c`` of ``U'_n`` multiplied by
        ``sign(<U_n[:, c], U'_n[:, c]>)`` (kept when the product is 0);
        ``Z' = D' x_1 U1'^T x_2 U2'^T x_3 U3'^T``.
    (c) ``"relative"``: ``E_ij = sum |Z - Z'| / |Z|`` over the core entries with
        ``|Z| > floor * max|Z|`` (the others are skipped, so ``E`` is always
        finite); ``"frobenius"``: ``E_ij = ||Z - Z'||_F / ||Z||_F``.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database: ``M`` people, ``N`` actions, ``T`` samples per motion.
        Real, finite, not all zero.
    queries : array_like, shape (Q, T) or (T,)
        Motions to recognize.
    criterion : {"relative", "frobenius"}, optional
        Core difference measure (see (c)).
    floor : float, optional
        Relative threshold below which core entries are ignored by the
        ``"relative"`` criterion (``>= 0``).
    rank_tol : float, optional
        Relative threshold defining the numerical ranks (``0 <= rank_tol < 1``).

    Returns
    -------
    E : ndarray, shape (Q, M, N), or (M, N) for a 1-d ``queries``
        ``E[q, i, j]`` is the score of query ``q`` substituted at cell
        ``(i, j)``; it is exactly 0 when the query equals ``D[i, j, :]``.

    Raises
    ------
    ValueError
        If ``D`` is not a non-empty, finite, real, not-all-zero 3-d array, the
        last axis of ``queries`` is not ``T`` long, ``criterion`` is unknown, or
        ``floor`` / ``rank_tol`` is negative or not finite, or ``rank_tol >= 1``.
    """
    D = _check_database(D)
    M, N, T = D.shape
    q, single = _check_queries(queries, T)
    _check_criterion(criterion)
    floor = _check_nonneg(floor, "floor")
    rank_tol = _check_nonneg(rank_tol, "rank_tol")
    if rank_tol >= 1:
        raise ValueError(f"rank_tol must be < 1 (it is relative to sigma_1), got {rank_tol!r}")

    factors, ranks, Z = _database_model(D, rank_tol)
    absZ = np.abs(Z)
    if absZ.max() == 0:
        raise ValueError(f"the core tensor of D (shape {D.shape}) is zero at ranks {ranks}")
    mask = absZ > floor * absZ.max()
    z_masked = absZ[mask]
    z_norm = np.linalg.norm(Z)

    E = np.empty((q.shape[0], M, N))
    Dp = D.copy()
    for k in range(q.shape[0]):
        for i in range(M):
            for j in range(N):
                Dp[i, j, :] = q[k]
                Zp = _aligned_core(Dp, factors, ranks)
                Dp[i, j, :] = D[i, j, :]
                if criterion == "relative":
                    E[k, i, j] = np.sum(np.abs(Z - Zp)[mask] / z_masked)
                else:
                    E[k, i, j] = np.linalg.norm(Z - Zp) / z_norm
    return E[0] if single else E


def recognize(D, query, criterion="relative", floor=1e-12, rank_tol=1e-10):
    """Recognize one query motion: the cell of least core difference.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database (see :func:`recognition_scores`).
    query : array_like, shape (T,)
        Motion to recognize.
    criterion, floor, rank_tol
        As in :func:`recognition_scores`.

    Returns
    -------
    i_star : int
        Recognized person (0-based).
    j_star : int
        Recognized action (0-based).
    E : ndarray, shape (M, N)
        All scores; ``(i_star, j_star)`` is ``np.argmin`` over the flat index
        ``i*N + j`` (the smallest such index on ties).

    Raises
    ------
    ValueError
        As :func:`recognition_scores`, and if ``query`` is not 1-d.
    """
    qa = np.asarray(query)
    if qa.ndim != 1:
        raise ValueError(f"query must be a single motion of shape (T,), got shape {qa.shape}")
    E = recognition_scores(D, qa, criterion=criterion, floor=floor, rank_tol=rank_tol)
    i_star, j_star = divmod(int(np.argmin(E)), E.shape[1])
    return i_star, j_star, E


def leave_one_subject_out(D, criterion="relative", floor=1e-12, rank_tol=1e-10):
    """Leave-one-subject-out validation of action recognition.

    For each subject ``p`` the database is ``D`` without subject ``p`` and the
    queries are that subject's motions ``D[p, j, :]``, ``j = 0..N-1``; a query
    is correct when the recognized action equals ``j``.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database with ``M >= 2`` subjects.
    criterion, floor, rank_tol
        As in :func:`recognition_scores`.

    Returns
    -------
    accuracy : float
        Correct recognitions divided by ``M*N``.
    confusion : ndarray of int64, shape (N, N)
        ``confusion[j, k]`` counts queries of true action ``j`` recognized as
        action ``k``; every row sums to ``M``.
    predicted : ndarray of int64, shape (M, N, 2)
        ``predicted[p, j] = (i_star, j_star)`` for query ``D[p, j, :]``, with
        ``i_star`` numbered among all ``M`` subjects (never ``p``).

    Raises
    ------
    ValueError
        If ``M < 2``, or as :func:`recognition_scores` (also when a reduced
        database is all zero).
    """
    D = _as_real_array(D, "D")
    if D.ndim != 3:
        raise ValueError(f"D must be a 3-d (M, N, T) tensor, got shape {D.shape}")
    M, N, _ = D.shape
    if M < 2:
        raise ValueError(f"leave-one-subject-out needs M >= 2 subjects, D has shape {D.shape}")
    confusion = np.zeros((N, N), dtype=np.int64)
    predicted = np.empty((M, N, 2), dtype=np.int64)
    for p in range(M):
        reduced = np.delete(D, p, axis=0)
        E = recognition_scores(reduced, D[p], criterion=criterion, floor=floor, rank_tol=rank_tol)
        for j in range(N):
            i_star, j_star = divmod(int(np.argmin(E[j])), N)
            if i_star >= p:
                i_star += 1
            predicted[p, j] = (i_star, j_star)
            confusion[j, j_star] += 1
    accuracy = float(np.trace(confusion)) / (M * N)
    return accuracy, confusion, predicted
