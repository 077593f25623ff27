"""Feature vectors: channel choice, resampling, unwrapping, heading removal, phase, representations."""

import dataclasses
import re

import numpy as np
import pytest

from mocaptensor.features import (
    VELOCITY_WEIGHT,
    FeatureNormalizer,
    FeatureSpec,
    dtw_path,
    dtw_warp,
    feature_channels,
    feature_matrix,
    feature_names,
    feature_rows,
    features,
    heading_angles,
)
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.mocap.motion import euler_to_matrix, matrix_to_euler, rotation_about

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
        FeatureSpec(representation="matrix")
    with pytest.raises(ValueError, match="phase_channel"):
        FeatureSpec(phase="harmonic")
    with pytest.raises(ValueError, match="summary"):
        FeatureSpec(summary="median")
    with pytest.raises(ValueError, match="dtw_band"):
        FeatureSpec(dtw_band=-0.1)


def quat_to_matrix(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)  # fmt: skip


def test_quaternion_rebuilds_rotations_and_keeps_sign_continuity(walk):
    f = walk.frames.copy()
    c = [walk.channel_index(f"Spine.{a}rotation") for a in "ZXY"]
    theta = np.linspace(0.0, 2.5 * np.pi, walk.n_frames)  # more than a full turn: w changes sign
    axis = np.array([0.3, 0.9, -0.3]) / np.linalg.norm([0.3, 0.9, -0.3])
    k = np.zeros((3, 3))
    k[0, 1], k[0, 2], k[1, 2] = -axis[2], axis[1], -axis[0]
    k -= k.T
    r = np.eye(3) + np.sin(theta)[:, None, None] * k + (1 - np.cos(theta))[:, None, None] * k @ k
    f[:, c] = np.degrees(matrix_to_euler(r, "ZXY"))
    motion = walk.with_frames(f)
    spec = FeatureSpec(heading=None, representation="quaternion", n_frames=walk.n_frames)
    names = feature_channels(motion, spec)
    assert len(names) == 4 * 14 and names[:4] == [f"Hips.quat_{a}" for a in "wxyz"]
    q = feature_matrix(motion, spec)[:, names.index("Spine.quat_w") :][:, :4]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q), r, atol=1e-12)
    step = np.abs(np.diff(q, axis=0)).max()
    assert step < 2 * (theta[1] - theta[0])  # no jump from q to -q
    assert q[:, 0].mean() >= 0 and q[:, 0].min() < -0.5  # the global sign: mean w >= 0
    # A one-channel joint gets a quaternion too.
    one = FeatureSpec(heading=None, representation="quaternion", include=("Spine.Xrotation",))
    assert feature_channels(motion, one) == ["Spine.Xrotation"]  # not all channels: stays angle


def scaled(motion, factor):
    """The same take on a skeleton `factor` times larger."""
    sk = motion.skeleton
    joints = [dataclasses.replace(j, offset=np.asarray(j.offset) * factor) for j in sk.joints]
    f = motion.frames.copy()
    f[:, 0:3] *= factor
    return dataclasses.replace(motion, skeleton=dataclasses.replace(sk, joints=joints), frames=f)


def test_positions_are_relative_turned_and_size_free(walk):
    spec = FeatureSpec(representation="positions", heading=None, n_frames=walk.n_frames)
    names = feature_channels(walk, spec)
    assert names[:3] == ["Spine.pos_x", "Spine.pos_y", "Spine.pos_z"] and len(names) == 13 * 3
    m = feature_matrix(walk, spec).reshape(walk.n_frames, 13, 3)
    pos = walk.positions()
    sk = walk.skeleton
    size = sum(np.linalg.norm(pos[0, i] - pos[0, j.parent]) for i, j in enumerate(sk.joints)
               if j.parent >= 0)  # fmt: skip
    np.testing.assert_allclose(m, (pos[:, 1:] - pos[:, :1]) / size, atol=1e-12)
    for heading in ("mean", "per_frame"):
        spec = FeatureSpec(representation="positions", heading=heading)
        base = features(walk, spec)
        np.testing.assert_allclose(features(yaw_rotated(walk, 1.1), spec), base, atol=1e-9)
        np.testing.assert_allclose(features(scaled(walk, 2.5), spec), base, atol=1e-12)
    with pytest.raises(ValueError, match="no joint position"):
        features(walk, FeatureSpec(representation="positions", include=("Hips",)))


