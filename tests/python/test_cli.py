"""The ``mocaptensor`` command line: demo, evaluate, recognize and info, and its error messages.

``main([...])`` runs in-process; a few runs go through ``python -m mocaptensor`` to check what a
user sees (exit status, no traceback). Corpora are tiny synthetic gait corpora (BVH) in tmp_path,
resampled to 16 frames, so each run takes about a second.
"""

from __future__ import annotations

import copy
import csv
import os
import re
import shutil
import subprocess
import sys

import pytest

import mocaptensor as mct
from mocaptensor.cli import main
from mocaptensor.corpus import load_corpus, read_motion
from mocaptensor.features import FeatureSpec, features
from mocaptensor.mocap.bvh import write_bvh
from mocaptensor.mocap.gait_corpus import write_corpus
from mocaptensor.mocap.motion import Motion

PNG = b"\x89PNG\r\n\x1a\n"
PATTERN = "{subject}_{action}.bvh"
FRAMES = 16
EMOTIONS = ("normal", "sad", "happy")


@pytest.fixture(scope="module")
def corpus_dir(tmp_path_factory):
    """Three people x three emotions, one BVH take each."""
    folder = tmp_path_factory.mktemp("corpus")
    write_corpus(folder, n_people=3, emotions=EMOTIONS, seed=3)
    return folder


