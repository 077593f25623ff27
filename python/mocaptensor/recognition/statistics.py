"""Statistics of a recognition result: the Wilson interval of an accuracy, per-class recall.

Pure NumPy (no compiled extension needed), so that reports and the command line can use them on
results loaded from anywhere.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .validation import LOSOResult

__all__ = ["accuracy_interval", "per_class_recall", "wilson_interval"]


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (95% for z = 1.96).

    Unlike the normal approximation it stays inside [0, 1] and keeps its coverage near
    0% and 100% accuracy, where recognizers on small corpora often are.

    Parameters
    ----------
    k : int
        Successes (correct recognitions), ``0 <= k <= n``.
    n : int
        Trials (queries); ``n = 0`` gives the uninformative ``(0.0, 1.0)``.
    z : float, optional
        Standard normal quantile of the two-sided level (1.96: 95%).

    Returns
    -------
    (float, float)
        Lower and upper bound.
    """
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def accuracy_interval(result: LOSOResult, z: float = 1.96) -> tuple[float, float]:
    """Wilson interval of a :class:`~mocaptensor.recognition.LOSOResult`'s accuracy.

    The number of queries is ``len(result.predictions)``.
    """
    n = len(result.predictions)
    return wilson_interval(round(result.accuracy * n), n, z)


def per_class_recall(confusion: ArrayLike) -> np.ndarray:
    """Recall of each true class: ``confusion[j, j] / sum_k confusion[j, k]`` (0 for an empty row).

    Parameters
    ----------
    confusion : array_like, shape (N, N)
        Rows: true class, columns: predicted class.

    Returns
    -------
    ndarray, shape (N,)
    """
    confusion = np.asarray(confusion)
    rows = confusion.sum(axis=1)
    return np.divide(np.diag(confusion), rows, out=np.zeros(len(rows)), where=rows > 0)
