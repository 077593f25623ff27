"""Subject centring (features.subject_centering) and the grid's ``"subject"`` settings.

References: a NumPy group-by mean for the centring itself; for the selection, the public
leave_one_subject_out on vectors centred by hand; the additive model's invariance (a constant
offset added to every take of one person changes nothing); and, as in test_selection, that the
outer test subject's takes never reach its fold's selection.
Data: random vectors, and the synthetic gait corpus (5 people x 3 emotions, 2 takes a cell).
"""

from __future__ import annotations

import numpy as np
import pytest

import mocaptensor as mt
from mocaptensor.features import FeatureNormalizer, FeatureSpec
from mocaptensor.features.subject_centering import center_by_subject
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


def test_bad_inputs_name_themselves():
    with pytest.raises(ValueError, match=r"subject 'b' has 1 take"):
        center_by_subject(np.ones((3, 2)), ["a", "a", "b"])
    with pytest.raises(ValueError, match=r"one entry per row of X \(3\), got 2"):
        center_by_subject(np.ones((3, 2)), ["a", "a"])
    with pytest.raises(ValueError, match=r"2-D array.*\(6,\)"):
        center_by_subject(np.ones(6), ["a"] * 6)


def test_centred_candidates_are_leave_one_subject_out_of_centred_vectors(gait):
    motions, S, L = gait
    choice = sel.select(motions, S, L, _grid())
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    for m in ("multilinear", "nearest"):
        for name, V in (("z", X), ("z/centred", center_by_subject(X, S))):
            ref = mt.leave_one_subject_out(V, S, L, method=m, normalizer=FeatureNormalizer(spec))
            assert choice.scores[(name, m)] == pytest.approx(ref.accuracy, abs=1e-15), (name, m)
    # centring changed what the candidates see (the test could fail)
    assert not np.allclose(center_by_subject(X, S), X)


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
    norm = FeatureNormalizer(spec)
    a = mt.leave_one_subject_out(center_by_subject(shift, S), S, L, method="nearest",
                                 normalizer=norm)  # fmt: skip
    b = mt.leave_one_subject_out(center_by_subject(X, S), S, L, method="nearest",
                                 normalizer=norm)  # fmt: skip
    assert [p.predicted for p in a.predictions] == [p.predicted for p in b.predictions]
    raw_a = mt.leave_one_subject_out(shift, S, L, method="nearest", normalizer=norm)
    raw_b = mt.leave_one_subject_out(X, S, L, method="nearest", normalizer=norm)
    assert raw_a.accuracy < raw_b.accuracy  # without centring the offset does harm


def test_the_outer_subjects_takes_never_reach_its_selection(gait):
    """Fold p's choice and scores depend on the other subjects' takes only, centred or not:
    replacing p's motions by another person's leaves fold p as it was, and changes fold q's."""
    motions, S, L = gait
    p = sorted(set(S))[0]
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
    pred = model.predict(queries, subjects=[S[k] for k in test])
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    ref = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
        center_by_subject(X[train], [S[k] for k in train]), [L[k] for k in train],
        subjects=[S[k] for k in train])  # fmt: skip
    assert pred.tolist() == ref.predict(center_by_subject(X[test], [S[k] for k in test])).tolist()


def test_cross_corpus_centres_both_sides_on_the_shared_labels(gait, monkeypatch):
    """Training and test subjects are each centred on their takes of the labels the corpora
    share, so both means are over the same actions (a test label without a counterpart is
    neither queried nor part of its subject's mean)."""
    motions, S, L = gait
    people = sorted(set(S))
    tr = [k for k, s in enumerate(S) if s in people[:3]]
    te = [k for k, s in enumerate(S) if s in people[3:]]

    def takes(rows):
        return Takes([motions[k] for k in rows], [S[k] for k in rows], [L[k] for k in rows],
                     [f"take{k}" for k in rows])  # fmt: skip

    grid = sel.Grid({"z/centred": (SUMMARY, "subject")}, {"nearest": {"method": "nearest"}})
    dropped = sorted(set(L))[0]
    test = takes(te)
    test = Takes(test.motions, test.subjects,
                 [lab if lab != dropped else "unseen" for lab in test.labels], test.paths)
    import mocaptensor.recognition.selection_rules as rules

    seen = []  # the subjects of every centring at prediction time

    def spy(X, subjects):
        seen.append(list(subjects))
        return center_by_subject(X, subjects)

    monkeypatch.setattr(rules, "center_by_subject", spy)
    res = cross_corpus(takes(tr), test, grid)
    assert res.unmatched_test == ["unseen"] and res.unmatched_train == [dropped]
    spec = FeatureSpec(**SUMMARY)
    X = np.stack([mt.features(m, spec) for m in motions])
    fit = [k for k in tr if L[k] != dropped]
    query = [k for k in te if L[k] != dropped]
    ref = mt.MotionRecognizer(method="nearest", normalizer=FeatureNormalizer(spec)).fit(
        center_by_subject(X[fit], [S[k] for k in fit]), [L[k] for k in fit],
        subjects=[S[k] for k in fit])  # fmt: skip
    want = ref.predict(center_by_subject(X[query], [S[k] for k in query])).tolist()
    assert [p for _, _, p in res.predictions] == want
    assert seen == [[S[k] for k in query]]  # the queries were centred, on exactly these takes