def _run(capsys, *argv):
    """``main(argv)`` as the shell would see it: (exit status, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as e:  # argparse, and the CLI's own checks (a message as the code)
        if isinstance(e.code, str):
            print(e.code, file=sys.stderr)
            code = 1
        else:
            code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def _printed_result(out):
    """(correct, queries, {true: {recognized: count}}) from the text of an evaluation."""
    m = re.search(r"accuracy ([\d.]+)% \((\d+)/(\d+) queries", out)
    assert m, out
    correct, n = int(m.group(2)), int(m.group(3))
    assert float(m.group(1)) == pytest.approx(100 * correct / n, abs=0.05)
    lines = out.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("confusion (rows: true"))
    labels = lines[start + 1].split()
    rows = {}
    for line in lines[start + 2 : start + 2 + len(labels)]:
        label, *counts = line.split()
        rows[label] = dict(zip(labels, map(int, counts)))
    return correct, n, rows


def _check_against_api(out, folder, **load):
    """The printed accuracy and confusion are those of mocaptensor.leave_one_subject_out."""
    corpus = load_corpus(folder, spec=FeatureSpec(n_frames=FRAMES), **load)
    res = mct.leave_one_subject_out(
        corpus.take_vectors,
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
    )
    correct, n, rows = _printed_result(out)
    assert n == corpus.n_takes and correct == round(res.accuracy * n)
    classes = list(res.classes)
    expected = {t: dict(zip(classes, map(int, row))) for t, row in zip(classes, res.confusion)}
    assert rows == expected
    assert f"T = {corpus.shape[2]}" in out
    return res


# ------------------------------------------------------------------------------------- demo
def test_demo_writes_the_corpus_prints_the_evaluation_and_draws_pngs(tmp_path, capsys):
    out_dir = tmp_path / "demo"
    code, out, err = _run(capsys, "demo", "--out", out_dir, "--people", 3, "--frames", FRAMES,
                          "--seed", 4, "--quiet")  # fmt: skip
    assert code == 0, err
    folder = out_dir / "demo-corpus"
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        f"person{p:02d}_{e}.bvh" for p in (1, 2, 3) for e in EMOTIONS
    )
    _check_against_api(out, folder, pattern=PATTERN)
    assert "OpenCL device:" in out
    for name in ("confusion.png", "query_and_match.png"):
        assert (out_dir / name).read_bytes()[:8] == PNG
        assert f"wrote {out_dir / name}" in out


# --------------------------------------------------------------------------------- evaluate
def test_evaluate_a_folder_by_pattern_and_by_index(corpus_dir, tmp_path, capsys, monkeypatch):
    code, out, err = _run(capsys, "evaluate", corpus_dir, "--pattern", PATTERN,
                          "--frames", FRAMES, "--out", tmp_path / "a", "--quiet")  # fmt: skip
    assert code == 0, err
    _check_against_api(out, corpus_dir, pattern=PATTERN)
    assert (tmp_path / "a" / "confusion.png").read_bytes()[:8] == PNG
    # an index CSV, named relative to the current folder; its paths relative to the corpus
    index = tmp_path / "index.csv"
    with open(index, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["path", "subject", "action"])
        for p in sorted(corpus_dir.glob("*.bvh")):
            w.writerow([p.name, *p.stem.split("_")])
    monkeypatch.chdir(tmp_path)
    code, by_index, err = _run(capsys, "evaluate", corpus_dir, "--index", "index.csv",
                               "--frames", FRAMES, "--out", "b", "--quiet")  # fmt: skip
    assert code == 0, err
    assert _printed_result(by_index) == _printed_result(out)
    assert (tmp_path / "b" / "confusion.png").read_bytes()[:8] == PNG


def test_evaluate_shows_a_progress_bar(corpus_dir, tmp_path, capsys):
    code, _, err = _run(capsys, "evaluate", corpus_dir, "--pattern", PATTERN,
                        "--frames", FRAMES, "--out", tmp_path)  # fmt: skip
    assert code == 0
    assert "leave one subject out" in err and "3/3" in err


# -------------------------------------------------------------------------------- recognize
def test_recognize_motion_files(corpus_dir, tmp_path, capsys):
    # two walks of a fourth person, not in the corpus
    new = write_corpus(tmp_path / "new", n_people=1, emotions=("sad", "happy"), seed=11)
    code, out, err = _run(capsys, "recognize", *new, "--corpus", corpus_dir,
                          "--pattern", PATTERN, "--frames", FRAMES, "--quiet")  # fmt: skip
    assert code == 0, err
    corpus = load_corpus(corpus_dir, pattern=PATTERN, spec=FeatureSpec(n_frames=FRAMES))
    model = mct.MotionRecognizer().fit(
        corpus.take_vectors,
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
    )
    lines = out.splitlines()
    assert len(lines) == len(new)
    for line, path in zip(lines, new):
        r = model.recognize(features(read_motion(path), corpus.spec))
        assert line == f"{path}: action {r.action} (nearest subject {r.subject})"


# ------------------------------------------------------------------------------------- info
def test_info_lists_devices(capsys):
    code, out, err = _run(capsys, "info")
    assert code == 0, err
    info = mct.device_info()
    assert f"default device: {info['platform']} / {info['device']}" in out
    assert len(out.splitlines()) == len(mct.list_devices()) + 1


# ----------------------------------------------------------------------------------- errors
def _broken_corpus(corpus_dir, tmp_path, what):
    """A copy of the corpus with person02_sad.bvh removed, unreadable, or of other channels."""
    folder = tmp_path / what
    shutil.copytree(corpus_dir, folder)
    bad = folder / "person02_sad.bvh"
    if what == "missing-cell":
        bad.unlink()
    elif what == "bad-file":
        bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    return folder


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("no-folder", r"corpus '.*no-such-folder' is neither one of .* nor a folder"),
        ("no-pattern", r"a corpus folder needs --pattern or --index"),
        ("missing-cell", r"no take for \(subject, action\) \('person02', 'sad'\)"),
        ("bad-file", r"person02_sad\.bvh:\d+: "),
        ("no-match", r"no file matches pattern '\{subject\}-\{action\}\.amc'"),
        ("no-index", r"nope\.csv: No such file or directory"),
        ("one-subject", r"needs >= 2 subjects"),
        ("bad-frames", r"n_frames must be an integer >= 2, got 1"),
        ("out-is-a-file", r"confusion\.png: File exists"),
    ],
)
def test_evaluate_bad_input_is_a_message(case, message, corpus_dir, tmp_path, capsys):
    folder, extra = corpus_dir, ["--pattern", PATTERN]
    out_dir = tmp_path / "out"
    if case == "no-folder":
        folder = tmp_path / "no-such-folder"
    elif case == "no-pattern":
        extra = []
    elif case in ("missing-cell", "bad-file"):
        folder = _broken_corpus(corpus_dir, tmp_path, case)
    elif case == "no-match":
        extra = ["--pattern", "{subject}-{action}.amc"]
    elif case == "no-index":
        extra = ["--index", "nope.csv"]
    elif case == "one-subject":
        folder = tmp_path / "one"
        write_corpus(folder, n_people=1, emotions=EMOTIONS)
    elif case == "out-is-a-file":
        out_dir = tmp_path / "confusion.png"
        out_dir.write_bytes(b"")
    frames = 1 if case == "bad-frames" else FRAMES
    code, _, err = _run(capsys, "evaluate", folder, *extra, "--frames", frames,
                          "--out", out_dir, "--quiet")  # fmt: skip
    assert code == 1
    assert re.search(r"^mocaptensor: .*" + message, err, flags=re.MULTILINE), err
    assert "Traceback" not in err


def test_recognize_bad_files_are_messages(corpus_dir, tmp_path, capsys):
    args = ["--corpus", corpus_dir, "--pattern", PATTERN, "--frames", FRAMES, "--quiet"]
    code, _, err = _run(capsys, "recognize", tmp_path / "absent.bvh", *args)
    assert code == 1 and f"mocaptensor: {tmp_path / 'absent.bvh'}: No such file" in err
    garbage = tmp_path / "garbage.bvh"
    garbage.write_text("not a motion\n")
    code, _, err = _run(capsys, "recognize", garbage, *args)
    assert code == 1 and re.search(r"mocaptensor: .*garbage\.bvh:\d+: ", err), err
    # a motion whose skeleton has one channel fewer than the corpus's
    m = read_motion(corpus_dir / "person01_sad.bvh")
    skeleton = copy.deepcopy(m.skeleton)
    skeleton.joints[-1].channels = skeleton.joints[-1].channels[:-1]
    other = tmp_path / "other.bvh"
    write_bvh(other, Motion(skeleton.channel_names, m.frames[:, :-1], m.frame_rate, skeleton))
    code, _, err = _run(capsys, "recognize", other, *args)
    assert code == 1 and f"mocaptensor: {other}: " in err and "different skeleton" in err
    code, _, err = _run(capsys, "recognize", corpus_dir / "person01_sad.bvh", *args[2:])
    assert code == 2 and "--corpus" in err  # argparse: a required option


# ------------------------------------------------------------------------------ python -m
def _python_m(*argv, cwd, **env):
    """``python -m mocaptensor argv`` in a new process (the in-process device is made once)."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", **env)
    return subprocess.run(
        [sys.executable, "-m", "mocaptensor", *map(str, argv)],
        check=False,
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )


