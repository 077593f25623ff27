"""Recognition: the third stage of the pipeline (feature vectors -> actions and people).

:mod:`.estimator` (:class:`MotionRecognizer`, the scikit-learn style estimator), :mod:`.methods`
(one small adapter per method), :mod:`.scores` (the paper's core differences E at the tensor
level), :mod:`.validation` (leave-one-subject-out and its result types), :mod:`.statistics`
(Wilson intervals, per-class recall), :mod:`.selection` (choosing the features and the method
inside the training data: ``--features auto``), :mod:`.takes` (motions read once, featurized once
per setting) and :mod:`.cross_corpus` (fitting on one corpus, scoring another).

Names are imported on first use, so that :mod:`.statistics` works without the compiled extension.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "METHODS": "estimator",
    "MotionRecognizer": "estimator",
    "Recognition": "estimator",
    "recognition_scores": "scores",
    "LOSOResult": "validation",
    "LOSOTensorResult": "validation",
    "Prediction": "validation",
    "leave_one_subject_out": "validation",
    "leave_one_subject_out_tensor": "validation",
    "accuracy_interval": "statistics",
    "per_class_recall": "statistics",
    "wilson_interval": "statistics",
    "AutoRecognizer": "selection",
    "select": "selection",
    "nested_leave_one_subject_out": "selection",
}

__all__ = [
    "METHODS",
    "AutoRecognizer",
    "LOSOResult",
    "LOSOTensorResult",
    "MotionRecognizer",
    "Prediction",
    "Recognition",
    "accuracy_interval",
    "leave_one_subject_out",
    "leave_one_subject_out_tensor",
    "nested_leave_one_subject_out",
    "per_class_recall",
    "recognition_scores",
    "select",
    "wilson_interval",
]


def __getattr__(name: str) -> object:  # PEP 562: import the home module on first use
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'mocaptensor.recognition' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOMES))
