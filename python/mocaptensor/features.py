"""Fixed-length feature vectors from motions.

:func:`features` turns a :class:`~mocaptensor.motion.Motion` of any length into a vector of
``n_frames * D`` numbers (frame-major: ``vector[t * D + d]``), the "motion data" fibre of the
person x action x motion tensor. Steps, in order:

1. Heading removal (``heading``): the rotation about the vertical axis of the heading joint's world
   orientation (its twist about ``up_axis``) is removed: the clip's circular mean (``"mean"``,
   default), the first frame's (``"initial"``), every frame's (``"per_frame"``), or nothing
   (``None``). The heading joint's rotation channels are then re-expressed as Euler angles in their
   own order (middle angle in [-pi/2, pi/2]). A rotation of the whole take about the vertical leaves
   the features unchanged.
2. Channel choice: rotation channels of every joint, minus position channels (root translation is
   always removed; other position channels only with ``positions=True``), filtered by ``include``
   and ``exclude`` (:mod:`fnmatch` patterns tested on the joint name and on ``"<joint>.<channel>"``).
3. Angles in radians, unwrapped along time (:func:`numpy.unwrap`), each channel then moved by a
   multiple of 2 pi so that its mean lies in [-pi, pi].
4. Linear resampling to ``n_frames`` on normalized time (first frame at 0, last at 1).
5. Optional phase alignment for cyclic clips (a circular shift by whole samples): ``"harmonic"``
   puts the first-harmonic phase of ``phase_channel`` at zero; ``"xcorr"`` maximizes the
   cross-correlation with a reference feature matrix.
6. Representation: ``"euler"`` (radians), ``"sincos"`` (each angle replaced by its sine and
   cosine) or ``"rotvec"`` (each joint with three rotation channels as the rotation vector of its
   local rotation, computed before step 3 and kept continuous in time; no gimbal lock). Position
   channels stay in the file's length unit.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

import numpy as np

from .motion import Motion, channel_kind, euler_to_matrix, matrix_to_euler, rotation_about

__all__ = [
    "FeatureSpec",
    "feature_channels",
    "feature_matrix",
    "feature_names",
    "features",
    "heading_angles",
    "heading_joint",
]

_UP = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class FeatureSpec:
    """Parameters of :func:`features` (defaults in brackets).

    Attributes
    ----------
    n_frames : int
        Frames after resampling [64].
    include : tuple of str or None
        Patterns of joints or channels to keep; None keeps all [None].
    exclude : tuple of str
        Patterns of joints or channels to drop, applied after `include` [()].
    positions : bool
        Keep position channels of non-root joints (root translation is always removed) [False].
    heading : {"mean", "initial", "per_frame", None}
        Which heading to remove ["mean"].
    heading_joint : str or None
        Joint whose orientation defines the heading. None: the root, or, while that joint's rotation
        is identically zero and it has a single child, that child (so a constant ``joint_Root``
        above ``Hips`` hands over to ``Hips``) [None].
    up_axis : {"x", "y", "z"}
        Vertical axis of the world frame ["y"] (BVH and ASF/AMC use Y up).
    representation : {"euler", "sincos", "rotvec"}
        Angle representation ["euler"]. ``"rotvec"`` replaces the three Euler angles of a joint by
        the rotation vector (axis times angle, radians) of its local rotation, which stays
        well-conditioned where Euler angles are near gimbal lock.
    phase : {None, "harmonic", "xcorr"}
        Phase alignment for cyclic motions [None].
    phase_channel : str or None
        Channel whose first harmonic sets the phase for ``phase="harmonic"`` [None].
    """

    n_frames: int = 64
    include: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    positions: bool = False
    heading: str | None = "mean"
    heading_joint: str | None = None
    up_axis: str = "y"
    representation: str = "euler"
    phase: str | None = None
    phase_channel: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.n_frames, (int, np.integer)) or self.n_frames < 2:
            raise ValueError(f"n_frames must be an integer >= 2, got {self.n_frames!r}")
        if self.heading not in ("mean", "initial", "per_frame", None):
            raise ValueError(
                f"heading must be 'mean', 'initial', 'per_frame' or None, got {self.heading!r}"
            )
        if self.up_axis not in _UP:
            raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {self.up_axis!r}")
        if self.representation not in ("euler", "sincos", "rotvec"):
            raise ValueError(
                f"representation must be 'euler', 'sincos' or 'rotvec', got {self.representation!r}"
            )
        if self.phase not in (None, "harmonic", "xcorr"):
            raise ValueError(f"phase must be None, 'harmonic' or 'xcorr', got {self.phase!r}")
        if self.phase == "harmonic" and not self.phase_channel:
            raise ValueError("phase='harmonic' needs phase_channel")
        for name in ("include", "exclude"):
            value = getattr(self, name)
            if isinstance(value, str):
                raise TypeError(f"{name} must be a tuple of patterns, not a string")
            if value is not None:
                object.__setattr__(self, name, tuple(value))


# --------------------------------------------------------------------------------- heading
def _rotation_columns(motion: Motion, joint: int) -> list[int]:
    sk = motion.skeleton
    start = sk.channel_slice(joint).start
    return [
        start + k
        for k, c in enumerate(sk.joints[joint].channels)
        if channel_kind(c)[0] == "rotation"
    ]


def heading_joint(motion: Motion, spec: FeatureSpec | None = None) -> int:
    """Index of the joint whose orientation defines the heading (see ``FeatureSpec``).

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional

    Returns
    -------
    int
    """
    spec = FeatureSpec() if spec is None else spec
    sk = motion.skeleton
    if spec.heading_joint is not None:
        return sk.index(spec.heading_joint)
    j = next(i for i, joint in enumerate(sk.joints) if joint.parent < 0)
    while True:
        cols = _rotation_columns(motion, j)
        kids = sk.children(j)
        if len(kids) == 1 and not np.any(motion.frames[:, cols]):
            j = kids[0]
        else:
            return j


def _quaternions(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices, shape (..., 4) (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = np.trace(m, axis1=-2, axis2=-1)
    diag = np.diagonal(m, axis1=-2, axis2=-1)
    q = np.empty(m.shape[:-2] + (4,))
    pick = np.argmax(np.concatenate([tr[..., None], diag], axis=-1), axis=-1)
    for case in range(4):
        sel = pick == case
        if not np.any(sel):
            continue
        r = m[sel]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[sel])
            v = [(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                 (r[:, 1, 0] - r[:, 0, 1]) / s]  # fmt: skip
            w = 0.25 * s
        else:
            i = case - 1
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k], 0.0))
            v = [None, None, None]
            v[i] = 0.25 * s
            v[j] = (r[:, j, i] + r[:, i, j]) / s
            v[k] = (r[:, k, i] + r[:, i, k]) / s
            w = (r[:, k, j] - r[:, j, k]) / s
        q[sel] = np.stack(np.broadcast_arrays(w, *v), axis=-1)
    return q


def _quaternion_wv(m: np.ndarray, up: int) -> tuple[np.ndarray, np.ndarray]:
    """Scalar part and `up` component of the unit quaternions of rotation matrices."""
    q = _quaternions(m)
    return q[..., 0], q[..., 1 + up]


def _rotvec_sequence(m: np.ndarray) -> np.ndarray:
    """Rotation vectors (axis * angle) of a time series of rotations, continuous in time.

    The quaternion sign is chosen to agree with the previous frame, so the angle may exceed pi
    rather than jump; shape (F, 3, 3) -> (F, 3).
    """
    q = _quaternions(m)
    if q[0, 0] < 0:
        q[0] = -q[0]
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0) % 2
    q[1:][flips == 1] *= -1.0
    v = q[:, 1:]
    norm = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(norm, q[:, 0])
    # angle / norm -> 2 / w as norm -> 0 (small rotations).
    factor = np.where(norm > 1e-12, angle / np.maximum(norm, 1e-300), 2.0 / q[:, 0])
    return v * factor[:, None]


def _world_rotations(motion: Motion, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation of `joint`'s parent (identity for a root) and local rotation of `joint`."""
    sk = motion.skeleton
    local = sk.local_rotations(motion.frames)
    parent = np.broadcast_to(np.eye(3), (motion.n_frames, 3, 3)).copy()
    chain = []
    p = sk.joints[joint].parent
    while p >= 0:
        chain.append(p)
        p = sk.joints[p].parent
    for p in reversed(chain):
        parent = parent @ local[:, p]
    return parent, local[:, joint]


