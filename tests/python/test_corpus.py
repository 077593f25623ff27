"""Synthetic gait corpus, corpus loaders (folders, CSV, HDM05, Bandai) and rendering."""

import csv
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from mocaptensor.corpus import (
    BANDAI_CONTENTS,
    BANDAI_STYLES,
    data_root,
    load_bandai,
    load_corpus,
    load_hdm05,
)
from mocaptensor.features import FeatureSpec, features
from mocaptensor.mocap.bvh import read_bvh, write_bvh
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus, write_corpus
from mocaptensor.render import plot_confusion, render_side_by_side

NO_DATA = "MOCAPTENSOR_DATA not set and ../shared/data absent"


# ------------------------------------------------------------------------------------ synth
def test_synth_is_deterministic_and_shaped():
    a = synthesize_gait_corpus(seed=5)
    b = synthesize_gait_corpus(seed=5)
    assert [(p, e) for p, e, _ in a][:4] == [
        ("person01", "normal"), ("person01", "sad"), ("person01", "happy"), ("person02", "normal")
    ]  # fmt: skip
    assert len(a) == 30
    for (_, _, x), (_, _, y) in zip(a, b, strict=True):
        assert x.frames.shape == (64, 45)
        np.testing.assert_array_equal(x.frames, y.frames)
        assert x.frame_rate == y.frame_rate
    c = synthesize_gait_corpus(seed=6)
    assert not np.allclose(a[0][2].frames, c[0][2].frames)
    # A take depends only on (seed, person, emotion).
    d = synthesize_gait_corpus(n_people=3, emotions=("happy", "angry"), seed=5)
    np.testing.assert_array_equal(d[0][2].frames, a[2][2].frames)
    with pytest.raises(ValueError, match="emotion"):
        synthesize_gait_corpus(emotions=("bored",))


def test_synth_emotions_modulate_the_gait():
    takes = synthesize_gait_corpus(n_people=6, emotions=("normal", "sad", "happy"), seed=0)
    by = {(p, e): m for p, e, m in takes}
    for p in {p for p, _, _ in takes}:
        hip = {e: np.ptp(by[p, e].frames[:, by[p, e].channel_index("LeftUpLeg.Xrotation")])
               for e in ("normal", "sad", "happy")}  # fmt: skip
        assert hip["sad"] < hip["normal"] < hip["happy"]
        # Sad: head and spine bent forward (positive X), slower cadence (lower frame rate).
        spine = {e: by[p, e].frames[:, by[p, e].channel_index("Spine.Xrotation")].mean()
                 for e in ("normal", "sad")}  # fmt: skip
        assert spine["sad"] > spine["normal"] + 5
        assert by[p, "sad"].frame_rate < by[p, "normal"].frame_rate < by[p, "happy"].frame_rate
        # Happy: arms held out further.
        arm = {e: by[p, e].frames[:, by[p, e].channel_index("LeftArm.Zrotation")].mean()
               for e in ("normal", "happy")}  # fmt: skip
        assert arm["happy"] > arm["normal"] + 5


def test_synth_figure_stands_on_the_ground():
    _, _, m = synthesize_gait_corpus(n_people=1, emotions=("normal",))[0]
    p = m.positions(end_sites=True)
    low = p[..., 1].min(axis=1)  # lowest point per frame: a foot
    assert np.all(np.abs(low) < 8.0)
    assert 150 < p[..., 1].max() < 200  # head top of a figure of about 170 cm
    assert p[-1, 0, 2] > p[0, 0, 2] + 100  # walks forward (+Z)


# ------------------------------------------------------------------------------------ corpus
@pytest.fixture(scope="module")
def synth_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synth")
    paths = write_corpus(folder, n_people=4, emotions=("normal", "sad", "happy"), seed=1)
    return folder, paths


def test_write_corpus_loads_back(synth_folder):
    folder, paths = synth_folder
    assert [p.name for p in paths[:2]] == ["person01_normal.bvh", "person01_sad.bvh"]
    spec = FeatureSpec(n_frames=32)
    corpus = load_corpus(folder, pattern="{subject}_{action}.bvh", spec=spec,
                         actions=("normal", "sad", "happy"))  # fmt: skip
    assert corpus.shape == (4, 3, 32 * 42)
    assert corpus.tensor.flags.c_contiguous and corpus.tensor.dtype == np.float64
    assert corpus.subjects == ["person01", "person02", "person03", "person04"]
    assert corpus.actions == ["normal", "sad", "happy"]
    assert len(corpus.feature_names) == corpus.shape[2]
    takes = synthesize_gait_corpus(n_people=4, emotions=("normal", "sad", "happy"), seed=1)
    for person, emotion, motion in takes:
        i, j = corpus.subjects.index(person), corpus.actions.index(emotion)
        np.testing.assert_allclose(corpus.tensor[i, j], features(motion, spec), atol=1e-12)
        assert corpus.cell_takes[i][j] == [str(folder / f"{person}_{emotion}.bvh")]
    assert corpus.n_takes == 12
    listed = list(corpus.takes())
    assert len(listed) == 12 and listed[0][1:] == ("person01", "happy")  # path order
    np.testing.assert_array_equal(listed[0][0], corpus.take_vectors[0])


