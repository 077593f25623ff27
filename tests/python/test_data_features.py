"""Feature vectors: channel choice, resampling, unwrapping, heading removal, phase, representations."""

import dataclasses

import numpy as np
import pytest

from mocaptensor.features import (
    FeatureSpec,
    feature_channels,
    feature_matrix,
    feature_names,
    features,
    heading_angles,
)
from mocaptensor.motion import euler_to_matrix, matrix_to_euler, rotation_about
from mocaptensor.synth import synthesize_gait_corpus

N_ROT = 14 * 3  # synthetic figure: 14 joints with three rotation channels each


@pytest.fixture(scope="module")
def walk():
    return synthesize_gait_corpus(n_people=2, emotions=("happy",), n_frames=64, seed=3)[0][2]


def yaw_rotated(motion, angle):
    """The take turned by `angle` (radians) about the vertical (Y) through the origin."""
    f = motion.frames.copy()
    r = euler_to_matrix(np.radians(f[:, 3:6]), "ZXY", "intrinsic")
    f[:, 3:6] = np.degrees(matrix_to_euler(rotation_about(1, angle) @ r, "ZXY", "intrinsic"))
    f[:, 0:3] = f[:, 0:3] @ rotation_about(1, angle).T
    return motion.with_frames(f)


def test_lengths_and_names(walk):
    spec = FeatureSpec(n_frames=17)
    v = features(walk, spec)
    assert v.shape == (17 * N_ROT,) and v.dtype == np.float64
    names = feature_names(walk, spec)
    assert len(names) == v.size and names[0] == "Hips.Zrotation@0" and names[-1].endswith("@16")
    assert not any("position" in n for n in feature_channels(walk, FeatureSpec(positions=True)))
    m = feature_matrix(walk, spec)
    np.testing.assert_array_equal(m.ravel(), v)


def test_include_exclude(walk):
    spec = FeatureSpec(include=("LeftUpLeg", "Right*"), exclude=("*.Yrotation",))
    got = feature_channels(walk, spec)
    assert got == [
        "RightArm.Zrotation", "RightArm.Xrotation", "RightForeArm.Zrotation",
        "RightForeArm.Xrotation", "LeftUpLeg.Zrotation", "LeftUpLeg.Xrotation",
        "RightUpLeg.Zrotation", "RightUpLeg.Xrotation", "RightLeg.Zrotation",
        "RightLeg.Xrotation", "RightFoot.Zrotation", "RightFoot.Xrotation",
    ]  # fmt: skip
    with pytest.raises(ValueError, match="selects no channel"):
        features(walk, FeatureSpec(include=("Nothing",)))
    with pytest.raises(TypeError, match="tuple of patterns"):
        FeatureSpec(include="Hips")


def test_resampling_is_linear_in_normalized_time(walk):
    spec = FeatureSpec(n_frames=23, heading=None, include=("LeftLeg.Xrotation",))
    got = features(walk, spec)
    src = np.radians(walk.frames[:, walk.channel_index("LeftLeg.Xrotation")])
    want = np.interp(np.linspace(0, 1, 23), np.linspace(0, 1, walk.n_frames), src)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # Same number of frames: the identity.
    same = features(walk, dataclasses.replace(spec, n_frames=walk.n_frames))
    np.testing.assert_allclose(same, src, rtol=0, atol=1e-15)


def test_unwrap_along_time(walk):
    f = walk.frames.copy()
    c = walk.channel_index("Head.Yrotation")
    ramp = np.linspace(0.0, 3.0 * 360.0, walk.n_frames)  # three turns
    f[:, c] = (ramp + 180.0) % 360.0 - 180.0  # as a file would store it
    spec = FeatureSpec(heading=None, include=("Head.Yrotation",), n_frames=walk.n_frames)
    got = features(walk.with_frames(f), spec)
    assert np.all(np.diff(got) > 0)  # no jump back at +-180 degrees
    want = np.radians(ramp)
    want -= 2 * np.pi * np.round(want.mean() / (2 * np.pi))
    np.testing.assert_allclose(got, want, atol=1e-12)
    # Adding whole turns to the file's values changes nothing.
    f[:, c] += 720.0
    np.testing.assert_allclose(features(walk.with_frames(f), spec), got, atol=1e-12)


@pytest.mark.parametrize("heading", ["mean", "initial", "per_frame"])
def test_heading_removal_invariance(walk, heading):
    spec = FeatureSpec(heading=heading)
    base = features(walk, spec)
    for angle in (0.4, -2.0, np.pi):
        turned = yaw_rotated(walk, angle)
        shift = np.angle(np.exp(1j * (heading_angles(turned) - heading_angles(walk) - angle)))
        np.testing.assert_allclose(shift, 0.0, atol=1e-12)
        np.testing.assert_allclose(features(turned, spec), base, atol=1e-9)
    # Without heading removal the same rotation does change the features.
    plain = FeatureSpec(heading=None)
    assert np.abs(features(yaw_rotated(walk, 0.4), plain) - features(walk, plain)).max() > 0.1


