"""The recognizers as a scikit-learn style estimator, and their validation.

:class:`MotionRecognizer` builds the person x action x motion database tensor
``D`` (``M x N x T``) from labelled feature vectors (see
:func:`mocaptensor.features.features` for turning a motion into one) and
recognizes new motions by core substitution (:func:`mocaptensor.recognition_scores`,
``method="paper"``), by the multilinear model of Vasilescu (``"multilinear"``,
``"multilinear-projection"``), or by the baselines over the training takes
(``"nearest"``, ``"nearest-mean"``, ``"pca"``); every method runs in the C library.
:func:`mocaptensor.recognition.leave_one_subject_out` validates them the way the paper does.

The estimator is a scikit-learn classifier (``BaseEstimator``, ``ClassifierMixin``):
``__init__`` only stores the parameters, ``fit(X, y, subjects=...)`` returns ``self``,
learned state ends in ``_``, fitted models pickle (the compiled recognizer is rebuilt on
first use after unpickling), and it works in ``Pipeline``, ``cross_val_score`` and
``GridSearchCV``.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Hashable, Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import issparse
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, column_or_1d, validate_data

from ..limits import check_model, query_chunk
from ..options import CRITERIA, PATHS, choose, ranks3
from .methods import ADAPTERS, Adapter

__all__ = ["METHODS", "MotionRecognizer", "Recognition"]

_TAKES = ("mean", "first")
#: Values of ``method`` (:class:`MotionRecognizer`, :func:`leave_one_subject_out`).
METHODS = tuple(ADAPTERS)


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


def _as_motions(motions: ArrayLike, name: str) -> np.ndarray:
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
        raise ValueError(f"{name}: expected finite values, no NaN or inf (shape {arr.shape})")
    return arr


def _labelled_takes(
    motions: ArrayLike, subjects: Sequence[Hashable], labels: Sequence[Hashable]
) -> tuple[np.ndarray, list, list]:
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


def _magnitude_scale(x: np.ndarray) -> float:
    """1, or the power of two that brings max|x| to [1, 2) where it is outside [2^-200, 2^200]
    (exact: only exponents change, as in the C recognizer's own scaling)."""
    big = float(np.max(np.abs(x))) if x.size else 0.0
    if big == 0.0 or 2.0**-200 <= big <= 2.0**200:
        return 1.0
    return float(np.ldexp(1.0, -int(np.frexp(big)[1] - 1)))


def _label_list(values: Any, n: int, name: str, what: str) -> list:
    """One label per row of X, as a list (a column vector (n, 1) is flattened with a warning)."""
    if not isinstance(values, (list, tuple)) and hasattr(values, "__array__"):
        values = np.asarray(values)  # array-likes that are not sequences (sklearn's checks)
    shape = np.shape(values) if hasattr(values, "shape") else None
    if shape is not None and len(shape) == 2 and shape[1] == 1:
        values = column_or_1d(values, warn=True)  # scikit-learn's DataConversionWarning
    elif shape is not None and len(shape) != 1:
        raise ValueError(f"{name}: expected a 1-d sequence of {what}, got shape {shape}")
    out = list(values)
    if len(out) != n:
        raise ValueError(f"{name}: expected {n} {what} (one per row of X), got {len(out)}")
    return out


class MotionRecognizer(ClassifierMixin, BaseEstimator):
    """Motion recognizer: the paper's core substitution, multilinear models, baselines.

    A scikit-learn classifier of feature vectors ``X`` (n_samples, T) by their
    action labels ``y``; ``method`` chooses the recognizer (all run in the C
    library, on the OpenCL device):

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

    The first three are the tensor methods: their database has a people mode,
    so :meth:`fit` needs ``subjects`` (who performed each take) besides ``y``.
    The sample methods need no subjects (without them, :meth:`predict_subject`
    has nobody to name).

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
        (In a ``Pipeline`` a scikit-learn scaler before the recognizer does the same.)

    Attributes
    ----------
    classes_ : ndarray, shape (N,)
        Sorted unique action labels; mode 2 of the database.
    subjects_ : ndarray, shape (M,)
        Sorted unique subjects; mode 1 of the database (only when :meth:`fit`
        was given ``subjects``).
    n_features_in_ : int
        ``T``, the length of the feature vectors.
    database_ : ndarray, shape (M, N, T)
        The database tensor ``D`` (tensor methods).
    n_takes_ : ndarray of int64, shape (M, N)
        How many training takes each cell had (tensor methods).
    ranks_ : tuple of int
        Shape ``(r1, r2, r3)`` of the database's core (tensor methods),
        ``(n_components,)`` (``"pca"``) or ``()`` (``"nearest"``, ``"nearest-mean"``).
    samples_ : ndarray, shape (S, T)
        The training takes (sample methods only; their classes as indices in
        ``sample_classes_``, their subjects, when given, in ``sample_subjects_``).
    normalizer_ : transformer
        The fitted copy of ``normalizer`` (when one was given).

    Notes
    -----
    **In scikit-learn.** ``subjects`` is fit metadata, one entry per row of
    ``X``, which cross-validation must split with the rows. Two ways work
    (scikit-learn >= 1.6, for ``validate_data``; tested with 1.9.1):

    * without metadata routing (the default): name the step,
      ``cross_val_score(pipe, X, y, groups=subjects, cv=LeaveOneGroupOut(),
      params={"m__subjects": subjects})``, and likewise
      ``GridSearchCV(pipe, grid, cv=LeaveOneGroupOut()).fit(X, y, groups=subjects,
      m__subjects=subjects)``, where ``"m"`` is the recognizer's step name;
    * with ``sklearn.set_config(enable_metadata_routing=True)``: pass
      ``params={"subjects": subjects, "groups": subjects}`` (under routing the
      splitter's groups travel in ``params`` too); the recognizer requests
      ``subjects`` by default, no ``set_fit_request`` needed
      (``set_fit_request(subjects=False)`` turns that off).

    ``fit(motions, subjects, labels)``, the order of earlier releases, still
    works for this release with a ``DeprecationWarning``.

    **check_estimator.** :func:`sklearn.utils.estimator_checks.check_estimator`
    (scikit-learn 1.9.1, ``tests/python/test_sklearn.py``):

    * a sample method (``"nearest"``, ``"nearest-mean"``, ``"pca"``): 52 checks
      pass, 1 is an expected failure, 2 skip. ``check_fit2d_predict1d`` does not
      apply: a 1-d ``X`` is one query here (``predict(x)``, ``x`` of shape
      (T,)), by design, where scikit-learn expects an error. Skipped:
      ``check_array_api_input`` (only with ``SCIPY_ARRAY_API`` set) and the
      pandas half of ``check_classifier_data_not_an_array`` (without pandas).
    * a tensor method (``"paper"``, ``"multilinear"``,
      ``"multilinear-projection"``): 24 checks pass (parameters, cloning, repr,
      tags, sparse, complex, empty, NaN/inf and continuous-target input errors,
      errors when unfitted, ``fit(X, None)``); the 30 runs of the 27 checks
      that fit on valid data call ``fit(X, y)`` without ``subjects`` and do
      not apply (they get the ``subjects`` error): ``check_classifiers_train``,
      ``_classes``, ``_one_label``, ``check_classifier_data_not_an_array``,
      ``check_estimators_pickle``, ``_dtypes``, ``_fit_returns_self``,
      ``_nan_inf`` (its fit on clean data), ``_overwrite_params``,
      ``check_fit_idempotent``, ``check_fit_check_is_fitted``,
      ``check_fit_score_takes_y``, ``check_fit2d_1sample``, ``_1feature``,
      ``_predict1d``, ``check_n_features_in``, ``_after_fitting``,
      ``check_dict_unchanged``, ``check_dont_overwrite_parameters``,
      ``check_dtype_object``, ``check_f_contiguous_array_estimator``,
      ``check_methods_sample_order_invariance``, ``_subset_invariance``,
      ``check_pipeline_consistency``, ``check_positive_only_tag_during_fit``,
      ``check_readonly_memmap_input``, ``check_supervised_y_2d``. The sample
      methods show that the shared code passes them.

    Examples
    --------
    >>> rec = MotionRecognizer().fit(X, labels, subjects=subjects)  # doctest: +SKIP
    >>> rec.predict(X_new)                                         # doctest: +SKIP
    """

    # Under metadata routing, meta-estimators pass ``subjects`` here unless told otherwise.
    __metadata_request__fit: ClassVar[dict[str, bool]] = {"subjects": True}

    def __init__(
        self,
        criterion: str = "relative",
        path: str = "fast",
        floor: float = 1e-12,
        rank_tol: float = 1e-10,
        takes: str = "mean",
        method: str = "paper",
        ranks: Sequence[int | None] | None = None,
        ridge: float = 1e-6,
        pca_rank: int | None = None,
        pca_energy: float = 0.99,
        normalizer: Any = None,
    ) -> None:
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

    def set_params(self, **params: Any) -> MotionRecognizer:
        """Set parameters (``BaseEstimator``'s); a fitted model must be fitted again afterwards."""
        super().set_params(**params)
        self.__dict__.pop("_recognizer", None)
        return self

    def __getstate__(self) -> dict[str, Any]:
        state = dict(super().__getstate__())
        state.pop("_recognizer", None)  # a handle on the OpenCL device; rebuilt lazily
        return state

    def __sklearn_is_fitted__(self) -> bool:
        return "database_" in self.__dict__ or "samples_" in self.__dict__

    # -- fitting -----------------------------------------------------------------

    def _check_params(self) -> None:
        """The string options and ranks, before any work (the numbers are C's to check)."""
        choose(CRITERIA, self.criterion, "criterion")
        choose(PATHS, self.path, "path")
        choose(dict.fromkeys(_TAKES, 0), self.takes, "takes")
        choose(dict.fromkeys(ADAPTERS, 0), self.method, "method")
        ranks3(self.ranks)

    @property
    def _adapter(self) -> Adapter:
        return ADAPTERS[self.method]

    def fit(
        self,
        X: ArrayLike,
        y: Any,
        *args: Any,
        subjects: Sequence[Hashable] | None = None,
    ) -> MotionRecognizer:
        """Build the database tensor (or keep the takes) from labelled feature vectors.

        Parameters
        ----------
        X : array_like, shape (n_samples, T)
            One time-normalized feature vector per take.
        y : sequence of hashable, length n_samples
            The action of each take.
        subjects : sequence of hashable, length n_samples, optional
            Who performed each take. Required by the tensor methods (``"paper"``,
            ``"multilinear"``, ``"multilinear-projection"``); the sample methods
            use it only to name subjects (:meth:`predict_subject`).

        Returns
        -------
        MotionRecognizer
            ``self``.

        Raises
        ------
        ValueError
            If a tensor method gets no ``subjects``, the lengths differ, a
            feature vector is not finite, or some (subject, action) cell has no
            take (the message names it).

        Notes
        -----
        ``fit(motions, subjects, labels)`` (three positional arguments, the
        order of earlier releases) still works with a ``DeprecationWarning``.
        """
        if args:
            if len(args) != 1 or subjects is not None:
                raise TypeError(
                    f"fit: expected fit(X, y, *, subjects=None), got {2 + len(args)} positional "
                    "arguments" + (" and subjects=" if subjects is not None else "")
                )
            warnings.warn(
                "MotionRecognizer.fit(motions, subjects, labels) is deprecated and will be "
                "removed in the next release; use fit(X, labels, subjects=subjects)",
                DeprecationWarning,
                stacklevel=2,
            )
            subjects, y = y, args[0]
        self._check_params()
        adapter = self._adapter
        if y is None:
            raise ValueError(
                "y: MotionRecognizer requires y to be passed, but the target y is None"
            )
        for name in (
            "_recognizer", "normalizer_", "database_", "n_takes_", "samples_",
            "sample_subjects_", "sample_classes_", "subjects_", "classes_", "ranks_",
        ):  # fmt: skip
            self.__dict__.pop(name, None)
        data: np.ndarray = validate_data(self, X, dtype=np.float64, order="C")
        n = data.shape[0]
        labels = _label_list(y, n, "y", "labels")
        if _label_array(labels).dtype.kind == "f":
            check_classification_targets(np.asarray(labels))  # continuous y is not a set of actions
        if subjects is None and adapter.tensor:
            raise ValueError(
                f"subjects: method={self.method!r} needs the subject of every take (its "
                "database tensor has a people mode); pass fit(X, y, subjects=...)"
            )
        people = None if subjects is None else _label_list(subjects, n, "subjects", "entries")
        if self.normalizer is not None:
            # statistics of these training motions only; queries get the same transform
            self.normalizer_ = copy.deepcopy(self.normalizer).fit(data)
            data = np.ascontiguousarray(self.normalizer_.transform(data), dtype=np.float64)
        # every method works at max|X| near 1 where X is far from it (issue 14: Grams, distances
        # and softmaxes under- or overflow at 1e+-300); an exact power of two, 1 elsewhere
        self.scale_ = _magnitude_scale(data)
        if self.scale_ != 1.0:
            data = data * self.scale_
        cls = _unique_sorted(labels)
        # the database (or the takes' model) is estimated before it is built (issue 14.3)
        check_model(self.method, len(dict.fromkeys(people or [])), len(cls), data.shape[1], n,
                    self.path)  # fmt: skip
        ci = {c: k for k, c in enumerate(cls)}
        if not adapter.tensor:
            if people is not None:
                subj = _unique_sorted(people)
                si = {s: k for k, s in enumerate(subj)}
                self.subjects_ = _label_array(subj)
                self.sample_subjects_ = np.array([si[s] for s in people], dtype=np.int64)
            self.classes_ = _label_array(cls)
            self.samples_ = np.ascontiguousarray(data)
            self.sample_classes_ = np.array([ci[c] for c in labels], dtype=np.int64)
            self.ranks_ = adapter.ranks(self._get_recognizer())
            return self
        assert people is not None  # checked above: the tensor methods need subjects
        subj = _unique_sorted(people)
        si = {s: k for k, s in enumerate(subj)}
        M, N, T = len(subj), len(cls), data.shape[1]
        D = np.zeros((M, N, T))
        counts = np.zeros((M, N), dtype=np.int64)
        for row, s, c in zip(data, people, labels):
            i, j = si[s], ci[c]
            if self.takes == "mean" or counts[i, j] == 0:
                D[i, j] += row
            counts[i, j] += 1
        missing = [(subj[i], cls[j]) for i, j in zip(*np.nonzero(counts == 0))]
        if missing:
            more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
            raise ValueError(
                f"X: no take of subject {missing[0][0]!r} performing {missing[0][1]!r}"
                f"{more}; the database needs every (subject, action) cell"
            )
        if self.takes == "mean":
            D /= counts[:, :, None]
        self.subjects_ = _label_array(subj)
        self.classes_ = _label_array(cls)
        self.database_ = D
        self.n_takes_ = counts
        self.ranks_ = adapter.ranks(self._get_recognizer())
        return self

    def _check_fitted(self) -> None:
        check_is_fitted(self)

    def _get_recognizer(self) -> Any:
        rec = self.__dict__.get("_recognizer")
        if rec is None:
            rec = self._recognizer = self._adapter.build(self)
        return rec

    def _run(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(raw scores, best (Q, 2): subject index or -1, class index) of the queries q."""
        return self._adapter.run(self._get_recognizer(), self, q)

    # -- prediction -------------------------------------------------------------

    def _queries(self, X: ArrayLike) -> np.ndarray:
        """Queries as float64 (Q, T), normalized like the training motions; (T,) is one query."""
        q: Any = X
        if getattr(q, "ndim", None) is None:  # lists and other array-likes (DataFrames keep names)
            q = np.asarray(q)
        if q.ndim == 1 and not issparse(q):  # a 1-d X is one query
            q = np.asarray(q)[None, :]
        q = validate_data(self, q, reset=False, dtype=np.float64, order="C")
        norm = self.__dict__.get("normalizer_")
        if norm is not None:
            q = np.ascontiguousarray(norm.transform(q), dtype=np.float64)
        scale = self.__dict__.get("scale_", 1.0)
        q = np.asarray(q) * scale if scale != 1.0 else np.asarray(q)
        big = float(np.max(np.abs(q))) if q.size else 0.0
        if big > 2.0**400:
            raise ValueError(
                f"X: a query of magnitude {big / scale:.3g} is 2^{int(np.log2(big))} times the "
                "training motions'; its scores would overflow"
            )
        return q

    def decision_scores(self, X: ArrayLike) -> np.ndarray:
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
        scores, _ = self._best(X)
        return scores

    def action_scores(self, X: ArrayLike) -> np.ndarray:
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

    def signatures(self, X: ArrayLike) -> np.ndarray:
        """``"multilinear"``: the estimated person signature of each query for every action.

        Returns
        -------
        ndarray, shape (Q, N, r1)
            ``p_a`` (coordinates in the rows of ``U1``: database subject ``i`` has
            ``U1[i]``); ``Z x1 p_a x2 U2[a] x3 U3`` is the query's reconstruction.
        """
        self._check_fitted()
        return self._adapter.signatures(self._get_recognizer(), self._queries(X))

    def _best(self, X: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(scores, best) of the queries X, in chunks of queries where all at once would not
        fit in memory (mocaptensor.limits.query_chunk: SizeLimitError where one would not)."""
        self._check_fitted()
        x = X if isinstance(X, np.ndarray) else None
        if x is None or x.ndim != 2 or x.shape[1] != self.n_features_in_:
            return self._run(self._queries(X))  # validated there (a 1-d X is one query)
        n = x.shape[0]
        step = query_chunk(self, n, x.shape[1])
        if step >= n:
            return self._run(self._queries(x))
        scores: np.ndarray | None = None
        best = np.empty((n, 2), dtype=np.int64)
        for a in range(0, n, step):
            part, part_best = self._run(self._queries(x[a : a + step]))
            if scores is None:
                scores = np.empty((n, *part.shape[1:]), dtype=part.dtype)
            scores[a : a + step], best[a : a + step] = part, part_best
        assert scores is not None
        return scores, best

    def predict(self, X: ArrayLike) -> np.ndarray:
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
        return np.asarray(self.classes_[best[:, 1]])

    def predict_subject(self, X: ArrayLike) -> np.ndarray:
        """Subject that each feature vector is most like.

        The best-matching cell (``"paper"``), the row of ``U1`` nearest to the
        signature (``"multilinear"``) or most similar to the person estimate
        (``"multilinear-projection"``), or the nearest take's subject
        (``"nearest"``, ``"pca"``). ``"nearest-mean"`` names no subject, nor
        does a model fitted without ``subjects``.

        Returns
        -------
        ndarray, shape (Q,)
            Entries of ``subjects_``.
        """
        if not self._adapter.names_subject:
            raise ValueError(f"predict_subject: method={self.method!r} names no subject")
        self._check_fitted()
        if "subjects_" not in self.__dict__:
            raise ValueError(
                "predict_subject: this MotionRecognizer was fitted without subjects; "
                "fit it with fit(X, y, subjects=...)"
            )
        _, best = self._best(X)
        return np.asarray(self.subjects_[best[:, 0]])

    def score(self, X: ArrayLike, y: Any, sample_weight: ArrayLike | None = None) -> float:
        """Fraction of the feature vectors whose action is recognized correctly.

        Parameters
        ----------
        X : array_like, shape (Q, T)
            Feature vectors.
        y : sequence of hashable, length Q
            True actions.
        sample_weight : array_like, shape (Q,), optional
            Weights of the queries (default: equal).

        Returns
        -------
        float
            Accuracy in [0, 1] (weighted when ``sample_weight`` is given).
        """
        pred = self.predict(X)
        truth = _label_list(y, len(pred), "y", "labels")
        hits = [p == t for p, t in zip(pred.tolist(), truth)]
        weights = None if sample_weight is None else np.asarray(sample_weight, dtype=np.float64)
        return float(np.average(hits, weights=weights))

    def recognize(self, motion: ArrayLike) -> Recognition:
        """Recognize one feature vector.

        Parameters
        ----------
        motion : array_like, shape (T,)
            One feature vector.

        Returns
        -------
        Recognition
            ``(action, subject, scores (M, N))``; ties go to the smallest flat
            index ``i * N + j``; subject None where the method or the fit names
            none.
        """
        q = np.asarray(motion)
        if q.ndim != 1:
            raise ValueError(f"motion: expected one feature vector of shape (T,), got {q.shape}")
        scores, best = self._best(q)
        i, j = int(best[0, 0]), int(best[0, 1])
        subjects = self.__dict__.get("subjects_")
        subject = subjects.tolist()[i] if i >= 0 and subjects is not None else None
        return Recognition(self.classes_.tolist()[j], subject, scores[0])
