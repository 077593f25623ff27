"""Choosing the feature setting and the method inside the training data (``--features auto``).

:data:`GRID` is the one table of candidates: feature settings (:class:`FeatureSpec` fields and
whether to z-score per channel) and methods (:class:`MotionRecognizer` parameters, a method of
:data:`~mocaptensor.recognition.METHODS`). Adding a feature option or a method is one line there.

:func:`select` scores every (feature setting, method) pair by leave-one-subject-out over the
subjects it is given and returns the best (:class:`Selection`: the choice, its inner accuracy and
every candidate's). :func:`nested_leave_one_subject_out` is the honest estimate of that whole
procedure: for each outer subject p, :func:`select` runs on the other subjects only, and p's takes
are recognized with its choice, so the outer test subject never influences the selection.
:class:`AutoRecognizer` is the same as an estimator over motions.

Speed: the takes are featurized once per feature setting (:class:`~.takes.FeatureCache`), every
model runs in the C library, and a search keeps each fitted model by its training subjects, so
that a nested run fits the model of all subjects but p and q once for the outer folds p and q.
"""

from __future__ import annotations

import copy
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from ..features import FeatureNormalizer, FeatureSpec
from ..features.presets import FEATURE_PRESETS
from ..mocap.motion import Motion
from .estimator import MotionRecognizer, _label_array, _unique_sorted
from .statistics import wilson_interval
from .takes import FeatureCache
from .validation import LOSOResult, Prediction

__all__ = [
    "GRID",
    "AutoRecognizer",
    "Grid",
    "NestedFold",
    "NestedResult",
    "Selection",
    "nested_leave_one_subject_out",
    "select",
]


@dataclass(frozen=True)
class Grid:
    """Candidates of a selection.

    Attributes
    ----------
    features : mapping of str to (dict, bool or transformer)
        Setting name -> (:class:`FeatureSpec` keyword arguments, z-score): True z-scores per
        channel with each training set's statistics (:class:`FeatureNormalizer`), False does
        not; an unfitted transformer (``fit(X)``, ``transform(X)``) is used as given.
    methods : mapping of str to dict
        Method name -> :class:`MotionRecognizer` keyword arguments (``method`` among them).
    """

    features: Mapping[str, tuple[dict[str, Any], Any]]
    methods: Mapping[str, dict[str, Any]]

    def __post_init__(self) -> None:
        if not self.features or not self.methods:
            raise ValueError(
                f"grid: needs at least one feature setting and one method, got "
                f"{len(self.features)} and {len(self.methods)}"
            )
        for name, entry in self.features.items():
            if not (isinstance(entry, tuple) and len(entry) == 2 and isinstance(entry[0], dict)):
                raise ValueError(
                    f"grid.features[{name!r}]: expected (dict, normalize), got {entry!r}"
                )
            FeatureSpec(**entry[0])  # a bad field fails here, naming itself
        for name, params in self.methods.items():
            MotionRecognizer(**params)._check_params()

    def restrict(
        self, features: Sequence[str] | None = None, methods: Sequence[str] | None = None
    ) -> Grid:
        """This grid with only the named feature settings and methods (None: all)."""
        return Grid(
            _pick(self.features, features, "features"), _pick(self.methods, methods, "methods")
        )

    def candidates(self) -> list[tuple[str, str]]:
        """Every (feature setting, method), in grid order (the order that breaks ties)."""
        return [(f, m) for f in self.features for m in self.methods]


