"""Reading and writing motions: the first stage of the pipeline (file -> :class:`Motion`).

:mod:`.motion` (skeletons, joints, rotations, forward kinematics), :mod:`.bvh` (BVH read and
write), :mod:`.asfamc` (Acclaim ASF/AMC read), :mod:`.c3d` (C3D marker files read) and
:mod:`.gait_corpus` (the synthetic gait corpus that the demo and the large benchmarks use, written
as BVH files).
"""

from __future__ import annotations

from .asfamc import read_amc, read_asf, read_asf_amc
from .bvh import read_bvh, write_bvh
from .c3d import read_c3d
from .gait_corpus import EMOTIONS, gait_skeleton, synthesize_gait_corpus, write_corpus
from .motion import (
    Joint,
    Motion,
    Skeleton,
    channel_kind,
    euler_to_matrix,
    matrix_to_euler,
    rotation_about,
)

__all__ = [
    "EMOTIONS",
    "Joint",
    "Motion",
    "Skeleton",
    "channel_kind",
    "euler_to_matrix",
    "gait_skeleton",
    "matrix_to_euler",
    "read_amc",
    "read_asf",
    "read_asf_amc",
    "read_bvh",
    "read_c3d",
    "rotation_about",
    "synthesize_gait_corpus",
    "write_bvh",
    "write_corpus",
]
