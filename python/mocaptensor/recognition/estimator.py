"""The recognizers as a scikit-learn style estimator, and their validation.

:class:`MotionRecognizer` builds the person x action x motion database tensor
``D`` (``M x N x T``) from labelled feature vectors (see
:func:`mocaptensor.features.features` for turning a motion into one) and
recognizes new motions by core substitution (:func:`mocaptensor.recognition_scores`,
``method="paper"``), by the multilinear model of Vasilescu (``"multilinear"``,
``"multilinear-projection"``), or by the baselines over the training takes
(``"nearest"``, ``"nearest-mean"``, ``"pca"``); every method runs in the C library.
:func:`mocaptensor.recognition.leave_one_subject_out` validates them the way the paper does.

The estimator follows scikit-learn's conventions without depending on it:
``__init__`` only stores the parameters, :meth:`MotionRecognizer.fit` returns
``self``, learned state ends in ``_``, and fitted models pickle (the compiled
recognizer is rebuilt on first use after unpickling).
"""

from __future__ import annotations

import copy
from collections.abc import Hashable, Sequence
from typing import Any, NamedTuple

import numpy as np

from ..options import CRITERIA, PATHS, choose, ranks3
from .methods import ADAPTERS

__all__ = ["METHODS", "MotionRecognizer", "Recognition"]

_TAKES = ("mean", "first")
#: Values of ``method`` (:class:`MotionRecognizer`, :func:`leave_one_subject_out`).
METHODS = tuple(ADAPTERS)
_PARAMS = (
    "criterion",
    "path",
    "floor",
    "rank_tol",
    "takes",
    "method",
    "ranks",
    "ridge",
    "pca_rank",
    "pca_energy",
    "normalizer",
)


