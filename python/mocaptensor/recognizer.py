"""The paper's recognizer as a scikit-learn style estimator, and its validation.

:class:`MotionRecognizer` builds the person x action x motion database tensor
``D`` (``M x N x T``) from labelled feature vectors (see
:func:`mocaptensor.features.features` for turning a motion into one) and
recognizes new motions by core substitution (:func:`mocaptensor.recognition_scores`).
:func:`leave_one_subject_out` validates it the way the paper does.

The estimator follows scikit-learn's conventions without depending on it:
``__init__`` only stores the parameters, :meth:`MotionRecognizer.fit` returns
``self``, learned state ends in ``_``, and fitted models pickle (the compiled
recognizer is rebuilt on first use after unpickling).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import _core

__all__ = [
    "LOSOResult",
    "MotionRecognizer",
    "Prediction",
    "Recognition",
    "leave_one_subject_out",
]

_TAKES = ("mean", "first")
_CRITERIA = ("relative", "frobenius")
_PATHS = ("fast", "svd", "literal")


class Recognition(NamedTuple):
    """Result of :meth:`MotionRecognizer.recognize`.

    Attributes
    ----------
    action : hashable
        The recognized action (an entry of ``classes_``).
    subject : hashable
        The subject whose cell matched best (an entry of ``subjects_``).
    scores : ndarray, shape (M, N)
        ``scores[i, j]``: core difference when the motion replaces subject
        ``subjects_[i]``'s take of action ``classes_[j]``; smallest is best.
    """

    action: Any
    subject: Any
    scores: np.ndarray


def _unique_sorted(values: Sequence[Hashable]) -> list:
    """Sorted unique values; first-appearance order when they do not sort."""
    uniq = list(dict.fromkeys(values))
    try:
        return sorted(uniq)
    except TypeError:
        return uniq


def _label_array(values: Sequence[Any]) -> np.ndarray:
    """A 1-d array of the labels (object dtype when NumPy would not make it 1-d)."""
    values = list(values)
    arr = np.asarray(values) if values else np.empty(0, dtype=object)
    if arr.ndim != 1 or arr.shape[0] != len(values):
        arr = np.empty(len(values), dtype=object)
        arr[:] = values
    return arr


def _as_motions(motions, name: str) -> np.ndarray:
    """Feature vectors as a float64 (n_samples, T) array."""
    if isinstance(motions, (list, tuple)) and motions and all(np.ndim(m) == 1 for m in motions):
        lengths = {len(m) for m in motions}
        if len(lengths) != 1:
            raise ValueError(
                f"{name}: every feature vector must have the same length, got lengths "
                f"{sorted(lengths)}"
            )
    arr = np.asarray(motions)
    if np.iscomplexobj(arr) or not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name}: expected shape (n_samples, T), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values (shape {arr.shape})")
    return arr


class MotionRecognizer:
    """Core-substitution motion recognizer of Kalanov, Ohya, Ogata and Takada.

    Parameters
    ----------
    criterion : {"relative", "frobenius"}, optional
        Core difference measure (see :func:`mocaptensor.recognition_scores`).
    path : {"fast", "svd", "literal"}, optional
        ``"fast"``: exact compressed recomputation by SVD updates (the default);
        ``"svd"``: the same with three LAPACK SVDs per candidate (its accuracy
        reference); ``"literal"``: a full HOSVD per candidate (slow, a reference).
    floor : float, optional
        Relative floor of the ``"relative"`` criterion.
    rank_tol : float, optional
        Relative tolerance of the database's numerical ranks.
    takes : {"mean", "first"}, optional
        What a database cell holds when a (subject, action) pair has several
        takes: their mean (they are time-normalized feature vectors of one
        length) or the first one given (the others are ignored).

    Attributes
    ----------
    subjects_ : ndarray, shape (M,)
        Sorted unique subjects; mode 1 of the database.
    classes_ : ndarray, shape (N,)
        Sorted unique action labels; mode 2 of the database.
    database_ : ndarray, shape (M, N, T)
        The database tensor ``D``.
    n_takes_ : ndarray of int64, shape (M, N)
        How many training takes each cell had.
    ranks_ : tuple of int
        Shape ``(r1, r2, r3)`` of the database's core.

    Examples
    --------
    >>> rec = MotionRecognizer().fit(X, subjects, labels)    # doctest: +SKIP
    >>> rec.predict(X_new)                                   # doctest: +SKIP
    """

    def __init__(
        self,
        criterion: str = "relative",
        path: str = "fast",
        floor: float = 1e-12,
        rank_tol: float = 1e-10,
        takes: str = "mean",
    ):
        self.criterion = criterion
        self.path = path
        self.floor = floor
        self.rank_tol = rank_tol
        self.takes = takes

    # -- scikit-learn protocol -------------------------------------------------

    def get_params(self, deep: bool = True) -> dict:
        """Parameters of the estimator, as given to ``__init__``."""
        return {k: getattr(self, k) for k in ("criterion", "path", "floor", "rank_tol", "takes")}

    def set_params(self, **params) -> MotionRecognizer:
        """Set parameters; a fitted model must be fitted again afterwards."""
        valid = self.get_params()
        for k, v in params.items():
            if k not in valid:
                raise ValueError(f"{k}: not a parameter of MotionRecognizer ({sorted(valid)})")
            setattr(self, k, v)
        self.__dict__.pop("_recognizer", None)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"MotionRecognizer({args})"

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_recognizer", None)  # a handle on the OpenCL device; rebuilt lazily
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    # -- fitting -----------------------------------------------------------------

    def _check_params(self) -> None:
        if self.criterion not in _CRITERIA:
            raise ValueError(f"criterion: expected one of {_CRITERIA}, got {self.criterion!r}")
        if self.path not in _PATHS:
            raise ValueError(f"path: expected one of {_PATHS}, got {self.path!r}")
        if self.takes not in _TAKES:
            raise ValueError(f"takes: expected one of {_TAKES}, got {self.takes!r}")

    def fit(self, motions, subjects: Sequence[Hashable], labels: Sequence[Hashable]):
        """Build the database tensor from labelled feature vectors.

        Parameters
        ----------
        motions : array_like, shape (n_samples, T)
            One time-normalized feature vector per take.
        subjects : sequence of hashable, length n_samples
            Who performed each take.
        labels : sequence of hashable, length n_samples
            The action of each take.

        Returns
        -------
        MotionRecognizer
            ``self``.

        Raises
        ------
        ValueError
            If the lengths differ, a feature vector is not finite, or some
            (subject, action) cell has no take (the message names it).
        """
        self._check_params()
        X = _as_motions(motions, "motions")
        subjects = list(subjects)
        labels = list(labels)
        if len(subjects) != X.shape[0] or len(labels) != X.shape[0]:
            raise ValueError(
                f"motions has {X.shape[0]} rows (shape {X.shape}) but subjects has "
                f"{len(subjects)} entries and labels {len(labels)}"
            )
        subj = _unique_sorted(subjects)
        cls = _unique_sorted(labels)
        si = {s: k for k, s in enumerate(subj)}
        ci = {c: k for k, c in enumerate(cls)}
        M, N, T = len(subj), len(cls), X.shape[1]
        D = np.zeros((M, N, T))
        counts = np.zeros((M, N), dtype=np.int64)
        for row, s, c in zip(X, subjects, labels):
            i, j = si[s], ci[c]
            if self.takes == "mean" or counts[i, j] == 0:
                D[i, j] += row
            counts[i, j] += 1
        missing = [(subj[i], cls[j]) for i, j in zip(*np.nonzero(counts == 0))]
        if missing:
            more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
            raise ValueError(
                f"motions: no take of subject {missing[0][0]!r} performing {missing[0][1]!r}"
                f"{more}; the database needs every (subject, action) cell"
            )
        if self.takes == "mean":
            D /= counts[:, :, None]
        self.__dict__.pop("_recognizer", None)
        self.subjects_ = _label_array(subj)
        self.classes_ = _label_array(cls)
        self.database_ = D
        self.n_takes_ = counts
        self.ranks_ = tuple(self._get_recognizer().ranks)
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "database_"):
            raise ValueError("this MotionRecognizer is not fitted yet; call fit() first")

    def _get_recognizer(self):
        rec = self.__dict__.get("_recognizer")
        if rec is None:
            rec = _core.Recognizer(
                self.database_, self.criterion, self.path, float(self.floor), float(self.rank_tol)
            )
            self._recognizer = rec
        return rec

    # -- prediction -------------------------------------------------------------

    def _queries(self, X) -> np.ndarray:
        q = np.asarray(X)
        if np.iscomplexobj(q) or not np.issubdtype(q.dtype, np.number):
            raise ValueError(f"X: expected real numbers, got dtype {q.dtype}")
        T = self.database_.shape[2]
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != T or q.shape[0] == 0:
            raise ValueError(f"X: expected shape (Q, {T}) or ({T},), got {np.shape(X)}")
        return q

    def decision_scores(self, X) -> np.ndarray:
        """Core differences of every query at every database cell.

        Parameters
        ----------
        X : array_like, shape (Q, T) or (T,)
            Feature vectors.

        Returns
        -------
        ndarray, shape (Q, M, N)
            ``[q, i, j]``: query ``q`` substituted for subject ``subjects_[i]``,
            action ``classes_[j]``; smallest is best.
        """
        self._check_fitted()
        scores, _ = self._get_recognizer().recognize(self._queries(X))
        return scores

    def _best(self, X):
        self._check_fitted()
        scores, best = self._get_recognizer().recognize(self._queries(X))
        return scores, best

    def predict(self, X) -> np.ndarray:
        """Recognized action of each feature vector.

        Parameters
        ----------
        X : array_like, shape (Q, T) or (T,)
            Feature vectors (a 1-d ``X`` is one query).

        Returns
        -------
        ndarray, shape (Q,)
            Entries of ``classes_``.
        """
        _, best = self._best(X)
        return self.classes_[best[:, 1]]

    def predict_subject(self, X) -> np.ndarray:
        """Subject of the best-matching cell of each feature vector.

        Returns
        -------
        ndarray, shape (Q,)
            Entries of ``subjects_``.
        """
        _, best = self._best(X)
        return self.subjects_[best[:, 0]]

    def score(self, X, y: Sequence[Hashable]) -> float:
        """Fraction of the feature vectors whose action is recognized correctly.

        Parameters
        ----------
        X : array_like, shape (Q, T)
            Feature vectors.
        y : sequence of hashable, length Q
            True actions.

        Returns
        -------
        float
            Accuracy in [0, 1].
        """
        pred = self.predict(X)
        y = list(y)
        if len(y) != len(pred):
            raise ValueError(f"y: expected {len(pred)} labels (one per row of X), got {len(y)}")
        return float(np.mean([p == t for p, t in zip(pred.tolist(), y)]))

    def recognize(self, motion) -> Recognition:
        """Recognize one feature vector.

        Parameters
        ----------
        motion : array_like, shape (T,)
            One feature vector.

        Returns
        -------
        Recognition
            ``(action, subject, scores (M, N))``; ties go to the smallest flat
            index ``i * N + j``.
        """
        q = np.asarray(motion)
        if q.ndim != 1:
            raise ValueError(f"motion: expected one feature vector of shape (T,), got {q.shape}")
        scores, best = self._best(q)
        i, j = int(best[0, 0]), int(best[0, 1])
        return Recognition(self.classes_.tolist()[j], self.subjects_.tolist()[i], scores[0])


# ---------------------------------------------------------------------------
# leave-one-subject-out validation
# ---------------------------------------------------------------------------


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
        subjects in sorted order, each subject's queries in input order.
    """

    accuracy: float
    confusion: np.ndarray
    classes: np.ndarray
    predictions: list = field(default_factory=list)


