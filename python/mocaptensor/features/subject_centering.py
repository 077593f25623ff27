"""Subject centring: each performer's feature vectors minus that performer's own mean vector.

A take's features mix who performs (body, habits, the recording's set-up) and what is performed.
Under the additive model ``x = a(action) + b(subject) + noise`` the subject's offset ``b`` is
estimated by the mean of that subject's takes, and subtracting it leaves ``a - mean(a)``: what
separates the actions, the same for every performer. It is the per-speaker mean normalization of
speech and affect recognition, applied to motion.

It needs several takes of each subject, the unknown person's included, so it is *transductive*:
the queries of one person are centred together, with no label. Each subject's centring uses that
subject's takes only, so a leave-one-subject-out fold stays honest (the held-out subject's takes
change nothing of the training side, and its labels are never read). It assumes every subject's
takes cover the actions in about the same proportions (as a leave-one-subject-out corpus does);
a subject who performed only some of the actions is centred on those, which shifts its vectors
by the difference of the two action means.

Used by the ``"subject"`` normalization of :class:`~mocaptensor.recognition.selection.Grid`
(:data:`~mocaptensor.recognition.selection.GRID`'s ``.../centred`` settings): centre, then z-score
per channel on the training takes.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["center_by_subject"]


def center_by_subject(X: ArrayLike, subjects: Sequence[Hashable]) -> np.ndarray:
    """Each row of `X` minus the mean of the rows of the same subject.

    Parameters
    ----------
    X : array_like, shape (n_takes, D)
        Feature vectors, finite.
    subjects : sequence of hashable, length n_takes
        The performer of each row.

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
    A = np.array(X, dtype=np.float64)
    if A.ndim != 2:
        raise ValueError(f"X: expected a 2-D array (takes x features), got shape {A.shape}")
    who = list(subjects)
    if len(who) != A.shape[0]:
        raise ValueError(
            f"subjects: expected one entry per row of X ({A.shape[0]}), got {len(who)}"
        )
    groups: dict[Hashable, list[int]] = {}
    for k, s in enumerate(who):
        groups.setdefault(s, []).append(k)
    for s, rows in groups.items():
        if len(rows) < 2:
            raise ValueError(
                f"subjects: subject {s!r} has 1 take; centring on a subject's mean needs at least "
                "2 takes of that subject (of different actions)"
            )
        A[rows] -= A[rows].mean(axis=0)
    return A
