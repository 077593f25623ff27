"""Hostile input for the BVH and ASF/AMC readers: each case asserts its exact outcome.

Every file is written by the test into tmp_path. A case is (name, text, expected) where expected
is the exact error message after ``"<file>:"`` or, for accepted files, a check of the result.
"""

import os
import tracemalloc

import numpy as np
import pytest
from _helpers import SMALL_AMC as AMC
from _helpers import SMALL_ASF as ASF
from _helpers import SMALL_BVH as BVH

from mocaptensor.features import heading_joint
from mocaptensor.mocap import motion as mt_motion
from mocaptensor.mocap import text as mtext
from mocaptensor.mocap.asfamc import read_amc, read_asf
from mocaptensor.mocap.bvh import read_bvh


def write(tmp_path, name, text):
    path = tmp_path / name
    if isinstance(text, str):  # Latin-1 where it can be (the ASF/AMC encoding), else UTF-8
        text = text.encode("latin-1" if max(map(ord, text), default=0) < 256 else "utf-8")
    path.write_bytes(text)
    return path


def line_of(text, needle):
    """1-based number of the first line of `text` that contains `needle`."""
    return next(n for n, s in enumerate(text.splitlines(), 1) if needle in s)


def expect_error(reader, path, line, message):
    where = f"{path}:{line}" if line is not None else str(path)
    with pytest.raises(ValueError) as info:
        reader(path)
    assert str(info.value) == f"{where}: {message}"


