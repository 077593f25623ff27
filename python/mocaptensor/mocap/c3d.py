"""C3D marker files -> :class:`Motion` (``read_c3d``).

A C3D file holds the 3-D trajectories of labelled markers (``POINT`` data) and, beside them,
analog channels (force plates, EMG), which this reader ignores. A marker motion is a
:class:`Skeleton` of one root joint per marker, named by its label, with the three channels
``Xposition Yposition Zposition`` and a zero offset, so that forward kinematics
(:meth:`Motion.positions`) returns the marker coordinates exactly as the file stores them, and
``FeatureSpec(representation="positions", heading=None)`` turns them into feature vectors (the
positions relative to the heading marker, the first one unless ``FeatureSpec.heading_joint``
names another, divided by the first frame's spread of the markers about their centroid: a cloud
of markers has no bones and no orientation to take a heading from).

* Coordinates stay in the file's unit (the ``POINT:UNITS`` parameter, nearly always ``mm``), in
  the file's laboratory frame (often Z up; the positions features with ``heading=None`` do not
  depend on which axis is up). Integer files are scaled by ``POINT:SCALE`` (by the library).
* The frame rate is the file's ``POINT:RATE``.
* Invalid samples (residual < 0: the marker was not seen; also NaN coordinates) are filled by
  linear interpolation in time between the marker's neighbouring valid samples; before its first
  and after its last valid sample the marker holds that sample's position. A marker with no valid
  sample at all is an error, as is a file whose header announces more frames than it holds.

The reader is the pure-Python ``c3d`` package (PyPI ``c3d``, MIT; the extra ``mocaptensor[c3d]``).
Chosen against ``ezc3d`` (C++ with SWIG bindings) on 2026-12-16 by reading one 40-marker x
2000-frame float file written by ``c3d.Writer`` (best of 7, CPU time, a shared 2-core x86-64
machine, Python 3.11): ``c3d`` 0.6.0 0.18 s, ``ezc3d`` 1.7.2 0.13 s; both returned the written
float32 coordinates exactly. ``ezc3d`` is faster and released more often (1.7.2 on 2026-08-07,
four releases in 2026), but it ships wheels only for CPython >= 3.10 on x86-64 Linux, macOS and
Windows (elsewhere it builds from C++ sources), while this package supports Python >= 3.9; ``c3d``
(0.6.0 on 2025-09-08, 0.5.2 on 2022-12-19) is one 300 kB pure-Python wheel that installs
everywhere, and C3D is a frozen format. Its weak spots are guarded here: it checks the file
signature with ``assert`` (gone under ``python -O``), fails on an unknown processor type with an
UnboundLocalError and stops at a truncated data section with only a warning, so this module checks
the signature, the processor type, the parameter section's length and the frame count itself, and
re-raises any other failure of the library as a ValueError naming the file.
"""

from __future__ import annotations

import importlib
import io
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .motion import Joint, Motion, Skeleton

__all__ = ["read_c3d"]

_BLOCK = 512  # C3D sections are whole 512-byte blocks
_SIGNATURE = 0x50  # the second byte of every C3D file
_PROCESSORS = (84, 85, 86)  # Intel, DEC, MIPS: the byte orders and float formats of C3D
_AXES = ("Xposition", "Yposition", "Zposition")


def _import_c3d() -> Any:
    try:
        return importlib.import_module("c3d")
    except ImportError as exc:
        raise ImportError(
            "read_c3d needs the package 'c3d'; install it with `pip install mocaptensor[c3d]` "
            "(or `pip install c3d`)"
        ) from exc


def _check_layout(name: str, data: bytes) -> None:
    """What the library leaves to ``assert`` or skips: signature, processor, parameter length."""
    if not data:
        raise ValueError(f"{name}: empty file, not a C3D file")
    if len(data) < 2 or data[1] != _SIGNATURE:
        raise ValueError(f"{name}: not a C3D file (no C3D signature 0x50 in byte 2)")
    if len(data) < _BLOCK:
        raise ValueError(f"{name}: truncated C3D file ({len(data)} bytes, shorter than its header)")
    start = (data[0] - 1) * _BLOCK  # first byte: the parameter section's block number (1-based)
    if data[0] < 2 or len(data) < start + 4:
        raise ValueError(f"{name}: truncated C3D file (its parameter section is missing)")
    if data[start + 3] not in _PROCESSORS:  # fourth byte: how its numbers are stored
        raise ValueError(
            f"{name}: not a C3D file (processor type {data[start + 3]} in its parameter section; "
            "expected 84, 85 or 86)"
        )
    end = start + data[start + 2] * _BLOCK  # third byte of that section: its length in blocks
    if len(data) < end:
        raise ValueError(
            f"{name}: truncated C3D file ({len(data)} bytes; its parameter section ends at byte "
            f"{end})"
        )