def leave_one_subject_out(
    motions,
    subjects: Sequence[Hashable],
    labels: Sequence[Hashable],
    criterion: str = "relative",
    path: str = "fast",
    takes: str = "mean",
    every_take: bool = True,
    progress: bool = False,
    floor: float = 1e-12,
    rank_tol: float = 1e-10,
) -> LOSOResult:
    """Leave-one-subject-out validation of action recognition.

    For each subject ``p``, a :class:`MotionRecognizer` fitted on the other
    subjects' takes is queried with subject ``p``'s motions; a query is correct
    when the recognized action is its label.

    Parameters
    ----------
    motions : array_like, shape (n_samples, T)
        Time-normalized feature vectors, one per take.
    subjects, labels : sequence of hashable, length n_samples
        Who performed each take, and which action.
    criterion, path, floor, rank_tol, takes
        As in :class:`MotionRecognizer`.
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
    X = _as_motions(motions, "motions")
    subjects = list(subjects)
    labels = list(labels)
    if len(subjects) != X.shape[0] or len(labels) != X.shape[0]:
        raise ValueError(
            f"motions has {X.shape[0]} rows (shape {X.shape}) but subjects has "
            f"{len(subjects)} entries and labels {len(labels)}"
        )
    subj = _unique_sorted(subjects)
    if len(subj) < 2:
        raise ValueError(f"subjects: leave-one-subject-out needs >= 2 subjects, got {subj}")
    classes = _label_array(_unique_sorted(labels))
    ci = {c: k for k, c in enumerate(classes.tolist())}
    confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    predictions: list[Prediction] = []

    loop = subj
    if progress:
        from tqdm.auto import tqdm

        loop = tqdm(subj, desc="leave one subject out", unit="subject")
    for p in loop:
        held = np.array([s == p for s in subjects], dtype=bool)
        train = np.flatnonzero(~held)
        test = np.flatnonzero(held)
        model = MotionRecognizer(criterion, path, floor, rank_tol, takes)
        model.fit(X[train], [subjects[k] for k in train], [labels[k] for k in train])
        if every_take:
            queries = X[test]
            truth = [labels[k] for k in test]
        else:
            cells = _unique_sorted([labels[k] for k in test])
            queries = np.empty((len(cells), X.shape[1]))
            for r, c in enumerate(cells):
                rows = [k for k in test if labels[k] == c]
                queries[r] = X[rows].mean(axis=0) if takes == "mean" else X[rows[0]]
            truth = cells
        _, best = model._best(queries)
        model_classes, model_subjects = model.classes_.tolist(), model.subjects_.tolist()
        for t, (i, j) in zip(truth, best.tolist()):
            pred = model_classes[j]
            confusion[ci[t], ci[pred]] += 1
            predictions.append(Prediction(p, t, pred, model_subjects[i]))
    total = int(confusion.sum())
    accuracy = float(np.trace(confusion)) / total if total else 0.0
    return LOSOResult(accuracy, confusion, classes, predictions)
