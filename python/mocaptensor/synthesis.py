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

:func:`motion_from_features` turns a feature vector back into a :class:`~mocaptensor.motion.Motion`
with a template's skeleton and channels (writable by :func:`mocaptensor.write_bvh`, drawable by
:func:`mocaptensor.render_side_by_side`); :func:`synthesize_motions` does both steps for one
input motion. The products here are small (a vector against a T x r1 matrix), so they are NumPy;
the decomposition is the C library's.
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Sequence

import numpy as np

from .features import FeatureSpec, feature_channels, features, heading_angles, heading_joint
from .motion import Motion, channel_kind, euler_to_matrix, matrix_to_euler, rotation_about

__all__ = ["MultilinearMotionModel", "motion_from_features", "synthesize_motions"]

_UP = {"x": 0, "y": 1, "z": 2}


# ----------------------------------------------------------------------------------- model
def _label_index(value, labels: list, what: str) -> int:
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


def _check_ridge(ridge, what: str = "ridge") -> float:
    ridge = float(ridge)
    if not (np.isfinite(ridge) and ridge >= 0.0):
        raise ValueError(f"{what} must be a finite number >= 0, got {ridge}")
    return ridge


class MultilinearMotionModel:
    """Multilinear (HOSVD) model of a people x actions x motion tensor, for synthesis.

    Parameters
    ----------
    rank : int or sequence of 3 (int or None), optional
        Ranks ``(r1, r2, r3)`` kept in the people, action and motion modes, passed to
        :func:`mocaptensor.hosvd`; None (default) keeps the numerical rank of every mode, so
        :meth:`reconstruct` is exact.
    ridge : float
        Default regularization of :meth:`signature`, relative to the data: the penalty is
        ``lambda |p|^2`` with ``lambda = ridge * |B_a|_F^2 / r1`` (``ridge`` times the mean squared
        singular value of ``B_a``). 0 (default) is the minimum-norm least-squares solution.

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

    def __init__(self, rank=None, ridge: float = 0.0) -> None:
        self.rank = rank
        self.ridge = ridge

    def fit(self, D, people: Sequence | None = None, actions: Sequence | None = None):
        """Decompose the data tensor.

        Parameters
        ----------
        D : array_like, shape (M, N, T)
            ``D[i, j]``: feature vector of person i doing action j.
        people, actions : sequence, optional
            Labels of the M people and N actions (then usable wherever an index is).

        Returns
        -------
        self
        """
        from ._api import hosvd  # the compiled extension, imported only when a model is fitted

        D = np.ascontiguousarray(D, dtype=np.float64)
        if D.ndim != 3 or 0 in D.shape:
            raise ValueError(f"D: expected a non-empty (M, N, T) tensor, got shape {D.shape}")
        if not np.all(np.isfinite(D)):
            raise ValueError("D: holds non-finite values")
        _check_ridge(self.ridge)
        m, n, _ = D.shape
        people = list(range(m)) if people is None else list(people)
        actions = list(range(n)) if actions is None else list(actions)
        if len(people) != m:
            raise ValueError(f"people: expected {m} labels, got {len(people)}")
        if len(actions) != n:
            raise ValueError(f"actions: expected {n} labels, got {len(actions)}")
        core, factors = hosvd(D, rank=self.rank)
        u1, u2, u3 = factors
        self.core_ = core
        self.factors_ = [u1, u2, u3]
        # B[a, t, p] = sum_{q, r} Z[p, q, r] U2[a, q] U3[t, r]
        self.bases_ = np.ascontiguousarray(np.einsum("pqr,aq,tr->atp", core, u2, u3))
        self.people_ = people
        self.actions_ = actions
        return self

    def _fitted(self) -> None:
        if not hasattr(self, "bases_"):
            raise ValueError("this MultilinearMotionModel is not fitted yet; call fit(D) first")

    def _vector(self, d, what: str) -> np.ndarray:
        d = np.asarray(d, dtype=np.float64)
        t = self.bases_.shape[1]
        if d.shape != (t,):
            raise ValueError(f"{what}: expected shape ({t},), got {d.shape}")
        if not np.all(np.isfinite(d)):
            raise ValueError(f"{what}: holds non-finite values")
        return d

    def action_basis(self, action) -> np.ndarray:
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

    def reconstruct(self, person, action) -> np.ndarray:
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

    def signature(self, d, action, ridge: float | None = None) -> np.ndarray:
        """Person signature of a motion of a (new) person in a known action.

        ``p = argmin_p |B_a p - d|^2 + lambda |p|^2``, ``lambda = ridge * |B_a|_F^2 / r1``; with
        ``ridge = 0`` the minimum-norm least-squares solution. For a known person i,
        ``d = D[i, a]`` gives ``p = U1[i]`` (full ranks, ``ridge = 0``).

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
        b = self.bases_[_label_index(action, self.actions_, "action")]
        ridge = _check_ridge(self.ridge if ridge is None else ridge)
        r1 = b.shape[1]
        if ridge > 0.0:
            # Ridge as an augmented least-squares problem [B; sqrt(lambda) I] p = [d; 0].
            lam = ridge * float(np.sum(b * b)) / r1
            b = np.concatenate([b, np.sqrt(lam) * np.eye(r1)], axis=0)
            d = np.concatenate([d, np.zeros(r1)])
        return np.linalg.lstsq(b, d, rcond=None)[0]

    def synthesize(self, signature, action=None) -> np.ndarray:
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
        if action is None:
            return self.bases_ @ p
        return self.bases_[_label_index(action, self.actions_, "action")] @ p

    def synthesize_actions(self, d, action, ridge: float | None = None) -> np.ndarray:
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