def heading_angles(motion: Motion, spec: FeatureSpec | None = None) -> np.ndarray:
    """Heading of the heading joint in every frame.

    The heading is the twist about the vertical axis of the joint's world orientation,
    ``2 * atan2(q_up, q_w)`` for its unit quaternion q; rotating the whole take by ``a`` about the
    vertical adds ``a`` to it.

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional
        Supplies ``heading_joint`` and ``up_axis``.

    Returns
    -------
    ndarray, shape (F,)
        Radians in (-pi, pi].
    """
    spec = FeatureSpec() if spec is None else spec
    j = heading_joint(motion, spec)
    parent, local = _world_rotations(motion, j)
    w, v = _quaternion_wv(parent @ local, _UP[spec.up_axis])
    return np.angle(np.exp(2j * np.arctan2(v, w)))


def _remove_heading(motion: Motion, spec: FeatureSpec, angles: np.ndarray) -> None:
    """Rewrite, in `angles` (radians, shape (F, C)), the heading joint's rotation channels."""
    sk = motion.skeleton
    j = heading_joint(motion, spec)
    joint = sk.joints[j]
    order = joint.rotation_order
    if len(order) != 3 or len(set(order)) != 3:
        raise ValueError(
            f"heading joint {joint.name!r} needs three rotation channels about distinct axes, "
            f"has {order!r}; set FeatureSpec.heading_joint or heading=None"
        )
    up = _UP[spec.up_axis]
    parent, local = _world_rotations(motion, j)
    world = parent @ local
    w, v = _quaternion_wv(world, up)
    theta = 2.0 * np.arctan2(v, w)
    if spec.heading == "initial":
        theta = np.full_like(theta, theta[0])
    elif spec.heading == "mean":
        theta = np.full_like(theta, np.arctan2(np.mean(np.sin(theta)), np.mean(np.cos(theta))))
    new_local = np.swapaxes(parent, -1, -2) @ rotation_about(up, -theta) @ world
    if joint.axis is not None:
        new_local = joint.axis.T @ new_local @ joint.axis
    angles[:, _rotation_columns(motion, j)] = matrix_to_euler(new_local, order, sk.euler)


