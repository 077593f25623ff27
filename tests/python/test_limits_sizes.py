"""Limits (issue 14.3) for the sizes a user can ask of a recognizer: its database, its fast
path's bases budget (MCT_FAST_MAX_BYTES), and a batch of queries (mocaptensor.limits).

Each is refused before the work starts with a SizeLimitError stating the estimate and naming
the argument and its value; a batch whose results fit but whose work does not is split into
chunks that fit, with the same results. The last tests measure the peak of one moderate case in
a child process and check that the estimate bounds it within a small factor.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from _helpers import samples

from mocaptensor import limits
from mocaptensor.limits import SizeLimitError, format_bytes, model_bytes, query_sizes

pytest.importorskip("mocaptensor._core")
from mocaptensor.recognition.estimator import MotionRecognizer  # noqa: E402

SUBJECTS, ACTIONS = ["s1", "s2", "s3", "s4"], ["walk", "run", "jump"]


def _fitted(method: str = "paper", T: int = 20, **params) -> tuple[MotionRecognizer, np.ndarray]:
    X, S, L = samples(np.random.default_rng(0), SUBJECTS, ACTIONS, T, takes=2)
    return MotionRecognizer(method=method, **params).fit(X, L, subjects=S), X


def _limit(monkeypatch, n: int) -> None:
    monkeypatch.setenv(limits.MAX_BYTES_ENV, str(int(n)))


# ---- the model ---------------------------------------------------------------------------------


@pytest.mark.parametrize("method, shape", [("paper", "(4, 3, 200)"), ("nearest", "(24, 200)")])
def test_fit_too_large_is_refused_before_the_model(monkeypatch, method, shape):
    X, S, L = samples(np.random.default_rng(0), SUBJECTS, ACTIONS, 200, takes=2)
    need = model_bytes(method, 4, 3, 200, 24)
    _limit(monkeypatch, need - 1)
    with pytest.raises(SizeLimitError) as e:
        MotionRecognizer(method=method).fit(X, L, subjects=S)
    text = str(e.value)
    assert text.startswith(f"method={method!r} on X of shape {shape} needs about "), text
    assert format_bytes(need) in text and e.value.needed == need
    assert "MOCAPTENSOR_MAX_BYTES" in text
    _limit(monkeypatch, need)
    assert MotionRecognizer(method=method).fit(X, L, subjects=S).n_features_in_ == 200


def test_fast_budget_follows_the_c_library(monkeypatch):
    monkeypatch.delenv(limits.FAST_BUDGET_ENV, raising=False)
    assert limits.fast_budget() == limits.FAST_BUDGET_DEFAULT == 1 << 30
    monkeypatch.setenv(limits.FAST_BUDGET_ENV, "2e9")
    assert limits.fast_budget() == 2e9
    for unread in ("lots", "-5", "0"):  # C's strtod gives no positive number: its default
        monkeypatch.setenv(limits.FAST_BUDGET_ENV, unread)
        assert limits.fast_budget() == 1 << 30


def test_bases_past_memory_name_the_budget(monkeypatch):
    """The bases route (device products, or MCT_FAST_ROUTE=bases) under a budget raised past
    the memory: refused naming MCT_FAST_MAX_BYTES; the svd path (the same scores) fits."""
    monkeypatch.setenv("MCT_FAST_ROUTE", "bases")
    monkeypatch.setenv(limits.FAST_BUDGET_ENV, str(10**12))
    m, n, t = 20, 5, 500
    bases = limits.bases_bytes(100, 100)
    assert bases == 8 * (100 * 100 + 100 * 100**2 + 2 * 100**2 * 100)
    assert model_bytes("paper", m, n, t, 100) == limits.recognition_bytes(m, n, t) + bases
    assert model_bytes("paper", m, n, t, 100, path="svd") == limits.recognition_bytes(m, n, t)
    _limit(monkeypatch, limits.recognition_bytes(m, n, t) + bases // 2)
    with pytest.raises(SizeLimitError) as e:
        limits.check_model("paper", m, n, t, 100)
    text = str(e.value)
    assert text.startswith("MCT_FAST_MAX_BYTES 1000000000000 (the fast path's bases budget) "
                           "needs about "), text  # fmt: skip
    assert "for the bases of K = 100 cells" in text and "path='svd'" in text
    limits.check_model("paper", m, n, t, 100, path="svd")
    monkeypatch.setenv(limits.FAST_BUDGET_ENV, "1000")  # below the bases: C takes the svd path
    limits.check_model("paper", m, n, t, 100)
    X, S, L = samples(np.random.default_rng(1), range(m), range(n), t, takes=1)
    monkeypatch.setenv(limits.FAST_BUDGET_ENV, str(10**12))
    with pytest.raises(SizeLimitError, match="MCT_FAST_MAX_BYTES"):
        MotionRecognizer().fit(X, L, subjects=S)  # refused before the C library builds them


# ---- a batch of queries ------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["paper", "nearest", "multilinear"])
def test_a_batch_whose_results_do_not_fit_is_refused(monkeypatch, method):
    model, X = _fitted(method)
    Q = np.tile(X, (1000, 1))  # 24000 queries
    keep, work, fixed = query_sizes(model, len(Q), Q.shape[1])
    _limit(monkeypatch, len(Q) * keep // 2)
    with pytest.raises(SizeLimitError) as e:
        model.predict(Q)
    text = str(e.value)
    assert text.startswith("X of 24000 queries (shape (24000, 20)) needs about "), text
    assert f"for method={method!r}, even one query a call" in text
    assert e.value.needed == len(Q) * keep + work + fixed >= len(Q) * keep
    assert format_bytes(e.value.needed) in text


@pytest.mark.parametrize("method, normalize", [("nearest", False), ("pca", False),
                                               ("paper", True)])  # fmt: skip
def test_a_batch_whose_work_does_not_fit_is_split_into_chunks(monkeypatch, method, normalize):
    from sklearn.preprocessing import StandardScaler

    model, X = _fitted(method, normalizer=StandardScaler() if normalize else None)
    Q = np.tile(X, (50, 1)) + 0.01 * np.random.default_rng(2).standard_normal((1200, 20))
    whole, predicted = model.decision_scores(Q), model.predict(Q)
    keep, work, fixed = query_sizes(model, len(Q), Q.shape[1])
    assert work > 0
    _limit(monkeypatch, len(Q) * keep + fixed + 100 * work)  # about 100 queries a call
    calls = []
    run = model._run

    def counting(q):
        calls.append(len(q))
        return run(q)

    monkeypatch.setattr(model, "_run", counting)
    chunked = model.decision_scores(Q)
    assert len(calls) > 1 and max(calls) <= 100 and sum(calls) == len(Q), calls
    np.testing.assert_allclose(chunked, whole, rtol=1e-12, atol=1e-12 * np.max(np.abs(whole)))
    assert np.array_equal(model.predict(Q), predicted)


def test_recognition_scores_refuses_a_batch_before_the_work(monkeypatch):
    from mocaptensor import recognition_scores

    rng = np.random.default_rng(3)
    D = rng.standard_normal((4, 3, 20))
    _limit(monkeypatch, 10**6)
    with pytest.raises(SizeLimitError) as e:
        recognition_scores(D, rng.standard_normal((100000, 20)))
    assert str(e.value).startswith(
        "recognition_scores of 100000 queries (D of shape (4, 3, 20)) needs about "), e.value
    assert recognition_scores(D, D[0, 1]).shape == (4, 3)


def test_chunk_size_must_be_a_positive_int():
    from mocaptensor.distributed.scheduling import _map_chunks

    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match=rf"chunk_size: expected an int >= 1 or None, got "
                                             rf"{bad!r}"):  # fmt: skip
            _map_chunks(None, None, [3], bad, False, "", "", None)  # type: ignore[arg-type]


def test_a_local_cluster_too_large_is_refused_before_any_process(monkeypatch):
    from mocaptensor.distributed import cluster

    _limit(monkeypatch, 10**9)
    with pytest.raises(SizeLimitError) as e, cluster(workers=1000):
        pass
    assert str(e.value).startswith("workers 1000 needs about 250.0 GB of memory for 1000 worker "
                                   "processes of about 250.0 MB"), e.value  # fmt: skip


def test_cli_benchmark_sizes_are_checked_before_the_sweep(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mocaptensor", "benchmark", "--people", "100000",
                        "--frames", "1000", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("mocaptensor: --people 100000 --manners 3 --frames 1000 with 16 "
                               "queries needs about "), lines[0]  # fmt: skip
    assert "for T = 42000 features" in lines[0] and "TB of memory" in lines[0]


def test_cli_auto_demo_people_too_many(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mocaptensor", "evaluate", "demo", "--method",
                        "auto", "--people", "100000", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("mocaptensor: --people 100000 needs about "), r.stderr


# ---- the estimates bound the measured peaks ----------------------------------------------------

PEAK = textwrap.dedent(
    """
    import json, resource, sys
    import numpy as np
    from mocaptensor.limits import model_bytes, query_sizes
    from mocaptensor.recognition.estimator import MotionRecognizer

    def rss():
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * resource.getpagesize()

    def peak():  # VmHWM, the resident peak since the last reset
        with open("/proc/self/status") as fh:
            line = next(x for x in fh if x.startswith("VmHWM:"))
        return int(line.split()[1]) * 1024

    def reset():  # the peak back to the resident size now (Linux >= 4.0); False if refused
        try:
            with open("/proc/self/clear_refs", "w") as fh:
                fh.write("5")
            return True
        except OSError:
            return False

    rng = np.random.default_rng(0)
    what = sys.argv[1]
    if what == "queries":  # nearest neighbour: 300 takes, 10000 queries of T = 64
        X = rng.standard_normal((300, 64))
        y = [i % 3 for i in range(300)]
        model = MotionRecognizer(method="nearest").fit(X, y)
        Q = rng.standard_normal((10000, 64))
        model.decision_scores(Q[:2])
        was_reset, before, old = reset(), rss(), peak()
        scores = model.decision_scores(Q)
        keep, work, fixed = query_sizes(model, len(Q), 64)
        estimate = len(Q) * (keep + work) + fixed
    else:  # the paper's recognizer on a database of 10 x 5 cells of T = 30000
        X = rng.standard_normal((50, 30000))
        subj, y = [i // 5 for i in range(50)], [i % 5 for i in range(50)]
        MotionRecognizer().fit(X[:10, :200], y[:10], subjects=subj[:10])  # the libraries loaded
        was_reset, before, old = reset(), rss(), peak()
        model = MotionRecognizer().fit(X, y, subjects=subj)
        estimate = model_bytes("paper", 10, 5, 30000, 50)
    print(json.dumps({"increment": peak() - before, "grew": was_reset or peak() > old,
                      "what": what,
                      "estimate": estimate}))
    """
)


@pytest.mark.parametrize("what", ["queries", "fit"])
def test_the_estimate_bounds_the_measured_peak(what):
    r = subprocess.run([sys.executable, "-c", PEAK, what], capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    print(out)  # the measurement, for pytest -s
    assert out["grew"], f"the measured call did not raise the peak: {out}"
    inc, est = out["increment"], out["estimate"]
    assert inc > 20e6, out  # large enough to stand out of the allocators' noise
    assert inc <= est <= 3 * inc, f"{what}: estimate {est / 1e6:.1f} MB, peak +{inc / 1e6:.1f} MB"
