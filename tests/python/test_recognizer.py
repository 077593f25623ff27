"""Tests of the recognizer: recognition_scores, MotionRecognizer and leave-one-subject-out.

Compared with the NumPy reference (mocaptensor.reference) at 1e-8 relative per entry. The tests
import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import os
import pathlib
import pickle

import numpy as np
import pytest

import mocaptensor as mct
from mocaptensor import _core
from mocaptensor import reference as ref

# PoCL reads its cache folder when the first context is created (lazily, in a test).
_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

# (M, N, T): T < M*N in several, a mode of size 1, primes.
DATABASES = [(3, 4, 20), (4, 3, 5), (5, 3, 7), (2, 2, 3), (1, 3, 11), (3, 1, 4), (6, 5, 13)]


def _entrywise_close(a, b, tol=1e-8):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    # An exact zero (the query equals a cell) is compared absolutely, against the largest score.
    scale = np.where(b == 0, np.max(np.abs(b)), np.abs(b))
    err = np.max(np.abs(a - b) / scale)
    assert err <= tol, f"max entrywise relative error {err:.3g} > {tol:g}"


def _database(rng, shape):
    return rng.standard_normal(shape)


@pytest.mark.parametrize("shape", DATABASES)
@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_scores_fast_literal_and_reference_agree(shape, criterion):
    rng = np.random.default_rng(20)
    D = _database(rng, shape)
    M, N, T = shape
    queries = np.concatenate([rng.standard_normal((3, T)), D[0, :1]], axis=0)
    expected = ref.recognition_scores(D, queries, criterion=criterion)
    fast = mct.recognition_scores(D, queries, criterion=criterion, path="fast")
    literal = mct.recognition_scores(D, queries, criterion=criterion, path="literal")
    svd = mct.recognition_scores(D, queries, criterion=criterion, path="svd")
    assert fast.shape == literal.shape == svd.shape == (4, M, N)
    _entrywise_close(literal, expected)
    _entrywise_close(fast, expected)
    _entrywise_close(svd, expected)
    # where the candidates' cores are multiplied out changes rounding only
    for products in ("device", "host"):
        rec = mct._core.Recognizer(D, criterion=criterion, products=products)
        _entrywise_close(rec.recognize(queries)[0], expected)
    assert literal[3, 0, 0] == pytest.approx(0.0, abs=1e-12 * literal.max())  # query = D[0, 0]
    assert fast[3, 0, 0] == pytest.approx(0.0, abs=1e-12 * fast.max())


def test_scores_single_query_and_rank_deficient_database():
    rng = np.random.default_rng(21)
    # rank-deficient: T-mode rank 3 < min(T, M*N)
    D = np.einsum("ijk,tk->ijt", rng.standard_normal((4, 3, 3)), rng.standard_normal((9, 3)))
    q = rng.standard_normal(9)
    E = mct.recognition_scores(D, q)
    assert E.shape == (4, 3)
    _entrywise_close(E, ref.recognition_scores(D, q))
    rec = _core.Recognizer(D)
    assert rec.ranks == (4, 3, 3) and rec.shape == (4, 3, 9)
    scores, best = rec.recognize(q)
    assert best.dtype == np.int64 and best.shape == (2,)
    assert tuple(best) == divmod(int(np.argmin(scores)), 3)


def test_recognizer_best_is_argmin_with_first_index_on_ties():
    rng = np.random.default_rng(22)
    D = rng.standard_normal((3, 4, 10))
    rec = _core.Recognizer(D, "frobenius", "fast", 1e-12, 1e-10)
    assert (rec.criterion, rec.path) == ("frobenius", "fast")
    qs = np.concatenate([D[2], rng.standard_normal((2, 10))])
    scores, best = rec.recognize(qs)
    assert scores.shape == (6, 3, 4) and best.shape == (6, 2)
    flat = scores.reshape(6, -1).argmin(axis=1)
    np.testing.assert_array_equal(best, np.stack(np.divmod(flat, 4), axis=1))
    np.testing.assert_array_equal(best[:4], [[2, j] for j in range(4)])


def test_recognition_errors():
    D = np.random.default_rng(23).standard_normal((3, 4, 17))
    msg = r"queries: expected shape \(Q, 17\) or \(17,\), got \(5, 16\)"
    with pytest.raises(ValueError, match=msg):
        mct.recognition_scores(D, np.ones((5, 16)))
    with pytest.raises(ValueError, match=r"queries: expected shape .* got \(0, 17\)"):
        mct.recognition_scores(D, np.ones((0, 17)))
    with pytest.raises(ValueError, match=r"D: expected shape \(M, N, T\), got \(3, 4\)"):
        mct.recognition_scores(np.ones((3, 4)), np.ones(4))
    with pytest.raises(ValueError, match=r"all zeros"):
        mct.recognition_scores(np.zeros((2, 2, 3)), np.ones(3))
    bad = D.copy()
    bad[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match=r"D\[1, 2, 3\] is not finite"):
        mct.recognition_scores(bad, np.ones(17))
    with pytest.raises(ValueError, match=r"criterion: expected 'relative' or 'frobenius'"):
        mct.recognition_scores(D, np.ones(17), criterion="l1")
    with pytest.raises(ValueError, match=r"path: expected 'fast', 'svd' or 'literal'"):
        mct.recognition_scores(D, np.ones(17), path="slow")
    with pytest.raises(ValueError, match=r"products: expected 'auto', 'device' or 'host'"):
        mct._core.Recognizer(D, products="gpu")
    with pytest.raises(ValueError, match=r"floor: expected a finite number >= 0"):
        mct.recognition_scores(D, np.ones(17), floor=-1)
    with pytest.raises(ValueError, match=r"rank_tol: expected a number in \[0, 1\)"):
        mct.recognition_scores(D, np.ones(17), rank_tol=1.0)
    with pytest.raises(ValueError, match=r"D: expected shape \(M, N, T\) with M >= 2"):
        mct.leave_one_subject_out_tensor(D[:1])


# ---------------------------------------------------------------------------
# tensor-level leave-one-subject-out
# ---------------------------------------------------------------------------


def _clustered_database(rng, M, N, T, noise):
    """Each action a smooth prototype; each subject a small offset plus noise."""
    t = np.linspace(0, 1, T)
    protos = np.stack([np.sin(2 * np.pi * (j + 1) * t + j) for j in range(N)])
    style = 0.1 * rng.standard_normal((M, 1, T))
    return protos[None] + style + noise * rng.standard_normal((M, N, T))


@pytest.mark.parametrize("path", ["fast", "svd", "literal"])
def test_loso_tensor_matches_reference(path):
    rng = np.random.default_rng(24)
    D = _clustered_database(rng, 4, 3, 12, 0.3)
    acc, conf, pred = mct.leave_one_subject_out_tensor(D, path=path)
    racc, rconf, rpred = ref.leave_one_subject_out(D)
    assert acc == racc
    np.testing.assert_array_equal(conf, rconf)
    np.testing.assert_array_equal(pred, rpred)
    assert conf.dtype == pred.dtype == np.int64 and pred.shape == (4, 3, 2)


# ---------------------------------------------------------------------------
# MotionRecognizer
# ---------------------------------------------------------------------------


def _samples(rng, subjects, actions, T, takes, noise=0.05):
    """Feature vectors: one prototype per action, a style per subject, noise per take."""
    t = np.linspace(0, 1, T)
    protos = {a: np.sin(2 * np.pi * (k + 1) * t + k) for k, a in enumerate(actions)}
    styles = {s: 0.1 * rng.standard_normal(T) for s in subjects}
    X, S, L = [], [], []
    for s in subjects:
        for a in actions:
            for _ in range(takes):
                X.append(protos[a] + styles[s] + noise * rng.standard_normal(T))
                S.append(s)
                L.append(a)
    return np.array(X), S, L


def test_motion_recognizer_fit_predict_score_recognize():
    rng = np.random.default_rng(25)
    subjects, actions = ["carol", "alice", "bob"], ["walk", "run", "jump", "sit"]
    X, S, L = _samples(rng, subjects, actions, 30, takes=3)
    model = mct.MotionRecognizer()
    assert model.fit(X, S, L) is model
    assert list(model.subjects_) == sorted(subjects)
    assert list(model.classes_) == sorted(actions)
    assert model.database_.shape == (3, 4, 30)
    np.testing.assert_array_equal(model.n_takes_, 3)
    # takes="mean": each cell is the mean of its takes
    k = [i for i in range(len(S)) if S[i] == "bob" and L[i] == "run"]
    np.testing.assert_allclose(model.database_[1, 1], X[k].mean(axis=0), rtol=1e-14)
    assert model.ranks_ == _core.Recognizer(model.database_).ranks

    Xq, _, Lq = _samples(np.random.default_rng(26), subjects, actions, 30, takes=1)
    pred = model.predict(Xq)
    assert pred.shape == (len(Lq),)
    E = ref.recognition_scores(model.database_, Xq)
    expected = model.classes_[E.reshape(len(Lq), -1).argmin(axis=1) % 4]
    np.testing.assert_array_equal(pred, expected)
    assert model.score(Xq, Lq) == pytest.approx(np.mean(pred == np.array(Lq)))
    assert model.score(Xq, Lq) > 0.5

    r = model.recognize(X[k[0]])
    assert r.action == "run" and isinstance(r.action, str)
    assert r.subject in subjects and r.scores.shape == (3, 4)
    _entrywise_close(r.scores, ref.recognition_scores(model.database_, X[k[0]]))
    assert model.predict(X[k[0]]).tolist() == ["run"]
    assert model.predict_subject(model.database_[2, 0]).tolist() == ["carol"]
    assert model.decision_scores(Xq).shape == (len(Lq), 3, 4)


def test_motion_recognizer_takes_first_and_frobenius():
    rng = np.random.default_rng(27)
    X, S, L = _samples(rng, [0, 1, 2], ["a", "b"], 16, takes=2)
    model = mct.MotionRecognizer(criterion="frobenius", takes="first").fit(X, S, L)
    first = [
        X[next(i for i in range(len(S)) if (S[i], L[i]) == (s, a))] for s in range(3) for a in "ab"
    ]
    np.testing.assert_array_equal(model.database_.reshape(6, 16), np.array(first))
    assert model.n_takes_.tolist() == [[2, 2]] * 3


def test_motion_recognizer_pickle_round_trip():
    rng = np.random.default_rng(28)
    X, S, L = _samples(rng, ["p1", "p2", "p3"], ["x", "y", "z"], 20, takes=2)
    model = mct.MotionRecognizer(path="literal").fit(X, S, L)
    before = model.predict(X)
    assert "_recognizer" in model.__dict__
    blob = pickle.dumps(model)
    back = pickle.loads(blob)
    assert "_recognizer" not in back.__dict__  # rebuilt lazily
    assert back.get_params() == model.get_params()
    np.testing.assert_array_equal(back.database_, model.database_)
    np.testing.assert_array_equal(back.predict(X), before)
    assert back.ranks_ == model.ranks_
    unfitted = pickle.loads(pickle.dumps(mct.MotionRecognizer(takes="first")))
    assert unfitted.takes == "first" and "takes='first'" in repr(unfitted)


def test_motion_recognizer_errors():
    rng = np.random.default_rng(29)
    X, S, L = _samples(rng, ["p1", "p2"], ["x", "y"], 8, takes=1)
    with pytest.raises(ValueError, match=r"no take of subject 'p2' performing 'y'"):
        mct.MotionRecognizer().fit(X[:3], S[:3], L[:3])
    with pytest.raises(ValueError, match=r"subjects has 3 entries"):
        mct.MotionRecognizer().fit(X, S[:3], L)
    with pytest.raises(ValueError, match=r"motions: expected shape \(n_samples, T\)"):
        mct.MotionRecognizer().fit(X[0], S[:1], L[:1])
    with pytest.raises(ValueError, match=r"takes: expected one of"):
        mct.MotionRecognizer(takes="all").fit(X, S, L)
    with pytest.raises(ValueError, match=r"not fitted"):
        mct.MotionRecognizer().predict(X)
    model = mct.MotionRecognizer().fit(X, S, L)
    with pytest.raises(ValueError, match=r"X: expected shape \(Q, 8\) or \(8,\), got \(4, 7\)"):
        model.predict(X[:, :7])
    with pytest.raises(ValueError, match=r"motion: expected one feature vector"):
        model.recognize(X)
    with pytest.raises(ValueError, match=r"not a parameter"):
        model.set_params(alpha=1)


# ---------------------------------------------------------------------------
# leave_one_subject_out on feature vectors
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_loso_one_take_per_cell_matches_reference_tensor_loso(criterion):
    rng = np.random.default_rng(30)
    subjects, actions = ["s1", "s2", "s3", "s4", "s5"], ["a", "b", "c"]
    X, S, L = _samples(rng, subjects, actions, 10, takes=1, noise=0.5)
    order = rng.permutation(len(S))  # input order must not matter
    X, S, L = X[order], [S[k] for k in order], [L[k] for k in order]
    res = mct.leave_one_subject_out(X, S, L, criterion=criterion, every_take=True)
    D = mct.MotionRecognizer().fit(X, S, L).database_
    racc, rconf, rpred = ref.leave_one_subject_out(D, criterion=criterion)
    assert res.accuracy == racc
    np.testing.assert_array_equal(res.confusion, rconf)
    assert list(res.classes) == actions
    assert len(res.predictions) == len(S)
    # nearest subjects agree with the reference's predicted (i*, j*)
    for p in res.predictions:
        i, j = subjects.index(p.subject), actions.index(p.true)
        assert (subjects.index(p.nearest_subject), actions.index(p.predicted)) == tuple(rpred[i, j])
    tensor = mct.leave_one_subject_out_tensor(D, criterion=criterion)
    assert tensor.accuracy == racc


def test_loso_every_take_and_cell_means():
    rng = np.random.default_rng(31)
    X, S, L = _samples(rng, ["u", "v", "w"], [1, 2], 12, takes=3, noise=0.1)
    res = mct.leave_one_subject_out(X, S, L, every_take=True, progress=True)
    assert res.confusion.sum() == len(S) and res.confusion.shape == (2, 2)
    assert res.accuracy == np.trace(res.confusion) / len(S)
    assert all(p.nearest_subject != p.subject for p in res.predictions)
    means = mct.leave_one_subject_out(X, S, L, every_take=False)
    assert means.confusion.sum() == 3 * 2
    first = mct.leave_one_subject_out(X, S, L, takes="first", every_take=False)
    assert first.confusion.sum() == 3 * 2
    with pytest.raises(ValueError, match=r"needs >= 2 subjects"):
        mct.leave_one_subject_out(X[:6], S[:6], L[:6])


def test_relative_criterion_conditioning_bounds_disagreement_with_an_independent_code():
    # E sums |Z - Z'| / |Z|: a core entry's rounding (about eps * ||Z||_F in any backward-stable
    # HOSVD) divided by the smallest kept |Z| moves E. Two codes that compute the database core Z
    # independently (ours vs the NumPy reference, or vs the TensorLy peer in
    # benchmarks/bench_recognizer.py: 5.9e-8 at M=30, N=5, T=18000, where max|Z| / min|Z| is
    # 2.6e7) can differ by that much; our three paths share Z and agree better. Here the
    # T-mode spectrum spans 8 decades, so min|Z| is tiny: ||Z||_F / min|Z| = 5.2e10, so the
    # bound 10 eps kappa is 1.1e-4; measured: each path vs the reference 2.0e-9..2.1e-9, fast
    # vs svd 4.2e-10, fast vs literal 2.4e-10.
    rng = np.random.default_rng(31)
    M, N, T = 6, 4, 60
    K = M * N
    G = rng.standard_normal((K, K)) * 10.0 ** (-8.0 * np.arange(K) / K)
    D = (G @ rng.standard_normal((K, T))).reshape(M, N, T)
    q = rng.standard_normal((2, T))
    core, _ = mct.hosvd(D)
    a = np.abs(core)
    kappa = np.linalg.norm(core) / a[a > 1e-12 * a.max()].min()
    eps = np.finfo(float).eps
    e_ref = ref.recognition_scores(D, q)
    e = {p: mct.recognition_scores(D, q, path=p) for p in ("fast", "svd", "literal")}
    bound = 10 * eps * kappa
    for p, v in e.items():
        err = np.max(np.abs(v - e_ref) / e_ref)
        assert err <= bound, f"{p} vs reference {err:.2e} > 10 eps kappa = {bound:.2e}"
    # sharing the database core, the paths agree to much better than the bound
    for p in ("svd", "literal"):
        err = np.max(np.abs(e["fast"] - e[p]) / e[p])
        assert err <= 1e-3 * bound, f"fast vs {p} {err:.2e}"


class _Scale:
    """A minimal normalizer: per-column z-score (records what it was fitted on)."""

    def fit(self, X):
        self.n_fit = len(X)
        self.mean_, self.std_ = X.mean(axis=0), X.std(axis=0) + 1e-12
        return self

    def transform(self, X):
        return (X - self.mean_) / self.std_


def test_normalizer_is_fitted_on_the_training_motions_only():
    rng = np.random.default_rng(40)
    M, N, T = 4, 3, 12
    D = _clustered_database(rng, M, N, T, 0.2) * rng.uniform(1, 50, T)  # badly scaled columns
    X = D.reshape(M * N, T)
    S = np.repeat(np.arange(M), N)
    L = np.tile(np.arange(N), M)
    norm = _Scale()
    model = mct.MotionRecognizer(method="nearest", normalizer=norm).fit(X, S, L)
    assert not hasattr(norm, "mean_")  # the given object is a template, left unfitted
    np.testing.assert_allclose(model.normalizer_.mean_, X.mean(axis=0))
    # predictions equal those of a model fitted on the transformed motions by hand
    Z = model.normalizer_.transform(X)
    plain = mct.MotionRecognizer(method="nearest").fit(Z, S, L)
    q = X[:5] + 0.01
    np.testing.assert_array_equal(model.predict(q), plain.predict(model.normalizer_.transform(q)))
    # in leave-one-subject-out, each fold's normalizer sees the other subjects only
    seen = []

    class Spy(_Scale):
        def fit(self, X):
            seen.append(len(X))
            return super().fit(X)

    mct.leave_one_subject_out(X, S, L, method="nearest", normalizer=Spy())
    assert seen == [(M - 1) * N] * M