def test_per_frame_heading_removal_flattens_yaw(walk):
    h = heading_angles(walk)
    assert np.ptp(h) > np.radians(3)  # the pelvis swings
    spec = FeatureSpec(heading="per_frame", n_frames=walk.n_frames)
    m = feature_matrix(walk, spec)
    names = feature_channels(walk, spec)
    r = euler_to_matrix(m[:, [names.index(f"Hips.{a}rotation") for a in "ZXY"]], "ZXY")
    w, y = np.sqrt(1 + np.trace(r, axis1=1, axis2=2)) / 2, (r[:, 0, 2] - r[:, 2, 0])
    np.testing.assert_allclose(y / (4 * w), 0.0, atol=1e-12)  # no twist about Y left


@pytest.mark.parametrize("phase", ["harmonic", "xcorr"])
def test_phase_alignment_undoes_circular_shifts(walk, phase):
    spec = FeatureSpec(n_frames=walk.n_frames, phase=phase, phase_channel="LeftUpLeg.Xrotation")
    ref = feature_matrix(walk, dataclasses.replace(spec, phase=None))
    base = feature_matrix(walk, spec, reference=ref)
    for k in (5, 21, 40):
        rolled = walk.with_frames(np.roll(walk.frames, k, axis=0))
        np.testing.assert_allclose(feature_matrix(rolled, spec, reference=ref), base, atol=1e-12)
    if phase == "xcorr":
        np.testing.assert_allclose(base, ref, atol=1e-12)  # aligned to itself: no shift
        with pytest.raises(ValueError, match="needs a reference"):
            feature_matrix(walk, spec)
    else:
        x = base[:, feature_channels(walk, spec).index("LeftUpLeg.Xrotation")]
        phi = np.angle(np.fft.fft(x - x.mean())[1])
        assert abs(phi) <= np.pi / walk.n_frames + 1e-12  # within half a sample of phase 0


def test_sincos_and_rotvec(walk):
    euler = feature_matrix(walk, FeatureSpec(heading=None))
    sc = feature_matrix(walk, FeatureSpec(heading=None, representation="sincos"))
    assert sc.shape == (64, 2 * N_ROT)
    np.testing.assert_allclose(sc[:, 0::2], np.sin(euler), atol=1e-15)
    np.testing.assert_allclose(sc[:, 1::2], np.cos(euler), atol=1e-15)
    spec = FeatureSpec(heading=None, representation="rotvec", n_frames=walk.n_frames)
    rv = feature_matrix(walk, spec)
    names = feature_channels(walk, spec)
    assert rv.shape == (64, N_ROT) and names[:3] == [
        "Hips.rotvec_x",
        "Hips.rotvec_y",
        "Hips.rotvec_z",
    ]
    # The rotation vector rebuilds the joint's rotation: R = exp([v]x).
    j = names.index("LeftUpLeg.rotvec_x")
    v = rv[:, j : j + 3]
    c = [walk.channel_index(f"LeftUpLeg.{a}rotation") for a in "ZXY"]
    r = euler_to_matrix(np.radians(walk.frames[:, c]), "ZXY")
    theta = np.linalg.norm(v, axis=1)
    k = v / theta[:, None]
    kx = np.zeros((len(v), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx -= np.swapaxes(kx, 1, 2)
    s, cth = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    np.testing.assert_allclose(np.eye(3) + s * kx + (1 - cth) * kx @ kx, r, atol=1e-12)


def test_rotvec_is_continuous_through_gimbal_lock(walk):
    f = walk.frames.copy()
    c = [walk.channel_index(f"Spine.{a}rotation") for a in "ZXY"]
    t = np.linspace(0, 1, walk.n_frames)
    # Near X = 90 degrees (middle of ZXY) the outer angles swing wildly for a smooth rotation.
    r = rotation_about(1, 0.2 * t) @ rotation_about(0, np.radians(89.0) + 0.02 * t)
    f[:, c] = np.degrees(matrix_to_euler(r, "ZXY"))
    motion = walk.with_frames(f)
    spec = FeatureSpec(heading=None, include=("Spine",), n_frames=walk.n_frames)
    rv = features(motion, dataclasses.replace(spec, representation="rotvec")).reshape(-1, 3)
    assert np.abs(np.diff(rv, axis=0)).max() < 0.02


def test_spec_validation():
    with pytest.raises(ValueError, match="n_frames"):
        FeatureSpec(n_frames=1)
    with pytest.raises(ValueError, match="heading"):
        FeatureSpec(heading="north")
    with pytest.raises(ValueError, match="representation"):
        FeatureSpec(representation="quaternion")
    with pytest.raises(ValueError, match="phase_channel"):
        FeatureSpec(phase="harmonic")
