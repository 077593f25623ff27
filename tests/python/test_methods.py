"""Tests of the recognizers beyond the paper: multilinear, multilinear projection, nearest
neighbour, nearest class mean and PCA (lib/multilinear.c, lib/nearest.c through mocaptensor._core,
and their adapters in mocaptensor.recognition.methods).

The C library is compared with the NumPy references of mocaptensor.testing.reference at 1e-10
(residuals and distances relative to the largest |d|^2 of the queries, the rest relative to
the largest entry); then MotionRecognizer's fit / predict / score and leave_one_subject_out are
checked for every method. The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import os
import pathlib
import pickle

import numpy as np
import pytest
from _helpers import people_takes

import mocaptensor as mct
from mocaptensor import _core, options
from mocaptensor.recognition import METHODS
from mocaptensor.recognition.methods import ADAPTERS
from mocaptensor.testing import reference_methods as refm

_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

TOL = 1e-10
# (M, N, T): T < M*N, modes of size 1, primes
SHAPES = [(4, 3, 50), (5, 4, 12), (3, 5, 40), (1, 3, 9), (3, 1, 7), (6, 5, 31)]
OPTIONS = [(None, 1e-6), (None, 0.0), ((2, 2, 3), 0.1), ((1, None, None), 1e-3)]


def _close(a, b, scale=None, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    s = np.max(np.abs(b)) if scale is None else scale
    err = np.max(np.abs(a - b)) / (s if s > 0 else 1.0)
    assert err <= tol, f"max error {err:.3g} > {tol:g}"


def _multilinear(D, ranks=None, rank_tol=1e-10, ridge=1e-6):
    """The compiled model as the adapters build it (options parsed in Python, numbers in C)."""
    return _core.Multilinear(D, options.ranks3(ranks), rank_tol, ridge)


def _nearest(X, labels, method="nearest", pca_rank=0, pca_energy=0.99):
    method = options.choose(options.METHODS, method, "method")
    return _core.Nearest(X, labels, method, pca_rank, pca_energy)


def _fits(shape, ranks):
    return ranks is None or all(r is None or r <= s for r, s in zip(ranks, shape))


# ---------------------------------------------------------------------------------- multilinear


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("ranks,ridge", OPTIONS)
def test_multilinear_matches_reference(shape, ranks, ridge):
    if not _fits(shape, ranks):  # (2, 2, 3) with one subject or action
        ranks = tuple(None if r is None else min(r, n) for r, n in zip(ranks, shape))
    rng = np.random.default_rng(40)
    D = rng.standard_normal(shape)
    Q = np.concatenate([rng.standard_normal((4, shape[2])), D[0, :1]])
    ml = _multilinear(D, ranks, 1e-10, ridge)
    res, sig, best = ml.recognize(Q)
    rres, rsig, rbest = refm.multilinear_recognize(D, Q, ranks, 1e-10, ridge)
    dd = np.max(np.sum(Q**2, axis=1))
    _close(res, rres, scale=dd)
    _close(sig, rsig, tol=1e-8 if ranks is not None else TOL)  # truncation: ill-conditioned B_a
    np.testing.assert_array_equal(best, rbest)
    core, factors = refm.multilinear_model(D, ranks)
    assert ml.ranks == core.shape
    _close(ml.core, core)
    for u, ru in zip(ml.factors, factors):
        _close(u, ru)
    # one query: the leading axis is dropped
    r1, s1, b1 = ml.recognize(Q[1])
    assert r1.shape == (shape[1],) and s1.shape == (shape[1], ml.ranks[0]) and b1.shape == (2,)
    _close(r1, res[1], scale=dd)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("ranks", [None, (2, 2, 3)])
def test_projection_matches_reference(shape, ranks):
    if not _fits(shape, ranks):
        ranks = tuple(None if r is None else min(r, n) for r, n in zip(ranks, shape))
    rng = np.random.default_rng(41)
    D = rng.standard_normal(shape)
    Q = rng.standard_normal((5, shape[2]))
    got = _multilinear(D, ranks, 1e-10, 1e-6).project(Q)
    want = refm.multilinear_project(D, Q, ranks)
    for g, w in zip(got[:4], want[:4]):
        _close(g, w)
    np.testing.assert_array_equal(got[4], want[4])


def test_multilinear_exact_recovery():
    rng = np.random.default_rng(42)
    M, N, T = 4, 3, 40
    D = rng.standard_normal((M, N, T))
    ml = _multilinear(D, None, 1e-10, 0.0)
    U1, U2, _ = ml.factors
    for i in range(M):
        for a in range(N):
            res, sig, best = ml.recognize(D[i, a])
            assert tuple(best) == (i, a)
            assert res[a] <= 1e-20 * np.sum(D[i, a] ** 2)
            _close(sig[a], U1[i])
            sim, psim, person, action, pbest = ml.project(D[i, a])
            assert tuple(pbest) == (i, a)
            assert sim[a] == pytest.approx(1.0, abs=1e-10)
            assert psim[i] == pytest.approx(1.0, abs=1e-10)
    # a new person: d = Z x1 p x2 U2[a] x3 U3 is action a, residual ~0, signature p
    for a in range(N):
        p = rng.standard_normal(ml.ranks[0])
        d = ml.synthesize(p, a)
        _close(d, refm.multilinear_synthesize(D, p, a))
        res, sig, best = ml.recognize(d)
        assert best[1] == a and res[a] <= 1e-20 * np.sum(d**2)
        _close(sig[a], p)
        _, _, person, action, pbest = ml.project(d)
        assert pbest[1] == a
        _close(np.outer(person, action), np.outer(p, U2[a]))
    # batched synthesis
    P = rng.standard_normal((3, ml.ranks[0]))
    _close(ml.synthesize(P, [0, 2, 1]), refm.multilinear_synthesize(D, P, [0, 2, 1]))


def test_multilinear_errors():
    rng = np.random.default_rng(43)
    D = rng.standard_normal((3, 2, 8))
    with pytest.raises(ValueError, match="D: expected shape"):
        _multilinear(D[0])
    with pytest.raises(ValueError, match="rank"):
        _multilinear(D, (4, None, None))
    with pytest.raises(ValueError, match="ranks: expected None or 3"):
        _multilinear(D, (1, 2))
    with pytest.raises(ValueError, match=r"ranks\[1\]"):
        _multilinear(D, (1, 0, 1))
    with pytest.raises(ValueError, match="ridge"):
        _multilinear(D, None, 1e-10, -1.0)
    with pytest.raises(ValueError, match="tol 1.5"):
        _multilinear(D, None, 1.5)
    with pytest.raises(ValueError, match="all zeros"):
        _multilinear(np.zeros((3, 2, 8)))
    ml = _multilinear(D)
    with pytest.raises(ValueError, match=r"queries: expected shape \(Q, 8\)"):
        ml.recognize(np.zeros((2, 7)))
    with pytest.raises(ValueError, match="not finite"):
        ml.project(np.full(8, np.nan))
    with pytest.raises(ValueError, match=r"actions\[0\]"):
        ml.synthesize(np.zeros(ml.ranks[0]), 5)
    with pytest.raises(ValueError, match="signatures: expected shape"):
        ml.synthesize(np.zeros(ml.ranks[0] + 1), 0)


# ---------------------------------------------------------------------------- nearest and PCA


NEAREST_CASES = [("nearest", 0, 0.99), ("nearest-mean", 0, 0.99)] + [
    ("pca", k, e) for k, e in [(0, 0.99), (0, 0.5), (3, 0.99), (100, 0.99)]
]


@pytest.mark.parametrize("method,pca_rank,pca_energy", NEAREST_CASES)
@pytest.mark.parametrize("S,T", [(30, 40), (9, 5), (4, 60)])
def test_nearest_matches_reference(method, S, T, pca_rank, pca_energy):
    rng = np.random.default_rng(44)
    X = rng.standard_normal((S, T))
    labels = np.arange(S) % 3
    Q = np.concatenate([rng.standard_normal((5, T)), X[1:2]])
    if pca_rank > min(S, T):
        with pytest.raises(ValueError, match="pca_rank"):
            _nearest(X, labels, method, pca_rank, pca_energy)
        return
    nn = _nearest(X, labels, method, pca_rank, pca_energy)
    dist, near, lab = nn.classify(Q)
    rdist, rnear, rlab = refm.nearest_classify(X, labels, Q, method, pca_rank, pca_energy)
    scale = np.max(np.sum(Q**2, axis=1)) + np.max(np.sum(X**2, axis=1))
    _close(dist, rdist, scale=scale)
    np.testing.assert_array_equal(near, rnear)
    np.testing.assert_array_equal(lab, rlab)
    if method != "nearest-mean":
        assert near[-1] == 1 or method == "pca" and nn.length < min(S - 1, T)
    assert nn.n_prototypes == (3 if method == "nearest-mean" else S)
    assert nn.n_classes == 3


def test_nearest_errors():
    X = np.random.default_rng(45).standard_normal((6, 4))
    with pytest.raises(ValueError, match="labels: expected shape"):
        _nearest(X, [0, 1])
    with pytest.raises(ValueError, match=r"labels\[1\]"):
        _nearest(X, [0, -1, 0, 1, 0, 1])
    with pytest.raises(ValueError, match="class 1 has no sample"):
        _nearest(X, [0, 2, 0, 2, 0, 2], "nearest-mean")
    with pytest.raises(ValueError, match="pca_energy"):
        _nearest(X, [0] * 6, "pca", 0, 0.0)
    with pytest.raises(ValueError, match="method"):
        _nearest(X, [0] * 6, "multilinear")
    with pytest.raises(ValueError, match="X: expected shape"):
        _nearest(X[0], [0])
    nn = _nearest(X, [0] * 6)
    with pytest.raises(ValueError, match="queries"):
        nn.classify(np.zeros(5))


# ----------------------------------------------------------------------------- LOSO in C


def _takes(rng, M=4, N=3, T=30, takes=2, noise=0.3):
    """Subjects differ by amplitude and a personal offset, takes by noise."""
    return people_takes(rng, M, N, T, takes, noise, offset=0.3)


@pytest.mark.parametrize("method", METHODS)
def test_loso_matches_reference(method):
    """The one leave-one-subject-out users reach (Python over the C models) against the NumPy
    oracle, take by take. (The C driver mct_leave_one_subject_out_samples is tested in C,
    tests/c/test_loso.c, against a naive loop.)"""
    X, S, L = _takes(np.random.default_rng(46))
    racc, rconf, rpred = refm.leave_one_subject_out_samples(X, S, L, method)
    res = mct.leave_one_subject_out(*_named(X, S, L), method=method)
    assert res.accuracy == pytest.approx(racc)
    np.testing.assert_array_equal(res.confusion, rconf)
    assert res.confusion.sum() == len(X)
    # predictions are listed subject by subject, in input order within a subject
    order = np.argsort(S, kind="stable")
    got = [c for _, _, c, _ in res.predictions]
    assert got == [f"a{rpred[k, 1]}" for k in order]
    near = [n for _, _, _, n in res.predictions]
    if not ADAPTERS[method].names_subject:
        assert all(n is None for n in near)
    else:
        assert near == [f"s{rpred[k, 0]}" for k in order]


def test_every_method_has_one_adapter():
    assert tuple(ADAPTERS) == (*options.METHODS, *options.NUMPY_METHODS) == METHODS
    assert [a.name for a in ADAPTERS.values()] == list(METHODS)
    assert {m for m, a in ADAPTERS.items() if a.tensor} == {
        "paper", "multilinear", "multilinear-projection"}  # fmt: skip


# ----------------------------------------------------------------------------- the estimator


def _named(X, S, L):
    return X, [f"s{s}" for s in S], [f"a{c}" for c in L]


@pytest.mark.parametrize("method", METHODS)
def test_recognizer_fit_predict_score(method):
    rng = np.random.default_rng(47)
    X, S, L = _named(*_takes(rng, noise=0.05))
    model = mct.MotionRecognizer(method=method).fit(X, L, subjects=S)
    assert list(model.classes_) == ["a0", "a1", "a2"]
    pred = model.predict(X)
    assert pred.shape == (len(X),)
    assert model.score(X, L) >= 0.9
    scores = model.action_scores(X)
    assert scores.shape == (len(X), 3)
    np.testing.assert_array_equal(model.classes_[np.argmin(scores, axis=1)], pred)
    raw = model.decision_scores(X[:2])
    want = {
        "paper": (2, 4, 3),
        "nearest": (2, len(X)),
        "pca": (2, len(X)),
    }.get(method, (2, 3))
    assert raw.shape == want
    r = model.recognize(X[0])
    assert r.action == pred[0]
    if not ADAPTERS[method].names_subject:
        assert r.subject is None
        with pytest.raises(ValueError, match="names no subject"):
            model.predict_subject(X)
    else:
        assert set(model.predict_subject(X)) <= set(S)
    # pickles, and the unpickled model predicts the same
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(again.predict(X), pred)
    assert again.get_params() == model.get_params()


def test_recognizer_matches_the_c_tensor_models():
    rng = np.random.default_rng(48)
    X, S, L = _named(*_takes(rng))
    model = mct.MotionRecognizer(method="multilinear", ranks=(2, None, None), ridge=0.01)
    model.fit(X, L, subjects=S)
    res, sig, best = refm.multilinear_recognize(model.database_, X, (2, None, None), 1e-10, 0.01)
    _close(model.decision_scores(X), res, scale=np.max(np.sum(X**2, axis=1)))
    _close(model.signatures(X), sig)
    np.testing.assert_array_equal(model.predict(X), model.classes_[best[:, 1]])
    assert model.ranks_ == (2, 3, 12)  # r3: the numerical rank M N
    proj = mct.MotionRecognizer(method="multilinear-projection").fit(X, L, subjects=S)
    sim = refm.multilinear_project(proj.database_, X)[0]
    _close(proj.decision_scores(X), 1 - sim)
    pca = mct.MotionRecognizer(method="pca", pca_rank=3).fit(X, L, subjects=S)
    assert pca.ranks_ == (3,)
    with pytest.raises(ValueError, match="signatures: needs method='multilinear'"):
        pca.signatures(X)


def test_recognizer_bad_parameters():
    X, S, L = _named(*_takes(np.random.default_rng(49)))
    with pytest.raises(ValueError, match="method: expected one of"):
        mct.MotionRecognizer(method="svm").fit(X, L, subjects=S)
    with pytest.raises(ValueError, match="ranks: expected None or 3"):
        mct.MotionRecognizer(method="multilinear", ranks=(1, 2)).fit(X, L, subjects=S)
    with pytest.raises(ValueError, match="ridge"):
        mct.MotionRecognizer(method="multilinear", ridge=-1).fit(X, L, subjects=S)
    with pytest.raises(ValueError, match="pca_energy"):
        mct.MotionRecognizer(method="pca", pca_energy=2).fit(X, L, subjects=S)
    # the sample methods need no complete (subject, action) table; the tensor ones do
    keep = np.arange(len(X)) != 0
    Xs, Ss, Ls = X[keep], [s for s, k in zip(S, keep) if k], [c for c, k in zip(L, keep) if k]
    Ss[0:2] = ["lone", "lone"]  # a subject with two actions only
    mct.MotionRecognizer(method="nearest").fit(Xs, Ls, subjects=Ss)
    with pytest.raises(ValueError, match="no take of subject"):
        mct.MotionRecognizer(method="multilinear").fit(Xs, Ls, subjects=Ss)


# ----------------------------------------------------------------------------------- the CLI


def test_cli_evaluate_every_method(tmp_path, capsys):
    from mocaptensor import cli

    assert cli.METHODS == METHODS == refm.METHODS == mct.METHODS
    out = tmp_path / "eval"
    args = ["evaluate", "demo", "--method", "all", "--people", "4", "--quiet", "--out", str(out)]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    table = text[text.index("method  ") :].splitlines()
    assert [row.split()[0] for row in table[1:]] == list(METHODS)
    for method in METHODS:
        assert (out / f"confusion_{method}.png").stat().st_size > 0
    assert (
        cli.main(
            ["evaluate", "demo", "--method", "pca", "--people", "4", "--quiet", "--out", str(out)]
        )
        == 0
    )
    assert "method pca" in capsys.readouterr().out
    assert (out / "confusion.png").is_file()
