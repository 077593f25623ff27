"""Subject centring: each performer's feature vectors minus that performer's own mean vector.

A take's features mix who performs (body, habits, the recording's set-up) and what is performed.
Under the additive model ``x = a(action) + b(subject) + noise`` the subject's offset ``b`` is
estimated by the mean of that subject's takes, and subtracting it leaves ``a - mean(a)``: what
separates the actions, the same for every performer. It is the per-speaker mean normalization of
speech and affect recognition, applied to motion.

It needs several takes of each subject, the unknown person's included, so it is *transductive*:
the queries of one person are centred together, with no label. Each subject's centring uses that
subject's takes only, so a leave-one-subject-out fold stays honest (the held-out subject's takes
change nothing of the training side, and its labels are never read).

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

Used by the ``"subject"`` normalization of :class:`~mocaptensor.recognition.selection.Grid`
(:data:`~mocaptensor.recognition.selection.GRID`'s ``.../centred`` settings): centre, then z-score
per channel on the training takes.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["action_means", "center_by_prediction", "center_by_subject"]

#: Most rounds of :func:`center_by_prediction` (it stops earlier once the answers repeat).
MAX_ROUNDS = 10
#: Most rounds of the additive fit of :func:`center_by_subject` with labels.
FIT_ROUNDS = 200


def center_by_subject(
    X: ArrayLike, subjects: Sequence[Hashable], labels: Sequence[Hashable] | None = None
) -> np.ndarray:  # fmt: skip
    """Each row of `X` minus its subject's offset: the mean of that subject's rows, or, with
    `labels`, the offset of the additive model fitted by least squares.

    With `labels` (the training side, whose actions are known) the offsets ``b`` and the action
    means ``a`` of ``x = a(label) + b(subject)`` are fitted by alternating means (``a`` from
    ``x - b``, ``b`` from ``x - a``, starting from the subjects' means) until ``b`` moves by
    less than 1e-12 of the data's scale, at most :data:`FIT_ROUNDS` rounds. When every subject
    performed every action equally often this is the subject's mean, unchanged to the bit (the
    first round moves nothing); when some did not, it is what the mean cannot be: the offset
    of the person, not of the actions that person happened to perform.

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
        If the lengths differ, `X` is not 2-D, or a subject has a single take (its centred vector
        would be zero: nothing left to recognize).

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
    """The subjects' offsets of ``x = a(label) + b(subject)`` by alternating means from `b`."""
    if len(labels) != A.shape[0]:
        raise ValueError(f"labels: expected one entry per row of X ({A.shape[0]}), got "
                         f"{len(labels)}")  # fmt: skip
    actions: dict[Hashable, list[int]] = {}
    for k, c in enumerate(labels):
        actions.setdefault(c, []).append(k)
    scale = float(np.abs(A).max()) if A.size else 0.0
    who = np.empty(A.shape[0], dtype=np.int64)
    order = list(groups)
    for i, s in enumerate(order):
        who[groups[s]] = i
    B = np.stack([b[s] for s in order])
    for _ in range(FIT_ROUNDS):
        R = A - B[who]
        a = {c: R[rows].mean(axis=0) for c, rows in actions.items()}
        Ra = A - np.stack([a[c] for c in labels])
        new = np.stack([Ra[groups[s]].mean(axis=0) for s in order])
        if np.abs(new - B).max() <= 1e-12 * scale:
            break  # converged: keep B as it is (the subjects' means when balanced)
        B = new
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

    For every subject: ``b`` = the mean of its rows; then, up to `max_rounds` times, ``y`` =
    ``recognize(rows - b)`` and ``b`` = the mean of ``rows - means[y]``, until ``y`` repeats.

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
    for rows in groups.values():
        x = A[rows]
        b = x.mean(axis=0)
        y = np.asarray(recognize(x - b))
        for _ in range(max_rounds):
            b = (x - M[y]).mean(axis=0)
            again = np.asarray(recognize(x - b))
            if np.array_equal(again, y):
                break
            y = again
        A[rows] = x - b
    return A


def _groups(X: ArrayLike, subjects: Sequence[Hashable]) -> tuple[np.ndarray, dict]:
    """A float64 copy of `X` and each subject's row indices, checked."""
    A = np.array(X, dtype=np.float64)
    if A.ndim != 2:
        raise ValueError(f"X: expected a 2-D array (takes x features), got shape {A.shape}")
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
