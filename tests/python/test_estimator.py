"""Tests of mocaptensor.recognition.estimator: MotionRecognizer fit, predict, pickling, errors.

The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from _helpers import entrywise_close, recognizer, samples

import mocaptensor as mct
from mocaptensor.testing import reference as ref


def test_motion_recognizer_fit_predict_score_recognize():
    rng = np.random.default_rng(25)
    subjects, actions = ["carol", "alice", "bob"], ["walk", "run", "jump", "sit"]
    X, S, L = samples(rng, subjects, actions, 30, takes=3)
    model = mct.MotionRecognizer()
    assert model.fit(X, S, L) is model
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
    model = mct.MotionRecognizer(criterion="frobenius", takes="first").fit(X, S, L)
    first = [
        X[next(i for i in range(len(S)) if (S[i], L[i]) == (s, a))] for s in range(3) for a in "ab"
    ]
    np.testing.assert_array_equal(model.database_.reshape(6, 16), np.array(first))
    assert model.n_takes_.tolist() == [[2, 2]] * 3


def test_motion_recognizer_pickle_round_trip():
    rng = np.random.default_rng(28)
    X, S, L = samples(rng, ["p1", "p2", "p3"], ["x", "y", "z"], 20, takes=2)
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
    X, S, L = samples(rng, ["p1", "p2"], ["x", "y"], 8, takes=1)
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


