"""Plain references of the people-aware recognizers (recognition/invariant.py, discriminant.py).

Written the long way, for the tests: cells and class means by loops, the people subspace from a
full SVD, the logistic regression by scikit-learn's ``LogisticRegression`` (the objective the
package's NumPy solver minimizes), the discriminant by the full-space shrunk within scatter and
``Sw^{-1}`` (scikit-learn's ``LinearDiscriminantAnalysis(solver="eigen")`` rule). Not imported
by the package.
"""

from __future__ import annotations

import numpy as np

__all__ = ["INVARIANT_METHODS", "people_aware_classify"]

INVARIANT_METHODS = ("invariant", "invariant-mean", "discriminant")


def _means(X, labels, subjects, N):
    cells, cell_class = [], []
    for s in sorted(set(subjects.tolist())):
        for j in range(N):
            sel = (subjects == s) & (labels == j)
            if np.any(sel):
                cells.append(X[sel].mean(axis=0))
                cell_class.append(j)
    cells, cell_class = np.array(cells), np.array(cell_class)
    mu = np.array([cells[cell_class == j].mean(axis=0) for j in range(N)])
    return cells, cell_class, mu


def people_aware_classify(X, labels, subjects, queries, method, N, energy=0.8, shrinkage=0.3):
    """Class index of every query for ``method`` in :data:`INVARIANT_METHODS`."""
    X = np.asarray(X, dtype=np.float64)
    queries = np.asarray(queries, dtype=np.float64)
    labels = np.asarray(labels)
    subjects = np.asarray(subjects)
    cells, cell_class, mu = _means(X, labels, subjects, N)
    if method == "discriminant":
        T = X.shape[1]
        dev = X - mu[labels]
        sw = dev.T @ dev / X.shape[0]
        sw = (1 - shrinkage) * sw + shrinkage * np.trace(sw) / T * np.eye(T)
        coef = np.linalg.solve(sw, mu.T).T  # (N, T)
        score = queries @ coef.T - 0.5 * np.sum(coef * mu, axis=1)
        return np.argmax(score, axis=1)
    dev = cells - mu[cell_class]
    _, s, vt = np.linalg.svd(dev, full_matrices=False)
    e = np.cumsum(s**2) / np.sum(s**2)
    k = int(np.argmax(e >= energy * (1 - 1e-12))) + 1
    P = vt[:k]
    proj = np.eye(X.shape[1]) - P.T @ P
    if method == "invariant-mean":
        d = ((queries @ proj)[:, None, :] - (mu @ proj)[None]) ** 2
        return np.argmin(d.sum(axis=2), axis=1)
    from sklearn.linear_model import LogisticRegression

    lr = LogisticRegression(C=1.0, tol=1e-10, max_iter=10000).fit(X @ proj, labels)
    return lr.classes_[np.argmax(lr.decision_function(queries @ proj), axis=1)]
