"""Leave-one-subject-out validation: the protocol of the paper, for every method.

:func:`leave_one_subject_out` is the one users call: for each subject, a
:class:`~mocaptensor.recognition.MotionRecognizer` fitted on the other subjects' takes (its
normalizer fitted on them alone) is queried with that subject's takes.
:func:`leave_one_subject_out_tensor` is the same protocol on a ready database tensor, run whole
in the C library (``mct_leave_one_subject_out``), for C-level benchmarks and the paper's setting.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._core import leave_one_subject_out as _c_leave_one_subject_out
from ..device import Context
from ..options import CRITERIA, PATHS, choose
from ..tensor import _real
from .estimator import MotionRecognizer, _label_array, _labelled_takes, _unique_sorted

__all__ = [
    "LOSOResult",
    "LOSOTensorResult",
    "Prediction",
    "leave_one_subject_out",
    "leave_one_subject_out_tensor",
]


class Prediction(NamedTuple):
    """One query of :func:`leave_one_subject_out`."""

    subject: Any
    true: Any
    predicted: Any
    nearest_subject: Any


@dataclass
class LOSOResult:
    """Result of :func:`leave_one_subject_out`.

    Attributes
    ----------
    accuracy : float
        Fraction of queries whose action was recognized.
    confusion : ndarray of int64, shape (N, N)
        Rows: true action, columns: predicted action, both ordered as ``classes``.
    classes : ndarray, shape (N,)
        Sorted unique actions.
    predictions : list of Prediction
        ``(subject, true label, predicted label, nearest subject)`` per query,
        subjects in sorted order, each subject's queries in input order
        (nearest subject None for ``method="nearest-mean"``).
    action_scores : ndarray, shape (len(predictions), N), or None
        Each query's :meth:`MotionRecognizer.action_scores` (smallest best), columns ordered
        as ``classes``: the margin of a recognition (the HTML report shows it). None when not
        recorded.
    """

    accuracy: float
    confusion: np.ndarray
    classes: np.ndarray
    predictions: list[Prediction] = field(default_factory=list)
    action_scores: np.ndarray | None = None


def leave_one_subject_out(
    motions: ArrayLike,
    subjects: Sequence[Hashable],
    labels: Sequence[Hashable],
    criterion: str = "relative",
    path: str = "fast",
    takes: str = "mean",
    every_take: bool = True,
    progress: bool = False,
    floor: float = 1e-12,
    rank_tol: float = 1e-10,
    method: str = "paper",
    ranks: Sequence[int | None] | None = None,
    ridge: float = 1e-6,
    pca_rank: int | None = None,
    pca_energy: float = 0.99,
    normalizer: Any = None,
) -> LOSOResult:
    """Leave-one-subject-out validation of action recognition.

    For each subject ``p``, a :class:`MotionRecognizer` fitted on the other
    subjects' takes is queried with subject ``p``'s motions; a query is correct
    when the recognized action is its label. (The C library's
    ``mct_leave_one_subject_out_samples`` runs the same protocol for
    ``every_take=True``, ``takes="mean"``.)

    Parameters
    ----------
    motions : array_like, shape (n_samples, T)
        Time-normalized feature vectors, one per take.
    subjects, labels : sequence of hashable, length n_samples
        Who performed each take, and which action.
    criterion, path, floor, rank_tol, takes, method, ranks, ridge, pca_rank, pca_energy, normalizer
        As in :class:`MotionRecognizer`; a normalizer is fitted on each fold's training
        subjects only (a scikit-learn scaler such as ``StandardScaler()`` works: it is
        deep-copied, ``fit(X)`` and ``transform(X)`` per fold).
    every_take : bool, optional
        Query with every take of ``p`` (default), or with one vector per
        (p, action) cell: the mean of its takes (``takes="mean"``) or its first
        take (``takes="first"``).
    progress : bool, optional
        Show a :mod:`tqdm` progress bar over the subjects.

    Returns
    -------
    LOSOResult
        ``.accuracy``, ``.confusion`` (N x N, rows true), ``.classes``,
        ``.predictions``.

    Raises
    ------
    ValueError
        With fewer than 2 subjects, mismatched lengths, or when a training set
        misses a (subject, action) cell.
    """
    params = {
        "criterion": criterion,
        "path": path,
        "floor": floor,
        "rank_tol": rank_tol,
        "takes": takes,
        "method": method,
        "ranks": ranks,
        "ridge": ridge,
        "pca_rank": pca_rank,
        "pca_energy": pca_energy,
        "normalizer": normalizer,
    }
    X, subjects, labels, subj, classes = _loso_inputs(motions, subjects, labels)
    ci = {c: k for k, c in enumerate(classes.tolist())}
    confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    predictions: list[Prediction] = []
    scores: list[np.ndarray] = []

    loop = subj
    if progress:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            raise ImportError(
                "progress=True needs tqdm, an optional dependency: pip install 'mocaptensor[progress]'"
            ) from None
        loop = tqdm(subj, desc="leave one subject out", unit="subject")
    for p in loop:
        train, queries, truth = _fold(X, subjects, labels, p, every_take, takes)
        model = MotionRecognizer(**params)
        model.fit(X[train], [labels[k] for k in train], subjects=[subjects[k] for k in train])
        raw, best = model._best(queries)
        _tally(p, truth, best, model.classes_.tolist(), model.subjects_.tolist(), ci, confusion,
               predictions)  # fmt: skip
        scores.append(_class_scores(model, raw, classes))
    return _loso_result(confusion, classes, predictions, np.vstack(scores))


def _class_scores(model: MotionRecognizer, raw: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """(Q, N) action scores of a fold's queries from its raw scores, columns as ``classes``."""
    own = model.classes_.tolist()
    return model._adapter.action_scores(raw, model)[:, [own.index(c) for c in classes.tolist()]]