# --------------------------------------------------------------------------------- channels
def _matches(patterns: tuple[str, ...], joint: str, full: str) -> bool:
    return any(fnmatch.fnmatchcase(joint, p) or fnmatch.fnmatchcase(full, p) for p in patterns)


def _selected(motion: Motion, spec: FeatureSpec) -> list[int]:
    sk = motion.skeleton
    hj = heading_joint(motion, spec)
    trunk = set()  # the heading joint and its ancestors: their translation is the root's
    p = hj
    while p >= 0:
        trunk.add(p)
        p = sk.joints[p].parent
    cols = []
    for i, joint in enumerate(sk.joints):
        start = sk.channel_slice(i).start
        for k, c in enumerate(joint.channels):
            kind, _ = channel_kind(c)
            if kind == "length":
                continue
            if kind == "position" and (not spec.positions or i in trunk or joint.parent < 0):
                continue
            full = f"{joint.name}.{c}"
            if spec.include is not None and not _matches(spec.include, joint.name, full):
                continue
            if _matches(spec.exclude, joint.name, full):
                continue
            cols.append(start + k)
    if not cols:
        raise ValueError("FeatureSpec selects no channel of this motion")
    return cols


def _columns(motion: Motion, spec: FeatureSpec) -> list[tuple[str, str, object]]:
    """Per-frame columns before sin/cos: (name, kind, source) with kind "angle", "position" or
    "rotvec" (source: the column index, or (joint, component) for "rotvec")."""
    sk = motion.skeleton
    cols = _selected(motion, spec)
    chosen = set(cols)
    out: list[tuple[str, str, object]] = []
    done: set[int] = set()
    for c in cols:
        name = motion.channels[c]
        kind, _ = channel_kind(name.rsplit(".", 1)[1])
        if kind == "position":
            out.append((name, "position", c))
            continue
        if spec.representation == "rotvec":
            j = next(i for i in range(sk.n_joints) if c < sk.channel_slice(i).stop)
            joint = sk.joints[j]
            rcols = _rotation_columns(motion, j)
            order = joint.rotation_order
            if len(order) == 3 and len(set(order)) == 3 and set(rcols) <= chosen:
                if j not in done:
                    done.add(j)
                    out += [(f"{joint.name}.rotvec_{a}", "rotvec", (j, k)) for k, a in
                            enumerate("xyz")]  # fmt: skip
                continue
        out.append((name, "angle", c))
    return out