def test_summary_rows(walk):
    spec = FeatureSpec(representation="rotvec", n_frames=40)
    traj = feature_matrix(walk, spec)
    stats = feature_matrix(walk, dataclasses.replace(spec, summary="stats"))
    np.testing.assert_allclose(stats, [traj.mean(0), traj.std(0)], atol=1e-12)
    full = dataclasses.replace(spec, summary="stats+velocity")
    got = feature_matrix(walk, full)
    v = np.diff(traj, axis=0) / (walk.duration / 39)
    np.testing.assert_allclose(got[2], VELOCITY_WEIGHT * np.sqrt(np.mean(v**2, 0)), atol=1e-12)
    assert feature_rows(full) == 3 and feature_rows(spec) == 40
    names = feature_names(walk, full)
    assert len(names) == got.size and names[0] == "Hips.rotvec_x@mean"
    assert names[-1].endswith("@rms_velocity")
    # Twice as fast: same posture rows, twice the velocity row.
    fast = walk.with_frames(walk.frames, frame_rate=2 * walk.frame_rate)
    np.testing.assert_allclose(feature_matrix(fast, full)[:2], got[:2], atol=1e-12)
    np.testing.assert_allclose(feature_matrix(fast, full)[2], 2 * got[2], atol=1e-12)
    # Order-free: a circular shift of the take, or a phase alignment, changes nothing.
    rolled = walk.with_frames(np.roll(walk.frames, 9, axis=0))
    aligned = dataclasses.replace(full, phase="xcorr", n_frames=walk.n_frames)
    np.testing.assert_allclose(
        feature_matrix(rolled, aligned)[:2],
        feature_matrix(walk, dataclasses.replace(full, n_frames=walk.n_frames))[:2],
        atol=1e-12,
    )


@pytest.mark.parametrize("summary", [None, "stats", "stats+velocity"])
def test_normalizer_uses_training_statistics_only(summary):
    rng = np.random.default_rng(5)
    n, d = 9, 4
    spec = FeatureSpec(n_frames=n, summary=summary)
    trajs = rng.normal(size=(12, n, d)) * [1.0, 3.0, 0.5, 2.0] + [0.0, 5.0, -1.0, 2.0]
    trajs[:, :, 3] = 7.0  # a constant channel
    train, test = trajs[:8], trajs[8:]

    def vec(t, s=spec):
        if s.summary is None:
            return t.reshape(len(t), -1)
        rows = [t.mean(1), t.std(1)]
        if s.summary == "stats+velocity":
            rows.append(np.sqrt(np.mean(np.diff(t, axis=1) ** 2, 1)))
        return np.stack(rows, 1).reshape(len(t), -1)

    norm = FeatureNormalizer(spec).fit(vec(train))
    flat = train.reshape(-1, d)
    np.testing.assert_allclose(norm.mean_[:3], flat.mean(0)[:3], atol=1e-12)
    np.testing.assert_allclose(norm.scale_[:3], flat.std(0)[:3], atol=1e-12)
    assert norm.active_.tolist() == [True, True, True, False]
    # Equal to the summary of the trajectories z-scored with the training frames' statistics.
    z = (test - flat.mean(0)) / np.where(flat.std(0) > 0, flat.std(0), np.inf)
    np.testing.assert_allclose(norm.transform(vec(test)), vec(z), atol=1e-12)
    # The test vectors play no part: changing them changes only their own output.
    again = FeatureNormalizer(spec).fit(vec(train))
    np.testing.assert_array_equal(again.mean_, norm.mean_)
    np.testing.assert_allclose(norm.transform(vec(test)[0]), norm.transform(vec(test))[0])
    with pytest.raises(ValueError, match="values per vector"):
        norm.transform(np.zeros((1, vec(test).shape[1] + feature_rows(spec))))
    with pytest.raises(ValueError, match="not fitted"):
        FeatureNormalizer(spec).transform(vec(test))


