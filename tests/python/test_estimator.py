"""Tests of mocaptensor.recognition.estimator: MotionRecognizer fit, predict, pickling, errors.

The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from _helpers import entrywise_close, recognizer, samples
from sklearn.exceptions import NotFittedError

import mocaptensor as mct
from mocaptensor.testing import reference as ref


def test_motion_recognizer_fit_predict_score_recognize():
    rng = np.random.default_rng(25)
    subjects, actions = ["carol", "alice", "bob"], ["walk", "run", "jump", "sit"]
    X, S, L = samples(rng, subjects, actions, 30, takes=3)
    model = mct.MotionRecognizer()
    assert model.fit(X, L, subjects=S) is model
    assert list(model.subjects_) == sorted(subjects)
    assert list(model.classes_) == sorted(actions)
    assert model.database_.shape == (3, 4, 30)
    np.testing.assert_array_equal(model.n_takes_, 3)
    # takes="mean": each cell is the mean of its takes
    k = [i for i in range(len(S)) if S[i] == "bob" and L[i] == "run"]
    np.testing.assert_allclose(model.database_[1, 1], X[k].mean(axis=0), rtol=1e-14)
    assert model.ranks_ == recognizer(model.database_).ranks

    Xq, _, Lq = samples(np.random.default_rng(26), subjects, actions, 30, takes=1)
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
    entrywise_close(r.scores, ref.recognition_scores(model.database_, X[k[0]]))
    assert model.predict(X[k[0]]).tolist() == ["run"]
    assert model.predict_subject(model.database_[2, 0]).tolist() == ["carol"]
    assert model.decision_scores(Xq).shape == (len(Lq), 3, 4)


def test_motion_recognizer_takes_first_and_frobenius():
    rng = np.random.default_rng(27)
    X, S, L = samples(rng, [0, 1, 2], ["a", "b"], 16, takes=2)
    model = mct.MotionRecognizer(criterion="frobenius", takes="first").fit(X, L, subjects=S)
    first = [
        X[next(i for i in range(len(S)) if (S[i], L[i]) == (s, a))] for s in range(3) for a in "ab"
    ]
    np.testing.assert_array_equal(model.database_.reshape(6, 16), np.array(first))
    assert model.n_takes_.tolist() == [[2, 2]] * 3


def test_motion_recognizer_pickle_round_trip():
    rng = np.random.default_rng(28)
    X, S, L = samples(rng, ["p1", "p2", "p3"], ["x", "y", "z"], 20, takes=2)
    model = mct.MotionRecognizer(path="literal").fit(X, L, subjects=S)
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
    X, S, L = samples(rng, ["p1", "p2"], ["x", "y"], 8, takes=1)
    with pytest.raises(ValueError, match=r"^X: no take of subject 'p2' performing 'y'"):
        mct.MotionRecognizer().fit(X[:3], L[:3], subjects=S[:3])
    with pytest.raises(ValueError, match=r"^subjects: expected 4 entries \(one per row of X\), got 3$"):
        mct.MotionRecognizer().fit(X, L, subjects=S[:3])
    with pytest.raises(ValueError, match=r"^y: expected 4 labels \(one per row of X\), got 2$"):
        mct.MotionRecognizer().fit(X, L[:2], subjects=S)
    with pytest.raises(ValueError, match=r"^y: expected a 1-d sequence of labels, got shape \(4, 2\)$"):
        mct.MotionRecognizer().fit(X, np.zeros((4, 2)), subjects=S)
    with pytest.raises(ValueError, match=r"^y: MotionRecognizer requires y to be passed"):
        mct.MotionRecognizer().fit(X, None, subjects=S)
    with pytest.raises(ValueError, match=r"^Unknown label type: continuous"):
        mct.MotionRecognizer().fit(X, [0.5, 1.5, 2.5, 3.5], subjects=S)
    with pytest.raises(ValueError, match=r"Expected 2D array, got 1D array instead"):
        mct.MotionRecognizer().fit(X[0], L[:1], subjects=S[:1])
    with pytest.raises(ValueError, match=r"^Input X contains NaN"):
        mct.MotionRecognizer().fit(np.where(X > 0, np.nan, X), L, subjects=S)
    with pytest.raises(ValueError, match=r"^takes: expected one of 'mean', 'first', got 'all'$"):
        mct.MotionRecognizer(takes="all").fit(X, L, subjects=S)
    with pytest.raises(NotFittedError, match=r"This MotionRecognizer instance is not fitted yet"):
        mct.MotionRecognizer().predict(X)
    model = mct.MotionRecognizer().fit(X, L, subjects=S)
    with pytest.raises(
        ValueError, match=r"^X has 7 features, but MotionRecognizer is expecting 8 features"
    ):
        model.predict(X[:, :7])
    with pytest.raises(ValueError, match=r"^motion: expected one feature vector of shape \(T,\), "):
        model.recognize(X)
    with pytest.raises(ValueError, match=r"^Invalid parameter 'alpha' for estimator MotionRecognizer"):
        model.set_params(alpha=1)
    with pytest.raises(TypeError, match=r"^fit: expected fit\(X, y, \*, subjects=None\), got 4 "):
        model.fit(X, L, S, S)


@pytest.mark.parametrize("method", ["paper", "multilinear", "multilinear-projection"])
def test_tensor_methods_need_subjects(method):
    X, _, L = samples(np.random.default_rng(30), ["p1", "p2"], ["x", "y"], 8, takes=1)
    with pytest.raises(
        ValueError,
        match=rf"^subjects: method='{method}' needs the subject of every take \(its database "
        r"tensor has a people mode\); pass fit\(X, y, subjects=...\)$",
    ):
        mct.MotionRecognizer(method=method).fit(X, L)


@pytest.mark.parametrize("method", ["nearest", "pca"])
def test_sample_methods_work_without_subjects(method):
    rng = np.random.default_rng(31)
    X, S, L = samples(rng, ["p1", "p2", "p3"], ["x", "y", "z"], 10, takes=2)
    bare = mct.MotionRecognizer(method=method).fit(X, L)
    named = mct.MotionRecognizer(method=method).fit(X, L, subjects=S)
    assert "subjects_" not in vars(bare) and "sample_subjects_" not in vars(bare)
    assert bare.n_features_in_ == 10 and list(bare.classes_) == ["x", "y", "z"]
    q = X + 0.01 * rng.standard_normal(X.shape)
    np.testing.assert_array_equal(bare.predict(q), named.predict(q))
    assert bare.recognize(q[0]).subject is None and named.recognize(q[0]).subject in S
    with pytest.raises(
        ValueError,
        match=r"^predict_subject: this MotionRecognizer was fitted without subjects; "
        r"fit it with fit\(X, y, subjects=...\)$",
    ):
        bare.predict_subject(q)


def test_old_argument_order_is_deprecated():
    X, S, L = samples(np.random.default_rng(32), ["p1", "p2", "p3"], ["x", "y"], 8, takes=2)
    with pytest.warns(
        DeprecationWarning,
        match=r"^MotionRecognizer.fit\(motions, subjects, labels\) is deprecated and will be "
        r"removed in the next release; use fit\(X, labels, subjects=subjects\)$",
    ):
        old = mct.MotionRecognizer().fit(X, S, L)
    new = mct.MotionRecognizer().fit(X, L, subjects=S)
    np.testing.assert_array_equal(old.database_, new.database_)
    np.testing.assert_array_equal(old.subjects_, new.subjects_)
    np.testing.assert_array_equal(old.classes_, new.classes_)
    with pytest.raises(TypeError, match=r"got 3 positional arguments and subjects="):
        mct.MotionRecognizer().fit(X, S, L, subjects=S)


def test_set_params_drops_the_compiled_recognizer():
    X, S, L = samples(np.random.default_rng(33), ["p1", "p2", "p3"], ["x", "y"], 8, takes=1)
    model = mct.MotionRecognizer().fit(X, L, subjects=S)
    assert "_recognizer" in vars(model)
    assert model.set_params(criterion="frobenius") is model
    assert "_recognizer" not in vars(model) and model.criterion == "frobenius"
    assert model.get_params()["criterion"] == "frobenius"


# ---------------------------------------------------------------------------
# leave_one_subject_out on feature vectors
# ---------------------------------------------------------------------------


