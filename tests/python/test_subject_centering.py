"""Subject centring (features.subject_centering) and the grid's ``"subject"`` settings.

References: a NumPy group-by mean for the centring itself; for the selection, the public
leave_one_subject_out on vectors centred by hand; the additive model's invariance (a constant
offset added to every take of one person changes nothing); and, as in test_selection, that the
outer test subject's takes never reach its fold's selection.
Data: random vectors, and the synthetic gait corpus (5 people x 3 emotions, 2 takes a cell).
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer, FeatureSpec
from mocaptensor.features.subject_centering import (
    action_means,
    center_by_prediction,
    center_by_subject,
)
from mocaptensor.recognition import selection as sel
from mocaptensor.recognition.cross_corpus import cross_corpus
from mocaptensor.recognition.takes import FeatureCache, Takes

PEOPLE = 5
SUMMARY = {"n_frames": 16, "summary": "stats+velocity"}


@pytest.fixture(scope="module")
def gait():
    takes = mt.synthesize_gait_corpus(n_people=PEOPLE, seed=7, noise_deg=3.0)
    takes += mt.synthesize_gait_corpus(n_people=PEOPLE, seed=8, noise_deg=3.0)
    return [m for _, _, m in takes], [p for p, _, _ in takes], [e for _, e, _ in takes]


def _grid(rule="accuracy"):
    return sel.Grid(
        {"z": (SUMMARY, True), "z/centred": (SUMMARY, "subject")},
        {"multilinear": {"method": "multilinear"}, "nearest": {"method": "nearest"}}, rule,
    )  # fmt: skip


def test_centring_is_the_group_mean_removed():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(40, 7)) * 10.0 ** rng.integers(-150, 150, size=7)  # extreme magnitudes
    S = rng.integers(0, 5, size=40).tolist()
    before = X.copy()
    C = center_by_subject(X, S)
    assert np.array_equal(X, before)  # the input is not modified
    for s in set(S):
        rows = np.array(S) == s
        ref = X[rows] - X[rows].sum(axis=0) / rows.sum()
        scale = np.abs(X).max(axis=0)  # per column: the magnitudes span 1e-150 to 1e150
        np.testing.assert_allclose(C[rows] / scale, ref / scale, rtol=0, atol=1e-14)
        np.testing.assert_allclose(C[rows].mean(axis=0) / scale, 0.0, atol=1e-14)


def test_labelled_centring_fits_the_additive_model_of_unbalanced_subjects():
    """x = a(action) + b(subject), no noise; each subject performed a different part of the
    actions (one twice). With the labels every row becomes a(its action) + one constant; the
    subjects' means alone leave each subject off by the mean of its own actions."""
    rng = np.random.default_rng(9)
    a = rng.normal(size=(5, 6))
    b = rng.normal(size=(4, 6)) * 20.0
    cells = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (1, 3), (1, 3), (2, 0), (2, 4), (2, 3),
             (3, 0), (3, 1), (3, 2), (3, 3), (3, 4)]
    S = [f"s{i}" for i, _ in cells]
    L = [f"a{j}" for _, j in cells]
    X = np.stack([a[j] + b[i] for i, j in cells])
    C = center_by_subject(X, S, L)
    shift = C[0] - a[cells[0][1]]
    np.testing.assert_allclose(C - shift, a[[j for _, j in cells]], atol=1e-9)
    M = center_by_subject(X, S)
    assert np.abs(M - M[0] + a[cells[0][1]] - a[[j for _, j in cells]]).max() > 0.1  # can fail
    # balanced (every subject every action once): the labels change nothing, to the bit
    full = [(i, j) for i in range(4) for j in range(5)]
    Y = np.stack([a[j] + b[i] + rng.normal(size=6) * 0.1 for i, j in full])
    Sf, Lf = [f"s{i}" for i, _ in full], [f"a{j}" for _, j in full]
    assert np.array_equal(center_by_subject(Y, Sf, Lf), center_by_subject(Y, Sf))
    with pytest.raises(ValueError, match=r"labels: expected one entry per row of X \(20\)"):
        center_by_subject(Y, Sf, Lf[:-1])


def _lstsq_offsets(X, S, L):
    """The reference: least squares on the subject + action indicator design, directly."""
    subjects, actions = sorted(set(S)), sorted(set(L))
    design = np.zeros((len(S), len(subjects) + len(actions)))
    for k, (s, a) in enumerate(zip(S, L)):
        design[k, subjects.index(s)] = design[k, len(subjects) + actions.index(a)] = 1.0
    coef = np.linalg.lstsq(design, X, rcond=None)[0]
    return X - coef[[subjects.index(s) for s in S]]


