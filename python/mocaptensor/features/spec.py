"""FeatureSpec: what a feature vector holds, and its row layout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["VELOCITY_WEIGHT", "FeatureSpec", "feature_rows"]

_UP = {"x": 0, "y": 1, "z": 2}
#: The combined representation: per joint, its quaternion (4 channels) then its position (3)
COMBINED = "quaternion+positions"
_REPRESENTATIONS = ("euler", "sincos", "rotvec", "quaternion", "positions", COMBINED)
_SUMMARIES = (None, "stats", "stats+velocity")
_CYCLES = (None, "whole")
_BODY_SIZES = ("bones", "height")

#: Weight of the RMS-velocity row of ``summary="stats+velocity"`` against the mean and standard
#: deviation rows. Velocities per second run a few times larger than the spread of the values
#: over a take of one to a few seconds; 0.25 was fixed a priori, not tuned on the corpora.
VELOCITY_WEIGHT = 0.25


@dataclass(frozen=True)
class FeatureSpec:
    """Parameters of :func:`features` (defaults in brackets).

    Attributes
    ----------
    n_frames : int
        Frames after resampling [64].
    include : tuple of str or None
        Patterns of joints or channels to keep; None keeps all [None].
    exclude : tuple of str
        Patterns of joints or channels to drop, applied after `include` [()].
    positions : bool
        Keep position channels of non-root joints (root translation is always removed) [False].
    heading : {"mean", "initial", "per_frame", None}
        Which heading to remove ["mean"].
    heading_joint : str or None
        Joint whose orientation defines the heading. None: the root, or, while that joint's rotation
        is identically zero and it has a single child, that child (so a constant ``joint_Root``
        above ``Hips`` hands over to ``Hips``) [None].
    up_axis : {"x", "y", "z"}
        Vertical axis of the world frame ["y"] (BVH and ASF/AMC use Y up).
    representation : {"euler", "sincos", "rotvec", "quaternion", "positions", \
"quaternion+positions"}
        Angle representation ["euler"]. ``"rotvec"`` replaces the three Euler angles of a joint by
        the rotation vector (axis times angle, radians) of its local rotation, which stays
        well-conditioned where Euler angles are near gimbal lock. ``"quaternion"`` replaces the
        rotation channels of a joint (one to three, all selected) by the unit quaternion of its
        local rotation, ``w, x, y, z``, with the sign that continues the previous frame's and,
        for the whole clip, a non-negative mean ``w``. ``"positions"`` replaces all channels by
        the positions of the joints (forward kinematics, every joint except the heading joint and
        its ancestors, filtered by `include` / `exclude`) relative to the heading joint, turned by
        the removed heading (none with ``heading=None``) and divided by the body's total bone
        length (first frame; the bones below the heading joint, not a root above it such as a
        joint on the floor, whose distance is where the body stands), so people of different
        sizes compare. ``"quaternion+positions"``
        combines the two, joint by joint: every joint (filtered by `include` / `exclude` on its
        name) but the heading joint's ancestors gives 7 channels, the quaternion of its local
        rotation (identity for a joint without rotation channels) and then its position as in
        ``"positions"`` (zero for the heading joint); :class:`FeatureNormalizer` weights the two
        blocks (`position_share`).
    phase : {None, "harmonic", "xcorr", "dtw"}
        Phase alignment [None]: ``"harmonic"`` and ``"xcorr"`` for cyclic motions (a circular
        shift), ``"dtw"`` a dynamic-time-warping of the frames onto the reference (any motion).
    phase_channel : str or None
        Channel whose first harmonic sets the phase for ``phase="harmonic"`` [None].
    dtw_band : float or None
        Sakoe-Chiba band of ``phase="dtw"`` as a fraction of ``n_frames``; None: unconstrained
        [0.2].
    summary : {None, "stats", "stats+velocity"}
        Replace the trajectory by per-channel statistics over time [None] (see the module
        docstring): 2 or 3 rows of D values instead of ``n_frames``.
    pyramid : int
        Levels of a temporal pyramid of the ``summary`` [1]: 1 summarizes the whole clip; 2 also
        each half; 3 also each third (and so on), the blocks of rows in that order, so a summary
        keeps some of the order of events (``1 + 2 + ... + pyramid`` blocks of 2 or 3 rows).
        Needs ``n_frames >= 2 * pyramid``; without a ``summary`` it changes nothing (so that
        ``replace(spec, summary=None)`` gives the trajectory a pyramid is summarized from).
    body_size : {"bones", "height"}
        What the positions (``"positions"``, ``"quaternion+positions"``) are divided by
        ["bones"]: the body's total bone length (first frame, as above), or ``"height"``: the length
        along the bones of the path between the joint highest and the joint lowest along
        `up_axis` on average over the take (head and foot for a person on their feet), which
        neither the pose, nor the bind pose's orientation, nor the number of joints a hand has
        changes. A skeleton without bones (markers) uses the first frame's points: their
        summed distance from the centroid, or their extent along `up_axis`.
    position_share : float
        With ``representation="quaternion+positions"``: the share of the z-scored vector's
        energy that the positions block gets, the quaternions the rest (``0 < share < 1``)
        [0.5]: after :class:`FeatureNormalizer`'s per-channel z-score each block is scaled so
        that its active channels carry that share, whatever their counts. Fixed a priori (the
        two blocks count equally), not tuned on the corpora.
    cycles : {None, "whole"}
        Speed normalization by cycle [None]: ``"whole"`` crops a cyclic clip (a clear peak of
        its channels' autocorrelation) to the largest whole number of its periods, at least
        one, before the resampling to ``n_frames``, so that ``n_frames`` always spans whole
        cycles; a clip that is not cyclic is left as it is (:mod:`.cycles`).
    """

    n_frames: int = 64
    include: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    positions: bool = False
    heading: str | None = "mean"
    heading_joint: str | None = None
    up_axis: str = "y"
    representation: str = "euler"
    phase: str | None = None
    phase_channel: str | None = None
    dtw_band: float | None = 0.2
    summary: str | None = None
    pyramid: int = 1
    cycles: str | None = None
    body_size: str = "bones"
    position_share: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.n_frames, (int, np.integer)) or self.n_frames < 2:
            raise ValueError(f"n_frames must be an integer >= 2, got {self.n_frames!r}")
        if self.heading not in ("mean", "initial", "per_frame", None):
            raise ValueError(
                f"heading must be 'mean', 'initial', 'per_frame' or None, got {self.heading!r}"
            )
        if self.up_axis not in _UP:
            raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {self.up_axis!r}")
        if self.representation not in _REPRESENTATIONS:
            raise ValueError(
                f"representation must be one of {_REPRESENTATIONS}, got {self.representation!r}"
            )
        if self.phase not in (None, "harmonic", "xcorr", "dtw"):
            raise ValueError(
                f"phase must be None, 'harmonic', 'xcorr' or 'dtw', got {self.phase!r}"
            )
        if self.dtw_band is not None and not (
            isinstance(self.dtw_band, (int, float, np.integer, np.floating)) and self.dtw_band >= 0
        ):
            raise ValueError(f"dtw_band must be None or a number >= 0, got {self.dtw_band!r}")
        if self.summary not in _SUMMARIES:
            raise ValueError(f"summary must be one of {_SUMMARIES}, got {self.summary!r}")
        if not isinstance(self.pyramid, (int, np.integer)) or self.pyramid < 1:
            raise ValueError(f"pyramid must be an integer >= 1, got {self.pyramid!r}")
        if self.n_frames < 2 * self.pyramid:
            raise ValueError(
                f"pyramid={self.pyramid} needs n_frames >= {2 * self.pyramid}, got {self.n_frames}"
            )
        if self.cycles not in _CYCLES:
            raise ValueError(f"cycles must be None or 'whole', got {self.cycles!r}")
        if self.body_size not in _BODY_SIZES:
            raise ValueError(f"body_size must be one of {_BODY_SIZES}, got {self.body_size!r}")
        share = self.position_share
        if not (isinstance(share, (int, float, np.integer, np.floating)) and 0 < share < 1):
            raise ValueError(f"position_share must be a number in (0, 1), got {share!r}")
        if self.phase == "harmonic" and not self.phase_channel:
            raise ValueError("phase='harmonic' needs phase_channel")
        for name in ("include", "exclude"):
            value = getattr(self, name)
            if isinstance(value, str):
                raise TypeError(f"{name} must be a tuple of patterns, not a string")
            if value is not None:
                object.__setattr__(self, name, tuple(value))



def _pyramid_segments(spec: FeatureSpec) -> list[tuple[int, int]]:
    """(level, part) of every summary block: (1, 0), then (2, 0), (2, 1), (3, 0), ..."""
    return [(level, k) for level in range(1, spec.pyramid + 1) for k in range(level)]


def _row_labels(spec: FeatureSpec) -> list:
    if spec.summary is None:
        return list(range(spec.n_frames))
    stats = ["mean", "std", "rms_velocity"][: 2 if spec.summary == "stats" else 3]
    return [
        name if level == 1 else f"{name}:{k + 1}/{level}"
        for level, k in _pyramid_segments(spec)
        for name in stats
    ]


def feature_rows(spec: FeatureSpec | None = None) -> int:
    """Rows of :func:`feature_matrix`: ``n_frames``, or 2 / 3 per pyramid block with ``summary``."""
    return len(_row_labels(FeatureSpec() if spec is None else spec))

