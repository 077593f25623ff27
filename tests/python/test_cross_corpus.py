"""Cross-corpus evaluation (recognition.cross_corpus) and the command line's auto and cross
protocols (cli_auto): checked against a MotionRecognizer fitted and queried by hand."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.cli import main
from mocaptensor.features import preset
from mocaptensor.recognition import selection as sel
from mocaptensor.recognition.cross_corpus import cross_corpus, parse_label_map
from mocaptensor.recognition.takes import read_takes

PATTERN = "{subject}_{action}.bvh"
RENAME = {"normal": "plain", "sad": "glum"}  # the test corpus's names


@pytest.fixture(scope="module")
def corpora(tmp_path_factory):
    train = tmp_path_factory.mktemp("train")
    mt.write_corpus(train, n_people=4, seed=0, noise_deg=2.0)  # normal, sad, happy
    test = tmp_path_factory.mktemp("test")
    for path in mt.write_corpus(test, n_people=3, seed=9, noise_deg=2.0,
                                emotions=("normal", "sad", "angry")):  # fmt: skip
        person, emotion = path.stem.split("_")
        path.rename(path.with_name(f"{person}_{RENAME.get(emotion, emotion)}.bvh"))
    other = tmp_path_factory.mktemp("other_skeleton")
    for path in sorted(test.glob("*.bvh")):
        (other / path.name).write_text(path.read_text().replace("LeftArm", "LArm"))
    return train, test, other


def _grid(name="recognition", method="multilinear"):
    kwargs, z = mt.FEATURE_PRESETS[name]
    return sel.Grid({name: (kwargs, z)}, {method: {"method": method}})


def _by_hand(train, test, label_map):
    spec, norm = preset("recognition")
    a, b = read_takes(train, pattern=PATTERN), read_takes(test, pattern=PATTERN)
    mapped = [label_map.get(x, x) for x in b.labels]
    shared = sorted(set(mapped) & set(a.labels))
    fit = [k for k, x in enumerate(a.labels) if x in shared]
    model = mt.MotionRecognizer(method="multilinear", normalizer=norm).fit(
        np.stack([mt.features(a.motions[k], spec) for k in fit]), [a.labels[k] for k in fit],
        subjects=[a.subjects[k] for k in fit])
    query = [k for k, x in enumerate(mapped) if x in shared]
    pred = model.predict(np.stack([mt.features(b.motions[k], spec) for k in query])).tolist()
    return shared, [mapped[k] for k in query], pred


def test_cross_corpus_is_a_model_fitted_on_the_shared_labels(corpora):
    train, test, _ = corpora
    label_map = {"plain": "normal", "glum": "sad"}
    res = cross_corpus(read_takes(train, pattern=PATTERN), read_takes(test, pattern=PATTERN),
                       _grid(), label_map)  # fmt: skip
    shared, truth, pred = _by_hand(train, test, label_map)
    assert res.classes.tolist() == shared == ["normal", "sad"]
    assert res.unmatched_test == ["angry"] and res.unmatched_train == ["happy"]
    assert [p for _, _, p in res.predictions] == pred
    assert [t for _, t, _ in res.predictions] == truth
    conf = np.zeros((2, 2), dtype=np.int64)
    for t, p in zip(truth, pred):
        conf[shared.index(t), shared.index(p)] += 1
    np.testing.assert_array_equal(res.confusion, conf)
    assert res.queries == 6 and res.correct == int(np.trace(conf))
    assert res.interval == mt.recognition.wilson_interval(res.correct, res.queries)


def test_cross_corpus_with_auto_chooses_on_the_training_corpus_alone(corpora):
    train, test, _ = corpora
    grid = sel.GRID.restrict(features=["recognition", "euler/stats/z"], methods=["nearest"])
    a, b = read_takes(train, pattern=PATTERN), read_takes(test, pattern=PATTERN)
    res = cross_corpus(a, b, grid, {"plain": "normal", "glum": "sad"})
    keep = [k for k, x in enumerate(a.labels) if x in ("normal", "sad")]
    choice = sel.select([a.motions[k] for k in keep], [a.subjects[k] for k in keep],
                        [a.labels[k] for k in keep], grid)  # fmt: skip
    assert (res.selection.features, res.selection.scores) == (choice.features, choice.scores)


def test_different_skeletons_are_a_clear_error(corpora):
    train, _, other = corpora
    a, b = read_takes(train, pattern=PATTERN), read_takes(other, pattern=PATTERN)
    with pytest.raises(ValueError, match=r"different skeletons.*No feature setting of this "
                       r"version is skeleton-independent") as err:  # fmt: skip
        cross_corpus(a, b, _grid(), {"plain": "normal"})
    assert "'LeftArm" in str(err.value) and "'LArm" in str(err.value)


def test_label_maps_and_their_errors(corpora):
    assert parse_label_map(["a=b", "c=d"]) == {"a": "b", "c": "d"}
    for bad in (["ab"], ["=b"], ["a="]):
        with pytest.raises(ValueError, match=r"--map: expected TEST_LABEL=TRAIN_LABEL"):
            parse_label_map(bad)
    with pytest.raises(ValueError, match=r"--map: 'a' mapped twice"):
        parse_label_map(["a=b", "a=c"])
    train, test, _ = corpora
    a, b = read_takes(train, pattern=PATTERN), read_takes(test, pattern=PATTERN)
    with pytest.raises(ValueError, match=r"--map: 'nope' is not a label of the test corpus"):
        cross_corpus(a, b, _grid(), {"nope": "sad"})
    with pytest.raises(ValueError, match=r"--map: 'nope' is not a label of the training"):
        cross_corpus(a, b, _grid(), {"glum": "nope"})
    with pytest.raises(ValueError, match=r"none of its labels .* give --map"):
        cross_corpus(a, _only(b, "angry"), _grid(), {})


def _only(takes, label):
    keep = [k for k, x in enumerate(takes.labels) if x == label]
    return type(takes)([takes.motions[k] for k in keep], [takes.subjects[k] for k in keep],
                       [takes.labels[k] for k in keep], [takes.paths[k] for k in keep])


def test_cli_evaluate_train_test_reports_the_shared_labels(corpora, capsys):
    train, test, other = corpora
    argv = ["evaluate", "--train", str(train), "--test", str(test), "--pattern", PATTERN,
            "--features", "recognition", "--method", "multilinear", "--map", "plain=normal",
            "glum=sad", "--json", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    shared, truth, pred = _by_hand(train, test, {"plain": "normal", "glum": "sad"})
    assert doc["labels"] == shared and doc["queries"] == len(truth)
    assert doc["correct"] == sum(t == p for t, p in zip(truth, pred))
    assert doc["unmatched_test"] == ["angry"] and doc["unmatched_train"] == ["happy"]
    assert "test labels without counterpart (not scored): angry" in out.err
    argv[4] = str(other)
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "different skeletons" in err[0]
    assert main(["evaluate", "--train", str(train), "--pattern", PATTERN]) == 2  # usage
    assert "error: give --train CORPUS and --test CORPUS" in capsys.readouterr().err
    assert main(["evaluate", "--quiet"]) == 2
    assert "error: the following arguments are required: corpus" in capsys.readouterr().err
    assert main(["evaluate", str(train), "--pattern", PATTERN, "--features", "auto",
                 "--representation", "euler"]) == 1  # fmt: skip
    assert "--features auto chooses the features itself" in capsys.readouterr().err


def test_cli_evaluate_auto_is_the_nested_selection(corpora, capsys):
    train, _, _ = corpora
    argv = ["evaluate", f"{train}:person01,person02,person03", "--pattern", PATTERN,
            "--features", "auto", "--method", "nearest", "--json", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    takes = read_takes(train, pattern=PATTERN).subset(["person01", "person02", "person03"])
    ref = sel.nested_leave_one_subject_out(takes.motions, takes.subjects, takes.labels,
                                           sel.GRID.restrict(methods=["nearest"]))  # fmt: skip
    assert doc["accuracy"] == ref.accuracy and doc["kept"] == pytest.approx(ref.kept)
    assert [f["features"] for f in doc["folds"]] == [f.selection.features for f in ref.folds]


def test_cli_recognize_with_a_map_answers_in_the_files_names(corpora, capsys):
    train, test, _ = corpora
    files = sorted(str(p) for p in test.glob("*_glum.bvh")) + sorted(
        str(p) for p in test.glob("*_plain.bvh"))
    argv = ["recognize", *files, "--corpus", str(train), "--pattern", PATTERN, "--features",
            "recognition", "--method", "multilinear", "--map", "glum=sad", "plain=normal",
            "--json", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    _, truth, pred = _by_hand(train, test, {"plain": "normal", "glum": "sad"})
    back = {"sad": "glum", "normal": "plain"}
    by_file = dict(zip(sorted(p for p in map(str, test.glob("*.bvh")) if "angry" not in p),
                       [back[p] for p in pred]))  # fmt: skip
    assert {d["file"]: d["predicted"] for d in doc["predictions"]} == by_file


@pytest.mark.parametrize("flag", [["--report", "r.html"], ["--markdown", "t.md"], ["--workers", "2"]])
def test_options_these_modes_do_not_support_are_refused_not_ignored(tmp_path, flag, capsys):
    rc = main(["evaluate", "demo", "--features", "auto", "--quiet", "--out",
               str(tmp_path / "out"), *flag])  # fmt: skip
    assert rc == 2
    assert f"{flag[0]}: not available with --features auto" in capsys.readouterr().err
    assert not (tmp_path / "r.html").exists() and not (tmp_path / "t.md").exists()
