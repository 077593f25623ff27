"""Reading and writing Biovision Hierarchy (BVH) files.

The reader accepts any channel and rotation order, ``End Site`` blocks (also ``End Site <name>``
and ``End Site4``), several roots, any nesting depth, CRLF or CR line ends, tabs and runs of
spaces. It streams the file (:mod:`.text`), so memory follows the file's real size. Malformed
input raises ``ValueError("<file>:<line>: ...")``.
"""

from __future__ import annotations

import math
import os
import re
from collections import deque
from collections.abc import Generator, Iterator
from pathlib import Path

import numpy as np

from .motion import Joint, Motion, Skeleton, channel_kind
from .text import RowBuffer, fast_numbers, parse_int, parse_number, parse_numbers, read_lines

__all__ = ["read_bvh", "write_bvh"]

_BVH_CHANNELS = {
    "xposition": "Xposition",
    "yposition": "Yposition",
    "zposition": "Zposition",
    "xrotation": "Xrotation",
    "yrotation": "Yrotation",
    "zrotation": "Zrotation",
}


class _Tokens:
    """Whitespace tokens of the HIERARCHY section, streamed line by line up to the MOTION line."""

    def __init__(self, where: str, lines: Iterator[tuple[int, str]]) -> None:
        self.where = where
        self.lines = lines
        self.queue: deque[str] = deque()
        self.line = 0  # the line of the tokens in the queue (and of the token just taken)
        self.motion_line: int | None = None

    def error(self, message: str) -> ValueError:
        return ValueError(f"{self.where}:{max(self.line, 1)}: {message}")

    def _fill(self) -> bool:
        while not self.queue:
            if self.motion_line is not None:
                return False
            item = next(self.lines, None)
            if item is None:
                raise self.error("no MOTION section")
            self.line, text = item
            if text.strip().upper() == "MOTION":
                self.motion_line = self.line
                return False
            self.queue.extend(text.split())
        return True

    def peek(self) -> str | None:
        return self.queue[0] if self._fill() else None

    def next(self, what: str) -> str:
        if not self._fill():
            raise self.error(f"unexpected end of HIERARCHY, expected {what}")
        return self.queue.popleft()

    def expect(self, word: str) -> None:
        tok = self.next(repr(word))
        if tok.upper() != word.upper():
            raise self.error(f"expected {word!r}, got {tok!r}")

    def offset(self, what: str) -> np.ndarray:
        return np.array([parse_number(self.next(what), self.here(), what) for _ in range(3)])

    def here(self) -> str:
        return f"{self.where}:{self.line}"


# ``End Site``, ``End Site <name>`` (some exporters name the tip) and ``End Site4`` (numbered).
_SITE = re.compile(r"site[0-9]*", re.IGNORECASE)


def _parse_hierarchy(tokens: _Tokens) -> list[Joint]:
    """Joints in file (depth-first) order; an explicit stack, so any depth parses."""
    tokens.expect("HIERARCHY")
    joints: list[Joint] = []
    seen: dict[str, int] = {}
    while (top := tokens.peek()) is not None:
        if top.upper() != "ROOT":
            raise tokens.error(f"expected 'ROOT' or 'MOTION', got {top!r}")
        tokens.next("'ROOT'")
        name = tokens.next("root name")
        tokens.expect("{")
        joints.append(Joint(name=name, parent=-1, offset=np.zeros(3)))
        stack = [(len(joints) - 1, False)]  # (joint index, has an OFFSET)
        while stack:
            index, have_offset = stack[-1]
            joint = joints[index]
            name = joint.name
            tok = tokens.next("'}'")
            key = tok.upper()
            if key == "OFFSET":
                joint.offset = tokens.offset(f"OFFSET of {name}")
                stack[-1] = (index, True)
            elif key == "CHANNELS":
                count = parse_int(tokens.next("channel count"), tokens.here(), "channel count")
                if count < 0:
                    raise tokens.error(f"negative channel count {count}")
                channels: list[str] = []
                for _ in range(count):
                    ch = tokens.next("channel name")
                    canonical = _BVH_CHANNELS.get(ch.lower())
                    if canonical is None:
                        raise tokens.error(f"unknown channel {ch!r} of joint {name!r}")
                    if canonical in channels:
                        raise tokens.error(f"channel {ch!r} repeated in joint {name!r}")
                    channels.append(canonical)
                joint.channels = channels
            elif key == "JOINT":
                child = tokens.next("joint name")
                tokens.expect("{")
                joints.append(Joint(name=child, parent=index, offset=np.zeros(3)))
                stack.append((len(joints) - 1, False))
            elif key == "END":
                site = tokens.next("'Site'")
                if _SITE.fullmatch(site) is None:
                    raise tokens.error(f"expected 'Site', got {site!r}")
                if tokens.next("'{'") != "{":  # a name: End Site <name>
                    tokens.expect("{")
                tokens.expect("OFFSET")
                joint.end_sites.append(tokens.offset(f"End Site OFFSET of {name}"))
                tokens.expect("}")
            elif key == "}":
                if not have_offset:
                    raise tokens.error(f"joint {name!r} has no OFFSET")
                if name in seen:
                    raise tokens.error(f"joint name {name!r} is used twice")
                seen[name] = index
                stack.pop()
            else:
                raise tokens.error(f"unexpected {tok!r} in joint {name!r}")
    if not joints:
        raise tokens.error("no ROOT before MOTION")
    return joints


