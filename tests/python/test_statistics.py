"""Tests of mocaptensor.recognition.statistics (pure NumPy: no compiled extension needed)."""

from types import SimpleNamespace

import numpy as np
import pytest

from mocaptensor.recognition.statistics import accuracy_interval, per_class_recall, wilson_interval


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)  # stays inside [0, 1], unlike p +- z sqrt(p(1-p)/n)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(10, 10)[1] == 1.0 and wilson_interval(0, 0) == (0.0, 1.0)


def test_wilson_interval_covers_its_level_by_simulation():
    # Coverage of the 95% interval for p = 0.6, n = 30 (the paper's 10 x 3 protocol), by
    # exact enumeration of the binomial: the probability that the interval holds p.
    from math import comb

    n, p = 30, 0.6
    cover = sum(
        comb(n, k) * p**k * (1 - p) ** (n - k)
        for k in range(n + 1)
        if wilson_interval(k, n)[0] <= p <= wilson_interval(k, n)[1]
    )
    assert 0.93 <= cover <= 0.98


def test_accuracy_interval_counts_the_predictions():
    res = SimpleNamespace(accuracy=0.5, predictions=[None] * 10)
    assert accuracy_interval(res) == wilson_interval(5, 10)


def test_per_class_recall_and_empty_rows():
    confusion = np.array([[3, 1, 0], [0, 0, 0], [2, 2, 4]])
    np.testing.assert_allclose(per_class_recall(confusion), [0.75, 0.0, 0.5])
