"""C3D marker files: read_c3d, positions features of markers, corpora of C3D takes, bad files."""

import re
import sys
import warnings

import c3d
import numpy as np
import pytest

import mocaptensor as mct
from mocaptensor.corpus import load_corpus, read_motion
from mocaptensor.features import FeatureSpec, feature_channels, features
from mocaptensor.mocap.c3d import read_c3d
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus

POSITIONS = FeatureSpec(representation="positions", heading=None, n_frames=16)


def write_c3d(path, xyz, labels, rate=100.0, invalid=None, scale=-1.0):
    """Write marker trajectories xyz (F, M, 3) with c3d.Writer; `invalid` (F, M) marks residual
    -1 samples. scale < 0: float32 storage; > 0: int16 times scale."""
    xyz = np.asarray(xyz, dtype=np.float64)
    f, m, _ = xyz.shape
    residual = np.zeros((f, m, 1))
    if invalid is not None:
        residual[invalid] = -1.0
    writer = c3d.Writer(point_rate=rate, point_scale=scale)
    writer.set_point_labels(labels)
    writer.add_frames([
        (np.concatenate([xyz[k], residual[k], np.zeros((m, 1))], axis=1).astype(np.float32),
         np.zeros((0, 0)))
        for k in range(f)
    ])  # fmt: skip
    with warnings.catch_warnings():  # "No analog data found in file."
        warnings.simplefilter("ignore")
        with open(path, "wb") as handle:
            writer.write(handle)
    return path


def _trajectories(seed, f=12, m=4):
    """Marker coordinates on a 1/8 mm grid (exact in float32), markers apart."""
    rng = np.random.default_rng(seed)
    xyz = np.round(rng.normal(scale=300.0, size=(f, m, 3)) * 8) / 8
    return xyz + 1000.0 * np.arange(m)[None, :, None]


# ----------------------------------------------------------------------------------- reading
@pytest.mark.parametrize("scale", [-1.0, 0.125])
def test_read_c3d_round_trip(tmp_path, scale):
    xyz = _trajectories(1)
    labels = ["LASI", "RASI", "LPSI", "RPSI"]
    path = write_c3d(tmp_path / "take.c3d", xyz, labels, rate=120.0, scale=scale)
    motion = read_c3d(path)
    assert motion.skeleton.joint_names == labels
    assert motion.channels[:4] == ["LASI.Xposition", "LASI.Yposition", "LASI.Zposition",
                                   "RASI.Xposition"]  # fmt: skip
    assert motion.frame_rate == 120.0 and motion.source == str(path)
    assert all(j.parent == -1 for j in motion.skeleton.joints)
    np.testing.assert_array_equal(motion.positions(), xyz)
    np.testing.assert_array_equal(motion.frames, xyz.reshape(12, 12))
    # read_motion dispatches on the suffix, in any case
    upper = write_c3d(tmp_path / "TAKE.C3D", xyz, labels, rate=120.0, scale=scale)
    np.testing.assert_array_equal(read_motion(upper).positions(), xyz)


def test_invalid_samples_are_interpolated_and_ends_held(tmp_path):
    f = 8
    xyz = np.zeros((f, 2, 3))
    xyz[:, 0] = np.arange(f)[:, None] * np.array([10.0, -2.0, 0.5])  # linear in time
    xyz[:, 1] = 100.0 + np.arange(f)[:, None]
    invalid = np.zeros((f, 2), dtype=bool)
    invalid[[2, 3, 5], 0] = True  # inner gaps: the line again
    invalid[[0, 1], 1] = True  # before the first valid sample: held at frame 2
    invalid[7, 1] = True  # after the last: held at frame 6
    motion = read_c3d(write_c3d(tmp_path / "gaps.c3d", np.where(invalid[..., None], 0.0, xyz),
                                ["A", "B"], invalid=invalid))  # fmt: skip
    expected = xyz.copy()
    expected[[0, 1], 1] = xyz[2, 1]
    expected[7, 1] = xyz[6, 1]
    np.testing.assert_array_equal(motion.positions(), expected)


def test_marker_never_seen_is_an_error(tmp_path):
    invalid = np.zeros((5, 2), dtype=bool)
    invalid[:, 1] = True
    path = write_c3d(tmp_path / "lost.c3d", _trajectories(2, 5, 2), ["A", "B"], invalid=invalid)
    with pytest.raises(ValueError, match=f"^{re.escape(str(path))}: marker 'B' has no valid "
                                         "sample$"):  # fmt: skip
        read_c3d(path)


def test_repeated_label_is_an_error(tmp_path):
    path = write_c3d(tmp_path / "dup.c3d", _trajectories(3, 4, 3), ["A", "B", "A"])
    with pytest.raises(ValueError, match=f"^{re.escape(str(path))}: two markers are labelled "
                                         "'A'$"):  # fmt: skip
        read_c3d(path)


# -------------------------------------------------------------------------------- bad files
def _raises(path, message):
    return pytest.raises(ValueError, match="^" + re.escape(f"{path}: {message}") + "$")


def test_empty_file(tmp_path):
    path = tmp_path / "empty.c3d"
    path.write_bytes(b"")
    with _raises(path, "empty file, not a C3D file"):
        read_c3d(path)


