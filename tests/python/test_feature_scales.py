"""Features at every scale (issue 14.2): a skeleton and its motion scaled by 1e-300 ... 1e300.

Every length of a motion (offsets, end sites, root translation) is multiplied by one factor.
The angle representations do not depend on the lengths at all, and the joint positions are
divided by the total bone length: so every feature of the scaled motion must equal the
unscaled one's (1e-12 relative to the largest feature), for every representation and summary.
Where a length cannot be represented (not finite), the positions are a ValueError naming it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _helpers import SMALL_AMC, SMALL_ASF, SMALL_BVH

from mocaptensor.features import FeatureSpec, features
from mocaptensor.mocap.asfamc import read_asf_amc
from mocaptensor.mocap.bvh import read_bvh
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.mocap.motion import Motion, channel_kind

SCALES = (1e-300, 1e-150, 1e-20, 1.0, 1e20, 1e150, 1e300)
REPRESENTATIONS = ("euler", "sincos", "rotvec", "quaternion", "positions")
SUMMARIES = (None, "stats", "stats+velocity")


def scaled(motion: Motion, s: float) -> Motion:
    """`motion` with every length times s: offsets, end sites and the position channels."""
    sk = motion.skeleton
    joints = [dataclasses.replace(j, offset=j.offset * s, end_sites=[e * s for e in j.end_sites])
              for j in sk.joints]  # fmt: skip
    frames = motion.frames.copy()
    for c, name in enumerate(motion.channels):
        if channel_kind(name.rsplit(".", 1)[1])[0] in ("position", "length"):
            frames[:, c] *= s
    return Motion(motion.channels, frames, motion.frame_rate,
                  dataclasses.replace(sk, joints=joints), motion.source)  # fmt: skip


@pytest.fixture(scope="module")
def motions(tmp_path_factory):
    """A synthesized walk (a full skeleton, 64 frames), the small BVH and the small ASF/AMC."""
    folder = tmp_path_factory.mktemp("feature-scales")
    (folder / "small.bvh").write_text(SMALL_BVH)
    (folder / "small.asf").write_text(SMALL_ASF)
    (folder / "small.amc").write_text(SMALL_AMC)
    walk = synthesize_gait_corpus(1, n_frames=64)[0][2]
    return {
        "walk": walk,
        "bvh": read_bvh(folder / "small.bvh"),
        "asf": read_asf_amc(folder / "small.asf", folder / "small.amc"),
    }


def _spec(representation: str, summary: str | None, heading: str | None = "mean") -> FeatureSpec:
    return FeatureSpec(n_frames=16, representation=representation, summary=summary,
                       heading=heading)  # fmt: skip


def _kind_columns(motion: Motion, kind: str) -> list[int]:
    names = [n.rsplit(".", 1)[1] for n in motion.channels]
    return [c for c, n in enumerate(names) if channel_kind(n)[0] == kind]


def test_the_scaled_motion_is_scaled(motions):
    """The helper scales what the test claims: positions grow by s, angles stay."""
    walk = motions["walk"]
    pos, big = walk.positions(), scaled(walk, 1e20).positions()
    assert np.max(np.abs(big - 1e20 * pos)) <= 1e-12 * 1e20 * np.max(np.abs(pos))
    rot = _kind_columns(walk, "rotation")
    assert rot and np.array_equal(scaled(walk, 1e20).frames[:, rot], walk.frames[:, rot])


@pytest.mark.parametrize("name", ["walk", "bvh", "asf"])
@pytest.mark.parametrize("representation", REPRESENTATIONS)
@pytest.mark.parametrize("summary", SUMMARIES)
def test_features_do_not_depend_on_the_scale(motions, name, representation, summary):
    # the small BVH's root turns about one axis only: no heading to remove
    motion = motions[name]
    spec = _spec(representation, summary, None if name == "bvh" else "mean")
    ref = features(motion, spec)
    assert np.all(np.isfinite(ref)) and np.max(np.abs(ref)) > 0
    for s in SCALES:
        got = features(scaled(motion, s), spec)
        assert got.shape == ref.shape
        assert np.all(np.isfinite(got)), f"scale {s:g}: non-finite features"
        err = np.max(np.abs(got - ref)) / np.max(np.abs(ref))
        assert err <= 1e-12, f"{name} {representation} {summary} scale {s:g}: rel. error {err:.3g}"


@pytest.mark.parametrize("representation", REPRESENTATIONS)
def test_positions_past_float64_are_a_value_error(motions, representation):
    """Lengths that overflow float64 (1e300 * 1e10): the positions name them; the angles,
    which do not use lengths, are unchanged."""
    walk, spec = motions["walk"], _spec(representation, "stats")
    with np.errstate(over="ignore"):
        broken = scaled(scaled(walk, 1e300), 1e10)
    assert not np.all(np.isfinite(broken.skeleton.joints[1].offset))
    if representation == "positions":
        with pytest.raises(ValueError, match=r"positions: .*not finite.*out of float64's range"):
            features(broken, spec)
    else:
        assert np.array_equal(features(broken, spec), features(walk, spec))


def test_bones_below_the_resolution_of_the_translation_are_a_value_error(motions):
    """Bones 1e-300 against a root translation of about 1e300: the bones are 0 at float64's
    resolution of the translation; a ValueError, not zero or NaN features."""
    walk = motions["walk"]
    tiny = scaled(walk, 1e-300)
    cols = _kind_columns(walk, "position")
    assert cols
    frames = tiny.frames.copy()
    frames[:, cols] = walk.frames[:, cols] * 1e300 + 1e300
    far = tiny.with_frames(frames)
    with pytest.raises(ValueError, match="zero total length"):
        features(far, _spec("positions", None))
