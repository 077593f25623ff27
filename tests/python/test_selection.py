"""Choosing the features and the method inside the training data (recognition.selection).

References: the public leave_one_subject_out for every candidate's inner accuracy, and the
hand-made nested procedure of the earlier benchmarks/nested_selection.py for the nested run.
Data: the synthetic gait corpus (5 people x 3 emotions), a small grid, so that these run fast.
"""

from __future__ import annotations

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer, FeatureSpec, feature_matrix
from mocaptensor.recognition import selection as sel
from mocaptensor.recognition.takes import FeatureCache

PEOPLE = 5


@pytest.fixture(scope="module")
def gait():
    takes = mt.synthesize_gait_corpus(n_people=PEOPLE, seed=7, noise_deg=3.0)
    takes += mt.synthesize_gait_corpus(n_people=PEOPLE, seed=8, noise_deg=3.0)  # 2 takes a cell
    motions = [m for _, _, m in takes]
    return motions, [p for p, _, _ in takes], [e for _, e, _ in takes]


GRID = sel.Grid(
    features={
        "euler/stats+velocity/z": ({"n_frames": 16, "summary": "stats+velocity"}, True),
        "quaternion/trajectory": ({"n_frames": 16, "representation": "quaternion"}, False),
        "positions/stats": ({"n_frames": 16, "representation": "positions", "summary": "stats"},
                            False),
    },
    methods={"multilinear": {"method": "multilinear"}, "nearest": {"method": "nearest"}},
)


def _normalizer(entry, spec):
    return FeatureNormalizer(spec) if entry else None


def test_inner_scores_are_leave_one_subject_out_of_each_candidate(gait):
    motions, S, L = gait
    choice = sel.select(motions, S, L, GRID)
    assert set(choice.scores) == set(GRID.candidates()) and not choice.skipped
    for (f, m), acc in choice.scores.items():
        kwargs, z = GRID.features[f]
        spec = FeatureSpec(**kwargs)
        X = np.stack([mt.features(x, spec) for x in motions])
        ref = mt.leave_one_subject_out(X, S, L, method=m, normalizer=_normalizer(z, spec))
        assert acc == pytest.approx(ref.accuracy, abs=1e-15), (f, m)
    best = max(choice.scores.values())
    first = next(c for c in GRID.candidates() if choice.scores[c] == best)  # ties: grid order
    assert (choice.features, choice.method) == first
    assert choice.inner_accuracy == best and choice.inner_queries == len(motions)
    assert choice.spec == FeatureSpec(**GRID.features[first[0]][0])


def test_nested_is_the_hand_made_procedure(gait):
    motions, S, L = gait
    res = sel.nested_leave_one_subject_out(motions, S, L, GRID)
    vectors = {}
    for f, (kwargs, _) in GRID.features.items():
        spec = FeatureSpec(**kwargs)
        vectors[f] = np.stack([mt.features(x, spec) for x in motions])
    people = sorted(set(S))
    assert [fold.subject for fold in res.folds] == people
    hits = 0
    for fold in res.folds:
        p = fold.subject
        keep = [k for k, s in enumerate(S) if s != p]
        inner = {}
        for f, m in GRID.candidates():
            kwargs, z = GRID.features[f]
            norm = _normalizer(z, FeatureSpec(**kwargs))
            r = mt.leave_one_subject_out(vectors[f][keep], [S[k] for k in keep],
                                         [L[k] for k in keep], method=m, normalizer=norm)
            inner[(f, m)] = r.accuracy
        order = GRID.candidates()
        f, m = max(order, key=lambda c: (inner[c], -order.index(c)))
        assert (fold.selection.features, fold.selection.method) == (f, m)
        assert fold.selection.inner_accuracy == pytest.approx(inner[(f, m)], abs=1e-15)
        kwargs, z = GRID.features[f]
        model = mt.MotionRecognizer(method=m, normalizer=_normalizer(z, FeatureSpec(**kwargs)))
        model.fit(vectors[f][keep], [L[k] for k in keep], subjects=[S[k] for k in keep])
        test = [k for k, s in enumerate(S) if s == p]
        pred = model.predict(vectors[f][test]).tolist()
        assert [x.predicted for x in res.predictions if x.subject == p] == pred
        assert fold.correct == sum(a == L[k] for a, k in zip(pred, test))
        hits += fold.correct
    assert res.accuracy == pytest.approx(hits / len(motions))
    assert int(res.confusion.sum()) == len(motions)
    inner = sum(f.selection.inner_accuracy * f.queries for f in res.folds) / len(motions)
    assert res.inner_accuracy == pytest.approx(inner) and res.kept == pytest.approx(
        res.accuracy / inner)


