"""The ``mocaptensor`` command line: demo, evaluate, recognize and info, and its error messages.

``main([...])`` runs in-process; a few runs go through ``python -m mocaptensor`` to check what a
user sees (exit status, no traceback). Corpora are tiny synthetic gait corpora (BVH) in tmp_path,
resampled to 16 frames, so each run takes about a second.
"""

from __future__ import annotations

import copy
import csv
import json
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
from mocaptensor.recognition.statistics import wilson_interval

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
    report = out_dir / "report.html"  # the HTML report, said so (tests: test_html_report.py)
    assert f"wrote {report}: open it in a browser" in out
    assert '"kind":"evaluation"' in report.read_text()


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
        [corpus.actions[a] for a in corpus.take_actions],
        subjects=[corpus.subjects[s] for s in corpus.take_subjects],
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
        ("out-is-a-file", r"--out .*confusion\.png: is a file, expected a folder"),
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
    assert "![confusion of paper](out/confusion_paper.png)" in text  # shown inline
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


# --------------------------------------------------------------- version, help, exit codes
def test_version_names_the_package_and_the_c_library(capsys):
    code, out, err = _run(capsys, "--version")
    assert code == 0, err
    assert out == f"mocaptensor {mct.__version__} (C library {mct._core.__version__})\n"
    assert re.fullmatch(r"\d+\.\d+\.\d+", mct._core.__version__)


def _parsers():
    """(name, parser) of the command and of each verb."""
    import argparse

    from mocaptensor.cli import build_parser

    top = build_parser()
    verbs = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return [("mocaptensor", top), *verbs.choices.items()]


MARKUP = re.compile(r"``|:(func|class|mod|meth|attr|data|ref):|\*\*|`[^`]+`_")


