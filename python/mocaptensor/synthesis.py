"""Motion synthesis: the generative side of the person x action x motion model.

The data tensor ``D`` (M people x N actions x T feature values) is decomposed by the N-mode SVD
(:func:`mocaptensor.hosvd`, on the OpenCL device) as ``D = Z x1 U1 x2 U2 x3 U3``. Following
Vasilescu ("Human Motion Signatures: Analysis, Synthesis, Recognition", ICPR 2002):

* person i doing action j is ``Z x1 U1[i] x2 U2[j] x3 U3``
  (:meth:`MultilinearMotionModel.reconstruct`);
* ``B_a = Z x2 U2[a] x3 U3`` (T x r1) spans action a's motions over people, so one motion d of a
  new person in a known action a gives the person's signature ``p = argmin |B_a p - d|^2 +
  lambda |p|^2`` (:meth:`~MultilinearMotionModel.signature`), and that person's action b is
  ``Z x1 p x2 U2[b] x3 U3 = B_b p`` (:meth:`~MultilinearMotionModel.synthesize`).

:func:`motion_from_features` turns a feature vector back into a :class:`~mocaptensor.mocap.motion.Motion`
with a template's skeleton and channels (writable by :func:`mocaptensor.write_bvh`, drawable by
:func:`mocaptensor.render_side_by_side`); :func:`synthesize_motions` does both steps for one
input motion. The model, its signatures and its synthesis run in the C library
(``mct_multilinear``, the same model the multilinear recognizer uses); the inverse of the
features is NumPy.
"""

from __future__ import annotations

import operator
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .features import FeatureSpec, features
from .features.inverse import _check_invertible, motion_from_features
from .mocap.motion import Motion

__all__ = ["MultilinearMotionModel", "motion_from_features", "synthesize_motions"]


# ----------------------------------------------------------------------------------- model
def _label_index(value: Any, labels: list, what: str) -> int:
    """Index of `value` (an int position or one of `labels`) along a mode of size len(labels)."""
    if isinstance(value, str):
        if value not in labels:
            raise ValueError(f"{what}: unknown label {value!r} (known: {labels})")
        return labels.index(value)
    try:
        i = operator.index(value)
    except TypeError:
        raise TypeError(f"{what}: expected an int or a label, got {type(value).__name__}") from None
    if not -len(labels) <= i < len(labels):
        raise ValueError(f"{what}: index {i} out of range for {len(labels)}")
    return i % len(labels)


