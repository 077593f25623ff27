"""Reading and writing Biovision Hierarchy (BVH) files.

The reader accepts any channel and rotation order, ``End Site`` blocks, several roots, CRLF or CR
line ends, tabs and runs of spaces. Malformed input raises ``ValueError("<file>:<line>: ...")``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from .motion import Joint, Motion, Skeleton, channel_kind

__all__ = ["read_bvh", "write_bvh"]

_BVH_CHANNELS = {
    "xposition": "Xposition",
    "yposition": "Yposition",
    "zposition": "Zposition",
    "xrotation": "Xrotation",
    "yrotation": "Yrotation",
    "zrotation": "Zrotation",
}


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


class _Tokens:
    """Whitespace tokens of the HIERARCHY section with their (1-based) line numbers."""

    def __init__(self, where: str, lines: list[str], stop: int) -> None:
        self.where = where
        self.items = [(n + 1, tok) for n in range(stop) for tok in lines[n].split()]
        self.pos = 0
        self.last_line = stop

    def error(self, message: str, line: int | None = None) -> ValueError:
        if line is None:
            line = self.items[self.pos][0] if self.pos < len(self.items) else self.last_line
        return ValueError(f"{self.where}:{line}: {message}")

    def peek(self) -> str | None:
        return self.items[self.pos][1] if self.pos < len(self.items) else None

    def next(self, what: str) -> tuple[int, str]:
        if self.pos >= len(self.items):
            raise self.error(f"unexpected end of HIERARCHY, expected {what}")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def expect(self, word: str) -> None:
        line, tok = self.next(repr(word))
        if tok.upper() != word.upper():
            raise self.error(f"expected {word!r}, got {tok!r}", line)

    def number(self, what: str) -> float:
        line, tok = self.next(what)
        try:
            return float(tok)
        except ValueError:
            raise self.error(f"expected a number for {what}, got {tok!r}", line) from None


def _parse_joint(tokens: _Tokens, name: str, parent: int, joints: list[Joint]) -> None:
    tokens.expect("{")
    index = len(joints)
    joint = Joint(name=name, parent=parent, offset=np.zeros(3))
    joints.append(joint)
    have_offset = False
    while True:
        line, tok = tokens.next("'}'")
        key = tok.upper()
        if key == "OFFSET":
            joint.offset = np.array([tokens.number(f"OFFSET of {name}") for _ in range(3)])
            have_offset = True
        elif key == "CHANNELS":
            cline, ctok = tokens.next("channel count")
            try:
                count = int(ctok)
            except ValueError:
                raise tokens.error(f"expected a channel count, got {ctok!r}", cline) from None
            if count < 0:
                raise tokens.error(f"negative channel count {count}", cline)
            channels = []
            for _ in range(count):
                chline, ch = tokens.next("channel name")
                canonical = _BVH_CHANNELS.get(ch.lower())
                if canonical is None:
                    raise tokens.error(f"unknown channel {ch!r} of joint {name!r}", chline)
                if canonical in channels:
                    raise tokens.error(f"channel {ch!r} repeated in joint {name!r}", chline)
                channels.append(canonical)
            joint.channels = channels
        elif key == "JOINT":
            _, child = tokens.next("joint name")
            _parse_joint(tokens, child, index, joints)
        elif key == "END":
            tokens.expect("Site")
            tokens.expect("{")
            tokens.expect("OFFSET")
            site = np.array([tokens.number(f"End Site OFFSET of {name}") for _ in range(3)])
            tokens.expect("}")
            joint.end_sites.append(site)
        elif key == "}":
            if not have_offset:
                raise tokens.error(f"joint {name!r} has no OFFSET", line)
            return
        else:
            raise tokens.error(f"unexpected {tok!r} in joint {name!r}", line)


def read_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Motion
        ``frames`` of shape (F, C) with the file's values (degrees, file length unit), channels
        named ``"<joint>.<channel>"`` in file order, ``frame_rate = 1 / Frame Time``, and an
        intrinsic-Euler skeleton whose position channels replace the offsets.

    Raises
    ------
    ValueError
        ``"<file>:<line>: <what is wrong>"`` for malformed input.
    """
    where = str(path)
    lines = _decode(Path(path).read_bytes()).splitlines()
    motion_line = next(
        (n for n, text in enumerate(lines) if text.strip().upper() == "MOTION"), None
    )
    if motion_line is None:
        raise ValueError(f"{where}:{len(lines)}: no MOTION section")
    tokens = _Tokens(where, lines, motion_line)
    tokens.expect("HIERARCHY")
    joints: list[Joint] = []
    while tokens.peek() is not None:
        tokens.expect("ROOT")
        _, name = tokens.next("root name")
        _parse_joint(tokens, name, -1, joints)
    if not joints:
        raise ValueError(f"{where}:{motion_line + 1}: no ROOT before MOTION")
    names = [j.name for j in joints]
    for j in joints:
        if names.count(j.name) > 1:
            raise ValueError(f"{where}: joint name {j.name!r} is used twice")
    skeleton = Skeleton(joints, euler="intrinsic", position_channels="replace", angle_unit="deg")
    n_channels = skeleton.n_channels

    n = motion_line + 1

    def header(pattern: str, what: str) -> tuple[int, str]:
        nonlocal n
        while n < len(lines) and not lines[n].strip():
            n += 1
        if n >= len(lines):
            raise ValueError(f"{where}:{len(lines)}: missing '{what}' line")
        m = re.fullmatch(pattern, lines[n].strip(), flags=re.IGNORECASE)
        if m is None:
            raise ValueError(
                f"{where}:{n + 1}: expected '{what} <value>', got {lines[n].strip()!r}"
            )
        n += 1
        return n, m.group(1)

    line_no, text = header(r"Frames\s*:\s*(\S+)", "Frames:")
    try:
        n_frames = int(text)
    except ValueError:
        raise ValueError(f"{where}:{line_no}: invalid frame count {text!r}") from None
    if n_frames < 0:
        raise ValueError(f"{where}:{line_no}: negative frame count {n_frames}")
    line_no, text = header(r"Frame\s+Time\s*:\s*(\S+)", "Frame Time:")
    try:
        frame_time = float(text)
    except ValueError:
        raise ValueError(f"{where}:{line_no}: invalid frame time {text!r}") from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise ValueError(f"{where}:{line_no}: frame time must be positive, got {text!r}")

    frames = np.empty((n_frames, n_channels))
    k = 0
    for n in range(n, len(lines)):  # noqa: B020 (continues after the header lines)
        parts = lines[n].split()
        if not parts:
            continue
        if k >= n_frames:
            raise ValueError(f"{where}:{n + 1}: more frame lines than 'Frames: {n_frames}'")
        if len(parts) != n_channels:
            raise ValueError(
                f"{where}:{n + 1}: expected {n_channels} values for frame {k}, got {len(parts)}"
            )
        try:
            frames[k] = [float(p) for p in parts]
        except ValueError:
            bad = next(p for p in parts if not _is_float(p))
            raise ValueError(f"{where}:{n + 1}: invalid number {bad!r} in frame {k}") from None
        k += 1
    if k != n_frames:
        raise ValueError(f"{where}:{len(lines)}: expected {n_frames} frames, found {k}")
    if not np.all(np.isfinite(frames)):
        row = int(np.nonzero(~np.isfinite(frames).all(axis=1))[0][0])
        raise ValueError(f"{where}: frame {row} holds a non-finite value")
    return Motion(skeleton.channel_names, frames, 1.0 / frame_time, skeleton, where)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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

    def emit(i: int, depth: int) -> None:
        j = sk.joints[i]
        pad = "\t" * depth
        out.append(f"{pad}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(pad + "{")
        out.append(f"{pad}\tOFFSET {' '.join(_fmt(v) for v in j.offset)}")
        if j.channels:
            out.append(f"{pad}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        for c in children[i]:
            emit(c, depth + 1)
        for site in j.end_sites:
            out.extend([f"{pad}\tEnd Site", pad + "\t{"])
            out.append(f"{pad}\t\tOFFSET {' '.join(_fmt(v) for v in site)}")
            out.append(pad + "\t}")
        out.append(pad + "}")

    # Writing depth-first reproduces the channel order only if the joint list is in DFS order.
    order: list[int] = []

    def dfs(i: int) -> None:
        order.append(i)
        for c in children[i]:
            dfs(c)

    for i, j in enumerate(sk.joints):
        if j.parent < 0:
            dfs(i)
    if order != list(range(sk.n_joints)):
        raise ValueError("motion: skeleton joints are not in depth-first order")
    for i, j in enumerate(sk.joints):
        if j.parent < 0:
            emit(i, 0)
    out += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {_fmt(1.0 / motion.frame_rate)}"]
    out += [" ".join(map(repr, row)) for row in motion.frames.tolist()]
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")
