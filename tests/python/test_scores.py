"""Tests of mocaptensor.recognition.scores: the paper's core differences E at the tensor level.

Compared with the NumPy reference (mocaptensor.testing.reference) at 1e-8 relative per entry. The
tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import database, entrywise_close, recognizer

import mocaptensor as mct
from mocaptensor.options import CRITERIA, PATHS
from mocaptensor.testing import reference as ref

# (M, N, T): T < M*N in several, a mode of size 1, primes.
DATABASES = [(3, 4, 20), (4, 3, 5), (5, 3, 7), (2, 2, 3), (1, 3, 11), (3, 1, 4), (6, 5, 13)]


@pytest.mark.parametrize("shape", DATABASES)
@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_scores_fast_literal_and_reference_agree(shape, criterion):
    rng = np.random.default_rng(20)
    D = database(rng, shape)
    M, N, T = shape
    queries = np.concatenate([rng.standard_normal((3, T)), D[0, :1]], axis=0)
    expected = ref.recognition_scores(D, queries, criterion=criterion)
    fast = mct.recognition_scores(D, queries, criterion=criterion, path="fast")
    literal = mct.recognition_scores(D, queries, criterion=criterion, path="literal")
    svd = mct.recognition_scores(D, queries, criterion=criterion, path="svd")
    assert fast.shape == literal.shape == svd.shape == (4, M, N)
    entrywise_close(literal, expected)
    entrywise_close(fast, expected)
    entrywise_close(svd, expected)
    # where the candidates' cores are multiplied out changes rounding only
    for products in ("device", "host"):
        rec = recognizer(D, criterion=criterion, products=products)
        entrywise_close(rec.recognize(queries)[0], expected)
    assert literal[3, 0, 0] == pytest.approx(0.0, abs=1e-12 * literal.max())  # query = D[0, 0]
    assert fast[3, 0, 0] == pytest.approx(0.0, abs=1e-12 * fast.max())


def test_scores_single_query_and_rank_deficientdatabase():
    rng = np.random.default_rng(21)
    # rank-deficient: T-mode rank 3 < min(T, M*N)
    D = np.einsum("ijk,tk->ijt", rng.standard_normal((4, 3, 3)), rng.standard_normal((9, 3)))
    q = rng.standard_normal(9)
    E = mct.recognition_scores(D, q)
    assert E.shape == (4, 3)
    entrywise_close(E, ref.recognition_scores(D, q))
    rec = recognizer(D)
    assert rec.ranks == (4, 3, 3) and rec.shape == (4, 3, 9)
    scores, best = rec.recognize(q)
    assert best.dtype == np.int64 and best.shape == (2,)
    assert tuple(best) == divmod(int(np.argmin(scores)), 3)


def test_recognizer_best_is_argmin_with_first_index_on_ties():
    rng = np.random.default_rng(22)
    D = rng.standard_normal((3, 4, 10))
    rec = recognizer(D, "frobenius", "fast", 1e-12, 1e-10)
    assert (rec.criterion, rec.path) == (CRITERIA["frobenius"], PATHS["fast"])
    qs = np.concatenate([D[2], rng.standard_normal((2, 10))])
    scores, best = rec.recognize(qs)
    assert scores.shape == (6, 3, 4) and best.shape == (6, 2)
    flat = scores.reshape(6, -1).argmin(axis=1)
    np.testing.assert_array_equal(best, np.stack(np.divmod(flat, 4), axis=1))
    np.testing.assert_array_equal(best[:4], [[2, j] for j in range(4)])


def test_recognition_errors():
    D = np.random.default_rng(23).standard_normal((3, 4, 17))
    msg = r"queries: expected shape \(Q, 17\) or \(17,\), got \(5, 16\)"
    with pytest.raises(ValueError, match=msg):
        mct.recognition_scores(D, np.ones((5, 16)))
    with pytest.raises(ValueError, match=r"no queries \(Q = 0\)"):
        mct.recognition_scores(D, np.ones((0, 17)))
    with pytest.raises(ValueError, match=r"D: expected shape \(M, N, T\), got \(3, 4\)"):
        mct.recognition_scores(np.ones((3, 4)), np.ones(4))
    with pytest.raises(ValueError, match=r"all zeros"):
        mct.recognition_scores(np.zeros((2, 2, 3)), np.ones(3))
    bad = D.copy()
    bad[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match=r"D\[1, 2, 3\] is not finite"):
        mct.recognition_scores(bad, np.ones(17))
    with pytest.raises(ValueError, match=r"criterion: expected one of 'relative', 'frobenius', got 'l1'"):
        mct.recognition_scores(D, np.ones(17), criterion="l1")
    with pytest.raises(ValueError, match=r"path: expected one of 'fast', 'literal', 'svd', got 'slow'"):
        mct.recognition_scores(D, np.ones(17), path="slow")
    with pytest.raises(ValueError, match=r"products: expected one of 'auto', 'device', 'host', got 'gpu'"):
        recognizer(D, products="gpu")
    with pytest.raises(ValueError, match=r"floor -1 is not in \[0, 1\)"):
        mct.recognition_scores(D, np.ones(17), floor=-1)
    with pytest.raises(ValueError, match=r"rank_tol 1 is not in \[0, 1\)"):
        mct.recognition_scores(D, np.ones(17), rank_tol=1.0)
    with pytest.raises(ValueError, match=r"needs M >= 2 subjects, D is 1 x 4 x 17"):
        mct.leave_one_subject_out_tensor(D[:1])


def test_relative_criterion_conditioning_bounds_disagreement_with_an_independent_code():
    # E sums |Z - Z'| / |Z|: a core entry's rounding (about eps * ||Z||_F in any backward-stable
    # HOSVD) divided by the smallest kept |Z| moves E. Two codes that compute the database core Z
    # independently (ours vs the NumPy reference, or vs the TensorLy peer in
    # benchmarks/bench_recognizer.py: 5.9e-8 at M=30, N=5, T=18000, where max|Z| / min|Z| is
    # 2.6e7) can differ by that much; our three paths share Z and agree better. Here the
    # T-mode spectrum spans 8 decades, so min|Z| is tiny: ||Z||_F / min|Z| = 5.2e10, so the
    # bound 10 eps kappa is 1.1e-4; measured: each path vs the reference 2.0e-9..2.1e-9, fast
    # vs svd 4.2e-10, fast vs literal 2.4e-10.
    rng = np.random.default_rng(31)
    M, N, T = 6, 4, 60
    K = M * N
    G = rng.standard_normal((K, K)) * 10.0 ** (-8.0 * np.arange(K) / K)
    D = (G @ rng.standard_normal((K, T))).reshape(M, N, T)
    q = rng.standard_normal((2, T))
    core, _ = mct.hosvd(D)
    a = np.abs(core)
    kappa = np.linalg.norm(core) / a[a > 1e-12 * a.max()].min()
    eps = np.finfo(float).eps
    e_ref = ref.recognition_scores(D, q)
    e = {p: mct.recognition_scores(D, q, path=p) for p in ("fast", "svd", "literal")}
    bound = 10 * eps * kappa
    for p, v in e.items():
        err = np.max(np.abs(v - e_ref) / e_ref)
        assert err <= bound, f"{p} vs reference {err:.2e} > 10 eps kappa = {bound:.2e}"
    # sharing the database core, the paths agree to much better than the bound
    for p in ("svd", "literal"):
        err = np.max(np.abs(e["fast"] - e[p]) / e[p])
        assert err <= 1e-3 * bound, f"fast vs {p} {err:.2e}"