@pytest.mark.parametrize("magnitude", [1e-150, 1.0, 1e150])
def test_labelled_centring_is_the_least_squares_fit(magnitude):
    """A chain of 20 subjects (subject i did actions i and i+1, some twice): the design that
    alternating means converge on slowest; plus noise. Equal to least squares up to one
    constant vector (where the constant goes is a convention)."""
    rng = np.random.default_rng(4)
    cells = [(i, j) for i in range(20) for j in (i, i + 1)] + [(3, 4), (7, 7), (12, 13)]
    S, L = [f"s{i:02d}" for i, _ in cells], [f"a{j:02d}" for _, j in cells]
    X = (rng.normal(size=(len(cells), 5)) + rng.normal(size=(20, 5))[[i for i, _ in cells]]
         * 30) * magnitude  # fmt: skip
    C, ref = center_by_subject(X, S, L), _lstsq_offsets(X, S, L)
    gap = C - ref
    np.testing.assert_allclose(gap, np.broadcast_to(gap[0], gap.shape), rtol=0,
                               atol=1e-9 * magnitude)  # fmt: skip
    # two groups that share no action: each fitted alone
    S2, L2 = S[:6] + ["t1", "t1", "t2", "t2"], L[:6] + ["b1", "b2", "b1", "b2"]
    Y = rng.normal(size=(10, 3)) * magnitude
    Y[6:] += 100.0 * magnitude
    C2 = center_by_subject(Y, S2, L2)
    np.testing.assert_allclose(C2[6:], center_by_subject(Y[6:], S2[6:], L2[6:]),
                               rtol=1e-12, atol=1e-12 * magnitude)  # fmt: skip
    assert np.abs(C2[6:].mean(axis=0)).max() < 1e-9 * magnitude  # its own rows' mean


def test_prediction_centring_without_a_fixed_point_keeps_the_best_fitting_state():
    rng = np.random.default_rng(2)
    means = rng.normal(size=(3, 4))
    X = means[[0, 1, 2, 0]] + 5.0
    calls = []

    def flip(V):  # answers that alternate forever: no fixed point
        calls.append(1)
        return np.array([0, 1, 2, 0]) if len(calls) % 2 else np.array([1, 1, 1, 1])

    C = center_by_prediction(X, ["p"] * 4, means, flip, max_rounds=6)
    assert len(calls) == 7
    mean_b = X.mean(axis=0)
    states = [mean_b] + [(X - means[y]).mean(axis=0) for y in
                         ([0, 1, 2, 0], [1, 1, 1, 1], [0, 1, 2, 0], [1, 1, 1, 1], [0, 1, 2, 0],
                          [1, 1, 1, 1])]  # fmt: skip
    answers = [[0, 1, 2, 0], [1, 1, 1, 1]] * 4
    cost = [np.sum((X - b - means[answers[k]]) ** 2) for k, b in enumerate(states)]
    np.testing.assert_allclose(C, X - states[int(np.argmin(cost))], atol=1e-12)
    with pytest.raises(ValueError, match=r"recognize: expected 4 class indices in \[0, 3\)"):
        center_by_prediction(X, ["p"] * 4, means, lambda V: np.array([0, 1, 2, 3]))
    with pytest.raises(ValueError, match="max_rounds: expected >= 0, got -1"):
        center_by_prediction(X, ["p"] * 4, means, flip, max_rounds=-1)
    np.testing.assert_array_equal(center_by_prediction(X, ["p"] * 4, means, flip, max_rounds=0),
                                  center_by_subject(X, ["p"] * 4))  # fmt: skip


