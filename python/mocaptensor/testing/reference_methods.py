"""Plain NumPy reference of the recognizers beyond the paper: multilinear, projection, nearest.

The oracle that lib/multilinear.c, lib/nearest.c and the leave-one-subject-out over takes are
tested against (tests/python/test_methods.py); its conventions are those of
:mod:`mocaptensor.testing.reference`, whose helpers it uses.
"""

from __future__ import annotations

import operator

import numpy as np

from .reference import (
    _as_real_array,
    _check_database,
    _check_nonneg,
    _check_queries,
    _numerical_rank,
    _sign_fix,
    multi_mode_dot,
    recognition_scores,
    unfold,
)
from .reference_invariant import INVARIANT_METHODS, people_aware_classify

__all__ = [
    "METHODS",
    "action_basis",
    "leave_one_subject_out_samples",
    "multilinear_model",
    "multilinear_project",
    "multilinear_recognize",
    "multilinear_synthesize",
    "nearest_classify",
]

# ---------------------------------------------------------------------------
# beyond the paper: multilinear, nearest neighbour, PCA (lib/multilinear.c, lib/nearest.c, lib/loso.c)
# ---------------------------------------------------------------------------

#: Names accepted by the ``method`` argument of the recognizers.
METHODS = (
    "paper", "multilinear", "multilinear-projection", "nearest", "nearest-mean", "pca",
    *INVARIANT_METHODS,
)  # fmt: skip

_EPS = np.finfo(np.float64).eps


def multilinear_model(D, ranks=None, rank_tol=1e-10):
    """Truncated HOSVD ``D ~ Z x_1 U1 x_2 U2 x_3 U3`` as the multilinear recognizers use it.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database (finite, not all zero).
    ranks : sequence of 3 (int or None), optional
        Per-mode ranks; a None entry (or ``ranks=None``) keeps the singular values
        ``> rank_tol * sigma_1`` of that unfolding (``> max(I_n, J_n) * eps * sigma_1`` when
        ``rank_tol`` is 0), at least one.
    rank_tol : float, optional
        ``0 <= rank_tol < 1``.

    Returns
    -------
    core : ndarray, shape (r1, r2, r3)
    factors : list of ndarray
        ``[U1 (M, r1), U2 (N, r2), U3 (T, r3)]``, orthonormal columns, each column's entry of
        largest magnitude positive.
    """
    D = _check_database(D)
    ranks = [None, None, None] if ranks is None else list(ranks)
    if len(ranks) != 3:
        raise ValueError(f"ranks must have 3 entries (r1, r2, r3), got {len(ranks)}")
    factors = []
    for n in range(3):
        a = unfold(D, n)
        u, s, _ = np.linalg.svd(a, full_matrices=False)
        if ranks[n] is not None:
            r = operator.index(ranks[n])
            if not 1 <= r <= s.size:
                raise ValueError(
                    f"ranks[{n}]={r} must be between 1 and {s.size} (unfolding {a.shape})"
                )
        else:
            r = _numerical_rank(s, rank_tol if rank_tol > 0 else max(a.shape) * _EPS)
        factors.append(_sign_fix(u[:, :r]))
    return multi_mode_dot(D, factors, transpose=True), factors


def action_basis(core, factors, a: int) -> np.ndarray:
    """``B_a = Z x_2 U2[a, :] x_3 U3`` as a (T, r1) matrix: action a's motions over people.

    Database person ``i`` doing action ``a`` is ``B_a @ U1[i]``.
    """
    return np.einsum("bkc,k,tc->tb", core, factors[1][a], factors[2])