def test_garbage_file(tmp_path):
    data = bytearray(np.random.default_rng(4).bytes(3000))
    data[1] = 0x00
    path = tmp_path / "garbage.c3d"
    path.write_bytes(bytes(data))
    with _raises(path, "not a C3D file (no C3D signature 0x50 in byte 2)"):
        read_c3d(path)


def test_unknown_processor_type(tmp_path):
    path = write_c3d(tmp_path / "proc.c3d", _trajectories(5, 3, 2), ["A", "B"])
    data = bytearray(path.read_bytes())
    data[(data[0] - 1) * 512 + 3] = 0  # processor type
    path.write_bytes(bytes(data))
    with _raises(path, "not a C3D file (processor type 0 in its parameter section; expected "
                       "84, 85 or 86)"):  # fmt: skip
        read_c3d(path)


def test_truncated_files(tmp_path):
    good = write_c3d(tmp_path / "good.c3d", _trajectories(6, 20, 3), ["A", "B", "C"])
    data = good.read_bytes()
    start = (data[0] - 1) * 512
    end = start + data[start + 2] * 512
    header = tmp_path / "header.c3d"
    header.write_bytes(data[:300])
    with _raises(header, "truncated C3D file (300 bytes, shorter than its header)"):
        read_c3d(header)
    no_params = tmp_path / "no_params.c3d"
    no_params.write_bytes(data[:512])
    with _raises(no_params, "truncated C3D file (its parameter section is missing)"):
        read_c3d(no_params)
    params = tmp_path / "params.c3d"
    params.write_bytes(data[: start + 100])
    with _raises(params, f"truncated C3D file ({start + 100} bytes; its parameter section ends "
                         f"at byte {end})"):  # fmt: skip
        read_c3d(params)
    frames = tmp_path / "frames.c3d"
    data_start = (int.from_bytes(data[16:18], "little") - 1) * 512  # header word 9: data block
    frames.write_bytes(data[: data_start + 7 * 3 * 16 + 5])  # 7 whole frames of 3 float markers
    with _raises(frames, "truncated C3D file (the header announces 20 frames, the file holds 7)"):
        read_c3d(frames)


def test_library_failure_names_the_file(tmp_path):
    path = write_c3d(tmp_path / "count.c3d", _trajectories(7, 3, 2), ["A", "B"])
    data = bytearray(path.read_bytes())
    data[2] = 0  # header's point count disagrees with POINT:USED: the library refuses
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="^" + re.escape(f"{path}: not a readable C3D file (")
                       + r"AssertionError: .+\)$"):  # fmt: skip
        read_c3d(path)


def test_missing_library_names_the_extra(tmp_path, monkeypatch):
    path = write_c3d(tmp_path / "take.c3d", _trajectories(8, 3, 2), ["A", "B"])
    monkeypatch.setitem(sys.modules, "c3d", None)  # import c3d now raises ImportError
    with pytest.raises(ImportError, match=re.escape(
            "read_c3d needs the package 'c3d'; install it with `pip install mocaptensor[c3d]` "
            "(or `pip install c3d`)")):  # fmt: skip
        read_c3d(path)


# -------------------------------------------------------------------------------- features
def test_positions_features_of_markers(tmp_path):
    xyz = _trajectories(9, 16, 4)
    motion = read_c3d(write_c3d(tmp_path / "take.c3d", xyz, ["A", "B", "C", "D"]))
    # relative to the heading marker (the first), over the first frame's spread about the centroid
    size = np.linalg.norm(xyz[0] - xyz[0].mean(axis=0), axis=1).sum()
    expected = ((xyz - xyz[:, :1]) / size)[:, 1:].reshape(16, 9)  # n_frames = F: no resampling
    assert feature_channels(motion, POSITIONS) == [f"{m}.pos_{a}" for m in "BCD" for a in "xyz"]
    np.testing.assert_allclose(features(motion, POSITIONS), expected.ravel(), rtol=0, atol=1e-12)
    # another heading marker, and a subset of the markers
    spec = FeatureSpec(representation="positions", heading=None, n_frames=16, heading_joint="C",
                       include=("A", "D"))  # fmt: skip
    expected = ((xyz - xyz[:, 2:3]) / size)[:, [0, 3]].reshape(16, 6)
    np.testing.assert_allclose(features(motion, spec), expected.ravel(), rtol=0, atol=1e-12)
    # the same take twice as large gives the same features
    big = read_c3d(write_c3d(tmp_path / "big.c3d", 2 * xyz, ["A", "B", "C", "D"]))
    np.testing.assert_allclose(features(big, POSITIONS), features(motion, POSITIONS), atol=1e-12)