@pytest.mark.parametrize("rule", ["accuracy", "vote-all"])  # a vote reads every candidate's folds
def test_the_outer_test_subject_never_reaches_the_selection(gait, monkeypatch, rule):
    motions, S, L = gait
    spec = FeatureSpec(n_frames=16, summary="stats")
    X = np.stack([mt.features(x, spec) for x in motions])
    owner = {X[k].tobytes(): S[k] for k in range(len(S))}
    outer = [None]  # the subject the running selection must not see
    training = [None]  # the training subjects of the model being fitted
    used = []  # (outer subject, training subjects, test subject) of every fold a selection used
    fits = []  # (training subjects the model is kept under, subjects its normalizer saw)

    class Spy(FeatureNormalizer):
        def fit(self, X):  # the raw feature vectors of the training takes
            fits.append((training[-1], frozenset(owner[r.tobytes()] for r in X)))
            return super().fit(X)

    grid = sel.Grid({"spy": ({"n_frames": 16, "summary": "stats"}, Spy(spec))},
                    {"nearest": {"method": "nearest"}, "multilinear": {"method": "multilinear"}},
                    rule)
    real_select, real_fold, real_model = sel._Search.select, sel._Search.fold, sel._Search.model

    def select(self, subjects, *rest):
        outer.append(next(p for p in sorted(set(S)) if p not in subjects))
        try:
            return real_select(self, subjects, *rest)
        finally:
            outer.append(None)

    def fold(self, f, m, train, test):
        used.append((outer[-1], train, test))
        return real_fold(self, f, m, train, test)

    def model(self, f, m, train):
        training.append(train)
        return real_model(self, f, m, train)

    monkeypatch.setattr(sel._Search, "select", select)
    monkeypatch.setattr(sel._Search, "fold", fold)
    monkeypatch.setattr(sel._Search, "model", model)
    res = sel.nested_leave_one_subject_out(motions, S, L, grid)
    inner = [(p, train, test) for p, train, test in used if p is not None]
    assert {p for p, _, _ in inner} == set(S)  # every outer fold made a selection
    for p, train, test in inner:
        assert p not in train and p != test, f"outer subject {p} reached its own selection"
    assert len(fits) > 0 and all(key == who for key, who in fits)  # kept under what it saw
    for fold_ in res.folds:
        assert fold_.subject not in fold_.selection.subjects
    # and what the outer subject does cannot change its fold's choice: swap two of its labels
    p = sorted(set(S))[0]
    swapped = [("sad" if lab == "normal" else "normal" if lab == "sad" else lab) if s == p
               else lab for s, lab in zip(S, L)]  # fmt: skip
    monkeypatch.undo()
    plain = sel.Grid({"z": ({"n_frames": 16, "summary": "stats"}, True)}, grid.methods, rule)
    a = sel.nested_leave_one_subject_out(motions, S, L, plain)
    b = sel.nested_leave_one_subject_out(motions, S, swapped, plain)
    assert b.folds[0].selection.scores == a.folds[0].selection.scores
    assert b.folds[0].selection.margins == a.folds[0].selection.margins
    assert b.folds[1].selection.scores != a.folds[1].selection.scores  # the test can fail


def test_auto_recognizer_fits_the_choice_on_every_training_take(gait):
    motions, S, L = gait
    model = sel.AutoRecognizer(GRID).fit(motions[:-3], L[:-3], subjects=S[:-3])
    choice = model.selection_
    again = sel.select(motions[:-3], S[:-3], L[:-3], GRID)
    assert (choice.features, choice.method, choice.scores) == (again.features, again.method,
                                                               again.scores)
    X = np.stack([mt.features(x, choice.spec) for x in motions])
    ref = choice.recognizer().fit(X[:-3], L[:-3], subjects=S[:-3])
    np.testing.assert_array_equal(model.predict(motions[-3:]), ref.predict(X[-3:]))
    assert sorted(model.classes_.tolist()) == sorted(set(L))
    assert "inner leave-one-subject-out" in choice.describe()


def test_a_candidate_that_cannot_be_fitted_is_skipped_and_said(gait):
    motions, S, L = gait
    drop = [k for k in range(len(S)) if not (S[k] == S[0] and L[k] == L[0])]  # a missing cell
    m2 = [motions[k] for k in drop]
    choice = sel.select(m2, [S[k] for k in drop], [L[k] for k in drop], GRID)
    assert all(m == "nearest" for _, m in choice.scores) and choice.method == "nearest"
    why = choice.skipped[("quaternion/trajectory", "multilinear")]
    assert "no take of subject" in why


def test_summaries_from_cached_trajectories_equal_direct_features(gait):
    motions = gait[0][:6]
    cache = FeatureCache(motions)
    for summary in ("stats", "stats+velocity"):
        for rep in ("euler", "quaternion", "positions"):
            spec = FeatureSpec(n_frames=16, representation=rep, summary=summary)
            direct = np.stack([feature_matrix(m, spec).ravel() for m in motions])
            np.testing.assert_allclose(cache.vectors(spec), direct, rtol=1e-12, atol=1e-12)


