"""Tests of mocaptensor.options: the one table of string options and the C enums they name.

The numbers in options.py must be the C header's (the extension exports them as ``_core.ENUMS``,
taken from lib/mocaptensor.h at build time); choose() and ranks3() are the only parsers of
string options and 3-mode ranks. The tests import the installed package (``pip install .``).
"""

from __future__ import annotations

import numpy as np
import pytest

from mocaptensor import _core, options

# options table -> (C enum, prefix of its values): "nearest-mean" is MCT_METHOD_NEAREST_MEAN
TABLES = [
    ("UNFOLD_ORDERS", "mct_unfold_order", "MCT_UNFOLD_"),
    ("FACTOR_METHODS", "mct_factor_method", "MCT_FACTOR_"),
    ("CRITERIA", "mct_criterion", "MCT_CRITERION_"),
    ("PATHS", "mct_path", "MCT_PATH_"),
    ("PRODUCTS", "mct_products", "MCT_PRODUCTS_"),
    ("METHODS", "mct_method", "MCT_METHOD_"),
]


@pytest.mark.parametrize(("table", "enum", "prefix"), TABLES)
def test_option_numbers_are_the_c_headers(table, enum, prefix):
    names = getattr(options, table)
    c_values = _core.ENUMS[enum]
    expected = {prefix + name.upper().replace("-", "_"): value for name, value in names.items()}
    assert expected == c_values  # every name has its C value, and every C value a name
    assert list(names.values()) == sorted(c_values.values())  # listed in the order of the enum


def test_exported_enums_cover_every_table_and_the_statuses():
    assert set(_core.ENUMS) == {enum for _, enum, _ in TABLES} | {"mct_status"}
    status = _core.ENUMS["mct_status"]
    assert status["MCT_OK"] == 0 and status["MCT_ERR_INVALID_ARG"] == -1
    assert status["MCT_ERR_RANK"] == -9 and status["MCT_ERR_IO"] == -10
    assert set(status.values()) == set(_core.STATUS_NAMES)
    for value in status.values():
        assert _core.STATUS_NAMES[value] == _core.status_string(value)


@pytest.mark.parametrize(("table", "enum", "prefix"), TABLES)
def test_choose_returns_the_value_of_every_name(table, enum, prefix):
    names = getattr(options, table)
    for name, value in names.items():
        assert options.choose(names, name, "opt") == value


@pytest.mark.parametrize(
    ("table", "option", "accepted"),
    [
        (options.UNFOLD_ORDERS, "order", "'numpy', 'cyclic'"),
        (options.FACTOR_METHODS, "method", "'auto', 'gram', 'svd'"),
        (options.CRITERIA, "criterion", "'relative', 'frobenius'"),
        (options.PATHS, "path", "'fast', 'literal', 'svd'"),
        (options.PRODUCTS, "products", "'auto', 'device', 'host'"),
        (
            options.METHODS,
            "method",
            "'paper', 'multilinear', 'multilinear-projection', 'nearest', 'nearest-mean', 'pca'",
        ),
    ],
)
def test_choose_message_names_the_option_and_the_accepted_values(table, option, accepted):
    with pytest.raises(ValueError) as info:
        options.choose(table, "bogus", option)
    assert str(info.value) == f"{option}: expected one of {accepted}, got 'bogus'"


@pytest.mark.parametrize("value", ["Relative", " relative", "", None, 0, b"relative", ["relative"]])
def test_choose_takes_exact_names_only(value):
    # Case and spaces matter; the C numbers and non-strings are not names.
    with pytest.raises(ValueError, match=r"^criterion: expected one of 'relative', 'frobenius'"):
        options.choose(options.CRITERIA, value, "criterion")


def test_choose_message_shows_the_bad_value_as_repr():
    with pytest.raises(ValueError, match=r"got 1$"):
        options.choose(options.PATHS, 1, "path")
    with pytest.raises(ValueError, match=r"got None$"):
        options.choose(options.PATHS, None, "path")


def test_ranks3_maps_none_to_the_numerical_rank():
    assert options.ranks3(None) == (0, 0, 0)
    assert options.ranks3((None, None, None)) == (0, 0, 0)
    assert options.ranks3([1, None, 2]) == (1, 0, 2)
    assert options.ranks3((3, 2, 1)) == (3, 2, 1)
    assert options.ranks3(np.array([2, 3, 4])) == (2, 3, 4)
    got = options.ranks3((np.int64(2), np.int32(1), None))
    assert got == (2, 1, 0) and all(type(r) is int for r in got)
    assert options.ranks3((2**70, 1, 1)) == (2**70, 1, 1)  # the bindings say it does not fit


@pytest.mark.parametrize(
    ("ranks", "message"),
    [
        ((1, 2), r"^ranks: expected None or 3 entries \(r1, r2, r3\), got \(1, 2\)$"),
        ((1, 2, 3, 4), r"^ranks: expected None or 3 entries"),
        ((), r"^ranks: expected None or 3 entries"),
        (3, r"^ranks: expected None or 3 entries \(r1, r2, r3\), got 3$"),
        ("abc", r"^ranks: expected None or 3 entries .* got 'abc'$"),
        (b"abc", r"^ranks: expected None or 3 entries"),
        ((1, 0, 1), r"^ranks\[1\]: expected an int >= 1 or None, got 0$"),
        ((1, 1, -2), r"^ranks\[2\]: expected an int >= 1 or None, got -2$"),
        ((1.0, 1, 1), r"^ranks\[0\]: expected an int >= 1 or None, got 1.0$"),
        ((1, "2", 1), r"^ranks\[1\]: expected an int >= 1 or None, got '2'$"),
    ],
)
def test_ranks3_rejects_with_the_entry_named(ranks, message):
    with pytest.raises(ValueError, match=message):
        options.ranks3(ranks)


def test_ranks3_names_the_argument_it_is_given():
    with pytest.raises(ValueError, match=r"^rank: expected None or 3 entries"):
        options.ranks3((1,), name="rank")
    with pytest.raises(ValueError, match=r"^rank\[0\]: expected an int >= 1"):
        options.ranks3((0, 1, 1), name="rank")


def test_ranks3_output_is_what_multilinear_takes():
    D = np.random.default_rng(30).standard_normal((4, 3, 10))
    ml = _core.Multilinear(D, options.ranks3((2, None, 3)), 1e-10, 1e-6)
    assert ml.ranks == (2, 3, 3)
    assert _core.Multilinear(D, options.ranks3(None), 1e-10, 1e-6).ranks == (4, 3, 10)