def test_bad_inputs_name_themselves():
    with pytest.raises(ValueError, match=r"subject 'b' has 1 take"):
        center_by_subject(np.ones((3, 2)), ["a", "a", "b"])
    with pytest.raises(ValueError, match=r"one entry per row of X \(3\), got 2"):
        center_by_subject(np.ones((3, 2)), ["a", "a"])
    with pytest.raises(ValueError, match=r"2-D array.*\(6,\)"):
        center_by_subject(np.ones(6), ["a"] * 6)
    bad = np.ones((3, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"X: row 2, feature 1 is nan: centring needs finite"):
        center_by_subject(bad, ["a", "a", "a"])


def _refined(model, X, subjects, train_vectors, train_labels):
    """The reference of the queries' centring: center_by_prediction with `model`'s answers."""
    classes = model.classes_.tolist()
    index = {c: k for k, c in enumerate(classes)}
    return center_by_prediction(X, subjects, action_means(train_vectors, train_labels, classes),
                                lambda V: np.array([index[c] for c in model.predict(V)]))


def test_prediction_centring_recovers_the_offset_of_a_subject_with_some_actions():
    """Additive data x = a(action) + b + noise; the subject performed 2 of 6 actions."""
    rng = np.random.default_rng(5)
    a = rng.normal(size=(6, 8)) * 3.0
    a -= a.mean(axis=0)  # training action means of centred training vectors
    b = rng.normal(size=8) * 10.0
    y = np.array([1, 1, 4, 4, 4])
    X = a[y] + b + rng.normal(size=(5, 8)) * 0.01
    calls = []

    def nearest(V):
        calls.append(1)
        return np.argmin(((V[:, None, :] - a[None]) ** 2).sum(axis=2), axis=1)

    C = center_by_prediction(X, ["p"] * 5, a, nearest)
    np.testing.assert_allclose(C, a[y], atol=0.05)  # x - b
    assert 2 <= len(calls) <= 3  # answers repeat after one refinement
    M = center_by_subject(X, ["p"] * 5)
    assert np.abs(M - a[y]).max() > 1.0  # the mean alone is off by mean(a[y]) (can fail)
    with pytest.raises(ValueError, match=r"means: expected shape \(N, 8\)"):
        center_by_prediction(X, ["p"] * 5, a[:, :3], nearest)


def test_centred_candidates_are_leave_one_subject_out_with_refined_queries(gait):
    """Reference by hand: each fold's training takes centred by the additive fit with their
    labels (on an unbalanced corpus, where it is not the subjects' means), the held-out
    subject's takes refined by the fold's model; and the final fit of AutoRecognizer."""
    motions, S, L = gait
    drop = [S.index(p) for p in sorted(set(S))[1:3]]  # one take fewer for two subjects
    motions, S, L = ([v for k, v in enumerate(x) if k not in drop] for x in (motions, S, L))
    choice = sel.select(motions, S, L, _grid())
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    for m in ("multilinear", "nearest"):
        ref = mt.leave_one_subject_out(X, S, L, method=m, normalizer=FeatureNormalizer(spec))
        assert choice.scores[("z", m)] == pytest.approx(ref.accuracy, abs=1e-15), m
        hits = 0
        for p in sorted(set(S)):
            tr = [k for k, s in enumerate(S) if s != p]
            te = [k for k, s in enumerate(S) if s == p]
            C = center_by_subject(X[tr], [S[k] for k in tr], [L[k] for k in tr])
            model = mt.MotionRecognizer(method=m, normalizer=FeatureNormalizer(spec)).fit(
                C, [L[k] for k in tr], subjects=[S[k] for k in tr])  # fmt: skip
            Q = _refined(model, X[te], [p] * len(te), C, [L[k] for k in tr])
            hits += sum(a == L[k] for a, k in zip(model.predict(Q).tolist(), te))
        assert choice.scores[("z/centred", m)] == pytest.approx(hits / len(S), abs=1e-15), m
    C = center_by_subject(X, S, L)
    assert not np.allclose(C, center_by_subject(X, S))  # the labels matter here (can fail)
    grid = sel.Grid({"z/centred": (SUMMARY, "subject")}, {"nearest": {"method": "nearest"}})
    tr = [k for k, s in enumerate(S) if s != S[0]]
    te = [k for k, s in enumerate(S) if s == S[0]]
    auto = sel.AutoRecognizer(grid).fit([motions[k] for k in tr], [L[k] for k in tr],
                                        subjects=[S[k] for k in tr])  # fmt: skip
    C = center_by_subject(X[tr], [S[k] for k in tr], [L[k] for k in tr])
    rec = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
        C, [L[k] for k in tr], subjects=[S[k] for k in tr])  # fmt: skip
    want = rec.predict(_refined(rec, X[te], [S[0]] * len(te), C, [L[k] for k in tr]))
    got = auto.predict([motions[k] for k in te], subjects=[S[0]] * len(te))
    assert got.tolist() == want.tolist()
    np.testing.assert_allclose(auto.committee_.means[0], action_means(
        C, [L[k] for k in tr], rec.classes_.tolist()), rtol=1e-12, atol=1e-12)  # fmt: skip


