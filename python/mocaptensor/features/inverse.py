"""The inverse of feature extraction: a feature vector back to a Motion (used by synthesis)."""

from __future__ import annotations

import dataclasses
import operator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..mocap.motion import Motion, channel_kind, euler_to_matrix, matrix_to_euler, rotation_about
from .channels import feature_channels
from .extraction import _resample
from .heading import _rotation_columns, heading_angles, heading_joint
from .spec import _UP, FeatureSpec

__all__ = ["motion_from_features"]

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


def _same(a: Any, b: Any) -> bool:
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
        return _resample(values, n)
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


def _parse_columns(
    template: Motion, names: list[str], representation: str
) -> tuple[list[tuple[int, int]], list[tuple[int, int, int]], dict[int, list]]:
    """Where each feature column goes: lists of (d, channel), (d_sin, d_cos, channel) and
    {joint: [d_x, d_y, d_z]}."""
    sk = template.skeleton
    index = {c: k for k, c in enumerate(template.channels)}
    direct: list[tuple[int, int]] = []
    sincos: dict[int, list] = {}
    rotvec: dict[int, list] = {}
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
    vector: ArrayLike,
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
    x = _resample(x.reshape(spec.n_frames, len(names)), n_out)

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
        theta = _resample(np.unwrap(h)[:, None], n)[:, 0]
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
