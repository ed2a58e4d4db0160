"""Measuring audio-video sync: clicks in audio, mouth opening against the speech envelope.

These are the measurements that show a stimulus is in sync: a click placed at a known frame of
the source must land where the time map sends that frame, and the lag between how far the mouth
is open and how loud the speech is must be the same before and after a timing manipulation.

Examples
--------
>>> import numpy as np
>>> from dynmodel.io.media import Audio
>>> from dynmodel.rendering.sync import detect_clicks, envelope_lag
>>> x = np.zeros(16000, dtype=np.float32); x[[4000, 12000]] = 1.0
>>> detect_clicks(Audio(x, 16000))
array([0.25, 0.75])
>>> t = np.arange(100.0)
>>> syllables = lambda u: sum(np.exp(-0.5 * ((u - c) / 3) ** 2) for c in (15, 32, 50, 61, 80))
>>> mouth, speech = syllables(t), syllables(t - 2)        # speech 2 frames after the mouth
>>> round(envelope_lag(mouth, speech), 2)
2.0
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy import signal
from scipy.ndimage import uniform_filter1d

from .. import _dims as D
from ..io.media import Audio

__all__ = ["detect_clicks", "speech_envelope", "mouth_opening", "envelope_lag"]


def _mono(audio: Audio) -> np.ndarray:
    if not isinstance(audio, Audio):
        raise TypeError(f"'audio' must be a dynmodel.io.media.Audio, got {type(audio).__name__}.")
    x = np.asarray(audio.samples, dtype=float)
    return x.mean(axis=1) if x.ndim == 2 else x


def detect_clicks(audio: Audio, threshold: float = 0.5, min_separation: float = 0.05) -> np.ndarray:
    """Times in seconds of the clicks (isolated peaks) in an audio signal.

    A click is a local maximum of ``|x|`` above ``threshold`` times the largest ``|x|``; peaks
    closer than ``min_separation`` seconds are one click (the largest), which merges the copies
    that overlap-add leaves within one window.

    Parameters
    ----------
    audio : dynmodel.io.media.Audio
    threshold : float
        Fraction (0, 1] of the largest absolute sample that a click must reach.
    min_separation : float
        Seconds between two distinct clicks.

    Returns
    -------
    ndarray
        Click times, seconds, increasing.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> x = np.zeros(16000, np.float32)
    >>> x[[4000, 12000]] = 1.0  # clicks at 0.25 s and 0.75 s
    >>> detect_clicks(Audio(x, 16000)).tolist()
    [0.25, 0.75]
    """
    x = np.abs(_mono(audio))
    if not 0 < threshold <= 1:
        raise ValueError(f"Invalid value for 'threshold': allowed is (0, 1], got {threshold!r}.")
    if x.size == 0 or x.max() == 0:
        return np.zeros(0)
    distance = max(1, int(round(min_separation * audio.rate)))
    peaks, _ = signal.find_peaks(np.pad(x, 1), height=threshold * x.max(), distance=distance)
    return (peaks - 1) / float(audio.rate)


def speech_envelope(audio: Audio, fps: float, n_frames: int | None = None) -> np.ndarray:
    """Loudness of the speech at every video frame: RMS over one frame period centred on it.

    Parameters
    ----------
    audio : dynmodel.io.media.Audio
    fps : float
        Video frame rate; frame ``k`` is at ``k / fps`` seconds.
    n_frames : int, optional
        Number of frames (default: as many as the audio lasts).

    Returns
    -------
    ndarray (frame,)
        RMS amplitude, band-passed to the speech band (100 Hz - 4 kHz, or below Nyquist).

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> rate = 16000
    >>> t = np.arange(rate) / rate
    >>> tone = (np.sin(2 * np.pi * 440 * t) * (t >= 0.5)).astype(np.float32)  # silent, then a tone
    >>> env = speech_envelope(Audio(tone, rate), fps=25.0)
    >>> len(env), bool(env[5] < 0.01 < env[20])
    (25, True)
    """
    x = _mono(audio)
    rate = float(audio.rate)
    if not fps > 0:
        raise ValueError(f"Invalid value for 'fps': must be positive, got {fps!r}.")
    high = min(4000.0, 0.45 * rate)
    sos = signal.butter(4, [100.0, high], btype="bandpass", fs=rate, output="sos")
    x = signal.sosfiltfilt(sos, x) if x.size > 30 else x
    power = np.concatenate([[0.0], np.cumsum(x * x)])
    if n_frames is None:
        n_frames = int(np.floor(x.size / rate * fps))
    centres = np.arange(n_frames) / fps * rate
    half = rate / fps / 2
    lo = np.clip(np.round(centres - half).astype(int), 0, x.size)
    hi = np.clip(np.round(centres + half).astype(int), 0, x.size)
    n = np.maximum(hi - lo, 1)
    return np.sqrt((power[hi] - power[lo]) / n)


def mouth_opening(landmarks, upper: int = 62, lower: int = 66) -> xr.DataArray | np.ndarray:
    """Distance between the inner lips at every frame (dlib 68 points 62 and 66 by default).

    Parameters
    ----------
    landmarks : xarray.DataArray (..., frame, landmark, axis) or ndarray (frame, landmark, axis)
        Landmark positions.
    upper, lower : int
        Indices of the inner upper-lip and lower-lip midpoints.

    Returns
    -------
    Same type as ``landmarks`` without the landmark and axis dims: the opening in pixels.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> opening = mouth_opening(load_grid_landmarks(["lbbc2a"]).landmarks)
    >>> opening.dims, bool(opening.max() > opening.min())
    (('sequence', 'frame'), True)
    """
    if isinstance(landmarks, xr.DataArray):
        diff = landmarks.isel({D.LANDMARK: lower}) - landmarks.isel({D.LANDMARK: upper})
        return np.sqrt((diff**2).sum(D.AXIS, skipna=False)).rename("mouth_opening")
    lm = np.asarray(landmarks, dtype=float)
    if lm.ndim != 3 or lm.shape[1] <= max(upper, lower):
        raise ValueError(f"Invalid value for 'landmarks': expected (frame, landmark, axis) with "
                         f"more than {max(upper, lower)} landmarks, got shape {lm.shape}.")
    return np.linalg.norm(lm[:, lower] - lm[:, upper], axis=-1)


def envelope_lag(mouth, speech, max_lag: float = 5.0, detrend: int | None = 13) -> float:
    """Lag in frames of the speech envelope behind the mouth opening (cross-correlation peak).

    NaN frames are bridged by linear interpolation; each signal loses its slow trend (its moving
    average over ``detrend`` frames, about half a second at 25 fps: the slow rise and fall of a
    whole sentence otherwise decides the peak) and the ``detrend // 2`` frames at each end, where
    that average is lopsided, and is z-scored; the peak of their normalised
    cross-correlation within ``±max_lag`` frames is refined to a fraction of a frame with a
    parabola through its neighbours. Positive: the sound follows the mouth.

    Parameters
    ----------
    mouth, speech : array (frame,)
        Signals sampled at the same frames.
    max_lag : float
        Largest lag searched, in frames.
    detrend : int or None
        Width in frames of the moving average removed first (None: none).

    Returns
    -------
    float
        Lag in frames.

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.arange(100)
    >>> mouth = np.sin(frames / 3.0)
    >>> speech = np.sin((frames - 2) / 3.0)  # the same signal, two frames later
    >>> round(envelope_lag(mouth, speech), 1)
    2.0
    """
    n_a, n_b = np.size(mouth), np.size(speech)
    if n_a != n_b:
        raise ValueError(f"'mouth' and 'speech' must have the same number of frames, got "
                         f"{n_a} and {n_b}.")
    a = _prepare(mouth, "mouth", detrend)
    b = _prepare(speech, "speech", detrend)
    m = int(np.ceil(max_lag))
    if not 0 < m < a.size - 1:
        raise ValueError(f"Invalid value for 'max_lag': allowed is 0 < max_lag < {a.size - 1}, "
                         f"got {max_lag!r}.")
    lags = np.arange(-m, m + 1)
    cc = np.array([_corr_at(a, b, lag) for lag in lags])
    k = int(np.argmax(cc))
    if 0 < k < cc.size - 1:
        y0, y1, y2 = cc[k - 1], cc[k], cc[k + 1]
        denom = y0 - 2 * y1 + y2
        offset = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
        return float(lags[k] + offset)
    return float(lags[k])


def _corr_at(a: np.ndarray, b: np.ndarray, lag: int) -> float:
    """Correlation of a[t] with b[t + lag] over the overlap."""
    if lag >= 0:
        x, y = a[: a.size - lag], b[lag:]
    else:
        x, y = a[-lag:], b[: b.size + lag]
    x = x - x.mean()
    y = y - y.mean()
    denom = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / denom) if denom > 0 else 0.0


def _prepare(x, name: str, detrend: int | None = None) -> np.ndarray:
    x = np.asarray(x, dtype=float).ravel()
    ok = np.isfinite(x)
    if ok.sum() < 3:
        raise ValueError(f"Invalid value for {name!r}: fewer than 3 finite frames.")
    if not ok.all():
        idx = np.arange(x.size)
        x = np.interp(idx, idx[ok], x[ok])
    if np.ptp(x) == 0:
        raise ValueError(f"Invalid value for {name!r}: the signal is constant, so it has no lag.")
    if detrend:
        if not 1 < int(detrend) < x.size // 2:
            raise ValueError(f"Invalid value for 'detrend': allowed is None or 1 < detrend < "
                             f"{x.size // 2} (half the frames), got {detrend!r}.")
        half = int(detrend) // 2
        x = (x - uniform_filter1d(x, int(detrend), mode="nearest"))[half : x.size - half]
    return (x - x.mean()) / x.std()
