"""Tests of the plain NumPy reference recognizer and of the TensorLy peer.

Both modules are loaded from their files so that the tests do not need the
compiled extension of the package.
"""

from __future__ import annotations

import importlib.util
import itertools
import pathlib
import sys

import numpy as np
import pytest
import tensorly as tl
from tensorly.decomposition import tucker

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


ref = _load(
    "_test_mocaptensor_reference", ROOT / "python" / "mocaptensor" / "testing" / "reference.py"
)
peers = _load("_test_mocaptensor_peers", ROOT / "benchmarks" / "peers.py")

AWKWARD_SHAPES = [(1, 5, 3), (3, 1, 2), (2, 3, 5), (7, 2, 3), (5, 3, 1), (2, 3, 1, 5), (4,), (3, 2)]


def _loop_unfold(x, mode, order):
    """Unfolding by explicit loops over all entries."""
    ndim = x.ndim
    if order == "numpy":
        others = [k for k in range(ndim) if k != mode]
    else:
        others = [(mode + s) % ndim for s in range(1, ndim)]
    sizes = [x.shape[k] for k in others]
    out = np.zeros((x.shape[mode], int(np.prod(sizes))))
    for idx in np.ndindex(*x.shape):
        col = 0
        for k in others:  # first listed mode slowest
            col = col * x.shape[k] + idx[k]
        out[idx[mode], col] = x[idx]
    return out


def _random_tucker(rng, shape, ranks):
    core = rng.normal(size=ranks)
    factors = [np.linalg.qr(rng.normal(size=(s, r)))[0] for s, r in zip(shape, ranks)]
    return ref.multi_mode_dot(core, factors)


def _is_largest_entry_positive(u):
    idx = np.argmax(np.abs(u), axis=0)
    return np.all(u[idx, np.arange(u.shape[1])] > 0)


# ---------------------------------------------------------------------------
# unfold / fold
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("order", ["numpy", "cyclic"])
@pytest.mark.parametrize("shape", AWKWARD_SHAPES)
def test_unfold_matches_loops_and_fold_inverts(shape, order):
    rng = np.random.default_rng(0)
    x = rng.normal(size=shape)
    for mode in range(len(shape)):
        mat = ref.unfold(x, mode, order=order)
        np.testing.assert_array_equal(mat, _loop_unfold(x, mode, order))
        assert mat.flags.c_contiguous
        np.testing.assert_array_equal(ref.fold(mat, mode, shape, order=order), x)
        m = rng.normal(size=mat.shape)
        np.testing.assert_array_equal(ref.unfold(ref.fold(m, mode, shape, order), mode, order), m)
        # a negative mode addresses the same mode
        np.testing.assert_array_equal(ref.unfold(x, mode - len(shape), order=order), mat)


@pytest.mark.parametrize("shape", AWKWARD_SHAPES)
def test_numpy_order_is_tensorly_unfold(shape):
    x = np.random.default_rng(1).normal(size=shape)
    for mode in range(len(shape)):
        np.testing.assert_array_equal(ref.unfold(x, mode), tl.unfold(x, mode))
        np.testing.assert_array_equal(
            ref.fold(tl.unfold(x, mode), mode, shape), tl.fold(tl.unfold(x, mode), mode, shape)
        )


def test_cyclic_order_is_papers_figure_1():
    # I1 = I2 = I3 = 4; 0-based C-order indices.
    a = np.arange(64.0).reshape(4, 4, 4) * 1.5 - 7.0
    a1, a2, a3 = (ref.unfold(a, n, order="cyclic") for n in range(3))
    assert a1.shape == a2.shape == a3.shape == (4, 16)
    for i1, i2, i3 in itertools.product(range(4), repeat=3):
        assert a1[i1, i2 * 4 + i3] == a[i1, i2, i3]  # I1 x I2*I3
        assert a2[i2, i3 * 4 + i1] == a[i1, i2, i3]  # I2 x I3*I1
        assert a3[i3, i1 * 4 + i2] == a[i1, i2, i3]  # I3 x I1*I2
    # for order 3 the orders differ only in the middle mode (numpy: column i1*I3 + i3)
    np.testing.assert_array_equal(a1, ref.unfold(a, 0))
    np.testing.assert_array_equal(a3, ref.unfold(a, 2))
    assert not np.array_equal(a2, ref.unfold(a, 1))
    np.testing.assert_array_equal(
        a2.reshape(4, 4, 4).transpose(0, 2, 1).reshape(4, 16), ref.unfold(a, 1)
    )


