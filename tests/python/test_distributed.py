"""mocaptensor.distributed on real Dask components: the same answers as in one process.

A ``dask scheduler`` and two ``dask worker`` processes (one thread each, no nanny, so that a
worker killed by its process id stays dead) are started on 127.0.0.1 by the module's fixture and
killed at its end; a :class:`distributed.LocalCluster` serves the command line's ``--workers``.
The test that kills a worker runs last (it leaves the cluster one worker short).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
mt = pytest.importorskip("mocaptensor")
pytest.importorskip("mocaptensor._core")

from distributed import Client  # noqa: E402

from mocaptensor import distributed as md  # noqa: E402
from mocaptensor.cli import main  # noqa: E402
from mocaptensor.mocap.gait_corpus import write_corpus  # noqa: E402

START_TIMEOUT_S = 60


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, what: str, timeout: float = START_TIMEOUT_S) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise TimeoutError(f"{what} did not happen within {timeout} s")
        time.sleep(0.2)


@pytest.fixture(scope="module")
def real_cluster(tmp_path_factory):
    """(address, client, {worker name: pid}) of a scheduler and two workers on 127.0.0.1."""
    log = tmp_path_factory.mktemp("dask")
    address = f"tcp://127.0.0.1:{_free_port()}"
    dask = [sys.executable, "-m", "dask"]
    procs = []

    def start(args, name):
        out = open(log / f"{name}.log", "wb")
        procs.append(subprocess.Popen(dask + args, stdout=out, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL))  # fmt: skip
        return procs[-1]

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
               "--no-dashboard"], "scheduler")  # fmt: skip
        workers = {}
        for name in ("w0", "w1"):
            p = start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                       "--name", name, "--death-timeout", "60", "--memory-limit", "0"],
                      name)  # fmt: skip
            workers[name] = p.pid
        client = Client(address, timeout=START_TIMEOUT_S, set_as_default=False)
        _wait(lambda: len(client.scheduler_info()["workers"]) == 2, "two workers joining")
        yield address, client, workers
        client.close()
    finally:
        for p in reversed(procs):  # only the processes this fixture started, by their pid
            if p.poll() is None:
                os.kill(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo corpus (10 people x 3 walks) on disk and loaded in this process."""
    folder = tmp_path_factory.mktemp("demo")
    write_corpus(folder, n_people=10, seed=0)
    corpus = mt.load_corpus(folder, pattern="{subject}_{action}.bvh")
    return folder, corpus


def _takes(corpus):
    return (
        corpus.take_vectors,
        [corpus.subjects[s] for s in corpus.take_subjects],
        [corpus.actions[a] for a in corpus.take_actions],
    )


def _same(res, ref):
    assert res.accuracy == ref.accuracy
    np.testing.assert_array_equal(res.confusion, ref.confusion)
    np.testing.assert_array_equal(res.classes, ref.classes)
    assert res.predictions == ref.predictions  # every prediction, in the same order
    if getattr(ref, "action_scores", None) is not None:
        # the C library projects a batch of queries in one product, whose rounding depends on
        # the batch's size: chunks other than a whole fold move the scores by ~1e-12 relative
        np.testing.assert_allclose(res.action_scores, ref.action_scores, rtol=1e-9)


@pytest.mark.parametrize(
    "kw",
    [{"method": "paper"}, {"method": "nearest-mean", "chunk_size": 4},
     {"method": "multilinear", "every_take": False}],  # fmt: skip
    ids=["paper", "nearest-mean-chunks-of-4", "multilinear-cells"],
)
def test_evaluate_is_the_in_process_run(real_cluster, demo, kw):
    _, client, _ = real_cluster
    X, subjects, labels = _takes(demo[1])
    local = {k: v for k, v in kw.items() if k != "chunk_size"}
    _same(md.evaluate(client, X, subjects, labels, **kw),
          mt.leave_one_subject_out(X, subjects, labels, **local))  # fmt: skip


def test_load_corpus_is_the_in_process_corpus(real_cluster, demo):
    folder, ref = demo
    got = md.load_corpus(real_cluster[1], folder, pattern="{subject}_{action}.bvh")
    np.testing.assert_array_equal(got.take_vectors, ref.take_vectors)
    np.testing.assert_array_equal(got.tensor, ref.tensor)
    assert got.subjects == ref.subjects and got.actions == ref.actions
    assert got.take_paths == ref.take_paths
    assert got.cell_takes == ref.cell_takes and got.feature_names == ref.feature_names


