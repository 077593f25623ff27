"""Speed normalization by cycle (features/cycles.py, ``FeatureSpec(cycles="whole")``)."""

from __future__ import annotations

import numpy as np
import pytest

from mocaptensor.features import FeatureSpec, feature_matrix, features
from mocaptensor.features.cycles import CYCLIC_THRESHOLD, dominant_period, whole_cycles
from mocaptensor.mocap.gait_corpus import synthesize_gait_corpus
from mocaptensor.mocap.motion import Motion
from mocaptensor.recognition.takes import FeatureCache

#: Relative error allowed on a recovered period (the synthetic walks called cyclic were within
#: 7.9% in the worst case, 2 strides with 2 degrees of noise; these clips are easier).
PERIOD_RTOL = 0.03
_SUMMARY = {"n_frames": 32, "representation": "quaternion", "summary": "stats+velocity"}


def _sines(rng, frames, period, channels=6, noise=0.1):
    """(frames, channels) of two harmonics of `period` frames, random phases, plus noise."""
    t = np.arange(frames)[:, None]
    phase = rng.uniform(0, 2 * np.pi, (2, channels))
    amp = rng.uniform(0.5, 2.0, (2, channels)) * [[1.0], [0.4]]
    x = amp[0] * np.sin(2 * np.pi * t / period + phase[0])
    x += amp[1] * np.sin(4 * np.pi * t / period + phase[1])
    return x + rng.uniform(-3, 3, channels) + noise * rng.standard_normal(x.shape)


def _walk(n_cycles, frames=120, noise=0.5, seed=0):
    """One synthetic walk of `n_cycles` strides in `frames` frames (period frames / n_cycles)."""
    walks = synthesize_gait_corpus(1, ("normal",), frames, n_cycles, seed=seed, noise_deg=noise)
    return walks[0][2]


@pytest.mark.parametrize(
    "frames, period", [(200, 20.0), (200, 37.3), (150, 61.7), (333, 45.5), (97, 31.0)]
)
def test_period_of_noisy_sines_with_a_partial_last_cycle(frames, period):
    rng = np.random.default_rng(int(frames + period))
    p, strength = dominant_period(_sines(rng, frames, period))
    assert abs(p - period) <= PERIOD_RTOL * period, (p, period)
    assert strength >= CYCLIC_THRESHOLD


def test_period_survives_a_linear_drift():
    rng = np.random.default_rng(3)
    x = _sines(rng, 240, 41.0) + np.linspace(0, 50, 240)[:, None]  # a ramp 10x the swing
    p, strength = dominant_period(x)
    assert abs(p - 41.0) <= PERIOD_RTOL * 41.0 and strength >= CYCLIC_THRESHOLD


@pytest.mark.parametrize("n_cycles", [2.5, 3.3, 4.7])
@pytest.mark.parametrize("representation", ["quaternion", "positions"])
def test_period_of_synthetic_walks(n_cycles, representation):
    m = _walk(n_cycles, frames=150, seed=int(10 * n_cycles))
    data = feature_matrix(m, FeatureSpec(n_frames=m.n_frames, representation=representation))
    p, strength = dominant_period(data)
    assert abs(p - 150 / n_cycles) <= PERIOD_RTOL * 150 / n_cycles, (p, 150 / n_cycles)
    assert strength >= CYCLIC_THRESHOLD


def _non_cyclic(kind, rng, frames=180, channels=12):
    if kind == "ramp":
        return np.outer(np.linspace(0, 1, frames), rng.normal(0, 3, channels))
    if kind == "ramp+noise":
        return np.outer(np.linspace(0, 1, frames), rng.normal(0, 3, channels)) + 0.01 * (
            rng.standard_normal((frames, channels))
        )
    if kind == "noise":
        return rng.standard_normal((frames, channels))
    if kind == "random walk":
        return np.cumsum(rng.standard_normal((frames, channels)), axis=0)
    if kind == "constant":
        return np.full((frames, channels), 2.5)
    if kind == "smoothed noise":  # two channels of slow noise: chance bumps up to r = 0.5
        w = frames / 20
        k = np.exp(-0.5 * (np.arange(-3 * w, 3 * w + 1) / w) ** 2)
        x = rng.standard_normal((frames + 2 * len(k), 2))
        return np.stack([np.convolve(c, k / k.sum(), mode="valid")[:frames] for c in x.T], 1)
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind", ["ramp", "ramp+noise", "noise", "random walk", "constant", "smoothed noise"]
)
def test_non_cyclic_clips_are_left_as_they_are(kind):
    for seed in range(20):
        x = _non_cyclic(kind, np.random.default_rng(seed))
        _, strength = dominant_period(x)
        assert not strength >= CYCLIC_THRESHOLD, (kind, seed, strength)
        assert whole_cycles(x) is x