def multilinear_recognize(D, queries, ranks=None, rank_tol=1e-10, ridge=1e-6):
    """Per-action ridge least squares (Vasilescu 2002), the spec of ``mct_multilinear_recognize``.

    For each action ``a``: ``p_a = argmin ||d - B_a p||^2 + lam ||p||^2`` with
    ``lam = ridge * ||Z||_F^2 / (N r1)`` (the mean eigenvalue of ``B_a^T B_a`` over the
    actions), ``p_a = V diag(s / (s^2 + lam)) U^T d`` from the SVD ``B_a = U diag(s) V^T``
    with the singular values ``<= max(r3, r1) * eps * s_1`` dropped; the residual is
    ``||d - B_a p_a||^2`` (without the penalty). The least residual names the action
    (``np.argmin``: the first on ties) and the row of ``U1`` nearest to that action's ``p_a``
    the person.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
    queries : array_like, shape (Q, T) or (T,)
    ranks, rank_tol
        As in :func:`multilinear_model`.
    ridge : float, optional
        Relative ridge weight ``>= 0``.

    Returns
    -------
    residuals : ndarray, shape (Q, N)
    signatures : ndarray, shape (Q, N, r1)
    best : ndarray of int64, shape (Q, 2)
        (person, action). For a 1-d ``queries`` the leading Q axis is dropped.
    """
    core, factors = multilinear_model(D, ranks, rank_tol)
    q, single = _check_queries(queries, factors[2].shape[0])
    ridge = _check_nonneg(ridge, "ridge")
    r1, _, r3 = core.shape
    N = factors[1].shape[0]
    lam = ridge * float(np.sum(core**2)) / (N * r1)
    residuals = np.empty((q.shape[0], N))
    signatures = np.empty((q.shape[0], N, r1))
    for a in range(N):
        B = action_basis(core, factors, a)
        u, s, vt = np.linalg.svd(B, full_matrices=False)
        keep = s > max(r3, r1) * _EPS * s[0]
        f = np.divide(s, s**2 + lam, out=np.zeros_like(s), where=keep)
        P = vt.T @ (f[:, None] * (u.T @ q.T))  # (B^T B + lam I)^+ B^T d, from the SVD of B
        signatures[:, a, :] = P.T
        residuals[:, a] = np.sum((q.T - B @ P) ** 2, axis=0)
    best = np.empty((q.shape[0], 2), dtype=np.int64)
    best[:, 1] = np.argmin(residuals, axis=1)
    for k in range(q.shape[0]):
        p = signatures[k, best[k, 1]]
        best[k, 0] = int(np.argmin(np.sum((factors[0] - p) ** 2, axis=1)))
    if single:
        return residuals[0], signatures[0], best[0]
    return residuals, signatures, best


