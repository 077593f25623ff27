"""Body-size normalization of joint positions: ``FeatureSpec(body_size="bones" | "height")``
(issue 16, point 2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mocaptensor.features import FeatureSpec, feature_channels, feature_matrix
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.mocap.motion import Motion

_P = {"n_frames": 20, "representation": "positions"}


@pytest.fixture(scope="module")
def walk():
    return synthesize_gait_corpus(n_people=1, emotions=("sad",), n_frames=60, seed=4)[0][2]


def _chain_height(motion):
    """NumPy: the bones' length from the head to a foot of the synthetic figure (the joints
    highest and lowest on average), from its offsets (bone lengths do not change in a take)."""
    sk = motion.skeleton
    names = ["Head", "Neck", "Spine", "LeftUpLeg", "LeftLeg", "LeftFoot"]  # Hips: the meeting
    mean_up = motion.positions()[:, :, 1].mean(axis=0)
    assert sk.joints[int(np.argmax(mean_up))].name == "Head"
    assert sk.joints[int(np.argmin(mean_up))].name in ("LeftFoot", "RightFoot")
    return sum(float(np.linalg.norm(sk.joints[sk.joint_names.index(n)].offset)) for n in names)


def _below(sk, hj):
    """`hj` and every joint under it (parents come before their children)."""
    out = [hj]
    for j, joint in enumerate(sk.joints):
        if joint.parent in out:
            out.append(j)
    return out


def _bone_length(motion):
    return sum(float(np.linalg.norm(j.offset)) for j in motion.skeleton.joints if j.parent >= 0)


def _resized(motion, factor, leg=1.0):
    """The take with every length times `factor` (the legs' offsets times `leg` more)."""
    sk = motion.skeleton
    joints = []
    for j in sk.joints:
        f = factor * (leg if any(s in j.name.lower() for s in ("leg", "foot", "knee")) else 1.0)
        joints.append(dataclasses.replace(j, offset=j.offset * f,
                                          end_sites=[e * f for e in j.end_sites]))  # fmt: skip
    frames = motion.frames.copy()
    pos = [c for c, n in enumerate(motion.channels) if "position" in n]
    frames[:, pos] *= factor
    return Motion(motion.channels, frames, motion.frame_rate, dataclasses.replace(sk, joints=joints))


def test_height_is_the_head_to_foot_chain(walk):
    """height features = bones features x total bone length / the head-to-foot chain, both
    computed independently here."""
    bones = feature_matrix(walk, FeatureSpec(**_P))
    height = feature_matrix(walk, FeatureSpec(**_P, body_size="height"))
    ratio = _bone_length(walk) / _chain_height(walk)
    assert 1.5 < ratio < 10  # a figure's bones add up to a few times its height
    np.testing.assert_allclose(height, bones * ratio, rtol=1e-12, atol=1e-15)
    combined = FeatureSpec(n_frames=20, representation="quaternion+positions", body_size="height")
    by_name = dict(zip(feature_channels(walk, combined), feature_matrix(walk, combined).T))
    for name, col in zip(feature_channels(walk, FeatureSpec(**_P)), height.T):
        np.testing.assert_allclose(by_name[name], col, rtol=0, atol=1e-14)


@pytest.mark.parametrize("body_size", ["bones", "height"])
def test_either_size_takes_out_a_uniform_scale(walk, body_size):
    spec = FeatureSpec(**_P, body_size=body_size)
    np.testing.assert_allclose(feature_matrix(_resized(walk, 1.7), spec),
                               feature_matrix(walk, spec), rtol=1e-12, atol=1e-14)  # fmt: skip


def test_longer_legs_change_the_height_as_they_do_the_body(walk):
    """Legs 20% longer: a taller person. Over the height, the upper body's positions shrink by
    the height's growth exactly (the rest height is measured, not assumed)."""
    spec = FeatureSpec(**_P, body_size="height")
    tall = _resized(walk, 1.0, leg=1.2)
    grow = _chain_height(tall) / _chain_height(walk)
    assert grow > 1.05
    names = feature_channels(walk, spec)
    upper = [k for k, n in enumerate(names)
             if not any(s in n.lower() for s in ("leg", "foot", "knee"))]  # fmt: skip
    assert upper
    np.testing.assert_allclose(feature_matrix(tall, spec)[:, upper] * grow,
                               feature_matrix(walk, spec)[:, upper], rtol=1e-10, atol=1e-14)  # fmt: skip


def test_on_the_real_corpora_the_chain_runs_from_head_to_foot():
    """bandai_dataset1's BVH has its offsets along x (the pose comes from the rotation and
    position channels; every channel zero is no standing pose) and hdm05's ASF stands in its
    rest pose: on both the chain found runs from the head to a foot."""
    import mocaptensor as mt
    from mocaptensor.features.extraction import _chain_height, _unit_geometry
    from mocaptensor.features.heading import ancestors, heading_joint

    root = mt.corpus.data_root()
    if root is None:
        pytest.skip("no real corpora (MOCAPTENSOR_DATA)")
    files = {"bandai": sorted((root / "bandai_dataset1" / "data").glob("*.bvh"))[:1],
             "hdm05": sorted((root / "hdm05_subset" / "test" / "3").glob("HDM_mm_*.amc"))[:1]}
    if not all(files.values()):
        pytest.skip("bandai_dataset1 or hdm05_subset not found")
    motions = [mt.read_bvh(files["bandai"][0]),
               mt.read_asf_amc(files["hdm05"][0].parent / "HDM_mm.asf", files["hdm05"][0])]
    for motion in motions:
        sk = motion.skeleton
        pos = _unit_geometry(motion).positions()
        hj = heading_joint(motion, FeatureSpec())
        body = _below(sk, hj)
        mean_up = pos[:, body, 1].mean(axis=0)
        top, bottom = sk.joints[body[int(np.argmax(mean_up))]].name, sk.joints[
            body[int(np.argmin(mean_up))]].name  # fmt: skip
        assert "head" in top.lower() and any(s in bottom.lower() for s in ("toe", "foot")), (
            top, bottom)
        # the chain between the two, walked here from both ends to their first common joint
        a, b = [body[int(np.argmax(mean_up))]], [body[int(np.argmin(mean_up))]]
        while a[-1] != -1:
            a.append(sk.joints[a[-1]].parent)
        while b[-1] not in a:
            b.append(sk.joints[b[-1]].parent)
        meet = a.index(b[-1])
        path = a[:meet] + b[:-1]
        ref = sum(float(np.linalg.norm(pos[0, j] - pos[0, sk.joints[j].parent])) for j in path)
        assert _chain_height(sk, pos, 1, ancestors(sk, hj)) == pytest.approx(ref, rel=1e-12)
        assert 1.5 < _bone_length(motion) / ref < 10


def test_a_zero_chain_or_a_bad_name_is_an_error(walk):
    sk = walk.skeleton
    flat = [dataclasses.replace(j, offset=np.zeros(3), end_sites=[]) for j in sk.joints]
    point = Motion(walk.channels, walk.frames, walk.frame_rate, dataclasses.replace(sk, joints=flat))
    with pytest.raises(ValueError, match="chain from its highest to its lowest joint"):
        feature_matrix(point, FeatureSpec(**_P, body_size="height"))
    with pytest.raises(ValueError, match="zero total length"):
        feature_matrix(point, FeatureSpec(**_P))
    with pytest.raises(ValueError, match="body_size must be one of"):
        FeatureSpec(body_size="weight")


def test_a_frame_that_is_not_finite_or_a_lone_joint_is_a_clear_error(walk):
    frames = walk.frames.copy()
    frames[7, 4] = np.nan
    for representation in ("positions", "quaternion", "quaternion+positions", "euler"):
        with pytest.raises(ValueError, match=r"frame 7, channel '[^']+': nan is not a finite"):
            feature_matrix(walk.with_frames(frames), FeatureSpec(representation=representation))
    sk = walk.skeleton
    lone = dataclasses.replace(sk, joints=[dataclasses.replace(sk.joints[0])])
    one = Motion(lone.channel_names, walk.frames[:, : len(lone.channel_names)], 60.0, lone)
    feature_matrix(one, FeatureSpec(representation="quaternion"))  # its rotation: fine
    with pytest.raises(ValueError, match="a skeleton of one joint has no body"):
        feature_matrix(one, FeatureSpec(representation="quaternion+positions"))
