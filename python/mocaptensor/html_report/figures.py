"""Stick figures for the HTML report: joint positions, heading-aligned, downsampled, encoded.

A motion becomes a small JSON object (:func:`encode_figure`) that ``report.js`` decodes and
draws. The encoding:

* points: the joints of the skeleton (forward kinematics, :meth:`Motion.positions`) and its end
  sites, less the joints above the heading joint (a constant ``joint_Root`` above ``Hips``);
* world frame turned to Y up (a right-handed permutation when the corpus's up axis is X or Z);
* heading-aligned: turned about the vertical by minus the clip's mean heading (its initial one
  when the features use ``heading="initial"``), :func:`~mocaptensor.features.heading_angles`, so
  that every take faces the same way; moved so that the heading joint starts above the origin
  and the lowest point of the clip is on the floor (Y = 0);
* downsampled to about `fps` frames per second (every k-th frame, k = round(rate / fps); the
  heading is that of the frames kept);
* quantized: ``value = int16 * scale`` with ``scale = max |coordinate| / 32767`` (per figure;
  the error is at most ``scale / 2``, 1/65534 of the figure's extent), stored frame by frame,
  point by point, x y z, as little-endian int16, base64 text (``data``): 8 characters per point
  and frame.
"""

from __future__ import annotations

import base64
import dataclasses
from typing import Any

import numpy as np

from ..features import FeatureSpec, heading_joint
from ..features.heading import _removed_heading
from ..features.spec import _UP
from ..mocap.motion import Motion, rotation_about

__all__ = ["decode_points", "encode_figure", "figure_points"]

#: Frames per second the report keeps (each motion is downsampled by an integer step).
DEFAULT_FPS = 30.0

# old axes -> Y up, right-handed: rows are the new x, y, z in old coordinates
_TO_Y_UP = {
    0: np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]]),  # X up: (y, x, -z)
    1: np.eye(3),
    2: np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),  # Z up: (x, z, -y)
}


def _drawn(motion: Motion, spec: FeatureSpec) -> tuple[list[int], list[tuple[int, int]], int]:
    """Point indices of ``positions(end_sites=True)`` to draw, the segments between them
    (renumbered), and the heading joint's number among them."""
    sk = motion.skeleton
    top = heading_joint(motion, spec)
    above = set()
    p = sk.joints[top].parent
    while p >= 0:
        above.add(p)
        p = sk.joints[p].parent
    segs = [(i, j) for i, j in sk.segments(end_sites=True) if i not in above]
    # every point but those above: C3D markers are roots without bones, drawn as dots
    n_points = sk.n_joints + sum(len(j.end_sites) for j in sk.joints)
    keep = [k for k in range(n_points) if k not in above]
    pos = {k: n for n, k in enumerate(keep)}
    return keep, [(pos[i], pos[j]) for i, j in segs], pos[top]


def figure_points(
    motion: Motion, spec: FeatureSpec | None = None, fps: float = DEFAULT_FPS
) -> tuple[np.ndarray, list[tuple[int, int]], int, float]:
    """The points a stick figure draws, before quantization.

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional
        Supplies ``up_axis``, ``heading_joint`` and ``heading`` (default ``FeatureSpec()``).
    fps : float
        Frames per second to keep, about (an integer step of the motion's frames).

    Returns
    -------
    points : ndarray, shape (F', P, 3)
        Y up, heading-aligned, on the floor, in the file's length unit.
    segments : list of (int, int)
        Bones as pairs of point indices.
    root : int
        The heading joint's point index.
    frame_rate : float
        Frames per second of `points`.
    """
    spec = FeatureSpec() if spec is None else spec
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    step = max(1, int(round(motion.frame_rate / fps)))
    kept = motion.with_frames(motion.frames[::step], motion.frame_rate / step)
    keep, segs, root = _drawn(kept, spec)
    # forward kinematics once, for the points and the heading joint's world rotation
    rot, pos = kept.skeleton.global_transforms(kept.frames)
    joints = kept.skeleton.joints
    tips = [pos[:, i] + rot[:, i] @ e for i, j in enumerate(joints) for e in j.end_sites]
    pts = np.concatenate([pos, np.stack(tips, axis=1)], axis=1) if tips else pos
    how = "initial" if spec.heading == "initial" else "mean"
    world = rot[:, heading_joint(kept, spec)]
    theta = float(_removed_heading(kept, dataclasses.replace(spec, heading=how), world)[0])
    up = _UP[spec.up_axis]
    turn = _TO_Y_UP[up] @ rotation_about(up, np.array(-theta))
    pts = pts[:, keep]  # (F', P, 3)
    pts = (pts - pts[0, root]) @ turn.T
    pts[..., 1] -= pts[..., 1].min()
    return pts, segs, root, kept.frame_rate


def _sides(motion: Motion, keep: list[int], spec: FeatureSpec) -> list[int]:
    """Per drawn point: +1 or -1 on either side of the rest pose's lateral axis, 0 near the
    middle (the report draws the two sides' bones in two colours)."""
    rest = motion.skeleton.positions(np.zeros(motion.skeleton.n_channels), end_sites=True)[0]
    rest = rest[keep] @ _TO_Y_UP[_UP[spec.up_axis]].T
    size = np.ptp(rest, axis=0).max() + 1e-12
    lateral = rest[:, 0] - np.median(rest[:, 0])
    return [0 if abs(v) < 0.02 * size else (1 if v > 0 else -1) for v in lateral.tolist()]


def encode_figure(
    motion: Motion, spec: FeatureSpec | None = None, fps: float = DEFAULT_FPS, name: str = ""
) -> dict[str, Any]:
    """A motion as the report's stick figure (the encoding is described in the module).

    Parameters
    ----------
    motion : Motion
    spec : FeatureSpec, optional
        As in :func:`figure_points`.
    fps : float
        Frames per second to keep, about.
    name : str
        Shown above the figure.

    Returns
    -------
    dict
        ``name, fps, frames, points, root, segments`` (flat list of point index pairs),
        ``sides`` (per segment -1, 0, +1), ``scale`` and ``data`` (base64 of int16 x y z).
    """
    spec = FeatureSpec() if spec is None else spec
    pts, segs, root, rate = figure_points(motion, spec, fps)
    top = float(np.abs(pts).max()) if pts.size else 0.0
    scale = (top if top > 0 else 1.0) / 32767.0
    q = np.clip(np.rint(pts / scale), -32767, 32767).astype("<i2")
    keep, _, _ = _drawn(motion, spec)
    side = _sides(motion, keep, spec)
    return {
        "name": name,
        "fps": rate,
        "frames": int(pts.shape[0]),
        "points": int(pts.shape[1]),
        "root": int(root),
        "segments": [k for s in segs for k in s],
        "sides": [side[j] for _, j in segs],
        "scale": scale,
        "data": base64.b64encode(q.tobytes()).decode("ascii"),
    }


def decode_points(figure: dict[str, Any]) -> np.ndarray:
    """The points of an :func:`encode_figure` object, shape (frames, points, 3), as the report
    decodes them."""
    raw = np.frombuffer(base64.b64decode(figure["data"]), dtype="<i2")
    return raw.reshape(figure["frames"], figure["points"], 3) * float(figure["scale"])