def _loso_inputs(
    motions: ArrayLike, subjects: Sequence[Hashable], labels: Sequence[Hashable]
) -> tuple[np.ndarray, list, list, list, np.ndarray]:
    """Checked inputs of a leave-one-subject-out run: X, subjects, labels, the sorted subjects
    (the folds, >= 2) and the sorted classes."""
    X, subjects, labels = _labelled_takes(motions, subjects, labels)
    subj = _unique_sorted(subjects)
    if len(subj) < 2:
        raise ValueError(f"subjects: leave-one-subject-out needs >= 2 subjects, got {subj}")
    return X, subjects, labels, subj, _label_array(_unique_sorted(labels))


def _fold(
    X: np.ndarray, subjects: list, labels: list, p: Hashable, every_take: bool, takes: str
) -> tuple[np.ndarray, np.ndarray, list]:
    """Fold ``p``: the training rows of X, the queries (Q, T) and their true labels."""
    held = np.array([s == p for s in subjects], dtype=bool)
    train = np.flatnonzero(~held)
    test = np.flatnonzero(held)
    if every_take:
        return train, X[test], [labels[k] for k in test]
    cells = _unique_sorted([labels[k] for k in test])
    queries = np.empty((len(cells), X.shape[1]))
    for r, c in enumerate(cells):
        rows = [k for k in test if labels[k] == c]
        queries[r] = X[rows].mean(axis=0) if takes == "mean" else X[rows[0]]
    return train, queries, cells


def _tally(
    p: Hashable,
    truth: list,
    best: np.ndarray,
    model_classes: list,
    model_subjects: list,
    ci: dict,
    confusion: np.ndarray,
    predictions: list[Prediction],
) -> None:
    """Count fold ``p``'s recognitions ``best`` (Q, 2) into ``confusion`` and ``predictions``."""
    for t, (i, j) in zip(truth, best.tolist()):
        pred = model_classes[j]
        confusion[ci[t], ci[pred]] += 1
        predictions.append(Prediction(p, t, pred, model_subjects[i] if i >= 0 else None))


def _loso_result(
    confusion: np.ndarray,
    classes: np.ndarray,
    predictions: list[Prediction],
    action_scores: np.ndarray | None = None,
) -> LOSOResult:
    total = int(confusion.sum())
    accuracy = float(np.trace(confusion)) / total if total else 0.0
    return LOSOResult(accuracy, confusion, classes, predictions, action_scores)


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
    D: ArrayLike,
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
    :func:`mocaptensor.testing.reference.leave_one_subject_out`.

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
    acc, conf, pred = _c_leave_one_subject_out(
        _real(D, "D"),
        choose(CRITERIA, criterion, "criterion"),
        choose(PATHS, path, "path"),
        float(floor),
        float(rank_tol),
        context,
    )
    return LOSOTensorResult(float(acc), conf, pred)
