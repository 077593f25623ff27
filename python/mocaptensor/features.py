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
5. Optional phase alignment (``phase``): for cyclic clips a circular shift by whole samples
   (``"harmonic"`` puts the first-harmonic phase of ``phase_channel`` at zero; ``"xcorr"``
   maximizes the cross-correlation with a reference feature matrix); for any clip ``"dtw"`` warps
   the frames onto a reference feature matrix by dynamic time warping (:func:`dtw_warp`).
6. Representation: ``"euler"`` (radians), ``"sincos"`` (each angle replaced by its sine and
   cosine), ``"rotvec"`` (each joint with three rotation channels as the rotation vector of its
   local rotation, computed before step 3 and kept continuous in time; no gimbal lock),
   ``"quaternion"`` (each joint whose rotation channels are all selected as the unit quaternion
   ``w, x, y, z`` of its local rotation, sign-continuous in time) or ``"positions"`` (joint
   positions by forward kinematics, relative to the heading joint, in the heading-free frame,
   divided by the skeleton's total bone length; no angles). Position channels stay in the file's
   length unit.
7. Optional time summary (``summary``): the ``n_frames`` rows are replaced by the per-channel
   mean and standard deviation over time (``"stats"``), and, with ``"stats+velocity"``, a third
   row: the root mean square velocity in units per second times :data:`VELOCITY_WEIGHT`. The
   summary forgets the order of events but keeps posture, spread and tempo, which is what
   separates styles across different contents (bandai_dataset1). It is taken before step 5:
   phase alignment does not change it.

Per-channel normalization needs training statistics, so it is not part of :func:`features`:
:class:`FeatureNormalizer` fits a per-channel z-score on the training vectors (trajectories or
summaries) and applies it to any vector of the same spec.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

import numpy as np

from .motion import Motion, channel_kind, euler_to_matrix, matrix_to_euler, rotation_about

__all__ = [
    "VELOCITY_WEIGHT",
    "FeatureNormalizer",
    "FeatureSpec",
    "dtw_path",
    "dtw_warp",
    "feature_channels",
    "feature_matrix",
    "feature_names",
    "feature_rows",
    "features",
    "heading_angles",
    "heading_joint",
]

_UP = {"x": 0, "y": 1, "z": 2}
_REPRESENTATIONS = ("euler", "sincos", "rotvec", "quaternion", "positions")
_SUMMARIES = (None, "stats", "stats+velocity")

#: Weight of the RMS-velocity row of ``summary="stats+velocity"`` against the mean and standard
#: deviation rows. Velocities per second run a few times larger than the spread of the values
#: over a take of one to a few seconds; 0.25 was fixed a priori, not tuned on the corpora.
VELOCITY_WEIGHT = 0.25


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
    representation : {"euler", "sincos", "rotvec", "quaternion", "positions"}
        Angle representation ["euler"]. ``"rotvec"`` replaces the three Euler angles of a joint by
        the rotation vector (axis times angle, radians) of its local rotation, which stays
        well-conditioned where Euler angles are near gimbal lock. ``"quaternion"`` replaces the
        rotation channels of a joint (one to three, all selected) by the unit quaternion of its
        local rotation, ``w, x, y, z``, with the sign that continues the previous frame's and,
        for the whole clip, a non-negative mean ``w``. ``"positions"`` replaces all channels by
        the positions of the joints (forward kinematics, every joint except the heading joint and
        its ancestors, filtered by `include` / `exclude`) relative to the heading joint, turned by
        the removed heading (none with ``heading=None``) and divided by the skeleton's total bone
        length (first frame), so people of different sizes compare.
    phase : {None, "harmonic", "xcorr", "dtw"}
        Phase alignment [None]: ``"harmonic"`` and ``"xcorr"`` for cyclic motions (a circular
        shift), ``"dtw"`` a dynamic-time-warping of the frames onto the reference (any motion).
    phase_channel : str or None
        Channel whose first harmonic sets the phase for ``phase="harmonic"`` [None].
    dtw_band : float or None
        Sakoe-Chiba band of ``phase="dtw"`` as a fraction of ``n_frames``; None: unconstrained
        [0.2].
    summary : {None, "stats", "stats+velocity"}
        Replace the trajectory by per-channel statistics over time [None] (see the module
        docstring): 2 or 3 rows of D values instead of ``n_frames``.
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
    dtw_band: float | None = 0.2
    summary: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.n_frames, (int, np.integer)) or self.n_frames < 2:
            raise ValueError(f"n_frames must be an integer >= 2, got {self.n_frames!r}")
        if self.heading not in ("mean", "initial", "per_frame", None):
            raise ValueError(
                f"heading must be 'mean', 'initial', 'per_frame' or None, got {self.heading!r}"
            )
        if self.up_axis not in _UP:
            raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {self.up_axis!r}")
        if self.representation not in _REPRESENTATIONS:
            raise ValueError(
                f"representation must be one of {_REPRESENTATIONS}, got {self.representation!r}"
            )
        if self.phase not in (None, "harmonic", "xcorr", "dtw"):
            raise ValueError(
                f"phase must be None, 'harmonic', 'xcorr' or 'dtw', got {self.phase!r}"
            )
        if self.dtw_band is not None and not (
            isinstance(self.dtw_band, (int, float, np.integer, np.floating)) and self.dtw_band >= 0
        ):
            raise ValueError(f"dtw_band must be None or a number >= 0, got {self.dtw_band!r}")
        if self.summary not in _SUMMARIES:
            raise ValueError(f"summary must be one of {_SUMMARIES}, got {self.summary!r}")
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


