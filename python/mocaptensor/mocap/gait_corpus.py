"""A synthetic person x emotion walking corpus (the demo's default data).

Every joint angle is a short Fourier series of the gait phase, in the spirit of Unuma, Anjyo and
Takeuchi, "Fourier principles for emotion-based human figure animation" (SIGGRAPH 1995): a basic
walk, a per-person style (random changes of each harmonic's amplitude and phase, posture offsets,
cadence and body size) and a per-emotion modulation (amplitude, tempo and posture), plus white noise
on every angle. Nothing here is copied from recorded data.

The skeleton is a small BVH figure (Y up, facing +Z, X to the figure's left; centimetres, degrees):
``Hips`` (root, 6 channels), ``Spine``, ``Neck``, ``Head``, ``LeftArm``/``LeftForeArm``,
``RightArm``/``RightForeArm``, ``LeftUpLeg``/``LeftLeg``/``LeftFoot`` and the right leg; rotation
channels ``Zrotation Xrotation Yrotation``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .bvh import write_bvh
from .motion import Joint, Motion, Skeleton

__all__ = ["EMOTIONS", "gait_skeleton", "synthesize_gait_corpus", "write_corpus"]

_ROT = ["Zrotation", "Xrotation", "Yrotation"]

#: Emotion modulations: amplitude factors (legs, arms, pelvis), tempo factor, posture offsets in
#: degrees (spine and neck bent forward, head forward, arm abduction, extra elbow flexion) and a
#: vertical-bounce factor.
_EMOTION_FIELDS = (
    "legs",
    "arms",
    "pelvis",
    "tempo",
    "spine",
    "neck",
    "abduction",
    "elbow",
    "bounce",
)
EMOTIONS = {
    name: dict(zip(_EMOTION_FIELDS, values, strict=True))
    for name, values in {
        "normal": (1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
        "sad": (0.7, 0.4, 0.6, 0.8, 12.0, 20.0, -3.0, -5.0, 0.5),
        "happy": (1.2, 1.6, 1.3, 1.15, -3.0, -8.0, 12.0, 15.0, 1.6),
        "angry": (1.15, 1.3, 1.1, 1.1, 7.0, 6.0, 5.0, 35.0, 1.2),
    }.items()
}

# Basic walk: (offset, [(amplitude, phase) per harmonic 1, 2]) in degrees, phase in radians; the
# gait phase 0 is the left heel strike. Sign conventions: see _angles.
_BASE = {
    "hip": (8.0, [(24.0, 0.0), (3.0, 1.0)]),
    "knee": (28.0, [(20.0, -0.7), (8.0, 2.0)]),
    "ankle": (2.0, [(9.0, 2.3), (4.0, 0.5)]),
    "shoulder": (3.0, [(16.0, np.pi), (1.5, 0.0)]),
    "elbow": (18.0, [(9.0, np.pi + 0.4), (2.0, 0.0)]),
    "spine": (2.0, [(0.0, 0.0), (2.0, 0.3)]),
    "neck": (3.0, [(0.0, 0.0), (1.5, 0.6)]),
    "pelvis_yaw": (0.0, [(5.0, 0.0), (0.0, 0.0)]),
    "pelvis_roll": (0.0, [(0.0, 0.0), (3.0, 0.4)]),
    "pelvis_tilt": (4.0, [(0.0, 0.0), (1.5, 0.0)]),
}
_SEGMENTS = {"hip", "knee", "ankle"}
_ARMS = {"shoulder", "elbow"}


def gait_skeleton(scale: float = 1.0) -> Skeleton:
    """The synthetic figure, uniformly scaled.

    Parameters
    ----------
    scale : float
        Body size relative to a figure of about 170 cm.

    Returns
    -------
    Skeleton
        14 joints, 45 channels (BVH conventions).
    """
    s = float(scale)
    rows = [
        # name, parent, offset, end sites
        ("Hips", -1, (0, 0, 0), []),
        ("Spine", 0, (0, 12, 0), []),
        ("Neck", 1, (0, 40, 0), []),
        ("Head", 2, (0, 10, 0), [(0, 18, 2)]),
        ("LeftArm", 1, (18, 36, 0), []),
        ("LeftForeArm", 4, (0, -28, 0), [(0, -26, 0)]),
        ("RightArm", 1, (-18, 36, 0), []),
        ("RightForeArm", 6, (0, -28, 0), [(0, -26, 0)]),
        ("LeftUpLeg", 0, (9, -2, 0), []),
        ("LeftLeg", 8, (0, -43, 0), []),
        ("LeftFoot", 9, (0, -42, 0), [(0, -7, 14)]),
        ("RightUpLeg", 0, (-9, -2, 0), []),
        ("RightLeg", 11, (0, -43, 0), []),
        ("RightFoot", 12, (0, -42, 0), [(0, -7, 14)]),
    ]
    joints = []
    for name, parent, offset, ends in rows:
        channels = (["Xposition", "Yposition", "Zposition"] if parent < 0 else []) + _ROT
        joints.append(
            Joint(
                name=name,
                parent=parent,
                offset=np.array(offset, dtype=float) * s,
                channels=channels,
                end_sites=[np.array(e, dtype=float) * s for e in ends],
            )
        )
    return Skeleton(joints, euler="intrinsic", position_channels="replace", angle_unit="deg")


def _person_style(rng: np.random.Generator) -> dict:
    """Random per-person perturbation of the basic walk."""
    style: dict[str, Any] = {}
    for key, (_, harmonics) in _BASE.items():
        style[key] = {
            "offset": rng.normal(0.0, 3.0),
            "gain": np.exp(rng.normal(0.0, 0.15, size=len(harmonics))),
            "phase": rng.normal(0.0, 0.2, size=len(harmonics)),
        }
    style["cadence"] = 0.95 * np.exp(rng.normal(0.0, 0.06))  # strides per second
    style["scale"] = np.exp(rng.normal(0.0, 0.05))
    style["abduction"] = rng.normal(8.0, 3.0)
    style["stride"] = 1.35 * np.exp(rng.normal(0.0, 0.07))  # metres per stride at gain 1
    return style


def _series(key: str, phi: np.ndarray, style: dict, amp: float) -> np.ndarray:
    offset, harmonics = _BASE[key]
    st = style[key]
    out = np.full_like(phi, offset + st["offset"])
    for h, ((a, p), g, dp) in enumerate(zip(harmonics, st["gain"], st["phase"], strict=True)):
        out += amp * a * g * np.sin((h + 1) * phi + p + dp)
    return out


def _synthesize_gait(
    style: dict,
    emotion: str | dict,
    n_frames: int,
    n_cycles: float,
    rng: np.random.Generator,
    noise_deg: float,
) -> Motion:
    """One walk of a person style (from :func:`_person_style`) in one emotion.

    Parameters
    ----------
    style : dict
        Person style.
    emotion : str or dict
        A key of :data:`EMOTIONS`, or a modulation with the same fields (``large_corpus``'s
        manners).
    n_frames : int
        Frames of the take.
    n_cycles : float
        Gait cycles (strides) covered: the frame rate is ``n_frames * cadence / n_cycles``, so an
        integer `n_cycles` makes the take exactly periodic (frame ``n_frames`` would equal frame 0).
    rng : numpy.random.Generator
        Start phase and noise.
    noise_deg : float
        Standard deviation of the white noise added to every angle, degrees.

    Returns
    -------
    Motion
    """
    if isinstance(emotion, dict):
        e = emotion
    elif emotion in EMOTIONS:
        e = EMOTIONS[emotion]
    else:
        raise ValueError(f"emotion must be one of {sorted(EMOTIONS)}, got {emotion!r}")
    cadence = style["cadence"] * e["tempo"]
    frame_rate = n_frames * cadence / n_cycles
    phi0 = rng.uniform(0.0, 2.0 * np.pi)
    phi = phi0 + 2.0 * np.pi * n_cycles * np.arange(n_frames) / n_frames
    sk = gait_skeleton(style["scale"])
    f = {name: np.zeros((n_frames, 3)) for name in sk.joint_names}  # Z, X, Y rotation

    def amp(key: str) -> float:
        return e["legs"] if key in _SEGMENTS else e["arms"] if key in _ARMS else e["pelvis"]

    for side, shift, sign in (("Left", 0.0, 1.0), ("Right", np.pi, -1.0)):
        ph = phi + shift
        # Flexion forward is a negative X rotation for the hip, shoulder and elbow, positive for
        # the knee (the shank folds back); negative ankle X lifts the toes.
        f[f"{side}UpLeg"][:, 1] = -_series("hip", ph, style, amp("hip"))
        f[f"{side}Leg"][:, 1] = np.maximum(_series("knee", ph, style, amp("knee")), 0.0)
        f[f"{side}Foot"][:, 1] = -_series("ankle", ph, style, amp("ankle"))
        f[f"{side}Arm"][:, 1] = -_series("shoulder", ph, style, amp("shoulder"))
        f[f"{side}Arm"][:, 0] = sign * (style["abduction"] + e["abduction"])
        elbow = _series("elbow", ph, style, amp("elbow")) + e["elbow"]
        f[f"{side}ForeArm"][:, 1] = -np.maximum(elbow, 0.0)
    f["Spine"][:, 1] = _series("spine", phi, style, e["legs"]) + e["spine"]
    f["Neck"][:, 1] = _series("neck", phi, style, e["legs"]) + 0.5 * e["neck"]
    f["Head"][:, 1] = 0.5 * e["neck"] + style["neck"]["offset"]
    f["Hips"][:, 2] = _series("pelvis_yaw", phi, style, amp("pelvis"))
    f["Hips"][:, 0] = _series("pelvis_roll", phi, style, amp("pelvis"))
    f["Hips"][:, 1] = _series("pelvis_tilt", phi, style, 1.0)
    for angles in f.values():
        angles += rng.normal(0.0, noise_deg, size=angles.shape)

    s = style["scale"]
    t = np.arange(n_frames) / frame_rate
    stride = 100.0 * s * style["stride"] * (0.5 + 0.5 * e["legs"])  # cm per gait cycle
    hips_height = 94.0 * s - 1.0
    translation = np.stack(
        [
            1.5 * s * np.sin(phi),
            hips_height + 1.8 * s * e["bounce"] * np.cos(2.0 * phi),
            stride * cadence * t,
        ],
        axis=1,
    )
    columns = []
    for name in sk.joint_names:
        if name == "Hips":
            columns.append(translation)
        columns.append(f[name])
    return Motion(sk.channel_names, np.concatenate(columns, axis=1), frame_rate, sk, None)


def synthesize_gait_corpus(
    n_people: int = 10,
    emotions: tuple[str, ...] = ("normal", "sad", "happy"),
    n_frames: int = 64,
    n_cycles: float = 2.0,
    seed: int = 0,
    noise_deg: float = 0.5,
) -> list[tuple[str, str, Motion]]:
    """Synthesize one walk per person and emotion.

    Parameters
    ----------
    n_people : int
        People ``person01``, ``person02``, ...
    emotions : tuple of str
        Keys of :data:`EMOTIONS` (``normal``, ``sad``, ``happy``, ``angry``).
    n_frames : int
        Frames per take.
    n_cycles : float
        Gait cycles per take (see the frame rate note in the module).
    seed : int
        The result depends only on ``(seed, person number, emotion)``: adding people or emotions
        does not change the other takes.
    noise_deg : float
        White noise on every angle, degrees.

    Returns
    -------
    list of (str, str, Motion)
        ``(person, emotion, motion)``, person-major.
    """
    if n_people < 1 or n_frames < 2 or n_cycles <= 0:
        raise ValueError("n_people >= 1, n_frames >= 2 and n_cycles > 0 are required")
    for emotion in emotions:
        if emotion not in EMOTIONS:
            raise ValueError(f"emotion must be one of {sorted(EMOTIONS)}, got {emotion!r}")
    names = list(EMOTIONS)
    out = []
    for p in range(n_people):
        style = _person_style(np.random.default_rng([seed, p]))
        for emotion in emotions:
            rng = np.random.default_rng([seed, p, 1 + names.index(emotion)])
            motion = _synthesize_gait(style, emotion, n_frames, n_cycles, rng, noise_deg)
            out.append((f"person{p + 1:02d}", emotion, motion))
    return out


def write_corpus(
    folder: str | os.PathLike,
    n_people: int = 10,
    emotions: tuple[str, ...] = ("normal", "sad", "happy"),
    n_frames: int = 64,
    n_cycles: float = 2.0,
    seed: int = 0,
    noise_deg: float = 0.5,
) -> list[Path]:
    """Write :func:`synthesize_gait_corpus` as BVH files ``<person>_<emotion>.bvh``.

    Load them back with ``load_corpus(folder, pattern="{subject}_{action}.bvh")``.

    Parameters
    ----------
    folder : str or path-like
        Created if needed.
    n_people, emotions, n_frames, n_cycles, seed, noise_deg
        As in :func:`synthesize_gait_corpus`.

    Returns
    -------
    list of Path
        The files written, in the corpus order.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for person, emotion, motion in synthesize_gait_corpus(
        n_people, emotions, n_frames, n_cycles, seed, noise_deg
    ):
        path = folder / f"{person}_{emotion}.bvh"
        write_bvh(path, motion)
        paths.append(path)
    return paths