def edit(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


# (id, edited BVH text, needle of the line, exact message)
BVH_ERRORS = [
    ("frames-zero", edit(BVH, "Frames: 2", "Frames: 0"), "Frames:",
     "frame count must be at least 1, got 0"),
    ("frames-negative", edit(BVH, "Frames: 2", "Frames: -3"), "Frames:",
     "frame count must be at least 1, got -3"),
    ("frames-underscore", edit(BVH, "Frames: 2", "Frames: 1_95"), "Frames:",
     "invalid frame count '1_95'"),
    ("frames-superscript", edit(BVH, "Frames: 2", "Frames: \u00b2"), "Frames:",
     "invalid frame count '\u00b2'"),
    ("frames-float", edit(BVH, "Frames: 2", "Frames: 2.0"), "Frames:",
     "invalid frame count '2.0'"),
    ("frames-fewer-lines", edit(BVH, "Frames: 2", "Frames: 3"), "5 6 7 8",
     "expected 3 frames, found 2"),
    ("frames-more-lines", edit(BVH, "Frames: 2", "Frames: 1"), "5 6 7 8",
     "more frame lines than 'Frames: 1'"),
    ("frames-huge", edit(BVH, "Frames: 2", "Frames: 100000000"), "5 6 7 8",
     "expected 100000000 frames, found 2"),
    ("frame-time-nan", edit(BVH, "Frame Time: 0.5", "Frame Time: nan"), "Frame Time",
     "invalid number 'nan' in Frame Time"),
    ("frame-time-overflow", edit(BVH, "Frame Time: 0.5", "Frame Time: 1e999"), "Frame Time",
     "non-finite number '1e999' in Frame Time"),
    ("frame-time-denormal", edit(BVH, "Frame Time: 0.5", "Frame Time: 4e-324"), "Frame Time",
     "frame time '4e-324' is too small (infinite frame rate)"),
    ("offset-nan", edit(BVH, "OFFSET 3 -2 0", "OFFSET 3 nan 0"), "OFFSET 3",
     "invalid number 'nan' in OFFSET of Leg"),
    ("offset-inf-word", edit(BVH, "OFFSET 3 -2 0", "OFFSET 3 -2 inf"), "OFFSET 3",
     "invalid number 'inf' in OFFSET of Leg"),
    ("offset-overflow", edit(BVH, "OFFSET 3 -2 0", "OFFSET 3 -2 -1e400"), "OFFSET 3",
     "non-finite number '-1e400' in OFFSET of Leg"),
    ("end-site-nan", edit(BVH, "OFFSET 0 -40 1", "OFFSET 0 -40 NaN"), "OFFSET 0 -40",
     "invalid number 'NaN' in End Site OFFSET of Leg"),
    ("end-site-overflow", edit(BVH, "OFFSET 0 -40 1", "OFFSET 0 1e309 1"), "OFFSET 0 1e309",
     "non-finite number '1e309' in End Site OFFSET of Leg"),
    ("value-underscore", edit(BVH, "1 2 3 4", "1 2 1_000.5 4"), "1 2 1_000.5",
     "invalid number '1_000.5' in frame 0"),
    ("value-arabic-digit", edit(BVH, "5 6 7 8", "5 6 \u0667 8"), "5 6 ",
     "invalid number '\u0667' in frame 1"),
    ("value-nan", edit(BVH, "5 6 7 8", "5 6 nan 8"), "5 6 nan",
     "invalid number 'nan' in frame 1"),
    ("value-infinity", edit(BVH, "5 6 7 8", "5 -Infinity 7 8"), "5 -Infinity",
     "invalid number '-Infinity' in frame 1"),
    ("value-overflow", edit(BVH, "5 6 7 8", "5 6 7 1e999"), "5 6 7 1e999",
     "non-finite number '1e999' in frame 1"),
    ("value-hex", edit(BVH, "1 2 3 4", "1 2 0x10 4"), "1 2 0x10",
     "invalid number '0x10' in frame 0"),
    ("value-count", edit(BVH, "1 2 3 4", "1 2 3"), "1 2 3",
     "expected 4 values for frame 0, got 3"),
    ("channel-count-underscore", edit(BVH, "CHANNELS 1 X", "CHANNELS 1_0 X"), "CHANNELS 1_0",
     "invalid channel count '1_0'"),
    ("channel-repeated", edit(BVH, "Xposition Yposition", "Xposition Xposition"), "CHANNELS 3",
     "channel 'Xposition' repeated in joint 'Hips'"),
    ("end-sight", edit(BVH, "End Site", "End Sight"), "End Sight",
     "expected 'Site', got 'Sight'"),
    ("end-site-two-names", edit(BVH, "End Site", "End Site a b"), "End Site a b",
     "expected '{', got 'b'"),
    ("joint-twice", edit(BVH, "JOINT Leg", "JOINT Hips"), "OFFSET 0 -40 1",
     "joint name 'Hips' is used twice"),
    ("no-offset", edit(BVH, "OFFSET 3 -2 0\n", ""), "}\n}",
     "joint 'Leg' has no OFFSET"),
    ("no-channels", BVH.replace("CHANNELS 3 Xposition Yposition Zrotation\n", "")
     .replace("CHANNELS 1 Xrotation\n", ""), "MOTION",
     "the HIERARCHY declares no channels"),
    ("motion-inside-joint", BVH[: BVH.index("End Site")] + "MOTION\n", "MOTION",
     "unexpected end of HIERARCHY, expected '}'"),
    ("no-motion", BVH[: BVH.index("MOTION")], "}\n" * 3,
     "no MOTION section"),
    ("missing-frame-time", BVH[: BVH.index("Frame Time")], "Frames:",
     "missing 'Frame Time:' line"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "text", "needle", "message"), BVH_ERRORS, ids=[c[0] for c in BVH_ERRORS]
)
def test_bvh_hostile_errors(tmp_path, name, text, needle, message):
    lines = text.splitlines()
    if needle == "}\n" * 3:
        line = len(lines)
    elif needle == "}\n}":
        line = next(n for n in range(1, len(lines)) if lines[n - 1] == lines[n] == "}") + 1
    elif name == "joint-twice":
        line = line_of(text, needle) + 3  # the closing brace of the second 'Hips'
    elif name in ("frames-fewer-lines", "frames-huge"):
        line = len(lines)
    else:
        line = line_of(text, needle)
    expect_error(read_bvh, write(tmp_path, f"{name}.bvh", text), line, message)


def test_bvh_error_lines_are_those_of_the_file(tmp_path):
    # The special-cased line numbers above, spelled out.
    text = edit(BVH, "JOINT Leg", "JOINT Hips")
    expect_error(read_bvh, write(tmp_path, "x.bvh", text), 15, "joint name 'Hips' is used twice")
    text = edit(BVH, "OFFSET 3 -2 0\n", "")
    expect_error(read_bvh, write(tmp_path, "x.bvh", text), 13, "joint 'Leg' has no OFFSET")


def test_bvh_declared_frames_do_not_allocate(tmp_path):
    path = write(tmp_path, "huge.bvh", edit(BVH, "Frames: 2", "Frames: 100000000"))
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="expected 100000000 frames, found 2"):
            read_bvh(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # the file's 200 bytes, not 100e6 x 4 doubles (3.2 GB)


def test_bvh_deep_hierarchy_has_no_recursion_limit(tmp_path):
    depth = 10_000
    head = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 1 Xrotation"]
    for i in range(1, depth + 1):
        head += [f"JOINT j{i}", "{", "OFFSET 0 1 0"]
    head += ["End Site", "{", "OFFSET 0 2 0", "}"] + ["}"] * (depth + 1)
    text = "\n".join(head + ["MOTION", "Frames: 1", "Frame Time: 0.1", "7"]) + "\n"
    m = read_bvh(write(tmp_path, "deep.bvh", text))
    assert m.skeleton.n_joints == depth + 1
    assert [j.parent for j in m.skeleton.joints] == list(range(-1, depth))
    np.testing.assert_array_equal(m.skeleton.joints[-1].end_sites[0], [0, 2, 0])
    np.testing.assert_array_equal(m.frames, [[7.0]])


def test_asf_deep_chain_reads_and_walks_in_linear_steps(tmp_path):
    # Found by benchmarks/hostile_census.py: the rest pose of a 10,000-bone chain took minutes in
    # features(), whose heading-joint search asked Skeleton.children (then a scan of all joints)
    # once per bone. children() is now a table (the census's per-input time limit watches it).
    depth = 3_000
    head = ASF[: ASF.index(":bonedata")] + ":bonedata\n"
    bones = "".join(f"begin\nname b{i}\ndirection 0 1 0\nlength 1\naxis 0 0 0 XYZ\ndof rx\nend\n"
                    for i in range(depth))  # fmt: skip
    links = "".join(f"b{i} b{i + 1}\n" for i in range(depth - 1))
    text = head + bones + f":hierarchy\nbegin\nroot b0\n{links}end\n"
    sk = read_asf(write(tmp_path, "deep.asf", text))
    assert sk.n_joints == depth + 1
    assert [j.parent for j in sk.joints] == list(range(-1, depth))
    assert sk.children(-1) == [0] and sk.children(0) == [1] and sk.children(depth) == []
    motion = mt_motion.Motion(sk.channel_names, np.zeros((1, sk.n_channels)), 120.0, sk)
    assert heading_joint(motion) == depth  # every bone at rest: the search walks to the tip
    np.testing.assert_array_equal(sk.positions(np.zeros(sk.n_channels))[0, -1], [0, depth - 1, 0])


@pytest.mark.parametrize("site", ["End Site", "End Site LeftToe_end", "End Site4", "end site"])
def test_bvh_end_site_variants_are_accepted(tmp_path, site):
    m = read_bvh(write(tmp_path, "site.bvh", edit(BVH, "End Site", site)))
    np.testing.assert_array_equal(m.skeleton.joints[1].end_sites[0], [0, -40, 1])
    np.testing.assert_array_equal(m.frames, [[1, 2, 3, 4], [5, 6, 7, 8]])


@pytest.mark.parametrize(
    ("value", "expected"),
    [("1e5", 1e5), (".5", 0.5), ("5.", 5.0), ("+1", 1.0), ("-1E-3", -1e-3), ("0007", 7.0)],
)
def test_bvh_number_forms_accepted(tmp_path, value, expected):
    m = read_bvh(write(tmp_path, "n.bvh", edit(BVH, "1 2 3 4", f"1 2 {value} 4")))
    assert m.frames[0, 2] == expected


def test_bvh_long_lines(tmp_path):
    cap = mtext.DEFAULT_MAX_LINE_CHARS
    ok = edit(BVH, "MOTION\n", "MOTION\n" + " " * cap + "\n")
    assert read_bvh(write(tmp_path, "ok.bvh", ok)).n_frames == 2  # a blank line at the cap
    bad = edit(BVH, "MOTION\n", "MOTION\n" + " " * (cap + 1) + "\n")
    path = write(tmp_path, "long.bvh", bad)
    expect_error(read_bvh, path, 17, f"line is longer than {cap} characters")
    path = write(tmp_path, "one-line.bvh", "HIERARCHY " + "1 " * (cap // 2))  # no line end
    expect_error(read_bvh, path, 1, f"line is longer than {cap} characters")


def test_bvh_50_mb_line_is_refused_without_reading_it_all(tmp_path):
    path = tmp_path / "fifty.bvh"
    with path.open("wb") as f:
        f.write(b"HIERARCHY\nROOT a\n{ OFFSET")
        f.write(b" 1" * 25_000_000)
    tracemalloc.start()
    try:
        expect_error(read_bvh, path, 3, "line is longer than 1048576 characters")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 8_000_000  # two chunks and the tail, not 50 MB of text and 25e6 tokens


def test_bvh_odd_files(tmp_path):
    expect_error(read_bvh, write(tmp_path, "empty.bvh", ""), 1, "no MOTION section")
    path = write(tmp_path, "bin.bvh", bytes(range(256)))
    expect_error(read_bvh, path, 1, "expected 'HIERARCHY', got '\\x00\\x01\\x02\\x03\\x04\\x05"
                 "\\x06\\x07\\x08'")  # fmt: skip
    m = read_bvh(write(tmp_path, "bom.bvh", "\ufeff" + BVH.replace("Leg", "Bein\u00e9")))
    assert m.skeleton.joint_names == ["Hips", "Bein\u00e9"]


def test_refuses_what_is_not_a_regular_file(tmp_path):
    expect_error(read_bvh, "/dev/zero", None, "not a regular file (a character device)")
    expect_error(read_bvh, tmp_path, None, "not a regular file (a directory)")
    fifo = tmp_path / "pipe.bvh"
    os.mkfifo(fifo)
    expect_error(read_bvh, fifo, None, "not a regular file (a FIFO)")  # at once, no writer
    asf = write(tmp_path, "t.asf", ASF)
    expect_error(read_asf, fifo, None, "not a regular file (a FIFO)")
    sk = read_asf(asf)
    expect_error(lambda p: read_amc(p, sk), "/dev/zero", None,
                 "not a regular file (a character device)")  # fmt: skip
    with pytest.raises(FileNotFoundError):
        read_bvh(tmp_path / "missing.bvh")


def test_size_cap(tmp_path, monkeypatch):
    path = write(tmp_path, "x.bvh", BVH)
    size = len(BVH)
    cap_text = "larger than the cap of 100 bytes (MOCAPTENSOR_MAX_FILE_BYTES)"
    expect_error(lambda p: read_bvh(p, max_bytes=100), path, None,
                 f"file is {size} bytes, {cap_text}")  # fmt: skip
    assert read_bvh(path, max_bytes=size).n_frames == 2
    monkeypatch.setenv("MOCAPTENSOR_MAX_FILE_BYTES", "100")
    expect_error(read_bvh, path, None, f"file is {size} bytes, {cap_text}")
    asf = write(tmp_path, "t.asf", ASF)
    expect_error(read_asf, asf, None, f"file is {len(ASF)} bytes, {cap_text}")
    monkeypatch.setenv("MOCAPTENSOR_MAX_FILE_BYTES", "1_000")
    with pytest.raises(ValueError) as info:
        read_bvh(path)
    assert str(info.value) == (
        "MOCAPTENSOR_MAX_FILE_BYTES: expected a positive number of bytes, got '1_000'"
    )
    monkeypatch.delenv("MOCAPTENSOR_MAX_FILE_BYTES")
    with pytest.raises(ValueError) as info:
        read_bvh(path, max_bytes=0)
    assert str(info.value) == "max_bytes: expected a positive int, got 0"


# ----------------------------------------------------------------------------------- ASF
ASF_ERRORS = [
    ("length-nan", edit(ASF, "length 2", "length nan"), "length nan",
     "invalid number 'nan' in length"),
    ("length-overflow", edit(ASF, "length 2", "length 1e999"), "length 1e999",
     "non-finite number '1e999' in length"),
    ("length-underscore", edit(ASF, "length 2", "length 1_0"), "length 1_0",
     "invalid number '1_0' in length"),
    ("direction-inf", edit(ASF, "direction 1 0 0", "direction 1 inf 0"), "direction 1 inf",
     "invalid number 'inf' in direction"),
    ("axis-overflow", edit(ASF, "axis 0 0 90", "axis 0 0 9e400"), "axis 0 0 9e400",
     "non-finite number '9e400' in axis"),
    ("axis-order", edit(ASF, "axis 0 0 90  XYZ", "axis 0 0 90 XXY"), "axis 0 0 90 XXY",
     "axis order must be a permutation of XYZ, got 'XXY'"),
    ("root-position-nan", edit(ASF, "position 0 0 0", "position 0 NAN 0"), "position",
     "invalid number 'NAN' in root position"),
    ("root-orientation-overflow", edit(ASF, "orientation 0 0 0", "orientation 1e999 0 0"),
     "orientation", "non-finite number '1e999' in root orientation"),
    ("root-order-repeated", edit(ASF, "order TX TY TZ", "order TX TX TZ"), "order",
     "root channel 'TX' repeated"),
    ("root-order-repeated-case", edit(ASF, "order TX TY TZ", "order TX tx TZ"), "order",
     "root channel 'tx' repeated"),
    ("root-order-length", edit(ASF, "RY RZ", "RY L"), "order",
     "unknown root channel 'L'"),
    ("root-axis", edit(ASF, "axis XYZ", "axis XY"), "   axis XY",
     "axis order must be a permutation of XYZ, got 'XY'"),
    ("dof-repeated", edit(ASF, "dof rx ry rz", "dof rx ry rx"), "dof rx ry rx",
     "dof 'rx' repeated"),
    ("dof-repeated-case", edit(ASF, "dof rx ry rz", "dof rx RX"), "dof rx RX",
     "dof 'RX' repeated"),
    ("no-root", ASF[: ASF.index(":root")], "angle deg",
     "no ':root' section with an 'order' line"),
    ("cycle", edit(ASF, "root upper\n", "lower upper\n"), "name lower",
     "bones not reachable from root: lower, upper"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "text", "needle", "message"), ASF_ERRORS, ids=[c[0] for c in ASF_ERRORS]
)
def test_asf_hostile_errors(tmp_path, name, text, needle, message):
    line = line_of(text, needle) - (1 if name == "cycle" else 0)  # a bone's 'begin' line
    expect_error(read_asf, write(tmp_path, f"{name}.asf", text), line, message)


# ----------------------------------------------------------------------------------- AMC
AMC_ERRORS = [
    ("number-skipped", edit(AMC, "\n2\n", "\n3\n"), "3", "frame number 3 follows 1 (expected 2)"),
    ("number-repeated", edit(AMC, "\n2\n", "\n1\n"), None, "frame number 1 follows 1 (expected 2)"),
    ("number-superscript", edit(AMC, "\n2\n", "\n\u00b2\n"), "\u00b2", "unknown bone '\u00b2'"),
    ("number-signed", edit(AMC, "\n2\n", "\n+2\n"), "+2", "unknown bone '+2'"),
    ("value-nan", edit(AMC, "lower 90", "lower nan"), "lower nan",
     "invalid number 'nan' in bone 'lower'"),
    ("value-overflow", edit(AMC, "lower 90", "lower -1e999"), "lower -1e999",
     "non-finite number '-1e999' in bone 'lower'"),
    ("value-underscore", edit(AMC, "upper 90 0 0", "upper 9_0 0 0"), "upper 9_0",
     "invalid number '9_0' in bone 'upper'"),
    ("no-frames", ":FULLY-SPECIFIED\n:DEGREES\n", ":DEGREES", "no frames"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "text", "needle", "message"), AMC_ERRORS, ids=[c[0] for c in AMC_ERRORS]
)
def test_amc_hostile_errors(tmp_path, name, text, needle, message):
    sk = read_asf(write(tmp_path, "t.asf", ASF))
    lines = text.splitlines()
    line = 7 if needle is None else next(n for n, s in enumerate(lines, 1) if s.startswith(needle))
    expect_error(lambda p: read_amc(p, sk), write(tmp_path, f"{name}.amc", text), line, message)


def test_amc_frames_count_from_the_first_number(tmp_path):
    sk = read_asf(write(tmp_path, "t.asf", ASF))
    m = read_amc(write(tmp_path, "a.amc", AMC.replace("\n1\n", "\n41\n").replace("\n2\n", "\n42\n")),
                 sk)  # fmt: skip
    np.testing.assert_array_equal(m.frames[:, -1], [0, 90])
    with pytest.raises(ValueError) as info:
        read_amc(write(tmp_path, "a.amc", AMC), sk, frame_rate=float("inf"))
    assert str(info.value) == "frame_rate: expected a positive finite number, got inf"


# ------------------------------------------------------------------------- number grammar
OK = ["0", "-0", "+7", "1.", ".5", "1.5e3", "1E+3", "1e-3", "007", "4e-324", "1e-400"]
INVALID = [
    "1_0", "1__0", "_1", "1_", "inf", "-inf", "Infinity", "nan", "NaN", "-nan", "1e", "e5",
    ".", "-", "+", "", "1.2.3", "0x1f", "1e5.0", "\u0661", "\u00b2", "\uff11", "1\u00a0",
    "1d3", "1f", "--1", "+-1", "1e+-3", " 1",
]  # fmt: skip
NON_FINITE = ["1e999", "-1e999", "1" * 400]


@pytest.mark.parametrize("token", OK + INVALID + NON_FINITE)
def test_fast_and_strict_number_parsing_agree(token):
    if token in OK:
        expected: object = float(token)
    else:
        kind = "invalid" if token in INVALID else "non-finite"
        expected = f"w:1: {kind} number {token!r} in t"
    try:
        strict: object = mtext.parse_number(token, "w:1", "t")
    except ValueError as e:
        strict = str(e)
    try:
        fast: object = mtext.parse_numbers(["1", token, "2"], "w:1", "t")[1]
    except ValueError as e:
        fast = str(e)
    assert strict == expected
    assert fast == expected


def test_fast_parsing_keeps_finite_values_whose_sum_overflows():
    assert mtext.parse_numbers(["1e308", "1e308"], "w:1", "t") == [1e308, 1e308]


def test_parse_int():
    assert mtext.parse_int("-12", "w:3", "count") == -12
    with pytest.raises(ValueError) as info:
        mtext.parse_int("1_2", "w:3", "count")
    assert str(info.value) == "w:3: invalid count '1_2'"