def feature_channels(motion: Motion, spec: FeatureSpec | None = None) -> list[str]:
    """Names of the D values of one feature frame.

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional

    Returns
    -------
    list of str, length D
        ``"<joint>.<channel>"``; with ``representation="sincos"`` each angle gives
        ``"<joint>.<channel>.sin"`` and ``"<joint>.<channel>.cos"``; with ``"rotvec"`` a joint
        with three selected rotation channels gives ``"<joint>.rotvec_x"``, ``_y``, ``_z``.
    """
    spec = FeatureSpec() if spec is None else spec
    names = []
    for name, kind, _ in _columns(motion, spec):
        if spec.representation == "sincos" and kind == "angle":
            names += [f"{name}.sin", f"{name}.cos"]
        else:
            names.append(name)
    return names


def feature_names(motion: Motion, spec: FeatureSpec | None = None) -> list[str]:
    """Names of the entries of :func:`features`, ``"<channel>@<frame>"``, length n_frames * D."""
    spec = FeatureSpec() if spec is None else spec
    per_frame = feature_channels(motion, spec)
    return [f"{name}@{t}" for t in range(spec.n_frames) for name in per_frame]


# --------------------------------------------------------------------------------- features
def _resample(values: np.ndarray, n: int) -> np.ndarray:
    """Linear interpolation of (F, D) rows on normalized time to (n, D)."""
    f = values.shape[0]
    if f == 1:
        return np.repeat(values, n, axis=0)
    pos = np.linspace(0.0, f - 1.0, n)
    i0 = np.minimum(np.floor(pos).astype(np.intp), f - 2)
    w = (pos - i0)[:, None]
    return values[i0] * (1.0 - w) + values[i0 + 1] * w


def _phase_shift(matrix: np.ndarray, spec: FeatureSpec, channels: list[str]) -> int:
    """Circular shift (in samples) that puts the first harmonic of `phase_channel` at phase 0."""
    if spec.phase_channel not in channels:
        raise ValueError(f"phase_channel {spec.phase_channel!r} is not a selected channel")
    x = matrix[:, channels.index(spec.phase_channel)]
    phi = np.angle(np.fft.fft(x - x.mean())[1])
    return int(np.round(-phi * matrix.shape[0] / (2.0 * np.pi))) % matrix.shape[0]


def _xcorr_shift(matrix: np.ndarray, reference: np.ndarray | None) -> int:
    """Circular shift s maximizing sum_t <matrix[t + s] - mean, reference[t] - mean>."""
    if reference is None:
        raise ValueError("phase='xcorr' needs a reference feature matrix")
    ref = np.asarray(reference, dtype=np.float64)
    if ref.size != matrix.size:
        raise ValueError(f"reference: expected {matrix.size} values, got {ref.size}")
    ref = ref.reshape(matrix.shape)
    a = np.fft.fft(matrix - matrix.mean(axis=0), axis=0)
    b = np.fft.fft(ref - ref.mean(axis=0), axis=0)
    corr = np.fft.ifft(a * np.conj(b), axis=0).real.sum(axis=1)
    # Rounding makes ties (e.g. a constant motion) resolve to the smallest shift.
    scale = max(float(np.abs(corr).max()), 1e-300)
    return int(np.argmax(np.round(corr / scale, 9)))