def test_positions_features_of_markers_need_heading_none(tmp_path):
    motion = read_c3d(write_c3d(tmp_path / "take.c3d", _trajectories(10, 5, 3), ["A", "B", "C"]))
    with pytest.raises(ValueError, match=re.escape(
            "positions: a motion of unconnected points (markers) has no orientation to take a "
            "heading from; use FeatureSpec(heading=None), not heading='mean'")):  # fmt: skip
        features(motion, FeatureSpec(representation="positions"))
    still_path = write_c3d(tmp_path / "still.c3d", np.ones((5, 3, 3)), ["A", "B", "C"])
    still = read_c3d(still_path)
    # a features error names the file first (features.naming_source)
    with pytest.raises(ValueError, match=rf"^{re.escape(str(still_path))}: positions: the points "
                                         "all coincide in the first frame$"):  # fmt: skip
        features(still, POSITIONS)


# ---------------------------------------------------------------------------------- corpora
def _gait_markers(folder, n_people=4, emotions=("normal", "sad", "happy")):
    """The synthetic gait corpus's joint positions written as C3D markers, one file per take."""
    takes = synthesize_gait_corpus(n_people=n_people, emotions=emotions, n_frames=48, seed=11)
    for person, emotion, motion in takes:
        write_c3d(folder / f"{person}_{emotion}.c3d", motion.positions(),
                  motion.skeleton.joint_names, rate=motion.frame_rate)  # fmt: skip
    return takes


def test_c3d_corpus_leave_one_subject_out(tmp_path):
    takes = _gait_markers(tmp_path)
    # trajectories (n_frames = F: no resampling) against the positions written, as float32
    spec = FeatureSpec(representation="positions", heading=None, n_frames=48)
    corpus = load_corpus(tmp_path, pattern="{subject}_{action}.c3d", spec=spec)
    n_markers = len(takes[0][2].skeleton.joint_names)
    assert corpus.shape == (4, 3, 48 * 3 * (n_markers - 1))
    assert corpus.actions == ["happy", "normal", "sad"]
    for person, emotion, motion in takes:
        xyz = motion.positions().astype(np.float32).astype(np.float64)
        size = np.linalg.norm(xyz[0] - xyz[0].mean(axis=0), axis=1).sum()
        expected = ((xyz - xyz[:, :1]) / size)[:, 1:].ravel()
        cell = corpus.tensor[corpus.subjects.index(person), corpus.actions.index(emotion)]
        np.testing.assert_allclose(cell, expected, rtol=0, atol=1e-12)
    # recognition: per-marker statistics and speeds tell the emotions apart for every person
    spec = FeatureSpec(representation="positions", heading=None, summary="stats+velocity")
    corpus = load_corpus(tmp_path, pattern="{subject}_{action}.c3d", spec=spec)
    result = mct.leave_one_subject_out(
        corpus.take_vectors, corpus.take_subjects, corpus.take_actions, method="nearest"
    )
    np.testing.assert_array_equal(result.confusion, 4 * np.eye(3, dtype=np.int64))
    assert result.accuracy == 1.0


def test_c3d_corpus_with_different_markers(tmp_path):
    xyz = _trajectories(12, 6, 3)
    write_c3d(tmp_path / "p1_walk.c3d", xyz, ["A", "B", "C"])
    write_c3d(tmp_path / "p2_walk.c3d", xyz, ["A", "X", "C"])
    with _raises(tmp_path / "p2_walk.c3d", f"its markers differ from those of "
                 f"{tmp_path / 'p1_walk.c3d'}: marker 1 is 'X' here and 'B' there"):  # fmt: skip
        load_corpus(tmp_path, pattern="{subject}_{action}.c3d", spec=POSITIONS)
    write_c3d(tmp_path / "p2_walk.c3d", xyz[:, :2], ["A", "B"])
    with _raises(tmp_path / "p2_walk.c3d", f"its markers differ from those of "
                 f"{tmp_path / 'p1_walk.c3d'}: marker 2 is none here and 'C' there"):  # fmt: skip
        load_corpus(tmp_path, pattern="{subject}_{action}.c3d", spec=POSITIONS)


# Files the library's writer refuses to make (no markers, no frames, no rate, no labels): a
# reader over a good file that reports them.
@pytest.mark.parametrize(
    "override, message",
    [
        ({"point_used": 0}, "no markers (POINT:USED is 0)"),
        ({"frame_count": 0, "read_frames": lambda self: iter(())}, "no frames"),
        ({"point_rate": 0.0}, "POINT:RATE must be positive, got 0.0"),
        ({"get": lambda self, key: None if "LABELS" in key else self.real.get(key)},
         "2 markers but 0 labels in POINT:LABELS"),
    ],
)  # fmt: skip
def test_reader_reports_are_checked(tmp_path, monkeypatch, override, message):
    path = write_c3d(tmp_path / "take.c3d", _trajectories(13, 4, 2), ["A", "B"])
    real = c3d.Reader

    class Reporting:
        def __init__(self, handle):
            self.real = real(handle)

        def __getattr__(self, name):
            return getattr(self.real, name)

    for name, value in override.items():
        setattr(Reporting, name, value)
    monkeypatch.setattr(c3d, "Reader", Reporting)
    with _raises(path, message):
        read_c3d(path)


def test_empty_label_is_an_error(tmp_path):
    path = write_c3d(tmp_path / "blank.c3d", _trajectories(14, 4, 2), ["A", "  "])
    with _raises(path, "marker 1 has an empty label"):
        read_c3d(path)