class Recognition(NamedTuple):
    """Result of :meth:`MotionRecognizer.recognize`.

    Attributes
    ----------
    action : hashable
        The recognized action (an entry of ``classes_``).
    subject : hashable
        The subject whose cell matched best (an entry of ``subjects_``); for the
        other methods see :meth:`MotionRecognizer.predict_subject` (None for
        ``"nearest-mean"``).
    scores : ndarray
        The method's scores of the motion (:meth:`MotionRecognizer.decision_scores`
        without the query axis); for ``"paper"``, shape (M, N), ``scores[i, j]``:
        core difference when the motion replaces subject ``subjects_[i]``'s take
        of action ``classes_[j]``. Smallest is best.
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


def _labelled_takes(motions, subjects, labels) -> tuple[np.ndarray, list, list]:
    """Feature vectors (n_samples, T) and their subjects and labels as lists of that length."""
    X = _as_motions(motions, "motions")
    subjects = list(subjects)
    labels = list(labels)
    if len(subjects) != X.shape[0] or len(labels) != X.shape[0]:
        raise ValueError(
            f"motions has {X.shape[0]} rows (shape {X.shape}) but subjects has "
            f"{len(subjects)} entries and labels {len(labels)}"
        )
    return X, subjects, labels


class MotionRecognizer:
    """Motion recognizer: the paper's core substitution, multilinear models, baselines.

    ``method`` chooses the recognizer (all run in the C library, on the OpenCL device):

    ``"paper"`` (default)
        Core substitution of Kalanov, Ohya, Ogata and Takada over the database
        tensor ``D`` (M subjects x N actions x T).
    ``"multilinear"``
        Vasilescu (ICPR 2002): ``D ~ Z x1 U1 x2 U2 x3 U3`` (HOSVD truncated to
        ``ranks``); for each action ``a``, ``B_a = Z x2 U2[a] x3 U3`` spans its
        motions over people; the query's signature ``p_a = argmin |d - B_a p|^2 +
        lam |p|^2`` (``lam = ridge * |Z|_F^2 / (N r1)``); the least residual
        ``|d - B_a p_a|^2`` names the action, the row of ``U1`` nearest to ``p_a``
        the subject.
    ``"multilinear-projection"``
        Vasilescu and Terzopoulos (2007): ``R = pinv(Z_(3)) U3^T d`` as an
        ``r1 x r2`` matrix, its best rank-1 approximation ``s u v^T``; the row of
        ``U2`` of largest ``|cos|`` with ``v`` is the action, of ``U1`` with ``u``
        the subject.
    ``"nearest"``, ``"nearest-mean"``, ``"pca"``
        Baselines over the training takes themselves (not cell means): Euclidean
        1-NN, the nearest class mean, and 1-NN in the coefficients of the takes'
        PCA (``pca_rank`` components, or the fewest reaching ``pca_energy``).

    Parameters
    ----------
    criterion : {"relative", "frobenius"}, optional
        Core difference measure of ``"paper"`` (see :func:`mocaptensor.recognition_scores`).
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
        length) or the first one given (the others are ignored). Only the
        tensor methods (``"paper"``, ``"multilinear"``, ``"multilinear-projection"``)
        have a database.
    method : str, optional
        One of :data:`METHODS` (see above).
    ranks : sequence of 3 (int or None), optional
        Multilinear methods: HOSVD ranks ``(r1, r2, r3)``; None entries (or
        ``ranks=None``) keep the singular values above ``rank_tol * sigma_1``.
    ridge : float, optional
        ``"multilinear"``: the ridge weight, relative to the mean eigenvalue of
        ``B_a^T B_a`` (so it does not depend on the scale of the features);
        the default 1e-6 only stabilizes rank-deficient bases.
    pca_rank : int or None, optional
        ``"pca"``: components kept; None chooses them by ``pca_energy``.
    pca_energy : float, optional
        ``"pca"``: fraction of the centred takes' energy kept, in (0, 1].
    normalizer : transformer, optional
        An unfitted object with ``fit(X)`` and ``transform(X)`` (for example
        :class:`mocaptensor.features.FeatureNormalizer`, a per-channel z-score):
        a copy is fitted on the training motions in :meth:`fit` (``normalizer_``)
        and applied to them and to every query. ``None`` (default): raw features.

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
        Shape ``(r1, r2, r3)`` of the database's core (tensor methods),
        ``(n_components,)`` (``"pca"``) or ``()`` (``"nearest"``, ``"nearest-mean"``).
    samples_ : ndarray, shape (S, T)
        The training takes (sample methods only; their subjects and classes as
        indices in ``sample_subjects_`` and ``sample_classes_``).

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
        method: str = "paper",
        ranks=None,
        ridge: float = 1e-6,
        pca_rank: int | None = None,
        pca_energy: float = 0.99,
        normalizer=None,
    ):
        self.criterion = criterion
        self.path = path
        self.floor = floor
        self.rank_tol = rank_tol
        self.takes = takes
        self.method = method
        self.ranks = ranks
        self.ridge = ridge
        self.pca_rank = pca_rank
        self.pca_energy = pca_energy
        self.normalizer = normalizer

    # -- scikit-learn protocol -------------------------------------------------

    def get_params(self, deep: bool = True) -> dict:
        """Parameters of the estimator, as given to ``__init__``."""
        return {k: getattr(self, k) for k in _PARAMS}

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
        """The string options and ranks, before any work (the numbers are C's to check)."""
        choose(CRITERIA, self.criterion, "criterion")
        choose(PATHS, self.path, "path")
        choose(dict.fromkeys(_TAKES, 0), self.takes, "takes")
        choose(ADAPTERS, self.method, "method")
        ranks3(self.ranks)

    @property
    def _adapter(self):
        return ADAPTERS[self.method]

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
        X, subjects, labels = _labelled_takes(motions, subjects, labels)
        self.__dict__.pop("normalizer_", None)
        if self.normalizer is not None:
            # statistics of these training motions only; queries get the same transform
            self.normalizer_ = copy.deepcopy(self.normalizer).fit(X)
            X = np.ascontiguousarray(self.normalizer_.transform(X), dtype=np.float64)
        subj = _unique_sorted(subjects)
        cls = _unique_sorted(labels)
        si = {s: k for k, s in enumerate(subj)}
        ci = {c: k for k, c in enumerate(cls)}
        M, N, T = len(subj), len(cls), X.shape[1]
        self.__dict__.pop("_recognizer", None)
        for name in ("database_", "n_takes_", "samples_", "sample_subjects_", "sample_classes_"):
            self.__dict__.pop(name, None)
        if not self._adapter.tensor:
            self.subjects_ = _label_array(subj)
            self.classes_ = _label_array(cls)
            self.samples_ = np.ascontiguousarray(X)
            self.sample_subjects_ = np.array([si[s] for s in subjects], dtype=np.int64)
            self.sample_classes_ = np.array([ci[c] for c in labels], dtype=np.int64)
            self.ranks_ = self._adapter.ranks(self._get_recognizer())
            return self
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
        self.subjects_ = _label_array(subj)
        self.classes_ = _label_array(cls)
        self.database_ = D
        self.n_takes_ = counts
        self.ranks_ = self._adapter.ranks(self._get_recognizer())
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "database_") and not hasattr(self, "samples_"):
            raise ValueError("this MotionRecognizer is not fitted yet; call fit() first")

    def _get_recognizer(self):
        rec = self.__dict__.get("_recognizer")
        if rec is None:
            rec = self._recognizer = self._adapter.build(self)
        return rec

    def _run(self, q: np.ndarray):
        """(raw scores, best (Q, 2): subject index or -1, class index) of the queries q."""
        return self._adapter.run(self._get_recognizer(), self, q)

    # -- prediction -------------------------------------------------------------

    def _queries(self, X) -> np.ndarray:
        q = np.asarray(X)
        if np.iscomplexobj(q) or not np.issubdtype(q.dtype, np.number):
            raise ValueError(f"X: expected real numbers, got dtype {q.dtype}")
        T = (self.database_ if hasattr(self, "database_") else self.samples_).shape[-1]
        if q.ndim == 1:
            q = q[None, :]
        if q.ndim != 2 or q.shape[1] != T or q.shape[0] == 0:
            raise ValueError(f"X: expected shape (Q, {T}) or ({T},), got {np.shape(X)}")
        norm = self.__dict__.get("normalizer_")
        if norm is not None:
            q = np.ascontiguousarray(norm.transform(np.asarray(q, dtype=np.float64)))
        return q

    def decision_scores(self, X) -> np.ndarray:
        """The method's own scores of every query; smallest is best.

        Parameters
        ----------
        X : array_like, shape (Q, T) or (T,)
            Feature vectors.

        Returns
        -------
        ndarray
            ``"paper"``: shape (Q, M, N), ``[q, i, j]`` the core difference with
            query ``q`` substituted for subject ``subjects_[i]``, action
            ``classes_[j]``. ``"multilinear"``: (Q, N), the residuals
            ``|d - B_a p_a|^2``. ``"multilinear-projection"``: (Q, N),
            ``1 - |cos|`` of the action estimate with each row of ``U2``.
            ``"nearest"``, ``"pca"``: (Q, S), squared distances to the training
            takes ``samples_`` (in PCA coefficients for ``"pca"``).
            ``"nearest-mean"``: (Q, N), squared distances to the class means.
            :meth:`action_scores` gives (Q, N) for every method.
        """
        self._check_fitted()
        scores, _ = self._run(self._queries(X))
        return scores

    def action_scores(self, X) -> np.ndarray:
        """One score per query and action for every method; smallest is best.

        ``decision_scores`` reduced to the actions: the least over the subjects
        (``"paper"``) or over each class's training takes (``"nearest"``,
        ``"pca"``); the others already have one score per action.

        Returns
        -------
        ndarray, shape (Q, N)
            Columns ordered as ``classes_``.
        """
        return self._adapter.action_scores(self.decision_scores(X), self)

    def signatures(self, X) -> np.ndarray:
        """``"multilinear"``: the estimated person signature of each query for every action.

        Returns
        -------
        ndarray, shape (Q, N, r1)
            ``p_a`` (coordinates in the rows of ``U1``: database subject ``i`` has
            ``U1[i]``); ``Z x1 p_a x2 U2[a] x3 U3`` is the query's reconstruction.
        """
        self._check_fitted()
        return self._adapter.signatures(self._get_recognizer(), self._queries(X))

    def _best(self, X):
        self._check_fitted()
        return self._run(self._queries(X))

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
        """Subject that each feature vector is most like.

        The best-matching cell (``"paper"``), the row of ``U1`` nearest to the
        signature (``"multilinear"``) or most similar to the person estimate
        (``"multilinear-projection"``), or the nearest take's subject
        (``"nearest"``, ``"pca"``). ``"nearest-mean"`` names no subject.

        Returns
        -------
        ndarray, shape (Q,)
            Entries of ``subjects_``.
        """
        if not self._adapter.names_subject:
            raise ValueError(f"predict_subject: method={self.method!r} names no subject")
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
        subject = self.subjects_.tolist()[i] if i >= 0 else None
        return Recognition(self.classes_.tolist()[j], subject, scores[0])