def test_predict_is_the_model_s(real_cluster, demo):
    X, subjects, labels = _takes(demo[1])
    model = mt.MotionRecognizer().fit(X, labels, subjects=subjects)
    actions, people = md.predict(real_cluster[1], model, X, chunk_size=5)
    np.testing.assert_array_equal(actions, model.predict(X))
    np.testing.assert_array_equal(people, model.predict_subject(X))


def test_hdm05_on_the_cluster_is_the_in_process_run(real_cluster):
    """HDM05 (AMC files, each with its subject's ASF) featurized and evaluated on the cluster."""
    root = mt.data_root()
    if root is None or not (root / "hdm05_subset" / "index.csv").is_file():
        pytest.skip("hdm05_subset not found: set MOCAPTENSOR_DATA to the folder of the corpora")
    client = real_cluster[1]
    corpus = md.load_corpus(client, root / "hdm05_subset", index_csv="index.csv")
    for k in (0, 97, corpus.n_takes - 1):  # rows as one process computes them
        motion = mt.read_motion(corpus.take_paths[k], asf=corpus.take_asf[k])
        np.testing.assert_array_equal(corpus.take_vectors[k], mt.features(motion))
    X, subjects, labels = _takes(corpus)
    assert X.shape[0] == 288 and len(set(subjects)) == 5
    for kw in ({"method": "paper", "every_take": False}, {"method": "nearest"}):
        _same(md.evaluate(client, X, subjects, labels, **kw),
              mt.leave_one_subject_out(X, subjects, labels, **kw))  # fmt: skip


@pytest.fixture
def bad_corpus(tmp_path):
    """A demo corpus of 3 people, two takes each, with one take cut off mid-file."""
    for take in ("1", "2"):
        for path in write_corpus(tmp_path / take, n_people=3, seed=int(take)):
            path.rename(tmp_path / f"{path.stem}_{take}.bvh")
    bad = tmp_path / "person02_sad_2.bvh"
    bad.write_text(bad.read_text()[:900])
    return tmp_path, bad


def test_a_bad_file_stops_the_run_naming_it(real_cluster, bad_corpus):
    folder, bad = bad_corpus
    with pytest.raises(ValueError, match=rf"{bad.name}.*--skip-bad"):
        md.load_corpus(real_cluster[1], folder, pattern="{subject}_{action}_{take}.bvh")


def test_skip_bad_leaves_the_bad_file_out(real_cluster, bad_corpus):
    folder, bad = bad_corpus
    files = sorted(folder.glob("*.bvh"))
    feats = md.featurize(real_cluster[1], files, skip_bad=True, chunk_size=2)
    assert [name for name, _ in feats.skipped] == [str(bad)]
    assert bad.name in feats.skipped[0][1]
    good = [f for f in files if f != bad]
    assert feats.paths == [str(f) for f in good]
    one = np.stack([mt.features(mt.read_bvh(f)) for f in good])  # as one process computes them
    np.testing.assert_array_equal(feats.matrix, one)
    pattern = "{subject}_{action}_{take}.bvh"
    corpus = md.load_corpus(real_cluster[1], folder, pattern=pattern, skip_bad=True)
    ref = mt.load_corpus(folder, pattern=pattern, skip_bad=True)  # as one process skips
    assert corpus.skipped == ref.skipped and corpus.take_paths == ref.take_paths
    np.testing.assert_array_equal(corpus.tensor, ref.tensor)