def test_a_persons_offset_changes_nothing_once_centred(gait):
    """The additive model: every take of one person moved by the same vector."""
    motions, S, L = gait
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    shift = X.copy()
    rows = np.array(S) == S[0]
    shift[rows] += np.random.default_rng(0).normal(size=X.shape[1]) * X.std(axis=0) * 3
    np.testing.assert_allclose(center_by_subject(shift, S), center_by_subject(X, S),
                               atol=1e-12 * np.abs(shift).max())  # fmt: skip
    grid = sel.Grid({"z/centred": (SUMMARY, "subject")}, {"nearest": {"method": "nearest"}})
    a = sel._Search(FeatureCache(motions), S, L, grid)
    b = sel._Search(FeatureCache(motions), S, L, grid)
    b.cache.vectors(spec)[:] = shift  # the same takes, person S[0] moved (the cached vectors)
    others = frozenset(S) - {S[0]}
    assert not np.allclose(b.cache.vectors(spec), a.cache.vectors(spec))
    np.testing.assert_array_equal(b.fold("z/centred", "nearest", others, S[0])[0],
                                  a.fold("z/centred", "nearest", others, S[0])[0])  # fmt: skip


def test_the_outer_subjects_takes_never_reach_its_selection(gait):
    """Fold p's choice and scores depend on the other subjects' takes only, centred or not:
    replacing p's motions by another person's leaves fold p as it was, and changes fold q's.
    One take of another subject is dropped, so that the training side's additive fit is not
    the subjects' means (with which a fit over every subject, p included, would go unseen)."""
    motions, S, L = gait
    p = sorted(set(S))[0]
    drop = S.index(sorted(set(S))[2])
    motions, S, L = (x[:drop] + x[drop + 1:] for x in (motions, S, L))
    other = mt.synthesize_gait_corpus(n_people=PEOPLE + 1, seed=11, noise_deg=3.0)
    stranger = [m for who, _, m in other if who == sorted({w for w, _, _ in other})[-1]]
    swapped, k = list(motions), 0
    for i, s in enumerate(S):
        if s == p:
            swapped[i], k = stranger[k % len(stranger)], k + 1
    grid = _grid("vote-all")  # a vote reads every candidate's folds
    a = sel.nested_leave_one_subject_out(motions, S, L, grid)
    b = sel.nested_leave_one_subject_out(swapped, S, L, grid)
    assert a.folds[0].subject == p
    assert b.folds[0].selection.scores == a.folds[0].selection.scores
    assert b.folds[0].selection.margins == a.folds[0].selection.margins
    assert b.folds[1].selection.scores != a.folds[1].selection.scores  # the test can fail


def test_centred_choice_needs_the_queries_subjects(gait):
    motions, S, L = gait
    grid = sel.Grid({"z/centred": (SUMMARY, "subject")}, {"nearest": {"method": "nearest"}})
    train = [k for k, s in enumerate(S) if s != S[0]]
    test = [k for k, s in enumerate(S) if s == S[0]]
    model = sel.AutoRecognizer(grid).fit([motions[k] for k in train], [L[k] for k in train],
                                         subjects=[S[k] for k in train])  # fmt: skip
    assert model.selection_.centred
    queries = [motions[k] for k in test]
    with pytest.raises(ValueError, match="predict needs subjects="):
        model.predict(queries)
    with pytest.raises(ValueError, match="centre each subject's takes"):
        model.selection_.recognizer()
    assert model.score(queries, [L[k] for k in test], subjects=[S[k] for k in test]) == (
        np.mean(model.predict(queries, subjects=[S[k] for k in test]) == np.array(
            [L[k] for k in test])))  # fmt: skip
    plain = sel.AutoRecognizer(sel.Grid({"z": (SUMMARY, True), **grid.features}, grid.methods),
                               centring=False)  # fmt: skip
    plain.fit([motions[k] for k in train], [L[k] for k in train], subjects=[S[k] for k in train])
    assert not plain.selection_.centred and set(plain.selection_.scores) == {("z", "nearest")}
    assert len(plain.predict(queries[:1])) == 1  # one motion at a time: no subjects needed
    pred = model.predict(queries, subjects=[S[k] for k in test])
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    C = center_by_subject(X[train], [S[k] for k in train])
    ref = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
        C, [L[k] for k in train], subjects=[S[k] for k in train])  # fmt: skip
    Q = _refined(ref, X[test], [S[k] for k in test], C, [L[k] for k in train])
    assert pred.tolist() == ref.predict(Q).tolist()
    restored = pickle.loads(pickle.dumps(model))
    assert restored.predict(queries, subjects=[S[k] for k in test]).tolist() == pred.tolist()
    old = pickle.loads(pickle.dumps(model.committee_))
    del old.__dict__["means"]  # as pickled before the attribute existed, with "centred"
    old.__dict__["centred"] = [True]
    with pytest.raises(ValueError, match="earlier version with a member centred"):
        pickle.loads(pickle.dumps(old))
    old.__dict__["centred"] = [False]
    assert pickle.loads(pickle.dumps(old)).centred == [False]


