"""HOSVD at every scale (issue 14): tensors scaled from 1e-300 to 1e300 against the NumPy reference.

``mocaptensor.hosvd`` scales the tensor by a power of two before forming Gram matrices, so each
route gives at scale ``s`` what it gives at scale 1, times ``s``: the same ranks, the factors to
1e-10, the singular values and the core to 1e-12 relative (max-abs error over max-abs value), the
reference being :func:`mocaptensor.testing.reference.hosvd` (NumPy's SVD) of the unscaled tensor.
A result that doubles cannot hold and a non-finite input raise ``ValueError``. The recognizer, built on the same HOSVD, gives scale-free scores where its own
steps allow (see the last test).
"""

from __future__ import annotations

import os
import pathlib

import numpy as np
import pytest

import mocaptensor as mct
from mocaptensor.testing import reference as ref

_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

SCALES = [1e-300, 1e-250, 1e-200, 1e-100, 1e-8, 1.0, 1e8, 1e100, 1e200, 1e250, 1e300]


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _low_rank(rng):
    """A 7 x 5 x 40 tensor of multilinear rank (2, 3, 2)."""
    g = rng.standard_normal((2, 3, 2))
    a, b, c = rng.standard_normal((7, 2)), rng.standard_normal((5, 3)), rng.standard_normal((40, 2))
    return np.einsum("pqw,ip,jq,tw->ijt", g, a, b, c)


def _tensors():
    rng = np.random.default_rng(21)
    return {
        "random 10x3x180": rng.standard_normal((10, 3, 180)),
        "rank (2,3,2) 7x5x40": _low_rank(rng),
        "database-like 4x3x300": rng.standard_normal((4, 3, 300)),
    }


@pytest.mark.parametrize("method", ["auto", "svd"])
@pytest.mark.parametrize("scale", SCALES)
def test_hosvd_is_scale_free(scale, method):
    for name, x in _tensors().items():
        core, factors, svals = ref.hosvd(x)
        res = mct.hosvd(x * scale, method=method)
        assert res.rank == core.shape, (name, scale, res.rank, core.shape)
        assert _rel(res.core / scale, core) <= 1e-12, (name, scale)
        for n, u in enumerate(res.factors):
            assert _rel(u, factors[n]) <= 1e-10, (name, scale, n)
            k = core.shape[n]
            assert _rel(res.singular_values[n][:k] / scale, svals[n][:k]) <= 1e-12, (name, scale, n)
        assert _rel(res.to_tensor(), x * scale) <= 1e-12, (name, scale)


@pytest.mark.parametrize("scale", SCALES)
def test_gram_route_keeps_the_rank_at_every_scale(scale):
    x = _low_rank(np.random.default_rng(22))
    res = mct.hosvd(x * scale, method="gram")
    assert res.rank == (2, 3, 2)
    assert _rel(res.to_tensor(), x * scale) <= 1e-10


def test_unrepresentable_results_raise_and_non_finite_input_is_refused():
    with pytest.raises(ValueError, match="overflow"):
        mct.hosvd(np.full((4, 4, 4), 1.5e308))
    bad = np.ones((3, 4, 5))
    bad[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match=r"x\[33\] is not finite"):
        mct.hosvd(bad)


# The recognizer works at max|D| near 1 (one exact power of two for D and the queries), so its
# scores are those of the unscaled problem at every scale; a query far beyond the database's
# magnitude is refused instead of overflowing inside a candidate's SVD (which never returned).
@pytest.mark.parametrize("scale", [1e-300, 1e-250, 1e-150, 1e150, 1e250, 1e300])
def test_recognition_scores_are_scale_free(scale):
    rng = np.random.default_rng(23)
    D = rng.standard_normal((4, 3, 120))
    q = D[2, 1] + 0.01 * rng.standard_normal(120)
    e1 = mct.recognition_scores(D, q)
    es = mct.recognition_scores(D * scale, q * scale)
    assert np.argmin(es) == np.argmin(e1)
    np.testing.assert_allclose(es, e1, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("path", ["fast", "svd", "literal"])
def test_every_path_is_scale_free_at_the_extremes(path):
    rng = np.random.default_rng(29)
    D = rng.standard_normal((3, 3, 40))
    q = D[1, 2] + 0.05 * rng.standard_normal(40)
    e1 = mct.recognition_scores(D, q, path=path)
    for scale in (1e-300, 1e300):
        es = mct.recognition_scores(D * scale, q * scale, path=path)
        np.testing.assert_allclose(es, e1, rtol=1e-8, atol=1e-12)


def test_a_query_beyond_the_databases_magnitude_is_refused():
    rng = np.random.default_rng(31)
    D = rng.standard_normal((3, 3, 40))
    with pytest.raises(ValueError, match=r"queries\[0\] has magnitude .* times the database's"):
        mct.recognition_scores(D, 1e300 * rng.standard_normal(40))
    # the one pass over the queries finds the largest; the error still names the query
    Q = np.stack([D[0, 0], D[1, 1], 1e300 * rng.standard_normal(40), 1e300 * D[2, 2]])
    with pytest.raises(ValueError, match=r"queries\[2\] has magnitude"):
        mct.recognition_scores(D, Q)
    E = mct.recognition_scores(D * 1e-300, Q[:2] * 1e-300)
    # atol: the two queries are database fibres, whose own cells score at rounding level
    # (a few 1e-12: 81 core entries' relative differences, each some 1e-14)
    np.testing.assert_allclose(E, mct.recognition_scores(D, Q[:2]), rtol=1e-8, atol=1e-10)
    assert E[0, 0, 0] < 1e-10 and E[1, 1, 1] < 1e-10


def test_a_subnormal_database_is_recognized_as_at_unit_scale():
    # max |D| below 2^-1022: the power of two that brings it near 1 is 2^1022 at most (2^-ilogb
    # would be infinite), and the HOSVD is given a finite magnitude
    rng = np.random.default_rng(32)
    D = rng.standard_normal((3, 3, 40))
    Q = D[1, 2] + 0.1 * rng.standard_normal(40)
    want = mct.recognition_scores(D, Q)
    for scale in (1e-310, 1e-315):
        E = mct.recognition_scores(D * scale, Q * scale)
        assert np.argmin(E) == np.argmin(want) == 5
        np.testing.assert_allclose(E, want, rtol=1e-6)


@pytest.mark.parametrize(
    "method",
    ["paper", "multilinear", "nearest", "nearest-mean", "pca", "discriminant", "invariant"],
)
def test_every_recognizer_predicts_the_same_at_every_scale(method):
    # the estimator works at max|X| near 1 (an exact power of two): before, every method but
    # the paper's answered class 0 for everything at 1e+-300 (invariant even at 1e+-150) or
    # failed inside LAPACK
    from mocaptensor.recognition import MotionRecognizer

    rng = np.random.default_rng(5)
    D = rng.standard_normal((4, 3, 60))
    X, y, subjects = D.reshape(12, 60), np.tile(np.arange(3), 4), np.repeat(np.arange(4), 3)
    Q = D[1] + 0.1 * rng.standard_normal((3, 60))
    want = MotionRecognizer(method=method).fit(X, y, subjects=subjects).predict(Q)
    assert list(want) == [0, 1, 2]
    for scale in (1e-300, 1e-150, 1e150, 1e300):
        m = MotionRecognizer(method=method).fit(X * scale, y, subjects=subjects)
        assert list(m.predict(Q * scale)) == list(want), scale
    with pytest.raises(ValueError, match="times the training motions'"):
        MotionRecognizer(method=method).fit(X, y, subjects=subjects).predict(Q * 1e300)