def test_several_takes_mean_and_first(tmp_path):
    takes = synthesize_gait_corpus(n_people=2, emotions=("normal", "sad"), seed=2)
    extra = synthesize_gait_corpus(n_people=2, emotions=("normal", "sad"), seed=9)
    for k, group in enumerate((takes, extra)):
        for person, emotion, motion in group:
            write_bvh(tmp_path / f"{person}_{emotion}_{k:03d}.bvh", motion)
    spec = FeatureSpec(n_frames=16)
    pattern = "{subject}_{action}_{take}.bvh"
    mean = load_corpus(tmp_path, pattern=pattern, spec=spec)
    first = load_corpus(tmp_path, pattern=pattern, spec=spec, take="first")
    a, b = features(takes[0][2], spec), features(extra[0][2], spec)
    np.testing.assert_allclose(mean.tensor[0, 0], (a + b) / 2, atol=1e-12)
    np.testing.assert_allclose(first.tensor[0, 0], a, atol=1e-12)
    assert len(mean.cell_takes[0][0]) == 2 and len(first.cell_takes[0][0]) == 1
    assert mean.n_takes == first.n_takes == 8


def _corpus_with_bad_files(folder):
    """2 people x 2 actions, 2 takes a cell, and 3 bad takes (one in two cells, a file of
    other channels) beside the good ones."""
    for k, seed in enumerate((2, 9)):
        for person, emotion, motion in synthesize_gait_corpus(2, ("normal", "sad"), seed=seed):
            write_bvh(folder / f"{person}_{emotion}_{k:03d}.bvh", motion)
    (folder / "person01_normal_007.bvh").write_text("HIERARCHY\nROOT hips\n")
    (folder / "person02_sad_008.bvh").write_bytes(b"\x00\xff" * 10)
    text = (folder / "person02_normal_000.bvh").read_text()  # a joint renamed: other channels
    (folder / "person02_normal_009.bvh").write_text(re.sub(r"JOINT (\S+)", "JOINT other", text, count=1))
    return "{subject}_{action}_{take}.bvh"


def test_skip_bad_lists_every_bad_file_and_goes_on(tmp_path):
    pattern = _corpus_with_bad_files(tmp_path)
    spec = FeatureSpec(n_frames=16)
    with pytest.raises(ValueError, match=r"person01_normal_007\.bvh"):  # the first, by path
        load_corpus(tmp_path, pattern=pattern, spec=spec)
    corpus = load_corpus(tmp_path, pattern=pattern, spec=spec, skip_bad=True)
    names = [Path(p).name for p, _ in corpus.skipped]
    assert names == ["person01_normal_007.bvh", "person02_normal_009.bvh",
                     "person02_sad_008.bvh"]  # fmt: skip
    for path, reason in corpus.skipped:
        assert reason and "\n" not in reason and Path(path).name in reason, reason
    assert corpus.n_takes == 8 and corpus.shape[:2] == (2, 2)
    (tmp_path / "good").mkdir()
    for f in tmp_path.glob("*_00[01].bvh"):
        shutil.copy(f, tmp_path / "good")
    good = load_corpus(tmp_path / "good", pattern=pattern, spec=spec)
    np.testing.assert_array_equal(corpus.tensor, good.tensor)
    assert good.skipped == []


def test_skip_bad_still_refuses_an_empty_cell(tmp_path):
    pattern = _corpus_with_bad_files(tmp_path)
    for k in (0, 1):
        (tmp_path / f"person01_sad_{k:03d}.bvh").write_text("HIERARCHY\n")
    with pytest.raises(ValueError, match=r"no take for \(subject, action\) \('person01', 'sad'\) "
                       r"after skipping 5 bad file\(s\)"):  # fmt: skip
        load_corpus(tmp_path, pattern=pattern, spec=FeatureSpec(n_frames=16), skip_bad=True)
    for f in tmp_path.iterdir():
        f.write_text("HIERARCHY\n")
    with pytest.raises(ValueError, match=r"all 11 files are bad; the first: "):
        load_corpus(tmp_path, pattern=pattern, skip_bad=True)


def test_index_csv_and_missing_cells(synth_folder, tmp_path):
    folder, paths = synth_folder
    index = tmp_path / "index.csv"
    with open(index, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["path", "subject", "action"])
        for p in paths:
            person, emotion = p.stem.split("_")
            w.writerow([p.name, person, emotion])
    spec = FeatureSpec(n_frames=8)
    by_csv = load_corpus(folder, index_csv=index, spec=spec)
    by_pattern = load_corpus(folder, pattern="{subject}_{action}.bvh", spec=spec)
    np.testing.assert_array_equal(by_csv.tensor, by_pattern.tensor)
    with pytest.raises(
        ValueError, match=r"no take for \(subject, action\) \('person05', 'happy'\)"
    ):
        load_corpus(folder, index_csv=index, spec=spec, subjects=("person01", "person05"))
    with pytest.raises(ValueError, match="exactly one of pattern and index_csv"):
        load_corpus(folder, spec=spec)
    with pytest.raises(ValueError, match="no file matches"):
        load_corpus(folder, pattern="{subject}-{action}.amc")
    (tmp_path / "bad.csv").write_text("file,subject,action\nx,y,z\n")
    with pytest.raises(ValueError, match=r"bad\.csv:1: missing column\(s\) path"):
        load_corpus(folder, index_csv=tmp_path / "bad.csv")


