"""The recognizer on the real corpora of ../shared/data: Python LOSO = C LOSO, fast = literal.

The corpora come from test_corpus's fixtures (default features: 64 frames, T = 3776 for
HDM05 and 4224 for Bandai), which also test that they load, and skip when the data is absent
(``MOCAPTENSOR_DATA`` or ../shared/data, see :func:`mocaptensor.corpus.data_root`).

Bandai is cut to five of its ten contents (every other one, all 15 styles): on this 2-core
machine leave-one-out on all 10 x 15 cells takes 25 to 60 s per API (fast path, depending on its
build), and the literal path about 28 s per query on a 9 x 15 database. HDM05 is used whole.
"""

from __future__ import annotations

import numpy as np
import pytest
import test_corpus as data_tests

import mocaptensor as mct
from mocaptensor import BANDAI_CONTENTS
from mocaptensor.recognition import Prediction

# module-scoped fixtures of test_corpus, loaded once for this module too
hdm05 = data_tests.hdm05
bandai = data_tests.bandai

BANDAI_SUBSET = sorted(BANDAI_CONTENTS[::2])  # bow, byebye, run, walk, walk-left


def _python_order(corpus, subjects=None):
    """The data tensor of `subjects` (default: all), subjects and actions sorted by name.

    The Python API sorts the labels it is given; the C API takes the tensor as it is. With both
    modes in that sorted order, the two APIs work on the same database, row for row.
    """
    subjects = sorted(corpus.subjects if subjects is None else subjects)
    actions = sorted(corpus.actions)
    rows = [corpus.subjects.index(s) for s in subjects]
    cols = [corpus.actions.index(a) for a in actions]
    return np.ascontiguousarray(corpus.tensor[np.ix_(rows, cols)]), subjects, actions


def _takes(corpus, subjects):
    """Feature vectors, subject names and action names of every take of `subjects`."""
    keep = np.isin(corpus.take_subjects, [corpus.subjects.index(s) for s in subjects])
    X = corpus.take_vectors[keep]
    S = [corpus.subjects[k] for k in corpus.take_subjects[keep]]
    L = [corpus.actions[k] for k in corpus.take_actions[keep]]
    return X, S, L


# ------------------------------------------------------------- leave-one-subject-out: Python = C
def _check_loso_python_equals_c(corpus, subjects=None):
    D, subjects, actions = _python_order(corpus, subjects)
    M, N, _ = D.shape
    c_acc, c_conf, c_pred = mct.leave_one_subject_out_tensor(D)
    # From the takes: the Python API builds each training database from the cell means of the
    # other subjects' takes (takes="mean", as the corpus tensor) and queries with the held-out
    # subject's cell means (every_take=False), one query per cell as the C API does.
    X, S, L = _takes(corpus, subjects)
    res = mct.leave_one_subject_out(X, S, L, takes="mean", every_take=False)
    assert list(res.classes) == actions
    assert res.accuracy == c_acc
    np.testing.assert_array_equal(res.confusion, c_conf)
    expected = [
        Prediction(subjects[p], actions[j], actions[c_pred[p, j, 1]], subjects[c_pred[p, j, 0]])
        for p in range(M)
        for j in range(N)
    ]
    assert res.predictions == expected
    # Not a degenerate agreement: both recognize better than chance, with several classes.
    assert c_acc > 1.0 / N
    assert len({p.predicted for p in res.predictions}) > 1
    return c_acc


def test_loso_python_equals_c_on_hdm05(hdm05):
    _check_loso_python_equals_c(hdm05)


def test_loso_python_equals_c_on_bandai(bandai):
    # contents x styles: leave one content out, recognize the style
    _check_loso_python_equals_c(bandai, BANDAI_SUBSET)


# --------------------------------------------------------------------- fast and literal paths
def _fold0(corpus, subjects=None):
    """The first leave-one-out fold: the database without the first subject, and as queries
    two of that subject's takes (of the first and the last action)."""
    D, subjects, actions = _python_order(corpus, subjects)
    held = corpus.subjects.index(subjects[0])
    picks = []
    for action in (actions[0], actions[-1]):
        a = corpus.actions.index(action)
        picks.append(np.flatnonzero((corpus.take_subjects == held) & (corpus.take_actions == a))[0])
    return np.ascontiguousarray(D[1:]), corpus.take_vectors[picks]


def _check_fast_equals_literal(D, queries, criterion, tol=1e-8):
    fast = mct.recognition_scores(D, queries, criterion=criterion, path="fast")
    literal = mct.recognition_scores(D, queries, criterion=criterion, path="literal")
    Q, (M, N, _) = len(queries), D.shape
    assert fast.shape == literal.shape == (Q, M, N)
    assert literal.min() > 0  # the queries are not in the database: no score is 0
    err = np.max(np.abs(fast - literal) / literal)
    assert err <= tol, f"max relative difference fast vs literal {err:.3g} > {tol:g}"
    np.testing.assert_array_equal(
        fast.reshape(Q, -1).argmin(axis=1), literal.reshape(Q, -1).argmin(axis=1)
    )


# Measured max relative difference, fast vs literal: HDM05 1.5e-12 (relative criterion),
# 3.6e-14 (frobenius), Bandai 9.7e-14, 6.7e-14 with the per-cell-bases route; 4.0e-12, 3.4e-14,
# 2.0e-13, 7.1e-14 with the downdate route (the default since 6af521f; 2026-12-15). The best
# score beats the second best by 0.8 % or more for every query, so 1e-8 cannot flip an argmin.
@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_fast_and_literal_agree_on_hdm05(hdm05, criterion):
    D, queries = _fold0(hdm05)
    assert D.shape == (4, 11, 64 * 59)
    _check_fast_equals_literal(D, queries, criterion)


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_fast_and_literal_agree_on_bandai(bandai, criterion):
    D, queries = _fold0(bandai, BANDAI_SUBSET)
    assert D.shape == (4, 15, 64 * 66)
    _check_fast_equals_literal(D, queries, criterion)