def _pick(table: Mapping[str, Any], names: Sequence[str] | None, what: str) -> dict[str, Any]:
    if names is None:
        return dict(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ValueError(f"{what}: {unknown[0]!r} is not in the grid (it has {list(table)})")
    return {n: table[n] for n in names}


_T = {"n_frames": 32}  # every trajectory and summary of the grid starts from 32 frames
_Q, _P, _E, _SV = "quaternion", "positions", "euler", "stats+velocity"

#: The candidates of ``--features auto --method auto``. Ties go to the earlier entry (feature
#: settings first, then methods), so the settings that held on both shared corpora come first.
#: Angle trajectories (Euler, quaternion) are left out: in the nested runs of docs/results.md no
#: fold chose them, and with T in the thousands they took most of the selection's time; a line
#: such as ``"quaternion/trajectory/z": ({**_T, "representation": _Q}, True)`` adds them back.
GRID = Grid(
    features={
        "recognition": (FEATURE_PRESETS["recognition"][0], FEATURE_PRESETS["recognition"][1]),
        "positions/stats+velocity/z": ({**_T, "representation": _P, "summary": _SV}, True),
        "positions/stats/z": ({**_T, "representation": _P, "summary": "stats"}, True),
        "positions/trajectory/z": ({**_T, "representation": _P}, True),
        "positions/trajectory": ({**_T, "representation": _P}, False),
        "positions/stats+velocity": ({**_T, "representation": _P, "summary": _SV}, False),
        "quaternion/stats/z": ({**_T, "representation": _Q, "summary": "stats"}, True),
        "quaternion/stats+velocity": ({**_T, "representation": _Q, "summary": _SV}, False),
        "euler/stats+velocity/z": ({**_T, "representation": _E, "summary": _SV}, True),
        "euler/stats/z": ({**_T, "representation": _E, "summary": "stats"}, True),
    },
    methods={
        "multilinear": {"method": "multilinear"},
        "nearest": {"method": "nearest"},
        "pca": {"method": "pca"},
        "invariant": {"method": "invariant"},
        "discriminant": {"method": "discriminant"},
    },
)


@dataclass
class Selection:
    """The choice of :func:`select`.

    Attributes
    ----------
    features, method : str
        Names of the chosen entries of the grid.
    spec : FeatureSpec
        The chosen feature setting.
    normalizer : transformer or None
        Its per-channel normalizer, unfitted (None: raw features).
    params : dict
        The chosen :class:`MotionRecognizer` keyword arguments.
    inner_accuracy : float
        Leave-one-subject-out accuracy of the choice over `subjects`.
    inner_queries : int
        Queries behind it (the takes of `subjects`).
    subjects : list
        The subjects the selection saw.
    scores : dict of (str, str) to float
        Inner accuracy of every candidate that could be fitted.
    skipped : dict of (str, str) to str
        Candidates that could not be fitted, and why (a tensor method needs every
        (subject, action) cell, for instance).
    """

    features: str
    method: str
    spec: FeatureSpec
    normalizer: Any
    params: dict[str, Any]
    inner_accuracy: float
    inner_queries: int
    subjects: list
    scores: dict[tuple[str, str], float] = field(default_factory=dict)
    skipped: dict[tuple[str, str], str] = field(default_factory=dict)

    def recognizer(self) -> MotionRecognizer:
        """An unfitted :class:`MotionRecognizer` of the chosen method and normalizer."""
        return MotionRecognizer(**self.params, normalizer=copy.deepcopy(self.normalizer))

    def describe(self) -> str:
        """One line: the choice and its inner accuracy with its Wilson interval."""
        k = round(self.inner_accuracy * self.inner_queries)
        lo, hi = wilson_interval(k, self.inner_queries)
        return (
            f"features {self.features}, method {self.method}: inner leave-one-subject-out "
            f"{100 * self.inner_accuracy:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] "
            f"({k}/{self.inner_queries}, {len(self.subjects)} subjects, "
            f"{len(self.scores)} candidates)"
        )


def _normalizer(entry: Any, spec: FeatureSpec) -> Any:
    """The unfitted normalizer of a grid entry's second field."""
    if entry is True:
        return FeatureNormalizer(spec)
    if entry is False or entry is None:
        return None
    return entry


class _Search:
    """Fits and scores of a grid's candidates over fixed takes.

    Every fitted model is kept under (setting, method, training subjects), every scored fold under
    (setting, method, training subjects, test subject): a model depends on nothing but its
    training subjects' takes, so one fit serves every selection whose folds need it (in a nested
    run, the model of all but p and q serves the outer folds p and q). A model is dropped once
    every subject outside its training set has been scored by it.
    """

    def __init__(
        self, cache: FeatureCache, subjects: Sequence[Hashable], labels: Sequence[Hashable],
        grid: Grid,
    ) -> None:  # fmt: skip
        if not (len(subjects) == len(labels) == len(cache)):
            raise ValueError(
                f"motions has {len(cache)} takes but subjects has {len(subjects)} entries "
                f"and labels {len(labels)}"
            )
        self.cache, self.grid = cache, grid
        self.subjects, self.labels = list(subjects), list(labels)
        self.rows: dict[Hashable, np.ndarray] = {
            s: np.flatnonzero([t == s for t in self.subjects]) for s in _unique_sorted(subjects)
        }
        self._models: dict[tuple, MotionRecognizer | str] = {}
        self._folds: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def spec(self, f: str) -> FeatureSpec:
        return FeatureSpec(**self.grid.features[f][0])

    def _train_rows(self, train: frozenset) -> np.ndarray:
        return np.sort(np.concatenate([self.rows[s] for s in train]))

    def model(self, f: str, m: str, train: frozenset) -> MotionRecognizer | str:
        """The candidate fitted on the takes of `train`, or why it cannot be."""
        key = (f, m, train)
        if key not in self._models:
            spec = self.spec(f)
            rows = self._train_rows(train)
            X = self.cache.vectors(spec)[rows]
            rec = MotionRecognizer(**self.grid.methods[m], normalizer=_normalizer(
                self.grid.features[f][1], spec))  # fmt: skip
            try:
                rec.fit(X, [self.labels[k] for k in rows],
                        subjects=[self.subjects[k] for k in rows])  # fmt: skip
                self._models[key] = rec
            except ValueError as e:  # e.g. a tensor method and a missing (subject, action) cell
                self._models[key] = str(e)
        return self._models[key]

    def fold(
        self, f: str, m: str, train: frozenset, test: Hashable
    ) -> tuple[np.ndarray, np.ndarray]:
        """(predicted labels, nearest subjects) of `test`'s takes by the model of `train`."""
        key = (f, m, train, test)
        if key not in self._folds:
            model = self.model(f, m, train)
            if isinstance(model, str):
                raise ValueError(model)
            X = self.cache.vectors(self.spec(f))[self.rows[test]]
            _, best = model._best(X)
            pred = np.asarray(model.classes_)[best[:, 1]]
            near = [model.subjects_.tolist()[i] if i >= 0 else None for i in best[:, 0]]
            self._folds[key] = (pred, np.asarray(near, dtype=object))
            if all((f, m, train, s) in self._folds for s in self.rows if s not in train):
                del self._models[(f, m, train)]  # every subject it can test has been scored
        return self._folds[key]

    def select(
        self, subjects: Sequence[Hashable], candidates: Sequence[tuple[str, str]] | None = None
    ) -> Selection:
        """Leave-one-subject-out over `subjects` (and their takes only) for every candidate
        (default: the grid's)."""
        order = list(self.grid.candidates() if candidates is None else candidates)
        subjects = list(subjects)
        if len(subjects) < 2:
            raise ValueError(f"subjects: a selection needs >= 2 subjects, got {subjects}")
        everyone = frozenset(subjects)
        n = sum(len(self.rows[s]) for s in subjects)
        scores: dict[tuple[str, str], float] = {}
        skipped: dict[tuple[str, str], str] = {}
        for f, m in order:
            correct = 0
            try:
                for q in subjects:
                    pred, _ = self.fold(f, m, everyone - {q}, q)
                    correct += sum(p == self.labels[k] for p, k in zip(pred.tolist(), self.rows[q]))
            except ValueError as e:
                skipped[(f, m)] = str(e)
                continue
            scores[(f, m)] = correct / n
        if not scores:
            reasons = "; ".join(f"{f}/{m}: {why}" for (f, m), why in list(skipped.items())[:2])
            raise ValueError(f"select: no candidate could be fitted ({reasons})")
        rank = {c: k for k, c in enumerate(order)}
        f, m = max(scores, key=lambda c: (scores[c], -rank[c]))
        spec = self.spec(f)
        return Selection(
            f, m, spec, _normalizer(self.grid.features[f][1], spec), dict(self.grid.methods[m]),
            scores[(f, m)], n, subjects, scores, skipped,
        )  # fmt: skip


def _cache(motions: Sequence[Motion] | FeatureCache) -> FeatureCache:
    return motions if isinstance(motions, FeatureCache) else FeatureCache(motions)


def select(
    motions: Sequence[Motion] | FeatureCache,
    subjects: Sequence[Hashable],
    labels: Sequence[Hashable],
    grid: Grid | None = None,
) -> Selection:
    """Choose the feature setting and the method by leave-one-subject-out on these takes.

    Every candidate of `grid` is scored by leave-one-subject-out over the given takes (each
    subject's takes recognized by a model of the others', its normalizer fitted on those); the
    best accuracy wins, ties going to the earlier entry of the grid.

    Parameters
    ----------
    motions : sequence of Motion, or FeatureCache
        The training takes (a :class:`~.takes.FeatureCache` of them keeps its vectors).
    subjects, labels : sequence of hashable, one per take
        Who performed each take (>= 2 subjects) and its action.
    grid : Grid, optional
        The candidates (default :data:`GRID`).

    Returns
    -------
    Selection
        The choice, its inner accuracy and every candidate's.
    """
    grid = GRID if grid is None else grid
    search = _Search(_cache(motions), subjects, labels, grid)
    return search.select(list(search.rows))


@dataclass
class NestedFold:
    """One outer fold of :func:`nested_leave_one_subject_out`."""

    subject: Any
    selection: Selection
    correct: int
    queries: int


@dataclass
class NestedResult(LOSOResult):
    """:class:`LOSOResult` of :func:`nested_leave_one_subject_out`, with each fold's choice.

    Attributes
    ----------
    folds : list of NestedFold
        Per outer subject: the selection made without it, and its outer hits and queries.
    """

    folds: list[NestedFold] = field(default_factory=list)

    @property
    def inner_accuracy(self) -> float:
        """The folds' inner accuracies of their choices, weighted by their outer queries."""
        n = sum(f.queries for f in self.folds)
        return sum(f.selection.inner_accuracy * f.queries for f in self.folds) / n if n else 0.0

    @property
    def kept(self) -> float:
        """Outer accuracy / inner accuracy: how much of what the selection promised held."""
        inner = self.inner_accuracy
        return self.accuracy / inner if inner > 0 else 0.0

    def choices(self) -> dict[tuple[str, str], list]:
        """(feature setting, method) -> the outer subjects whose folds chose it."""
        out: dict[tuple[str, str], list] = {}
        for f in self.folds:
            out.setdefault((f.selection.features, f.selection.method), []).append(f.subject)
        return out


def nested_leave_one_subject_out(
    motions: Sequence[Motion] | FeatureCache,
    subjects: Sequence[Hashable],
    labels: Sequence[Hashable],
    grid: Grid | None = None,
    progress: bool = False,
) -> NestedResult:
    """Leave-one-subject-out of the whole selection: :func:`select` inside every outer fold.

    For each subject p, :func:`select` chooses the candidate on the other subjects' takes only
    (an inner leave-one-subject-out over them), and the choice, fitted on those takes, recognizes
    p's. The outer test subject never reaches the selection; the outer accuracy estimates what
    ``--features auto --method auto`` does for a new person.

    Parameters
    ----------
    motions, subjects, labels, grid
        As in :func:`select`; at least 3 subjects (the inner folds need 2).
    progress : bool, optional
        Print one line per outer fold (its choice) on stderr.

    Returns
    -------
    NestedResult
        A :class:`LOSOResult` (accuracy, confusion, classes, predictions) with ``folds``,
        ``inner_accuracy`` and ``kept``.
    """
    grid = GRID if grid is None else grid
    return _nested(_Search(_cache(motions), subjects, labels, grid), progress=progress)


def _nested(
    search: _Search, candidates: Sequence[tuple[str, str]] | None = None, progress: bool = False
) -> NestedResult:
    """:func:`nested_leave_one_subject_out` over `search`'s takes and the given candidates (a
    part of its grid: runs over several parts share the fitted models)."""
    import sys

    people = list(search.rows)
    if len(people) < 3:
        raise ValueError(f"subjects: nested selection needs >= 3 subjects, got {people}")
    classes = _label_array(_unique_sorted(search.labels))
    ci = {c: k for k, c in enumerate(classes.tolist())}
    confusion = np.zeros((len(classes), len(classes)), dtype=np.int64)
    predictions: list[Prediction] = []
    folds: list[NestedFold] = []
    for p in people:
        others = [s for s in people if s != p]
        choice = search.select(others, candidates)
        pred, near = search.fold(choice.features, choice.method, frozenset(others), p)
        truth = [search.labels[k] for k in search.rows[p]]
        for t, y, ns in zip(truth, pred.tolist(), near.tolist()):
            confusion[ci[t], ci[y]] += 1
            predictions.append(Prediction(p, t, y, ns))
        hits = sum(t == y for t, y in zip(truth, pred.tolist()))
        folds.append(NestedFold(p, choice, hits, len(truth)))
        if progress:
            print(f"outer {p}: {hits}/{len(truth)} with {choice.describe()}", file=sys.stderr)
    total = int(confusion.sum())
    accuracy = float(np.trace(confusion)) / total if total else 0.0
    return NestedResult(accuracy, confusion, classes, predictions, folds=folds)


class AutoRecognizer(ClassifierMixin, BaseEstimator):
    """A recognizer of motions that chooses its features and method on its training takes.

    :meth:`fit` runs :func:`select` (leave-one-subject-out over the training subjects for every
    candidate of `grid`), then fits the chosen :class:`MotionRecognizer` on all training takes.

    Parameters
    ----------
    grid : Grid, optional
        The candidates (default :data:`GRID`).

    Attributes
    ----------
    selection_ : Selection
        The choice and its inner accuracy.
    spec_ : FeatureSpec
        The chosen feature setting (queries are featurized with it).
    recognizer_ : MotionRecognizer
        The chosen method fitted on the training takes' features.
    classes_ : ndarray
        Sorted unique action labels.

    Examples
    --------
    >>> model = AutoRecognizer().fit(motions, labels, subjects=subjects)  # doctest: +SKIP
    >>> model.selection_.describe(), model.predict(new_motions)          # doctest: +SKIP
    """

    def __init__(self, grid: Grid | None = None) -> None:
        self.grid = grid

    def fit(
        self, X: Sequence[Motion] | FeatureCache, y: Sequence[Hashable], *,
        subjects: Sequence[Hashable],
    ) -> AutoRecognizer:  # fmt: skip
        """Select on the takes `X` (motions) with actions `y` by `subjects`, then fit.

        Returns
        -------
        AutoRecognizer
            ``self``.
        """
        cache = _cache(X)
        self.selection_ = select(cache, subjects, y, self.grid)
        self.spec_ = self.selection_.spec
        self.recognizer_ = self.selection_.recognizer().fit(
            cache.vectors(self.spec_), list(y), subjects=list(subjects)
        )
        self.classes_ = self.recognizer_.classes_
        return self

    def _vectors(self, X: Sequence[Motion] | FeatureCache) -> np.ndarray:
        check_is_fitted(self, "recognizer_")
        return _cache(X).vectors(self.spec_)

    def predict(self, X: Sequence[Motion] | FeatureCache) -> np.ndarray:
        """The recognized action of each motion (entries of ``classes_``)."""
        return self.recognizer_.predict(self._vectors(X))

    def predict_subject(self, X: Sequence[Motion] | FeatureCache) -> np.ndarray:
        """The training subject each motion is most like (see :class:`MotionRecognizer`)."""
        return self.recognizer_.predict_subject(self._vectors(X))


def grid_for(features: str, method: str, grid: Grid | None = None) -> Grid:
    """The grid of a command line's ``--features`` and ``--method``: ``"auto"`` keeps every
    entry of `grid` (default :data:`GRID`), a preset or method name is the only candidate."""
    grid = GRID if grid is None else grid
    feats = dict(grid.features)
    if features != "auto":
        if features not in FEATURE_PRESETS:
            raise ValueError(
                f"features: expected 'auto' or one of {sorted(FEATURE_PRESETS)}, got {features!r}"
            )
        feats = {features: FEATURE_PRESETS[features]}
    methods = dict(grid.methods) if method == "auto" else {method: {"method": method}}
    return Grid(feats, methods)


def describe_nested(res: NestedResult) -> list[str]:
    """Lines of a report: the nested accuracy, the choices, and how much inner accuracy held."""
    n = len(res.predictions)
    k = int(np.trace(res.confusion))
    lo, hi = wilson_interval(k, n)
    lines = [
        f"nested leave-one-subject-out accuracy {100 * res.accuracy:.1f}% ({k}/{n}; 95% CI "
        f"{100 * lo:.1f}-{100 * hi:.1f}, Wilson); the folds' inner accuracy "
        f"{100 * res.inner_accuracy:.1f}%, of which the outer test kept {100 * res.kept:.1f}%"
    ]
    for (f, m), who in res.choices().items():
        lines.append(f"  chosen: features {f}, method {m} (outer folds {', '.join(map(str, who))})")
    return lines