def test_unfold_fold_errors():
    x = np.zeros((2, 3, 4))
    with pytest.raises(ValueError, match="order"):
        ref.unfold(x, 0, order="fortran")
    with pytest.raises(ValueError, match="mode=3"):
        ref.unfold(x, 3)
    with pytest.raises(ValueError, match="0-d"):
        ref.unfold(np.float64(1.0), 0)
    with pytest.raises(ValueError, match=r"mat has shape \(3, 7\)"):
        ref.fold(np.zeros((3, 7)), 1, (2, 3, 4))
    with pytest.raises(TypeError, match="mode"):
        ref.unfold(x, 1.0)


# ---------------------------------------------------------------------------
# n-mode products
# ---------------------------------------------------------------------------


def test_mode_dot_against_einsum():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(2, 3, 5, 1))
    letters = "abcd"
    for mode in range(4):
        u = rng.normal(size=(4, x.shape[mode]))
        out = letters[:mode] + "z" + letters[mode + 1 :]
        expected = np.einsum(f"z{letters[mode]},{letters}->{out}", u, x)
        np.testing.assert_allclose(ref.mode_dot(x, u, mode), expected, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(
            ref.mode_dot(x, u.T.copy(), mode, transpose=True), expected, rtol=1e-13, atol=1e-13
        )
        np.testing.assert_allclose(
            ref.mode_dot(x, u, mode), tl.tenalg.mode_dot(x, u, mode), rtol=1e-14, atol=1e-14
        )


def test_multi_mode_dot():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3, 4, 5))
    us = [rng.normal(size=(2, 3)), rng.normal(size=(6, 4)), rng.normal(size=(1, 5))]
    expected = np.einsum("ai,bj,ck,ijk->abc", *us, x)
    np.testing.assert_allclose(ref.multi_mode_dot(x, us), expected, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(
        ref.multi_mode_dot(x, [us[2].T, us[0].T], modes=[2, 0], transpose=True),
        np.einsum("ai,ck,ijk->ajc", us[0], us[2], x),
        rtol=1e-13,
        atol=1e-13,
    )


def test_mode_dot_errors():
    x = np.zeros((2, 3, 4))
    with pytest.raises(ValueError, match=r"u has shape \(5, 2\)"):
        ref.mode_dot(x, np.zeros((5, 2)), 1)
    with pytest.raises(ValueError, match=r"u.shape\[0\]"):
        ref.mode_dot(x, np.zeros((5, 3)), 1, transpose=True)
    with pytest.raises(ValueError, match="2-d"):
        ref.mode_dot(x, np.zeros(3), 1)
    with pytest.raises(ValueError, match="distinct"):
        ref.multi_mode_dot(x, [np.eye(2), np.eye(2)], modes=[0, 0])
    with pytest.raises(ValueError, match="one mode per matrix"):
        ref.multi_mode_dot(x, [np.eye(2)], modes=[0, 1])


# ---------------------------------------------------------------------------
# HOSVD
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(4, 5, 6), (3, 7, 2), (2, 3, 2, 5), (1, 4, 3)])
def test_hosvd_invariants(shape):
    x = np.random.default_rng(4).normal(size=shape)
    core, factors, svals = ref.hosvd(x)
    for n, (u, s) in enumerate(zip(factors, svals)):
        rest = x.size // shape[n]
        assert s.shape == (min(shape[n], rest),)
        assert u.shape == (shape[n], min(shape[n], rest))  # generic: full thin rank
        np.testing.assert_allclose(u.T @ u, np.eye(u.shape[1]), atol=1e-13)
        assert _is_largest_entry_positive(u)
        assert np.all(np.diff(s) <= 0)
        # all-orthogonality of the core; slice norms are the singular values
        gram = ref.unfold(core, n) @ ref.unfold(core, n).T
        np.testing.assert_allclose(gram, np.diag(s**2), atol=1e-12 * s[0] ** 2)
        slice_norms = np.linalg.norm(np.moveaxis(core, n, 0).reshape(core.shape[n], -1), axis=1)
        np.testing.assert_allclose(slice_norms, s, rtol=1e-12, atol=1e-13 * s[0])
    np.testing.assert_allclose(ref.multi_mode_dot(core, factors), x, atol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(core), np.linalg.norm(x), rtol=1e-13)