def test_dtw_recovers_a_shift_and_a_warp():
    t = np.linspace(0.0, 1.0, 60)
    ref = np.stack([np.sin(2 * np.pi * t), np.cos(3 * np.pi * t), t**2], axis=1)
    path, cost = dtw_path(ref, ref)
    np.testing.assert_array_equal(path, np.stack([np.arange(60)] * 2, 1))
    assert cost == pytest.approx(0.0, abs=1e-9)
    # A delay by 7 frames (the first frame held): the path runs 7 frames off the diagonal.
    shifted = np.concatenate([np.repeat(ref[:1], 7, 0), ref[:-7]])
    path, _ = dtw_path(shifted, ref, band=0.2)
    inner = path[(path[:, 1] > 0) & (path[:, 1] < 52)]
    assert np.all(inner[:, 0] - inner[:, 1] == 7)
    np.testing.assert_allclose(dtw_warp(shifted, ref, 0.2)[:53], ref[:53], atol=1e-12)
    # A smooth monotone warp of time, x(i) = ref(59 * t_i**1.6): the path recovers it to within
    # one frame, and warping undoes it up to the sampling error.
    warped = np.stack([np.interp(t**1.6, t, ref[:, k]) for k in range(3)], 1)
    path, _ = dtw_path(warped, ref)
    assert np.abs(59 * t[path[:, 0]] ** 1.6 - path[:, 1]).max() <= 1.0
    before = np.abs(warped - ref).mean()
    after = np.abs(dtw_warp(warped, ref) - ref).mean()
    assert before > 0.3 and after < 0.03
    # The band limits how far the path may leave the diagonal.
    path, _ = dtw_path(warped, ref, band=0.05)
    assert np.abs(path[:, 0] - path[:, 1]).max() <= 3


def test_phase_dtw_aligns_a_time_warped_take(walk):
    spec = FeatureSpec(representation="rotvec", n_frames=48)
    ref = feature_matrix(walk, spec)
    u = np.linspace(0.0, 1.0, walk.n_frames) ** 1.5  # slow start, fast end
    idx = np.round(u * (walk.n_frames - 1)).astype(int)
    slow = walk.with_frames(walk.frames[idx])
    dtw = dataclasses.replace(spec, phase="dtw", dtw_band=None)
    before = np.abs(feature_matrix(slow, spec) - ref).mean()
    after = np.abs(feature_matrix(slow, dtw, reference=ref) - ref).mean()
    assert after < 0.3 * before
    with pytest.raises(ValueError, match="needs a reference"):
        feature_matrix(slow, dtw)


def test_temporal_pyramid_summarizes_the_whole_then_each_part(walk):
    spec = FeatureSpec(representation="quaternion", n_frames=30)
    traj = feature_matrix(walk, spec)
    pyr = dataclasses.replace(spec, summary="stats+velocity", pyramid=3)
    got = feature_matrix(walk, pyr)
    assert got.shape == (6 * 3, traj.shape[1]) and feature_rows(pyr) == 18
    whole = feature_matrix(walk, dataclasses.replace(pyr, pyramid=1))
    np.testing.assert_array_equal(got[:3], whole)
    # blocks: whole, two halves, three thirds; block 4 (rows 12-14), the second third, is
    # frames 10 .. 19 of the resampled trajectory
    part = traj[10:20]
    np.testing.assert_allclose(got[12], part.mean(0), atol=1e-12)
    np.testing.assert_allclose(got[13], part.std(0), atol=1e-12)
    v = np.diff(part, axis=0) / (walk.duration / 29)
    np.testing.assert_allclose(got[14], VELOCITY_WEIGHT * np.sqrt(np.mean(v**2, 0)), atol=1e-12)
    names = feature_names(walk, pyr)
    assert len(names) == got.size and names[-1].endswith("@rms_velocity:3/3")
    # The normalizer centres every block's mean row with the whole clip's statistics.
    X = np.stack([feature_matrix(walk, pyr).ravel(), feature_matrix(walk, pyr).ravel() * 1.1])
    norm = FeatureNormalizer(pyr).fit(X)
    z = norm.transform(X).reshape(2, 18, -1)
    act = norm.active_
    for r in (0, 3, 6, 9, 12, 15):
        want = (X.reshape(2, 18, -1)[:, r] - norm.mean_) / np.where(act, norm.scale_, np.inf)
        np.testing.assert_allclose(z[:, r], want, atol=1e-12)
    # without a summary the pyramid is ignored: the trajectory it is summarized from
    plain = feature_matrix(walk, dataclasses.replace(pyr, summary=None))
    np.testing.assert_array_equal(plain, traj)
    with pytest.raises(ValueError, match="n_frames >= 6"):
        FeatureSpec(n_frames=5, summary="stats", pyramid=3)
    with pytest.raises(ValueError, match="pyramid must be an integer"):
        FeatureSpec(summary="stats", pyramid=0)