def test_every_option_has_help_without_markup():
    names = []
    for name, parser in _parsers():
        assert not MARKUP.search(parser.description or ""), name
        for action in parser._actions:
            names.append((name, action.dest))
            assert action.help, f"{name} {action.option_strings or action.dest}: no help"
            assert not MARKUP.search(action.help), f"{name} {action.dest}: {action.help}"
        text = parser.format_help()
        assert not MARKUP.search(text), name
        # the exit codes are in every --help
        assert "exit status:" in text and re.search(r"^  0  success$", text, re.MULTILINE)
        assert re.search(r"^  1  bad input .*$", text, re.MULTILINE)
        assert re.search(r"^  2  usage error .*$", text, re.MULTILINE)
    # the options that once had no help are among those checked
    for verb, dest in [("evaluate", "out"), ("recognize", "corpus"), ("recognize", "files"),
                       ("demo", "out"), ("evaluate", "criterion"), ("evaluate", "json")]:
        assert (verb, dest) in names  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "code"),
    [(["--help"], 0), (["evaluate", "--help"], 0), (["no-such-verb"], 2),
     (["evaluate", "demo", "--no-such-option"], 2), (["evaluate", "demo", "--frames", "x"], 2),
     (["recognize", "a.bvh", "--corpus", "no-such-folder", "--pattern", PATTERN], 1)],
)  # fmt: skip
def test_exit_codes(argv, code, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    got, out, err = _run(capsys, *argv)
    assert got == code
    if code == 0:
        assert "exit status:" in out
    elif code == 2:
        assert "usage: mocaptensor" in err
    else:
        assert err == "mocaptensor: corpus 'no-such-folder' is neither one of " \
            "('demo', 'hdm05', 'bandai') nor a folder\n"  # fmt: skip


# ------------------------------------------------------------------------ --json, --predictions
def _read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def test_evaluate_json_matches_the_text_and_the_api(corpus_dir, tmp_path, capsys):
    argv = ["evaluate", corpus_dir, "--pattern", PATTERN, "--frames", FRAMES, "--quiet",
            "--out", tmp_path / "out"]  # fmt: skip
    code, text, err = _run(capsys, *argv)
    assert code == 0, err
    csv_path = tmp_path / "p.csv"
    code, out, err = _run(capsys, *argv, "--json", "--predictions", csv_path)
    assert code == 0, err
    doc = json.loads(out)  # the whole of stdout is the document
    # the text report went to stderr, and it is the text of the run without --json
    res = _check_against_api(err, corpus_dir, pattern=PATTERN)
    correct, n, rows = _printed_result(text)
    assert (doc["correct"], doc["queries"]) == (correct, n) == _printed_result(err)[:2]
    assert doc["accuracy"] == pytest.approx(correct / n, abs=1e-15) == res.accuracy
    lo, hi = wilson_interval(correct, n)
    assert doc["interval"] == {"low": lo, "high": hi, "confidence": 0.95, "method": "wilson"}
    assert doc["labels"] == list(res.classes) == list(EMOTIONS_SORTED)
    assert doc["confusion"] == res.confusion.tolist()
    assert {t: dict(zip(doc["labels"], r)) for t, r in zip(doc["labels"], doc["confusion"])} \
        == rows  # fmt: skip
    assert doc["predictions"] == [
        {"subject": s, "true": t, "predicted": p, "nearest_subject": ns}
        for s, t, p, ns in res.predictions
    ]
    assert (doc["method"], doc["subjects"], doc["actions"], doc["chance"]) == (
        "paper", 3, 3, pytest.approx(1 / 3))
    settings = doc["settings"]
    assert settings["command_line"] == ["mocaptensor", *map(str, argv), "--json",
                                        "--predictions", str(csv_path)]  # fmt: skip
    assert (settings["corpus"], settings["method"], settings["frames"]) == (
        str(corpus_dir), "paper", FRAMES)
    assert (settings["criterion"], settings["path"], settings["normalize"]) == (
        "relative", "fast", False)
    assert settings["pattern"] == PATTERN and settings["index"] is None
    assert settings["features"]["preset"] == "paper"
    assert settings["features"]["n_frames"] == FRAMES
    assert settings["features"]["representation"] == FeatureSpec().representation
    # the CSV holds the same predictions, under a header row
    table = _read_csv(csv_path)
    assert table[0] == ["method", "subject", "true", "predicted", "nearest_subject"]
    assert table[1:] == [["paper", *p.values()] for p in doc["predictions"]]
    assert f"wrote {csv_path}" in err


EMOTIONS_SORTED = sorted(EMOTIONS)


def test_evaluate_all_json_is_a_list_per_method(corpus_dir, tmp_path, capsys):
    from mocaptensor.cli import METHODS

    csv_path = tmp_path / "all.csv"
    code, out, err = _run(capsys, "evaluate", corpus_dir, "--pattern", PATTERN, "--frames",
                          FRAMES, "--quiet", "--method", "all", "--out", tmp_path / "out",
                          "--json", "--predictions", csv_path)  # fmt: skip
    assert code == 0, err
    docs = json.loads(out)
    assert [d["method"] for d in docs] == list(METHODS)
    assert all(d["queries"] == 9 and len(d["predictions"]) == 9 for d in docs)
    assert [d["settings"]["method"] for d in docs] == list(METHODS)
    # the summary table (on stderr) prints each method's accuracy
    for d in docs:
        assert re.search(rf"^{re.escape(d['method'])} +{100 * d['accuracy']:.1f}%", err,
                         re.MULTILINE)  # fmt: skip
    table = _read_csv(csv_path)
    assert len(table) == 1 + 9 * len(METHODS)
    assert [row[0] for row in table[1::9]] == list(METHODS)
    # nearest-mean names no nearest subject: null in JSON, an empty field in the CSV
    mean = docs[list(METHODS).index("nearest-mean")]
    assert {p["nearest_subject"] for p in mean["predictions"]} == {None}
    assert {row[4] for row in table[1:] if row[0] == "nearest-mean"} == {""}


def test_recognize_json_and_predictions(corpus_dir, tmp_path, capsys):
    new = write_corpus(tmp_path / "new", n_people=1, emotions=("sad", "happy"), seed=11)
    argv = ["recognize", *new, "--corpus", corpus_dir, "--pattern", PATTERN, "--frames", FRAMES,
            "--quiet"]  # fmt: skip
    code, text, err = _run(capsys, *argv)
    assert code == 0, err
    csv_path = tmp_path / "sub" / "r.csv"  # a folder that does not exist yet is made
    code, out, err = _run(capsys, *argv, "--json", "--predictions", csv_path)
    assert code == 0, err
    doc = json.loads(out)
    assert err.startswith(text)  # the text lines went to stderr
    expected = []
    for line, path in zip(text.splitlines(), new):
        m = re.fullmatch(rf"{re.escape(str(path))}: action (\w+) \(nearest subject (\w+)\)", line)
        expected.append({"file": str(path), "predicted": m.group(1),
                         "nearest_subject": m.group(2)})  # fmt: skip
    assert doc["predictions"] == expected
    corpus = load_corpus(corpus_dir, pattern=PATTERN, spec=FeatureSpec(n_frames=FRAMES))
    assert doc["labels"] == list(corpus.actions)
    assert doc["settings"]["method"] == "paper" and doc["settings"]["frames"] == FRAMES
    table = _read_csv(csv_path)
    assert table == [["file", "predicted", "nearest_subject"],
                     *[list(e.values()) for e in expected]]  # fmt: skip


# -------------------------------------------------------------------------- output paths
@pytest.mark.parametrize("case", ["under-a-file", "a-folder", "unwritable", "markdown-under-a-file",
                                  "out-under-a-file"])  # fmt: skip
def test_output_paths_are_checked_before_the_work(case, corpus_dir, tmp_path, capsys,
                                                  monkeypatch):  # fmt: skip
    plain = tmp_path / "plain.txt"
    plain.write_text("")
    out_dir = tmp_path / "out"
    extra, option = [], "--predictions"
    if case == "under-a-file":
        target, message = plain / "p.csv", f"{plain} is a file, not a folder"
    elif case == "a-folder":
        target, message = tmp_path, "is a folder, expected a file"
    elif case == "unwritable":
        locked = tmp_path / "locked"
        locked.mkdir()
        target, message = locked / "p.csv", f"folder {locked} is not writable"
        real = os.access  # root may write anywhere: the check asks os.access, stubbed here
        monkeypatch.setattr(os, "access",
                            lambda p, mode: False if str(p) == str(locked) else real(p, mode))
    elif case == "markdown-under-a-file":
        option, extra = "--markdown", ["--method", "all"]
        target, message = plain / "r.md", f"{plain} is a file, not a folder"
    else:
        option, target, out_dir = "--out", None, plain / "out"
        message = f"{plain} is a file, not a folder"
    args = [option, target] if target is not None else []
    code, out, err = _run(capsys, "evaluate", corpus_dir, "--pattern", PATTERN, "--frames",
                          FRAMES, "--quiet", "--out", out_dir, *extra, *args)  # fmt: skip
    assert code == 1
    shown = target if target is not None else out_dir
    assert err == f"mocaptensor: {option} {shown}: {message}\n"
    assert out == "" and not out_dir.exists()  # no work was done
    # recognize checks its --predictions too
    if case == "under-a-file":
        code, out, err = _run(capsys, "recognize", corpus_dir / "person01_sad.bvh", "--corpus",
                              corpus_dir, "--pattern", PATTERN, "--predictions", target)  # fmt: skip
        assert (code, out) == (1, "")
        assert err == f"mocaptensor: --predictions {target}: {message}\n"


def test_synthesize_rank_must_be_non_negative(capsys):
    from mocaptensor.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["synthesize", "x.bvh", "--corpus", "demo", "--action", "normal",
              "--rank", "-1", "0", "0"])  # fmt: skip
    assert exc.value.code == 2
    assert "--rank: expected an int >= 0, got -1" in capsys.readouterr().err