def test_hosvd_matches_tensorly_up_to_signs():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(6, 5, 7))
    rank = [3, 2, 4]
    core, factors, _ = ref.hosvd(x, rank=rank)
    # n_iter_max=0: tensorly's SVD initialisation, i.e. the truncated HOSVD
    tl_core, tl_factors = tucker(x, rank=rank, init="svd", n_iter_max=0)
    signs = []
    for u, v in zip(factors, tl_factors):
        v = np.asarray(v)
        s = np.sign(np.sum(u * v, axis=0))
        np.testing.assert_allclose(u, v * s, atol=1e-12)
        signs.append(s)
    flipped = ref.multi_mode_dot(np.asarray(tl_core), [np.diag(s) for s in signs])
    np.testing.assert_allclose(core, flipped, atol=1e-12)
    # the truncated core is the projection of x on the factor subspaces
    np.testing.assert_allclose(
        core, np.einsum("ia,jb,kc,ijk->abc", *factors, x), rtol=1e-12, atol=1e-12
    )


def test_hosvd_ranks_and_tolerances():
    rng = np.random.default_rng(6)
    x = _random_tucker(rng, (6, 5, 7), (2, 3, 2))
    core, factors, svals = ref.hosvd(x)
    assert core.shape == (2, 3, 2)
    assert [u.shape for u in factors] == [(6, 2), (5, 3), (7, 2)]
    assert [s.shape for s in svals] == [(6,), (5,), (7,)]
    np.testing.assert_allclose(ref.multi_mode_dot(core, factors), x, atol=1e-12)
    assert ref.hosvd(x, tol=1e-8)[0].shape == (2, 3, 2)
    assert ref.hosvd(x, tol=0.0)[0].shape[1] >= 3  # rounding noise is kept
    assert ref.hosvd(x, rank=1)[0].shape == (1, 1, 1)
    assert ref.hosvd(x, rank=[6, 5, 7])[0].shape == (6, 5, 7)
    np.testing.assert_allclose(ref.multi_mode_dot(*ref.hosvd(x, rank=[6, 5, 7])[:2]), x, atol=1e-12)
    # all-zero tensor: one column per mode and a zero core
    zcore, zfactors, _ = ref.hosvd(np.zeros((2, 3, 4)))
    assert zcore.shape == (1, 1, 1) and zcore[0, 0, 0] == 0
    assert all(np.isclose(np.linalg.norm(u), 1.0) for u in zfactors)


