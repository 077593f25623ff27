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

The package reads in the order the data moves: :mod:`mocaptensor.mocap` (files ->
:class:`Motion`), :mod:`mocaptensor.features` (motions -> feature vectors),
:mod:`mocaptensor.corpus` (folders -> labelled corpora), :mod:`mocaptensor.tensor` and
:mod:`mocaptensor.device` (the compiled tensor work), :mod:`mocaptensor.recognition` (the
estimator, its methods, validation, statistics), :mod:`mocaptensor.synthesis`,
:mod:`mocaptensor.render`, :mod:`mocaptensor.html_report` and :mod:`mocaptensor.cli`;
:mod:`mocaptensor.testing.reference` is the NumPy oracle of the tests. The pure-Python modules stay importable when the extension is
not built (a source checkout); the compiled names then raise :class:`ImportError` with the
reason when used.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

__version__ = "0.1.0"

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
from .errors import Error
from .features import (
    FEATURE_PRESETS,
    FeatureSpec,
    feature_channels,
    feature_matrix,
    feature_names,
    heading_angles,
    heading_joint,
    motion_from_features,
    preset,
)
from .mocap import (
    EMOTIONS,
    Joint,
    Motion,
    Skeleton,
    channel_kind,
    euler_to_matrix,
    gait_skeleton,
    matrix_to_euler,
    read_amc,
    read_asf,
    read_asf_amc,
    read_bvh,
    read_c3d,
    rotation_about,
    synthesize_gait_corpus,
    write_bvh,
    write_corpus,
)
from .html_report import write_html_report, write_motion_view
from .render import plot_confusion, render_side_by_side
from .synthesis import MultilinearMotionModel, synthesize_motions

# ``mocaptensor.features`` is the subpackage; calling it runs its function ``features``
# (``mt.features(motion, spec)``), so the name serves as both.
features = sys.modules[__name__ + ".features"]

_CORE_NAMES = [
    "METHODS",
    "Context",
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

_CORE_IMPORT_ERROR: ImportError | None
try:
    from . import _core
except ImportError as _exc:  # not built: keep the pure-Python modules usable
    _core = None
    _CORE_IMPORT_ERROR = _exc
else:
    _CORE_IMPORT_ERROR = None
    from .device import Context, device_info, list_devices
    from .recognition.scores import recognition_scores
    from .tensor import (
        HOSVDResult,
        fibre_gram,
        fold,
        hosvd,
        mode_dot,
        multi_mode_dot,
        unfold,
        unfolding_gram,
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
    "read_c3d",
    "read_motion",
    "recognition_scores",
    "render_side_by_side",
    "rotation_about",
    "synthesize_gait_corpus",
    "synthesize_motions",
    "unfold",
    "unfolding_gram",
    "write_bvh",
    "write_corpus",
    "write_html_report",
    "write_motion_view",
]


# The estimator and its validation load scikit-learn (about 1-2 s): imported on first use, so
# that `import mocaptensor` and every command line start stay fast.
_RECOGNITION_NAMES = {
    "METHODS": "estimator",
    "MotionRecognizer": "estimator",
    "Recognition": "estimator",
    "LOSOResult": "validation",
    "LOSOTensorResult": "validation",
    "Prediction": "validation",
    "leave_one_subject_out": "validation",
    "leave_one_subject_out_tensor": "validation",
}


def __getattr__(name: str) -> Any:
    if name in _RECOGNITION_NAMES and _CORE_IMPORT_ERROR is None:
        home = importlib.import_module(f".recognition.{_RECOGNITION_NAMES[name]}", __name__)
        value = getattr(home, name)
        globals()[name] = value
        return value
    if name == "reference":  # moved to mocaptensor.testing.reference; not imported eagerly
        return importlib.import_module(".testing.reference", __name__)
    if name in _CORE_NAMES and _CORE_IMPORT_ERROR is not None:
        raise ImportError(
            f"mocaptensor.{name} needs the compiled extension mocaptensor._core, which did not "
            f"import ({_CORE_IMPORT_ERROR}); build and install the package with `pip install .`"
        ) from _CORE_IMPORT_ERROR
    raise AttributeError(f"module 'mocaptensor' has no attribute {name!r}")