def _removed_heading(motion: Motion, spec: FeatureSpec, world: np.ndarray | None = None):
    """Heading angle removed in every frame, shape (F,): per frame, or the clip's first or mean
    heading (zeros with ``heading=None``); `world` is the heading joint's world rotation."""
    if spec.heading is None:
        return np.zeros(motion.n_frames)
    if world is None:
        parent, local = _world_rotations(motion, heading_joint(motion, spec))
        world = parent @ local
    w, v = _quaternion_wv(world, _UP[spec.up_axis])
    theta = 2.0 * np.arctan2(v, w)
    if spec.heading == "initial":
        theta = np.full_like(theta, theta[0])
    elif spec.heading == "mean":
        theta = np.full_like(theta, np.arctan2(np.mean(np.sin(theta)), np.mean(np.cos(theta))))
    return theta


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
    theta = _removed_heading(motion, spec, world)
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


def _position_columns(motion: Motion, spec: FeatureSpec) -> list[tuple[str, str, object]]:
    """Columns of ``representation="positions"``: (name, "joint_position", (joint, axis))."""
    sk = motion.skeleton
    trunk = set()
    p = heading_joint(motion, spec)
    while p >= 0:
        trunk.add(p)
        p = sk.joints[p].parent
    out = []
    for j, joint in enumerate(sk.joints):
        if j in trunk:
            continue
        for k, a in enumerate("xyz"):
            full = f"{joint.name}.pos_{a}"
            if spec.include is not None and not _matches(spec.include, joint.name, full):
                continue
            if _matches(spec.exclude, joint.name, full):
                continue
            out.append((full, "joint_position", (j, k)))
    if not out:
        raise ValueError("FeatureSpec selects no joint position of this motion")
    return out


def _columns(motion: Motion, spec: FeatureSpec) -> list[tuple[str, str, object]]:
    """Per-frame columns before sin/cos: (name, kind, source) with kind "angle", "position",
    "rotvec", "quaternion" or "joint_position" (source: the column index, or (joint, component)).
    """
    if spec.representation == "positions":
        return _position_columns(motion, spec)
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
        if spec.representation == "quaternion":
            j = next(i for i in range(sk.n_joints) if c < sk.channel_slice(i).stop)
            joint = sk.joints[j]
            if set(_rotation_columns(motion, j)) <= chosen:
                if j not in done:
                    done.add(j)
                    out += [(f"{joint.name}.quat_{a}", "quaternion", (j, k)) for k, a in
                            enumerate("wxyz")]  # fmt: skip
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
        with three selected rotation channels gives ``"<joint>.rotvec_x"``, ``_y``, ``_z``; with
        ``"quaternion"`` a joint whose rotation channels are all selected gives
        ``"<joint>.quat_w"``, ``_x``, ``_y``, ``_z``; with ``"positions"`` a joint gives
        ``"<joint>.pos_x"``, ``_y``, ``_z``.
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
    """Names of the entries of :func:`features`, ``"<channel>@<row>"``.

    The rows are the frames ``0 .. n_frames - 1``, or with a ``summary`` ``mean``, ``std`` and
    ``rms_velocity``; length ``n_rows * D`` (see :func:`feature_rows`).
    """
    spec = FeatureSpec() if spec is None else spec
    per_frame = feature_channels(motion, spec)
    return [f"{name}@{t}" for t in _row_labels(spec) for name in per_frame]


