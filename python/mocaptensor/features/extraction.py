"""Feature extraction: a Motion of any length to a fixed-length vector (steps 1-7)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..mocap.motion import Motion, Skeleton, channel_kind, euler_to_matrix, rotation_about
from .alignment import _phase_shift, _reference_matrix, _xcorr_shift, dtw_warp
from .channels import _columns, naming_source
from .cycles import whole_cycles
from .heading import (
    _remove_heading,
    _removed_heading,
    _rotation_columns,
    ancestors,
    heading_joint,
)
from .rotations import _quaternion_sequence, _rotvec_sequence
from .spec import _UP, COMBINED, VELOCITY_WEIGHT, FeatureSpec, _pyramid_segments

__all__ = ["feature_matrix", "features"]


def _resample(values: np.ndarray, n: int) -> np.ndarray:
    """Linear interpolation of (F, D) rows on normalized time to (n, D)."""
    f = values.shape[0]
    if f == 1:
        return np.repeat(values, n, axis=0)
    pos = np.linspace(0.0, f - 1.0, n)
    i0 = np.minimum(np.floor(pos).astype(np.intp), f - 2)
    w = (pos - i0)[:, None]
    return values[i0] * (1.0 - w) + values[i0 + 1] * w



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

    Raises
    ------
    ValueError
        Where the motion has no features under `spec` (no channel selected, a heading joint
        without three rotations, degenerate geometry, ...); the message starts with the file
        the motion was read from (``motion.source``) where it has one.
    """
    with naming_source(motion):
        return _feature_matrix(motion, FeatureSpec() if spec is None else spec, reference)


def _feature_matrix(motion: Motion, spec: FeatureSpec, reference: np.ndarray | None) -> np.ndarray:
    """:func:`feature_matrix` itself (its errors not yet naming the file)."""
    columns = _columns(motion, spec)
    if spec.representation == "positions":
        data = _joint_positions(motion, spec, columns)
    elif spec.representation == COMBINED:
        data = _combined_data(motion, spec, columns)
    else:
        data = _angle_data(motion, spec, columns)
    _check_finite(motion, data, columns)
    is_angle = np.array([kind == "angle" for _, kind, _ in columns])
    if np.any(is_angle):
        a = np.unwrap(data[:, is_angle], axis=0)
        a -= 2.0 * np.pi * np.round(a.mean(axis=0) / (2.0 * np.pi))
        data[:, is_angle] = a
    duration = motion.duration
    if spec.cycles == "whole":  # speed normalization: whole periods of a cyclic clip
        kept = whole_cycles(data)
        duration *= (kept.shape[0] - 1) / max(data.shape[0] - 1, 1)
        data = kept
    matrix = _resample(data, spec.n_frames)
    shift = 0
    if spec.phase == "harmonic":
        shift = _phase_shift(matrix, spec, [name for name, _, _ in columns])
    if spec.representation == "sincos":
        matrix = _sincos(matrix, is_angle)
    if spec.summary is not None:  # order-free: phase alignment would only add seams
        return np.ascontiguousarray(_summary(matrix, spec, duration))
    if spec.phase == "xcorr":
        shift = _xcorr_shift(matrix, reference)
    matrix = np.roll(matrix, -shift, axis=0)
    if spec.phase == "dtw":
        matrix = dtw_warp(matrix, _reference_matrix(reference, matrix.shape), spec.dtw_band)
    return np.ascontiguousarray(matrix)


def _check_finite(motion: Motion, data: np.ndarray, columns: list) -> None:
    """Where the per-frame values `data` are not all finite, a ValueError naming the motion's
    first value that is not (frame and channel; one in a channel the features do not read does
    not count), or the feature where only the computation left float64's range: otherwise NaN
    would reach the features, or a false reason an error later."""
    bad = ~np.isfinite(data)
    if not bad.any():
        return
    raw = np.argwhere(~np.isfinite(motion.frames))
    if raw.size:
        f, c = (int(v) for v in raw[0])
        raise ValueError(f"frame {f}, channel {motion.channels[c]!r}: {motion.frames[f, c]} is "
                         "not a finite number")  # fmt: skip
    f, d = (int(v) for v in np.argwhere(bad)[0])
    raise ValueError(f"frame {f}: feature {columns[d][0]!r} is {data[f, d]} (past float64's "
                     "range)")  # fmt: skip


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



def _combined_data(motion: Motion, spec: FeatureSpec, columns: list) -> np.ndarray:
    """(F, D) values of ``representation="quaternion+positions"``: the quaternion columns as
    ``"quaternion"`` computes them, the position columns as ``"positions"`` does."""
    data = np.empty((motion.n_frames, len(columns)))
    for kind, compute in (("quaternion", _angle_data), ("joint_position", _joint_positions)):
        idx = [d for d, c in enumerate(columns) if c[1] == kind]
        data[:, idx] = compute(motion, spec, [columns[d] for d in idx])
    return data