# ----------------------------------------------------------------------- features -> motion
#: FeatureSpec fields that motion_from_features knows how to undo; any other field must keep its
#: default value (features.py may gain options that are not invertible, such as normalizations
#: with corpus statistics).
_INVERTIBLE_FIELDS = {
    "n_frames",
    "include",
    "exclude",
    "positions",
    "heading",
    "heading_joint",
    "up_axis",
    "representation",
    "phase",
    "phase_channel",
}
_INVERTIBLE_REPRESENTATIONS = ("euler", "sincos", "rotvec")


def _same(a, b) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # arrays and the like
        return bool(np.array_equal(a, b))


def _check_invertible(spec: FeatureSpec) -> None:
    for f in dataclasses.fields(spec):
        if f.name in _INVERTIBLE_FIELDS:
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        value = getattr(spec, f.name)
        if default is dataclasses.MISSING or not _same(value, default):
            raise ValueError(
                f"FeatureSpec.{f.name}={value!r} is not invertible: motion_from_features can "
                f"only undo {sorted(_INVERTIBLE_FIELDS)} (leave {f.name} at its default)"
            )
    if spec.representation not in _INVERTIBLE_REPRESENTATIONS:
        raise ValueError(
            f"FeatureSpec.representation={spec.representation!r} is not invertible by "
            f"motion_from_features (supported: {', '.join(_INVERTIBLE_REPRESENTATIONS)})"
        )


def _resample_rows(values: np.ndarray, n: int) -> np.ndarray:
    """Linear interpolation of (F, D) rows on normalized time (first row at 0, last at 1)."""
    f = values.shape[0]
    if f == n:
        return values.copy()
    if f == 1:
        return np.repeat(values, n, axis=0)
    pos = np.linspace(0.0, f - 1.0, n)
    i0 = np.minimum(np.floor(pos).astype(np.intp), f - 2)
    w = (pos - i0)[:, None]
    return values[i0] * (1.0 - w) + values[i0 + 1] * w


