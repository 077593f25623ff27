"""Reading Acclaim ASF skeletons and AMC motions (CMU and HDM05 flavour).

Files are read as Latin-1 (HDM05 comment lines hold the byte 0xFC). The skeleton follows the ASF
conventions: a bone's local rotation is ``C @ M @ C.T`` with ``C`` from its ``axis`` line and ``M``
from its dofs, both as extrinsic rotations in the order written (``rx ry rz`` gives
``M = Rz @ Ry @ Rx``); each bone starts at the end of its parent and points along
``direction * length`` at rest. Lengths are kept in the file's unit (``:units length`` is not
applied). Malformed input raises ``ValueError("<file>:<line>: ...")``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .motion import Joint, Motion, Skeleton, channel_kind, euler_to_matrix
from .text import INTEGER, RowBuffer, fast_numbers, parse_numbers, read_lines

__all__ = ["read_amc", "read_asf", "read_asf_amc"]


@dataclass
class _Bone:
    name: str
    line: int
    direction: np.ndarray | None = None
    length: float | None = None
    axis: np.ndarray | None = None
    axis_order: str = "XYZ"
    dof: list[str] = field(default_factory=list)


_ROOT_CHANNELS = ("TX", "TY", "TZ", "RX", "RY", "RZ")


def _floats(where: str, n: int, parts: list[str], count: int, what: str) -> np.ndarray:
    if len(parts) < count:
        raise ValueError(f"{where}:{n}: {what} needs {count} numbers, got {len(parts)}")
    return np.array(parse_numbers(parts[:count], f"{where}:{n}", what))


def _tip(bone: _Bone) -> np.ndarray:
    assert bone.direction is not None and bone.length is not None  # checked at the bone's 'end'
    return bone.direction * bone.length


def _axis_order(where: str, n: int, text: str) -> str:
    order = text.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"{where}:{n}: axis order must be a permutation of XYZ, got {text!r}")
    return order


def read_asf(path: str | os.PathLike[str], max_bytes: int | None = None) -> Skeleton:
    """Read an ASF skeleton.

    Parameters
    ----------
    path : str or path-like
        A regular file (see :func:`mocaptensor.mocap.text.open_checked`), read as Latin-1.
    max_bytes : int, optional
        Size cap; default ``$MOCAPTENSOR_MAX_FILE_BYTES`` or 256 MiB.

    Returns
    -------
    Skeleton
        Joints ``root`` then the bones in depth-first order of ``:hierarchy`` (children in the
        order listed). Root channels are its ``order`` tokens (``TX TY TZ RX RY RZ``), bone channels
        its ``dof`` tokens (``rx``, ``ry``, ``rz``, ``tx``, ...). Leaf bones carry their tip as
        an end site. ``euler="extrinsic"``, ``position_channels="add"``, ``angle_unit`` from
        ``:units angle`` (default degrees).

    Raises
    ------
    ValueError
        ``"<file>:<line>: ..."`` for malformed input: among others numbers outside the strict
        grammar of :func:`~mocaptensor.mocap.text.parse_number` or not finite (length,
        direction, axis, root position and orientation), repeated root channels or dofs, a root
        ``order`` other than translations and rotations.
    OSError
        If the file cannot be opened.
    """
    where = os.fspath(path)
    last = 1
    section = None
    angle_unit = "deg"
    root_order: list[str] = []
    root_axis = "XYZ"
    root_position = np.zeros(3)
    root_orientation = np.zeros(3)
    bones: dict[str, _Bone] = {}
    bone: _Bone | None = None
    children: dict[str, list[str]] = {}
    child_line: dict[str, int] = {}
    hierarchy_open = False
    for n, raw in read_lines(path, "latin-1", max_bytes):
        last = n
        parts = raw.split()
        if not parts or parts[0].startswith("#"):
            continue
        key = parts[0].lower()
        if key.startswith(":"):
            if bone is not None:
                raise ValueError(f"{where}:{n}: bone {bone.name!r} lacks 'end'")
            section = key
            parts = parts[1:]
            if not parts:
                continue
            key = parts[0].lower()
        if section == ":units":
            if key == "angle" and len(parts) > 1:
                unit = parts[1].lower()
                if unit not in ("deg", "rad"):
                    raise ValueError(f"{where}:{n}: angle unit must be deg or rad, got {unit!r}")
                angle_unit = unit
        elif section == ":root":
            if key == "order":
                root_order = parts[1:]
                for k, tok in enumerate(root_order):
                    if tok.upper() not in _ROOT_CHANNELS:
                        raise ValueError(f"{where}:{n}: unknown root channel {tok!r}")
                    if tok.upper() in (t.upper() for t in root_order[:k]):
                        raise ValueError(f"{where}:{n}: root channel {tok!r} repeated")
            elif key == "axis":
                if len(parts) != 2:
                    raise ValueError(f"{where}:{n}: root axis needs one order token")
                root_axis = _axis_order(where, n, parts[1])
            elif key == "position":
                root_position = _floats(where, n, parts[1:], 3, "root position")
            elif key == "orientation":
                root_orientation = _floats(where, n, parts[1:], 3, "root orientation")
        elif section == ":bonedata":
            if key == "begin":
                if bone is not None:
                    raise ValueError(f"{where}:{n}: 'begin' inside bone {bone.name!r}")
                bone = _Bone(name="", line=n)
            elif bone is None:
                raise ValueError(f"{where}:{n}: {parts[0]!r} outside a begin/end block")
            elif key == "end":
                for attr in ("direction", "length", "axis"):
                    if getattr(bone, attr) is None or not bone.name:
                        missing = attr if bone.name else "name"
                        raise ValueError(
                            f"{where}:{n}: bone starting at line {bone.line} lacks {missing!r}"
                        )
                if bone.name in bones or bone.name == "root":
                    raise ValueError(f"{where}:{n}: bone name {bone.name!r} is used twice")
                bones[bone.name] = bone
                bone = None
            elif key == "name":
                if len(parts) != 2:
                    raise ValueError(f"{where}:{n}: 'name' needs one token")
                bone.name = parts[1]
            elif key == "direction":
                bone.direction = _floats(where, n, parts[1:], 3, "direction")
            elif key == "length":
                bone.length = float(_floats(where, n, parts[1:], 1, "length")[0])
            elif key == "axis":
                bone.axis = _floats(where, n, parts[1:], 3, "axis")
                if len(parts) != 5:
                    raise ValueError(f"{where}:{n}: axis needs three angles and an order")
                bone.axis_order = _axis_order(where, n, parts[4])
            elif key == "dof":
                for k, tok in enumerate(parts[1:]):
                    try:
                        channel_kind(tok)
                    except ValueError:
                        raise ValueError(f"{where}:{n}: unknown dof {tok!r}") from None
                    if tok.lower() in (t.lower() for t in parts[1 : k + 1]):
                        raise ValueError(f"{where}:{n}: dof {tok!r} repeated")
                bone.dof = parts[1:]
            elif key in ("limits", "id", "bodymass", "cofmass") or key.startswith("("):
                pass
            else:
                raise ValueError(f"{where}:{n}: unknown bone keyword {parts[0]!r}")
        elif section == ":hierarchy":
            if key == "begin":
                hierarchy_open = True
            elif key == "end":
                hierarchy_open = False
            elif not hierarchy_open:
                raise ValueError(f"{where}:{n}: hierarchy line outside begin/end")
            else:
                parent = parts[0]
                for child in parts[1:]:
                    if child in child_line:
                        raise ValueError(
                            f"{where}:{n}: bone {child!r} already has a parent "
                            f"(line {child_line[child]})"
                        )
                    child_line[child] = n
                    children.setdefault(parent, []).append(child)
                if parent != "root" and parent not in bones:
                    raise ValueError(f"{where}:{n}: unknown bone {parent!r} in hierarchy")
                for child in parts[1:]:
                    if child not in bones:
                        raise ValueError(f"{where}:{n}: unknown bone {child!r} in hierarchy")
    if bone is not None:
        raise ValueError(f"{where}:{last}: bone {bone.name!r} lacks 'end'")
    if not root_order:
        raise ValueError(f"{where}:{last}: no ':root' section with an 'order' line")

    scale = np.pi / 180.0 if angle_unit == "deg" else 1.0
    joints = [
        Joint(
            name="root",
            parent=-1,
            offset=root_position,
            channels=[c.upper() for c in root_order],
            axis=euler_to_matrix(root_orientation * scale, root_axis, "extrinsic"),
        )
    ]
    # Iterative DFS; a bone's offset is its parent bone's direction * length.
    stack = [(c, 0) for c in reversed(children.get("root", []))]
    while stack:
        name, parent_index = stack.pop()
        b = bones[name]
        p = joints[parent_index]
        offset = np.zeros(3) if parent_index == 0 else _tip(bones[p.name])
        kids = children.get(name, [])
        assert b.axis is not None  # checked at the bone's 'end'
        joints.append(
            Joint(
                name=name,
                parent=parent_index,
                offset=offset,
                channels=list(b.dof),
                end_sites=[] if kids else [_tip(b)],
                axis=euler_to_matrix(b.axis * scale, b.axis_order, "extrinsic"),
            )
        )
        index = len(joints) - 1
        stack.extend((c, index) for c in reversed(kids))
    unreached = sorted(set(bones) - {j.name for j in joints})
    if unreached:
        raise ValueError(
            f"{where}:{bones[unreached[0]].line}: bones not reachable from root: "
            f"{', '.join(unreached)}"
        )
    return Skeleton(joints, euler="extrinsic", position_channels="add", angle_unit=angle_unit)


def read_amc(
    path: str | os.PathLike[str],
    skeleton: Skeleton,
    frame_rate: float = 120.0,
    max_bytes: int | None = None,
) -> Motion:
    """Read an AMC motion for a skeleton from :func:`read_asf`.

    Parameters
    ----------
    path : str or path-like
    skeleton : Skeleton
    frame_rate : float
        AMC files do not store it; CMU and HDM05 record at 120 Hz.
    max_bytes : int, optional
        Size cap; default ``$MOCAPTENSOR_MAX_FILE_BYTES`` or 256 MiB. The file is streamed, so
        memory follows its real size.

    Returns
    -------
    Motion
        ``frames`` of shape (F, C) in skeleton channel order (``root.TX`` ... then each bone's
        dofs), whatever order the bone lines come in. ``:DEGREES``/``:RADIANS`` override the
        skeleton's angle unit.

    Raises
    ------
    ValueError
        ``"<file>:<line>: ..."`` for unknown bones, wrong value counts, bad or non-finite
        numbers, bones missing from a frame, data before the first frame number, or frame
        numbers (ASCII digits) that do not count up by one from the first.
    OSError
        If the file cannot be opened.
    """
    if not (math.isfinite(frame_rate) and frame_rate > 0):
        raise ValueError(f"frame_rate: expected a positive finite number, got {frame_rate!r}")
    where = os.fspath(path)
    slices = {j.name: skeleton.channel_slice(i) for i, j in enumerate(skeleton.joints)}
    required = [j.name for j in skeleton.joints if j.channels]
    n_channels = skeleton.n_channels
    rows = RowBuffer(n_channels)
    header_line = 0
    number = 0
    row: list[str] | None = None  # the value tokens of the frame being read, in channel order
    seen: dict[str, int] = {}  # bone -> line in this frame
    angle_unit = skeleton.angle_unit
    last = 1

    def close_frame() -> None:
        if row is None:
            return
        if len(seen) != len(required):
            missing = [b for b in required if b not in seen]
            raise ValueError(
                f"{where}:{header_line}: frame {rows.n_rows} lacks {', '.join(missing)}"
            )
        # One number parse and one array write a frame; the strict parse (for the message) in
        # file order only when the fast one fails.
        values = fast_numbers(row)
        if values is None:
            values = [0.0] * n_channels
            for bone, line in sorted(seen.items(), key=lambda item: item[1]):
                sl = slices[bone]
                values[sl] = parse_numbers(row[sl], f"{where}:{line}", f"bone {bone!r}")
        rows.new_row()[:] = values

    for n, raw in read_lines(path, "latin-1", max_bytes):
        last = n
        parts = raw.split()
        if not parts or parts[0].startswith("#"):
            continue
        head = parts[0]
        if head.startswith(":"):
            if head.upper() == ":DEGREES":
                angle_unit = "deg"
            elif head.upper() == ":RADIANS":
                angle_unit = "rad"
            continue
        if len(parts) == 1 and INTEGER.fullmatch(head) and head[0] not in "+-":
            close_frame()
            if row is not None and int(head) != number + 1:
                raise ValueError(
                    f"{where}:{n}: frame number {head} follows {number} (expected {number + 1})"
                )
            number = int(head)
            row = [""] * n_channels
            header_line = n
            seen = {}
            continue
        if row is None:
            raise ValueError(f"{where}:{n}: {head!r} before the first frame number")
        sl = slices.get(head)
        if sl is None:
            raise ValueError(f"{where}:{n}: unknown bone {head!r}")
        if head in seen:
            raise ValueError(f"{where}:{n}: bone {head!r} appears twice in one frame")
        seen[head] = n
        if len(parts) - 1 != sl.stop - sl.start:
            raise ValueError(
                f"{where}:{n}: bone {head!r} expects {sl.stop - sl.start} values, "
                f"got {len(parts) - 1}"
            )
        row[sl] = parts[1:]
    close_frame()
    if rows.n_rows == 0:
        raise ValueError(f"{where}:{last}: no frames")
    if angle_unit != skeleton.angle_unit:
        skeleton = Skeleton(skeleton.joints, skeleton.euler, skeleton.position_channels, angle_unit)
    return Motion(skeleton.channel_names, rows.array(), frame_rate, skeleton, where)


def read_asf_amc(
    asf_path: str | os.PathLike[str],
    amc_path: str | os.PathLike[str],
    frame_rate: float = 120.0,
    max_bytes: int | None = None,
) -> Motion:
    """Read an ASF skeleton and an AMC motion of it.

    Parameters
    ----------
    asf_path, amc_path : str or path-like
    frame_rate : float
        Frames per second (not stored in AMC files); 120 for CMU and HDM05.
    max_bytes : int, optional
        Size cap of each file; see :func:`read_amc`.

    Returns
    -------
    Motion
        See :func:`read_asf` and :func:`read_amc`. Channels are named ``root.TX`` ...
        ``root.RZ`` and ``<bone>.<dof>`` (``lfemur.rx``).
    """
    return read_amc(amc_path, read_asf(asf_path, max_bytes), frame_rate, max_bytes)
