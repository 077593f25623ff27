"""One small adapter per recognition method: how it is built in C and what its answers mean.

:class:`~mocaptensor.recognition.MotionRecognizer` holds no ``if method == ...``: it looks the
method up in :data:`ADAPTERS` and asks the adapter. Each adapter says whether the method needs the
database tensor (``tensor``) or the training takes, builds its compiled model from the fitted
estimator (:meth:`Adapter.build`), and turns that model's answers into ``(scores, best)``, where
``best[:, 0]`` is the subject index (-1 where the method names none) and ``best[:, 1]`` the class
index (:meth:`Adapter.run`), and into one score per action (:meth:`Adapter.action_scores`).
Options are mapped to the C enums by :mod:`mocaptensor.options`; the C library checks the numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._core import Multilinear, Nearest, Recognizer
from ..options import CRITERIA, METHODS, PATHS, choose, ranks3
from .discriminant import DiscriminantModel
from .invariant import InvariantModel

if TYPE_CHECKING:
    from .estimator import MotionRecognizer

__all__ = ["ADAPTERS", "Adapter"]


class Adapter:
    """What :class:`MotionRecognizer` needs of a method (the base: the defaults)."""

    #: the method's name (an entry of mocaptensor.options.METHODS)
    name = ""
    #: True: built from the database tensor D (M, N, T); False: from the training takes (S, T)
    tensor = True
    #: True when :meth:`run` names a subject for every query
    names_subject = True

    def build(self, est: MotionRecognizer) -> Any:
        """The compiled model of fitted estimator `est`."""
        raise NotImplementedError

    def ranks(self, model: Any) -> tuple[int, ...]:
        """``ranks_`` of the fitted estimator."""
        return tuple(model.ranks)

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(raw scores, best (Q, 2) int64) of the queries q (Q, T)."""
        raise NotImplementedError

    def action_scores(self, scores: np.ndarray, est: MotionRecognizer) -> np.ndarray:
        """(Q, N): one score per action, smallest best (default: the scores already are)."""
        return scores

    def signatures(self, model: Any, q: np.ndarray) -> np.ndarray:
        """(Q, N, r1) person signatures per action; only the multilinear model has them."""
        raise ValueError(f"signatures: needs method='multilinear', not {self.name!r}")


class _Paper(Adapter):
    name = "paper"

    def build(self, est: MotionRecognizer) -> Any:
        return Recognizer(
            est.database_,
            choose(CRITERIA, est.criterion, "criterion"),
            choose(PATHS, est.path, "path"),
            float(est.floor),
            float(est.rank_tol),
        )

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        return model.recognize(q)

    def action_scores(self, scores: np.ndarray, est: MotionRecognizer) -> np.ndarray:
        return scores.min(axis=1)  # the best subject's cell of each action


def _multilinear(est: MotionRecognizer) -> Any:
    return Multilinear(
        est.database_, ranks3(est.ranks), float(est.rank_tol), float(est.ridge)
    )


class _Multilinear(Adapter):
    name = "multilinear"

    def build(self, est: MotionRecognizer) -> Any:
        return _multilinear(est)

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        residuals, _, best = model.recognize(q)
        return residuals, best

    def signatures(self, model: Any, q: np.ndarray) -> np.ndarray:
        return model.recognize(q)[1]


class _Projection(Adapter):
    name = "multilinear-projection"

    def build(self, est: MotionRecognizer) -> Any:
        return _multilinear(est)

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        action_sim, _, _, _, best = model.project(q)
        return 1.0 - action_sim, best


class _Samples(Adapter):
    """Nearest neighbour, nearest class mean and PCA: built from the training takes."""

    tensor = False

    def __init__(self, name: str, names_subject: bool = True) -> None:
        self.name = name
        self.names_subject = names_subject

    def build(self, est: MotionRecognizer) -> Any:
        return Nearest(
            est.samples_,
            est.sample_classes_,
            choose(METHODS, self.name, "method"),
            int(est.pca_rank or 0),
            float(est.pca_energy),
        )

    def ranks(self, model: Any) -> tuple[int, ...]:
        return (model.length,) if self.name == "pca" else ()

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        dist, near, label = model.classify(q)
        if self.names_subject and "sample_subjects_" in est.__dict__:  # fitted with subjects
            subj = est.sample_subjects_[near]
        else:
            subj = np.full(len(near), -1, dtype=np.int64)
        return dist, np.stack([subj, label], axis=1)

    def action_scores(self, scores: np.ndarray, est: MotionRecognizer) -> np.ndarray:
        if not self.names_subject:  # the class means: one prototype per class already
            return scores
        out = np.full((scores.shape[0], len(est.classes_)), np.inf)
        for c in range(len(est.classes_)):
            cols = est.sample_classes_ == c
            if np.any(cols):
                out[:, c] = scores[:, cols].min(axis=1)
        return out


class _PeopleAware(Adapter):
    """Person-invariant logistic regression, its nearest-mean variant, and the discriminant:
    NumPy models (:mod:`.invariant`, :mod:`.discriminant`) over every training take that use
    the takes' subjects to tell the person's variation from the action's."""

    tensor = False
    names_subject = False

    def __init__(self, name: str) -> None:
        self.name = name

    def build(self, est: MotionRecognizer) -> Any:
        if "sample_subjects_" not in est.__dict__:
            raise ValueError(
                f"subjects: method={self.name!r} needs the subject of every take (it separates "
                "the people's variation from the actions'); pass fit(X, y, subjects=...)"
            )
        args = (est.samples_, est.sample_classes_, est.sample_subjects_, len(est.classes_))
        if self.name == "discriminant":
            return DiscriminantModel(*args)
        return InvariantModel(*args, classifier="logistic" if self.name == "invariant" else "mean")

    def ranks(self, model: Any) -> tuple[int, ...]:
        return (model.rank,)

    def run(
        self, model: Any, est: MotionRecognizer, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        scores = model.scores(q)
        best = np.stack([np.full(len(q), -1, dtype=np.int64), scores.argmin(axis=1)], axis=1)
        return scores, best


#: method name -> its adapter: the compiled ones in the order of mocaptensor.options.METHODS
#: (the C enum), then the NumPy ones, which have no C enum
ADAPTERS: dict[str, Adapter] = {
    a.name: a
    for a in (
        _Paper(),
        _Multilinear(),
        _Projection(),
        _Samples("nearest"),
        _Samples("nearest-mean", names_subject=False),
        _Samples("pca"),
        _PeopleAware("invariant"),
        _PeopleAware("invariant-mean"),
        _PeopleAware("discriminant"),
    )
}