def feature_matrix(
    motion: Motion, spec: FeatureSpec | None = None, reference: np.ndarray | None = None
) -> np.ndarray:
    """Features of a motion as a matrix (see the module docstring for the steps).

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional
        Defaults to ``FeatureSpec()``.
    reference : ndarray, shape (n_frames, D) or (n_frames * D,), optional
        Required for ``phase="xcorr"``: the feature matrix of the reference take, in the same
        representation (e.g. computed with the same spec and ``phase=None``).

    Returns
    -------
    ndarray, shape (n_frames, D), float64, C-contiguous
        Row t is normalized time ``t / (n_frames - 1)``; columns are :func:`feature_channels`.
    """
    spec = FeatureSpec() if spec is None else spec
    sk = motion.skeleton
    scale = np.pi / 180.0 if sk.angle_unit == "deg" else 1.0
    values = motion.frames.copy()
    rot = np.array([channel_kind(c.rsplit(".", 1)[1])[0] == "rotation" for c in motion.channels])
    values[:, rot] *= scale
    if spec.heading is not None:
        _remove_heading(motion, spec, values)
    columns = _columns(motion, spec)
    data = np.empty((motion.n_frames, len(columns)))
    rotvecs: dict[int, np.ndarray] = {}
    for d, (_, kind, source) in enumerate(columns):
        if kind == "rotvec":
            j, k = source
            if j not in rotvecs:
                joint = sk.joints[j]
                r = euler_to_matrix(
                    values[:, _rotation_columns(motion, j)], joint.rotation_order, sk.euler
                )
                rotvecs[j] = _rotvec_sequence(r)
            data[:, d] = rotvecs[j][:, k]
        else:
            data[:, d] = values[:, source]
    is_angle = np.array([kind == "angle" for _, kind, _ in columns])
    if np.any(is_angle):
        a = np.unwrap(data[:, is_angle], axis=0)
        a -= 2.0 * np.pi * np.round(a.mean(axis=0) / (2.0 * np.pi))
        data[:, is_angle] = a
    matrix = _resample(data, spec.n_frames)
    shift = 0
    if spec.phase == "harmonic":
        shift = _phase_shift(matrix, spec, [name for name, _, _ in columns])
    if spec.representation == "sincos":
        matrix = _sincos(matrix, is_angle)
    if spec.phase == "xcorr":
        shift = _xcorr_shift(matrix, reference)
    return np.ascontiguousarray(np.roll(matrix, -shift, axis=0))


def _sincos(matrix: np.ndarray, is_rot: np.ndarray) -> np.ndarray:
    parts = []
    for d in range(matrix.shape[1]):
        if is_rot[d]:
            parts += [np.sin(matrix[:, d]), np.cos(matrix[:, d])]
        else:
            parts.append(matrix[:, d])
    return np.stack(parts, axis=1)


def features(
    motion: Motion, spec: FeatureSpec | None = None, reference: np.ndarray | None = None
) -> np.ndarray:
    """Fixed-length feature vector of a motion.

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional
        Defaults to ``FeatureSpec()``: 64 frames, all rotation channels, mean heading removed,
        Euler angles in radians, no phase alignment.
    reference : ndarray, optional
        See :func:`feature_matrix` (only for ``phase="xcorr"``).

    Returns
    -------
    ndarray, shape (n_frames * D,), float64
        ``feature_matrix(motion, spec).ravel()`` (frame-major); names in :func:`feature_names`.
    """
    return feature_matrix(motion, spec, reference).ravel()
