"""A corpus's takes as motions, read once, and their features, computed once per setting.

:func:`~mocaptensor.corpus.load_corpus` reads the files and turns them into the vectors of one
:class:`~mocaptensor.features.FeatureSpec`. Choosing the features (:mod:`.selection`) needs the
vectors of many settings for the same takes, and cross-corpus evaluation (:mod:`.cross_corpus`)
needs them for two corpora: :class:`Takes` holds the motions with their subjects and labels,
:class:`FeatureCache` the vectors of every setting asked for, each take featurized once per
setting however many folds use it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..corpus import (
    BANDAI_CONTENTS,
    BANDAI_PATTERN,
    BANDAI_STYLES,
    _default_root,
    _plan,
    _read_motion,
)
from ..features import FeatureSpec, extraction, feature_matrix, feature_names
from ..mocap.motion import Motion

__all__ = ["FeatureCache", "Takes", "named_takes", "read_takes"]


@dataclass
class Takes:
    """Labelled motions: one entry per take.

    Attributes
    ----------
    motions : list of Motion
    subjects, labels : list of str
        Who performed each take, and its action (or style).
    paths : list of str
        Source file of each take ("" for motions not read from a file).
    """

    motions: list[Motion]
    subjects: list[str]
    labels: list[str]
    paths: list[str]

    def __post_init__(self) -> None:
        n = len(self.motions)
        if not (len(self.subjects) == len(self.labels) == n) or self.paths and len(self.paths) != n:
            raise ValueError(
                f"takes: {n} motions but {len(self.subjects)} subjects, {len(self.labels)} "
                f"labels and {len(self.paths)} paths"
            )
        if not self.paths:
            self.paths = [""] * n

    def __len__(self) -> int:
        return len(self.motions)

    def subset(self, subjects: Sequence[str]) -> Takes:
        """The takes of the given subjects (ValueError naming any subject without takes)."""
        unknown = [s for s in subjects if s not in set(self.subjects)]
        if unknown:
            raise ValueError(
                f"subjects: {unknown} not in the corpus (it has {sorted(set(self.subjects))})"
            )
        keep = [k for k, s in enumerate(self.subjects) if s in set(subjects)]
        return Takes(
            [self.motions[k] for k in keep],
            [self.subjects[k] for k in keep],
            [self.labels[k] for k in keep],
            [self.paths[k] for k in keep],
        )


def read_takes(
    folder: str | os.PathLike,
    pattern: str | None = None,
    index_csv: str | os.PathLike | None = None,
    subjects: Sequence[str] | None = None,
    actions: Sequence[str] | None = None,
    asf: str | None = None,
    frame_rate: float = 120.0,
) -> Takes:
    """The takes of a folder, found as :func:`~mocaptensor.corpus.load_corpus` finds them.

    Parameters are those of :func:`~mocaptensor.corpus.load_corpus` (without the features);
    takes are sorted by path. Unlike a corpus, the takes need not fill every (subject, action)
    cell (the tensor methods' fits check that).
    """
    folder = Path(folder)
    # the files and their labels as a corpus plans them (no features: the spec is not used)
    entries = _plan(folder, pattern, index_csv, None, "mean", subjects, actions, asf).entries
    if not entries:
        raise ValueError(f"{folder}: no take of the subjects and actions asked for")
    skeletons: dict = {}
    return Takes(
        [_read_motion(e["path"], e.get("asf"), frame_rate, skeletons) for e in entries],
        [e["subject"] for e in entries],
        [e["action"] for e in entries],
        [str(e["path"]) for e in entries],
    )


def named_takes(name: str, root: str | os.PathLike | None = None) -> Takes:
    """The takes of ``"hdm05"`` (hdm05_subset) or ``"bandai"`` (bandai_dataset1, subjects
    = contents, labels = styles), as :func:`~mocaptensor.corpus.load_hdm05` and
    :func:`~mocaptensor.corpus.load_bandai` choose them."""
    if name == "hdm05":
        base = _default_root(root, "hdm05_subset")
        return read_takes(base, index_csv=base / "index.csv")
    if name == "bandai":
        base = _default_root(root, "bandai_dataset1")
        return read_takes(
            base,
            pattern=BANDAI_PATTERN,
            subjects=BANDAI_CONTENTS,
            actions=BANDAI_STYLES,
        )
    raise ValueError(f"name: expected 'hdm05' or 'bandai', got {name!r}")


class FeatureCache:
    """The feature vectors of fixed takes, computed once per :class:`FeatureSpec`.

    Parameters
    ----------
    motions : sequence of Motion
        The takes (every fold of a selection indexes into them).

    Notes
    -----
    With ``phase="xcorr"`` or ``"dtw"`` every take is aligned to the first take (as in
    :func:`~mocaptensor.corpus.load_corpus`), which then belongs to every fold's features.
    """

    def __init__(self, motions: Sequence[Motion]) -> None:
        if len(motions) == 0:
            raise ValueError("motions: expected at least one take, got none")
        self.motions = list(motions)
        self._vectors: dict[FeatureSpec, np.ndarray] = {}
        self._names: dict[FeatureSpec, list[str]] = {}

    def __len__(self) -> int:
        return len(self.motions)

    def names(self, spec: FeatureSpec) -> list[str]:
        """Feature names of the takes under `spec` (those of the first take)."""
        if spec not in self._names:
            self._names[spec] = feature_names(self.motions[0], spec)
        return self._names[spec]

    def vectors(self, spec: FeatureSpec) -> np.ndarray:
        """(K, T) float64: the feature vector of every take under `spec` (computed once).

        Raises
        ------
        ValueError
            When two takes have different channels (the take's index and both lengths).
        """
        x = self._vectors.get(spec)
        if x is None:
            rows = self._summaries(spec) if spec.summary is not None else None
            if rows is None:
                reference = None
                if spec.phase in ("xcorr", "dtw"):
                    plain = dataclasses.replace(spec, phase=None, summary=None)
                    reference = feature_matrix(self.motions[0], plain)
                rows = [feature_matrix(m, spec, reference).ravel() for m in self.motions]
            for k, r in enumerate(rows):
                if r.shape != rows[0].shape:
                    raise ValueError(
                        f"motions[{k}]: {r.shape[0]} features, motions[0] has "
                        f"{rows[0].shape[0]}: channels do not match"
                    )
            x = self._vectors[spec] = np.ascontiguousarray(np.stack(rows))
        return x

    def _summaries(self, spec: FeatureSpec) -> list[np.ndarray] | None:
        """The summaries of `spec` from the cached trajectories of its phase-free,
        summary-free setting (a summary is taken from the resampled frames before any phase
        alignment, so they share those frames), or None where the first take's summary computed
        directly differs (then the caller featurizes every take)."""
        summary = getattr(extraction, "_summary", None)  # the summary of resampled frames
        if summary is None:  # renamed: every setting is featurized directly
            return None
        if spec.cycles is not None:  # its frames span the cropped clip, not the take's duration
            return None
        trajectory = dataclasses.replace(spec, summary=None, phase=None)
        first = feature_matrix(self.motions[0], spec)
        try:
            frames = self.vectors(trajectory)
            rows = [
                summary(f.reshape(spec.n_frames, -1), spec, m.duration).ravel()
                for f, m in zip(frames, self.motions)
            ]
        except (TypeError, ValueError):  # a summary this shortcut does not know
            return None
        if rows[0].shape != first.ravel().shape or not np.allclose(
            rows[0], first.ravel(), rtol=1e-12, atol=1e-12
        ):
            return None
        return rows
