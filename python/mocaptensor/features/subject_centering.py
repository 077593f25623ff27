"""Subject centring: each performer's feature vectors minus that performer's own mean vector.

A take's features mix who performs (body, habits, the recording's set-up) and what is performed.
Under the additive model ``x = a(action) + b(subject) + noise`` the subject's offset ``b`` is
estimated by the mean of that subject's takes, and subtracting it leaves ``a - mean(a)``: what
separates the actions, the same for every performer. It is the per-speaker mean normalization of
speech and affect recognition, applied to motion.

It needs several takes of each subject, the unknown person's included, so it is *transductive*:
the queries of one person are centred together, with no label. A person to recognize is
centred on its own takes only (and the training side's action means); the training side's
offsets, fitted with its labels, depend on all the training subjects' takes, so a caller keeps a
held-out subject out of that fit (as the selection's folds do): then its takes change nothing of
the training side, and its labels are never read.

Two estimates of the offset:

- :func:`center_by_subject`, the subject's mean: exact when the subject's takes cover the
  actions in the same proportions as everyone's (the training people of a leave-one-subject-out
  corpus do). A subject who performed only some of the actions is shifted by the difference of
  the two action means; with the labels (the training side) it fits the additive model instead,
  which is exact either way.
- :func:`center_by_prediction`, for the people to recognize: start from the mean, recognize,
  then take the offset as the mean of ``x - c(recognized action)`` (``c`` the training action
  means of the centred training takes), and repeat until the answers stop changing (hard-
  assignment EM of the additive model, as speech recognizers adapt to a speaker from a first
  pass). With every action present and recognized it is the mean again; with a part of the
  actions it removes most of the shift (docs/results.md).

Used by the ``"subject"`` normalization of :class:`~mocaptensor.recognition.grid.Grid`
(:data:`~mocaptensor.recognition.grid.GRID`'s ``.../centred`` settings): centre, then z-score
per channel on the training takes.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["action_means", "center_by_prediction", "center_by_subject"]

#: Most rounds of :func:`center_by_prediction` (it stops earlier once the answers repeat).
MAX_ROUNDS = 10


def center_by_subject(
    X: ArrayLike, subjects: Sequence[Hashable], labels: Sequence[Hashable] | None = None
) -> np.ndarray:  # fmt: skip
    """Each row of `X` minus its subject's offset: the mean of that subject's rows, or, with
    `labels`, the offset of the additive model fitted by least squares.

    With `labels` (the training side, whose actions are known) the offsets are those of the
    least-squares fit of ``x = a(label) + b(subject)`` (solved directly: an S x S system for S
    subjects). When every subject's counts of the actions are proportional to everyone's (every
    subject performed every action equally often, say) this is the subject's mean, to the bit;
    when they are not, it is what the mean cannot be: the offset of the person, not of the
    actions that person happened to perform. Subjects that share no action with the others
    form groups of their own, each fitted alone (how a group's offset splits between its
    people and its actions cannot be told apart from its rows).

    Parameters
    ----------
    X : array_like, shape (n_takes, D)
        Feature vectors, finite.
    subjects : sequence of hashable, length n_takes
        The performer of each row.
    labels : sequence of hashable, length n_takes, optional
        The action of each row (None: centre on the subjects' means).

    Returns
    -------
    ndarray, shape (n_takes, D)
        The centred vectors (float64; `X` is not modified).

    Raises
    ------
    ValueError
        If `X` is not 2-D or not finite (naming the first such entry), `subjects` is a string,
        has an unhashable entry or another length than `X` (as `labels`), or a subject has a
        single take (its centred vector would be zero: nothing left to recognize).

    >>> center_by_subject([[1.0, 2.0], [3.0, 6.0], [5.0, 5.0], [7.0, 7.0]], ["a", "a", "b", "b"])
    array([[-1., -2.],
           [ 1.,  2.],
           [-1., -1.],
           [ 1.,  1.]])
    """
    A, groups = _groups(X, subjects)
    b = {s: A[rows].mean(axis=0) for s, rows in groups.items()}
    if labels is not None:
        b = _additive_offsets(A, groups, list(labels), b)
    for s, rows in groups.items():
        A[rows] -= b[s]
    return A


def _additive_offsets(A: np.ndarray, groups: dict, labels: list, b: dict) -> dict:
    """The subjects' offsets of the least-squares fit of ``x = a(label) + b(subject)``.

    `b` holds the subjects' means, returned as they are when every subject's counts of the
    actions are proportional to everyone's (then they are the least-squares offsets). Otherwise
    the normal equations, with ``a`` eliminated, are the S x S system ``L B = R`` (``L =
    diag(n_s) - C diag(1/n_a) C^T``, ``R = r_s - C diag(1/n_a) r_a``; ``C`` the subject x action
    counts, ``n`` and ``r`` the counts and sums of rows), solved by least squares. ``L`` is
    singular: a constant moved from the actions to the subjects fits as well. So each group of
    subjects linked by shared actions gets the constant that makes its offsets' take-weighted
    mean its rows' mean, as the subjects' means have; a group that shares no action with the
    others is fitted on its own.
    """
    if len(labels) != A.shape[0]:
        raise ValueError(f"labels: expected one entry per row of X ({A.shape[0]}), got "
                         f"{len(labels)}")  # fmt: skip
    order = list(groups)
    actions: dict[Hashable, list[int]] = {}
    for k, c in enumerate(labels):
        actions.setdefault(c, []).append(k)
    who = np.empty(A.shape[0], dtype=np.int64)
    for i, s in enumerate(order):
        who[groups[s]] = i
    what = np.empty(A.shape[0], dtype=np.int64)
    for j, rows in enumerate(actions.values()):
        what[rows] = j
    H_s = np.zeros((len(order), A.shape[0]))  # one-hot: subject x row, action x row
    H_s[who, np.arange(A.shape[0])] = 1.0
    H_a = np.zeros((len(actions), A.shape[0]))
    H_a[what, np.arange(A.shape[0])] = 1.0
    C = np.rint(H_s @ H_a.T).astype(np.int64)
    n_s, n_a, n = C.sum(axis=1), C.sum(axis=0), int(C.sum())
    if np.array_equal(C * n, np.outer(n_s, n_a)):  # proportional: the means are the fit
        return b
    scale = np.abs(A).max(axis=0)
    scale[scale == 0] = 1.0  # sums of scaled rows cannot overflow at any magnitude
    Z = A / scale
    r_s, r_a = H_s @ Z, H_a @ Z
    L = np.diag(n_s.astype(np.float64)) - (C / n_a) @ C.T
    B = np.linalg.lstsq(L, r_s - (C / n_a) @ r_a, rcond=None)[0]
    _, linked = connected_components(csr_matrix(C @ C.T), directed=False)
    for g in range(int(linked.max()) + 1):  # each group linked by shared actions: its constant
        group = np.flatnonzero(linked == g)
        w = n_s[group].astype(np.float64)
        B[group] += (r_s[group].sum(axis=0) - w @ B[group]) / w.sum()
    B *= scale
    return {s: B[i] for i, s in enumerate(order)}


def action_means(X: ArrayLike, labels: Sequence[Hashable], classes: Sequence[Hashable]
                 ) -> np.ndarray:  # fmt: skip
    """(len(classes), D) mean vector of the rows of each class, in the order of `classes`
    (the ``c`` of :func:`center_by_prediction`, from centred training vectors)."""
    A = np.asarray(X, dtype=np.float64)
    lab = list(labels)
    out = np.empty((len(classes), A.shape[1]))
    for k, c in enumerate(classes):
        rows = [i for i, v in enumerate(lab) if v == c]
        if not rows:
            raise ValueError(f"labels: class {c!r} has no row")
        out[k] = A[rows].mean(axis=0)
    return out


def center_by_prediction(
    X: ArrayLike, subjects: Sequence[Hashable], means: np.ndarray,
    recognize: Callable[[np.ndarray], np.ndarray], max_rounds: int = MAX_ROUNDS,
) -> np.ndarray:  # fmt: skip
    """Each subject's rows minus an offset refined by a recognizer's answers.

    For every subject: ``b`` = the mean of its rows and ``y = recognize(rows - b)``; then, up to
    `max_rounds` times, ``b`` = the mean of ``rows - means[y]`` and ``y = recognize(rows - b)``,
    until ``y`` repeats (a fixed point). Without one (the answers cycle, or `max_rounds` runs
    out) the visited ``b`` whose answers fit best (least ``sum |rows - b - means[y]|^2``) is
    kept. ``max_rounds=0`` is the mean.

    Parameters
    ----------
    X, subjects
        As in :func:`center_by_subject`.
    means : ndarray, shape (N, D)
        The action means of the centred training vectors (:func:`action_means`).
    recognize : callable
        Centred rows (n, D) -> (n,) indices into `means` of the recognized actions.
    max_rounds : int, optional
        Most refinements per subject [:data:`MAX_ROUNDS`].

    Returns
    -------
    ndarray, shape (n_takes, D)
        The centred vectors.
    """
    A, groups = _groups(X, subjects)
    M = np.asarray(means, dtype=np.float64)
    if M.ndim != 2 or M.shape[1] != A.shape[1]:
        raise ValueError(f"means: expected shape (N, {A.shape[1]}), got {M.shape}")
    if max_rounds < 0:
        raise ValueError(f"max_rounds: expected >= 0, got {max_rounds}")
    for rows in groups.values():
        x = A[rows]
        b = x.mean(axis=0)
        y = _answers(recognize(x - b), len(rows), M.shape[0])
        visited = [(b, y)]
        for _ in range(max_rounds):
            b = (x - M[y]).mean(axis=0)
            again = _answers(recognize(x - b), len(rows), M.shape[0])
            if np.array_equal(again, y):  # a fixed point: b fits the answers it gives
                visited = [(b, again)]
                break
            y = again
            visited.append((b, y))
        # no fixed point (a cycle, or max_rounds): the state whose answers fit x best
        b, _ = min(visited, key=lambda st: float(np.sum((x - st[0] - M[st[1]]) ** 2)))
        A[rows] = x - b
    return A


def _answers(y: Any, n: int, classes: int) -> np.ndarray:
    """The recognizer's answers as n class indices, checked."""
    out = np.asarray(y)
    if out.shape != (n,) or not np.issubdtype(out.dtype, np.integer) or (
            n and (out.min() < 0 or out.max() >= classes)):  # fmt: skip
        raise ValueError(
            f"recognize: expected {n} class indices in [0, {classes}), got an array of shape "
            f"{out.shape} and dtype {out.dtype}"
        )
    return out


def _groups(X: ArrayLike, subjects: Sequence[Hashable]) -> tuple[np.ndarray, dict]:
    """A float64 copy of `X` and each subject's row indices, checked."""
    A = np.array(X, dtype=np.float64)
    if A.ndim != 2:
        raise ValueError(f"X: expected a 2-D array (takes x features), got shape {A.shape}")
    if not np.isfinite(A).all():
        k, d = np.argwhere(~np.isfinite(A))[0]
        raise ValueError(f"X: row {k}, feature {d} is {A[k, d]}: centring needs finite values")
    if isinstance(subjects, (str, bytes)):
        raise ValueError(f"subjects: expected one entry per row of X, got the string {subjects!r}")
    who = list(subjects)
    if len(who) != A.shape[0]:
        raise ValueError(
            f"subjects: expected one entry per row of X ({A.shape[0]}), got {len(who)}"
        )
    groups: dict[Hashable, list[int]] = {}
    for k, s in enumerate(who):
        try:
            groups.setdefault(s, []).append(k)
        except TypeError:
            raise ValueError(f"subjects: entry {k} ({s!r}) is not hashable") from None
    for s, rows in groups.items():
        if len(rows) < 2:
            raise ValueError(
                f"subjects: subject {s!r} has 1 take; centring on a subject's mean needs at least "
                "2 takes of that subject (of different actions)"
            )
    return A, groups
