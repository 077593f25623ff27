"""BVH and ASF/AMC readers, the BVH writer, Euler conventions and forward kinematics."""

import hashlib
import itertools
import re

import numpy as np
import pytest

from mocaptensor.corpus import data_root
from mocaptensor.mocap.asfamc import read_amc, read_asf, read_asf_amc
from mocaptensor.mocap.bvh import read_bvh, write_bvh
from mocaptensor.mocap.motion import (
    Joint,
    Motion,
    Skeleton,
    euler_to_matrix,
    matrix_to_euler,
    rotation_about,
)

BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 0.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET   0   10.5  0
\t\tCHANNELS 3 Xrotation  Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
\tJOINT Leg
\t{
\t\tOFFSET 3 -2 0
\t\tCHANNELS 3 Yrotation Xrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -40 1
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.025
1 2 3 10 20 30 1 2 3 4 5 6
1.5  2.5\t3.5 11 21 31 -1 -2 -3 -4 -5 -6
2 3 4 12 22 32 0.125 0.25 0.5 7 8 9
"""


def write(tmp_path, name, text, newline="\n"):
    path = tmp_path / name
    path.write_bytes(text.replace("\n", newline).encode("latin-1"))
    return path


def line_of(text, needle):
    """1-based number of the first line of `text` that starts with `needle`."""
    return next(n for n, s in enumerate(text.splitlines(), 1) if s.startswith(needle))


# ----------------------------------------------------------------------------------------- BVH
@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_bvh_parse(tmp_path, newline):
    m = read_bvh(write(tmp_path, "walk.bvh", BVH, newline))
    assert m.channels == [
        "Hips.Xposition", "Hips.Yposition", "Hips.Zposition",
        "Hips.Zrotation", "Hips.Xrotation", "Hips.Yrotation",
        "Chest.Xrotation", "Chest.Yrotation", "Chest.Zrotation",
        "Leg.Yrotation", "Leg.Xrotation", "Leg.Zrotation",
    ]  # fmt: skip
    assert m.frames.shape == (3, 12) and m.frames.dtype == np.float64
    assert m.frames.flags.c_contiguous
    np.testing.assert_array_equal(m.frames[1, :3], [1.5, 2.5, 3.5])
    np.testing.assert_array_equal(m.frames[2, 6:9], [0.125, 0.25, 0.5])
    assert m.frame_rate == pytest.approx(40.0, rel=1e-12)
    sk = m.skeleton
    assert sk.joint_names == ["Hips", "Chest", "Leg"]
    assert [j.parent for j in sk.joints] == [-1, 0, 0]
    assert [j.rotation_order for j in sk.joints] == ["ZXY", "XYZ", "YXZ"]
    np.testing.assert_array_equal(sk.joints[1].offset, [0, 10.5, 0])
    np.testing.assert_array_equal(sk.joints[2].end_sites[0], [0, -40, 1])
    assert m.source == str(tmp_path / "walk.bvh")


def test_bvh_line_endings_give_identical_motions(tmp_path):
    a = read_bvh(write(tmp_path, "a.bvh", BVH, "\n"))
    b = read_bvh(write(tmp_path, "b.bvh", BVH.replace(" ", "  \t "), "\r\n"))
    np.testing.assert_array_equal(a.frames, b.frames)
    assert a.channels == b.channels


@pytest.mark.parametrize(
    ("edit", "needle", "message"),
    [
        (("2 3 4 12 22 32 0.125 0.25 0.5 7 8 9", "2 3 4 12 22 32 0.125 0.25 0.5 7 8"), "2 3 4",
         "expected 12 values for frame 2, got 11"),
        (("1 2 3 10 20 30 1 2 3 4 5 6", "1 2 3 10 x 30 1 2 3 4 5 6"), "1 2 3 10",
         "invalid number 'x' in frame 0"),
        (("CHANNELS 3 Xrotation  Yrotation", "CHANNELS 3 Xrotation  Wrotation"), "\t\tCHANNELS 3 X",
         "unknown channel 'Wrotation'"),
        (("OFFSET 3 -2 0", "OFFSET 3 -2 zero"), "\t\tOFFSET 3",
         "invalid number 'zero' in OFFSET of Leg"),
        (("Frame Time: 0.025", "Frame Time: 0"), "Frame Time", "frame time must be positive"),
        (("Frames: 3", "Frames: three"), "Frames:", "invalid frame count"),
    ],
)  # fmt: skip
def test_bvh_errors_name_file_and_line(tmp_path, edit, needle, message):
    text = BVH.replace(*edit)
    assert text != BVH
    path = write(tmp_path, "walk.bvh", text, "\r\n")
    line = line_of(text, needle)
    with pytest.raises(ValueError, match=re.escape(f"walk.bvh:{line}: {message}")):
        read_bvh(path)


def test_bvh_frame_count_mismatch(tmp_path):
    text = BVH.replace("Frames: 3", "Frames: 4")
    n_lines = len(text.splitlines())
    with pytest.raises(ValueError, match=re.escape(f"x.bvh:{n_lines}: expected 4 frames, found 3")):
        read_bvh(write(tmp_path, "x.bvh", text))
    text = BVH.replace("Frames: 3", "Frames: 2")
    with pytest.raises(ValueError, match=re.escape(f"x.bvh:{n_lines}: more frame lines")):
        read_bvh(write(tmp_path, "x.bvh", text))


def test_bvh_structure_errors(tmp_path):
    text = BVH.replace("MOTION", "MOTON")
    with pytest.raises(
        ValueError, match=re.escape(f"x.bvh:{line_of(text, 'MOTON')}: expected 'ROOT' or 'MOTION'")
    ):
        read_bvh(write(tmp_path, "x.bvh", text))
    text = BVH[: BVH.index("MOTION")]
    with pytest.raises(ValueError, match=re.escape(f"x.bvh:{len(text.splitlines())}: no MOTION")):
        read_bvh(write(tmp_path, "x.bvh", text))
    text = BVH.replace("\t\tOFFSET 3 -2 0\n", "")
    with pytest.raises(ValueError, match=r"x\.bvh:\d+: joint 'Leg' has no OFFSET"):
        read_bvh(write(tmp_path, "x.bvh", text))
    with pytest.raises(ValueError, match=r"x\.bvh:1: expected 'HIERARCHY'"):
        read_bvh(write(tmp_path, "x.bvh", BVH.replace("HIERARCHY", "HIERARCHIE")))


def test_bvh_round_trip_is_exact(tmp_path):
    m = read_bvh(write(tmp_path, "a.bvh", BVH))
    rng = np.random.default_rng(1)
    frames = rng.normal(scale=100.0, size=(7, m.skeleton.n_channels)) / 3.0
    frames[0, 0] = 1e-300
    frames[1, 1] = -0.0
    m = Motion(m.channels, frames, 120.0 / 7.0, m.skeleton)
    write_bvh(tmp_path / "b.bvh", m)
    back = read_bvh(tmp_path / "b.bvh")
    assert back.channels == m.channels
    np.testing.assert_array_equal(back.frames, m.frames)  # bit for bit
    assert back.frame_rate == pytest.approx(m.frame_rate, rel=1e-15)
    for a, b in zip(m.skeleton.joints, back.skeleton.joints, strict=True):
        assert (a.name, a.parent, a.channels) == (b.name, b.parent, b.channels)
        np.testing.assert_array_equal(a.offset, b.offset)
        np.testing.assert_array_equal(np.array(a.end_sites), np.array(b.end_sites))
    write_bvh(tmp_path / "c.bvh", back)
    assert (tmp_path / "b.bvh").read_bytes() == (tmp_path / "c.bvh").read_bytes()


def test_write_bvh_rejects_asf_skeletons(tmp_path):
    m = read_asf_amc(*write_asf_amc(tmp_path))
    with pytest.raises(ValueError, match="BVH-style"):
        write_bvh(tmp_path / "x.bvh", m)


# --------------------------------------------------------------------------- Euler and FK
@pytest.mark.parametrize("convention", ["intrinsic", "extrinsic"])
@pytest.mark.parametrize("order", ["".join(p) for p in itertools.permutations("XYZ")])
def test_euler_round_trip(order, convention):
    rng = np.random.default_rng(2)
    a = rng.uniform(-np.pi, np.pi, size=(200, 3))
    a[:, 1] /= 2.0
    r = euler_to_matrix(a, order, convention)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(matrix_to_euler(r, order, convention), a, atol=1e-12)
    a[:5, 1] = np.pi / 2
    a[5:10, 1] = -np.pi / 2  # gimbal lock: the angles differ, the rotation must not
    r = euler_to_matrix(a, order, convention)
    np.testing.assert_allclose(
        euler_to_matrix(matrix_to_euler(r, order, convention), order, convention), r, atol=1e-12
    )


def test_euler_conventions_against_hand_products():
    a = np.array([0.3, -0.7, 1.1])
    rx, ry, rz = (rotation_about(k, v) for k, v in zip(range(3), a, strict=True))
    np.testing.assert_allclose(euler_to_matrix(a, "XYZ", "intrinsic"), rx @ ry @ rz)
    np.testing.assert_allclose(euler_to_matrix(a, "XYZ", "extrinsic"), rz @ ry @ rx)
    np.testing.assert_allclose(rotation_about(2, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def chain_motion(channels, values, offset=(0.0, 0.0, 0.0)):
    sk = Skeleton(
        [
            Joint("root", -1, offset, ["Xposition", "Yposition", "Zposition", *channels]),
            Joint("child", 0, (0.0, 1.0, 0.0), [], end_sites=[(2.0, 0.0, 0.0)]),
        ]
    )
    return Motion(sk.channel_names, np.array([values], dtype=float), 30.0, sk)


def test_forward_kinematics_known_poses():
    # Rz(90) Rx(90) (0, 1, 0) = (0, 0, 1); Rx(90) Rz(90) (0, 1, 0) = (-1, 0, 0).
    m = chain_motion(["Zrotation", "Xrotation"], [1, 2, 3, 90, 90])
    p = m.positions(end_sites=True)[0]
    np.testing.assert_allclose(p[0], [1, 2, 3])
    np.testing.assert_allclose(p[1], [1, 2, 4], atol=1e-12)
    # The end site (2, 0, 0) in the child's frame (= root's): Rz Rx (2, 0, 0) = (0, 2, 0).
    np.testing.assert_allclose(p[2], [1, 4, 4], atol=1e-12)
    m = chain_motion(["Xrotation", "Zrotation"], [1, 2, 3, 90, 90])
    np.testing.assert_allclose(m.positions()[0, 1], [0, 2, 3], atol=1e-12)
    # Position channels replace the offset (BVH convention).
    m = chain_motion(["Zrotation"], [1, 2, 3, 0], offset=(5, 5, 5))
    np.testing.assert_allclose(m.positions()[0, 0], [1, 2, 3])


def test_skeleton_validation():
    with pytest.raises(ValueError, match="parents must precede"):
        Skeleton([Joint("a", 1, (0, 0, 0)), Joint("b", -1, (0, 0, 0))])
    with pytest.raises(ValueError, match="duplicate joint name"):
        Skeleton([Joint("a", -1, (0, 0, 0)), Joint("a", 0, (0, 0, 0))])
    with pytest.raises(ValueError, match="unknown channel"):
        Joint("a", -1, (0, 0, 0), ["Wrotation"])
    m = chain_motion(["Zrotation"], [1, 2, 3, 0])
    with pytest.raises(ValueError, match=r"frames: expected shape \(F, 4\)"):
        m.skeleton.positions(np.zeros((2, 5)))


# ------------------------------------------------------------------------------------- ASF/AMC
ASF = """# ASF written for the test
:version 1.10
:name TEST
:units
  mass 1.0
  length 1.0
  angle deg
:documentation
  a test
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 2
     axis 0 0 90  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name lower
     direction 0 -1 0
     length 3
     axis 0 0 0 XYZ
    dof rx
    limits (-10.0 170.0)
  end
  begin
     id 3
     name other
     direction 0 1 0
     length 1
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root upper other
    upper lower
  end
"""

AMC = """#!OML:ASF X:\\f\xfcr Bonn\\test.ASF
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
upper 0 0 0
lower 0
2
lower 90
root 1 2 3 0 0 0
upper 90 0 0
"""


def write_asf_amc(tmp_path, asf=ASF, amc=AMC):
    a = write(tmp_path, "t.asf", asf, "\r\n")
    b = write(tmp_path, "t.amc", amc, "\r\n")
    assert b"\xfc" in b.read_bytes() or "\xfc" not in amc
    return a, b


def test_asf_amc_parse_and_kinematics(tmp_path):
    m = read_asf_amc(*write_asf_amc(tmp_path))
    assert m.channels == [
        "root.TX", "root.TY", "root.TZ", "root.RX", "root.RY", "root.RZ",
        "upper.rx", "upper.ry", "upper.rz", "lower.rx",
    ]  # fmt: skip
    assert m.skeleton.joint_names == ["root", "upper", "lower", "other"]
    assert m.frame_rate == 120.0
    np.testing.assert_array_equal(m.frames[1], [1, 2, 3, 0, 0, 0, 90, 0, 0, 90])
    p = m.positions(end_sites=True)
    # Points: root, upper, lower, other, then end sites of lower and other.
    np.testing.assert_allclose(p[0], [[1, 2, 3], [1, 2, 3], [3, 2, 3], [1, 2, 3],
                                      [3, -1, 3], [1, 3, 3]], atol=1e-12)  # fmt: skip
    # Frame 2: upper's rx = 90 turns about its axis C x = Rz(90) x = world Y, so its bone
    # (2, 0, 0) goes to (0, 0, -2). lower's bone (0, -3, 0) turns by Ry(90) Rx(90): Rx(90) gives
    # (0, 0, -3), Ry(90) then (-3, 0, 0).
    np.testing.assert_allclose(p[1, 2], [1, 2, 1], atol=1e-12)
    np.testing.assert_allclose(p[1, 4], [-2, 2, 1], atol=1e-12)


def test_amc_errors_name_file_and_line(tmp_path):
    asf, _ = write_asf_amc(tmp_path)
    sk = read_asf(asf)
    cases = [
        (AMC.replace("lower 90", "lowr 90"), "lowr 90", "unknown bone 'lowr'"),
        (AMC.replace("upper 90 0 0", "upper 90 0"), "upper 90", "bone 'upper' expects 3 values"),
        (AMC.replace("upper 90 0 0", "upper 90 0 zero"), "upper 90", "invalid number"),
        (AMC.replace("lower 0\n", ""), "1", "frame 0 lacks lower"),
        (AMC.replace(":DEGREES\n1\n", ":DEGREES\n"), "root 1 2 3", "'root' before the first frame"),
        (AMC.replace("lower 90\n", "lower 90\nlower 90\n"), "lower 90\nlower",
         "bone 'lower' appears twice"),
    ]  # fmt: skip
    for text, needle, message in cases:
        assert text != AMC
        path = write(tmp_path, "bad.amc", text, "\r\n")
        if "\n" in needle:
            lines = text.splitlines()
            line = next(n for n in range(1, len(lines)) if lines[n - 1] == lines[n]) + 1
        else:
            line = line_of(text, needle)
        with pytest.raises(ValueError, match=re.escape(f"bad.amc:{line}: {message}")):
            read_amc(path, sk)


def test_asf_errors_name_file_and_line(tmp_path):
    text = ASF.replace("upper lower", "upper lowerr")
    with pytest.raises(ValueError, match=re.escape(f"t.asf:{line_of(text, '    upper lowerr')}:")):
        read_asf(write(tmp_path, "t.asf", text))
    text = ASF.replace("     length 3\n", "")
    with pytest.raises(ValueError, match=r"t\.asf:\d+: bone starting at line \d+ lacks 'length'"):
        read_asf(write(tmp_path, "t.asf", text))
    text = ASF.replace("dof rx\n", "dof rw\n")
    with pytest.raises(
        ValueError, match=re.escape(f"t.asf:{line_of(text, '    dof rw')}: unknown")
    ):
        read_asf(write(tmp_path, "t.asf", text))


# ------------------------------------------------------------------------------ real corpora
def _digest_skeleton(h, sk):
    for j in sk.joints:
        h.update(repr((j.name, j.parent, list(j.channels))).encode())
        h.update(np.ascontiguousarray(j.offset, dtype=np.float64).tobytes())
        for s in j.end_sites:
            h.update(np.asarray(s, dtype=np.float64).tobytes())
        if j.axis is not None:
            h.update(np.asarray(j.axis, dtype=np.float64).tobytes())
    h.update(repr((sk.euler, sk.position_channels, sk.angle_unit)).encode())


def _digest_motion(h, m):
    h.update(repr(list(m.channels)).encode())
    h.update(repr(m.frame_rate).encode())
    h.update(repr(m.frames.shape).encode())
    h.update(m.frames.tobytes())
    _digest_skeleton(h, m.skeleton)


# SHA-256 (first 16 hex digits) of what the readers before issue 14 (which read whole files
# into line lists) made of the real files, computed once with that code; the streaming readers
# must give the same bits.
BANDAI_DIGEST = "b9129d2a8dddec1d"  # all 174 BVH files of bandai_dataset1/data
HDM05_TEST_DIGEST = "1d91795619200d95"  # the ASF/AMC files of hdm05_subset/test


def test_real_corpora_parse_exactly_as_before():
    root = data_root()
    if root is None or not (root / "bandai_dataset1").is_dir():
        pytest.skip("MOCAPTENSOR_DATA not set and ../shared/data absent")
    h = hashlib.sha256()
    files = sorted((root / "bandai_dataset1" / "data").glob("*.bvh"))
    assert len(files) == 174
    for f in files:
        _digest_motion(h, read_bvh(f))
    assert h.hexdigest()[:16] == BANDAI_DIGEST
    h = hashlib.sha256()
    skeletons = {}
    amcs = sorted((root / "hdm05_subset" / "test").glob("*/*.amc"))
    assert len(amcs) == 99
    for f in amcs:
        asf = f.parent / ("_".join(f.name.split("_")[:2]) + ".asf")
        if asf not in skeletons:
            skeletons[asf] = read_asf(asf)
            _digest_skeleton(h, skeletons[asf])
        _digest_motion(h, read_amc(f, skeletons[asf]))
    assert h.hexdigest()[:16] == HDM05_TEST_DIGEST


def test_one_joints_rotation_is_its_column_of_all_joints_rotations():
    """joint_rotation (the heading's chain computes only its joints) against local_rotations,
    to the bit, on a BVH skeleton and on an ASF skeleton (axis, degrees)."""
    import mocaptensor as mt

    motions = [m for _, _, m in mt.synthesize_gait_corpus(n_people=1, seed=3)]
    root = data_root()
    hdm05 = None if root is None else root / "hdm05_subset"
    if hdm05 is not None and (hdm05 / "index.csv").is_file():  # its first take, by the index
        first = (hdm05 / "index.csv").read_text().splitlines()[1].split(",")
        motions.append(read_asf_amc(hdm05 / first[-1], hdm05 / first[0]))
    assert len(motions) >= 3
    for m in motions:
        every = m.skeleton.local_rotations(m.frames)
        for j in range(m.skeleton.n_joints):
            assert np.array_equal(m.skeleton.joint_rotation(m.frames, j), every[:, j]), j
