"""Tests of MotionRecognizer as a scikit-learn estimator: Pipeline, cross_val_score, GridSearchCV,
metadata routing and sklearn's own check_estimator.

The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import pickle
from collections import Counter

import numpy as np
import pytest
import sklearn
from _helpers import samples
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, LeaveOneGroupOut, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import check_estimator

import mocaptensor as mct

SUBJECTS = ["ann", "bo", "cy", "di"]
ACTIONS = ["jump", "run", "walk"]


def _corpus(seed=60, takes=2):
    """Takes of 4 subjects x 3 actions: 12 signal columns and 4 of loud noise (raw, the noise
    drowns the signal; z-scored per column, it does not)."""
    rng = np.random.default_rng(seed)
    X, S, L = samples(rng, SUBJECTS, ACTIONS, 12, takes=takes, noise=0.3)
    X = X * rng.uniform(1, 4, X.shape[1]) + rng.uniform(-5, 5, X.shape[1])
    loud = 50 * rng.standard_normal((X.shape[0], 4))
    return np.hstack([X, loud]), S, L


def _per_subject_accuracy(res):
    """Accuracy of each held-out subject of a LOSOResult, subjects in sorted order."""
    hits = {}
    for p in res.predictions:
        hits.setdefault(p.subject, []).append(p.true == p.predicted)
    return [float(np.mean(hits[s])) for s in sorted(hits)]


@pytest.mark.parametrize("method", ["paper", "multilinear", "nearest"])
def test_pipeline_cross_val_score_equals_leave_one_subject_out(method):
    X, S, L = _corpus()
    pipe = Pipeline([("z", StandardScaler()), ("m", mct.MotionRecognizer(method=method))])
    scores = cross_val_score(
        pipe, X, L, groups=S, cv=LeaveOneGroupOut(), params={"m__subjects": S}
    )
    # the same protocol, with a StandardScaler fitted on each fold's training subjects
    res = mct.leave_one_subject_out(X, S, L, method=method, normalizer=StandardScaler())
    assert scores.tolist() == _per_subject_accuracy(res)
    assert np.mean(scores) == pytest.approx(res.accuracy, abs=1e-15)  # equal takes per subject
    # the normalization changes the answer here (else this test could not tell them apart)
    raw = mct.leave_one_subject_out(X, S, L, method=method)
    assert [p.predicted for p in raw.predictions] != [p.predicted for p in res.predictions]


def test_pipeline_with_metadata_routing():
    X, S, L = _corpus()
    want = cross_val_score(
        Pipeline([("z", StandardScaler()), ("m", mct.MotionRecognizer())]),
        X, L, groups=S, cv=LeaveOneGroupOut(), params={"m__subjects": S},
    )  # fmt: skip
    with sklearn.config_context(enable_metadata_routing=True):
        # the recognizer requests subjects by default: no set_fit_request needed
        pipe = Pipeline([("z", StandardScaler()), ("m", mct.MotionRecognizer())])
        # groups, too, travel in params under routing
        got = cross_val_score(pipe, X, L, cv=LeaveOneGroupOut(), params={"subjects": S, "groups": S})
        np.testing.assert_array_equal(got, want)
        # set_fit_request(subjects=False) turns the request off: then nothing consumes subjects
        off = Pipeline(
            [("z", StandardScaler()), ("m", mct.MotionRecognizer().set_fit_request(subjects=False))]
        )
        with pytest.raises(
            TypeError,
            match=r"got unexpected argument\(s\) \{'subjects'\}, which are not routed to any",
        ):
            cross_val_score(
                off, X, L, cv=LeaveOneGroupOut(), params={"subjects": S, "groups": S},
                error_score="raise",
            )  # fmt: skip


def test_grid_search_over_methods():
    X, S, L = _corpus()
    pipe = Pipeline([("z", StandardScaler()), ("m", mct.MotionRecognizer())])
    grid = {"m__method": ["paper", "nearest", "nearest-mean"], "m__criterion": ["relative"]}
    search = GridSearchCV(pipe, grid, cv=LeaveOneGroupOut()).fit(X, L, groups=S, m__subjects=S)
    means = search.cv_results_["mean_test_score"]
    for k, method in enumerate(search.cv_results_["param_m__method"]):
        res = mct.leave_one_subject_out(X, S, L, method=method, normalizer=StandardScaler())
        assert means[k] == pytest.approx(res.accuracy, abs=1e-15)
    assert search.best_params_["m__method"] == grid["m__method"][int(np.argmax(means))]
    # refitted on everything, with every subject
    best = search.best_estimator_.named_steps["m"]
    assert best.n_features_in_ == X.shape[1] and list(best.classes_) == ACTIONS
    assert search.score(X, L) == best.score(search.best_estimator_[:-1].transform(X), L)


def test_clone_and_pickle_keep_the_parameters():
    X, S, L = _corpus()
    model = mct.MotionRecognizer(method="multilinear", ranks=(2, None, None), ridge=0.1)
    fitted = clone(model).fit(X, L, subjects=S)
    assert clone(fitted).get_params() == model.get_params()
    assert not hasattr(clone(fitted), "database_")
    back = pickle.loads(pickle.dumps(fitted))
    np.testing.assert_array_equal(back.predict(X), fitted.predict(X))
    assert repr(model) == "MotionRecognizer(method='multilinear', ranks=(2, None, None), ridge=0.1)"


# check_estimator ---------------------------------------------------------------------------

#: The one check a sample method does not pass, by design.
SAMPLE_XFAIL = {
    "check_fit2d_predict1d": "a 1-d X is one query (predict(x), x of shape (T,))",
}

#: The checks that fit without subjects: they do not apply to a tensor method (its database has
#: a people mode), which raises the subjects error there (asserted below).
FITS_WITHOUT_SUBJECTS = (
    "check_classifier_data_not_an_array",
    "check_classifiers_classes",
    "check_classifiers_one_label",
    "check_classifiers_train",
    "check_dict_unchanged",
    "check_dont_overwrite_parameters",
    "check_dtype_object",
    "check_estimators_dtypes",
    "check_estimators_fit_returns_self",
    "check_estimators_nan_inf",
    "check_estimators_overwrite_params",
    "check_estimators_pickle",
    "check_f_contiguous_array_estimator",
    "check_fit2d_1feature",
    "check_fit2d_1sample",
    "check_fit2d_predict1d",
    "check_fit_check_is_fitted",
    "check_fit_idempotent",
    "check_fit_score_takes_y",
    "check_methods_sample_order_invariance",
    "check_methods_subset_invariance",
    "check_n_features_in",
    "check_n_features_in_after_fitting",
    "check_pipeline_consistency",
    "check_positive_only_tag_during_fit",
    "check_readonly_memmap_input",
    "check_supervised_y_2d",
)


def _run_checks(estimator, expected):
    results = check_estimator(
        estimator, expected_failed_checks=expected, on_fail=None, on_skip=None
    )
    status = Counter(r["status"] for r in results)
    failed = [r["check_name"] for r in results if r["status"] == "failed"]
    assert failed == [], [str(r["exception"]) for r in results if r["status"] == "failed"]
    # every expected failure does fail (the lists are exact)
    unexpected_pass = {r["check_name"] for r in results if r["expected_to_fail"]} - {
        r["check_name"] for r in results if r["status"] == "xfail"
    }
    assert unexpected_pass == set()
    skipped = {r["check_name"] for r in results if r["status"] == "skipped"}
    # array API: only with SCIPY_ARRAY_API set; the data-not-an-array check's pandas half skips
    # without pandas (its NumPy half has run by then)
    assert skipped <= {"check_array_api_input", "check_classifier_data_not_an_array"}
    return status, results


@pytest.mark.parametrize("method", ["nearest", "nearest-mean", "pca"])
def test_check_estimator_sample_methods(method):
    status, _ = _run_checks(mct.MotionRecognizer(method=method), SAMPLE_XFAIL)
    assert status["xfail"] == 1 and status["passed"] >= 50


def test_check_estimator_paper():
    expected = dict.fromkeys(FITS_WITHOUT_SUBJECTS, "fits without subjects (a tensor method)")
    status, results = _run_checks(mct.MotionRecognizer(), expected)
    for r in results:
        if r["status"] == "xfail":
            e = r["exception"]
            cause = e.__cause__ or e.__context__  # check_positive_only_tag_during_fit rewraps
            text = f"{e} {cause}"
            assert "subjects: method='paper' needs the subject of every take" in text, text
    assert status["passed"] >= 20  # parameters, cloning, repr, tags, input and unfitted errors