def test_corpus_xcorr_alignment(synth_folder):
    folder, _ = synth_folder
    spec = FeatureSpec(n_frames=64, phase="xcorr")
    corpus = load_corpus(folder, pattern="{subject}_{action}.bvh", spec=spec)
    plain = load_corpus(folder, pattern="{subject}_{action}.bvh", spec=FeatureSpec(n_frames=64))
    np.testing.assert_allclose(corpus.take_vectors[0], plain.take_vectors[0], atol=1e-12)
    # Alignment brings every take closer to the reference (the first take).
    ref = corpus.take_vectors[0]
    d_aligned = np.linalg.norm(corpus.take_vectors - ref, axis=1)
    d_plain = np.linalg.norm(plain.take_vectors - ref, axis=1)
    assert np.all(d_aligned <= d_plain + 1e-9) and np.any(d_aligned < d_plain - 1e-3)


# ------------------------------------------------------------------------------ real corpora
def test_data_root_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("MOCAPTENSOR_DATA", str(tmp_path))
    assert data_root() == tmp_path
    with pytest.raises(FileNotFoundError):
        load_hdm05()  # tmp_path has no hdm05_subset/index.csv


def _real(name):
    root = data_root()
    if root is None:
        pytest.skip(NO_DATA)
    if not (root / name).is_dir():
        pytest.skip(f"{root / name} absent")
    return root / name


@pytest.fixture(scope="module")
def hdm05():
    return load_hdm05(_real("hdm05_subset"))


@pytest.fixture(scope="module")
def bandai():
    return load_bandai(_real("bandai_dataset1"))


def test_hdm05_corpus(hdm05):
    assert hdm05.shape == (5, 11, 64 * 59)  # 62 channels minus the root translation
    assert hdm05.subjects == ["bd", "bk", "dg", "mm", "tr"]
    assert hdm05.actions[0] == "depositFloorR" and hdm05.actions[-1] == "throwBasketball"
    assert hdm05.n_takes == 288
    assert any(p.endswith(".AMC") for p in hdm05.take_paths)
    assert np.all(np.isfinite(hdm05.tensor))
    # Unbalanced takes: depositFloorR has 8 takes for mm (see MANIFEST.md).
    assert len(hdm05.cell_takes[3][0]) == 8
    counts = np.zeros((5, 11), dtype=int)
    np.add.at(counts, (hdm05.take_subjects, hdm05.take_actions), 1)
    assert counts.sum() == 288 and counts.min() >= 2


def test_bandai_corpus(bandai):
    assert bandai.shape == (10, 15, 64 * 66)  # 22 joints x 3 rotations
    assert bandai.subjects == list(BANDAI_CONTENTS)
    assert bandai.actions == list(BANDAI_STYLES)
    assert bandai.n_takes == 165
    assert all(len(bandai.cell_takes[0][j]) == 2 for j in range(15))  # walk: two takes
    assert all(len(bandai.cell_takes[i][j]) == 1 for i in range(1, 10) for j in range(15))
    assert np.all(np.isfinite(bandai.tensor))


def test_bandai_frame_rate():
    root = _real("bandai_dataset1")
    m = read_bvh(root / "data" / "dataset-1_bow_sad_001.bvh")
    assert m.frame_rate == pytest.approx(30.0, rel=1e-5)
    assert m.skeleton.n_joints == 22 and m.skeleton.joints[1].name == "Hips"


# ------------------------------------------------------------------------------------ render
PNG = b"\x89PNG\r\n\x1a\n"


def test_render_writes_pngs(tmp_path):
    takes = synthesize_gait_corpus(n_people=1, emotions=("normal", "sad"))
    out = tmp_path / "walks.png"
    render_side_by_side(takes[0][2], takes[1][2], out, titles=("normal", "sad"), n_frames=4)
    assert out.read_bytes()[:8] == PNG
    conf = tmp_path / "conf.png"
    plot_confusion(np.array([[3, 1], [0, 4]]), ["a", "b"], conf, "test")
    assert conf.read_bytes()[:8] == PNG
    with pytest.raises(ValueError, match=r"matrix: expected shape \(K, K\)"):
        plot_confusion(np.zeros((2, 3)), ["a", "b"], conf)
    with pytest.raises(ValueError, match="labels"):
        plot_confusion(np.zeros((2, 2)), ["a"], conf)
