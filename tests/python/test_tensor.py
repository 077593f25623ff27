"""Tests of the compiled tensor operations and HOSVD (mocaptensor._core through the package API).

Every function is compared with the NumPy reference (mocaptensor.testing.reference) and with TensorLy at
1e-12 relative (max-abs error over max-abs value), on seeded random tensors of awkward shapes.
The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import os
import pathlib
import pickle
import sys
import threading
import time
import tracemalloc

import numpy as np
import pytest
import tensorly as tl
from tensorly.decomposition import tucker

import mocaptensor as mct
from mocaptensor import _core
from mocaptensor.testing import reference as ref

# PoCL reads its cache folder when the first context is created (lazily, in a test).
_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

SHAPES = [
    (1, 5, 3),
    (3, 1, 2),
    (7, 2, 3),
    (5, 3, 1),
    (2, 3, 1, 5),
    (3, 5, 7, 2),
    (4,),
    (3, 2),
    (11, 13),
    (2, 3, 2, 3, 2),
]


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = np.max(np.abs(b)) if b.size else 0.0
    return float(np.max(np.abs(a - b)) / (scale if scale > 0 else 1.0)) if a.size else 0.0


def _close(a, b, tol=1e-12):
    err = _rel(a, b)
    assert err <= tol, f"relative error {err:.3g} > {tol:g}"


def test_installed_package_is_used():
    # The tests must run against `pip install .`, not the source folder (which has no _core).
    assert pathlib.Path(_core.__file__).parent == pathlib.Path(mct.__file__).parent
    assert _core.__version__ == mct.__version__ == "0.1.0"


# ---------------------------------------------------------------------------
# unfold / fold
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
def test_unfold_fold_match_reference_and_tensorly(shape):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(shape)
    for mode in range(-len(shape), len(shape)):
        u = mct.unfold(x, mode)
        np.testing.assert_array_equal(u, tl.unfold(x, mode))
        np.testing.assert_array_equal(u, ref.unfold(x, mode))
        np.testing.assert_array_equal(mct.fold(u, mode, shape), tl.fold(u, mode, shape))
        c = mct.unfold(x, mode, order="cyclic")
        np.testing.assert_array_equal(c, ref.unfold(x, mode, order="cyclic"))
        np.testing.assert_array_equal(mct.fold(c, mode, shape, order="cyclic"), x)


def test_unfold_accepts_other_dtypes_and_layouts():
    x = np.arange(60).reshape(3, 4, 5)  # int64
    np.testing.assert_array_equal(mct.unfold(x, 1), ref.unfold(x.astype(float), 1))
    f = np.asfortranarray(np.random.default_rng(2).standard_normal((3, 4, 5)))
    np.testing.assert_array_equal(mct.unfold(f, 2), ref.unfold(f, 2))
    view = np.random.default_rng(3).standard_normal((6, 8, 5))[::2, 1::3]
    np.testing.assert_array_equal(mct.unfold(view, 0), ref.unfold(view, 0))
    assert mct.unfold(x.tolist(), 0).dtype == np.float64


# ---------------------------------------------------------------------------
# mode products
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
def test_mode_dot_matches_reference_and_tensorly(shape):
    rng = np.random.default_rng(4)
    x = rng.standard_normal(shape)
    for mode in range(len(shape)):
        for rows in (1, 3, 7):
            u = rng.standard_normal((rows, shape[mode]))
            y = mct.mode_dot(x, u, mode)
            _close(y, tl.tenalg.mode_dot(x, u, mode))
            _close(y, ref.mode_dot(x, u, mode))
            _close(mct.mode_dot(x, u.T.copy(), mode, transpose=True), y)
            _close(mct.mode_dot(x, u.T, mode - len(shape), transpose=True), y)  # a view


@pytest.mark.parametrize("shape", [s for s in SHAPES if len(s) >= 2])
def test_multi_mode_dot_matches_reference_and_tensorly(shape):
    rng = np.random.default_rng(5)
    x = rng.standard_normal(shape)
    n = len(shape)
    mats = [rng.standard_normal((k % 3 + 1, shape[k])) for k in range(n)]
    y = mct.multi_mode_dot(x, mats)
    _close(y, tl.tenalg.multi_mode_dot(x, mats))
    _close(y, ref.multi_mode_dot(x, mats))
    modes = list(range(n))[::-1][: n - 1]
    sub = [mats[m] for m in modes]
    _close(mct.multi_mode_dot(x, sub, modes), tl.tenalg.multi_mode_dot(x, sub, modes))
    _close(
        mct.multi_mode_dot(x, [m.T for m in sub], modes, transpose=True),
        ref.multi_mode_dot(x, sub, modes),
    )
    np.testing.assert_array_equal(mct.multi_mode_dot(x, []), x)


# ---------------------------------------------------------------------------
# Gram matrices
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
def test_grams_match_numpy(shape):
    rng = np.random.default_rng(6)
    x = rng.standard_normal(shape)
    for mode in range(len(shape)):
        a = ref.unfold(x, mode)
        g = mct.unfolding_gram(x, mode)
        _close(g, a @ a.T)
        np.testing.assert_array_equal(g, g.T)
        _close(mct.fibre_gram(x, mode), a.T @ a)
        _close(mct.unfolding_gram(x, mode), tl.unfold(x, mode) @ tl.unfold(x, mode).T)


def test_float64_c_contiguous_input_is_not_copied():
    # 80 MB input, 20 x 20 output: a conversion copy would show in the traced peak.
    x = np.random.default_rng(7).standard_normal((20, 500_000))
    expected = x @ x.T
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        g = mct.unfolding_gram(x, 0)
        _, peak_contiguous = tracemalloc.get_traced_memory()
        strided = x[:, ::2]  # 40 MB view, not contiguous: must be converted (and still work)
        tracemalloc.reset_peak()
        gs = mct.unfolding_gram(strided, 0)
        _, peak_strided = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    _close(g, expected)
    _close(gs, strided @ strided.T)
    assert peak_contiguous < 1_000_000, peak_contiguous
    assert peak_strided >= strided.nbytes, peak_strided


# ---------------------------------------------------------------------------
# HOSVD
# ---------------------------------------------------------------------------


def _align_signs(core, factors, ref_factors):
    """Flip our factor columns (and the core) to agree with ref_factors."""
    core = core.copy()
    out = []
    for n, (u, r) in enumerate(zip(factors, ref_factors)):
        s = np.where(np.einsum("ic,ic->c", u, r) < 0, -1.0, 1.0)
        out.append(u * s)
        shape = [1] * core.ndim
        shape[n] = -1
        core = core * s.reshape(shape)
    return core, out


@pytest.mark.parametrize("shape", SHAPES)
def test_hosvd_matches_reference(shape):
    rng = np.random.default_rng(8)
    x = rng.standard_normal(shape)
    core, factors, svals = ref.hosvd(x)
    res = mct.hosvd(x, method="svd")
    c, f = res  # exactly two names
    assert c.shape == core.shape
    _close(c, core)
    for n in range(len(shape)):
        assert f[n].shape == factors[n].shape == (shape[n], core.shape[n])
        _close(f[n], factors[n])
        _close(res.singular_values[n], svals[n])
    _close(res.to_tensor(), x)
    assert res.rank == core.shape
    assert res.core is c and res.factors is f


@pytest.mark.parametrize("shape", [(4, 5, 6), (3, 5, 7, 2), (7, 2, 3)])
def test_hosvd_matches_tensorly_tucker_up_to_signs(shape):
    rng = np.random.default_rng(9)
    x = rng.standard_normal(shape)
    rank = [max(1, min(s, int(np.prod(shape)) // s) - 1) for s in shape]
    tl_core, tl_factors = tucker(x, rank=rank, init="svd", n_iter_max=0)
    core, factors = mct.hosvd(x, rank=rank, method="svd")
    core, factors = _align_signs(core, factors, tl_factors)
    _close(core, tl_core)
    for u, v in zip(factors, tl_factors):
        _close(u, v)


@pytest.mark.parametrize("method", ["auto", "gram", "svd"])
def test_hosvd_invariants(method):
    rng = np.random.default_rng(10)
    x = rng.standard_normal((6, 5, 40))  # mode 0 and 1 wide (Gram in "auto"), mode 2 tall
    core, factors = res = mct.hosvd(x, method=method)
    for n, u in enumerate(factors):
        np.testing.assert_allclose(u.T @ u, np.eye(u.shape[1]), atol=1e-12)
        idx = np.argmax(np.abs(u), axis=0)
        assert np.all(u[idx, np.arange(u.shape[1])] > 0)  # sign convention
        g = ref.unfold(core, n) @ ref.unfold(core, n).T  # all-orthogonal core
        np.testing.assert_allclose(g - np.diag(np.diag(g)), 0, atol=1e-10 * np.abs(g).max())
        _close(np.sqrt(np.diag(g)), res.singular_values[n][: u.shape[1]], 1e-10)
    _close(res.to_tensor(), x, 1e-12)
    _close(core, ref.hosvd(x)[0], 1e-8)


def test_hosvd_ranks_and_tolerances():
    rng = np.random.default_rng(11)
    core0 = rng.standard_normal((2, 3, 2))
    us = [np.linalg.qr(rng.standard_normal((s, r)))[0] for s, r in zip((6, 5, 7), (2, 3, 2))]
    x = ref.multi_mode_dot(core0, us)
    assert mct.hosvd(x, method="svd")[0].shape == (2, 3, 2)
    assert mct.hosvd(x, tol=1e-8, method="svd")[0].shape == (2, 3, 2)
    for method in ("svd", "gram"):  # tol=0 is C's "numerical rank", the same as None
        np.testing.assert_array_equal(
            mct.hosvd(x, tol=0.0, method=method)[0], mct.hosvd(x, method=method)[0]
        )
    assert mct.hosvd(x, tol=1e-6, method="gram")[0].shape == (2, 3, 2)  # Gram resolves ~1e-8
    assert mct.hosvd(x, rank=1)[0].shape == (1, 1, 1)
    assert mct.hosvd(x, rank=[6, 5, 7])[0].shape == (6, 5, 7)
    assert mct.hosvd(x, rank=[1, None, 2], method="svd")[0].shape == (1, 3, 2)
    assert mct.hosvd(x, rank=np.int64(2))[0].shape == (2, 2, 2)
    _close(mct.hosvd(x, rank=[6, 5, 7]).to_tensor(), x)


def test_hosvd_result_pickles_and_repr():
    res = mct.hosvd(np.random.default_rng(12).standard_normal((3, 4, 5)))
    back = pickle.loads(pickle.dumps(res))
    assert isinstance(back, mct.HOSVDResult) and len(back) == 2
    np.testing.assert_array_equal(back.core, res.core)
    np.testing.assert_array_equal(back.singular_values[1], res.singular_values[1])
    assert "rank=(3, 4, 5)" in repr(res)


def test_hosvd_factors_are_the_librarys_buffers_handed_over():
    """No copy of a factor (mct_hosvd_take_factor): each is a writable C-order view of the
    library's own buffer, which lives as long as the array does, whatever happens to the result,
    and tracemalloc sees no factor-sized NumPy allocation."""
    x = np.random.default_rng(13).standard_normal((6, 5, 4000))
    tracemalloc.start()
    core, factors = mct.hosvd(x)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    u = factors[2]
    assert u.shape == (4000, 30) and not u.flags.owndata and u.base is not None
    assert u.flags.writeable and u.flags.c_contiguous
    assert peak < u.nbytes / 2, (peak, u.nbytes)  # NumPy allocated no 960 kB copy
    ref = u.copy()
    del core, factors
    import gc

    gc.collect()
    np.testing.assert_array_equal(u, ref)
    u *= -1.0  # writable, its own memory
    np.testing.assert_array_equal(u, -ref)


# ---------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------


def test_bad_inputs_raise_value_error_naming_argument_and_shape():
    x = np.ones((2, 3, 4))
    with pytest.raises(ValueError, match=r"mode: 3 is out of range"):
        mct.unfold(x, 3)
    with pytest.raises(
        ValueError, match=r"order: expected one of 'numpy', 'cyclic', got 'fortran'"
    ):
        mct.unfold(x, 0, order="fortran")
    with pytest.raises(ValueError, match=r"order: expected one of 'numpy', 'cyclic', got 1"):
        mct.fold(np.ones((2, 12)), 0, (2, 3, 4), order=1)  # the name, never the C value
    with pytest.raises(ValueError, match=r"x: expected a tensor of order 1 to 8, got shape \(\)"):
        mct.unfold(np.float64(1.0), 0)
    with pytest.raises(ValueError, match=r"x: expected no empty mode, got shape \(2, 0\)"):
        mct.unfold(np.ones((2, 0)), 0)
    with pytest.raises(ValueError, match=r"x: expected a tensor of order 1 to 8"):
        mct.unfold(np.ones((1,) * 9), 0)
    with pytest.raises(ValueError, match=r"x: expected real values"):
        mct.unfold(np.ones((2, 2), dtype=complex), 0)
    with pytest.raises(ValueError, match=r"mat: expected shape \(3, 8\).*got \(3, 7\)"):
        mct.fold(np.ones((3, 7)), 1, (2, 3, 4))
    with pytest.raises(ValueError, match=r"shape: expected sizes >= 1, got \(2, 0\)"):
        mct.fold(np.ones((2, 0)), 0, (2, 0))
    with pytest.raises(ValueError, match=r"shape\[1\]: expected an int >= 0, got -3"):
        mct.fold(np.ones((2, 3)), 0, (2, -3))
    with pytest.raises(OverflowError, match=r"shape\[1\]: .* does not fit in a C size_t"):
        mct.fold(np.ones((2, 3)), 0, (2, 2**64))
    with pytest.raises(ValueError, match=r"shape: the product of the sizes .* overflows"):
        mct.fold(np.ones((2, 3)), 0, (2, 2**40, 2**40))
    with pytest.raises(ValueError, match=r"mode: 4 is out of range for a tensor of order 3"):
        mct.fold(np.ones((2, 12)), 4, (2, 3, 4))
    with pytest.raises(ValueError, match=r"mode: -?\d{20,} is out of range"):
        mct.unfold(x, -(2**70))  # too large for a C integer: still the mode's range error
    with pytest.raises(ValueError, match=r"matrix: expected shape \(R, 3\).*got \(2, 4\)"):
        mct.mode_dot(x, np.ones((2, 4)), 1)
    with pytest.raises(ValueError, match=r"matrix: expected shape \(3, R\).*got \(2, 3\)"):
        mct.mode_dot(x, np.ones((2, 3)), 1, transpose=True)
    with pytest.raises(ValueError, match=r"matrices\[1\]: expected shape \(R, 3\).*got \(3,\)"):
        mct.multi_mode_dot(x, [np.ones((1, 2)), np.ones(3)])
    with pytest.raises(ValueError, match=r"mct_multi_mode_dot: mode 0 appears twice"):
        mct.multi_mode_dot(x, [np.ones((1, 2)), np.ones((1, 2))], modes=[0, -3])  # C checks
    with pytest.raises(ValueError, match=r"modes: expected one mode per matrix"):
        mct.multi_mode_dot(x, [np.ones((1, 2))], modes=[0, 1])
    with pytest.raises(ValueError, match=r"rank\[2\]"):
        mct.hosvd(x, rank=[1, 1, 5])  # MCT_ERR_RANK -> ValueError with the C detail
    with pytest.raises(ValueError, match=r"rank: expected 3 entries"):
        mct.hosvd(x, rank=[1, 1])
    with pytest.raises(ValueError, match=r"rank\[0\]: expected an int >= 1"):
        mct.hosvd(x, rank=[0, 1, 1])
    with pytest.raises(ValueError, match=r"rank: expected an int >= 1, got 0"):
        mct.hosvd(x, rank=0)
    with pytest.raises(TypeError, match=r"rank\[1\]: expected an int, got float"):
        mct.hosvd(x, rank=[1, 1.5, 1])
    with pytest.raises(ValueError, match=r"mct_hosvd_compute: tol 1.5 is not in \[0, 1\)"):
        mct.hosvd(x, tol=1.5)  # the C library's range and detail
    with pytest.raises(ValueError, match=r"mct_hosvd_compute: tol -0.1 is not in \[0, 1\)"):
        mct.hosvd(x, tol=-0.1)
    with pytest.raises(ValueError, match=r"mct_hosvd_compute: tol nan is not in \[0, 1\)"):
        mct.hosvd(x, tol=float("nan"))
    with pytest.raises(
        ValueError, match=r"method: expected one of 'auto', 'gram', 'svd', got 'qr'"
    ):
        mct.hosvd(x, method="qr")
    with pytest.raises(TypeError, match=r"mode: expected an int"):
        mct.unfold(x, 1.5)
    with pytest.raises(TypeError, match=r"context: expected a mocaptensor.Context"):
        _core.unfold(x, 0, 0, "not a context")


def test_bindings_take_the_c_enum_values_and_c_checks_them():
    x = np.random.default_rng(16).standard_normal((2, 3, 4))
    numpy_order = mct.options.UNFOLD_ORDERS["numpy"]
    cyclic = mct.options.UNFOLD_ORDERS["cyclic"]
    np.testing.assert_array_equal(_core.unfold(x, 1, numpy_order), ref.unfold(x, 1))
    np.testing.assert_array_equal(_core.unfold(x, 1, cyclic), ref.unfold(x, 1, order="cyclic"))
    with pytest.raises(ValueError, match=r"mct_unfold: unknown unfolding order 7"):
        _core.unfold(x, 0, 7)
    with pytest.raises(ValueError, match=r"mct_fold: unknown unfolding order -1"):
        _core.fold(np.ones((2, 12)), 0, (2, 3, 4), -1)
    with pytest.raises(TypeError, match=r"order: expected an int, got str"):
        _core.unfold(x, 0, "numpy")  # no string parsing in the bindings
    with pytest.raises(OverflowError, match=r"order: .* does not fit in a C int"):
        _core.unfold(x, 0, 2**40)
    with pytest.raises(ValueError, match=r"mct_hosvd_compute: unknown factor method 3"):
        _core.hosvd(x, None, None, 3)
    svd = mct.options.FACTOR_METHODS["svd"]
    core, factors, _ = _core.hosvd(x, [1, 0, 2], None, svd)  # 0: the numerical rank
    assert core.shape == (1, 3, 2)
    assert [f.shape for f in factors] == [(2, 1), (3, 3), (4, 2)]
    with pytest.raises(ValueError, match=r"rank: expected 3 entries for x of shape \(2, 3, 4\)"):
        _core.hosvd(x, [1, 1], None, svd)
    with pytest.raises(ValueError, match=r"rank\[1\]: expected an int >= 0, got -1"):
        _core.hosvd(x, [1, -1, 1], None, svd)
    with pytest.raises(OverflowError, match=r"rank\[2\]: .* does not fit in a C size_t"):
        _core.hosvd(x, [1, 1, 2**64], None, svd)
    with pytest.raises(ValueError, match=r"mct_hosvd_compute: rank\[0\] = 3 but"):
        _core.hosvd(x, [3, 0, 0], None, svd)  # MCT_ERR_RANK: C's upper bound


def test_rank_error_detail_comes_from_the_library():
    with pytest.raises(ValueError) as info:
        mct.hosvd(np.ones((2, 3, 4)), rank=[1, 1, 5])
    assert "5" in str(info.value)


def test_unmet_device_request_raises_error_with_status():
    with pytest.raises(mct.Error) as info:
        mct.Context(device="no-such-device")
    err = info.value
    assert isinstance(err, RuntimeError)
    assert err.status == -4
    assert err.status_name == _core.status_string(-4)
    assert "no-such-device" in err.detail and "no-such-device" in str(err)
    back = pickle.loads(pickle.dumps(err))
    assert (back.status, back.status_name, back.detail) == (err.status, err.status_name, err.detail)


def test_devices_and_explicit_context():
    info = mct.device_info()
    assert set(info) == {
        "platform",
        "device",
        "version",
        "driver",
        "compute_units",
        "global_mem_bytes",
        "is_cpu",
    }
    devices = mct.list_devices()
    assert any(d["device"] == info["device"] for d in devices)
    ctx = mct.Context(device=info["device"])
    assert ctx.info() == info and info["device"] in repr(ctx)
    x = np.random.default_rng(13).standard_normal((3, 4, 5))
    np.testing.assert_array_equal(mct.unfold(x, 2, context=ctx), ref.unfold(x, 2))
    _close(mct.hosvd(x, context=ctx).to_tensor(context=ctx), x)


def test_kernel_dir_that_does_not_exist_fails_cleanly():
    # The kernel folder is read when a program is first built; either step may report it.
    with pytest.raises(mct.Error) as info:
        ctx = mct.Context(kernel_dir="/nonexistent/kernels")
        mct.unfold(np.ones((2, 3)), 0, context=ctx)
    assert info.value.status == -10 and info.value.status_name == _core.status_string(-10)


# ---------------------------------------------------------------------------
# the GIL
# ---------------------------------------------------------------------------


def _progress_of_other_thread_during(fn):
    """How often a second Python thread ran its loop while ``fn()`` ran in this thread.

    The switch interval is made huge, so a thread that holds the GIL is never preempted: while
    ``fn`` holds the GIL the counter cannot move at all, and it can only move when ``fn`` releases
    the GIL (the counting thread releases it itself, sleeping 1 ms per step). No timing is measured.
    """
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1
            time.sleep(0.001)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        t = threading.Thread(target=spin)
        t.start()
        while count[0] == 0:
            time.sleep(0.001)
        before = count[0]
        fn()
        after = count[0]
        stop.set()
        t.join()
    finally:
        sys.setswitchinterval(old)
    return after - before


def test_gil_is_released_during_the_computation():
    rng = np.random.default_rng(14)
    D = rng.standard_normal((6, 5, 400))
    queries = rng.standard_normal((20, 400))
    rec = _core.Recognizer(D, 0, 0, 1e-12, 1e-10)  # relative, fast
    out = {}
    assert _progress_of_other_thread_during(lambda: sum(range(2_000_000))) == 0  # the control
    progress = _progress_of_other_thread_during(lambda: out.setdefault("r", rec.recognize(queries)))
    assert out["r"][0].shape == (20, 6, 5)
    assert progress > 0
    big = rng.standard_normal((40, 200, 200))
    assert _progress_of_other_thread_during(lambda: mct.hosvd(big, method="svd")) > 0


def test_threads_share_the_default_context_safely():
    rng = np.random.default_rng(15)
    xs = [rng.standard_normal((5, 6, 7)) for _ in range(8)]
    out = [None] * len(xs)

    def work(k):
        out[k] = mct.hosvd(xs[k], method="svd").to_tensor()

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(xs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for x, y in zip(xs, out):
        _close(y, x)


def test_readme_python_examples_run():
    import re

    text = (_ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert blocks, "README.md has no ```python example"
    for k, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {k}", "exec"), {"__name__": "__readme__"})  # noqa: S102 - the README example is the code under test
