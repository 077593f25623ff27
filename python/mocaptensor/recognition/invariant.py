"""Person-invariant features from the person x action structure, and the recognizers on them.

The database tensor ``D`` (M people x N actions x T) says which variation is the person: within
one action, the cells of different people differ by who performed it. Its **people subspace** is
spanned by those differences,

    P = leading right singular vectors of  [D[i, a] - mean_i D[i, a]]_{(i, a)}   ((M N) x T),

the fewest whose squared singular values reach ``energy`` of the total (Vasilescu's person mode
seen from the motion mode: span(D_dev) = span of ``Z x1 (U1 - mean U1) x2 U2 x3 U3``). Projecting
it out, ``x -> x - P^T P x``, removes the directions along which the training people differed
while they did the same thing (nuisance attribute projection). A new person's variation is not
confined to the old people's span, but with a few training people its largest part is (their
size, their posture, their tempo), and an action's class mean stays where it was.

Two recognizers use the projected takes (every training take, a cell may have several or none):

``"invariant"``
    multinomial logistic regression (:class:`~mocaptensor.recognition.logistic.SoftmaxRegression`,
    scikit-learn's objective, ``C = 1``) on the projected takes: the discriminative classifier on
    top of the person-invariant features.
``"invariant-mean"``
    the nearest class mean of the projected takes (class means balanced over people).
"""

from __future__ import annotations

import numpy as np

from .logistic import SoftmaxRegression

__all__ = [
    "PEOPLE_ENERGY",
    "InvariantModel",
    "class_means",
    "people_deviations",
    "people_subspace",
]

#: Fraction of the people deviations' energy that :func:`people_subspace` projects out. 0.8 is
#: the middle of the range that held on both shared corpora in leave-one-subject-out (0.6 to 0.9
#: moved either by at most 3 queries, docs/results.md); it is not chosen per corpus.
PEOPLE_ENERGY = 0.8


def _check_takes(
    X: np.ndarray, classes: np.ndarray, subjects: np.ndarray, n_classes: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=np.float64)
    classes = np.asarray(classes, dtype=np.int64)
    subjects = np.asarray(subjects, dtype=np.int64)
    if X.ndim != 2 or classes.shape != (X.shape[0],) or subjects.shape != (X.shape[0],):
        raise ValueError(
            f"takes: expected X (S, T) with S classes and subjects, got X {X.shape}, classes "
            f"{classes.shape}, subjects {subjects.shape}"
        )
    if classes.size and (classes.min() < 0 or classes.max() >= n_classes):
        raise ValueError(f"classes: expected indices in [0, {n_classes}), got {classes.max()}")
    return X, classes, subjects


def class_means(
    X: np.ndarray, classes: np.ndarray, subjects: np.ndarray, n_classes: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell means and class means balanced over people.

    Returns
    -------
    cells : ndarray, shape (C, T)
        The mean take of every (subject, class) cell that has takes.
    cell_class : ndarray of int64, shape (C,)
    means : ndarray, shape (n_classes, T)
        ``mean_i D[i, a]`` over the people who have class ``a`` (each person counts once,
        whatever their number of takes).
    """
    X, classes, subjects = _check_takes(X, classes, subjects, n_classes)
    keys = sorted({(int(s), int(c)) for s, c in zip(subjects, classes)})
    cells = np.stack([X[(subjects == s) & (classes == c)].mean(axis=0) for s, c in keys])
    cell_class = np.array([c for _, c in keys], dtype=np.int64)
    means = np.zeros((n_classes, X.shape[1]))
    for a in range(n_classes):
        rows = cells[cell_class == a]
        if rows.shape[0] == 0:
            raise ValueError(f"classes: class index {a} has no training take")
        means[a] = rows.mean(axis=0)
    return cells, cell_class, means


def people_deviations(
    X: np.ndarray, classes: np.ndarray, subjects: np.ndarray, n_classes: int
) -> np.ndarray:
    """(C, T): every cell mean minus its class mean, ``D[i, a] - mean_i D[i, a]``."""
    cells, cell_class, means = class_means(X, classes, subjects, n_classes)
    return np.asarray(cells - means[cell_class])


def people_subspace(deviations: np.ndarray, energy: float = PEOPLE_ENERGY) -> np.ndarray:
    """(k, T) orthonormal rows: the leading right singular vectors of `deviations`.

    ``k`` is the fewest whose squared singular values reach `energy` of the total; 0 rows
    when the deviations are all zero (one person per class).
    """
    if not (isinstance(energy, (int, float)) and 0.0 <= energy <= 1.0):
        raise ValueError(f"energy: expected a number in [0, 1], got {energy!r}")
    dev = np.asarray(deviations, dtype=np.float64)
    _, s, vt = np.linalg.svd(dev, full_matrices=False)
    total = float(np.sum(s**2))
    if energy == 0.0 or not total > 0.0:
        return np.zeros((0, dev.shape[1]))
    cum = np.cumsum(s**2) / total
    k = min(int(np.searchsorted(cum, energy * (1.0 - 1e-12)) + 1), s.size)
    return np.ascontiguousarray(vt[:k])


class InvariantModel:
    """The fitted ``"invariant"`` / ``"invariant-mean"`` recognizer.

    Parameters
    ----------
    X : ndarray, shape (S, T)
        Training takes (already normalized, if the estimator has a normalizer).
    classes, subjects : ndarray of int, shape (S,)
        Class index and subject index of every take.
    n_classes : int
    classifier : {"logistic", "mean"}
    energy : float
        See :func:`people_subspace`.
    C : float
        Inverse penalty of the logistic regression.
    """

    def __init__(
        self,
        X: np.ndarray,
        classes: np.ndarray,
        subjects: np.ndarray,
        n_classes: int,
        classifier: str = "logistic",
        energy: float = PEOPLE_ENERGY,
        C: float = 1.0,
    ) -> None:
        if classifier not in ("logistic", "mean"):
            raise ValueError(f"classifier: expected 'logistic' or 'mean', got {classifier!r}")
        X, classes, subjects = _check_takes(X, classes, subjects, n_classes)
        cells, cell_class, means = class_means(X, classes, subjects, n_classes)
        self.basis = people_subspace(cells - means[cell_class], energy)
        self.classifier = classifier
        self.means = self.project(means)
        self.rank = int(self.basis.shape[0])
        self.logistic: SoftmaxRegression | None = None
        if classifier == "logistic":
            self.logistic = SoftmaxRegression(C=C).fit(self.project(X), classes, n_classes)

    def project(self, X: np.ndarray) -> np.ndarray:
        """``X - (X P^T) P``: the rows of X without their people-subspace part."""
        X = np.asarray(X, dtype=np.float64)
        return np.asarray(X - (X @ self.basis.T) @ self.basis)

    def scores(self, q: np.ndarray) -> np.ndarray:
        """(Q, N) scores, smallest best: ``-log p(a | q)`` or the squared distance to mean a."""
        z = self.project(q)
        if self.logistic is not None:
            return -self.logistic.predict_log_proba(z)
        d = z[:, None, :] - self.means[None, :, :]
        return np.asarray(np.einsum("qnt,qnt->qn", d, d))
