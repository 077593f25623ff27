"""Choosing the feature setting and the method inside the training data (``--features auto``).

:data:`GRID` (:mod:`.grid`) is the one table of candidates: feature settings (:class:`FeatureSpec`
fields and their normalization: raw, z-scored per channel, or centred per subject and z-scored)
and methods (:class:`MotionRecognizer` parameters, a method of
:data:`~mocaptensor.recognition.METHODS`). This module re-exports it and :class:`Grid`.

:func:`select` scores every (feature setting, method) pair by leave-one-subject-out over the
subjects it is given and makes the choice by the grid's rule (:mod:`.selection_rules`: the best
candidate, or a soft vote of the candidates within one standard error of the best), returned as
a :class:`Selection` (the choice, its inner accuracy and every candidate's). :func:`nested_leave_one_subject_out` is the honest estimate of that whole
procedure: for each outer subject p, :func:`select` runs on the other subjects only, and p's takes
are recognized with its choice, so the outer test subject never influences the selection.
:class:`AutoRecognizer` is the same as an estimator over motions.

Speed: the takes are featurized once per feature setting (:class:`~.takes.FeatureCache`), every
model runs in the C library, and a search keeps each fitted model by its training subjects, so
that a nested run fits the model of all subjects but p and q once for the outer folds p and q.
"""

from __future__ import annotations