def test_bad_grids_and_inputs_name_themselves(gait):
    motions, S, L = gait
    with pytest.raises(ValueError, match="representation"):
        sel.Grid({"x": ({"representation": "nope"}, False)}, {"nearest": {"method": "nearest"}})
    with pytest.raises(ValueError, match="method"):
        sel.Grid({"x": ({}, False)}, {"svm": {"method": "svm"}})
    with pytest.raises(ValueError, match=r"grid: needs at least one"):
        sel.Grid({}, {"nearest": {"method": "nearest"}})
    with pytest.raises(ValueError, match=r"features: 'nope' is not in the grid"):
        GRID.restrict(features=["nope"])
    assert GRID.restrict(methods=["nearest"]).candidates() == [
        (f, "nearest") for f in GRID.features]
    two = [k for k, s in enumerate(S) if s in set(sorted(set(S))[:2])]
    with pytest.raises(ValueError, match=r"nested selection needs >= 3 subjects"):
        sel.nested_leave_one_subject_out([motions[k] for k in two], [S[k] for k in two],
                                         [L[k] for k in two], GRID)
    with pytest.raises(ValueError, match=r"motions has 30 takes but subjects has 29"):
        sel.select(motions, S[:-1], L, GRID)
    g = sel.grid_for("recognition", "nearest")
    assert g.candidates() == [("recognition", "nearest")]
    assert sel.grid_for("auto", "auto").candidates() == sel.GRID.candidates()
    with pytest.raises(ValueError, match=r"features: expected 'auto' or one of"):
        sel.grid_for("nope", "auto")


def test_every_default_candidate_is_a_valid_setting():
    assert sel.GRID.candidates()[0] == ("recognition", "multilinear")
    assert sel.GRID.rule == "vote-1se"
    assert sel.grid_for("auto", "auto").rule == sel.GRID.restrict(methods=["pca"]).rule == "vote-1se"
    for f, (kwargs, z) in sel.GRID.features.items():
        FeatureSpec(**kwargs)
        assert isinstance(z, bool) or z == "subject", f
    centred = {f for f, (_, z) in sel.GRID.features.items() if z == "subject"}
    plain = set(sel.GRID.without_centring().features)
    assert centred and {f"{f}/centred" for f in plain if sel.GRID.features[f][1]} == centred
    assert plain | centred == set(sel.GRID.features)
    for m, params in sel.GRID.methods.items():
        assert params["method"] in mt.METHODS, m


# -- selection rules: the soft vote against hand-computed references ----------------------------

from mocaptensor.recognition import selection_rules as rules  # noqa: E402


def test_standardized_margins_and_vote_by_hand():
    s = np.array([[1.0, 2.0, 3.0], [5.0, 5.0, 5.0], [0.0, np.inf, 2.0]])
    z = rules.standardized(s)
    sd = np.sqrt(2.0 / 3.0)  # population std of (1, 2, 3)
    np.testing.assert_allclose(z[0], [-1 / sd, 0.0, 1 / sd], rtol=1e-15)
    np.testing.assert_array_equal(z[1], [0.0, 0.0, 0.0])  # all equal: no preference
    np.testing.assert_allclose(z[2], [-1.0, 1.0, 1.0], rtol=1e-15)  # unknown action = worst
    np.testing.assert_allclose(rules.margins(z, np.array([0, 1, 2])), [1 / sd, 0.0, -2.0])
    a = np.array([[0.0, 1.0], [2.0, -1.0]])
    b = np.array([[3.0, -2.5], [0.0, 0.5]])  # mean: [[1.5, -0.75], [1.0, -0.25]]
    np.testing.assert_array_equal(rules.soft_vote([a, b]), [1, 1])
    np.testing.assert_array_equal(rules.soft_vote([a]), [0, 1])
    np.testing.assert_array_equal(rules.soft_vote([np.zeros((1, 3))]), [0])  # ties: first


def test_rule_members_by_hand():
    order = ["a", "b", "c", "d"]
    acc = {"a": 0.90, "b": 0.95, "c": 0.95, "d": 0.93}
    mar = {"a": 1.0, "b": 0.2, "c": 0.7, "d": 3.0}
    n = 100  # one SE at 0.95: sqrt(0.95 * 0.05 / 100) = 0.0218
    assert rules.members("accuracy", acc, mar, order, n) == ["b"]
    assert rules.members("margin", acc, mar, order, n) == ["c"]
    assert rules.members("vote-tie", acc, mar, order, n) == ["b", "c"]
    assert rules.members("vote-1se", acc, mar, order, n) == ["b", "c", "d"]
    assert rules.members("vote-all", acc, mar, order, n) == ["b", "c", "d", "a"]
    assert rules.members("vote-1se", {"a": 1.0, "b": 1.0, "c": 0.99}, mar, order, n) == ["a", "b"]
    with pytest.raises(ValueError, match=r"rule: expected one of"):
        rules.members("best", acc, mar, order, n)
    with pytest.raises(ValueError, match=r"rule: expected one of"):
        sel.Grid(GRID.features, GRID.methods, "best")