def test_cli_evaluate_and_recognize_on_the_scheduler(real_cluster, demo, tmp_path, capsys):
    address = real_cluster[0]
    folder, corpus = demo
    common = [str(folder), "--pattern", "{subject}_{action}.bvh", "--quiet", "--json"]
    runs = []
    for extra in ([], ["--scheduler", address]):
        assert main(["evaluate", *common, "--out", str(tmp_path), *extra]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["predictions"] == runs[1]["predictions"]
    assert runs[0]["accuracy"] == runs[1]["accuracy"]
    files = [str(p) for p in sorted(folder.glob("person0[12]_*.bvh"))]
    runs = []
    for extra in ([], ["--scheduler", address]):
        args = ["recognize", *files, "--corpus", str(folder), "--pattern",
                "{subject}_{action}.bvh", "--quiet", "--json", *extra]  # fmt: skip
        assert main(args) == 0
        runs.append(json.loads(capsys.readouterr().out)["predictions"])
    assert runs[0] == runs[1] and len(runs[0]) == len(files)


def test_cli_local_workers(demo, tmp_path, capsys):
    folder, corpus = demo
    args = ["evaluate", str(folder), "--pattern", "{subject}_{action}.bvh", "--quiet", "--json",
            "--method", "nearest", "--out", str(tmp_path), "--workers", "2"]  # fmt: skip
    assert main(args) == 0
    got = json.loads(capsys.readouterr().out)["predictions"]
    ref = mt.leave_one_subject_out(*_takes(corpus), method="nearest").predictions
    assert [(p["subject"], p["true"], p["predicted"], p["nearest_subject"]) for p in got] == [
        tuple(r) for r in ref]


def test_unreachable_scheduler_is_one_line_within_the_timeout(monkeypatch, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    with pytest.raises(ConnectionError, match="no answer within 1 s"):
        with md.cluster(address, timeout=1):
            pass
    monkeypatch.setattr(md.scheduling, "CONNECT_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    assert main(["evaluate", "demo", "--people", "2", "--scheduler", address, "--quiet"]) == 1
    assert time.monotonic() - t0 < 30
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"mocaptensor: scheduler {address}: no answer")


def test_a_worker_killed_mid_run_gives_the_same_result(real_cluster, demo):
    """Kill w1 by its pid while it runs a query task; the run finishes on w0, identical."""
    _, client, pids = real_cluster
    X, subjects, labels = _takes(demo[1])
    kw = {"method": "paper", "path": "svd", "chunk_size": 1}  # many small tasks
    ref = mt.leave_one_subject_out(X, subjects, labels, method="paper", path="svd")
    victim = next(a for a, w in client.scheduler_info()["workers"].items() if w["name"] == "w1")
    out = {}
    run = threading.Thread(target=lambda: out.update(res=md.evaluate(client, X, subjects, labels,
                                                                     **kw)))  # fmt: skip
    run.start()
    _wait(lambda: any(k.startswith("_query") for k in client.processing().get(victim, ())),
          "a query task on w1")  # fmt: skip
    os.kill(pids["w1"], signal.SIGKILL)
    assert run.is_alive()  # killed mid-run
    run.join(timeout=300)
    assert not run.is_alive()
    assert victim not in client.scheduler_info()["workers"]
    _same(out["res"], ref)


def test_large_corpus_is_deterministic_and_holds_the_demo(tmp_path):
    from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
    from mocaptensor.mocap.large_corpus import manner_names, write_large_corpus

    a = write_large_corpus(tmp_path / "a", 3, 6, 2, n_frames=16, seed=5)
    b = write_large_corpus(tmp_path / "b", 2, 5, 1, n_frames=16, seed=5)  # a corner of a
    assert len(a.paths) == 36 and manner_names(6)[4:] == ["manner05", "manner06"]
    for path in b.paths:
        assert path.read_bytes() == (a.folder / path.relative_to(b.folder)).read_bytes()
    demo = {(p, e): m for p, e, m in synthesize_gait_corpus(3, ("sad", "happy"), 16, seed=5)}
    np.testing.assert_array_equal(mt.read_bvh(a.folder / "person02" / "sad_01.bvh").frames,
                                  demo["person02", "sad"].frames)  # fmt: skip
    assert not np.array_equal(mt.read_bvh(a.folder / "person02" / "sad_02.bvh").frames,
                              demo["person02", "sad"].frames)  # fmt: skip
    c = write_large_corpus(tmp_path / "c", 3, 6, 2, n_frames=16, seed=6)
    assert c.paths[-1].read_bytes() != a.paths[-1].read_bytes()  # another seed, another corpus
    corpus = mt.load_corpus(a.folder, index_csv="index.csv")
    assert corpus.shape[:2] == (3, 6) and corpus.n_takes == 36
    assert mt.load_corpus(a.folder, pattern=a.pattern).take_paths == corpus.take_paths
