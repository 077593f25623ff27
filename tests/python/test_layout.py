"""The house: every public name of before the restructure still works, each subpackage holds
its stage, the test oracle is not imported by the package, and no source file outgrows a room.

The names are those of ``mocaptensor.__all__`` before the restructure (issue 10), spelled out
here so that a lost name fails this test.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import types

import pytest

import mocaptensor as mt

_ROOT = pathlib.Path(__file__).resolve().parents[2]

NAMES_BEFORE = [
    "BANDAI_CONTENTS", "BANDAI_STYLES", "EMOTIONS", "FEATURE_PRESETS", "METHODS", "Context",
    "Corpus", "Error", "FeatureSpec", "HOSVDResult", "Joint", "LOSOResult", "LOSOTensorResult",
    "Motion", "MotionRecognizer", "MultilinearMotionModel", "Prediction", "Recognition",
    "Skeleton", "channel_kind", "data_root", "device_info", "euler_to_matrix", "feature_channels",
    "feature_matrix", "feature_names", "features", "fibre_gram", "fold", "gait_skeleton",
    "heading_angles", "heading_joint", "hosvd", "leave_one_subject_out",
    "leave_one_subject_out_tensor", "list_devices", "load_bandai", "load_corpus", "load_hdm05",
    "matrix_to_euler", "mode_dot", "motion_from_features", "multi_mode_dot", "plot_confusion",
    "preset", "read_amc", "read_asf", "read_asf_amc", "read_bvh", "read_motion",
    "recognition_scores", "reference", "render_side_by_side", "rotation_about",
    "synthesize_gait_corpus", "synthesize_motions", "unfold", "unfolding_gram", "write_bvh",
    "write_corpus",
]  # fmt: skip


@pytest.mark.parametrize("name", NAMES_BEFORE)
def test_every_public_name_is_kept(name):
    assert getattr(mt, name) is not None
    assert name in mt.__all__ or name == "reference"  # reference: reachable, not exported


def test_features_is_the_module_and_still_callable():
    import mocaptensor.features as f

    assert isinstance(f, types.ModuleType) and mt.features is f
    assert mt.features.FeatureNormalizer is mt.features.normalization.FeatureNormalizer
    motion = mt.synthesize_gait_corpus(n_people=1, seed=3)[0][2]
    spec = mt.FeatureSpec(n_frames=8)
    assert (mt.features(motion, spec) == f.features(motion, spec)).all()


def test_subpackages_hold_their_stage():
    from mocaptensor import mocap, recognition

    assert mt.Motion is mocap.motion.Motion and mt.read_bvh is mocap.bvh.read_bvh
    assert mt.synthesize_gait_corpus is mocap.gait_corpus.synthesize_gait_corpus
    assert mt.preset is mt.features.presets.preset
    assert mt.MotionRecognizer is recognition.MotionRecognizer
    assert mt.leave_one_subject_out is recognition.validation.leave_one_subject_out
    assert mt.Error is mt.errors.Error
    assert sorted(recognition.__all__) == sorted(recognition._HOMES)
    for name in recognition.__all__:
        assert getattr(recognition, name) is not None


def test_reference_is_not_imported_by_the_package():
    code = (
        "import sys, mocaptensor as mt\n"
        "assert 'mocaptensor.testing.reference' not in sys.modules, 'imported eagerly'\n"
        "ref = mt.reference\n"
        "import mocaptensor.testing.reference as r\n"
        "assert ref is r and hasattr(r, 'hosvd')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=_ROOT / "tests" / "python")


def test_statistics_import_without_the_extension():
    code = (
        "import sys; sys.modules['mocaptensor._core'] = None\n"  # makes `import _core` fail
        "from mocaptensor.recognition.statistics import wilson_interval\n"
        "import mocaptensor as mt\n"
        "assert wilson_interval(5, 10)[0] > 0.2 and mt.FeatureSpec is not None\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=_ROOT / "tests" / "python")


SOURCES = ["lib/*.c", "lib/*.h", "bindings/*.cpp", "bindings/*.hpp", "kernels/*.cl",
           "python/mocaptensor/**/*.py", "tests/c/*.c", "tests/python/*.py", "benchmarks/*"]  # fmt: skip


def test_no_source_file_over_700_lines():
    if not (_ROOT / "lib" / "mocaptensor.h").is_file():
        pytest.skip(f"no source tree at {_ROOT}")
    long = {}
    for pattern in SOURCES:
        for path in _ROOT.glob(pattern):
            if path.is_file() and path.suffix in (".c", ".h", ".cpp", ".hpp", ".cl", ".py"):
                n = len(path.read_text(errors="replace").splitlines())
                if n > 700:
                    long[str(path.relative_to(_ROOT))] = n
    assert not long, f"files over 700 lines: {long}"
