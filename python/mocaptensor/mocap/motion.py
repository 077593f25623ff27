"""Skeletons, motions and forward kinematics.

A :class:`Motion` holds the channel values of a motion-capture take exactly as the file stores them
(BVH channels, or ASF/AMC degrees of freedom), in the file's units (degrees, centimetres, ...). Its
:class:`Skeleton` knows enough to place every joint in the world (:meth:`Skeleton.positions`).

Conventions
-----------
* Rotation matrices act on column vectors and are right-handed:
  ``Rx(a) = [[1, 0, 0], [0, cos a, -sin a], [0, sin a, cos a]]`` and likewise for Y and Z.
* ``Skeleton.euler == "intrinsic"`` (BVH): channels ``Zrotation Xrotation Yrotation`` give the
  local rotation ``M = Rz @ Rx @ Ry`` (the first channel is the outermost factor).
* ``Skeleton.euler == "extrinsic"`` (ASF/AMC): dofs ``rx ry rz`` give ``M = Rz @ Ry @ Rx`` (the first
  dof is applied first), and the bone's ``axis`` matrix ``C`` turns it into ``C @ M @ C.T``.
* A joint's translation from its parent is its ``offset``. Position channels either replace the
  offset on their axis (``position_channels == "replace"``, the BVH convention of MotionBuilder-style
  exporters, which also gives the right answer for the usual root ``OFFSET 0 0 0``) or are added to
  it (``"add"``, the ASF root ``position`` plus the AMC ``TX TY TZ``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Joint",
    "Motion",
    "Skeleton",
    "channel_kind",
    "euler_to_matrix",
    "matrix_to_euler",
    "rotation_about",
]

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def channel_kind(name: str) -> tuple[str, int]:
    """Classify a channel name (without its joint prefix).

    Parameters
    ----------
    name : str
        BVH name (``Xposition`` ... ``Zrotation``, any case) or ASF dof (``tx`` ... ``rz``, ``l``,
        any case).

    Returns
    -------
    kind : str
        ``"position"``, ``"rotation"`` or ``"length"`` (the ASF bone-stretch dof ``l``).
    axis : int
        0, 1 or 2 for X, Y, Z; -1 for ``"length"``.

    Raises
    ------
    ValueError
        If the name is not a known channel.
    """
    low = name.lower()
    if low in ("xposition", "yposition", "zposition"):
        return "position", _AXIS_INDEX[low[0].upper()]
    if low in ("xrotation", "yrotation", "zrotation"):
        return "rotation", _AXIS_INDEX[low[0].upper()]
    if len(low) == 2 and low[0] in "tr" and low[1] in "xyz":
        return ("position" if low[0] == "t" else "rotation"), _AXIS_INDEX[low[1].upper()]
    if low == "l":
        return "length", -1
    raise ValueError(f"unknown channel name {name!r}")


def rotation_about(axis: int, angles: np.ndarray) -> np.ndarray:
    """Elementary rotation matrices about one coordinate axis.

    Parameters
    ----------
    axis : int
        0, 1 or 2 for X, Y, Z.
    angles : ndarray, shape (...)
        Angles in radians.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    angles = np.asarray(angles, dtype=np.float64)
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros(angles.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def _axes(order: str) -> list[int]:
    try:
        return [_AXIS_INDEX[a] for a in order.upper()]
    except KeyError:
        raise ValueError(f"rotation order {order!r} must contain only X, Y, Z") from None


def euler_to_matrix(angles: np.ndarray, order: str, convention: str = "intrinsic") -> np.ndarray:
    """Rotation matrices from Euler angles.

    Parameters
    ----------
    angles : ndarray, shape (..., k)
        Angles in radians, one per letter of `order` (k may be 0 to 3; repeated axes are allowed).
    order : str
        Axes in channel order, e.g. ``"ZXY"``.
    convention : {"intrinsic", "extrinsic"}
        ``"intrinsic"``: ``M = R[order[0]] @ R[order[1]] @ ...`` (BVH);
        ``"extrinsic"``: ``M = ... @ R[order[1]] @ R[order[0]]`` (ASF/AMC).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    angles = np.asarray(angles, dtype=np.float64)
    axes = _axes(order)
    if angles.shape[-1:] != (len(axes),):
        raise ValueError(f"angles: last dimension must be {len(axes)} for order {order!r}")
    if convention not in ("intrinsic", "extrinsic"):
        raise ValueError(f"convention must be 'intrinsic' or 'extrinsic', got {convention!r}")
    out = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for k, axis in enumerate(axes):
        r = rotation_about(axis, angles[..., k])
        out = out @ r if convention == "intrinsic" else r @ out
    return out


def matrix_to_euler(matrix: np.ndarray, order: str, convention: str = "intrinsic") -> np.ndarray:
    """Euler angles of rotation matrices (inverse of :func:`euler_to_matrix`).

    Parameters
    ----------
    matrix : ndarray, shape (..., 3, 3)
        Rotation matrices.
    order : str
        Three distinct axes, e.g. ``"ZXY"``.
    convention : {"intrinsic", "extrinsic"}
        As in :func:`euler_to_matrix`.

    Returns
    -------
    ndarray, shape (..., 3)
        Angles in radians; the middle angle lies in [-pi/2, pi/2], the others in (-pi, pi]. At
        gimbal lock (middle angle +-pi/2) the last intrinsic angle is set to 0.
    """
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"matrix: expected shape (..., 3, 3), got {m.shape}")
    if convention == "extrinsic":
        return matrix_to_euler(m, order[::-1], "intrinsic")[..., ::-1].copy()
    if convention != "intrinsic":
        raise ValueError(f"convention must be 'intrinsic' or 'extrinsic', got {convention!r}")
    a, b, c = _axes(order)
    if len({a, b, c}) != 3:
        raise ValueError(f"order {order!r} must name three distinct axes")
    # s = +1 for the even permutations XYZ, YZX, ZXY; M = Ra(alpha) Rb(beta) Rc(gamma).
    s = 1.0 if (b - a) % 3 == 1 else -1.0
    sin_beta = np.clip(s * m[..., a, c], -1.0, 1.0)
    cos_beta = np.hypot(m[..., a, a], m[..., a, b])
    beta = np.arctan2(sin_beta, cos_beta)
    alpha = np.arctan2(-s * m[..., b, c], m[..., c, c])
    gamma = np.arctan2(-s * m[..., a, b], m[..., a, a])
    locked = cos_beta < 1e-12
    if np.any(locked):
        # With cos(beta) = 0 only alpha +- gamma is defined; put it all in alpha.
        alpha = np.where(locked, np.arctan2(s * m[..., c, b], m[..., b, b]), alpha)
        gamma = np.where(locked, 0.0, gamma)
    return np.stack([alpha, beta, gamma], axis=-1)


@dataclass
class Joint:
    """One joint of a :class:`Skeleton`.

    Attributes
    ----------
    name : str
        Joint (BVH) or bone (ASF) name, unique in the skeleton.
    parent : int
        Index of the parent joint, -1 for a root. Parents come before their children.
    offset : ndarray, shape (3,)
        Translation from the parent joint in the parent's frame at rest (BVH ``OFFSET``; for ASF the
        parent bone's ``direction * length``, or the root ``position``).
    channels : list of str
        Channel names in file order, without the joint prefix (``"Zrotation"``, ``"rx"``, ``"TX"``).
    end_sites : list of ndarray, shape (3,)
        Offsets of end points hanging off this joint (BVH ``End Site``; tip of a leaf ASF bone).
    axis : ndarray, shape (3, 3), optional
        ASF bone axis matrix ``C``: the local rotation is ``C @ M @ C.T``. None means identity.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    end_sites: list[np.ndarray] = field(default_factory=list)
    axis: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.offset = np.asarray(self.offset, dtype=np.float64).reshape(3)
        self.end_sites = [np.asarray(e, dtype=np.float64).reshape(3) for e in self.end_sites]
        if self.axis is not None:
            self.axis = np.asarray(self.axis, dtype=np.float64).reshape(3, 3)
        for c in self.channels:
            channel_kind(c)

    @property
    def rotation_order(self) -> str:
        """Axes of the rotation channels in file order, e.g. ``"ZXY"`` (may be shorter than 3)."""
        return "".join(
            "XYZ"[axis] for kind, axis in map(channel_kind, self.channels) if kind == "rotation"
        )


@dataclass
class Skeleton:
    """A joint hierarchy with the conventions needed for forward kinematics.

    Attributes
    ----------
    joints : list of Joint
        In file order; every parent precedes its children. The channels of the motion are the
        joints' channels concatenated in this order.
    euler : {"intrinsic", "extrinsic"}
        How rotation channels compose (see :func:`euler_to_matrix`): BVH is intrinsic, ASF
        extrinsic.
    position_channels : {"replace", "add"}
        Whether position channels replace the offset on their axis (BVH) or add to it (ASF root).
    angle_unit : {"deg", "rad"}
        Unit of the rotation channel values.
    """

    joints: list[Joint]
    euler: str = "intrinsic"
    position_channels: str = "replace"
    angle_unit: str = "deg"

    def __post_init__(self) -> None:
        if not self.joints:
            raise ValueError("skeleton: at least one joint is required")
        if self.euler not in ("intrinsic", "extrinsic"):
            raise ValueError(f"euler must be 'intrinsic' or 'extrinsic', got {self.euler!r}")
        if self.position_channels not in ("replace", "add"):
            raise ValueError(
                f"position_channels must be 'replace' or 'add', got {self.position_channels!r}"
            )
        if self.angle_unit not in ("deg", "rad"):
            raise ValueError(f"angle_unit must be 'deg' or 'rad', got {self.angle_unit!r}")
        names = set()
        for i, joint in enumerate(self.joints):
            if joint.name in names:
                raise ValueError(f"skeleton: duplicate joint name {joint.name!r}")
            names.add(joint.name)
            if not -1 <= joint.parent < i:
                raise ValueError(
                    f"skeleton: joint {joint.name!r} (index {i}) has parent {joint.parent}; "
                    "parents must precede their children"
                )
        self._index = {j.name: i for i, j in enumerate(self.joints)}
        self._children: list[list[int]] = [[] for _ in self.joints]  # index -1: the roots
        self._children.append([])
        for i, joint in enumerate(self.joints):
            self._children[joint.parent].append(i)
        starts = np.cumsum([0] + [len(j.channels) for j in self.joints])
        self._slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(starts)]

    # ----------------------------------------------------------------------------- structure
    @property
    def n_joints(self) -> int:
        """Number of joints J (end sites not counted)."""
        return len(self.joints)

    @property
    def joint_names(self) -> list[str]:
        """Joint names in skeleton order."""
        return [j.name for j in self.joints]

    @property
    def channel_names(self) -> list[str]:
        """Full channel names ``"<joint>.<channel>"`` in motion column order."""
        return [f"{j.name}.{c}" for j in self.joints for c in j.channels]

    @property
    def n_channels(self) -> int:
        """Number of channels C (columns of a motion's frames)."""
        return self._slices[-1].stop

    def index(self, name: str) -> int:
        """Index of the joint called `name` (ValueError if absent)."""
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(f"skeleton has no joint {name!r}") from None

    def channel_slice(self, joint: int) -> slice:
        """Columns of the motion frames that hold joint `joint`'s channels."""
        return self._slices[joint]

    def children(self, joint: int) -> list[int]:
        """Indices of the direct children of joint `joint` (of -1: the roots), in joint order."""
        # A table made once: walking a 10,000-joint chain asked this 10,000 times (issue 14).
        if -1 <= joint < self.n_joints:
            return list(self._children[joint])
        return []

    def segments(self, end_sites: bool = False) -> list[tuple[int, int]]:
        """Point index pairs to draw as bones.

        Parameters
        ----------
        end_sites : bool
            Whether to include the segments to end sites, numbered as in
            ``positions(..., end_sites=True)`` (after the J joints, in joint order).

        Returns
        -------
        list of (int, int)
        """
        segs = [(j.parent, i) for i, j in enumerate(self.joints) if j.parent >= 0]
        if end_sites:
            k = self.n_joints
            for i, j in enumerate(self.joints):
                for _ in j.end_sites:
                    segs.append((i, k))
                    k += 1
        return segs

    # ------------------------------------------------------------------------------ kinematics
    def _check_frames(self, frames: np.ndarray) -> np.ndarray:
        frames = np.asarray(frames, dtype=np.float64)
        if frames.ndim == 1:
            frames = frames[None, :]
        if frames.ndim != 2 or frames.shape[1] != self.n_channels:
            raise ValueError(
                f"frames: expected shape (F, {self.n_channels}), got {np.shape(frames)}"
            )
        return frames

    def local_rotations(self, frames: np.ndarray) -> np.ndarray:
        """Local rotation of every joint relative to its parent.

        Parameters
        ----------
        frames : ndarray, shape (F, C)
            Channel values in file units.

        Returns
        -------
        ndarray, shape (F, J, 3, 3)
        """
        frames = self._check_frames(frames)
        out = np.empty((frames.shape[0], self.n_joints, 3, 3))
        for i in range(self.n_joints):
            out[:, i] = self._local_rotation(frames, i)
        return out

    def joint_rotation(self, frames: np.ndarray, joint: int) -> np.ndarray:
        """Local rotation of one joint, shape (F, 3, 3): ``local_rotations(frames)[:, joint]``
        without the other joints' work."""
        if not (isinstance(joint, (int, np.integer)) and 0 <= joint < self.n_joints):
            raise ValueError(f"joint: expected an index in [0, {self.n_joints}), got {joint!r}")
        return self._local_rotation(self._check_frames(frames), int(joint))

    def _local_rotation(self, frames: np.ndarray, i: int) -> np.ndarray:
        joint = self.joints[i]
        scale = np.pi / 180.0 if self.angle_unit == "deg" else 1.0
        cols = [
            self._slices[i].start + k
            for k, c in enumerate(joint.channels)
            if channel_kind(c)[0] == "rotation"
        ]
        r = euler_to_matrix(frames[:, cols] * scale, joint.rotation_order, self.euler)
        if joint.axis is not None:
            r = joint.axis @ r @ joint.axis.T
        return r

    def local_translations(self, frames: np.ndarray) -> np.ndarray:
        """Translation of every joint from its parent, in the parent's frame.

        Parameters
        ----------
        frames : ndarray, shape (F, C)

        Returns
        -------
        ndarray, shape (F, J, 3)
            The offsets with the position channels applied (``length`` dofs are ignored).
        """
        frames = self._check_frames(frames)
        out = np.empty((frames.shape[0], self.n_joints, 3))
        for i, joint in enumerate(self.joints):
            out[:, i] = joint.offset
            for k, c in enumerate(joint.channels):
                kind, axis = channel_kind(c)
                if kind == "position":
                    value = frames[:, self._slices[i].start + k]
                    if self.position_channels == "replace":
                        out[:, i, axis] = value
                    else:
                        out[:, i, axis] += value
        return out

    def global_transforms(self, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation and position of every joint.

        Parameters
        ----------
        frames : ndarray, shape (F, C)

        Returns
        -------
        rotations : ndarray, shape (F, J, 3, 3)
            ``G[j] = G[parent] @ L[j]``.
        positions : ndarray, shape (F, J, 3)
            ``p[j] = p[parent] + G[parent] @ t[j]``.
        """
        local_r = self.local_rotations(frames)
        local_t = self.local_translations(frames)
        rot = np.empty_like(local_r)
        pos = np.empty_like(local_t)
        for i, joint in enumerate(self.joints):
            p = joint.parent
            if p < 0:
                rot[:, i] = local_r[:, i]
                pos[:, i] = local_t[:, i]
            else:
                rot[:, i] = rot[:, p] @ local_r[:, i]
                pos[:, i] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], local_t[:, i])
        return rot, pos

    def positions(self, frames: np.ndarray, end_sites: bool = False) -> np.ndarray:
        """World positions of the joints (forward kinematics).

        Parameters
        ----------
        frames : ndarray, shape (F, C) or (C,)
            Channel values in file units.
        end_sites : bool
            Append the end sites after the J joints, in joint order.

        Returns
        -------
        ndarray, shape (F, J, 3) or (F, J + E, 3)
            In the file's length unit.
        """
        rot, pos = self.global_transforms(frames)
        if not end_sites:
            return pos
        extra = [pos[:, i] + rot[:, i] @ e for i, j in enumerate(self.joints) for e in j.end_sites]
        if not extra:
            return pos
        return np.concatenate([pos, np.stack(extra, axis=1)], axis=1)


@dataclass
class Motion:
    """A motion-capture take.

    Attributes
    ----------
    channels : list of str
        Column names ``"<joint>.<channel>"``, e.g. ``"Hips.Zrotation"`` or ``"lfemur.rx"``;
        equal to ``skeleton.channel_names``.
    frames : ndarray, shape (F, C), float64
        Channel values as the file stores them (degrees, file length unit).
    frame_rate : float
        Frames per second.
    skeleton : Skeleton
    source : str or None
        File the take was read from.
    """

    channels: list[str]
    frames: np.ndarray
    frame_rate: float
    skeleton: Skeleton
    source: str | None = None

    def __post_init__(self) -> None:
        self.channels = list(self.channels)
        self.frames = np.ascontiguousarray(self.frames, dtype=np.float64)
        if self.frames.ndim != 2 or self.frames.shape[1] != len(self.channels):
            raise ValueError(
                f"frames: expected shape (F, {len(self.channels)}), got {self.frames.shape}"
            )
        if self.channels != self.skeleton.channel_names:
            raise ValueError("channels must equal skeleton.channel_names")
        if not (np.isfinite(self.frame_rate) and self.frame_rate > 0):
            raise ValueError(f"frame_rate must be positive, got {self.frame_rate}")
        self.frame_rate = float(self.frame_rate)

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return self.frames.shape[0]

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.n_frames - 1) / self.frame_rate

    def channel_index(self, name: str) -> int:
        """Column of channel `name` (ValueError if absent)."""
        try:
            return self.channels.index(name)
        except ValueError:
            raise ValueError(f"motion has no channel {name!r}") from None

    def positions(self, end_sites: bool = False) -> np.ndarray:
        """World joint positions, shape (F, J, 3) (see :meth:`Skeleton.positions`)."""
        return self.skeleton.positions(self.frames, end_sites=end_sites)

    def with_frames(self, frames: np.ndarray, frame_rate: float | None = None) -> Motion:
        """A copy with other frames (same skeleton and channels)."""
        return Motion(
            self.channels,
            np.array(frames, dtype=np.float64),
            self.frame_rate if frame_rate is None else frame_rate,
            self.skeleton,
            self.source,
        )