class MultilinearMotionModel:
    """Multilinear (HOSVD) model of a people x actions x motion tensor, for synthesis.

    The Python face of the C library's multilinear model (``mct_multilinear``, the same model
    that ``MotionRecognizer(method="multilinear")`` recognizes with): the decomposition, the
    signatures and the synthesis all run there, with one definition of ``ridge``.

    Parameters
    ----------
    rank : int or sequence of 3 (int or None), optional
        Ranks ``(r1, r2, r3)`` kept in the people, action and motion modes (an int: the same in
        every mode); None (default) keeps the numerical rank of every mode (singular values above
        ``rank_tol * sigma_1``), so :meth:`reconstruct` is exact.
    ridge : float
        Default regularization of :meth:`signature`, relative to the data: the penalty is
        ``lambda |p|^2`` with ``lambda = ridge * |Z|_F^2 / (N r1)``, the mean eigenvalue of
        ``B_a^T B_a`` over the actions (``mct_multilinear_options.ridge``). 0 (default) is the
        minimum-norm least-squares solution, which synthesis wants: a known person's motion then
        gives back exactly that person's signature. (Recognition defaults to 1e-6, which only
        stabilizes rank-deficient bases.)
    rank_tol : float
        Relative tolerance of the numerical ranks, in [0, 1).

    Attributes
    ----------
    core_ : ndarray, shape (r1, r2, r3)
        Core tensor Z.
    factors_ : list of 3 ndarray
        ``U1`` (M, r1), ``U2`` (N, r2), ``U3`` (T, r3), orthonormal columns.
    bases_ : ndarray, shape (N, T, r1)
        ``bases_[a] = B_a = Z x2 U2[a] x3 U3`` as a T x r1 matrix.
    people_, actions_ : list
        Labels of the first two modes (the ones given to :meth:`fit`, else ``0 .. M-1``,
        ``0 .. N-1``).
    """

    def __init__(
        self,
        rank: Any = None,
        ridge: float = 0.0,
        rank_tol: float = 1e-10,
    ) -> None:
        self.rank = rank
        self.ridge = ridge
        self.rank_tol = rank_tol

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_models", None)  # handles on the OpenCL device; rebuilt lazily
        return state

    def fit(
        self, D: ArrayLike, people: Sequence | None = None, actions: Sequence | None = None
    ) -> MultilinearMotionModel:
        """Decompose the data tensor.

        Parameters
        ----------
        D : array_like, shape (M, N, T)
            ``D[i, j]``: feature vector of person i doing action j (finite, not all zero).
        people, actions : sequence, optional
            Labels of the M people and N actions (then usable wherever an index is).

        Returns
        -------
        self
        """
        D = np.ascontiguousarray(D, dtype=np.float64)
        if D.ndim != 3 or 0 in D.shape:
            raise ValueError(f"D: expected a non-empty (M, N, T) tensor, got shape {D.shape}")
        m, n, _ = D.shape
        people = list(range(m)) if people is None else list(people)
        actions = list(range(n)) if actions is None else list(actions)
        if len(people) != m:
            raise ValueError(f"people: expected {m} labels, got {len(people)}")
        if len(actions) != n:
            raise ValueError(f"actions: expected {n} labels, got {len(actions)}")
        for name in ("core_", "factors_", "bases_", "_models"):
            self.__dict__.pop(name, None)
        self.D_ = D
        model = self._model(self.ridge)  # the C library checks D, the ranks and the ridge
        core = model.core
        u1, u2, u3 = model.factors
        self.core_ = core
        self.factors_ = [u1, u2, u3]
        # B[a, t, p] = sum_{q, r} Z[p, q, r] U2[a, q] U3[t, r]
        self.bases_ = np.ascontiguousarray(np.einsum("pqr,aq,tr->atp", core, u2, u3))
        self.people_ = people
        self.actions_ = actions
        return self

    def _model(self, ridge: float) -> Any:
        """The compiled model with this ridge (one per ridge value asked for, built once)."""
        from ._core import Multilinear  # the compiled extension, only when a model is fitted
        from .options import ranks3

        rank = self.rank
        if rank is not None and not hasattr(rank, "__len__"):
            rank = (rank, rank, rank)
        models = self.__dict__.setdefault("_models", {})
        ridge = float(ridge)
        if ridge not in models:
            models[ridge] = Multilinear(
                self.D_, ranks3(rank, "rank"), float(self.rank_tol), ridge
            )
        return models[ridge]

    def _fitted(self) -> None:
        if not hasattr(self, "bases_"):
            raise ValueError("this MultilinearMotionModel is not fitted yet; call fit(D) first")

    def _vector(self, d: ArrayLike, what: str) -> np.ndarray:
        d = np.asarray(d, dtype=np.float64)
        t = self.bases_.shape[1]
        if d.shape != (t,):
            raise ValueError(f"{what}: expected shape ({t},), got {d.shape}")
        if not np.all(np.isfinite(d)):
            raise ValueError(f"{what}: holds non-finite values")
        return d

    def action_basis(self, action: Hashable) -> np.ndarray:
        """``B_a = Z x2 U2[a] x3 U3`` as a matrix.

        Parameters
        ----------
        action : int or label

        Returns
        -------
        ndarray, shape (T, r1)
        """
        self._fitted()
        return self.bases_[_label_index(action, self.actions_, "action")].copy()

    def reconstruct(self, person: Hashable, action: Hashable) -> np.ndarray:
        """Person i doing action j: ``Z x1 U1[i] x2 U2[j] x3 U3``.

        Parameters
        ----------
        person, action : int or label

        Returns
        -------
        ndarray, shape (T,)
            Equal to ``D[i, j]`` up to rounding when no rank was dropped.
        """
        self._fitted()
        i = _label_index(person, self.people_, "person")
        return self.synthesize(self.factors_[0][i], action)

    def signature(
        self, d: ArrayLike, action: Hashable, ridge: float | None = None
    ) -> np.ndarray:
        """Person signature of a motion of a (new) person in a known action.

        ``p = argmin_p |B_a p - d|^2 + lambda |p|^2``, ``lambda = ridge * |Z|_F^2 / (N r1)``;
        with ``ridge = 0`` the minimum-norm least-squares solution. For a known person i,
        ``d = D[i, a]`` gives ``p = U1[i]`` (full ranks, ``ridge = 0``). Computed by the C
        library (``mct_multilinear_recognize``, ``p_a = S_a U3^T d``).

        Parameters
        ----------
        d : array_like, shape (T,)
            Feature vector of the motion.
        action : int or label
            The action it shows.
        ridge : float, optional
            Overrides the model's ``ridge``.

        Returns
        -------
        ndarray, shape (r1,)
        """
        self._fitted()
        d = self._vector(d, "d")
        a = _label_index(action, self.actions_, "action")
        model = self._model(self.ridge if ridge is None else ridge)
        return model.recognize(d[None, :])[1][0, a].copy()

    def synthesize(self, signature: ArrayLike, action: Hashable | None = None) -> np.ndarray:
        """Motion of the person with a given signature: ``Z x1 p x2 U2[b] x3 U3 = B_b p``.

        Parameters
        ----------
        signature : array_like, shape (r1,)
        action : int or label, optional
            The action to synthesize; None synthesizes all N.

        Returns
        -------
        ndarray, shape (T,), or (N, T) when `action` is None
        """
        self._fitted()
        p = np.asarray(signature, dtype=np.float64)
        r1 = self.bases_.shape[2]
        if p.shape != (r1,):
            raise ValueError(f"signature: expected shape ({r1},), got {p.shape}")
        n = len(self.actions_)
        actions = (
            np.arange(n, dtype=np.int64)
            if action is None
            else np.array([_label_index(action, self.actions_, "action")], dtype=np.int64)
        )
        signatures = np.ascontiguousarray(np.broadcast_to(p, (len(actions), r1)))
        motions = self._model(self.ridge).synthesize(signatures, actions)
        return motions if action is None else motions[0]

    def synthesize_actions(
        self, d: ArrayLike, action: Hashable, ridge: float | None = None
    ) -> np.ndarray:
        """All N actions of the person who performed `d` as `action`.

        ``synthesize(signature(d, action, ridge))``; row `action` is the model's fit of `d`.

        Parameters
        ----------
        d : array_like, shape (T,)
        action : int or label
        ridge : float, optional

        Returns
        -------
        ndarray, shape (N, T)
        """
        return self.synthesize(self.signature(d, action, ridge))


