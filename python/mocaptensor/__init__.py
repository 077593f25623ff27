"""mocaptensor: OpenCL-accelerated HOSVD and the core-substitution motion recognizer.

Tensor operations (:func:`unfold`, :func:`fold`, :func:`mode_dot`,
:func:`multi_mode_dot`, :func:`unfolding_gram`, :func:`fibre_gram`), the
N-mode SVD (:func:`hosvd`, whose result unpacks as ``core, factors``), and the
motion recognizer of Kalanov, Ohya, Ogata and Takada
(:func:`recognition_scores`, :class:`MotionRecognizer`,
:func:`leave_one_subject_out`) run in the compiled extension
:mod:`mocaptensor._core` on an OpenCL device with fp64 (``MCT_DEVICE`` chooses
it; :func:`list_devices` lists them). Motion-capture input (BVH, ASF/AMC),
feature vectors and corpora are pure Python.

Float64, C order, 0-based modes; bad arguments raise :class:`ValueError`,
device and library failures raise :class:`mocaptensor.Error`.

The pure-Python modules (``mocaptensor.bvh``, ``mocaptensor.features``,
``mocaptensor.reference``, ...) stay importable when the extension is not
built (a source checkout); the compiled names then raise :class:`ImportError`
with the reason when used.
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import reference
from .asfamc import read_amc, read_asf, read_asf_amc
from .bvh import read_bvh, write_bvh
from .corpus import (
    BANDAI_CONTENTS,
    BANDAI_STYLES,
    Corpus,
    data_root,
    load_bandai,
    load_corpus,
    load_hdm05,
    read_motion,
)
from .features import (
    FeatureSpec,
    feature_channels,
    feature_matrix,
    feature_names,
    features,
    heading_angles,
    heading_joint,
)
from .motion import (
    Joint,
    Motion,
    Skeleton,
    channel_kind,
    euler_to_matrix,
    matrix_to_euler,
    rotation_about,
)
from .presets import FEATURE_PRESETS, preset
from .render import plot_confusion, render_side_by_side
from .synth import EMOTIONS, gait_skeleton, synthesize_gait_corpus, write_corpus
from .synthesis import MultilinearMotionModel, motion_from_features, synthesize_motions

_CORE_NAMES = [
    "METHODS",
    "Context",
    "Error",
    "HOSVDResult",
    "LOSOResult",
    "LOSOTensorResult",
    "MotionRecognizer",
    "Prediction",
    "Recognition",
    "device_info",
    "fibre_gram",
    "fold",
    "hosvd",
    "leave_one_subject_out",
    "leave_one_subject_out_tensor",
    "list_devices",
    "mode_dot",
    "multi_mode_dot",
    "recognition_scores",
    "unfold",
    "unfolding_gram",
]

try:
    from . import _core
except ImportError as _exc:  # not built: keep the pure-Python modules usable
    _core = None
    _CORE_IMPORT_ERROR = _exc
else:
    _CORE_IMPORT_ERROR = None
    from ._api import (
        Context,
        Error,
        HOSVDResult,
        LOSOTensorResult,
        device_info,
        fibre_gram,
        fold,
        hosvd,
        leave_one_subject_out_tensor,
        list_devices,
        mode_dot,
        multi_mode_dot,
        recognition_scores,
        unfold,
        unfolding_gram,
    )
    from .recognizer import (
        METHODS,
        LOSOResult,
        MotionRecognizer,
        Prediction,
        Recognition,
        leave_one_subject_out,
    )

__all__ = [
    "BANDAI_CONTENTS",
    "BANDAI_STYLES",
    "EMOTIONS",
    "FEATURE_PRESETS",
    "METHODS",
    "Context",
    "Corpus",
    "Error",
    "FeatureSpec",
    "HOSVDResult",
    "Joint",
    "LOSOResult",
    "LOSOTensorResult",
    "Motion",
    "MotionRecognizer",
    "MultilinearMotionModel",
    "Prediction",
    "Recognition",
    "Skeleton",
    "channel_kind",
    "data_root",
    "device_info",
    "euler_to_matrix",
    "feature_channels",
    "feature_matrix",
    "feature_names",
    "features",
    "fibre_gram",
    "fold",
    "gait_skeleton",
    "heading_angles",
    "heading_joint",
    "hosvd",
    "leave_one_subject_out",
    "leave_one_subject_out_tensor",
    "list_devices",
    "load_bandai",
    "load_corpus",
    "load_hdm05",
    "matrix_to_euler",
    "mode_dot",
    "motion_from_features",
    "multi_mode_dot",
    "plot_confusion",
    "preset",
    "read_amc",
    "read_asf",
    "read_asf_amc",
    "read_bvh",
    "read_motion",
    "recognition_scores",
    "reference",
    "render_side_by_side",
    "rotation_about",
    "synthesize_gait_corpus",
    "synthesize_motions",
    "unfold",
    "unfolding_gram",
    "write_bvh",
    "write_corpus",
]


def __getattr__(name: str):
    if name in _CORE_NAMES and _CORE_IMPORT_ERROR is not None:
        raise ImportError(
            f"mocaptensor.{name} needs the compiled extension mocaptensor._core, which did not "
            f"import ({_CORE_IMPORT_ERROR}); build and install the package with `pip install .`"
        ) from _CORE_IMPORT_ERROR
    raise AttributeError(f"module 'mocaptensor' has no attribute {name!r}")
