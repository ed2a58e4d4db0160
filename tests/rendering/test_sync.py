"""Sync measurements: click detection, speech envelope, mouth opening, lag by cross-correlation."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel.io.media import Audio
from dynmodel.rendering.sync import detect_clicks, envelope_lag, mouth_opening, speech_envelope


def test_detect_clicks_finds_known_clicks_and_merges_close_peaks():
    x = np.zeros(8000, np.float32)
    x[[800, 803, 4000, 7000]] = [1.0, 0.8, -0.9, 0.7]
    np.testing.assert_allclose(detect_clicks(Audio(x, 8000)), [0.1, 0.5, 0.875])
    assert detect_clicks(Audio(np.zeros(10, np.float32), 8000)).size == 0
    with pytest.raises(ValueError, match="'threshold'"):
        detect_clicks(Audio(x, 8000), threshold=0)


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.5, 3.5), st.integers(0, 1000))
def test_envelope_lag_recovers_a_known_shift(shift, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(120.0)
    # a smooth random signal, and the same signal delayed by `shift` frames
    knots = rng.standard_normal(16)
    f = lambda u: np.interp(u, np.linspace(-10, 130, 16), knots)  # noqa: E731
    smooth = lambda y: np.convolve(y, np.hanning(9) / np.hanning(9).sum(), "same")  # noqa: E731
    fine = np.linspace(-10, 130, 2801)
    g = smooth(f(fine))
    mouth, speech = np.interp(t, fine, g), np.interp(t - shift, fine, g)
    assert envelope_lag(mouth, speech, max_lag=5) == pytest.approx(shift, abs=0.25)


def test_envelope_lag_refuses_bad_signals():
    with pytest.raises(ValueError, match="constant"):
        envelope_lag(np.ones(20), np.arange(20.0))
    with pytest.raises(ValueError, match="same number"):
        envelope_lag(np.arange(20.0), np.arange(21.0))
    with pytest.raises(ValueError, match="finite"):
        envelope_lag(np.full(20, np.nan), np.arange(20.0))
    with pytest.raises(ValueError, match="'detrend'"):  # too short to lose a 13-frame trend
        envelope_lag(np.sin(np.arange(20.0)), np.cos(np.arange(20.0)))
    # NaN frames inside are bridged by interpolation
    x = np.sin(np.arange(50) / 4.0)
    y = x.copy()
    y[10] = np.nan
    assert envelope_lag(x, y) == pytest.approx(0, abs=0.05)


def test_speech_envelope_follows_loudness():
    rate, fps = 16000, 25.0
    t = np.arange(rate) / rate
    amp = np.where((t > 0.4) & (t < 0.6), 0.5, 0.0)
    env = speech_envelope(Audio((amp * np.sin(2 * np.pi * 500 * t)).astype(np.float32), rate), fps)
    assert env.shape == (25,)
    loud = (np.arange(25) / fps > 0.44) & (np.arange(25) / fps < 0.56)
    assert env[loud].min() > 0.3 and np.delete(env, np.flatnonzero((np.arange(25) >= 9) & (np.arange(25) <= 15))).max() < 0.02
    np.testing.assert_allclose(env[loud], 0.5 / np.sqrt(2), rtol=0.05)


def test_mouth_opening_numpy_and_xarray_agree():
    lm = np.zeros((3, 68, 2))
    lm[:, 66, 1] = [0.0, 3.0, 4.0]
    lm[:, 66, 0] = [0.0, 4.0, 0.0]
    np.testing.assert_allclose(mouth_opening(lm), [0.0, 5.0, 4.0])
    da = xr.DataArray(lm, dims=("frame", "landmark", "axis"))
    np.testing.assert_allclose(mouth_opening(da).values, [0.0, 5.0, 4.0])
    with pytest.raises(ValueError, match="landmarks"):
        mouth_opening(np.zeros((3, 49, 2)))