def synthesize_motions(
    model: MultilinearMotionModel,
    motion: Motion,
    action: Hashable,
    spec: FeatureSpec | None = None,
    targets: Sequence | None = None,
    reference: np.ndarray | None = None,
    ridge: float | None = None,
    n_frames: int | None = None,
    frame_rate: float | None = None,
    fill: str = "template",
) -> dict:
    """Synthesize a new person's other actions from one motion, as motions.

    ``features(motion, spec)`` -> :meth:`MultilinearMotionModel.signature` for `action` ->
    :meth:`~MultilinearMotionModel.synthesize` for each target -> :func:`motion_from_features`
    with `motion` as the template (its skeleton, root translation and heading).

    Parameters
    ----------
    model : MultilinearMotionModel
        Fitted on feature vectors made with `spec`.
    motion : Motion
        One motion of the new person.
    action : int or label
        The (known) action it shows.
    spec : FeatureSpec, optional
    targets : sequence of (int or label), optional
        Actions to synthesize; default every action of the model but `action`.
    reference : ndarray, optional
        For ``spec.phase == "xcorr"``: the reference feature matrix (see
        :func:`mocaptensor.features`).
    ridge : float, optional
        Overrides the model's ridge.
    n_frames, frame_rate, fill
        As in :func:`motion_from_features`.

    Returns
    -------
    dict
        ``{target: Motion}`` in target order (keys as given, or the model's action labels).
    """
    spec = FeatureSpec() if spec is None else spec
    _check_invertible(spec)
    model._fitted()
    a = _label_index(action, model.actions_, "action")
    if targets is None:
        targets = [b for k, b in enumerate(model.actions_) if k != a]
    p = model.signature(features(motion, spec, reference), a, ridge)
    out = {}
    for b in targets:
        vec = model.synthesize(p, b)
        out[b] = motion_from_features(vec, motion, spec, n_frames, frame_rate, fill)
    return out
