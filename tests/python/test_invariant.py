"""The people-aware recognizers (invariant, invariant-mean, discriminant) against their references.

The NumPy models of mocaptensor.recognition.invariant and .discriminant are checked against
scikit-learn (the logistic regression's objective, LinearDiscriminantAnalysis's rule) and the
plain loops of mocaptensor.testing.reference_invariant; leave-one-subject-out of every method
against the oracle is in test_methods.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import people_takes
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.linear_model import LogisticRegression

import mocaptensor as mct
from mocaptensor.recognition.discriminant import DiscriminantModel
from mocaptensor.recognition.invariant import InvariantModel, people_deviations, people_subspace
from mocaptensor.recognition.logistic import SoftmaxRegression, _fit_lbfgs
from mocaptensor.testing.reference_invariant import people_aware_classify


def _takes(rng, M=5, N=4, T=24, takes=2, noise=0.2):
    """Each person adds their own offset and scale to every action, takes add noise."""
    return people_takes(rng, M, N, T, takes, noise, offset=0.8)


def test_softmax_regression_is_sklearns_objective():
    X, _, L = _takes(np.random.default_rng(1))
    ours = SoftmaxRegression(C=0.5).fit(X, L, 4)
    ref = LogisticRegression(C=0.5, tol=1e-12, max_iter=20000).fit(X, L)
    # the multinomial logits are defined up to a constant per row: compare centred ones
    a = ours.coef_ - ours.coef_.mean(axis=0)
    b = ref.coef_ - ref.coef_.mean(axis=0)
    np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(b).max())
    np.testing.assert_allclose(
        np.exp(ours.predict_log_proba(X)), ref.predict_proba(X), atol=1e-6
    )
    with pytest.raises(ValueError, match="C: expected a number > 0"):
        SoftmaxRegression(C=0)
    with pytest.raises(ValueError, match="y: expected"):
        SoftmaxRegression().fit(X, L, 3)


def _penalized_loss(X, L, C, coef, intercept):
    """The objective the fit minimizes, written out: the check on the span fit's optimum."""
    z = X @ coef.T + intercept
    zmax = z.max(axis=1, keepdims=True)
    lse = zmax[:, 0] + np.log(np.exp(z - zmax).sum(axis=1))
    return float(np.sum(lse - z[np.arange(len(L)), L]) + 0.5 / C * np.sum(coef * coef))


@pytest.mark.parametrize("S, T, rank", [(40, 300, 40), (24, 25, 24), (30, 120, 12)])
def test_softmax_regression_in_the_row_span_is_the_direct_fit(S, T, rank):
    # S < T: the fit runs on R^T of X^T = Q R; the direct L-BFGS on X must give the same optimum
    rng = np.random.default_rng(6)
    K, C = 4, 0.5
    L = np.arange(S) % K
    A = rng.standard_normal((S, rank)) + 1.5 * rng.standard_normal((K, rank))[L]
    X = A @ rng.standard_normal((rank, T)) / np.sqrt(rank)  # rank < S: R^T is singular
    span = SoftmaxRegression(C=C).fit(X, L, K)
    onehot = np.eye(K)[L]
    W, b = _fit_lbfgs(X, onehot, 1.0 / C, span.tol, span.max_iter)
    np.testing.assert_allclose(span.coef_, W.T, rtol=0, atol=1e-5 * np.abs(W).max())
    np.testing.assert_allclose(span.intercept_, b, rtol=0, atol=1e-5 * np.abs(W).max())
    want = _penalized_loss(X, L, C, W.T, b)
    assert abs(_penalized_loss(X, L, C, span.coef_, span.intercept_) - want) <= 1e-10 * want
    Qs = rng.standard_normal((50, T))
    direct = X @ W + b, Qs @ W + b
    for q, z in zip((X, Qs), direct):
        np.testing.assert_array_equal(span.decision_function(q).argmax(axis=1), z.argmax(axis=1))
    again = SoftmaxRegression(C=C).fit(X, L, K)  # deterministic: the same bits twice
    np.testing.assert_array_equal(again.coef_, span.coef_)
    np.testing.assert_array_equal(again.intercept_, span.intercept_)
    assert span.coef_.shape == (K, T) and span.coef_.flags.c_contiguous


