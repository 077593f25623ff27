"""Multinomial logistic regression in NumPy: the discriminative layer of the invariant recognizer.

The objective is scikit-learn's ``LogisticRegression(C=C)`` (multinomial, L2, intercept not
penalized), so the two agree to the solvers' tolerance (``tests/python/test_invariant.py``):
``min over W, b of sum_i -log softmax(x_i W + b)[y_i] + ||W||_F^2 / (2 C)``, solved by
L-BFGS (:func:`scipy.optimize.minimize`) from zero, which makes the fit deterministic.
It is not a C hot path: one fit per training set on a few hundred takes of a few hundred
features (seconds at most), then one matrix product per batch of queries.

With fewer takes than features (S < T: hdm05's 288 takes of up to 2880 features), the fit runs in
the row span of ``X`` (representer theorem): the penalty is on ``W`` only, and the part of ``W``
orthogonal to every row of ``X`` changes no logit but adds to the penalty, so the optimum lies in
that span. With the thin QR ``X^T = Q R`` (``Q`` T x S orthonormal), ``X Q W' = R^T W'`` and
``||Q W'||_F = ||W'||_F``: the same objective on the S x S features ``R^T``, then ``W = Q W'``.
The optimum is the same; only the solver's path (by rounding) and its stopping test (the
gradient's largest entry, in other coordinates) can differ, to the solver's tolerance
(``tests/python/test_invariant.py``). Each L-BFGS step then costs O(S^2 K) instead of O(S T K).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

__all__ = ["SoftmaxRegression"]


def _softmax_rows(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return np.asarray(e / e.sum(axis=1, keepdims=True))


def _fit_lbfgs(
    X: np.ndarray, onehot: np.ndarray, lam: float, tol: float, max_iter: int
) -> tuple[np.ndarray, np.ndarray]:
    """``argmin over W (T, K), b (K,) of sum_i -log softmax(x_i W + b)[y_i] + lam ||W||_F^2 / 2``.

    L-BFGS from zero on the features ``X`` (S, T) as they are, with the one-hot classes
    ``onehot`` (S, K); returns ``(W, b)``.
    """
    T, K = X.shape[1], onehot.shape[1]

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        W = theta[: T * K].reshape(T, K)
        b = theta[T * K :]
        z = X @ W + b
        zmax = z.max(axis=1, keepdims=True)
        lse = zmax[:, 0] + np.log(np.exp(z - zmax).sum(axis=1))
        loss = float(np.sum(lse - np.sum(z * onehot, axis=1)))
        loss += 0.5 * lam * float(np.sum(W * W))
        g = _softmax_rows(z) - onehot  # (S, K)
        gW = X.T @ g + lam * W
        return loss, np.concatenate([gW.ravel(), g.sum(axis=0)])

    res = minimize(
        objective,
        np.zeros(T * K + K),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": max_iter, "gtol": tol, "maxcor": 30},
    )
    return res.x[: T * K].reshape(T, K).copy(), res.x[T * K :].copy()


class SoftmaxRegression:
    """L2-penalized multinomial logistic regression over class indices ``0..n_classes-1``.

    Parameters
    ----------
    C : float
        Inverse penalty weight (scikit-learn's ``C``) [1.0].
    tol : float
        L-BFGS gradient tolerance [1e-8].
    max_iter : int
        L-BFGS iterations at most [2000].

    Attributes
    ----------
    coef_ : ndarray, shape (n_classes, T)
    intercept_ : ndarray, shape (n_classes,)
    """

    def __init__(self, C: float = 1.0, tol: float = 1e-8, max_iter: int = 2000) -> None:
        if not (isinstance(C, (int, float)) and C > 0):
            raise ValueError(f"C: expected a number > 0, got {C!r}")
        self.C = float(C)
        self.tol = float(tol)
        self.max_iter = int(max_iter)

    def fit(self, X: np.ndarray, y: np.ndarray, n_classes: int) -> SoftmaxRegression:
        """Fit on ``X`` (S, T) with class indices ``y`` (S,) in ``0..n_classes-1``."""
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.int64)
        S, T = X.shape
        K = int(n_classes)
        if y.shape != (S,) or (S and (y.min() < 0 or y.max() >= K)):
            raise ValueError(f"y: expected {S} class indices in [0, {K}), got shape {y.shape}")
        onehot = np.zeros((S, K))
        onehot[np.arange(S), y] = 1.0
        lam = 1.0 / self.C
        if 0 < S < T:  # the row span of X: fit on R^T (S x S), then W = Q W'
            Q, R = np.linalg.qr(X.T)
            W_span, b = _fit_lbfgs(np.ascontiguousarray(R.T), onehot, lam, self.tol, self.max_iter)
            W = Q @ W_span
        else:
            W, b = _fit_lbfgs(X, onehot, lam, self.tol, self.max_iter)
        self.coef_ = np.ascontiguousarray(W.T)
        self.intercept_ = b
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(Q, n_classes) logits ``X W + b``; the largest is the class."""
        return np.asarray(np.asarray(X, dtype=np.float64) @ self.coef_.T + self.intercept_)

    def predict_log_proba(self, X: np.ndarray) -> np.ndarray:
        """(Q, n_classes) log class probabilities."""
        z = self.decision_function(X)
        zmax = z.max(axis=1, keepdims=True)
        return np.asarray(z - zmax - np.log(np.exp(z - zmax).sum(axis=1, keepdims=True)))