def test_cross_corpus_centres_each_test_subject_on_all_its_takes(gait, monkeypatch):
    """Training subjects are centred on their takes of the shared labels (labels known), every
    test subject on all its takes, a label without counterpart included: no test label read."""
    motions, S, L = gait
    people = sorted(set(S))
    tr = [k for k, s in enumerate(S) if s in people[:3]]
    te = [k for k, s in enumerate(S) if s in people[3:]]

    def takes(rows, labels=None):
        return Takes([motions[k] for k in rows], [S[k] for k in rows],
                     [L[k] for k in rows] if labels is None else labels,
                     [f"take{k}" for k in rows])  # fmt: skip

    import mocaptensor.recognition.selection_rules as rules

    seen = []  # the subjects of every centring at prediction time

    def spy(X, subjects, *rest):
        seen.append(list(subjects))
        return center_by_prediction(X, subjects, *rest)

    monkeypatch.setattr(rules, "center_by_prediction", spy)
    grid = sel.Grid({"z/centred": (SUMMARY, "subject")}, {"nearest": {"method": "nearest"}})
    dropped = sorted(set(L))[0]
    unseen = [lab if lab != dropped else "unseen" for lab in (L[k] for k in te)]
    res = cross_corpus(takes(tr), takes(te, unseen), grid)
    assert res.unmatched_test == ["unseen"] and res.unmatched_train == [dropped]
    assert seen == [[S[k] for k in te]]  # every test take centred, whatever its label
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    fit = [k for k in tr if L[k] != dropped]
    C = center_by_subject(X[fit], [S[k] for k in fit])
    ref = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
        C, [L[k] for k in fit], subjects=[S[k] for k in fit])  # fmt: skip
    every = ref.predict(_refined(ref, X[te], [S[k] for k in te], C, [L[k] for k in fit]))
    assert [p for _, _, p in res.predictions] == [
        every[i] for i, lab in enumerate(unseen) if lab != "unseen"]
    # relabelling a test take changes no other take's answer (the labels are not read)
    other = list(unseen)
    j = next(i for i, lab in enumerate(unseen) if lab != "unseen")
    other[j] = "unseen"
    again = cross_corpus(takes(tr), takes(te, other), grid)
    keep = {f"take{te[i]}" for i, lab in enumerate(other) if lab != "unseen"}
    assert {f: p for f, _, p in again.predictions} == {
        f: p for f, _, p in res.predictions if f in keep}


def test_a_subject_of_one_take_keeps_centring_out_of_its_folds_only(gait):
    motions, S, L = gait
    lone = mt.synthesize_gait_corpus(n_people=PEOPLE + 1, seed=12, noise_deg=3.0)[-1]
    motions, S, L = motions + [lone[2]], S + ["zz-lone"], L + [lone[1]]
    res = sel.nested_leave_one_subject_out(motions, S, L, _grid())
    for fold in res.folds:
        skipped = fold.selection.skipped
        if fold.subject == "zz-lone":  # it cannot be centred: its fold offers no centred setting
            assert not skipped, skipped
            assert all(f != "z/centred" for f, _ in fold.selection.voters)
            assert all(f != "z/centred" for f, _ in fold.selection.scores)
        else:  # a training subject of every inner fold: the centred nearest is skipped, saying
            # why (multilinear is skipped either way: the lone subject lacks two cells)
            assert ("z", "nearest") not in skipped
            assert "'zz-lone' has 1 take" in skipped[("z/centred", "nearest")]
    # where a centred setting would have won the lone subject's fold, the run still completes
    poor = sel.Grid({"z/centred": (SUMMARY, "subject"), "poor": ({"n_frames": 4}, False)},
                    {"nearest": {"method": "nearest"}})  # fmt: skip
    res = sel.nested_leave_one_subject_out(motions, S, L, poor)
    lone_fold = next(f for f in res.folds if f.subject == "zz-lone")
    assert lone_fold.selection.features == "poor"
    with pytest.raises(ValueError, match="subjects: entry 1 .* is not hashable"):
        center_by_subject(np.ones((2, 2)), ["a", ["b"]])
    with pytest.raises(ValueError, match="got the string 'ab'"):
        center_by_subject(np.ones((2, 2)), "ab")


