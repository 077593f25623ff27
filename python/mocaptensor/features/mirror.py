"""Mirror images of joint-position feature vectors: left and right swapped, for augmentation.

A take performed with the other side of the body is, to a first approximation, the take seen in
a mirror: every joint's position reflected across the body's sagittal plane, left and right
joints exchanged. On ``representation="positions"`` vectors (positions relative to the heading
joint, heading removed) that is a permutation and a sign: the column of joint ``j``'s coordinate
``a`` takes the value of joint ``j'``'s (``j'`` its mirror partner by name, ``j`` itself for a
joint on the midline), negated where ``a`` is the lateral axis and the row is a position or a
mean (a spread or an RMS velocity keeps its sign). :func:`mirror_vectors` applies it to training
vectors; adding the mirror images to a training set (:func:`augment_with_mirror`) is the
augmentation. It suits classes that do not name a side (styles, emotions); where they do
(``kickLFront``) a mirrored take belongs to another class.

Joint angles are not mirrored here: a mirror of local rotations needs the two sides' local
frames to be mirror images of each other, which BVH skeletons do not promise (bandai_dataset1's
left and right arm frames differ), so only positions, which are frame-free, are supported.
"""

from __future__ import annotations

import re

import numpy as np

from .spec import FeatureSpec, _row_labels

__all__ = [
    "augment_with_mirror",
    "lateral_axis",
    "mirror_name",
    "mirror_permutation",
    "mirror_vectors",
]

# (pattern, replacement) pairs, tried in order; each swaps one spelling of left and right
_SIDES = [
    (r"^l(?=[a-z])", "r"), (r"^r(?=[a-z])", "l"),  # lfemur / rfemur (ASF)
    (r"_L$", "_R"), (r"_R$", "_L"),  # UpperArm_L / UpperArm_R
    (r"^Left", "Right"), (r"^Right", "Left"), (r"Left", "Right"), (r"Right", "Left"),
    (r"^left", "right"), (r"^right", "left"),
]  # fmt: skip
_AXES = {"pos_x": 0, "pos_y": 1, "pos_z": 2}


def mirror_name(joint: str, joints: set[str] | None = None) -> str:
    """The mirror partner of a joint by its name (itself for a midline joint).

    With `joints`, a candidate partner must be one of them (so ``"root"`` does not become
    ``"loot"``)."""
    for pattern, repl in _SIDES:
        other, n = re.subn(pattern, repl, joint)
        if n and (joints is None or other in joints):
            return other
    return joint


def mirror_permutation(channels: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(source column of every column, its lateral-axis index 0/1/2) of position channels.

    Raises
    ------
    ValueError
        When a channel is not a joint position (``"<joint>.pos_x"``) or a joint's partner is
        missing one of its channels.
    """
    joints = set()
    for c in channels:
        joint, _, axis = c.rpartition(".")
        if axis not in _AXES:
            raise ValueError(
                f"channels: mirroring needs joint positions (representation='positions'), got {c!r}"
            )
        joints.add(joint)
    index = {c: k for k, c in enumerate(channels)}
    source = np.empty(len(channels), dtype=np.intp)
    axes = np.empty(len(channels), dtype=np.intp)
    for k, c in enumerate(channels):
        joint, _, axis = c.rpartition(".")
        partner = f"{mirror_name(joint, joints)}.{axis}"
        if partner not in index:
            raise ValueError(f"channels: {c!r} has no mirror partner {partner!r}")
        source[k] = index[partner]
        axes[k] = _AXES[axis]
    return source, axes


def lateral_axis(X: np.ndarray, channels: list[str], spec: FeatureSpec) -> int:
    """The axis (0, 1, 2) along which left and right joints differ most in vectors `X`.

    After heading removal a body faces one fixed horizontal direction, so one axis is its
    left-right; this reads it from the data (the mean over takes and position rows of
    ``|left - right|`` per axis), so no skeleton convention is assumed."""
    source, axes = mirror_permutation(channels)
    R = _rows(X, channels, spec)
    pos_rows = _signed_rows(spec)
    diff = np.abs(R[:, pos_rows] - R[:, pos_rows][:, :, source]).mean(axis=(0, 1))
    return int(np.argmax([diff[axes == a].sum() for a in range(3)]))


def _signed_rows(spec: FeatureSpec) -> list[int]:
    """Rows that change sign with a coordinate: frames and means (not spreads, RMS velocities)."""
    return [k for k, lab in enumerate(_row_labels(spec)) if not str(lab).startswith(("std", "rms"))]


def _rows(X: np.ndarray, channels: list[str], spec: FeatureSpec) -> np.ndarray:
    X = np.atleast_2d(np.asarray(X, dtype=np.float64))
    rows = len(_row_labels(spec))
    if X.ndim != 2 or X.shape[1] != rows * len(channels):
        raise ValueError(
            f"X: expected shape (K, {rows * len(channels)}) for {rows} rows of {len(channels)} "
            f"channels, got {X.shape}"
        )
    return X.reshape(X.shape[0], rows, len(channels))


def mirror_vectors(
    X: np.ndarray, channels: list[str], spec: FeatureSpec, lateral: int | None = None
) -> np.ndarray:
    """The mirror images of feature vectors `X` (K, rows * D) of position `channels`.

    Parameters
    ----------
    X : ndarray, shape (K, n_rows * D)
    channels : list of str, length D
        :func:`~mocaptensor.features.feature_channels` of the vectors' spec.
    spec : FeatureSpec
        The spec they were made with (its rows: frames or summary statistics).
    lateral : {0, 1, 2} or None
        The left-right axis; None reads it from `X` (:func:`lateral_axis`).

    Returns
    -------
    ndarray, shape (K, n_rows * D)
    """
    source, axes = mirror_permutation(channels)
    R = _rows(X, channels, spec)
    lat = lateral_axis(X, channels, spec) if lateral is None else int(lateral)
    if lat not in (0, 1, 2):
        raise ValueError(f"lateral: expected 0, 1, 2 or None, got {lateral!r}")
    out = R[:, :, source].copy()
    signed = _signed_rows(spec)
    flip = np.where(axes == lat, -1.0, 1.0)
    out[:, signed] *= flip
    return out.reshape(X.shape[0], -1)


def augment_with_mirror(
    X: np.ndarray, subjects: list, labels: list, channels: list[str], spec: FeatureSpec
) -> tuple[np.ndarray, list, list]:
    """The training set with every take's mirror image added (same subject, same label)."""
    mirrored = mirror_vectors(X, channels, spec)
    return np.concatenate([X, mirrored]), list(subjects) * 2, list(labels) * 2