def read_bvh(path: str | os.PathLike[str], max_bytes: int | None = None) -> Motion:
    """Read a BVH file.

    The file is streamed: memory follows its real size, never the ``Frames:`` it declares.

    Parameters
    ----------
    path : str or path-like
        A regular file (see :func:`mocaptensor.mocap.text.open_checked`), UTF-8 (with or without
        a BOM) or else Latin-1.
    max_bytes : int, optional
        Size cap; default ``$MOCAPTENSOR_MAX_FILE_BYTES`` or 256 MiB.

    Returns
    -------
    Motion
        ``frames`` of shape (F, C) with the file's values (degrees, file length unit), channels
        named ``"<joint>.<channel>"`` in file order, ``frame_rate = 1 / Frame Time``, and an
        intrinsic-Euler skeleton whose position channels replace the offsets.

    Raises
    ------
    ValueError
        ``"<file>:<line>: <what is wrong>"`` for malformed input: bad syntax, a number outside the
        strict grammar of :func:`~mocaptensor.mocap.text.parse_number`, non-finite offsets or
        values, ``Frames:`` below 1 or not the number of frame lines, a line over 1 Mi characters;
        ``"<file>: ..."`` for a file that is not regular or is over the size cap.
    OSError
        If the file cannot be opened.
    """
    try:
        return _read_bvh(path, "utf-8-sig", max_bytes)
    except UnicodeDecodeError:
        return _read_bvh(path, "latin-1", max_bytes)


def _read_bvh(path: str | os.PathLike[str], encoding: str, max_bytes: int | None) -> Motion:
    where = os.fspath(path)
    lines = read_lines(path, encoding, max_bytes)
    try:
        return _parse_bvh(where, lines)
    finally:
        lines.close()


def _parse_bvh(where: str, lines: Generator[tuple[int, str], None, None]) -> Motion:
    tokens = _Tokens(where, lines)
    joints = _parse_hierarchy(tokens)
    skeleton = Skeleton(joints, euler="intrinsic", position_channels="replace", angle_unit="deg")
    n_channels = skeleton.n_channels
    last = tokens.motion_line or tokens.line
    if n_channels == 0:
        raise ValueError(f"{where}:{last}: the HIERARCHY declares no channels")

    def header(pattern: str, what: str) -> tuple[str, str]:
        nonlocal last
        for n, text in lines:
            last = n
            if text.strip():
                m = re.fullmatch(pattern, text.strip(), flags=re.IGNORECASE)
                if m is None:
                    raise ValueError(
                        f"{where}:{n}: expected '{what} <value>', got {text.strip()!r}"
                    )
                return f"{where}:{n}", m.group(1)
        raise ValueError(f"{where}:{last}: missing '{what}' line")

    here, text = header(r"Frames\s*:\s*(\S+)", "Frames:")
    n_frames = parse_int(text, here, "frame count")
    if n_frames < 1:
        raise ValueError(f"{here}: frame count must be at least 1, got {n_frames}")
    here, text = header(r"Frame\s+Time\s*:\s*(\S+)", "Frame Time:")
    frame_time = parse_number(text, here, "Frame Time")
    if not frame_time > 0:
        raise ValueError(f"{here}: frame time must be positive, got {text!r}")
    if not math.isfinite(1.0 / frame_time):
        raise ValueError(f"{here}: frame time {text!r} is too small (infinite frame rate)")

    rows = RowBuffer(n_channels)
    for n, text in lines:
        last = n
        parts = text.split()
        if not parts:
            continue
        k = rows.n_rows
        if k >= n_frames:
            raise ValueError(f"{where}:{n}: more frame lines than 'Frames: {n_frames}'")
        if len(parts) != n_channels:
            raise ValueError(
                f"{where}:{n}: expected {n_channels} values for frame {k}, got {len(parts)}"
            )
        values = fast_numbers(parts) or parse_numbers(parts, f"{where}:{n}", f"frame {k}")
        rows.new_row()[:] = values
    if rows.n_rows != n_frames:
        raise ValueError(f"{where}:{last}: expected {n_frames} frames, found {rows.n_rows}")
    return Motion(skeleton.channel_names, rows.array(), 1.0 / frame_time, skeleton, where)