def test_cross_corpus_with_a_test_subject_of_one_take_drops_the_centred_settings(gait):
    motions, S, L = gait
    people = sorted(set(S))
    tr = [k for k, s in enumerate(S) if s in people[:3]]
    te = [k for k, s in enumerate(S) if s == people[3]] + [
        next(k for k, s in enumerate(S) if s == people[4])]  # people[4]: one take
    grid = sel.Grid({"z": (SUMMARY, True), "z/centred": (SUMMARY, "subject")},
                    {"nearest": {"method": "nearest"}})  # fmt: skip
    res = cross_corpus(
        Takes([motions[k] for k in tr], [S[k] for k in tr], [L[k] for k in tr], [""] * len(tr)),
        Takes([motions[k] for k in te], [S[k] for k in te], [L[k] for k in te], [""] * len(te)),
        grid,
    )  # fmt: skip
    assert res.selection.features == "z" and "has 1 take" in res.dropped["z/centred"]


def test_a_vote_of_centred_and_plain_members_is_the_hand_made_vote(gait):
    from mocaptensor.recognition import selection_rules as rules

    motions, S, L = gait
    grid = sel.Grid({"z": (SUMMARY, True), "z/centred": (SUMMARY, "subject")},
                    {"nearest": {"method": "nearest"}}, "vote-all")  # fmt: skip
    train = [k for k, s in enumerate(S) if s != S[-1]]
    test = [k for k, s in enumerate(S) if s == S[-1]]
    model = sel.AutoRecognizer(grid).fit([motions[k] for k in train], [L[k] for k in train],
                                         subjects=[S[k] for k in train])  # fmt: skip
    assert model.committee_.centred == [False, True]
    pred = model.predict([motions[k] for k in test], subjects=[S[k] for k in test])
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    C = center_by_subject(X[train], [S[k] for k in train])
    zs = []
    for fit, centred in ((X[train], False), (C, True)):
        rec = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
            fit, [L[k] for k in train], subjects=[S[k] for k in train])  # fmt: skip
        Q = _refined(rec, X[test], [S[k] for k in test], C, [L[k] for k in train]) if centred \
            else X[test]
        index = {c: k for k, c in enumerate(model.classes_.tolist())}
        zs.append(rules.standardized(rules.aligned(rec.action_scores(Q), rec.classes_.tolist(),
                                                   index)))  # fmt: skip
    assert pred.tolist() == model.classes_[rules.soft_vote(zs)].tolist()


def test_cli_recognize_auto_leaves_the_centred_settings_out(tmp_path, capsys):
    from mocaptensor.cli import main

    train = tmp_path / "train"
    paths = mt.write_corpus(train, n_people=4, seed=0, noise_deg=2.0)
    query = sorted(paths)[0]
    rc = main(["recognize", str(query), "--corpus", str(train), "--pattern",
               "{subject}_{action}.bvh", "--features", "auto", "--method", "nearest"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0, out
    plain = len(sel.GRID.without_centring().features)
    assert f"{plain} candidates)" in out and "/centred" not in out
    assert plain < len(sel.GRID.features)


def test_cli_evaluate_no_centring_leaves_them_out_and_is_refused_where_meaningless(capsys):
    from mocaptensor.cli import main

    plain = len(sel.GRID.without_centring().features)
    for flag, n in (([], len(sel.GRID.features)), (["--no-centring"], plain)):
        rc = main(["evaluate", "demo", "--people", "4", "--features", "auto", "--method",
                   "nearest", "--quiet", *flag])  # fmt: skip
        out = capsys.readouterr().out
        assert rc == 0 and f"; {n} candidates" in out, out
    for fixed in (["--method", "nearest"], ["--method", "auto"],
                  ["--train", "demo", "--test", "demo", "--method", "nearest"]):
        rc = main(["evaluate", *([] if "--train" in fixed else ["demo"]), "--people", "4",
                   *fixed, "--no-centring", "--quiet"])  # fmt: skip
        assert rc == 2, fixed
        assert "--no-centring: only with --features auto" in capsys.readouterr().err
