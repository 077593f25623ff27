"""Tests of mocaptensor.synthesis: the multilinear motion model and the features -> motion inverse.

The model is checked against NumPy einsum products of the HOSVD it was fitted with; the inverse
against the forward transform (features(motion_from_features(f)) == f); synthesis against a
baseline on the synthetic gait corpus. Real corpora (../shared/data) are used when present.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import pathlib
import pickle

import numpy as np
import pytest

import mocaptensor as mct
from mocaptensor.features import FeatureSpec, feature_channels, features
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.synthesis import (
    MultilinearMotionModel,
    motion_from_features,
    synthesize_motions,
)

_ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("POCL_CACHE_DIR", str(_ROOT / "build" / "pocl-cache-python"))

NO_DATA = "no real corpora: set MOCAPTENSOR_DATA or provide ../shared/data"
BANDAI_FILE = "bandai_dataset1/data/dataset-1_walk_sad_001.bvh"


def _data(rel: str) -> pathlib.Path:
    root = mct.data_root()
    if root is None or not (root / rel).exists():
        pytest.skip(NO_DATA)
    return root / rel


def _decimated(motion, n):
    """The motion at n evenly spaced frames (the same duration)."""
    idx = np.linspace(0, motion.n_frames - 1, n).round().astype(int)
    return motion.with_frames(
        motion.frames[idx], motion.frame_rate * (n - 1) / (motion.n_frames - 1)
    )


# ------------------------------------------------------------------------------------ model
def test_reconstruct_is_exact_with_full_ranks_and_the_model_pickles():
    rng = np.random.default_rng(50)
    D = rng.standard_normal((5, 4, 30))
    model = MultilinearMotionModel().fit(D, people=list("abcde"), actions=["w", "x", "y", "z"])
    assert model.core_.shape == (5, 4, 20)  # mode 3: rank M * N = 20 < T
    for i in range(5):
        for j in range(4):
            np.testing.assert_allclose(model.reconstruct(i, j), D[i, j], rtol=0, atol=1e-10)
    np.testing.assert_allclose(model.reconstruct("c", "y"), D[2, 2], rtol=0, atol=1e-10)
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(again.reconstruct(3, 1), model.reconstruct(3, 1))
    # B_a against its definition Z x2 U2[a] x3 U3.
    z, (_, u2, u3) = model.core_, model.factors_
    np.testing.assert_allclose(
        model.action_basis("x"), np.einsum("pqr,q,tr->tp", z, u2[1], u3), rtol=0, atol=1e-12
    )


def test_truncated_person_rank_projects_on_the_kept_people_space():
    rng = np.random.default_rng(51)
    D = rng.standard_normal((6, 3, 25))
    model = MultilinearMotionModel(rank=[2, None, None]).fit(D)
    u1 = model.factors_[0]
    assert u1.shape == (6, 2)
    # Full ranks in modes 2 and 3: the model is D x1 (U1 U1^T).
    projected = np.einsum("im,mjt->ijt", u1 @ u1.T, D)
    assert np.abs(projected - D).max() > 0.1  # the truncation matters here
    for i in range(6):
        for j in range(3):
            np.testing.assert_allclose(model.reconstruct(i, j), projected[i, j], atol=1e-10)


def test_signature_of_a_generated_motion_is_recovered_and_its_actions_synthesized():
    rng = np.random.default_rng(52)
    D = rng.standard_normal((6, 4, 40))
    model = MultilinearMotionModel().fit(D)
    z, (u1, u2, u3) = model.core_, model.factors_
    p = rng.standard_normal(u1.shape[1])
    generated = np.einsum("pqr,p,aq,tr->at", z, p, u2, u3)  # Z x1 p x2 U2 x3 U3, every action
    for a in range(4):
        np.testing.assert_allclose(model.signature(generated[a], a), p, rtol=0, atol=1e-8)
        np.testing.assert_allclose(
            model.synthesize_actions(generated[a], a), generated, rtol=0, atol=1e-8
        )
    # A known person's motion gives back that person's row of U1.
    np.testing.assert_allclose(model.signature(D[4, 2], 2), u1[4], rtol=0, atol=1e-8)


def test_ridge_signature_solves_the_regularized_normal_equations():
    rng = np.random.default_rng(53)
    D = rng.standard_normal((5, 3, 20))
    d = rng.standard_normal(20)
    model = MultilinearMotionModel(ridge=0.3).fit(D)
    b = model.action_basis(1)
    # One definition of ridge (mct_multilinear_options): relative to |Z|_F^2 / (N r1), the mean
    # eigenvalue of B_a^T B_a over the N actions.
    n, r1 = len(model.actions_), b.shape[1]
    lam = 0.3 * np.sum(model.core_**2) / (n * r1)
    assert np.isclose(lam, 0.3 * np.mean([np.sum(model.action_basis(a) ** 2) for a in range(n)]) / r1)
    expected = np.linalg.solve(b.T @ b + lam * np.eye(b.shape[1]), b.T @ d)
    np.testing.assert_allclose(model.signature(d, 1), expected, rtol=1e-10, atol=1e-12)
    plain = model.signature(d, 1, ridge=0.0)
    assert np.linalg.norm(expected) < np.linalg.norm(plain)


def test_model_errors():
    with pytest.raises(ValueError, match="not fitted"):
        MultilinearMotionModel().signature(np.zeros(3), 0)
    with pytest.raises(ValueError, match="D: expected"):
        MultilinearMotionModel().fit(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="ridge"):
        MultilinearMotionModel(ridge=-1.0).fit(np.ones((2, 2, 3)))
    model = MultilinearMotionModel().fit(np.random.default_rng(54).standard_normal((3, 2, 5)))
    with pytest.raises(ValueError, match=r"d: expected shape \(5,\)"):
        model.signature(np.zeros(4), 0)
    with pytest.raises(ValueError, match="action: index 2 out of range"):
        model.signature(np.zeros(5), 2)
    with pytest.raises(ValueError, match="unknown label 'run'"):
        model.synthesize(np.zeros(3), "run")
    with pytest.raises(ValueError, match=r"signature: expected shape \(3,\)"):
        model.synthesize(np.zeros(2), 0)


# ------------------------------------------------------------------------ features -> motion
def _round_trip_motions():
    """(name, motion) with as many frames as the features, so that resampling is the identity."""
    yield "synthetic", synthesize_gait_corpus(n_people=1, n_frames=48)[1][2]
    root = mct.data_root()
    if root is not None and (root / BANDAI_FILE).exists():
        yield "bandai", _decimated(mct.read_bvh(root / BANDAI_FILE), 48)


@pytest.mark.parametrize("representation", ["euler", "rotvec", "sincos"])
@pytest.mark.parametrize("heading", ["mean", "per_frame", None])
@pytest.mark.parametrize("fill", ["template", "rest"])
def test_features_of_the_inverse_give_back_the_vector(representation, heading, fill):
    spec = FeatureSpec(n_frames=48, representation=representation, heading=heading)
    for name, motion in _round_trip_motions():
        f = features(motion, spec)
        back = motion_from_features(f, motion, spec, fill=fill)
        assert back.channels == motion.channels and back.skeleton is motion.skeleton
        assert back.n_frames == 48 and back.frame_rate == motion.frame_rate
        err = np.abs(features(back, spec) - f).max()
        assert err <= 1e-10, f"{name}: round trip error {err:.3g}"
        if fill == "template":  # heading and root translation restored: the very same poses
            np.testing.assert_allclose(
                back.positions(end_sites=True), motion.positions(end_sites=True), atol=1e-8
            )
        elif heading is not None:  # "rest": facing the heading-removed direction
            h = mct.heading_angles(back, spec)
            assert abs(np.angle(np.mean(np.exp(1j * h)))) < 1e-10


def test_round_trip_of_a_full_length_real_motion():
    # The template keeps its 347 frames; the vector has 40. Exact with a fixed heading ("initial",
    # or per frame with rotation vectors); the circular-mean heading is computed before resampling
    # and so is only approximately zero on the 40 samples (see motion_from_features).
    motion = mct.read_bvh(_data(BANDAI_FILE))
    for spec in (
        FeatureSpec(n_frames=40, representation="euler", heading="initial"),
        FeatureSpec(n_frames=40, representation="rotvec", heading="per_frame"),
    ):
        f = features(motion, spec)
        back = motion_from_features(f, motion, spec, n_frames=40)
        assert back.frame_rate == pytest.approx(39 / motion.duration)
        np.testing.assert_allclose(features(back, spec), f, rtol=0, atol=1e-10)
        long = motion_from_features(f, motion, spec)  # default: the template's frames and rate
        assert (long.n_frames, long.frame_rate) == (motion.n_frames, motion.frame_rate)
        # The template's heading is restored: the initial one, or in every frame (a rotation
        # vector of zero heading has no vertical component, which linear resampling keeps).
        h_long, h_motion = mct.heading_angles(long, spec), mct.heading_angles(motion, spec)
        turn = np.abs(np.angle(np.exp(1j * (h_long - h_motion))))
        assert (turn[0] if spec.heading == "initial" else turn.max()) < 1e-10
        # The root translation is the template's (Hips position channels, the heading joint).
        hips = [motion.channel_index(f"Hips.{a}position") for a in "XYZ"]
        np.testing.assert_allclose(long.frames[:, hips], motion.frames[:, hips], atol=1e-9)


def test_round_trip_with_position_channels():
    # Bandai joints all have position channels; positions=True keeps those of non-root joints.
    motion = _decimated(mct.read_bvh(_data(BANDAI_FILE)), 30)
    spec = FeatureSpec(n_frames=30, representation="rotvec", positions=True)
    f = features(motion, spec)
    assert any(name.endswith("position") for name in feature_channels(motion, spec))
    back = motion_from_features(f, motion, spec, fill="rest")
    np.testing.assert_allclose(features(back, spec), f, rtol=0, atol=1e-10)


def test_round_trip_of_an_asf_amc_motion():
    root = mct.data_root()
    index = None if root is None else root / "hdm05_subset" / "index.csv"
    if index is None or not index.exists():
        pytest.skip(NO_DATA)
    with open(index, newline="", encoding="utf-8") as fh:
        row = next(csv.DictReader(fh))
    base = index.parent
    motion = _decimated(mct.read_motion(base / row["path"], asf=base / row["asf"]), 40)
    for representation in ("euler", "rotvec"):
        spec = FeatureSpec(n_frames=40, representation=representation)
        f = features(motion, spec)
        back = motion_from_features(f, motion, spec)
        np.testing.assert_allclose(features(back, spec), f, rtol=0, atol=1e-10)


def test_rest_fill_puts_the_root_at_its_offset_and_dropped_channels_at_zero():
    motion = synthesize_gait_corpus(n_people=1, n_frames=32)[0][2]
    spec = FeatureSpec(n_frames=32, exclude=("LeftForeArm",))
    back = motion_from_features(features(motion, spec), motion, spec, fill="rest")
    hips = [motion.channel_index(f"Hips.{a}position") for a in "XYZ"]
    np.testing.assert_array_equal(back.frames[:, hips], 0.0)  # gait_skeleton: Hips offset 0
    arm = [motion.channel_index(f"LeftForeArm.{a}rotation") for a in "ZXY"]
    np.testing.assert_array_equal(back.frames[:, arm], 0.0)
    assert np.abs(motion.frames[:, arm]).max() > 1.0


def test_non_invertible_options_and_bad_input_raise():
    motion = synthesize_gait_corpus(n_people=1, n_frames=32)[0][2]
    spec = FeatureSpec(n_frames=32)
    f = features(motion, spec)

    @dataclasses.dataclass(frozen=True)
    class NormalizedSpec(FeatureSpec):  # an option motion_from_features does not know
        normalize: str | None = None

    with pytest.raises(ValueError, match=r"FeatureSpec.normalize='zscore' is not invertible"):
        motion_from_features(f, motion, NormalizedSpec(n_frames=32, normalize="zscore"))
    motion_from_features(f, motion, NormalizedSpec(n_frames=32))  # at its default: fine
    quat = FeatureSpec(n_frames=32)
    object.__setattr__(quat, "representation", "quaternion")  # bypasses FeatureSpec's own check
    with pytest.raises(ValueError, match=r"representation='quaternion' is not invertible"):
        motion_from_features(f, motion, quat)
    with pytest.raises(ValueError, match=r"vector: expected shape \(1344,\)"):
        motion_from_features(f[:-1], motion, spec)
    with pytest.raises(ValueError, match="fill must be"):
        motion_from_features(f, motion, spec, fill="zero")
    bad = f.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        motion_from_features(bad, motion, spec)
    assert len(feature_channels(motion, spec)) * 32 == f.size


# ------------------------------------------------------------------ synthesis on the gait corpus
EMOTIONS = ("normal", "sad", "happy")
# One gait cycle per take, so that the first harmonic used by the phase alignment is the gait's.
GAIT_SPEC = FeatureSpec(n_frames=32, phase="harmonic", phase_channel="LeftUpLeg.Xrotation")


@pytest.fixture(scope="module")
def gait():
    takes = synthesize_gait_corpus(n_people=10, emotions=EMOTIONS, n_cycles=1.0)
    people = sorted({p for p, _, _ in takes})
    motions = {(p, e): m for p, e, m in takes}
    D = np.stack([[features(motions[p, e], GAIT_SPEC) for e in EMOTIONS] for p in people])
    return people, motions, D


def test_leave_one_person_out_synthesis_beats_the_mean_of_the_known_people(gait):
    # Measured (10 people, 32 frames, ridge 0, full ranks; Frobenius norm of the feature-vector
    # error in radians, mean over 10 held-out people x 6 (from, to) emotion pairs):
    #   multilinear synthesis 1.148, mean of the known people in the target emotion 1.631 (0.70x).
    # For the record, not asserted: moving the target mean by the person's offset from the mean
    # in the source emotion gives 0.791 here, because this corpus's person styles are largely
    # additive angle offsets, and 9 people cannot span its ~50-parameter style space.
    people, _, D = gait
    errors, baseline = [], []
    for i in range(len(people)):
        known = np.delete(D, i, axis=0)
        model = MultilinearMotionModel().fit(known, actions=list(EMOTIONS))
        for a in range(3):
            synthesized = model.synthesize_actions(D[i, a], a)
            for b in range(3):
                if b != a:
                    errors.append(np.linalg.norm(synthesized[b] - D[i, b]))
                    baseline.append(np.linalg.norm(known[:, b].mean(axis=0) - D[i, b]))
    synth_error, base_error = np.mean(errors), np.mean(baseline)
    assert synth_error < 0.8 * base_error, (synth_error, base_error)
    assert synth_error == pytest.approx(1.148, abs=0.01)
    assert base_error == pytest.approx(1.631, abs=0.01)


def test_synthesized_motion_writes_to_bvh_and_renders(gait, tmp_path):
    people, motions, D = gait
    model = MultilinearMotionModel().fit(D[1:], people=people[1:], actions=list(EMOTIONS))
    source = motions[people[0], "normal"]
    out = synthesize_motions(model, source, "normal", GAIT_SPEC)
    assert list(out) == ["sad", "happy"]
    sad = out["sad"]
    assert sad.skeleton is source.skeleton and sad.n_frames == source.n_frames
    path = tmp_path / "person01_sad_synthesized.bvh"
    mct.write_bvh(path, sad)
    back = mct.read_bvh(path)
    assert back.channels == source.channels
    assert back.skeleton.joint_names == source.skeleton.joint_names
    for a, b in zip(back.skeleton.joints, source.skeleton.joints, strict=True):
        assert a.parent == b.parent and a.channels == b.channels
        np.testing.assert_array_equal(a.offset, b.offset)
    assert back.n_frames == sad.n_frames
    np.testing.assert_array_equal(back.frames, sad.frames)
    assert back.frame_rate == pytest.approx(sad.frame_rate, rel=1e-12)
    # The written motion carries the synthesized vector (up to the time resampling 32 -> 64 -> 32).
    synthesized = model.synthesize(model.signature(D[0, 0], 0), "sad")
    err = np.linalg.norm(features(back, GAIT_SPEC) - synthesized) / np.linalg.norm(synthesized)
    assert err < 0.01, err
    png = tmp_path / "sad_synthesized_vs_truth.png"
    mct.render_side_by_side(
        sad, motions[people[0], "sad"], png, titles=("synthesized", "ground truth")
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- real corpus: bandai
def test_bandai_synthesis_end_to_end(tmp_path):
    _data("bandai_dataset1/data")
    spec = FeatureSpec(n_frames=32, representation="rotvec")
    styles = ("normal", "happy", "sad", "angry", "tired")
    corpus = mct.load_bandai(spec=spec, contents=("walk", "run", "bow"), styles=styles)
    # Styles play the people: from the held-out style's walk, synthesize its run and bow.
    D = np.ascontiguousarray(corpus.tensor.transpose(1, 0, 2))  # (styles, contents, T)
    model = MultilinearMotionModel(ridge=0.1).fit(D[:-1], people=styles[:-1],
                                                  actions=corpus.subjects)  # fmt: skip
    source = mct.read_bvh(corpus.cell_takes[0][4][0])  # walk, tired
    out = synthesize_motions(model, source, "walk", spec, ridge=0.1)
    assert list(out) == ["run", "bow"]
    for content, motion in out.items():
        path = tmp_path / f"tired_{content}.bvh"
        mct.write_bvh(path, motion)
        back = mct.read_bvh(path)
        assert back.channels == source.channels and back.n_frames == source.n_frames
        np.testing.assert_array_equal(back.frames, motion.frames)
        truth = D[4, corpus.subjects.index(content)]
        vec = model.synthesize(model.signature(features(source, spec), "walk"), content)
        # Through BVH and back the features are those synthesized, to the resampling error.
        assert np.linalg.norm(features(back, spec) - vec) < 0.05 * np.linalg.norm(vec)
        assert np.isfinite(np.linalg.norm(vec - truth))
    png = tmp_path / "tired_run.png"
    truth_run = mct.read_bvh(corpus.cell_takes[1][4][0])
    mct.render_side_by_side(out["run"], truth_run, png, titles=("synthesized", "ground truth"))
    assert png.stat().st_size > 0


def test_cli_synthesize_writes_bvh_and_png(tmp_path, capsys):
    from mocaptensor.cli import main

    mct.write_corpus(tmp_path / "in", n_people=4)  # the takes of the demo corpus
    source = tmp_path / "in" / "person01_normal.bvh"
    out = tmp_path / "out"
    argv = ["synthesize", str(source), "--corpus", "demo", "--action", "normal", "--to", "sad"]
    argv += ["--exclude", "person01", "--people", "4", "--frames", "16", "--out", str(out)]
    assert main(argv) == 0
    assert "model: 3 subjects x 3 actions" in capsys.readouterr().out
    back = mct.read_bvh(out / "person01_normal_as_sad.bvh")
    assert back.channels == mct.read_bvh(source).channels and back.n_frames == 64
    assert (out / "person01_normal_as_sad.png").stat().st_size > 0
    with pytest.raises(SystemExit, match="unknown action 'angry'"):
        main(argv[:5] + ["angry", "--people", "4", "--out", str(out)])