def test_whole_cycles_keeps_the_largest_whole_number_of_periods_centred():
    rng = np.random.default_rng(7)
    x = _sines(rng, 230, 50.0, noise=0.02)  # 4.6 periods: 4 are kept, 200 frames
    kept = whole_cycles(x)
    assert abs(kept.shape[0] - 200) <= 2
    start = (230 - kept.shape[0]) // 2
    np.testing.assert_array_equal(kept, x[start : start + kept.shape[0]])
    short = _sines(rng, 130, 50.0, noise=0.02)  # 2.6 periods: 2 kept
    assert abs(whole_cycles(short).shape[0] - 100) <= 2


@pytest.mark.parametrize("representation", ["quaternion", "positions"])
def test_option_changes_a_partial_cycle_and_not_whole_cycles(representation):
    spec = FeatureSpec(**{**_SUMMARY, "representation": representation})
    whole = FeatureSpec(**{**_SUMMARY, "representation": representation, "cycles": "whole"})
    for n_cycles in (2.6, 3.5):
        m = _walk(n_cycles)
        change = np.max(np.abs(features(m, whole) - features(m, spec)))
        assert change > 1e-3, (n_cycles, change)
    for n_cycles in (3.0, 4.0):
        m = _walk(n_cycles)
        np.testing.assert_allclose(features(m, whole), features(m, spec), rtol=0, atol=1e-12)


def test_option_equals_featurizing_the_cropped_clip():
    # heading=None: the crop comes after the heading removal, which takes the whole clip's mean
    m = _walk(2.6, frames=130, seed=4)
    plain = FeatureSpec(**_SUMMARY, heading=None)
    kept = whole_cycles(feature_matrix(m, FeatureSpec(n_frames=130, heading=None,
                                                      representation="quaternion")))  # fmt: skip
    assert abs(kept.shape[0] - 100) <= 2
    start = (130 - kept.shape[0]) // 2
    cropped = Motion(m.channels, m.frames[start : start + kept.shape[0]], m.frame_rate,
                     m.skeleton, None)  # fmt: skip
    np.testing.assert_allclose(
        features(m, FeatureSpec(**_SUMMARY, heading=None, cycles="whole")),
        features(cropped, plain), rtol=0, atol=1e-12,
    )  # fmt: skip
    trajectory = FeatureSpec(n_frames=32, representation="quaternion", heading=None)
    np.testing.assert_allclose(
        features(m, FeatureSpec(n_frames=32, representation="quaternion", heading=None,
                                cycles="whole")),
        features(cropped, trajectory), rtol=0, atol=1e-12,
    )  # fmt: skip


def test_too_short_clips_have_no_period():
    p, strength = dominant_period(np.sin(np.arange(5.0)))
    assert np.isnan(p) and np.isnan(strength)
    x = np.sin(np.arange(5.0))[:, None]
    assert whole_cycles(x) is x


@pytest.mark.parametrize("value", ["yes", "Whole", True, 1, ""])
def test_bad_cycles_values_are_rejected(value):
    with pytest.raises(ValueError, match=r"cycles must be None or 'whole', got"):
        FeatureSpec(cycles=value)


def test_bad_shape_is_rejected():
    with pytest.raises(ValueError, match=r"values: expected shape"):
        dominant_period(np.zeros((4, 4, 4)))


def test_feature_cache_gives_the_direct_features_of_cropped_clips():
    # the cache's summary shortcut (trajectories summarized with the motion's duration) must not
    # serve a cycles setting: its clips are shorter than their motions; the first take is whole
    motions = [_walk(c, seed=k) for k, c in enumerate((3.0, 2.6, 3.5, 4.0))]
    spec = FeatureSpec(**_SUMMARY, cycles="whole")
    direct = np.stack([features(m, spec) for m in motions])
    np.testing.assert_allclose(FeatureCache(motions).vectors(spec), direct, rtol=0, atol=1e-12)
