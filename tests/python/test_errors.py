"""Tests of the error contract of the compiled library (mocaptensor.errors and the bindings).

A bad argument is ValueError (TypeError for a wrong type); when the C library is the one that
checks it, the message is the C detail verbatim. A device or library failure is
:class:`mocaptensor.Error` (status, status_name, detail), one class shared by the package, its
module ``mocaptensor.errors`` and the extension. The tests import the installed package.
"""

from __future__ import annotations

import os
import pathlib
import pickle
import subprocess
import sys

import numpy as np
import pytest

import mocaptensor as mct
import mocaptensor.errors
from mocaptensor import _core
from mocaptensor.options import CRITERIA, METHODS, PATHS

_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

RELATIVE, FAST = CRITERIA["relative"], PATHS["fast"]


def _database(seed=40, shape=(3, 4, 17)):
    return np.random.default_rng(seed).standard_normal(shape)


# ---------------------------------------------------------------------------
# one Error class
# ---------------------------------------------------------------------------


def test_error_is_one_object_everywhere():
    assert mct.Error is mocaptensor.errors.Error is _core.Error
    assert issubclass(mct.Error, RuntimeError) and not issubclass(mct.Error, ValueError)
    assert mct.Error.__module__ == "mocaptensor.errors"


def test_extension_imported_first_takes_the_same_class():
    code = (
        "import mocaptensor._core as c, mocaptensor.errors as e, mocaptensor as m; "
        "assert c.Error is e.Error is m.Error; print('ok')"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "ok"


def test_error_formats_and_pickles():
    err = mct.Error(-7, "OpenCL call failed", "clEnqueueNDRangeKernel(unfold): -5")
    assert (err.status, err.status_name, err.detail) == (-7, "OpenCL call failed", err.detail)
    assert str(err) == "OpenCL call failed (status -7): clEnqueueNDRangeKernel(unfold): -5"
    assert str(mct.Error(-2, "out of memory", "")) == "out of memory (status -2)"
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is mct.Error
    assert (back.status, back.status_name, back.detail) == (err.status, err.status_name, err.detail)
    assert str(back) == str(err)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"device": "no-such-device"}, "no-such-device"), ({"platform": "no-such-pf"}, "no-such-pf")],
)
def test_device_failure_is_error_with_status_and_detail(kwargs, needle):
    with pytest.raises(mct.Error) as info:
        mct.Context(**kwargs)
    err = info.value
    assert type(err) is mct.Error and not isinstance(err, ValueError)
    assert err.status == _core.ENUMS["mct_status"]["MCT_ERR_NO_DEVICE"] == -4
    assert err.status_name == _core.status_string(-4) == _core.STATUS_NAMES[-4]
    assert needle in err.detail
    assert str(err) == f"{err.status_name} (status -4): {err.detail}"
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is mct.Error
    assert (back.status, back.status_name, back.detail) == (err.status, err.status_name, err.detail)


def test_library_failure_after_creation_is_error():
    with pytest.raises(mct.Error) as info:
        ctx = mct.Context(kernel_dir="/nonexistent/kernels")
        mct.unfold(np.ones((2, 3)), 0, context=ctx)
    assert info.value.status == _core.ENUMS["mct_status"]["MCT_ERR_IO"]
    assert info.value.detail


# ---------------------------------------------------------------------------
# numbers only C checks: ValueError with the C detail
# ---------------------------------------------------------------------------