def _fmt(value: float) -> str:
    # repr() is the shortest text that reads back to the same float64.
    return repr(float(value))


def write_bvh(path: str | os.PathLike, motion: Motion) -> None:
    """Write a motion as a BVH file that :func:`read_bvh` reads back exactly.

    Numbers are written with ``repr`` (shortest round-trip form), so
    ``read_bvh(p).frames == motion.frames`` holds bit for bit; ``frame_rate`` comes back to within
    one rounding of ``1 / (1 / frame_rate)``.

    Parameters
    ----------
    path : str or path-like
    motion : Motion
        Must have a BVH-style skeleton (intrinsic Euler angles in degrees, no ASF bone axes, BVH
        channel names).

    Raises
    ------
    ValueError
        If the skeleton cannot be expressed in BVH or a value is not finite.
    """
    sk = motion.skeleton
    if sk.euler != "intrinsic" or sk.angle_unit != "deg" or sk.position_channels != "replace":
        raise ValueError(
            "motion: only BVH-style skeletons (intrinsic Euler angles in degrees, position "
            "channels replacing offsets) can be written as BVH"
        )
    for j in sk.joints:
        if j.axis is not None:
            raise ValueError(f"motion: joint {j.name!r} has an ASF axis matrix")
        for c in j.channels:
            if c not in _BVH_CHANNELS.values():
                raise ValueError(f"motion: channel {j.name}.{c} is not a BVH channel name")
            channel_kind(c)
        if not j.name or any(ch.isspace() for ch in j.name):
            raise ValueError(f"motion: joint name {j.name!r} cannot be written to BVH")
    if not np.all(np.isfinite(motion.frames)):
        raise ValueError("motion: frames hold non-finite values")

    out: list[str] = ["HIERARCHY"]
    children = {i: sk.children(i) for i in range(sk.n_joints)}

    # Writing depth-first reproduces the channel order only if the joint list is in DFS order.
    # Both walks use explicit stacks, so any depth writes.
    order: list[int] = []
    stack = [i for i in reversed(range(sk.n_joints)) if sk.joints[i].parent < 0]
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children[i]))
    if order != list(range(sk.n_joints)):
        raise ValueError("motion: skeleton joints are not in depth-first order")
    # Items: ("open", joint, depth) writes a joint's head and queues its body and its close.
    todo: list[tuple[str, int, int]] = [
        ("open", i, 0) for i in reversed(range(sk.n_joints)) if sk.joints[i].parent < 0
    ]
    while todo:
        what, i, depth = todo.pop()
        j = sk.joints[i]
        pad = "\t" * depth
        if what == "close":
            for site in j.end_sites:
                out.extend([f"{pad}\tEnd Site", pad + "\t{"])
                out.append(f"{pad}\t\tOFFSET {' '.join(_fmt(v) for v in site)}")
                out.append(pad + "\t}")
            out.append(pad + "}")
            continue
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {' '.join(_fmt(v) for v in j.offset)}")
        if j.channels:
            out.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        todo.append(("close", i, depth))
        todo.extend(("open", c, depth + 1) for c in reversed(children[i]))
    out += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {_fmt(1.0 / motion.frame_rate)}"]
    out += [" ".join(map(repr, row)) for row in motion.frames.tolist()]
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")
