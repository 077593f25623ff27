"""The one table of string options: every name a user may pass, and the C enum value it means.

Python owns the spelling of an option (``criterion="relative"``), C owns its ranges and its
meaning: :func:`choose` turns a name into the ``mct_*`` enum value (one message per option when
the name is unknown), the bindings pass that integer through, and the C library checks every
number (a bad one comes back as its ``MCT_ERR_INVALID_ARG`` detail, raised as :class:`ValueError`).
The values mirror ``lib/mocaptensor.h``; ``tests/python/test_options.py`` checks them against
the enums the extension exports.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from typing import Any, TypeVar

_V = TypeVar("_V")

__all__ = [
    "CRITERIA",
    "FACTOR_METHODS",
    "METHODS",
    "NUMPY_METHODS",
    "PATHS",
    "PRODUCTS",
    "UNFOLD_ORDERS",
    "choose",
    "ranks3",
]

#: mct_unfold_order
UNFOLD_ORDERS = {"numpy": 0, "cyclic": 1}
#: mct_factor_method (hosvd's ``method``)
FACTOR_METHODS = {"auto": 0, "gram": 1, "svd": 2}
#: mct_criterion (the paper's recognizer)
CRITERIA = {"relative": 0, "frobenius": 1}
#: mct_path (the paper's recognizer)
PATHS = {"fast": 0, "literal": 1, "svd": 2}
#: mct_products (where the fast and svd paths run a query's products)
PRODUCTS = {"auto": 0, "device": 1, "host": 2}
#: mct_method: every recognition method, in the order of the C enum
METHODS = {
    "paper": 0,
    "multilinear": 1,
    "multilinear-projection": 2,
    "nearest": 3,
    "nearest-mean": 4,
    "pca": 5,
}

#: the recognition methods in NumPy (no C enum; mocaptensor.recognition.invariant, .discriminant):
#: mocaptensor.recognition.METHODS is METHODS followed by these
NUMPY_METHODS = ("invariant", "invariant-mean", "discriminant")


def choose(table: Mapping[str, _V], value: object, name: str) -> _V:
    """The enum value of option `name` spelled `value`; ValueError naming both otherwise."""
    if isinstance(value, str) and value in table:
        return table[value]
    names = ", ".join(repr(k) for k in table)
    raise ValueError(f"{name}: expected one of {names}, got {value!r}")


def ranks3(ranks: Any, name: str = "ranks") -> tuple[int, int, int]:
    """``None`` or 3 entries (each an int >= 1 or None) as C's ``rank[3]`` (0: numerical rank)."""
    if ranks is None:
        return (0, 0, 0)
    if isinstance(ranks, (str, bytes)) or not hasattr(ranks, "__len__") or len(ranks) != 3:
        raise ValueError(f"{name}: expected None or 3 entries (r1, r2, r3), got {ranks!r}")
    out = []
    for k, r in enumerate(ranks):
        if r is None:
            out.append(0)
            continue
        try:
            r = operator.index(r)
        except TypeError:
            raise ValueError(f"{name}[{k}]: expected an int >= 1 or None, got {r!r}") from None
        if r < 1:
            raise ValueError(f"{name}[{k}]: expected an int >= 1 or None, got {r}")
        out.append(r)
    return (out[0], out[1], out[2])