def _c_detail(fn, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as info:
        fn(*args, **kwargs)
    assert not isinstance(info.value, mct.Error)
    return str(info.value)


def test_recognizer_numbers_are_checked_by_c():
    D, q = _database(), np.ones(17)
    assert (
        _c_detail(mct.recognition_scores, D, q, rank_tol=1.5)
        == "recognizer: rank_tol 1.5 is not in [0, 1)"
    )
    assert (
        _c_detail(mct.recognition_scores, D, q, floor=-1) == "recognizer: floor -1 is not in [0, 1)"
    )
    assert (
        _c_detail(mct.recognition_scores, D, q, floor=float("nan"))
        == "recognizer: floor nan is not in [0, 1)"
    )
    assert (
        _c_detail(mct.leave_one_subject_out_tensor, D, floor=-1)
        == "recognizer: floor -1 is not in [0, 1)"
    )
    assert (
        _c_detail(mct.leave_one_subject_out_tensor, D[:1])
        == "mct_leave_one_subject_out: needs M >= 2 subjects, D is 1 x 4 x 17"
    )
    rec = _core.Recognizer(D, RELATIVE, FAST, 1e-12, 1e-10)
    assert _c_detail(rec.recognize, np.ones((0, 17))) == "mct_recognize: no queries (Q = 0)"


def test_recognizer_enum_values_are_checked_by_c():
    D = _database()
    assert _c_detail(_core.Recognizer, D, 7, FAST, 1e-12, 1e-10) == (
        "recognizer: unknown criterion 7"
    )
    assert _c_detail(_core.Recognizer, D, RELATIVE, -1, 1e-12, 1e-10) == (
        "recognizer: unknown path -1"
    )
    assert _c_detail(_core.Recognizer, D, RELATIVE, FAST, 1e-12, 1e-10, None, 3) == (
        "recognizer: unknown products 3"
    )
    assert _c_detail(_core.leave_one_subject_out, D, 2, FAST, 1e-12, 1e-10) == (
        "recognizer: unknown criterion 2"
    )


def test_multilinear_numbers_are_checked_by_c():
    D = _database()
    assert _c_detail(_core.Multilinear, D, (0, 0, 0), 1e-10, -1.0) == (
        "mct_multilinear_create: ridge -1 is not a finite number >= 0"
    )
    assert _c_detail(_core.Multilinear, D, (0, 0, 0), 1e-10, float("inf")) == (
        "mct_multilinear_create: ridge inf is not a finite number >= 0"
    )
    assert _c_detail(_core.Multilinear, D, (0, 0, 0), 1.5, 1e-6) == (
        "mct_multilinear_create: tol 1.5 is not in [0, 1)"
    )
    rank = _c_detail(_core.Multilinear, D, (4, 0, 0), 1e-10, 1e-6)  # MCT_ERR_RANK
    assert rank.startswith("mct_hosvd_compute: rank[0] = 4 but")
    ml = _core.Multilinear(D, (0, 0, 0), 1e-10, 1e-6)
    sig = np.ones((1, ml.ranks[0]))
    assert _c_detail(ml.synthesize, sig, [4]) == (
        "mct_multilinear_synthesize: actions[0] = 4 is not below N = 4"
    )


def test_nearest_numbers_are_checked_by_c():
    X = np.random.default_rng(41).standard_normal((6, 5))
    labels = [0, 1, 0, 1, 0, 1]
    pca = METHODS["pca"]
    assert _c_detail(_core.Nearest, X, labels, pca, 0, 0.0) == (
        "mct_nearest_create: pca_energy 0 is not in (0, 1]"
    )
    assert _c_detail(_core.Nearest, X, labels, METHODS["paper"], 0, 0.99) == (
        "mct_nearest_create: method 0 is not NEAREST, NEAREST_MEAN or PCA"
    )
    rank = _c_detail(_core.Nearest, X, labels, pca, 9, 0.99)  # MCT_ERR_RANK
    assert rank == "mct_nearest_create: pca_rank 9 but x is 6 x 5 (at most 5)"


# ---------------------------------------------------------------------------
# marshalling: Python ints that do not fit C
# ---------------------------------------------------------------------------


def test_ints_that_do_not_fit_c_name_the_argument():
    D = _database()
    X = np.random.default_rng(42).standard_normal((6, 5))
    labels = [0, 1, 0, 1, 0, 1]
    nearest = METHODS["nearest"]
    with pytest.raises(ValueError, match=r"^pca_rank: expected an int >= 0, got -1$"):
        _core.Nearest(X, labels, nearest, -1, 0.99)
    with pytest.raises(OverflowError, match=r"^pca_rank: \d+ does not fit in a C size_t$"):
        _core.Nearest(X, labels, nearest, 2**64, 0.99)
    with pytest.raises(OverflowError, match=r"^method: \d+ does not fit in a C int"):
        _core.Nearest(X, labels, 2**40, 0, 0.99)
    with pytest.raises(OverflowError, match=r"^criterion: \d+ does not fit in a C int"):
        _core.Recognizer(D, 2**31, FAST, 1e-12, 1e-10)
    with pytest.raises(OverflowError, match=r"^ranks\[1\]: \d+ does not fit in a C size_t$"):
        _core.Multilinear(D, (0, 2**64, 0), 1e-10, 1e-6)
    # a ValueError like every bad argument (issue 14), and still Python's OverflowError
    with pytest.raises(ValueError, match=r"^pca_rank: \d+ does not fit in a C size_t$") as info:
        _core.Nearest(X, labels, nearest, 2**64, 0.99)
    assert isinstance(info.value, OverflowError)
    assert type(info.value) is mocaptensor.errors.SizeOverflowError
    with pytest.raises(ValueError, match=r"^ranks\[2\]: expected an int >= 0, got -1$"):
        _core.Multilinear(D, (0, 0, -1), 1e-10, 1e-6)
    with pytest.raises(ValueError, match=r"^ranks: expected 3 entries \(r1, r2, r3\), got 2$"):
        _core.Multilinear(D, (0, 0), 1e-10, 1e-6)
    with pytest.raises(ValueError, match=r"^labels\[1\]: expected an index >= 0, got -1$"):
        _core.Nearest(X, [0, -1, 0, 1, 0, 1], nearest, 0, 0.99)


def test_bindings_parse_no_strings_and_no_none_ranks():
    D = _database()
    with pytest.raises(TypeError, match=r"^criterion: expected an int, got str$"):
        _core.Recognizer(D, "relative", FAST, 1e-12, 1e-10)
    with pytest.raises(TypeError, match=r"^path: expected an int, got str$"):
        _core.leave_one_subject_out(D, RELATIVE, "fast", 1e-12, 1e-10)
    with pytest.raises(TypeError, match=r"^method: expected an int, got str$"):
        _core.Nearest(np.ones((2, 3)), [0, 1], "nearest", 0, 0.99)
    with pytest.raises(TypeError, match=r"^ranks: expected a sequence of ints, got NoneType$"):
        _core.Multilinear(D, None, 1e-10, 1e-6)  # None is options.ranks3's to parse
    with pytest.raises(TypeError, match=r"^ranks\[0\]: expected an int, got NoneType$"):
        _core.Multilinear(D, (None, 0, 0), 1e-10, 1e-6)
    assert not hasattr(_core, "leave_one_subject_out_samples")


def test_value_errors_are_never_runtime_errors():
    # pybind11's cast failures are RuntimeError; every argument problem must be caught first.
    D = _database()
    bad = [
        lambda: _core.Multilinear(D, (2**70, 0, 0), 1e-10, 1e-6),
        lambda: _core.hosvd(D, [2**70, 0, 0], None, 0),
        lambda: _core.fold(np.ones((2, 3)), 0, (2, 2**70), 0),
        lambda: _core.unfold(D, 2**70, 0),
        lambda: _core.Nearest(np.ones((2, 3)), [0, 1], 2**70, 0, 0.99),
    ]
    for fn in bad:
        with pytest.raises(ValueError) as info:
            fn()
        assert not isinstance(info.value, RuntimeError)