def _labels(name: str, reader: Any, n: int) -> list[str]:
    labels: list[str] = []
    key = "POINT:LABELS"
    k = 1
    while len(labels) < n and reader.get(key) is not None:  # LABELS, then LABELS2, LABELS3, ...
        labels += [str(s).strip() for s in np.ravel(reader.get(key).string_array)]
        k += 1
        key = f"POINT:LABELS{k}"
    if len(labels) < n:
        raise ValueError(f"{name}: {n} markers but {len(labels)} labels in POINT:LABELS")
    labels = labels[:n]
    for i, label in enumerate(labels):
        if not label:
            raise ValueError(f"{name}: marker {i} has an empty label")
        if label in labels[:i]:
            raise ValueError(f"{name}: two markers are labelled {label!r}")
    return labels


def _fill_invalid(name: str, xyz: np.ndarray, valid: np.ndarray, labels: list[str]) -> np.ndarray:
    """Linear interpolation over the invalid samples of each marker (ends held), in place."""
    frames = np.arange(xyz.shape[0])
    for m in range(xyz.shape[1]):
        ok = valid[:, m]
        if ok.all():
            continue
        if not ok.any():
            raise ValueError(f"{name}: marker {labels[m]!r} has no valid sample")
        for a in range(3):
            xyz[~ok, m, a] = np.interp(frames[~ok], frames[ok], xyz[ok, m, a])
    return xyz


def read_c3d(path: str | os.PathLike) -> Motion:
    """Read the marker trajectories of a C3D file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Motion
        One root joint per marker (named by its label, in file order) with channels
        ``Xposition Yposition Zposition``: ``frames`` of shape (F, 3 M) and ``positions()`` of
        shape (F, M, 3) are the marker coordinates in the file's unit (``POINT:UNITS``, usually
        mm), invalid samples interpolated (see the module docstring); ``frame_rate`` is the file's
        ``POINT:RATE``; ``source`` the path.

    Raises
    ------
    ValueError
        Naming the file: empty, not C3D, truncated, no markers or frames, missing, empty or
        repeated labels, a marker never seen, or any other failure of the C3D library.
    ImportError
        If the optional package ``c3d`` is not installed (extra ``mocaptensor[c3d]``).
    """
    c3d = _import_c3d()
    name = str(path)
    data = Path(path).read_bytes()
    _check_layout(name, data)
    try:
        with warnings.catch_warnings():
            # "No analog data found", "reached end of file": the frame count is checked below.
            warnings.simplefilter("ignore")
            reader = c3d.Reader(io.BytesIO(data))
            n_markers = int(reader.point_used)
            expected = int(reader.frame_count) if n_markers else 0
            points = [p[:, :4] for _, p, _ in reader.read_frames()] if n_markers else []
            rate = float(reader.point_rate)
    except Exception as exc:  # the library raises struct.error, AssertionError, ValueError, ...
        raise ValueError(f"{name}: not a readable C3D file ({type(exc).__name__}: {exc})") from exc
    if n_markers == 0:
        raise ValueError(f"{name}: no markers (POINT:USED is 0)")
    if not points:
        raise ValueError(f"{name}: no frames")
    if len(points) < expected:
        raise ValueError(
            f"{name}: truncated C3D file (the header announces {expected} frames, the file holds "
            f"{len(points)})"
        )
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"{name}: POINT:RATE must be positive, got {rate}")
    labels = _labels(name, reader, n_markers)
    stacked = np.stack(points).astype(np.float64)  # (F, M, 4): x, y, z, residual
    xyz = _fill_invalid(name, stacked[:, :, :3], stacked[:, :, 3] >= 0, labels)
    skeleton = Skeleton(
        [Joint(label, -1, np.zeros(3), list(_AXES)) for label in labels],
        position_channels="replace",
    )
    return Motion(
        skeleton.channel_names,
        xyz.reshape(xyz.shape[0], 3 * n_markers),
        rate,
        skeleton,
        source=name,
    )


def _check_same_markers(path: str, labels: list[str], first_path: str, first: list[str]) -> None:
    """ValueError unless two marker motions have the same labels in the same order."""
    if labels == first:
        return
    i = next((k for k, (a, b) in enumerate(zip(labels, first)) if a != b), min(len(labels),
             len(first)))  # fmt: skip
    here = repr(labels[i]) if i < len(labels) else "none"
    there = repr(first[i]) if i < len(first) else "none"
    raise ValueError(
        f"{path}: its markers differ from those of {first_path}: marker {i} is {here} here and "
        f"{there} there"
    )
