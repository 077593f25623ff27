"""The candidates of a selection (``--features auto --method auto``): :class:`Grid`, :data:`GRID`.

A grid is one table: feature settings (:class:`~mocaptensor.features.FeatureSpec` fields and the
normalization: raw, z-scored per channel, or centred per subject and z-scored) and methods
(:class:`~.estimator.MotionRecognizer` parameters), with the rule that turns their inner scores
into a choice (:mod:`.selection_rules`). Adding a feature option or a method is one line of
:data:`GRID`. :mod:`.selection` scores the candidates; this module only says what they are.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..features import FeatureNormalizer, FeatureSpec
from ..features.presets import FEATURE_PRESETS
from .estimator import MotionRecognizer
from .selection_rules import check_rule

__all__ = ["GRID", "Grid"]


def _normalizer(entry: Any, spec: FeatureSpec) -> Any:
    """The unfitted normalizer of a grid entry's second field."""
    if entry is True or _centred(entry):
        return FeatureNormalizer(spec)
    if entry is False or entry is None:
        return None
    return entry


def _centred(entry: Any) -> bool:
    """Whether a grid entry's second field centres each subject's takes (``"subject"``)."""
    return isinstance(entry, str) and entry == "subject"


@dataclass(frozen=True)
class Grid:
    """Candidates of a selection.

    Attributes
    ----------
    features : mapping of str to (dict, bool, "subject" or transformer)
        Setting name -> (:class:`FeatureSpec` keyword arguments, normalization): True z-scores
        per channel with each training set's statistics (:class:`FeatureNormalizer`), False
        does not; ``"subject"`` first centres every subject's takes on that subject's offset
        (the training side by the additive fit with its labels,
        :func:`~mocaptensor.features.subject_centering.center_by_subject`; a person to recognize
        on the offset its answers refine, ``center_by_prediction``, so a person's queries are
        recognized together, see :meth:`AutoRecognizer.predict`), then z-scores; an unfitted
        transformer (``fit(X)``, ``transform(X)``) is used as given.
    methods : mapping of str to dict
        Method name -> :class:`MotionRecognizer` keyword arguments (``method`` among them).
    rule : str, optional
        How the inner scores make the choice, one of :data:`~.selection_rules.RULES`
        (default ``"accuracy"``: the single best candidate, ties to the earlier entry).
    """

    features: Mapping[str, tuple[dict[str, Any], Any]]
    methods: Mapping[str, dict[str, Any]]
    rule: str = "accuracy"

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
            norm = entry[1]
            if not (norm is None or isinstance(norm, bool) or _centred(norm) or (
                    hasattr(norm, "fit") and hasattr(norm, "transform"))):  # fmt: skip
                raise ValueError(
                    f"grid.features[{name!r}]: normalization must be True, False, None, "
                    f"'subject' or a transformer (fit, transform), got {norm!r}"
                )
        for name, params in self.methods.items():
            MotionRecognizer(**params)._check_params()
        check_rule(self.rule)

    def restrict(
        self, features: Sequence[str] | None = None, methods: Sequence[str] | None = None
    ) -> Grid:
        """This grid with only the named feature settings and methods (None: all)."""
        return Grid(
            _pick(self.features, features, "features"), _pick(self.methods, methods, "methods"),
            self.rule,
        )  # fmt: skip

    def without_centring(self) -> Grid:
        """This grid without the settings that centre each subject (``"subject"``): for
        queries of unknown performers, recognized one at a time."""
        keep = {f: e for f, e in self.features.items() if not _centred(e[1])}
        if not keep:
            raise ValueError("grid: every feature setting centres each subject; queries of "
                             "unknown performers need one that does not")  # fmt: skip
        return Grid(keep, self.methods, self.rule)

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

#: The candidates of ``--features auto --method auto`` and their rule: the soft vote of the
#: candidates within one standard error of the best inner accuracy (``"vote-1se"``). The best
#: of them, and the single choice of rule ``"accuracy"``, is the earliest among equals (feature
#: settings first, then methods), so the settings that held on both shared corpora come first.
#: Every z-scored setting also comes centred per subject (``.../centred``, normalization
#: ``"subject"``: :mod:`~mocaptensor.features.subject_centering`), which recognizes a person's
#: queries together. Under nested leave-one-subject-out (docs/results.md) these 85 candidates
#: give 100.0% on hdm05_subset and 84.2% on bandai_dataset1 (the single best: 98.3% and
#: 85.5%); without the centred settings 100.0% and 77.0%.
#: Angle trajectories (Euler, quaternion) are left out: in the nested runs of docs/results.md no
#: fold chose them, and with T in the thousands they took most of the selection's time; a line
#: such as ``"quaternion/trajectory/z": ({**_T, "representation": _Q}, True)`` adds them back.
_SETTINGS: dict[str, tuple[dict[str, Any], Any]] = {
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
}
GRID = Grid(
    features={**_SETTINGS, **{f"{f}/centred": (kwargs, "subject")
                              for f, (kwargs, z) in _SETTINGS.items() if z is True}},
    methods={
        "multilinear": {"method": "multilinear"},
        "nearest": {"method": "nearest"},
        "pca": {"method": "pca"},
        "invariant": {"method": "invariant"},
        "discriminant": {"method": "discriminant"},
    },
    rule="vote-1se",
)