import copy
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from ..features import FeatureSpec
from ..features.presets import FEATURE_PRESETS
from ..features.subject_centering import action_means, center_by_prediction, center_by_subject
from ..mocap.motion import Motion
from .estimator import MotionRecognizer, _label_array, _unique_sorted
from .grid import GRID, Grid, _centred, _normalizer
from .selection_rules import (
    Committee,
    aligned,
    answers_of,
    check_rule,
    margins,
    members,
    soft_vote,
    standardized,
)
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
    members : list of (str, str)
        The candidates the choice consists of, best first: ``[(features, method)]`` for a
        single choice, the voters of a soft vote (``features``, ``method``: its best one).
    rule : str
        The rule that made the choice (:data:`~.selection_rules.RULES`).
    margins : dict of (str, str) to float
        Mean inner margin of every candidate that could be fitted.

    For a vote, ``inner_accuracy`` is the vote's own leave-one-subject-out accuracy over
    `subjects` (its members' inner folds averaged).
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
    members: list[tuple[str, str]] = field(default_factory=list)
    rule: str = "accuracy"
    margins: dict[tuple[str, str], float] = field(default_factory=dict)
    grid: Grid | None = None

    @property
    def voters(self) -> list[tuple[str, str]]:
        """``members``, or ``[(features, method)]`` where none were recorded."""
        return list(self.members) or [(self.features, self.method)]

    def recognizer(self) -> MotionRecognizer:
        """An unfitted :class:`MotionRecognizer` of the chosen method and normalizer (a single
        choice; a vote of several candidates is fitted by :meth:`fit`)."""
        if len(self.voters) > 1 or self.centred:
            why = (f"a vote of {len(self.voters)} candidates" if len(self.voters) > 1 else
                   f"features {self.features!r} centre each subject's takes, so it")  # fmt: skip
            raise ValueError(
                f"selection: {why} has no single recognizer; "
                "use Selection.fit(takes, labels, subjects)"
            )
        return MotionRecognizer(**self.params, normalizer=copy.deepcopy(self.normalizer))

    def fit(
        self, motions: Sequence[Motion] | FeatureCache, labels: Sequence[Hashable],
        subjects: Sequence[Hashable],
    ) -> Committee:  # fmt: skip
        """Every member fitted on these takes (:class:`~.selection_rules.Committee`); a member
        whose setting centres each subject (``"subject"``) is fitted on centred vectors."""
        cache = _cache(motions)
        fitted, means = [], []
        for f, m in self.voters:
            if self.grid is None or (f, m) == (self.features, self.method):
                spec, norm, params = self.spec, self.normalizer, self.params
            else:
                spec = FeatureSpec(**self.grid.features[f][0])
                norm, params = _normalizer(self.grid.features[f][1], spec), self.grid.methods[m]
            model = MotionRecognizer(**params, normalizer=copy.deepcopy(norm))
            X = cache.vectors(spec)
            X = center_by_subject(X, list(subjects), list(labels)) if self._centres(f) else X
            fitted.append((spec, model.fit(X, list(labels), subjects=list(subjects))))
            means.append(action_means(X, list(labels), model.classes_.tolist())
                         if self._centres(f) else None)  # fmt: skip
        return Committee(fitted, _label_array(_unique_sorted(labels)), means)

    def _centres(self, f: str) -> bool:
        return self.grid is not None and _centred(self.grid.features[f][1])

    @property
    def centred(self) -> bool:
        """Whether a member centres each subject's takes: its queries then need their
        subjects (:meth:`~.selection_rules.Committee.predict`)."""
        return any(self._centres(f) for f, _ in self.voters)

    def describe(self) -> str:
        """One line: the choice and its inner accuracy with its Wilson interval."""
        k = round(self.inner_accuracy * self.inner_queries)
        lo, hi = wilson_interval(k, self.inner_queries)
        vote = len(self.voters)
        head = (f"soft vote of {vote} candidates ({self.rule}), best features {self.features}, "
                f"method {self.method}" if vote > 1 else
                f"features {self.features}, method {self.method}")  # fmt: skip
        return (
            f"{head}: inner leave-one-subject-out "
            f"{100 * self.inner_accuracy:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] "
            f"({k}/{self.inner_queries}, {len(self.subjects)} subjects, "
            f"{len(self.scores)} candidates)"
        )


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
        self.classes = _label_array(_unique_sorted(self.labels))
        self.index = {c: k for k, c in enumerate(self.classes.tolist())}
        self.truth = np.array([self.index[c] for c in self.labels], dtype=np.int64)
        self._models: dict[tuple, MotionRecognizer | str] = {}
        self._folds: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._z: dict[tuple, np.ndarray] = {}  # standardized action scores of every fold
        self._means: dict[tuple, np.ndarray] = {}  # (f, train) -> its centred action means

    def spec(self, f: str) -> FeatureSpec:
        return FeatureSpec(**self.grid.features[f][0])

    def training(self, f: str, train: frozenset) -> tuple[np.ndarray, np.ndarray]:
        """(rows, vectors) of the takes of `train` under setting `f`; centred per subject where
        `f` says so, by the additive model fitted on these takes and their labels only (so no
        fold's training side sees a subject outside it)."""
        rows = self._train_rows(train)
        X = self.cache.vectors(self.spec(f))[rows]
        if _centred(self.grid.features[f][1]):
            X = center_by_subject(X, [self.subjects[k] for k in rows],
                                  [self.labels[k] for k in rows])  # fmt: skip
        return rows, X

    def _uncentrable(self, f: str, subjects: Sequence[Hashable]) -> str | None:
        """Why setting `f` cannot use these subjects' takes (one of them has a single take and
        `f` centres each subject), or None."""
        if not _centred(self.grid.features[f][1]):
            return None
        lone = [s for s in subjects if len(self.rows[s]) < 2]
        return (f"subjects: subject {lone[0]!r} has 1 take; setting {f!r} centres each "
                "subject's takes on its offset, which needs at least 2"
                ) if lone else None  # fmt: skip

    def _train_rows(self, train: frozenset) -> np.ndarray:
        return np.sort(np.concatenate([self.rows[s] for s in train]))

    def model(self, f: str, m: str, train: frozenset) -> MotionRecognizer | str:
        """The candidate fitted on the takes of `train`, or why it cannot be."""
        key = (f, m, train)
        why = self._uncentrable(f, sorted(train, key=str))
        if why is not None:
            return why
        if key not in self._models:
            spec = self.spec(f)
            rows, X = self.training(f, train)
            rec = MotionRecognizer(**self.grid.methods[m], normalizer=_normalizer(
                self.grid.features[f][1], spec))  # fmt: skip
            try:
                labels = [self.labels[k] for k in rows]
                rec.fit(X, labels, subjects=[self.subjects[k] for k in rows])
                self._models[key] = rec
                if _centred(self.grid.features[f][1]) and (f, train) not in self._means:
                    # the refinement's action means: the same for every method of (f, train)
                    self._means[(f, train)] = action_means(X, labels, rec.classes_.tolist())
            except ValueError as e:  # e.g. a tensor method and a missing (subject, action) cell
                self._models[key] = str(e)
        return self._models[key]

    def _queries(
        self, f: str, model: MotionRecognizer, train: frozenset, test: Hashable
    ) -> np.ndarray:  # fmt: skip
        """`test`'s vectors as `model` sees them: centred with the offset its answers refine
        where `f` centres (as :class:`Committee` does for new people), else as they are."""
        queries = self.cache.vectors(self.spec(f))[self.rows[test]]
        if not _centred(self.grid.features[f][1]):
            return queries
        why = self._uncentrable(f, [test])
        if why is not None:
            raise ValueError(why)
        return center_by_prediction(queries, [test] * len(queries), self._means[(f, train)],
                                    answers_of(model))  # fmt: skip

    def fold(
        self, f: str, m: str, train: frozenset, test: Hashable
    ) -> tuple[np.ndarray, np.ndarray]:
        """(predicted labels, nearest subjects) of `test`'s takes by the model of `train`."""
        key = (f, m, train, test)
        if key not in self._folds:
            model = self.model(f, m, train)
            if isinstance(model, str):
                raise ValueError(model)
            X = self._queries(f, model, train, test)
            raw, best = model._best(X)
            pred = np.asarray(model.classes_)[best[:, 1]]
            near = [model.subjects_.tolist()[i] if i >= 0 else None for i in best[:, 0]]
            self._folds[key] = (pred, np.asarray(near, dtype=object))
            actions = model._adapter.action_scores(raw, model)
            self._z[key] = standardized(aligned(actions, model.classes_.tolist(), self.index))
            if all((f, m, train, s) in self._folds for s in self.rows if s not in train):
                del self._models[(f, m, train)]  # every subject it can test has been scored
        return self._folds[key]

    def zscores(self, f: str, m: str, train: frozenset, test: Hashable) -> np.ndarray:
        """(Q, N) standardized action scores of `test`'s takes by the model of `train`
        (columns: ``self.classes``); computed with :meth:`fold`."""
        self.fold(f, m, train, test)
        return self._z[(f, m, train, test)]

    def vote(self, voters: Sequence[tuple[str, str]], train: frozenset, test: Hashable
             ) -> np.ndarray:  # fmt: skip
        """(Q,) predicted labels of `test`'s takes: one voter's, or the soft vote of all."""
        if len(voters) == 1:
            return self.fold(*voters[0], train, test)[0]
        return np.asarray(self.classes[soft_vote([self.zscores(f, m, train, test)
                                                  for f, m in voters])])  # fmt: skip

    def select(
        self, subjects: Sequence[Hashable], candidates: Sequence[tuple[str, str]] | None = None,
        rule: str | None = None,
    ) -> Selection:  # fmt: skip
        """Leave-one-subject-out over `subjects` (and their takes only) for every candidate
        (default: the grid's), the choice made by `rule` (default: the grid's)."""
        rule = check_rule(self.grid.rule if rule is None else rule)
        order = list(self.grid.candidates() if candidates is None else candidates)
        subjects = list(subjects)
        if len(subjects) < 2:
            raise ValueError(f"subjects: a selection needs >= 2 subjects, got {subjects}")
        everyone = frozenset(subjects)
        n = sum(len(self.rows[s]) for s in subjects)
        scores: dict[tuple[str, str], float] = {}
        margin: dict[tuple[str, str], float] = {}
        skipped: dict[tuple[str, str], str] = {}
        for f, m in order:
            correct, sides = 0, []
            try:
                for q in subjects:
                    pred, _ = self.fold(f, m, everyone - {q}, q)
                    correct += sum(p == self.labels[k] for p, k in zip(pred.tolist(), self.rows[q]))
                    sides.append(margins(self.zscores(f, m, everyone - {q}, q),
                                         self.truth[self.rows[q]]))  # fmt: skip
            except ValueError as e:
                skipped[(f, m)] = str(e)
                continue
            scores[(f, m)] = correct / n
            margin[(f, m)] = float(np.mean(np.concatenate(sides)))
        if not scores:
            reasons = "; ".join(f"{f}/{m}: {why}" for (f, m), why in list(skipped.items())[:2])
            raise ValueError(f"select: no candidate could be fitted ({reasons})")
        voters = members(rule, scores, margin, order, n)
        f, m = voters[0]
        inner = scores[(f, m)]
        if len(voters) > 1:  # the vote's own leave-one-subject-out over these subjects
            hits = sum(int(np.sum(self.vote(voters, everyone - {q}, q) == self.classes[
                self.truth[self.rows[q]]])) for q in subjects)  # fmt: skip
            inner = hits / n
        spec = self.spec(f)
        return Selection(
            f, m, spec, _normalizer(self.grid.features[f][1], spec), dict(self.grid.methods[m]),
            inner, n, subjects, scores, skipped, voters, rule, margin, self.grid,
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
    grid's rule (:mod:`~.selection_rules`) makes the choice from those folds: the best accuracy
    (ties: the earlier entry of the grid), or a soft vote of the candidates near the best.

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
        The choice, its inner accuracy and every candidate's (a vote's inner accuracy is the
        vote's own, see :class:`Selection`).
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
    search: _Search, candidates: Sequence[tuple[str, str]] | None = None, progress: bool = False,
    rule: str | None = None,
) -> NestedResult:  # fmt: skip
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
        cands = [c for c in (search.grid.candidates() if candidates is None else candidates)
                 if search._uncentrable(c[0], [p]) is None]  # p cannot be centred: not those
        choice = search.select(others, cands, rule)
        pred, near = search.fold(choice.features, choice.method, frozenset(others), p)
        pred = search.vote(choice.voters, frozenset(others), p)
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
    centring : bool, optional
        Keep the grid's settings that centre each subject's takes (default True). Such a
        choice recognizes a person's motions together and needs ``subjects=`` in
        :meth:`predict`; False leaves them out, for motions recognized one at a time.

    Attributes
    ----------
    selection_ : Selection
        The choice and its inner accuracy.
    spec_ : FeatureSpec
        The chosen feature setting (of the best member, for a vote).
    recognizer_ : MotionRecognizer
        The best member fitted on the training takes' features under ``spec_`` (centred per
        subject where ``selection_.centred``: then feed it through :meth:`predict`, which
        centres the queries, not raw vectors).
    committee_ : Committee
        Every member fitted (one, or the voters of a soft vote): it answers :meth:`predict`.
    classes_ : ndarray
        Sorted unique action labels.

    Examples
    --------
    >>> model = AutoRecognizer().fit(motions, labels, subjects=subjects)  # doctest: +SKIP
    >>> model.selection_.describe()                                     # doctest: +SKIP
    >>> model.predict(new_motions, subjects=their_performers)           # doctest: +SKIP
    >>> AutoRecognizer(centring=False).fit(motions, labels, subjects=subjects).predict(
    ...     [one_motion])                                               # doctest: +SKIP
    """

    def __init__(self, grid: Grid | None = None, centring: bool = True) -> None:
        self.grid = grid
        self.centring = centring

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
        grid = GRID if self.grid is None else self.grid
        self.selection_ = select(cache, subjects, y,
                                 grid if self.centring else grid.without_centring())  # fmt: skip
        self.committee_ = self.selection_.fit(cache, y, subjects)
        self.spec_, self.recognizer_ = self.committee_.fitted[0]
        self.classes_ = self.committee_.classes_
        return self

    def predict(
        self, X: Sequence[Motion] | FeatureCache, *, subjects: Sequence[Hashable] | None = None
    ) -> np.ndarray:  # fmt: skip
        """The recognized action of each motion (entries of ``classes_``).

        `subjects` names the performer of each motion; it is needed when the choice centres
        each subject's takes (``selection_.centred``): each person's motions are then centred
        together, on the offset the answers refine (:mod:`~mocaptensor.features.subject_centering`).
        """
        check_is_fitted(self, "committee_")
        return self.committee_.predict(_cache(X), subjects)

    def score(
        self, X: Sequence[Motion] | FeatureCache, y: Sequence[Hashable], sample_weight: Any = None,
        *, subjects: Sequence[Hashable] | None = None,
    ) -> float:  # fmt: skip
        """Accuracy of :meth:`predict` on `X` against `y` (`subjects` as there)."""
        from sklearn.metrics import accuracy_score

        return float(accuracy_score(y, self.predict(X, subjects=subjects),
                                    sample_weight=sample_weight))  # fmt: skip

    def predict_subject(
        self, X: Sequence[Motion] | FeatureCache, *, subjects: Sequence[Hashable] | None = None
    ) -> np.ndarray:  # fmt: skip
        """The training subject each motion is most like, by the best member (see
        :class:`MotionRecognizer`; `subjects` as in :meth:`predict`; for a centred member the
        person's own offset is removed first, so this says little about who it is)."""
        check_is_fitted(self, "committee_")
        return self.recognizer_.predict_subject(self.committee_.vectors(0, _cache(X), subjects))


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
    return Grid(feats, methods, grid.rule)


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
    votes = [len(f.selection.voters) for f in res.folds]
    if max(votes, default=1) > 1:
        lines.append(f"  (rule {res.folds[0].selection.rule}: each fold's soft vote of "
                     f"{', '.join(map(str, votes))} candidates; chosen = the best of them)")
    return lines