def _rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors (axis * angle), shape (F, 3) -> (F, 3, 3)."""
    angle = np.linalg.norm(v, axis=1)
    w = np.cos(0.5 * angle)
    # sin(angle / 2) / angle without the 0 / 0: np.sinc(x) = sin(pi x) / (pi x).
    x, y, z = (v * (0.5 * np.sinc(0.5 * angle / np.pi))[:, None]).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def _rotation_columns(motion: Motion, joint: int) -> list[int]:
    sk = motion.skeleton
    start = sk.channel_slice(joint).start
    return [
        start + k
        for k, c in enumerate(sk.joints[joint].channels)
        if channel_kind(c)[0] == "rotation"
    ]


def _fill_frames(template: Motion, n: int, fill: str) -> np.ndarray:
    """Values of every channel before the features are written: the template's, resampled to n
    frames (rotations unwrapped first), or the rest pose."""
    sk = template.skeleton
    kinds = [channel_kind(c.rsplit(".", 1)[1]) for c in template.channels]
    rot = np.array([k == "rotation" for k, _ in kinds])
    if fill == "template":
        values = template.frames.copy()
        full_turn = 360.0 if sk.angle_unit == "deg" else 2.0 * np.pi
        values[:, rot] = np.unwrap(values[:, rot], axis=0, period=full_turn)
        return _resample_rows(values, n)
    rest = np.zeros(len(template.channels))
    if sk.position_channels == "replace":
        c = 0
        for joint in sk.joints:
            for name in joint.channels:
                kind, axis = channel_kind(name)
                if kind == "position":
                    rest[c] = joint.offset[axis]
                c += 1
    return np.repeat(rest[None, :], n, axis=0)


def _parse_columns(template: Motion, names: list[str], representation: str):
    """Where each feature column goes: lists of (d, channel), (d_sin, d_cos, channel) and
    {joint: [d_x, d_y, d_z]}."""
    sk = template.skeleton
    index = {c: k for k, c in enumerate(template.channels)}
    direct, sincos, rotvec = [], {}, {}
    for d, name in enumerate(names):
        if representation == "rotvec" and name[-9:-1] == ".rotvec_" and name[-1] in "xyz":
            j = sk.index(name[:-9])
            rotvec.setdefault(j, [None, None, None])["xyz".index(name[-1])] = d
            continue
        if representation == "sincos" and name.endswith((".sin", ".cos")):
            c = index.get(name[:-4])
            if c is not None:
                sincos.setdefault(c, [None, None])[name.endswith(".cos")] = d
                continue
        if name not in index:
            raise ValueError(f"feature channel {name!r} has no inverse in motion_from_features")
        direct.append((d, index[name]))
    for what, table in (("sin/cos", sincos), ("rotvec", rotvec)):
        for key, ds in table.items():
            if None in ds:
                raise ValueError(f"feature channels: incomplete {what} group for {key!r}")
    return direct, [(s, c, ch) for ch, (s, c) in sincos.items()], rotvec


def motion_from_features(
    vector,
    template: Motion,
    spec: FeatureSpec | None = None,
    n_frames: int | None = None,
    frame_rate: float | None = None,
    fill: str = "template",
) -> Motion:
    """Turn a feature vector back into a motion (inverse of :func:`mocaptensor.features`).

    The steps of the feature transform are undone in reverse: the representation (``"euler"``
    radians back to the file's unit; ``"sincos"`` pairs by ``atan2``; ``"rotvec"`` by the
    exponential map and Euler angles in each joint's own order and convention), the time
    normalization (linear resampling from ``spec.n_frames`` to `n_frames` frames), and the heading
    removal (the heading joint is turned back about the vertical by the template's heading: its
    circular mean, first-frame or per-frame heading as ``spec.heading`` says). What the features
    drop is filled from `fill`: the root translation (the position channels of the heading joint
    and its ancestors), non-root position channels unless ``spec.positions``, channels left out by
    ``include``/``exclude`` and ASF length dofs. Joints above an automatically chosen heading joint
    (rotation identically zero in the template) get rotation 0. Phase alignment is a circular time
    shift that the features do not record: the result is the aligned motion.

    Round trip: for ``f = features(m, spec)`` and ``n_frames = spec.n_frames``,
    ``features(motion_from_features(f, m, spec, n_frames), spec) == f`` up to rounding when `m`
    has ``spec.n_frames`` frames, or, for any `m`, with ``heading=None`` or ``"initial"`` (or
    ``"per_frame"`` with ``"rotvec"``). The circular-mean heading is computed before resampling,
    so on the ``spec.n_frames`` samples it is only nearly zero and the features of the result then
    differ by that small turn. With phase alignment the result's first frame is another frame of
    the cycle, which changes an ``"initial"`` heading and may change the branch of a rotation
    vector at the wrap-around.

    Parameters
    ----------
    vector : array_like, shape (spec.n_frames * D,)
        Frame-major feature vector, D = ``len(feature_channels(template, spec))``.
    template : Motion
        Supplies the skeleton and channels of the result, the heading joint, and, with
        ``fill="template"``, the heading and the dropped channels (resampled in normalized time).
    spec : FeatureSpec, optional
        The spec the vector was made with; default ``FeatureSpec()``.
    n_frames : int, optional
        Frames of the result; default ``template.n_frames``.
    frame_rate : float, optional
        Frames per second of the result; default: the rate at which `n_frames` frames last as
        long as the template (the template's rate when `n_frames` is its frame count).
    fill : {"template", "rest"}
        ``"template"``: the dropped channels and the heading come from the template. ``"rest"``:
        position channels at the skeleton's rest offsets (BVH) or 0 (ASF), other dropped
        channels 0 and heading 0, so the figure moves on the spot at its rest position, facing the
        heading-removed direction.

    Returns
    -------
    Motion
        ``template.channels`` and ``template.skeleton``; ``source`` None.

    Raises
    ------
    ValueError
        For a vector of the wrong size or with non-finite values, a spec option that cannot be
        undone (named), or a bad `n_frames`, `frame_rate` or `fill`.
    """
    spec = FeatureSpec() if spec is None else spec
    _check_invertible(spec)
    if fill not in ("template", "rest"):
        raise ValueError(f"fill must be 'template' or 'rest', got {fill!r}")
    n_out = template.n_frames if n_frames is None else operator.index(n_frames)
    if n_out < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_out}")
    if frame_rate is None:
        if n_out == template.n_frames or template.n_frames < 2:
            frame_rate = template.frame_rate
        else:
            frame_rate = max(n_out - 1, 1) / template.duration
    names = feature_channels(template, spec)
    x = np.asarray(vector, dtype=np.float64)
    if x.shape != (spec.n_frames * len(names),):
        raise ValueError(
            f"vector: expected shape ({spec.n_frames * len(names)},) = n_frames {spec.n_frames} x "
            f"{len(names)} feature channels of the template, got {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise ValueError("vector: holds non-finite values")
    x = _resample_rows(x.reshape(spec.n_frames, len(names)), n_out)

    sk = template.skeleton
    unit = 180.0 / np.pi if sk.angle_unit == "deg" else 1.0
    frames = _fill_frames(template, n_out, fill)
    direct, sincos, rotvec = _parse_columns(template, names, spec.representation)
    for d, c in direct:
        is_rot = channel_kind(template.channels[c].rsplit(".", 1)[1])[0] == "rotation"
        frames[:, c] = x[:, d] * unit if is_rot else x[:, d]
    for s, c, ch in sincos:
        frames[:, ch] = np.unwrap(np.arctan2(x[:, s], x[:, c])) * unit
    for j, ds in rotvec.items():
        joint = sk.joints[j]
        angles = matrix_to_euler(_rotvec_to_matrix(x[:, ds]), joint.rotation_order, sk.euler)
        frames[:, _rotation_columns(template, j)] = np.unwrap(angles, axis=0) * unit

    hj = heading_joint(template, spec)
    ancestors = []
    p = sk.joints[hj].parent
    while p >= 0:
        ancestors.append(p)
        p = sk.joints[p].parent
    if spec.heading_joint is None:
        for a in ancestors:  # identically zero in the template, which is why hj was chosen
            frames[:, _rotation_columns(template, a)] = 0.0
    if spec.heading is not None and fill == "template":
        _restore_heading(template, spec, hj, frames, unit)
    return Motion(template.channels, frames, frame_rate, sk, None)


def _restore_heading(
    template: Motion, spec: FeatureSpec, hj: int, frames: np.ndarray, unit: float
) -> None:
    """Turn the heading joint back about the vertical by the template's heading (in place)."""
    n = frames.shape[0]
    h = heading_angles(template, spec)
    if spec.heading == "mean":
        theta = np.full(n, np.arctan2(np.mean(np.sin(h)), np.mean(np.cos(h))))
    elif spec.heading == "initial":
        theta = np.full(n, h[0])
    else:  # "per_frame"
        theta = _resample_rows(np.unwrap(h)[:, None], n)[:, 0]
    sk = template.skeleton
    joint = sk.joints[hj]
    cols = _rotation_columns(template, hj)
    if joint.parent >= 0:
        parent = sk.global_transforms(frames)[0][:, joint.parent]
    else:
        parent = np.broadcast_to(np.eye(3), (n, 3, 3))
    # features: N = parent^T R_up(-theta) parent L (L with the ASF axis, C M C^T); undo it.
    local = euler_to_matrix(frames[:, cols] / unit, joint.rotation_order, sk.euler)
    if joint.axis is not None:
        local = joint.axis @ local @ joint.axis.T
    parent_t = np.swapaxes(parent, -1, -2)
    local = parent_t @ rotation_about(_UP[spec.up_axis], theta) @ parent @ local
    if joint.axis is not None:
        local = joint.axis.T @ local @ joint.axis
    angles = matrix_to_euler(local, joint.rotation_order, sk.euler)
    frames[:, cols] = np.unwrap(angles, axis=0) * unit


def synthesize_motions(
    model: MultilinearMotionModel,
    motion: Motion,
    action,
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
