"""The combined representation (``FeatureSpec(representation="quaternion+positions")``) and its
block weights in :class:`FeatureNormalizer` (issue 16, point 2)."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.features import (
    FeatureNormalizer,
    FeatureSpec,
    feature_channels,
    feature_matrix,
    features,
)
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.recognition.takes import FeatureCache

COMBINED = "quaternion+positions"
_SUMMARY = {"n_frames": 32, "representation": COMBINED, "summary": "stats+velocity"}


@pytest.fixture(scope="module")
def walks():
    return [m for _, _, m in synthesize_gait_corpus(n_people=3, emotions=("happy", "sad"),
                                                    n_frames=80, seed=11)]  # fmt: skip


def _by_name(motion, spec):
    """{channel name: its column of feature_matrix(motion, spec)}."""
    m = feature_matrix(motion, spec)
    return dict(zip(feature_channels(motion, spec), m.T))


def test_each_joint_gives_its_quaternion_then_its_position(walks):
    spec = FeatureSpec(n_frames=20, representation=COMBINED)
    names = feature_channels(walks[0], spec)
    joints = [j.name for j in walks[0].skeleton.joints]
    assert len(names) == 7 * len(joints)
    for k, joint in enumerate(joints):
        expect = [f"{joint}.quat_{a}" for a in "wxyz"] + [f"{joint}.pos_{a}" for a in "xyz"]
        assert names[7 * k : 7 * k + 7] == expect
    assert feature_matrix(walks[0], spec).shape == (20, 7 * len(joints))


@pytest.mark.parametrize("extra", [{}, {"heading": "per_frame"}, {"heading": None},
                                   {"summary": "stats+velocity", "pyramid": 2}])  # fmt: skip
def test_values_are_those_of_the_two_representations(walks, extra):
    """Every channel equals the same channel of ``"quaternion"`` or of ``"positions"`` (the
    joints they leave out: the heading joint's position is 0)."""
    base = {"n_frames": 24, **extra}
    both = _by_name(walks[1], FeatureSpec(**base, representation=COMBINED))
    quat = _by_name(walks[1], FeatureSpec(**base, representation="quaternion"))
    pos = _by_name(walks[1], FeatureSpec(**base, representation="positions"))
    compared = 0
    for name, col in both.items():
        ref = quat.get(name, pos.get(name))
        if ref is None:  # only the trunk's positions: the heading joint and its ancestors
            assert ".pos_" in name
            continue
        np.testing.assert_allclose(col, ref, rtol=0, atol=1e-14, err_msg=name)
        compared += 1
    assert compared == len(quat) + len(pos)
    heading = walks[1].skeleton.joints[0].name  # the synthetic figure's root
    for a in "xyz":
        assert np.all(both[f"{heading}.pos_{a}"] == 0.0)


def test_include_and_exclude_select_whole_joints(walks):
    joints = [j.name for j in walks[0].skeleton.joints]
    keep = joints[2:5]
    spec = FeatureSpec(n_frames=8, representation=COMBINED, include=tuple(keep),
                       exclude=(keep[1],))  # fmt: skip
    names = feature_channels(walks[0], spec)
    assert [n.split(".")[0] for n in names[::7]] == [keep[0], keep[2]]
    assert len(names) == 14
    with pytest.raises(ValueError, match="selects no joint"):
        features(walks[0], FeatureSpec(representation=COMBINED, include=("no-such-joint",)))


def test_cached_summaries_equal_the_direct_computation(walks):
    spec = FeatureSpec(**_SUMMARY)
    cached = FeatureCache(walks).vectors(spec)
    direct = np.stack([features(m, spec) for m in walks])
    np.testing.assert_allclose(cached, direct, rtol=0, atol=1e-13)


def _reference_weights(z, share):
    """NumPy: the block weights that give the positions block `share` of the z-scored energy."""
    energy = np.mean(z**2, axis=0)  # per channel: 1 where active, 0 where constant
    pos = np.arange(z.shape[1]) % 7 >= 4
    w = np.ones(z.shape[1])
    w[pos] = np.sqrt(share * energy.sum() / energy[pos].sum())
    w[~pos] = np.sqrt((1 - share) * energy.sum() / energy[~pos].sum())
    return w


@pytest.mark.parametrize("share", [0.5, 0.2, 0.85])
def test_block_weights_give_each_block_its_share(walks, share):
    spec = FeatureSpec(n_frames=16, representation=COMBINED, position_share=share)
    X = np.stack([features(m, spec) for m in walks])
    norm = FeatureNormalizer(spec).fit(X)
    Z = norm.transform(X).reshape(len(walks), 16, -1).reshape(-1, norm.mean_.size)
    pos = np.arange(Z.shape[1]) % 7 >= 4
    energy = np.mean(Z**2, axis=0)
    assert energy[pos].sum() / energy.sum() == pytest.approx(share, rel=1e-12)
    # against the plain z-score weighted by the NumPy reference
    plain = FeatureNormalizer(spec).fit(X)  # the same statistics, then without weights
    plain.weight_ = np.ones_like(plain.weight_)
    z = plain.transform(X).reshape(-1, norm.mean_.size)
    np.testing.assert_allclose(norm.weight_, _reference_weights(z, share), rtol=1e-12)
    assert not np.all(norm.weight_ == 1.0)
    assert np.all(norm.weight_[~norm.active_ & pos] == norm.weight_[pos][0])


def test_other_representations_are_unweighted(walks):
    spec = FeatureSpec(n_frames=16, representation="quaternion")
    X = np.stack([features(m, spec) for m in walks])
    norm = FeatureNormalizer(spec).fit(X)
    assert np.all(norm.weight_ == 1.0)
    inv = np.where(norm.active_, 1 / np.where(norm.active_, norm.scale_, 1), 0)
    R = X.reshape(len(walks), 16, -1)
    np.testing.assert_allclose(norm.transform(X), ((R - norm.mean_) * inv).reshape(X.shape))


def test_a_bad_share_or_layout_is_an_error():
    for bad in (0, 1, 1.5, -0.1, "half", None, True, float("nan")):
        with pytest.raises(ValueError, match="position_share must be a number in"):
            FeatureSpec(representation=COMBINED, position_share=bad)
    spec = FeatureSpec(n_frames=4, representation=COMBINED)
    with pytest.raises(ValueError, match="7 channels per joint, got 6 channels"):
        FeatureNormalizer(spec).fit(np.random.default_rng(0).normal(size=(5, 4 * 6)))


def test_joints_without_or_with_few_rotations_on_hdm05():
    """HDM05's ASF has joints without a degree of freedom (lhipjoint: an identity quaternion,
    constant, so inactive after the z-score) and with one or two (knees, wrists): their
    quaternions are those of ``"quaternion"``."""
    root = mt.corpus.data_root()
    folder = None if root is None else pathlib.Path(root) / "hdm05_subset" / "test" / "3"
    if folder is None or not folder.is_dir():
        pytest.skip("hdm05_subset not found (MOCAPTENSOR_DATA); the synthetic tests cover the rest")
    amc = sorted(folder.glob("HDM_mm_*.amc"))[0]
    motion = mt.read_asf_amc(folder / "HDM_mm.asf", amc)
    both = _by_name(motion, FeatureSpec(n_frames=16, representation=COMBINED))
    quat = _by_name(motion, FeatureSpec(n_frames=16, representation="quaternion"))
    for a, v in zip("wxyz", (1.0, 0.0, 0.0, 0.0)):
        assert np.all(both[f"lhipjoint.quat_{a}"] == v)
    assert "lhipjoint.quat_w" not in quat and "ltibia.quat_w" in quat
    for name, col in quat.items():
        np.testing.assert_allclose(both[name], col, rtol=0, atol=1e-14, err_msg=name)


def _bandai_take():
    root = mt.corpus.data_root()
    files = [] if root is None else sorted((root / "bandai_dataset1" / "data").glob("*.bvh"))
    if not files:
        pytest.skip("bandai_dataset1 not found (MOCAPTENSOR_DATA)")
    return mt.read_bvh(files[0])


@pytest.mark.parametrize("representation", [COMBINED, "positions"])
@pytest.mark.parametrize("body_size", ["bones", "height"])
def test_where_the_body_stands_changes_nothing(representation, body_size):
    """bandai's BVH has a root on the floor (joint_Root) above the heading joint (Hips, whose
    position channels place the body in the room): moving the body across the room changes
    no feature, neither through that root's position nor through the body's size."""
    motion = _bandai_take()
    frames = motion.frames.copy()
    for c, name in enumerate(motion.channels):
        if name.startswith("Hips.") and name.endswith("position"):
            frames[:, c] += {"X": 1000.0, "Y": 0.0, "Z": -700.0}[name.split(".")[1][0]]
    moved = motion.with_frames(frames)
    spec = FeatureSpec(n_frames=16, representation=representation, body_size=body_size)
    assert not any(n.startswith("joint_Root.") for n in feature_channels(motion, spec))
    np.testing.assert_allclose(feature_matrix(moved, spec), feature_matrix(motion, spec),
                               rtol=0, atol=1e-12)  # fmt: skip


def test_a_normalizer_pickled_before_block_weights_gets_weight_one(walks):
    import pickle

    spec = FeatureSpec(n_frames=8, representation="quaternion")
    X = np.stack([features(m, spec) for m in walks])
    norm = FeatureNormalizer(spec).fit(X)
    state = dict(norm.__dict__)
    del state["weight_"]  # as one fitted by the release before weight_ was added
    old = FeatureNormalizer.__new__(FeatureNormalizer)
    old.__setstate__(state)
    np.testing.assert_array_equal(old.weight_, np.ones(norm.mean_.size))
    np.testing.assert_array_equal(old.transform(X), norm.transform(X))
    again = pickle.loads(pickle.dumps(norm))
    np.testing.assert_array_equal(again.weight_, norm.weight_)