# ------------------------------------------------------------------------------- --skip-bad
def test_skip_bad_lists_the_bad_files_in_the_report_and_the_json(corpus_dir, tmp_path, capsys):
    folder = tmp_path / "with-bad"
    shutil.copytree(corpus_dir, folder)
    (folder / "more").mkdir()
    bad = [folder / "more" / "person01_sad.bvh", folder / "person01_extra.bvh"]
    bad[0].write_text("HIERARCHY\nROOT hips\n")  # a second take of a cell
    argv = ["evaluate", folder, "--pattern", PATTERN, "--frames", FRAMES, "--quiet",
            "--out", tmp_path / "o"]  # fmt: skip
    code, out, err = _run(capsys, *argv)  # the default: stop at the first, named
    assert code == 1 and err.startswith(f"mocaptensor: {bad[0]}:"), err
    bad[1].write_text("HIERARCHY\n")  # the only take of an action: it goes too
    (folder / "person02_sad.bvh").write_text("HIERARCHY\n")  # a cell left without a take
    code, out, err = _run(capsys, *argv, "--skip-bad")
    assert code == 1 and "('person02', 'sad') after skipping 3 bad file(s)" in err, err
    shutil.copy(corpus_dir / "person02_sad.bvh", folder)
    code, out, err = _run(capsys, *argv, "--skip-bad", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [s["file"] for s in doc["skipped"]] == [str(p) for p in bad]
    assert all(s["reason"].startswith(s["file"]) for s in doc["skipped"]), doc["skipped"]
    assert f"skipped {bad[0]}: " in err and f"skipped {bad[1]}: " in err
    assert "--skip-bad: 2 bad files left out; the results are over the other 9 takes" in err
    assert doc["queries"] == 9 and doc["actions"] == 3
    code, out, err = _run(capsys, "recognize", corpus_dir / "person01_sad.bvh", "--corpus", folder,
                          "--pattern", PATTERN, "--frames", FRAMES, "--skip-bad", "--json")  # fmt: skip
    assert code == 0, err
    assert [s["file"] for s in json.loads(out)["skipped"]] == [str(p) for p in bad]
