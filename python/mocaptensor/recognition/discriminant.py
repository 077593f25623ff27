"""Discriminant analysis over the person x action model (method ``"discriminant"``).

Fisher's discriminant with the two scatters read from the database's modes: the **action
mode** gives the class means ``mu_a = mean_i D[i, a]`` (each person counts once), the between
scatter ``S_b = sum_a (mu_a - m)(mu_a - m)^T``; the **person mode** (and the takes within a
cell) give the within scatter, the variation of a take about its action's mean,

    S_w = 1/S sum_s (x_s - mu_{a_s})(x_s - mu_{a_s})^T,
    shrunk:  (1 - alpha) S_w + alpha tr(S_w)/T I.

The discriminant directions are the generalized eigenvectors ``S_b w = lambda S_w w``
(``W^T S_w W = I``, at most N - 1), and a query goes to the nearest class mean in ``W^T x``.
That is the linear discriminant rule with ``S_w^{-1}``: with one take per cell it is exactly
scikit-learn's ``LinearDiscriminantAnalysis(solver="eigen", shrinkage=alpha)`` (tested), whose
within scatter is the same sum. With several takes per cell the class means here are balanced
over people, so a person with many takes does not pull an action towards themself.

This is discriminant analysis *with* the multilinear model's modes, not Yan et al.'s
discriminant analysis of tensor-shaped samples: our samples are vectors (time-normalized or
summarized), and the tensor's structure is in how the samples are labelled.

Cost: all work happens in the span of the centred training takes (r <= S - 1 dimensions, since
the class means, the take deviations and hence both scatters live there, and the identity part
of the shrinkage acts on the rest without changing a decision): one SVD of the S x T takes and
one r x r generalized eigenproblem per fit. Not a C hot path at these sizes.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from .invariant import _check_takes, class_means

__all__ = ["SHRINKAGE", "DiscriminantModel"]

#: Shrinkage of the within scatter towards a multiple of the identity. 0.3 held on both shared
#: corpora in leave-one-subject-out (0.1 to 0.6 lost at most 3 queries); not per corpus.
SHRINKAGE = 0.3


class DiscriminantModel:
    """The fitted ``"discriminant"`` recognizer.

    Parameters
    ----------
    X : ndarray, shape (S, T)
    classes, subjects : ndarray of int, shape (S,)
    n_classes : int
    shrinkage : float in [0, 1]
        ``alpha`` above; 0 needs a non-singular within scatter in the takes' span.

    Attributes
    ----------
    origin : ndarray, shape (T,)
        ``m``, the mean of the class means.
    basis : ndarray, shape (r, T)
        Orthonormal basis of the centred training takes' span.
    directions : ndarray, shape (r, k)
        ``W`` in that basis (k <= N - 1 discriminant directions, ``W^T S_w W = I``).
    means : ndarray, shape (N, k)
        The class means in discriminant coordinates.
    """

    def __init__(
        self,
        X: np.ndarray,
        classes: np.ndarray,
        subjects: np.ndarray,
        n_classes: int,
        shrinkage: float = SHRINKAGE,
    ) -> None:
        if not (isinstance(shrinkage, (int, float)) and 0.0 <= shrinkage <= 1.0):
            raise ValueError(f"shrinkage: expected a number in [0, 1], got {shrinkage!r}")
        X, classes, subjects = _check_takes(X, classes, subjects, n_classes)
        _, _, mu = class_means(X, classes, subjects, n_classes)
        T = X.shape[1]
        self.origin = mu.mean(axis=0)
        _, s, vt = np.linalg.svd(X - self.origin, full_matrices=False)
        r = int(np.sum(s > max(X.shape) * np.finfo(float).eps * (s[0] if s.size else 0.0)))
        self.basis = np.ascontiguousarray(vt[: max(r, 1)])
        V = self.basis.T  # (T, r)
        dev = (X - mu[classes]) @ V  # take deviations from their class mean, in the span
        cm = (mu - self.origin) @ V  # (N, r)
        sw = dev.T @ dev / X.shape[0]
        trace = float(np.trace(sw))  # = tr(S_w) in the full space: S_w lives in the span
        sw = (1.0 - shrinkage) * sw + shrinkage * trace / T * np.eye(sw.shape[0])
        sb = cm.T @ cm
        k = min(n_classes - 1, sw.shape[0])
        vals, vecs = eigh(sb, sw)  # ascending; vecs^T sw vecs = I
        order = np.argsort(vals)[::-1][: max(k, 1)]
        self.directions = np.ascontiguousarray(vecs[:, order])
        self.means = cm @ self.directions
        self.rank = int(self.directions.shape[1])

    def transform(self, X: np.ndarray) -> np.ndarray:
        """(Q, k) discriminant coordinates ``W^T (x - m)``."""
        X = np.asarray(X, dtype=np.float64)
        return np.asarray(((X - self.origin) @ self.basis.T) @ self.directions)

    def scores(self, q: np.ndarray) -> np.ndarray:
        """(Q, N) squared distances to the class means in discriminant coordinates."""
        z = self.transform(q)
        d = z[:, None, :] - self.means[None, :, :]
        return np.asarray(np.einsum("qnk,qnk->qn", d, d))
