"""Fixed-length feature vectors from motions: the second stage of the pipeline.

:func:`features` turns a :class:`~mocaptensor.mocap.motion.Motion` of any length into a vector of
``n_frames * D`` numbers (frame-major: ``vector[t * D + d]``), the "motion data" fibre of the
person x action x motion tensor. Steps, in order:

1. Heading removal (``heading``): the rotation about the vertical axis of the heading joint's world
   orientation (its twist about ``up_axis``) is removed: the clip's circular mean (``"mean"``,
   default), the first frame's (``"initial"``), every frame's (``"per_frame"``), or nothing
   (``None``). The heading joint's rotation channels are then re-expressed as Euler angles in their
   own order (middle angle in [-pi/2, pi/2]). A rotation of the whole take about the vertical leaves
   the features unchanged.
2. Channel choice: rotation channels of every joint, minus position channels (root translation is
   always removed; other position channels only with ``positions=True``), filtered by ``include``
   and ``exclude`` (:mod:`fnmatch` patterns tested on the joint name and on ``"<joint>.<channel>"``).
3. Angles in radians, unwrapped along time (:func:`numpy.unwrap`), each channel then moved by a
   multiple of 2 pi so that its mean lies in [-pi, pi].
4. Linear resampling to ``n_frames`` on normalized time (first frame at 0, last at 1); with
   ``cycles="whole"`` a cyclic clip is first cropped to its largest whole number of periods
   (:mod:`.cycles`: the autocorrelation's period), so the frames span whole cycles.
5. Optional phase alignment (``phase``): for cyclic clips a circular shift by whole samples
   (``"harmonic"`` puts the first-harmonic phase of ``phase_channel`` at zero; ``"xcorr"``
   maximizes the cross-correlation with a reference feature matrix); for any clip ``"dtw"`` warps
   the frames onto a reference feature matrix by dynamic time warping (:func:`dtw_warp`).
6. Representation: ``"euler"`` (radians), ``"sincos"`` (each angle replaced by its sine and
   cosine), ``"rotvec"`` (each joint with three rotation channels as the rotation vector of its
   local rotation, computed before step 3 and kept continuous in time; no gimbal lock),
   ``"quaternion"`` (each joint whose rotation channels are all selected as the unit quaternion
   ``w, x, y, z`` of its local rotation, sign-continuous in time) or ``"positions"`` (joint
   positions by forward kinematics, relative to the heading joint, in the heading-free frame,
   divided by the body's total bone length; no angles) or ``"quaternion+positions"`` (both,
   joint by joint: 7 channels per joint, its two blocks weighted by :class:`FeatureNormalizer`
   to shares set by ``position_share``). Position channels stay in the file's length unit.
7. Optional time summary (``summary``): the ``n_frames`` rows are replaced by the per-channel
   mean and standard deviation over time (``"stats"``), and, with ``"stats+velocity"``, a third
   row: the root mean square velocity in units per second times :data:`VELOCITY_WEIGHT`. The
   summary forgets the order of events but keeps posture, spread and tempo, which is what
   separates styles across different contents (bandai_dataset1). It is taken before step 5:
   phase alignment does not change it. With ``pyramid=L`` the same rows follow for each half,
   each third, ... of the clip up to L parts (a temporal pyramid), keeping some order.

Per-channel normalization needs training statistics, so it is not part of :func:`features`:
:class:`FeatureNormalizer` fits a per-channel z-score on the training vectors (trajectories or
summaries) and applies it to any vector of the same spec.

The rooms of this subpackage, in the order of the steps: :mod:`.spec` (:class:`FeatureSpec`),
:mod:`.heading` (step 1), :mod:`.channels` (step 2), :mod:`.extraction` (steps 3, 4, 6, 7 and
:func:`features` itself), :mod:`.alignment` (step 5), :mod:`.rotations` (quaternions and rotation
vectors), :mod:`.normalization` (:class:`FeatureNormalizer`), :mod:`.presets` (named settings) and
:mod:`.inverse` (:func:`motion_from_features`, used by synthesis); :mod:`.cycles` crops
cyclic clips to whole periods (step 4); :mod:`.mirror` mirrors
position vectors (left and right swapped) to augment a training set.

``mocaptensor.features`` is this module, and it is also callable: ``mocaptensor.features(motion,
spec)`` is :func:`mocaptensor.features.features`, so code written when ``features`` was only the
function keeps working.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING

from .alignment import dtw_path, dtw_warp
from .channels import feature_channels, feature_names
from .extraction import feature_matrix, features
from .heading import heading_angles, heading_joint
from .inverse import motion_from_features
from .normalization import FeatureNormalizer
from .presets import FEATURE_PRESETS, preset
from .spec import VELOCITY_WEIGHT, FeatureSpec, feature_rows

if TYPE_CHECKING:
    import numpy as np

    from ..mocap.motion import Motion

__all__ = [
    "FEATURE_PRESETS",
    "VELOCITY_WEIGHT",
    "FeatureNormalizer",
    "FeatureSpec",
    "dtw_path",
    "dtw_warp",
    "feature_channels",
    "feature_matrix",
    "feature_names",
    "feature_rows",
    "features",
    "heading_angles",
    "heading_joint",
    "motion_from_features",
    "preset",
]


class _CallableModule(types.ModuleType):
    """This module's type: calling the module calls :func:`features`."""

    def __call__(
        self,
        motion: Motion,
        spec: FeatureSpec | None = None,
        reference: np.ndarray | None = None,
    ) -> np.ndarray:
        return features(motion, spec, reference)


sys.modules[__name__].__class__ = _CallableModule
