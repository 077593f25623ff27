"""The heading (twist about the vertical) of a motion, and its removal (step 1)."""

from __future__ import annotations

import numpy as np

from ..mocap.motion import Motion, Skeleton, channel_kind, matrix_to_euler, rotation_about
from .rotations import _quaternion_wv
from .spec import _UP, FeatureSpec

__all__ = ["heading_angles", "heading_joint"]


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


def ancestors(skeleton: Skeleton, joint: int) -> set[int]:
    """The joints above `joint`. Those of the heading joint are no part of the body's shape (a
    root such as bandai's ``joint_Root`` on the floor: its place relative to the body is where
    the body stands)."""
    sk = skeleton
    out: set[int] = set()
    p = sk.joints[joint].parent
    while p >= 0:
        out.add(p)
        p = sk.joints[p].parent
    return out


def _world_rotations(motion: Motion, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation of `joint`'s parent (identity for a root) and local rotation of `joint`."""
    sk = motion.skeleton
    parent = np.broadcast_to(np.eye(3), (motion.n_frames, 3, 3)).copy()
    chain = []
    p = sk.joints[joint].parent
    while p >= 0:
        chain.append(p)
        p = sk.joints[p].parent
    for p in reversed(chain):  # only the joints on the way: each local rotation on its own
        parent = parent @ sk.joint_rotation(motion.frames, p)
    return parent, sk.joint_rotation(motion.frames, joint)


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


def _removed_heading(
    motion: Motion, spec: FeatureSpec, world: np.ndarray | None = None
) -> np.ndarray:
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