def _unit_geometry(motion: Motion) -> Motion:
    """`motion`, or where its largest length (offset, end site, position channel) is outside
    [2^-200, 2^200] the same motion with every length times the power of two that brings it to
    [1, 2): exact, and the positions over the total bone length are unchanged (issue 14.2:
    features of skeletons scaled by 1e-300 to 1e300). ValueError for a non-finite length."""
    sk = motion.skeleton
    cols = [c for c, name in enumerate(motion.channels)
            if channel_kind(name.rsplit(".", 1)[1])[0] == "position"]  # fmt: skip
    lengths = [np.abs(j.offset) for j in sk.joints] + [np.abs(e) for j in sk.joints
                                                      for e in j.end_sites]  # fmt: skip
    big = max(float(np.max(x)) for x in [*lengths, np.abs(motion.frames[:, cols]), np.zeros(1)])
    if not np.isfinite(big):
        raise ValueError(f"positions: the skeleton's offsets or position channels are not "
                         f"finite (largest {big}): out of float64's range")  # fmt: skip
    if big == 0.0 or 2.0**-200 <= big <= 2.0**200:
        return motion
    f = float(np.ldexp(1.0, -int(np.frexp(big)[1] - 1)))
    joints = [replace(j, offset=j.offset * f, end_sites=[e * f for e in j.end_sites])
              for j in sk.joints]  # fmt: skip
    frames = motion.frames.copy()
    frames[:, cols] *= f
    return Motion(motion.channels, frames, motion.frame_rate, replace(sk, joints=joints),
                  motion.source)  # fmt: skip


def _chain_height(sk: Skeleton, pos: np.ndarray, up: int, above: set[int]) -> float:
    """The length along the bones (first frame) of the path between the joints highest and
    lowest along `up` on average over the take (head and foot, for a person on their feet),
    among the joints not `above` the heading joint (its ancestors): a height that neither the
    pose nor the bind pose's orientation changes, nor the number of joints of a hand."""
    height = pos[:, :, up].mean(axis=0)
    body = np.array([j not in above for j in range(len(sk.joints))])
    top = int(np.argmax(np.where(body, height, -np.inf)))
    bottom = int(np.argmin(np.where(body, height, np.inf)))

    def chain(j: int) -> list[int]:
        out = [j]
        while sk.joints[out[-1]].parent >= 0:
            out.append(sk.joints[out[-1]].parent)
        return out
    a, b = chain(top), chain(bottom)
    common = set(a) & set(b)
    # the joints below the meeting point, each with the bone to its parent
    edges = [j for j in a + b if j not in common and sk.joints[j].parent >= 0]
    return sum(float(np.linalg.norm(pos[0, j] - pos[0, sk.joints[j].parent])) for j in edges)


def _joint_positions(motion: Motion, spec: FeatureSpec, columns: list) -> np.ndarray:
    """(F, D) joint positions relative to the heading joint, heading removed, over body size
    (``spec.body_size``: the total bone length, or the head-to-foot chain: _chain_height).

    A skeleton without bones (every joint a root: the markers of a C3D file) is a point cloud: it
    has no orientation to take a heading from (``heading=None`` is required) and its size is the
    first frame's sum of the points' distances from their centroid (or their vertical extent)."""
    sk = motion.skeleton
    unit = _unit_geometry(motion)  # lengths near 1: no norm under- or overflows
    pos = unit.positions()
    first = pos[0]
    up = _UP[spec.up_axis]
    hj = heading_joint(motion, spec)
    above = ancestors(sk, hj)
    if len(sk.joints) == 1:
        raise ValueError("positions: a skeleton of one joint has no body to measure or place "
                         "joints in (use representation='quaternion' for its rotation)")
    if any(j.parent >= 0 for j in sk.joints):
        if spec.body_size == "height":
            size = _chain_height(sk, pos, up, above)
            what = "chain from its highest to its lowest joint has zero length"
        else:  # the bones of the body: not those that end at the heading joint or above it
            size = sum(float(np.linalg.norm(first[i] - first[j.parent]))
                       for i, j in enumerate(sk.joints)
                       if j.parent >= 0 and i not in above and i != hj)  # fmt: skip
            what = "bones have zero total length"
        if not size > 0:
            raise ValueError(f"positions: the skeleton's {what} (at float64's resolution of "
                             "its largest offset or translation)")  # fmt: skip
    else:
        if spec.heading is not None:
            raise ValueError(
                f"positions: a motion of unconnected points (markers) has no orientation to take "
                f"a heading from; use FeatureSpec(heading=None), not heading={spec.heading!r}"
            )
        if spec.body_size == "height":
            size = float(np.ptp(first[:, up]))
        else:
            size = float(np.linalg.norm(first - first.mean(axis=0), axis=1).sum())
        if not size > 0:
            raise ValueError(f"positions: the points all coincide in the first frame"
                             f"{' along ' + spec.up_axis if spec.body_size == 'height' else ''}")
    theta = _removed_heading(motion, spec)
    turn = rotation_about(_UP[spec.up_axis], -theta)  # (F, 3, 3)
    rel = pos - pos[:, hj][:, None, :]
    rel = np.einsum("fab,fjb->fja", turn, rel) / size
    return np.stack([rel[:, j, k] for _, _, (j, k) in columns], axis=1)


def _summary(matrix: np.ndarray, spec: FeatureSpec, duration: float) -> np.ndarray:
    """Rows mean, std (and VELOCITY_WEIGHT * RMS velocity per second) of an (n, D) matrix, for
    the whole clip and then every part of the temporal pyramid (frames ``round(k n / l)`` up to
    ``round((k + 1) n / l)`` of level ``l``)."""
    n = matrix.shape[0]
    rate = (n - 1) / duration if duration > 0 else 0.0  # resampled frames per second
    rows = []
    for level, k in _pyramid_segments(spec):
        part = matrix[round(k * n / level) : round((k + 1) * n / level)]
        rows += [part.mean(axis=0), part.std(axis=0)]
        if spec.summary == "stats+velocity":
            v = np.diff(part, axis=0) * rate
            rows.append(VELOCITY_WEIGHT * np.sqrt(np.mean(v**2, axis=0)))
    return np.stack(rows)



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