def _row_labels(spec: FeatureSpec) -> list:
    if spec.summary is None:
        return list(range(spec.n_frames))
    return ["mean", "std", "rms_velocity"][: 2 if spec.summary == "stats" else 3]


def feature_rows(spec: FeatureSpec | None = None) -> int:
    """Rows of :func:`feature_matrix`: ``n_frames``, or 2 / 3 with ``summary``."""
    return len(_row_labels(FeatureSpec() if spec is None else spec))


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
        Required for ``phase="xcorr"`` and ``phase="dtw"``: the feature matrix of the reference
        take (for ``"dtw"`` any number of rows, e.g. a class template), in the same
        representation (e.g. computed with the same spec, ``phase=None`` and ``summary=None``).

    Returns
    -------
    ndarray, shape (n_rows, D), float64, C-contiguous
        Without a ``summary``, ``n_rows = n_frames`` and row t is normalized time
        ``t / (n_frames - 1)`` (with ``phase="dtw"``: the reference's rows); with one, the rows
        are the mean, the standard deviation (and the weighted RMS velocity). Columns are
        :func:`feature_channels`.
    """
    spec = FeatureSpec() if spec is None else spec
    columns = _columns(motion, spec)
    if spec.representation == "positions":
        data = _joint_positions(motion, spec, columns)
    else:
        data = _angle_data(motion, spec, columns)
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
    if spec.summary is not None:  # order-free: phase alignment would only add seams
        return np.ascontiguousarray(_summary(matrix, spec, motion.duration))
    if spec.phase == "xcorr":
        shift = _xcorr_shift(matrix, reference)
    matrix = np.roll(matrix, -shift, axis=0)
    if spec.phase == "dtw":
        matrix = dtw_warp(matrix, _reference_matrix(reference, matrix.shape), spec.dtw_band)
    return np.ascontiguousarray(matrix)


def _angle_data(motion: Motion, spec: FeatureSpec, columns: list) -> np.ndarray:
    """(F, D) values of the angle, position-channel, rotvec and quaternion columns."""
    sk = motion.skeleton
    scale = np.pi / 180.0 if sk.angle_unit == "deg" else 1.0
    values = motion.frames.copy()
    rot = np.array([channel_kind(c.rsplit(".", 1)[1])[0] == "rotation" for c in motion.channels])
    values[:, rot] *= scale
    if spec.heading is not None:
        _remove_heading(motion, spec, values)
    data = np.empty((motion.n_frames, len(columns)))
    per_joint: dict[int, np.ndarray] = {}
    for d, (_, kind, source) in enumerate(columns):
        if kind in ("rotvec", "quaternion"):
            j, k = source
            if j not in per_joint:
                joint = sk.joints[j]
                r = euler_to_matrix(
                    values[:, _rotation_columns(motion, j)], joint.rotation_order, sk.euler
                )
                per_joint[j] = _rotvec_sequence(r) if kind == "rotvec" else _quaternion_sequence(r)
            data[:, d] = per_joint[j][:, k]
        else:
            data[:, d] = values[:, source]
    return data


def _quaternion_sequence(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of a time series of rotations, sign-continuous in time.

    Each frame takes the sign that makes its dot product with the previous frame's quaternion
    non-negative; then the whole clip is negated if the mean of w is negative (q and -q are the
    same rotation); shape (F, 3, 3) -> (F, 4).
    """
    q = _quaternions(m)
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0) % 2
    q[1:][flips == 1] *= -1.0
    if np.mean(q[:, 0]) < 0:
        q = -q
    return q


def _joint_positions(motion: Motion, spec: FeatureSpec, columns: list) -> np.ndarray:
    """(F, D) joint positions relative to the heading joint, heading removed, over body size."""
    sk = motion.skeleton
    pos = motion.positions()
    first = pos[0]
    size = sum(float(np.linalg.norm(first[i] - first[j.parent]))
               for i, j in enumerate(sk.joints) if j.parent >= 0)  # fmt: skip
    if not size > 0:
        raise ValueError("positions: the skeleton's bones have zero total length")
    theta = _removed_heading(motion, spec)
    turn = rotation_about(_UP[spec.up_axis], -theta)  # (F, 3, 3)
    rel = pos - pos[:, heading_joint(motion, spec)][:, None, :]
    rel = np.einsum("fab,fjb->fja", turn, rel) / size
    return np.stack([rel[:, j, k] for _, _, (j, k) in columns], axis=1)


