"""Named feature settings for recognition (``mocaptensor evaluate --features NAME``).

``"paper"``
    The paper's representation: joint angles (Euler, radians) x frames, resampled to
    :class:`~mocaptensor.features.FeatureSpec`'s default number of frames, no normalization.
``"recognition"``
    Chosen by nested leave-one-subject-out on the two shared real corpora (hdm05_subset and
    bandai_dataset1; the grid and the per-fold choices are in ``docs/results.md``): unit
    quaternions of the joint rotations, summarized over time by per-channel mean, standard
    deviation and RMS velocity (``summary="stats+velocity"``, 32 frames before summarizing),
    z-scored per channel with each training set's statistics
    (:class:`~mocaptensor.features.FeatureNormalizer`). Both corpora's nested folds chose the
    summary and the normalization; Bandai's chose quaternions, HDM05's joint positions (with
    quaternions second, 95% instead of 99.7%), so quaternions are the one setting good on both.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from .normalization import FeatureNormalizer
from .spec import FeatureSpec

__all__ = ["FEATURE_PRESETS", "preset"]

#: name -> (FeatureSpec keyword arguments, whether to z-score per channel)
FEATURE_PRESETS: dict[str, tuple[dict[str, Any], bool]] = {
    "paper": ({}, False),
    "recognition": (
        {"n_frames": 32, "representation": "quaternion", "summary": "stats+velocity"},
        True,
    ),
}


def preset(name: str, **overrides: Any) -> tuple[FeatureSpec, FeatureNormalizer | None]:
    """The FeatureSpec of a named preset (fields in ``overrides`` replaced) and its
    normalizer (unfitted) or None.

    >>> spec, norm = preset("recognition")
    >>> spec.representation, spec.summary, norm is not None
    ('quaternion', 'stats+velocity', True)
    """
    if name not in FEATURE_PRESETS:
        raise ValueError(f"preset: expected one of {sorted(FEATURE_PRESETS)}, got {name!r}")
    kwargs, normalize = FEATURE_PRESETS[name]
    spec = replace(FeatureSpec(**kwargs), **overrides)
    return spec, (FeatureNormalizer(spec) if normalize else None)
