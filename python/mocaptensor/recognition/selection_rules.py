"""How a selection turns the candidates' inner scores into a choice (``Grid.rule``).

With a few training subjects the inner leave-one-subject-out accuracies of good candidates differ
by less than one query, so taking the single best one is a coin toss between near-equals
(docs/results.md). The rules here read more of the inner folds than their hit count:

``"accuracy"``
    the candidate of best inner accuracy, ties to the earlier grid entry (the first rule);
``"margin"``
    the same, ties broken by the larger mean inner margin (below), then grid order;
``"vote-tie"``
    a soft vote of every candidate tied at the best inner accuracy;
``"vote-1se"``
    a soft vote of every candidate whose inner accuracy is within one standard error
    ``sqrt(a (1 - a) / n)`` of the best one ``a`` (n inner queries): the one-standard-error
    rule of model selection, applied as an average rather than as a pick;
``"vote-all"``
    a soft vote of every candidate that could be fitted (no selection at all).

A **soft vote** averages the candidates' :func:`standardized` action scores and names the action
of the least mean. Scores of different methods (residuals, squared distances, ``-log p``) have
different scales, so each query's row of N action scores is standardized over the actions
(``(s - mean) / std``), which makes every candidate's vote one unit of spread per query. The
**margin** of a query is ``min over wrong actions of z - z of its true action`` (positive when
recognized): how far it was from being missed, the smoother criterion behind the tie-break.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..features.subject_centering import center_by_prediction

if TYPE_CHECKING:
    from ..features import FeatureSpec
    from ..mocap.motion import Motion
    from .estimator import MotionRecognizer
    from .takes import FeatureCache

__all__ = ["RULES", "Committee", "margins", "members", "soft_vote", "standardized"]

#: Names of the selection rules (module docstring).
RULES = ("accuracy", "margin", "vote-tie", "vote-1se", "vote-all")

Candidate = tuple[str, str]


def check_rule(rule: str) -> str:
    """`rule`, or ValueError naming it."""
    if rule not in RULES:
        raise ValueError(f"rule: expected one of {list(RULES)}, got {rule!r}")
    return rule


def standardized(scores: np.ndarray) -> np.ndarray:
    """(Q, N) action scores (smallest best) standardized per query over the actions.

    Each row becomes ``(s - mean) / std`` over its finite entries (0 where they are all equal);
    a non-finite entry (an action the model does not know) becomes the row's largest value, so
    that it never wins a vote.
    """
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim != 2:
        raise ValueError(f"scores: expected shape (Q, N), got {s.shape}")
    finite = np.isfinite(s)
    count = finite.sum(axis=1, keepdims=True)
    x = np.where(finite, s, 0.0)
    mean = x.sum(axis=1, keepdims=True) / np.maximum(count, 1)
    dev = np.where(finite, s - mean, 0.0)
    sd = np.sqrt((dev * dev).sum(axis=1, keepdims=True) / np.maximum(count, 1))
    z = np.divide(dev, sd, out=np.zeros_like(dev), where=sd > 0)
    worst = np.where(finite, z, -np.inf).max(axis=1, keepdims=True)
    return np.asarray(np.where(finite, z, np.where(count > 0, worst, 0.0)))


def margins(z: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(Q,) ``min_{a != y} z[a] - z[y]`` of standardized scores `z` (Q, N) and true indices y."""
    z = np.asarray(z, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.int64)
    rows = np.arange(z.shape[0])
    other = z.copy()
    other[rows, truth] = np.inf
    return np.asarray(other.min(axis=1) - z[rows, truth])


def soft_vote(zs: Sequence[np.ndarray]) -> np.ndarray:
    """(Q,) class indices: the argmin of the mean of the standardized scores `zs` (ties: the
    smaller index). The mean is summed in the given order, so it is deterministic."""
    if not zs:
        raise ValueError("zs: a vote needs at least one candidate")
    total = np.zeros_like(np.asarray(zs[0], dtype=np.float64))
    for z in zs:
        total = total + np.asarray(z, dtype=np.float64)
    return np.asarray(np.argmin(total / len(zs), axis=1))


def members(
    rule: str,
    accuracy: Mapping[Candidate, float],
    margin: Mapping[Candidate, float],
    order: Sequence[Hashable],
    n: int,
) -> list[Candidate]:
    """The candidates `rule` keeps, best first (by accuracy, then grid `order`).

    Parameters
    ----------
    rule : str
        One of :data:`RULES`.
    accuracy, margin : mapping of candidate to float
        Inner accuracy and mean inner margin of every fitted candidate.
    order : sequence
        The grid order (it breaks ties).
    n : int
        Inner queries behind each accuracy.

    Returns
    -------
    list of candidates
        One for ``"accuracy"`` and ``"margin"``, the voters otherwise.
    """
    check_rule(rule)
    rank = {c: k for k, c in enumerate(order)}
    fitted = sorted(accuracy, key=lambda c: (-accuracy[c], rank[c]))
    if not fitted:
        raise ValueError("accuracy: no candidate to choose from")
    best = accuracy[fitted[0]]
    if rule == "accuracy":
        return fitted[:1]
    if rule == "margin":
        return [min(fitted, key=lambda c: (-accuracy[c], -margin[c], rank[c]))]
    if rule == "vote-all":
        return fitted
    tolerance = 0.0 if rule == "vote-tie" else float(np.sqrt(best * (1.0 - best) / n))
    # a candidate exactly one SE below must not be lost to rounding of k / n
    return [c for c in fitted if accuracy[c] >= best - tolerance - 1e-12]


