"""Tests of mocaptensor.recognition.validation: leave-one-subject-out, tensor and samples.

Compared with the NumPy reference (mocaptensor.testing.reference); the tests import the installed
package (``pip install .`` first).
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import clustered_database, samples

import mocaptensor as mct
from mocaptensor.testing import reference as ref


@pytest.mark.parametrize("path", ["fast", "svd", "literal"])
def test_loso_tensor_matches_reference(path):
    rng = np.random.default_rng(24)
    D = clustered_database(rng, 4, 3, 12, 0.3)
    acc, conf, pred = mct.leave_one_subject_out_tensor(D, path=path)
    racc, rconf, rpred = ref.leave_one_subject_out(D)
    assert acc == racc
    np.testing.assert_array_equal(conf, rconf)
    np.testing.assert_array_equal(pred, rpred)
    assert conf.dtype == pred.dtype == np.int64 and pred.shape == (4, 3, 2)




@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_loso_one_take_per_cell_matches_reference_tensor_loso(criterion):
    rng = np.random.default_rng(30)
    subjects, actions = ["s1", "s2", "s3", "s4", "s5"], ["a", "b", "c"]
    X, S, L = samples(rng, subjects, actions, 10, takes=1, noise=0.5)
    order = rng.permutation(len(S))  # input order must not matter
    X, S, L = X[order], [S[k] for k in order], [L[k] for k in order]
    res = mct.leave_one_subject_out(X, S, L, criterion=criterion, every_take=True)
    D = mct.MotionRecognizer().fit(X, L, subjects=S).database_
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
    X, S, L = samples(rng, ["u", "v", "w"], [1, 2], 12, takes=3, noise=0.1)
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
    D = clustered_database(rng, M, N, T, 0.2) * rng.uniform(1, 50, T)  # badly scaled columns
    X = D.reshape(M * N, T)
    S = np.repeat(np.arange(M), N)
    L = np.tile(np.arange(N), M)
    norm = _Scale()
    model = mct.MotionRecognizer(method="nearest", normalizer=norm).fit(X, L, subjects=S)
    assert not hasattr(norm, "mean_")  # the given object is a template, left unfitted
    np.testing.assert_allclose(model.normalizer_.mean_, X.mean(axis=0))
    # predictions equal those of a model fitted on the transformed motions by hand
    Z = model.normalizer_.transform(X)
    plain = mct.MotionRecognizer(method="nearest").fit(Z, L, subjects=S)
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

