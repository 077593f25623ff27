"""Which channels a FeatureSpec selects (step 2), and their names."""

from __future__ import annotations

import fnmatch
from collections.abc import Iterator
from contextlib import contextmanager

from ..mocap.motion import Motion, channel_kind
from .heading import _rotation_columns, ancestors, heading_joint
from .spec import COMBINED, FeatureSpec, _row_labels

__all__ = ["feature_channels", "feature_names"]


@contextmanager
def naming_source(motion: Motion) -> Iterator[None]:
    """A ValueError raised inside names the file the motion was read from (``motion.source``)
    at its start, where it has one and does not already: the one place where a features error
    gains its file, so the CLI's one line says which take could not be featurized."""
    try:
        yield
    except ValueError as err:
        source = motion.source
        if not source or str(err).startswith(source) or type(err) is not ValueError:
            raise
        raise ValueError(f"{source}: {err}") from err


def _matches(patterns: tuple[str, ...], joint: str, full: str) -> bool:
    return any(fnmatch.fnmatchcase(joint, p) or fnmatch.fnmatchcase(full, p) for p in patterns)


def _selected(motion: Motion, spec: FeatureSpec) -> list[int]:
    sk = motion.skeleton
    # the heading joint and its ancestors: their translation is the root's
    hj = heading_joint(motion, spec)
    trunk = ancestors(sk, hj) | {hj}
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
    hj = heading_joint(motion, spec)
    trunk = ancestors(sk, hj) | {hj}
    out: list[tuple[str, str, object]] = []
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


def _combined_columns(motion: Motion, spec: FeatureSpec) -> list[tuple[str, str, object]]:
    """Columns of ``representation="quaternion+positions"``: 7 per joint whose name passes
    `include` / `exclude`, its quaternion ``w, x, y, z`` ("quaternion", (joint, component))
    and then its position ("joint_position", (joint, axis)), so that channel c belongs to the
    positions block exactly where ``c % 7 >= 4`` (the normalizer's block weights need that).
    The heading joint's ancestors are left out: their position relative to it is where the
    body stands in the room (bandai's ``joint_Root`` on the floor under ``Hips``)."""
    sk = motion.skeleton
    above = ancestors(sk, heading_joint(motion, spec))
    out: list[tuple[str, str, object]] = []
    for j, joint in enumerate(sk.joints):
        if j in above:
            continue
        name = joint.name
        if spec.include is not None and not _matches(spec.include, name, name):
            continue
        if _matches(spec.exclude, name, name):
            continue
        out += [(f"{name}.quat_{a}", "quaternion", (j, k)) for k, a in enumerate("wxyz")]
        out += [(f"{name}.pos_{a}", "joint_position", (j, k)) for k, a in enumerate("xyz")]
    if not out:
        raise ValueError("FeatureSpec selects no joint of this motion")
    return out


def _columns(motion: Motion, spec: FeatureSpec) -> list[tuple[str, str, object]]:
    """Per-frame columns before sin/cos: (name, kind, source) with kind "angle", "position",
    "rotvec", "quaternion" or "joint_position" (source: the column index, or (joint, component)).
    """
    if spec.representation == "positions":
        return _position_columns(motion, spec)
    if spec.representation == COMBINED:
        return _combined_columns(motion, spec)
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
        ``"<joint>.pos_x"``, ``_y``, ``_z``; with ``"quaternion+positions"`` every selected
        joint gives its four ``quat`` names and then its three ``pos`` names.
    """
    spec = FeatureSpec() if spec is None else spec
    names = []
    with naming_source(motion):
        columns = _columns(motion, spec)
    for name, kind, _ in columns:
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