def aligned(scores: np.ndarray, model_classes: Sequence[Hashable], index: Mapping) -> np.ndarray:
    """(Q, N) `scores` of a model's classes moved to the columns ``index[label]`` of all N
    classes (``len(index)``), +inf for the classes the model does not know."""
    out = np.full((scores.shape[0], len(index)), np.inf)
    out[:, [index[c] for c in model_classes]] = scores
    return out


def answers_of(rec: MotionRecognizer) -> Callable[[np.ndarray], np.ndarray]:
    """The fitted `rec` as :func:`~mocaptensor.features.subject_centering.center_by_prediction`
    reads it: vectors -> indices into ``rec.classes_`` of the recognized actions."""
    return lambda V: rec._best(V)[1][:, 1]


class Committee:
    """A fitted choice: one recognizer, or the soft vote of several (:meth:`Selection.fit`).

    Parameters
    ----------
    fitted : list of (FeatureSpec, MotionRecognizer)
        Each member's feature setting and its recognizer fitted on that setting's vectors.
    classes : ndarray, shape (N,)
        Sorted unique labels of the training takes (``classes_``).
    means : list of (ndarray or None), optional
        Per member fitted on vectors centred per subject
        (:func:`~mocaptensor.features.subject_centering.center_by_subject`), the action means
        of those vectors in its ``classes_`` order; None for the others (default: all None).
    """

    def __init__(
        self, fitted: list[tuple[FeatureSpec, MotionRecognizer]], classes: np.ndarray,
        means: Sequence[np.ndarray | None] | None = None,
    ) -> None:  # fmt: skip
        if not fitted:
            raise ValueError("fitted: a committee needs at least one member")
        self.fitted = fitted
        self.classes_ = classes
        self.means = [None] * len(fitted) if means is None else list(means)
        if len(self.means) != len(fitted):
            raise ValueError(f"means: expected {len(fitted)} entries, got {len(self.means)}")

    def __setstate__(self, state: dict) -> None:
        """A committee pickled before ``means`` existed: without centred members it loads as
        it was; with one (an earlier version kept only ``centred``) it cannot be used."""
        if "means" not in state:
            if any(state.pop("centred", None) or ()):
                raise ValueError(
                    "Committee: pickled by an earlier version with a member centred per subject, "
                    "whose action means were not stored; fit it again"
                )
            state["means"] = [None] * len(state["fitted"])
        self.__dict__.update(state)

    @property
    def centred(self) -> list[bool]:
        """Per member, whether it centres each subject's takes."""
        return [m is not None for m in self.means]

    def vectors(
        self, k: int, cache: FeatureCache, subjects: Sequence[Hashable] | None
    ) -> np.ndarray:  # fmt: skip
        """Member `k`'s input: the takes' vectors under its setting; where it is centred, each
        subject's takes centred on the offset its answers refine
        (:func:`~mocaptensor.features.subject_centering.center_by_prediction`)."""
        X = cache.vectors(self.fitted[k][0])
        means = self.means[k]
        if means is None:
            return X
        if subjects is None:
            raise ValueError(
                "subjects: this recognizer centres each person's takes on their offset (a "
                "'.../centred' feature setting), so predict needs subjects=, the performer of "
                "each query (the queries of one person are recognized together)"
            )
        return center_by_prediction(X, subjects, means, answers_of(self.fitted[k][1]))

    def predict(
        self, X: Sequence[Motion] | FeatureCache, subjects: Sequence[Hashable] | None = None
    ) -> np.ndarray:  # fmt: skip
        """The recognized action of each motion: its one member's answer, or the vote.
        `subjects` (the performer of each motion) is needed where a member is centred."""
        from .takes import FeatureCache

        cache = X if isinstance(X, FeatureCache) else FeatureCache(X)
        if subjects is not None and len(subjects) != len(cache):
            raise ValueError(f"subjects: expected one entry per motion ({len(cache)}), got "
                             f"{len(subjects)}")  # fmt: skip
        if len(self.fitted) == 1:
            return self.fitted[0][1].predict(self.vectors(0, cache, subjects))
        index = {c: k for k, c in enumerate(self.classes_.tolist())}
        zs = [standardized(aligned(rec.action_scores(self.vectors(k, cache, subjects)),
                                   rec.classes_.tolist(), index))
              for k, (_, rec) in enumerate(self.fitted)]  # fmt: skip
        return np.asarray(self.classes_[soft_vote(zs)])
