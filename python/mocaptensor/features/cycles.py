"""Speed normalization by gait cycle: a cyclic clip cropped to whole periods (``cycles="whole"``).

A clip that repeats a movement (walking, running, jumping jacks) rarely ends where a cycle ends: a
walk of 2.6 strides summarizes 2 strides and six tenths of a third, so its mean and spread depend
on where the recording stopped, and its resampled trajectory squeezes a different part of a
cycle into each row. :func:`whole_cycles` estimates the clip's dominant period and, where the clip
is cyclic, keeps the largest whole number of periods (at least one, centred in the clip), which
step 4 of :func:`~mocaptensor.features.features` then resamples to ``n_frames``. A clip that is
not cyclic is returned as it is.

The period (:func:`dominant_period`) is the lag of the highest peak of the pooled autocorrelation
of the clip's feature channels (each channel's least-squares line removed, so drifts and ramps do
not count; channels pooled by their energy):

    r(tau) = [sum_d sum_t x_d(t) x_d(t + tau)] / [sum_d sum_t x_d(t)^2] * F / (F - tau)

(F frames; the factor F / (F - tau) makes r(P) = 1 for an exactly P-periodic clip at any lag).
The search runs over the lags after r first drops to zero or below and up to
:data:`MAX_LAG_FRACTION` of the clip; of the local maxima there, the first within
:data:`OCTAVE_RATIO` of the highest is the period (so a clip of many strides is not taken to
repeat every two), refined to a fraction of a frame by a parabola through the peak and its
neighbours. The clip is **cyclic** when ``r(P) >= CYCLIC_THRESHOLD``. The constants were fixed on
synthetic data only (the gait corpus of :mod:`mocaptensor.mocap.gait_corpus` against white noise,
random walks, smoothed noise and ramps; ``tests/python/test_cycles.py``), never on the shared
corpora's outer results.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CYCLIC_THRESHOLD",
    "MAX_LAG_FRACTION",
    "OCTAVE_RATIO",
    "WHOLE_TOLERANCE",
    "dominant_period",
    "whole_cycles",
]

#: Lowest autocorrelation at the period of a clip called cyclic. Fixed on synthetic clips (60,
#: 120 and 240 frames; euler, quaternion and positions channels): every walk of the gait corpus
#: with 2.5 to 6 strides and up to 2 degrees of white noise on every angle peaks at 0.617 or more
#: (648 clips; 40% of those with 5 degrees pass), while 900 clips each of white noise, random
#: walks, ramps plus noise and Gaussian-smoothed noise (widths F/20 and F/8) peak at 0.27, 0.12,
#: 0.06, 0.58 and 0.56 at most.
CYCLIC_THRESHOLD = 0.6
#: Longest period searched, as a fraction of the clip's frames: a period is only called one where
#: the clip holds at least 1 / MAX_LAG_FRACTION of them, so the lag is seen at least once more.
MAX_LAG_FRACTION = 0.5
#: A peak within this fraction of the highest one, at a shorter lag, is the period instead.
OCTAVE_RATIO = 0.9
#: A clip within this fraction of a period of a whole number of periods is left whole: the
#: periods of the synthetic walks called cyclic were within 7.9% (k P within 0.16 periods).
WHOLE_TOLERANCE = 0.2


def _autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Pooled, unbiased-normalized autocorrelation r[0..max_lag] of the detrended (F, D) `x`;
    all zeros where detrending leaves no energy (each channel a straight line)."""
    f = x.shape[0]
    t = np.arange(f, dtype=np.float64) - (f - 1) / 2.0
    centred = x - x.mean(axis=0)
    slope = (t @ centred) / (t @ t)
    y = centred - np.outer(t, slope)
    n = 1 << int(2 * f - 1).bit_length()  # zero padding: linear, not circular, correlation
    spectrum = np.fft.rfft(y, n=n, axis=0)
    acov = np.fft.irfft(np.abs(spectrum) ** 2, n=n, axis=0)[: max_lag + 1].sum(axis=1)
    if not acov[0] > 1e-24 * float(np.sum(centred**2)):  # a straight line: rounding is left
        return np.zeros(max_lag + 1)
    lags = np.arange(max_lag + 1)
    return acov / acov[0] * f / (f - lags)


def dominant_period(values: np.ndarray) -> tuple[float, float]:
    """The dominant period of a clip and the autocorrelation there.

    Parameters
    ----------
    values : ndarray, shape (F,) or (F, D)
        Frames of one or more channels (features of one clip, in time order).

    Returns
    -------
    period : float
        Frames per cycle (a fraction of a frame by parabolic refinement), or NaN where no peak
        was found (too few frames, no energy beyond a straight line, no local maximum).
    strength : float
        Pooled autocorrelation at the peak's integer lag (1 for an exactly periodic clip, about
        0 for noise); the clip is cyclic where it is at least :data:`CYCLIC_THRESHOLD`. NaN
        with the period.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ValueError(f"values: expected shape (F,) or (F, D), got {x.shape}")
    f = x.shape[0]
    max_lag = int(np.floor(MAX_LAG_FRACTION * f))
    if max_lag < 3 or x.shape[1] == 0:
        return float("nan"), float("nan")
    r = _autocorrelation(x, max_lag + 1)  # one lag more: the last lag can be a local maximum
    below = np.flatnonzero(r[1:] <= 0.0)
    if below.size == 0:
        return float("nan"), float("nan")
    start = int(below[0]) + 1  # first lag at or below zero
    lags = np.arange(max(start, 1), max_lag + 1)
    peaks = lags[(r[lags] >= r[lags - 1]) & (r[lags] > r[lags + 1])]
    if peaks.size == 0:
        return float("nan"), float("nan")
    best = float(np.max(r[peaks]))
    p = int(peaks[np.flatnonzero(r[peaks] >= min(best, OCTAVE_RATIO * best))[0]])
    a, b, c = r[p - 1], r[p], r[p + 1]
    curvature = a - 2.0 * b + c
    shift = 0.5 * (a - c) / curvature if curvature < 0 else 0.0
    return p + float(np.clip(shift, -0.5, 0.5)), float(b)


def whole_cycles(values: np.ndarray) -> np.ndarray:
    """The largest whole number of periods of a cyclic clip (centred); any other clip as given.

    Parameters
    ----------
    values : ndarray, shape (F, D)
        Frames of the clip's feature channels (heading removed, root-relative).

    Returns
    -------
    ndarray, shape (F', D)
        ``values[s : s + F']`` with ``F' = round(k P)``, ``k = floor(F / P + WHOLE_TOLERANCE)``
        periods of P frames (:func:`dominant_period`), at least one, ``s = (F - F') // 2``;
        `values` itself where the clip is not cyclic or is already whole (``F / P`` within
        :data:`WHOLE_TOLERANCE` of an integer).
    """
    period, strength = dominant_period(values)
    if not (np.isfinite(period) and strength >= CYCLIC_THRESHOLD):
        return values
    f = values.shape[0]
    k = max(1, int(np.floor(f / period + WHOLE_TOLERANCE)))
    if f / period - k <= WHOLE_TOLERANCE:  # whole already, within the period's precision
        return values
    keep = int(round(k * period))
    start = (f - keep) // 2
    return values[start : start + keep]
