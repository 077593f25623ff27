"""Reproducible scores (issue 14.4): bitwise independent of the thread count and of the batch.

A query's scores E must not depend on ``MCT_NUM_THREADS`` (read by the library on every call) nor
on which other queries share its call: the pass over T sums every coordinate in a fixed order,
each candidate is one thread's work, and the loops keep OpenBLAS at one thread whatever the
worker count (lib/recognize_batch.c). Checked on the compressed paths (fast, svd) with host
products, the CPU's default. The tests import the installed package (``pip install .`` first).
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import recognizer


def _case():
    rng = np.random.default_rng(14)
    M, N, T = 10, 3, 1500
    D = rng.standard_normal((M, N, T)) + np.sin(np.linspace(0, 6, T))
    # 30 queries: their product with U3 (30 x 1500 x 30) is past the size where OpenBLAS's
    # dgemm leaves its small-matrix kernel, which one query alone takes
    queries = rng.standard_normal((30, T))
    queries[2] = D[4, 1] + 0.01 * queries[2]  # near a database fibre
    return D, queries


@pytest.mark.parametrize("path", ["fast", "svd"])
def test_scores_bitwise_equal_across_thread_counts(path, monkeypatch):
    D, queries = _case()
    results = []
    for threads in ("1", "2", "3"):
        monkeypatch.setenv("MCT_NUM_THREADS", threads)
        rec = recognizer(D, path=path, products="host")
        results.append(rec.recognize(queries)[0])
    for threads, E in zip(("2", "3"), results[1:]):
        assert np.array_equal(E, results[0]), (
            f"{path} path, {threads} threads vs 1: max diff {np.max(np.abs(E - results[0])):.3g}"
        )


@pytest.mark.parametrize("path", ["fast", "svd"])
def test_query_alone_equals_query_in_batch(path, monkeypatch):
    D, queries = _case()
    monkeypatch.setenv("MCT_NUM_THREADS", "2")
    rec = recognizer(D, path=path, products="host")
    batch = rec.recognize(queries)[0]
    for j in (0, 2, 17, 29):
        alone = rec.recognize(queries[j : j + 1])[0]
        assert np.array_equal(alone[0], batch[j]), (
            f"{path} path, query {j} alone vs in the batch: max diff "
            f"{np.max(np.abs(alone[0] - batch[j])):.3g}"
        )
    # and within a batch, its order: the same query last instead of first
    reordered = rec.recognize(queries[::-1])[0]
    assert np.array_equal(reordered[::-1], batch)
