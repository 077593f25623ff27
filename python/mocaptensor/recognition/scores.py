"""The paper's recognizer at the tensor level: the core differences E of a database and queries."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._core import Recognizer
from ..device import Context
from ..limits import check_queries
from ..options import CRITERIA, PATHS, choose
from ..tensor import _real

__all__ = ["recognition_scores"]


def recognition_scores(
    D: ArrayLike,
    queries: ArrayLike,
    criterion: str = "relative",
    path: str = "fast",
    floor: float = 1e-12,
    rank_tol: float = 1e-10,
    *,
    context: Context | None = None,
) -> np.ndarray:
    """Core-tensor differences ``E_ij`` of the paper's recognizer.

    Each query is substituted into every cell ``(i, j)`` of the database, the
    core of the modified database is recomputed (factors truncated to the
    database's numerical ranks, column signs aligned with the database's
    factors) and compared with the database's core. The spec is
    :func:`mocaptensor.testing.reference.recognition_scores`.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database: ``M`` people, ``N`` actions, ``T`` samples per motion;
        finite, not all zero.
    queries : array_like, shape (Q, T) or (T,)
        Motions to recognize.
    criterion : {"relative", "frobenius"}, optional
        ``"relative"``: ``sum |Z - Z'| / |Z|`` over the core entries with
        ``|Z| > floor * max|Z|``; ``"frobenius"``: ``||Z - Z'||_F / ||Z||_F``.
    path : {"fast", "svd", "literal"}, optional
        ``"fast"``: exact compression to the span of the database and the
        query, then every candidate's factors by secular-equation SVD updates
        (O((MN)^2) each) and its core by a few small matrix products;
        ``"svd"``: the same compression with three LAPACK SVDs per candidate
        (slower, the fast path's accuracy reference); ``"literal"``: a full
        HOSVD of every substituted tensor (slowest, the paper's algorithm as
        written). All three agree to about 1e-12 on well-conditioned data.
    floor : float, optional
        Relative threshold of the ``"relative"`` criterion (``0 <= floor < 1``).
    rank_tol : float, optional
        Singular values below ``rank_tol * sigma_1`` are dropped from the
        database's ranks (``0 <= rank_tol < 1``).
    context : Context, optional
        Device to use.

    Returns
    -------
    E : ndarray, shape (Q, M, N), or (M, N) for a 1-d ``queries``
        ``E[q, i, j]``: small means query ``q`` looks like person ``i``
        performing action ``j``; 0 when the query equals ``D[i, j]``.

    Raises
    ------
    ValueError
        For an unknown ``criterion`` or ``path``, a bad shape, or a number out of range (the C
        library's detail, e.g. ``"recognizer: floor -1 is not in [0, 1)"``).
    """
    D, queries = _real(D, "D"), _real(queries, "queries")
    if D.ndim == 3 and queries.ndim in (1, 2):  # the sizes before the work (issue 14.3)
        m, n, t = D.shape
        check_queries("recognition_scores", m, n, t, 1 if queries.ndim == 1 else len(queries))
    rec = Recognizer(
        D,
        choose(CRITERIA, criterion, "criterion"),
        choose(PATHS, path, "path"),
        float(floor),
        float(rank_tol),
        context,
    )
    scores, _ = rec.recognize(queries)
    return scores