def test_hosvd_sign_convention():
    rng = np.random.default_rng(19)
    for x in (rng.normal(size=(3, 4, 5)), -np.abs(rng.normal(size=(2, 6, 3)))):
        _, factors, _ = ref.hosvd(x)
        assert all(_is_largest_entry_positive(u) for u in factors)
    x = np.array([[0.0, 3.0], [-4.0, 0.0]])  # unfolding singular vectors are +-e_k
    _, factors, svals = ref.hosvd(x)
    np.testing.assert_array_equal(factors[0], [[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_array_equal(factors[1], [[1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(svals[0], [4.0, 3.0])
    np.testing.assert_allclose(ref.hosvd(x)[0], [[-4.0, 0.0], [0.0, 3.0]])


def test_sign_fix_first_on_ties():
    # exact magnitude ties essentially never come out of an SVD; check the helper itself
    u = np.array([[-0.5, 0.5, 0.0], [0.5, -0.5, -1.0], [0.5, 0.5, 0.0], [0.5, 0.5, 0.0]])
    np.testing.assert_array_equal(
        ref._sign_fix(u), [[0.5, 0.5, 0.0], [-0.5, -0.5, 1.0], [-0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]]
    )


def test_hosvd_errors():
    x = np.ones((2, 3, 4))
    with pytest.raises(ValueError, match=r"rank\[2\]=5"):
        ref.hosvd(x, rank=[1, 1, 5])
    with pytest.raises(ValueError, match="rank has 2 entries"):
        ref.hosvd(x, rank=[1, 1])
    with pytest.raises(ValueError, match="at most one of rank and tol"):
        ref.hosvd(x, rank=1, tol=1e-3)
    with pytest.raises(ValueError, match="tol"):
        ref.hosvd(x, tol=-1.0)
    with pytest.raises(ValueError, match="finite"):
        ref.hosvd(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="real"):
        ref.hosvd(np.ones((2, 2), dtype=complex))
    with pytest.raises(ValueError, match="empty"):
        ref.hosvd(np.ones((2, 0, 3)))


# ---------------------------------------------------------------------------
# recognition
# ---------------------------------------------------------------------------


def _rank_deficient_database(rng, M=5, N=3, T=12):
    D = rng.normal(size=(M, N, T))
    D[1] = D[0]  # two identical subjects
    D[2, 1, :] = 0.7  # a constant motion
    return D


def _assert_close_to_peer(D, q, criterion):
    E = ref.recognition_scores(D, q, criterion=criterion)
    E_peer = peers.tensorly_recognition_scores(D, q, criterion=criterion)
    assert E.shape == D.shape[:2]
    assert np.all(np.isfinite(E)) and np.all(E >= 0)
    np.testing.assert_allclose(E, E_peer, rtol=1e-10, atol=1e-10 * np.max(np.abs(E_peer)))
    return E


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
@pytest.mark.parametrize("shape", [(4, 3, 20), (5, 4, 7), (3, 2, 1), (2, 2, 6)])
def test_scores_match_tensorly_peer_random(shape, criterion):
    rng = np.random.default_rng(7)
    D = rng.normal(size=shape)
    q = rng.normal(size=shape[2])
    E = _assert_close_to_peer(D, q, criterion)
    assert np.all(E > 0)


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_scores_match_tensorly_peer_rank_deficient(criterion):
    rng = np.random.default_rng(8)
    D = _rank_deficient_database(rng)
    # subject ranks drop to M - 1; the core keeps (exactly or nearly) zero entries
    assert ref.hosvd(D, tol=1e-10)[0].shape[0] == 4
    for q in (rng.normal(size=12), np.full(12, 0.7), D[0, 2]):
        _assert_close_to_peer(D, q, criterion)


def test_scores_match_tensorly_peer_realistic_database():
    D, q = peers.make_database(M=4, N=3, T=60, seed=3)
    assert D.dtype == np.float64 and D.flags.c_contiguous and D.shape == (4, 3, 60)
    assert q.shape == (60,)
    _assert_close_to_peer(D, q, "relative")


def test_no_inf_nan_with_zero_core_entries():
    # rank-1 in every mode except the last: most core entries are (nearly) zero
    rng = np.random.default_rng(9)
    a, b = rng.normal(size=4), rng.normal(size=3)
    D = np.einsum("i,j,t->ijt", a, b, rng.normal(size=5)) + np.einsum(
        "i,j,t->ijt", np.ones(4), np.ones(3), rng.normal(size=5)
    )
    for floor in (1e-12, 0.0):
        E = ref.recognition_scores(D, rng.normal(size=(3, 5)), floor=floor)
        assert E.shape == (3, 4, 3)
        assert np.all(np.isfinite(E))


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_database_motion_as_query_scores_zero(criterion):
    rng = np.random.default_rng(10)
    D = rng.normal(size=(4, 3, 9))
    for i, j in [(0, 0), (2, 1), (3, 2)]:
        i_star, j_star, E = ref.recognize(D, D[i, j], criterion=criterion)
        assert E[i, j] <= 1e-9
        assert (i_star, j_star) == (i, j)
        others = np.delete(E.ravel(), i * 3 + j)
        assert np.all(others > 1e-3)


def test_recognize_ties_pick_smallest_flat_index():
    rng = np.random.default_rng(11)
    D = _rank_deficient_database(rng)
    # D[0] == D[1]: substituting D[1, 2] at (0, 2) or (1, 2) leaves D unchanged
    i_star, j_star, E = ref.recognize(D, D[1, 2])
    assert E[0, 2] == 0.0 and E[1, 2] == 0.0
    assert (i_star, j_star) == (0, 2)
    assert int(np.argmin(E)) == 0 * 3 + 2


def test_batched_queries_equal_single_queries():
    rng = np.random.default_rng(12)
    D = rng.normal(size=(3, 4, 10))
    Q = rng.normal(size=(3, 10))
    E = ref.recognition_scores(D, Q, criterion="frobenius")
    assert E.shape == (3, 3, 4)
    for k in range(3):
        np.testing.assert_array_equal(E[k], ref.recognition_scores(D, Q[k], criterion="frobenius"))


def test_frobenius_criterion_by_hand():
    rng = np.random.default_rng(13)
    D = rng.normal(size=(3, 2, 8))
    q = rng.normal(size=8)
    core, factors, _ = ref.hosvd(D, tol=1e-10)
    E = ref.recognition_scores(D, q, criterion="frobenius")
    for i, j in itertools.product(range(3), range(2)):
        Dp = D.copy()
        Dp[i, j] = q
        _, new, _ = ref.hosvd(Dp, rank=list(core.shape))
        new = [v * np.sign(np.sum(u * v, axis=0)) for u, v in zip(factors, new)]
        zp = ref.multi_mode_dot(Dp, new, transpose=True)
        expected = np.linalg.norm(core - zp) / np.linalg.norm(core)
        np.testing.assert_allclose(E[i, j], expected, rtol=1e-10)
        rel = np.sum(np.abs(core - zp) / np.abs(core))
        np.testing.assert_allclose(
            ref.recognition_scores(D, q, criterion="relative")[i, j], rel, rtol=1e-8
        )


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_scores_invariant_under_scaling_and_permuting_subjects(criterion):
    rng = np.random.default_rng(14)
    D = rng.normal(size=(4, 3, 11))
    q = rng.normal(size=11)
    E = ref.recognition_scores(D, q, criterion=criterion)
    np.testing.assert_allclose(ref.recognition_scores(3.5 * D, 3.5 * q, criterion), E, rtol=1e-8)
    perm = np.array([2, 0, 3, 1])
    np.testing.assert_allclose(ref.recognition_scores(D[perm], q, criterion), E[perm], rtol=1e-8)


def test_thin_time_basis_when_T_exceeds_cells():
    # T > M*N: the T-mode basis has at most M*N columns, and scores stay finite
    rng = np.random.default_rng(15)
    D = rng.normal(size=(2, 2, 30))
    assert ref.hosvd(D)[0].shape == (2, 2, 4)
    E = _assert_close_to_peer(D, rng.normal(size=30), "relative")
    assert np.all(E > 0)


def test_recognition_errors():
    D = np.random.default_rng(16).normal(size=(3, 2, 5))
    with pytest.raises(ValueError, match=r"D must be a 3-d .* shape \(3, 10\)"):
        ref.recognition_scores(D.reshape(3, 10), np.zeros(10))
    with pytest.raises(ValueError, match=r"queries .* T = 5 .* shape \(4,\)"):
        ref.recognition_scores(D, np.zeros(4))
    with pytest.raises(ValueError, match=r"queries .* shape \(2, 2, 5\)"):
        ref.recognition_scores(D, np.zeros((2, 2, 5)))
    with pytest.raises(ValueError, match=r"queries .* shape \(0, 5\)"):
        ref.recognition_scores(D, np.zeros((0, 5)))
    with pytest.raises(ValueError, match="criterion"):
        ref.recognition_scores(D, np.zeros(5), criterion="l1")
    with pytest.raises(ValueError, match="floor"):
        ref.recognition_scores(D, np.zeros(5), floor=-1.0)
    with pytest.raises(ValueError, match="rank_tol"):
        ref.recognition_scores(D, np.zeros(5), rank_tol=1.0)
    with pytest.raises(ValueError, match="all zeros"):
        ref.recognition_scores(np.zeros((3, 2, 5)), np.zeros(5))
    with pytest.raises(ValueError, match="D must contain only finite"):
        ref.recognition_scores(np.full((3, 2, 5), np.inf), np.zeros(5))
    with pytest.raises(ValueError, match="queries must contain only finite"):
        ref.recognition_scores(D, np.full(5, np.nan))
    with pytest.raises(ValueError, match=r"query must be a single motion .* \(2, 5\)"):
        ref.recognize(D, np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"M >= 2 .* \(1, 2, 5\)"):
        ref.leave_one_subject_out(D[:1])
    with pytest.raises(ValueError, match="D must be a 3-d"):
        ref.leave_one_subject_out(D[0])


# ---------------------------------------------------------------------------
# leave-one-subject-out
# ---------------------------------------------------------------------------


def _check_loso_outputs(D, accuracy, confusion, predicted):
    M, N, _ = D.shape
    assert confusion.shape == (N, N) and np.issubdtype(confusion.dtype, np.integer)
    assert predicted.shape == (M, N, 2) and np.issubdtype(predicted.dtype, np.integer)
    np.testing.assert_array_equal(confusion.sum(axis=1), np.full(N, M))
    assert accuracy == np.trace(confusion) / (M * N)
    for p in range(M):
        assert np.all(predicted[p, :, 0] != p)  # the held-out subject is never predicted
    assert np.all((predicted[..., 0] >= 0) & (predicted[..., 0] < M))
    counted = np.zeros((N, N), dtype=int)
    for p, j in itertools.product(range(M), range(N)):
        counted[j, predicted[p, j, 1]] += 1
    np.testing.assert_array_equal(counted, confusion)


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_loso_separable_actions(criterion):
    # distinct harmonics per action; subjects differ by amplitude only, plus noise
    rng = np.random.default_rng(20)
    s = np.arange(40) / 40
    actions = 2.0 * np.sin(2 * np.pi * np.arange(1, 4)[:, None] * s)
    gain = 1.0 + 0.1 * rng.normal(size=(4, 1, 1))
    D = gain * actions + 0.01 * rng.normal(size=(4, 3, 40))
    accuracy, confusion, predicted = ref.leave_one_subject_out(D, criterion=criterion)
    _check_loso_outputs(D, accuracy, confusion, predicted)
    assert accuracy == 1.0
    np.testing.assert_array_equal(confusion, 4 * np.eye(3, dtype=int))
    np.testing.assert_array_equal(predicted[..., 1], np.tile(np.arange(3), (4, 1)))


def test_loso_predicted_subject_is_mapped_back():
    # subject 3 and subject 0 are near-copies; the nearest for 3 must be reported as 0
    # and for 0 as 3 (an index among all M subjects, not among the M - 1 kept)
    rng = np.random.default_rng(17)
    D = rng.normal(size=(4, 2, 10))
    D[3] = D[0] + 1e-3 * rng.normal(size=(2, 10))
    _, _, predicted = ref.leave_one_subject_out(D, criterion="frobenius")
    np.testing.assert_array_equal(predicted[3], [[0, 0], [0, 1]])
    np.testing.assert_array_equal(predicted[0], [[3, 0], [3, 1]])


@pytest.mark.parametrize("criterion", ["relative", "frobenius"])
def test_loso_indistinguishable_actions(criterion):
    # every subject performs all actions identically: the prediction for D[p, j] cannot
    # depend on j, so exactly one of the N queries of each subject is right
    rng = np.random.default_rng(18)
    M, N, T = 4, 3, 15
    D = np.repeat(rng.normal(size=(M, 1, T)), N, axis=1)
    accuracy, confusion, predicted = ref.leave_one_subject_out(D, criterion=criterion)
    _check_loso_outputs(D, accuracy, confusion, predicted)
    assert accuracy == pytest.approx(1.0 / N)
    for p in range(M):
        assert np.all(predicted[p] == predicted[p, 0])