def _summary(matrix: np.ndarray, spec: FeatureSpec, duration: float) -> np.ndarray:
    """Rows mean, std (and VELOCITY_WEIGHT * RMS velocity per second) of an (n, D) matrix."""
    rows = [matrix.mean(axis=0), matrix.std(axis=0)]
    if spec.summary == "stats+velocity":
        n = matrix.shape[0]
        if duration > 0:
            v = np.diff(matrix, axis=0) * ((n - 1) / duration)
            rows.append(VELOCITY_WEIGHT * np.sqrt(np.mean(v**2, axis=0)))
        else:
            rows.append(np.zeros(matrix.shape[1]))
    return np.stack(rows)


def _reference_matrix(reference: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    if reference is None:
        raise ValueError("phase='dtw' needs a reference feature matrix")
    ref = np.asarray(reference, dtype=np.float64)
    if ref.size % shape[1] or ref.size == 0:
        raise ValueError(f"reference: expected a multiple of {shape[1]} values, got {ref.size}")
    return ref.reshape(-1, shape[1])


# --------------------------------------------------------------------------------- DTW
def _band_width(n: int, m: int, band: float | None) -> int:
    if band is None:
        return max(n, m)
    return max(int(np.ceil(band * max(n, m))), abs(n - m))


def dtw_path(x: np.ndarray, y: np.ndarray, band: float | None = None) -> tuple[np.ndarray, float]:
    """Dynamic time warping of two feature matrices.

    The path minimizes the sum of squared Euclidean distances between matched rows, over
    monotone paths from (0, 0) to (n - 1, m - 1) with steps (1, 0), (0, 1) and (1, 1) that stay
    within the band ``|i - j| <= w``, ``w = ceil(band * max(n, m))`` (at least ``|n - m|``).

    Parameters
    ----------
    x : ndarray, shape (n, D)
    y : ndarray, shape (m, D)
    band : float or None
        Sakoe-Chiba band as a fraction of the longer length; None: unconstrained.

    Returns
    -------
    path : ndarray of int, shape (L, 2)
        Matched (row of x, row of y) pairs in order.
    cost : float
        Sum of the squared distances along the path.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1] or not len(x) or not len(y):
        raise ValueError(f"dtw_path: expected (n, D) and (m, D) matrices, got {x.shape}, {y.shape}")
    n, m = len(x), len(y)
    c = (x**2).sum(1)[:, None] + (y**2).sum(1)[None, :] - 2.0 * x @ y.T
    c = np.maximum(c, 0.0)
    w = _band_width(n, m, band)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        lo, hi = max(1, i - w), min(m, i + w)
        diag = np.minimum(acc[i - 1, lo - 1 : hi], acc[i - 1, lo : hi + 1])
        row = acc[i]
        for j in range(lo, hi + 1):  # the (0, 1) step makes the row sequential
            row[j] = c[i - 1, j - 1] + min(diag[j - lo], row[j - 1])
    i, j, path = n, m, []
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        step = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return np.array(path[::-1], dtype=np.intp), float(acc[n, m])


def dtw_warp(x: np.ndarray, reference: np.ndarray, band: float | None = None) -> np.ndarray:
    """Warp the rows of `x` onto the time axis of `reference` by :func:`dtw_path`.

    Row j of the result is the mean of the rows of `x` matched to row j of `reference`.

    Parameters
    ----------
    x : ndarray, shape (n, D)
    reference : ndarray, shape (m, D)
    band : float or None
        See :func:`dtw_path`.

    Returns
    -------
    ndarray, shape (m, D)
    """
    x = np.asarray(x, dtype=np.float64)
    path, _ = dtw_path(x, reference, band)
    out = np.zeros((len(reference), x.shape[1]))
    count = np.zeros(len(reference))
    np.add.at(out, path[:, 1], x[path[:, 0]])
    np.add.at(count, path[:, 1], 1.0)
    return out / count[:, None]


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
        See :func:`feature_matrix` (only for ``phase="xcorr"`` and ``phase="dtw"``).

    Returns
    -------
    ndarray, shape (n_rows * D,), float64
        ``feature_matrix(motion, spec).ravel()`` (row-major); names in :func:`feature_names`.
    """
    return feature_matrix(motion, spec, reference).ravel()


# --------------------------------------------------------------------------------- normalization
class FeatureNormalizer:
    """Per-channel z-score of feature vectors, with statistics of the training vectors only.

    Every channel (column of :func:`feature_matrix`) gets one mean and one scale, computed over
    all frames of all training vectors: for trajectories the mean and standard deviation of its
    values; for ``summary`` vectors the same numbers recovered from the rows (the mean of the
    means, and the square root of the mean of ``std**2 + (mean - grand mean)**2``), so that
    ``transform(features(m, spec))`` equals the summary of the z-scored trajectory.
    :meth:`transform` subtracts the mean from trajectory and ``mean`` rows and divides every
    row by the scale. Channels constant over the training set (scale <= ``tol`` times the
    largest scale) are set to 0.

    Parameters
    ----------
    spec : FeatureSpec, optional
        The spec the vectors were made with (its ``n_frames`` and ``summary`` give the layout);
        default ``FeatureSpec()``.
    tol : float, optional
        Relative threshold of a constant channel [1e-8].

    Attributes
    ----------
    mean_ : ndarray, shape (D,)
    scale_ : ndarray, shape (D,)
        Standard deviation of each channel over the training frames.
    active_ : ndarray of bool, shape (D,)
        Channels that vary in the training set.

    Examples
    --------
    >>> norm = FeatureNormalizer(spec).fit(X_train)          # doctest: +SKIP
    >>> Z_train, Z_test = norm.transform(X_train), norm.transform(X_test)  # doctest: +SKIP
    """

    def __init__(self, spec: FeatureSpec | None = None, tol: float = 1e-8):
        self.spec = spec
        self.tol = tol

    def _rows(self, X, what: str) -> np.ndarray:
        spec = FeatureSpec() if self.spec is None else self.spec
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        rows = feature_rows(spec)
        if X.ndim != 2 or X.shape[1] == 0 or X.shape[1] % rows or X.shape[0] == 0:
            raise ValueError(
                f"{what}: expected shape (K, {rows} * D) for {rows} rows per vector, got "
                f"{np.shape(X)}"
            )
        if hasattr(self, "mean_") and X.shape[1] != rows * self.mean_.size:
            raise ValueError(
                f"{what}: expected {rows * self.mean_.size} values per vector, got {X.shape[1]}"
            )
        return X.reshape(X.shape[0], rows, -1)

    def fit(self, X) -> FeatureNormalizer:
        """Learn the per-channel statistics.

        Parameters
        ----------
        X : array_like, shape (K, T)
            Training feature vectors of ``self.spec``.

        Returns
        -------
        FeatureNormalizer
            ``self``.
        """
        for name in ("mean_", "scale_", "active_"):
            self.__dict__.pop(name, None)
        spec = FeatureSpec() if self.spec is None else self.spec
        R = self._rows(X, "X")
        if spec.summary is None:
            flat = R.reshape(-1, R.shape[2])
            mean, var = flat.mean(axis=0), flat.var(axis=0)
        else:
            mean = R[:, 0].mean(axis=0)
            var = np.mean(R[:, 1] ** 2 + (R[:, 0] - mean) ** 2, axis=0)
        scale = np.sqrt(var)
        self.mean_ = mean
        self.scale_ = scale
        self.active_ = scale > self.tol * max(float(scale.max()), 1e-300)
        return self

    def transform(self, X) -> np.ndarray:
        """Z-score feature vectors with the fitted statistics.

        Parameters
        ----------
        X : array_like, shape (K, T) or (T,)

        Returns
        -------
        ndarray, same shape as `X`
        """
        if not hasattr(self, "mean_"):
            raise ValueError("this FeatureNormalizer is not fitted yet; call fit() first")
        spec = FeatureSpec() if self.spec is None else self.spec
        shape = np.shape(X)
        R = self._rows(X, "X").copy()
        inv = np.where(self.active_, 1.0 / np.where(self.active_, self.scale_, 1.0), 0.0)
        centred = slice(None) if spec.summary is None else slice(0, 1)
        R[:, centred] -= self.mean_
        R *= inv
        return R.reshape(shape)

    def fit_transform(self, X) -> np.ndarray:
        """``fit(X).transform(X)``."""
        return self.fit(X).transform(X)