def _cosines(rows: np.ndarray, v: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(rows, axis=1)
    dots = np.abs(rows @ v)
    return np.divide(dots, norms, out=np.zeros_like(dots), where=norms > 0)


def multilinear_project(D, queries, ranks=None, rank_tol=1e-10):
    """Multilinear projection (Vasilescu and Terzopoulos 2007), the spec of
    ``mct_multilinear_project``.

    ``R = pinv(Z_(3)) U3^T d`` reshaped to ``(r1, r2)`` (``Z_(3) = unfold(Z, 2)``, singular
    values ``<= max(r3, r1 r2) * eps * s_1`` dropped); its leading singular triple
    ``R ~ s u v^T`` estimates person and action; the rows of ``U2`` and ``U1`` with the largest
    ``|cos|`` to ``v`` and ``u`` name them.

    Returns
    -------
    action_sim : ndarray, shape (Q, N)
        ``|<U2[j], v>| / |U2[j]|``.
    person_sim : ndarray, shape (Q, M)
        ``|<U1[i], u>| / |U1[i]|``.
    person : ndarray, shape (Q, r1)
        ``s u``, signed so that ``<U2[j*], v> >= 0``.
    action : ndarray, shape (Q, r2)
        ``v``, with the same sign; ``R ~ person action^T``.
    best : ndarray of int64, shape (Q, 2)
        (person, action), the argmax of the similarities (the first on ties).
    """
    core, factors = multilinear_model(D, ranks, rank_tol)
    U1, U2, U3 = factors
    q, single = _check_queries(queries, U3.shape[0])
    r1, r2, r3 = core.shape
    Z3 = unfold(core, 2)
    zp = np.linalg.pinv(Z3, rcond=max(r3, r1 * r2) * _EPS)
    Q = q.shape[0]
    out = (
        np.zeros((Q, U2.shape[0])),
        np.zeros((Q, U1.shape[0])),
        np.zeros((Q, r1)),
        np.zeros((Q, r2)),
        np.zeros((Q, 2), dtype=np.int64),
    )
    for k in range(Q):
        R = (zp @ (U3.T @ q[k])).reshape(r1, r2)
        if not np.any(R):
            u, s, v = np.zeros(r1), 0.0, np.zeros(r2)
        else:
            uu, ss, vt = np.linalg.svd(R, full_matrices=False)
            u, s, v = uu[:, 0], ss[0], vt[0]
        asim, psim = _cosines(U2, v), _cosines(U1, u)
        j, i = int(np.argmax(asim)), int(np.argmax(psim))
        sign = -1.0 if U2[j] @ v < 0 else 1.0
        out[0][k], out[1][k] = asim, psim
        out[2][k], out[3][k] = sign * s * u, sign * v
        out[4][k] = (i, j)
    return tuple(o[0] for o in out) if single else out


def multilinear_synthesize(D, signatures, actions, ranks=None, rank_tol=1e-10) -> np.ndarray:
    """``Z x_1 p x_2 U2[a] x_3 U3 = B_a p`` for signatures ``p`` (Q, r1) and actions (Q,)."""
    core, factors = multilinear_model(D, ranks, rank_tol)
    p = np.atleast_2d(np.asarray(signatures, dtype=np.float64))
    a = np.atleast_1d(np.asarray(actions))
    out = np.stack([action_basis(core, factors, int(aa)) @ pp for pp, aa in zip(p, a)])
    return out[0] if np.ndim(signatures) == 1 else out


def nearest_classify(X, labels, queries, method="nearest", pca_rank=0, pca_energy=0.99):
    """1-NN, nearest class mean or PCA 1-NN, the spec of ``mct_nearest_classify``.

    Parameters
    ----------
    X : array_like, shape (S, T)
        Training samples.
    labels : array_like of int, shape (S,)
        Classes ``0 .. C-1``, ``C = max + 1`` (every class needs a sample for the class mean).
    queries : array_like, shape (Q, T) or (T,)
    method : {"nearest", "nearest-mean", "pca"}
    pca_rank : int, optional
        Components kept (0: by ``pca_energy``); components with singular value
        ``<= max(S, T) eps s_1`` are never kept.
    pca_energy : float, optional
        The fewest leading components whose squared singular values reach this fraction of
        the centred samples' total.

    Returns
    -------
    distances : ndarray, shape (Q, P)
        Squared Euclidean distances to the prototypes: the samples, the class means, or the
        samples' PCA coefficients (components signed so that their largest-magnitude entry is
        positive; the distances do not depend on it).
    nearest : ndarray of int64, shape (Q,)
        The nearest prototype (the first on ties).
    label : ndarray of int64, shape (Q,)
        Its class.
    """
    X = _as_real_array(X, "X")
    if X.ndim != 2 or X.size == 0:
        raise ValueError(f"X must be a non-empty (S, T) array, got shape {X.shape}")
    labels = np.asarray(labels, dtype=np.int64)
    if labels.shape != (X.shape[0],) or np.any(labels < 0):
        raise ValueError(f"labels must be {X.shape[0]} indices >= 0, got shape {labels.shape}")
    q, single = _check_queries(queries, X.shape[1])
    if method == "nearest":
        protos, plab, cq = X, labels, q
    elif method == "nearest-mean":
        C = int(labels.max()) + 1
        counts = np.bincount(labels, minlength=C)
        if np.any(counts == 0):
            raise ValueError(f"labels: class {int(np.argmin(counts))} has no sample")
        protos = np.stack([X[labels == c].mean(axis=0) for c in range(C)])
        plab, cq = np.arange(C), q
    elif method == "pca":
        mean = X.mean(axis=0)
        _, s, vt = np.linalg.svd(X - mean, full_matrices=False)
        nr = max(1, int(np.count_nonzero(s > max(X.shape) * _EPS * s[0])))
        if pca_rank:
            if pca_rank > min(X.shape):
                raise ValueError(f"pca_rank {pca_rank} > min(S, T) = {min(X.shape)}")
            k = pca_rank
        else:
            cum = np.cumsum(s**2)
            k = int(np.argmax(cum >= pca_energy * cum[-1])) + 1
        k = min(k, nr)
        V = _sign_fix(vt[:k].T)
        protos, plab, cq = (X - mean) @ V, labels, (q - mean) @ V
    else:
        raise ValueError(f"method must be 'nearest', 'nearest-mean' or 'pca', got {method!r}")
    dist = np.sum((cq[:, None, :] - protos[None, :, :]) ** 2, axis=2)
    near = np.argmin(dist, axis=1).astype(np.int64)
    label = plab[near].astype(np.int64)
    return (dist[0], near[0], label[0]) if single else (dist, near, label)


def leave_one_subject_out_samples(
    X,
    subjects,
    labels,
    method="multilinear",
    ranks=None,
    rank_tol=1e-10,
    ridge=1e-6,
    pca_rank=0,
    pca_energy=0.99,
    criterion="relative",
    floor=1e-12,
):
    """Leave-one-subject-out over labelled takes, every take a query (the spec of
    ``mct_leave_one_subject_out_samples``).

    For each subject ``p`` with takes, the tensor methods (``"paper"``, ``"multilinear"``,
    ``"multilinear-projection"``) use the database ``D[i', j]`` = the mean of subject ``i``'s
    takes of action ``j`` over the other subjects ``i`` in increasing order; the sample methods
    use the other subjects' takes. Every take of ``p`` is a query.

    Parameters
    ----------
    X : array_like, shape (S, T)
    subjects, labels : array_like of int, shape (S,)
        Subject and action indices ``>= 0``.
    method : str
        One of :data:`METHODS`.

    Returns
    -------
    accuracy : float
    confusion : ndarray of int64, shape (N, N)
        Rows true action, columns predicted.
    predicted : ndarray of int64, shape (S, 2)
        (subject, action) predicted for every take; subject -1 for ``"nearest-mean"`` and the
        people-aware methods (:mod:`.reference_invariant`).
    """
    X = _as_real_array(X, "X")
    subjects = np.asarray(subjects, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    N = int(labels.max()) + 1
    present = np.unique(subjects)
    if present.size < 2:
        raise ValueError(f"leave-one-subject-out needs >= 2 subjects, got {present.tolist()}")
    confusion = np.zeros((N, N), dtype=np.int64)
    predicted = np.empty((X.shape[0], 2), dtype=np.int64)
    for p in present:
        test = np.flatnonzero(subjects == p)
        train = np.flatnonzero(subjects != p)
        if method in ("paper", "multilinear", "multilinear-projection"):
            rows = [s for s in present if s != p]
            D = np.empty((len(rows), N, X.shape[1]))
            for r, s in enumerate(rows):
                for j in range(N):
                    sel = (subjects == s) & (labels == j)
                    if not np.any(sel):
                        raise ValueError(f"subject {s} has no take of action {j}")
                    D[r, j] = X[sel].mean(axis=0)
            if method == "paper":
                E = recognition_scores(D, X[test], criterion, floor, rank_tol)
                flat = np.argmin(E.reshape(len(test), -1), axis=1)
                best = np.stack(np.divmod(flat, N), axis=1)
            elif method == "multilinear":
                best = multilinear_recognize(D, X[test], ranks, rank_tol, ridge)[2]
            else:
                best = multilinear_project(D, X[test], ranks, rank_tol)[4]
            best = np.stack([np.asarray(rows)[best[:, 0]], best[:, 1]], axis=1)
        elif method in INVARIANT_METHODS:
            lab = people_aware_classify(
                X[train], labels[train], subjects[train], X[test], method, N
            )
            best = np.stack([np.full(len(test), -1), lab], axis=1)
        else:
            _, near, lab = nearest_classify(
                X[train], labels[train], X[test], method, pca_rank, pca_energy
            )
            subj = np.full(len(test), -1) if method == "nearest-mean" else subjects[train][near]
            best = np.stack([subj, lab], axis=1)
        predicted[test] = best
        for t, j in zip(labels[test], best[:, 1]):
            confusion[t, j] += 1
    return float(np.trace(confusion)) / X.shape[0], confusion, predicted