def test_softmax_regression_with_as_many_takes_as_features_is_the_direct_fit():
    rng = np.random.default_rng(7)
    for S, T in [(40, 40), (60, 12)]:
        X, L = rng.standard_normal((S, T)), np.arange(S) % 3
        ours = SoftmaxRegression().fit(X, L, 3)
        W, b = _fit_lbfgs(X, np.eye(3)[L], 1.0, ours.tol, ours.max_iter)
        np.testing.assert_array_equal(ours.coef_, W.T)  # no reparametrization: the same bits
        np.testing.assert_array_equal(ours.intercept_, b)


def test_people_subspace_holds_the_people_offsets():
    rng = np.random.default_rng(2)
    X, S, L = _takes(rng, noise=0.0)
    dev = people_deviations(X, L, S, 4)
    P = people_subspace(dev, 1.0)
    np.testing.assert_allclose(P @ P.T, np.eye(P.shape[0]), atol=1e-12)
    # every person's deviation lies in P's span: projected out, nothing is left
    rest = dev - (dev @ P.T) @ P
    assert np.abs(rest).max() < 1e-10 * np.abs(dev).max()
    assert people_subspace(dev, 0.0).shape == (0, X.shape[1])
    assert people_subspace(dev, 0.5).shape[0] < P.shape[0]
    with pytest.raises(ValueError, match="energy"):
        people_subspace(dev, 1.5)


@pytest.mark.parametrize("method", ["invariant", "invariant-mean", "discriminant"])
def test_models_match_the_plain_reference(method):
    rng = np.random.default_rng(3)
    X, S, L = _takes(rng, noise=0.6)
    Q = X[:7] + 0.5 * rng.standard_normal((7, X.shape[1]))
    if method == "discriminant":
        model = DiscriminantModel(X, L, S, 4)
    else:
        kind = "logistic" if method == "invariant" else "mean"
        model = InvariantModel(X, L, S, 4, classifier=kind)
    want = people_aware_classify(X, L, S, Q, method, 4)
    np.testing.assert_array_equal(model.scores(Q).argmin(axis=1), want)


def test_discriminant_is_sklearns_lda_with_one_take_per_cell():
    rng = np.random.default_rng(4)
    X, S, L = _takes(rng, T=40, takes=1, noise=0.5)
    Q = rng.standard_normal((9, 40))
    ours = DiscriminantModel(X, L, S, 4, shrinkage=0.3)
    lda = LinearDiscriminantAnalysis(solver="eigen", shrinkage=0.3).fit(X, L)
    # -1/2 squared distance in the discriminant space = LDA's decision up to a per-query constant
    got = -0.5 * ours.scores(Q)
    want = lda.decision_function(Q)
    np.testing.assert_allclose(
        got - got[:, :1], want - want[:, :1], rtol=1e-8, atol=1e-8 * np.abs(want).max()
    )
    D = ours.transform(X)
    within = (D - ours.means[L]).T @ (D - ours.means[L]) / len(X)
    assert np.all(np.diag(within) <= 1.0 + 1e-9)  # W^T S_w W = I for the shrunk S_w
    with pytest.raises(ValueError, match="shrinkage"):
        DiscriminantModel(X, L, S, 4, shrinkage=2.0)


@pytest.mark.parametrize("method", ["invariant", "invariant-mean", "discriminant"])
def test_estimator_methods_need_subjects_and_beat_chance_on_new_people(method):
    rng = np.random.default_rng(5)
    X, S, L = _takes(rng, M=6, noise=0.4)
    names = [f"s{s}" for s in S]
    with pytest.raises(ValueError, match="subjects: method="):
        mct.MotionRecognizer(method=method).fit(X, L)
    model = mct.MotionRecognizer(method=method).fit(X, L, subjects=names)
    assert model.ranks_[0] >= 1
    res = mct.leave_one_subject_out(X, names, L.tolist(), method=method)
    assert res.accuracy >= 0.9
    with pytest.raises(ValueError, match="names no subject"):
        model.predict_subject(X)
