"""A quick pitch estimate of speech (YIN), to set the audio warp's window and search to the voice.

:func:`estimate_f0` follows de Cheveigné & Kawahara (2002): the cumulative-mean-normalised
difference function of 10 ms frames, the first dip below a threshold, refined by a parabola. It
runs on the signal resampled to 8 kHz, all frames at once with FFTs (about 9 ms per second of
44.1 kHz speech, measured under load), which is all :func:`dynmodel.rendering.audio.warp_audio`
needs: the lowest f0 the voice reaches (:func:`lowest_f0`). It is checked against the true f0 of
pulse voices and against librosa's pyin in ``tests/rendering/test_pitch.py`` (median within
4 % on GRID and espeak voices: the two call different frames voiced at the edges of voicing).

References
----------
de Cheveigné, A. & Kawahara, H. (2002). YIN, a fundamental frequency estimator for speech and
music. JASA 111(4), 1917-1930.

Examples
--------
>>> import numpy as np
>>> from dynmodel.io.media import Audio
>>> from dynmodel.rendering.pitch import estimate_f0, lowest_f0
>>> t = np.arange(16000) / 16000
>>> voice = Audio(np.sign(np.sin(2 * np.pi * 110 * t)).astype(np.float32) * 0.3, 16000)
>>> times, f0 = estimate_f0(voice)
>>> round(float(np.nanmedian(f0)), 1)
110.0
>>> round(lowest_f0(voice))                      # 0.9 x the 5th percentile, at least 60 Hz
99
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from .._validation import check_range, check_type
from ..io.media import Audio

__all__ = ["estimate_f0", "lowest_f0", "F0_FLOOR"]

#: the lowest f0 the warp prepares for (a very low male voice; vocal fry below is not pitch)
F0_FLOOR = 60.0
_RATE = 8000


def _mono(audio: Audio) -> np.ndarray:
    check_type("audio", audio, Audio, "dynmodel.io.media.Audio")
    x = np.asarray(audio.samples, dtype=float)
    return x.mean(axis=1) if x.ndim == 2 else x


def estimate_f0(audio: Audio, fmin: float = 50.0, fmax: float = 500.0, hop: float = 0.01,
                threshold: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """f0 of every frame of a recording (YIN); NaN where the frame is not voiced.

    Parameters
    ----------
    audio : dynmodel.io.media.Audio
        Mono or ``(sample, channel)`` (channels are averaged).
    fmin, fmax : float
        Range of f0 searched, Hz.
    hop : float
        Seconds between frames.
    threshold : float
        A frame is voiced when its normalised difference dips below this (YIN's 0.1-0.2).

    Returns
    -------
    times : ndarray (frame,)
        Start of each frame's integration window, seconds.
    f0 : ndarray (frame,)
        Hz, NaN for unvoiced or silent frames.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> x = np.sin(2 * np.pi * 200 * np.arange(8000) / 8000).astype(np.float32)
    >>> round(float(np.nanmedian(estimate_f0(Audio(x, 8000))[1])), 1)
    200.0
    """
    x = _mono(audio)
    check_range("fmin", fmin, low=20.0, high=1000.0)
    check_range("fmax", fmax, low=fmin, high=_RATE / 4, low_inclusive=False)
    check_range("hop", hop, low=0.001, high=0.1)
    check_range("threshold", threshold, low=0.0, high=1.0, low_inclusive=False)
    rate = int(audio.rate)
    g = math.gcd(rate, _RATE)
    if rate != _RATE:
        x = signal.resample_poly(x, _RATE // g, rate // g)
    lag_max = int(math.ceil(_RATE / fmin)) + 1
    lag_min = max(2, int(math.floor(_RATE / fmax)))
    width = lag_max  # integration window: one period at fmin
    length = width + lag_max + 1
    step = max(1, int(round(hop * _RATE)))
    if x.size < length:
        return np.zeros(0), np.zeros(0)
    frames = np.lib.stride_tricks.sliding_window_view(x, length)[::step]
    n_fft = 1 << int(math.ceil(math.log2(width + length)))
    spec_a = np.fft.rfft(frames[:, :width], n_fft)
    spec_b = np.fft.rfft(frames, n_fft)
    r = np.fft.irfft(np.conj(spec_a) * spec_b, n_fft)[:, : lag_max + 1]
    energy = np.concatenate([np.zeros((frames.shape[0], 1)), np.cumsum(frames**2, axis=1)], axis=1)
    lags = np.arange(lag_max + 1)
    e_lag = energy[:, lags + width] - energy[:, lags]
    diff = np.maximum(e_lag[:, :1] + e_lag - 2 * r, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cmnd = diff[:, 1:] * lags[1:] / np.cumsum(diff[:, 1:], axis=1)
    cmnd = np.concatenate([np.ones((frames.shape[0], 1)), np.nan_to_num(cmnd, nan=1.0)], axis=1)
    band = cmnd[:, lag_min : lag_max]
    below = band < threshold
    voiced = below.any(axis=1)
    # the quietest frames are silence whatever their shape
    loud = e_lag[:, 0] > 1e-4 * max(float(np.percentile(e_lag[:, 0], 95)), 1e-20)
    voiced &= loud
    tau = lag_min + np.argmax(below, axis=1)
    for _ in range(lag_max):  # walk down to the bottom of the dip
        nxt = np.minimum(tau + 1, lag_max - 1)
        down = voiced & (cmnd[np.arange(tau.size), nxt] < cmnd[np.arange(tau.size), tau])
        if not down.any():
            break
        tau = np.where(down, nxt, tau)
    rows = np.arange(tau.size)
    t0 = np.clip(tau, 1, lag_max - 1)
    a, b, c = cmnd[rows, t0 - 1], cmnd[rows, t0], cmnd[rows, t0 + 1]
    denom = a - 2 * b + c
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.where(denom > 0, 0.5 * (a - c) / denom, 0.0)
    period = t0 + np.clip(shift, -0.5, 0.5)
    f0 = np.where(voiced, _RATE / period, np.nan)
    times = np.arange(frames.shape[0]) * step / _RATE
    return times, f0


def lowest_f0(audio: Audio, floor: float = F0_FLOOR, percentile: float = 5.0,
              margin: float = 0.9) -> float:
    """The lowest f0 to expect from a voice: ``margin`` x a low percentile of its f0, >= ``floor``.

    A recording with fewer than five voiced frames (noise, clicks, silence) gets ``floor``: the
    setting for the lowest voice, which is the safe side for pitch.

    Parameters
    ----------
    audio : dynmodel.io.media.Audio
    floor : float
        Hz; the result is never below it (60 Hz: the bottom of a low male voice).
    percentile : float
        Percentile of the voiced frames' f0 (5: a few octave-error frames do not decide).
    margin : float
        Factor below that percentile.

    Returns
    -------
    float
        Hz.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> lowest_f0(Audio(np.zeros(16000, np.float32), 16000))     # no voice: the floor
    60.0
    """
    check_range("floor", floor, low=20.0, high=500.0)
    check_range("percentile", percentile, low=0.0, high=50.0)
    check_range("margin", margin, low=0.5, high=1.0)
    _, f0 = estimate_f0(audio, fmin=min(50.0, floor))
    voiced = f0[np.isfinite(f0)]
    if voiced.size < 5:
        return float(floor)
    return float(max(floor, margin * np.percentile(voiced, percentile)))