def test_mirror_of_position_vectors_is_the_reflected_motion(walk):
    from mocaptensor.features.mirror import (
        augment_with_mirror,
        lateral_axis,
        mirror_name,
        mirror_vectors,
    )

    spec = FeatureSpec(representation="positions", heading=None, n_frames=walk.n_frames)
    channels = feature_channels(walk, spec)
    x = feature_matrix(walk, spec).ravel()
    # by hand: world positions reflected across x = 0, left and right joints exchanged
    sk = walk.skeleton
    pos = walk.positions() * [-1.0, 1.0, 1.0]
    pos = pos[:, [sk.index(mirror_name(j, set(sk.joint_names))) for j in sk.joint_names]]
    size = sum(np.linalg.norm(walk.positions()[0, i] - walk.positions()[0, j.parent])
               for i, j in enumerate(sk.joints) if j.parent >= 0)  # fmt: skip
    rel = (pos - pos[:, [0]]) / size
    want = np.stack([rel[:, sk.index(c.split(".")[0]), "xyz".index(c[-1])] for c in channels], 1)
    got = mirror_vectors(x[None], channels, spec, lateral=0).reshape(walk.n_frames, -1)
    np.testing.assert_allclose(got, want, atol=1e-12)  # n_frames frames: no resampling
    np.testing.assert_allclose(mirror_vectors(got.ravel()[None], channels, spec, 0), x[None])
    assert lateral_axis(x[None], channels, spec) == 0  # the figure's left and right differ in x
    # summaries: a mean is reflected, a spread and an RMS velocity only swapped
    summ = dataclasses.replace(spec, summary="stats+velocity")
    s = feature_matrix(walk, summ)
    m = mirror_vectors(s.ravel()[None], channels, summ, lateral=0).reshape(3, -1)
    lx = channels.index("LeftFoot.pos_x")
    rx = channels.index("RightFoot.pos_x")
    assert m[0, lx] == -s[0, rx] and m[1, lx] == s[1, rx] and m[2, lx] == s[2, rx]
    X2, S2, L2 = augment_with_mirror(s.ravel()[None], ["p"], ["a"], channels, summ)
    assert X2.shape == (2, s.size) and S2 == ["p", "p"] and L2 == ["a", "a"]
    assert mirror_name("lfemur", {"lfemur", "rfemur", "root"}) == "rfemur"
    assert mirror_name("root", {"lfemur", "rfemur", "root"}) == "root"
    assert mirror_name("UpperArm_L") == "UpperArm_R"
    with pytest.raises(ValueError, match="needs joint positions"):
        mirror_vectors(x[None], feature_channels(walk, FeatureSpec()), spec)
    with pytest.raises(ValueError, match="X: expected shape"):
        mirror_vectors(x[None, :-1], channels, spec)


def test_a_features_error_names_the_file_of_the_motion(tmp_path):
    # the CLI's one line must say which take could not be featurized (issue 14: hostile census)
    import mocaptensor as mt
    from _helpers import SMALL_BVH

    path = tmp_path / "take.bvh"
    path.write_text(SMALL_BVH)
    motion = mt.read_bvh(path)
    spec = mt.FeatureSpec(include=("no-such-joint",))
    for call in (mt.feature_matrix, mt.feature_channels, mt.feature_names):
        with pytest.raises(ValueError, match=rf"^{re.escape(str(path))}: FeatureSpec selects no"):
            call(motion, spec)
    anonymous = mt.Motion(motion.channels, motion.frames, motion.frame_rate, motion.skeleton)
    with pytest.raises(ValueError, match=r"^FeatureSpec selects no"):
        mt.feature_matrix(anonymous, spec)