def test_python_m_evaluate_and_a_missing_cell(corpus_dir, tmp_path):
    p = _python_m("evaluate", corpus_dir, "--pattern", PATTERN, "--frames", FRAMES,
                  "--out", "out", "--quiet", cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0, p.stderr
    _check_against_api(p.stdout, corpus_dir, pattern=PATTERN)
    assert (tmp_path / "out" / "confusion.png").read_bytes()[:8] == PNG
    folder = _broken_corpus(corpus_dir, tmp_path, "missing-cell")
    p = _python_m("evaluate", folder, "--pattern", PATTERN, "--quiet", cwd=tmp_path)
    assert p.returncode == 1
    assert p.stderr.strip() == (
        f"mocaptensor: {folder}: no take for (subject, action) ('person02', 'sad')"
    )
    assert p.stdout == ""


def test_python_m_usage_error(tmp_path):
    p = _python_m("evaluate", cwd=tmp_path)
    assert p.returncode == 2
    assert "usage: mocaptensor evaluate" in p.stderr and "corpus" in p.stderr
    assert "Traceback" not in p.stderr


def test_python_m_without_a_usable_device(corpus_dir, tmp_path):
    p = _python_m("info", cwd=tmp_path, MCT_DEVICE="no-such-device")
    assert p.returncode == 1
    assert "no usable device" in p.stderr and "no-such-device" in p.stderr
    # a device failure (mocaptensor.Error) is a message too
    p = _python_m("evaluate", corpus_dir, "--pattern", PATTERN, "--frames", FRAMES,
                  "--out", "out", "--quiet", cwd=tmp_path, MCT_DEVICE="no-such-device")  # fmt: skip
    assert p.returncode == 1
    assert re.fullmatch(r"mocaptensor: .*no OpenCL device matches.*no-such-device.*\n", p.stderr)


def test_evaluate_all_writes_markdown_with_command_recall_and_interval(tmp_path, capsys):
    md = tmp_path / "r.md"
    argv = ["evaluate", "demo", "--people", "4", "--frames", "16", "--method", "all", "--quiet",
            "--out", str(tmp_path / "out"), "--markdown", str(md)]  # fmt: skip
    assert main(argv) == 0
    text = md.read_text()
    assert "`mocaptensor evaluate demo --people 4" in text
    assert "| method | accuracy | 95% CI (Wilson) |" in text and "Per-class recall" in text
    assert "[png](out/confusion_paper.png)" in text
    assert text.count("| paper |") == 2 and text.count("| pca |") == 2
    out = capsys.readouterr().out
    assert "recall: happy" in out and "Wilson" in out


def test_evaluate_feature_options_reach_the_features(tmp_path, capsys):
    # --representation/--summary/--normalize change the features (T) and the normalizer is
    # fitted per fold; omitted options keep FeatureSpec's defaults
    from mocaptensor.cli import _spec

    base = ["evaluate", "demo", "--people", "4", "--frames", "16", "--quiet", "--method",
            "nearest", "--out", str(tmp_path)]  # fmt: skip
    assert main(base + ["--representation", "positions", "--summary", "stats", "--normalize"]) == 0
    out = capsys.readouterr().out
    assert "method nearest" in out and "accuracy" in out
    t_sum = int(re.search(r"T = (\d+)", out).group(1))
    assert main(base) == 0
    t_traj = int(re.search(r"T = (\d+)", capsys.readouterr().out).group(1))
    assert t_sum < t_traj  # two summary rows instead of 16 frames
    import argparse

    ns = argparse.Namespace(frames=None, representation=None, summary=None, phase=None,
                            features="paper")
    assert _spec(ns) == mct.FeatureSpec()


def test_features_preset_recognition(tmp_path, capsys):
    from mocaptensor.features import preset

    spec, norm = preset("recognition")
    assert (spec.representation, spec.summary, spec.n_frames) == (
        "quaternion", "stats+velocity", 32)
    assert norm is not None and preset("paper")[1] is None
    assert preset("recognition", n_frames=16)[0].n_frames == 16
    with pytest.raises(ValueError, match="preset: expected one of"):
        preset("best")
    base = ["evaluate", "demo", "--people", "4", "--quiet", "--method", "multilinear",
            "--out", str(tmp_path)]  # fmt: skip
    assert main(base + ["--features", "recognition"]) == 0
    t_rec = int(re.search(r"T = (\d+)", capsys.readouterr().out).group(1))
    assert main(base + ["--features", "recognition", "--no-normalize", "--frames", "16"]) == 0
    assert int(re.search(r"T = (\d+)", capsys.readouterr().out).group(1)) == t_rec  # summary