def _hand_standardized(s):
    s = np.array(s, dtype=float)
    out = np.empty_like(s)
    for q, row in enumerate(s):
        sd = row.std()
        out[q] = (row - row.mean()) / sd if sd > 0 else 0.0
    return out


@pytest.mark.parametrize("rule", ["vote-1se", "vote-all"])
def test_nested_vote_is_the_hand_made_soft_vote(gait, rule):
    motions, S, L = gait
    grid = sel.Grid(GRID.features, GRID.methods, rule)
    res = sel.nested_leave_one_subject_out(motions, S, L, grid)
    vectors = {f: np.stack([mt.features(x, FeatureSpec(**kw)) for x in motions])
               for f, (kw, _) in GRID.features.items()}  # fmt: skip
    classes = sorted(set(L))
    for fold in res.folds:
        p = fold.subject
        keep = [k for k, s in enumerate(S) if s != p]
        test = [k for k, s in enumerate(S) if s == p]
        inner = {}
        for f, m in GRID.candidates():
            norm = _normalizer(GRID.features[f][1], FeatureSpec(**GRID.features[f][0]))
            inner[(f, m)] = mt.leave_one_subject_out(
                vectors[f][keep], [S[k] for k in keep], [L[k] for k in keep], method=m,
                normalizer=norm)  # fmt: skip
        accs = {c: r.accuracy for c, r in inner.items()}
        best = max(accs.values())
        tol = 0.0 if rule == "vote-all" else np.sqrt(best * (1 - best) / len(keep))
        voters = [c for c in GRID.candidates() if rule == "vote-all" or accs[c] >= best - tol - 1e-12]
        assert sorted(fold.selection.voters) == sorted(voters)
        # the vote's inner accuracy: the members' inner folds averaged
        mean_z = sum(_hand_standardized(inner[c].action_scores) for c in voters) / len(voters)
        truth = [x.true for x in inner[voters[0]].predictions]
        hits = sum(classes[j] == t for j, t in zip(mean_z.argmin(axis=1), truth))
        assert fold.selection.inner_accuracy == pytest.approx(hits / len(keep), abs=1e-15)
        # the outer answer: every member fitted on the others, its test scores standardized
        total = 0.0
        for f, m in voters:
            norm = _normalizer(GRID.features[f][1], FeatureSpec(**GRID.features[f][0]))
            model = mt.MotionRecognizer(method=m, normalizer=norm).fit(
                vectors[f][keep], [L[k] for k in keep], subjects=[S[k] for k in keep])
            assert model.classes_.tolist() == classes
            total = total + _hand_standardized(model.action_scores(vectors[f][test]))
        pred = [classes[j] for j in (total / len(voters)).argmin(axis=1)]
        assert [x.predicted for x in res.predictions if x.subject == p] == pred
        assert fold.correct == sum(a == L[k] for a, k in zip(pred, test))


def test_vote_is_deterministic_and_auto_recognizer_votes(gait):
    motions, S, L = gait
    grid = sel.Grid(GRID.features, GRID.methods, "vote-all")
    a = sel.nested_leave_one_subject_out(motions, S, L, grid)
    b = sel.nested_leave_one_subject_out(motions, S, L, grid)
    assert a.predictions == b.predictions
    assert [f.selection.voters for f in a.folds] == [f.selection.voters for f in b.folds]
    assert [f.selection.margins for f in a.folds] == [f.selection.margins for f in b.folds]
    model = sel.AutoRecognizer(grid).fit(motions[:-3], L[:-3], subjects=S[:-3])
    choice = model.selection_
    assert len(choice.voters) == len(GRID.candidates()) and "soft vote of 6" in choice.describe()
    with pytest.raises(ValueError, match=r"a vote of 6 candidates has no single recognizer"):
        choice.recognizer()
    total = 0.0
    for f, m in choice.voters:
        spec = FeatureSpec(**GRID.features[f][0])
        X = np.stack([mt.features(x, spec) for x in motions])
        rec = mt.MotionRecognizer(method=m, normalizer=_normalizer(GRID.features[f][1], spec))
        rec.fit(X[:-3], L[:-3], subjects=S[:-3])
        total = total + _hand_standardized(rec.action_scores(X[-3:]))
    expected = [sorted(set(L[:-3]))[j] for j in total.argmin(axis=1)]
    assert model.predict(motions[-3:]).tolist() == expected
