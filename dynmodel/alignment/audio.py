"""Audio features at the video frame rate: MFCCs of each clip's own speech track.

The speech is in every clip, and it carries the timing of the words far more sharply than
landmarks that jitter. :func:`mfcc` computes mel-frequency cepstral coefficients (the standard
recipe: pre-emphasis, Hann window, power spectrum, triangular mel filterbank, log, orthonormal
DCT-II) with one analysis window centred on every video frame, so the features share the
frames of the face trajectories. :func:`audio_trajectories` decodes the audio of every sequence
of a trajectories dataset (its ``source`` video, through :func:`dynmodel.io.media.read_audio`)
and returns a ``trajectories`` dataset of MFCCs (``space="audio"``), with the cepstral mean of
each clip removed (cepstral mean normalisation: speaker and channel differences out).

Examples
--------
>>> import numpy as np
>>> rate, fps = 16000, 25.0
>>> t = np.arange(rate) / rate
>>> tone = np.sin(2 * np.pi * 440 * t) * (t > 0.5)   # silence, then a tone
>>> c = mfcc(tone, rate, fps, n_frames=25)
>>> c.shape
(25, 13)
>>> bool(c[20, 0] > c[5, 0] + 10)    # c0 follows the log energy
True
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr
from scipy.fft import dct, rfft

from .. import _dims as D
from .._validation import check_int, check_range
from ..datasets import trajectories_dataset

__all__ = ["mel_filterbank", "mfcc", "audio_trajectories"]


def _hz_to_mel(f):
    return 2595.0 * np.log10(1.0 + np.asarray(f, dtype=float) / 700.0)


def _mel_to_hz(m):
    return 700.0 * (10.0 ** (np.asarray(m, dtype=float) / 2595.0) - 1.0)


def mel_filterbank(n_mels: int, n_fft: int, rate: int, f_min: float = 0.0, f_max: float | None = None) -> np.ndarray:
    """Triangular filters equally spaced on the (HTK) mel scale, ``(n_mels, n_fft // 2 + 1)``.

    Parameters
    ----------
    n_mels : int
        Number of filters.
    n_fft : int
        FFT length.
    rate : int
        Sampling rate, Hz.
    f_min, f_max : float
        Frequency range, Hz (``f_max`` defaults to half the rate).

    Returns
    -------
    ndarray
        Filter weights over the FFT bins (peak 1).

    Examples
    --------
    >>> fb = mel_filterbank(26, 512, 16000)
    >>> fb.shape, float(fb.max())
    ((26, 257), 1.0)
    """
    f_max = rate / 2.0 if f_max is None else float(f_max)
    edges = _mel_to_hz(np.linspace(_hz_to_mel(f_min), _hz_to_mel(f_max), n_mels + 2))
    freqs = np.arange(n_fft // 2 + 1) * rate / n_fft
    lower, centre, upper = edges[:-2, None], edges[1:-1, None], edges[2:, None]
    rising = (freqs[None] - lower) / (centre - lower)
    falling = (upper - freqs[None]) / (upper - centre)
    fb = np.clip(np.minimum(rising, falling), 0.0, None)
    return fb / fb.max(axis=1, keepdims=True).clip(min=1e-12)


def mfcc(samples, rate: int, fps: float, n_frames: int | None = None, n_mfcc: int = 13, n_mels: int = 26,
         window_frames: float = 2.0, pre_emphasis: float = 0.97, f_min: float = 60.0,
         f_max: float | None = 7600.0) -> np.ndarray:
    """MFCCs with one analysis window centred on each video frame.

    Frame k of the video is taken to start at ``k / fps`` s (as the time coordinate of the
    trajectories says); its window is centred there and spans ``window_frames`` video frames
    (Hann window; zero padding beyond the ends of the track).

    Parameters
    ----------
    samples : array-like (sample,)
        Mono audio, float.
    rate : int
        Sampling rate, Hz.
    fps : float
        Video frame rate.
    n_frames : int, optional
        Number of video frames (default: as many as the audio lasts).
    n_mfcc, n_mels : int
        Cepstral coefficients kept (c0, the log energy, included) and mel filters.
    window_frames : float
        Window length in video frames (2: 80 ms at 25 fps).
    pre_emphasis : float
        First-order pre-emphasis ``x[n] - a x[n-1]``.
    f_min, f_max : float
        Range of the mel filterbank, Hz (``f_max`` is capped at half the rate).

    Returns
    -------
    ndarray (n_frames, n_mfcc)

    Examples
    --------
    >>> import numpy as np
    >>> mfcc(np.zeros(16000), 16000, 25.0).shape
    (25, 13)
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"'samples' must be a non-empty mono signal (1-D), got shape {x.shape}.")
    rate = check_int("rate", rate, low=1)
    fps = check_range("fps", fps, low=0.0, low_inclusive=False)
    n_mfcc = check_int("n_mfcc", n_mfcc, low=1)
    n_mels = check_int("n_mels", n_mels, low=n_mfcc)
    if n_frames is None:
        n_frames = int(np.floor(x.size / rate * fps))
    n_frames = check_int("n_frames", n_frames, low=1)
    x = np.r_[x[0], x[1:] - pre_emphasis * x[:-1]]
    win = max(8, int(round(window_frames * rate / fps)))
    n_fft = 1 << int(np.ceil(np.log2(win)))
    half = win // 2
    padded = np.r_[np.zeros(half), x, np.zeros(win + int(np.ceil(n_frames * rate / fps)))]
    starts = np.round(np.arange(n_frames) * rate / fps).astype(int)  # centre k/fps ↔ padded index start+half
    frames = padded[starts[:, None] + np.arange(win)[None]] * np.hanning(win)[None]
    power = np.abs(rfft(frames, n=n_fft, axis=1)) ** 2
    f_max = rate / 2.0 if f_max is None else min(float(f_max), rate / 2.0)
    mel = power @ mel_filterbank(n_mels, n_fft, rate, f_min, f_max).T
    log_mel = np.log(np.maximum(mel, 1e-10))
    return dct(log_mel, type=2, norm="ortho", axis=1)[:, :n_mfcc]


def audio_trajectories(trajectories: xr.Dataset, n_mfcc: int = 13, rate: int = 16000, sources=None,
                       mean_normalise: bool = True) -> xr.Dataset:
    """MFCCs of every sequence's own audio track on the sequence's video frames.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` (or ``landmarks``) dataset; its ``source`` coordinate names each
        sequence's video (or audio) file, and ``fps`` / ``n_frames`` give the frames.
    n_mfcc : int
        Coefficients per frame (c0 included).
    rate : int
        The audio is decoded and resampled to this rate (Hz).
    sources : dict of str to path, optional
        Files to read instead of the ``source`` coordinate, by sequence name.
    mean_normalise : bool
        Remove each clip's mean of every coefficient (cepstral mean normalisation).

    Returns
    -------
    xarray.Dataset
        Of kind ``trajectories`` with ``space="audio"``: ``trajectory(sequence, frame, mode)``
        holds the MFCCs (mode k = coefficient c(k-1)); attrs say how they were made.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> lm = load_grid_landmarks(["lbbc2a"])
    >>> audio = audio_trajectories(lm)
    >>> dict(audio.sizes), audio.attrs["space"]
    ({'sequence': 1, 'frame': 75, 'mode': 13}, 'audio')
    """
    from ..datasets import frame_rate
    from ..io.media import read_audio

    fps = frame_rate(trajectories)  # one rate (dm.align resamples mixed rates first); never guessed
    names = [str(n) for n in trajectories[D.SEQUENCE].values]
    files = {}
    for k, name in enumerate(names):
        if sources is not None and name in sources:
            files[name] = os.fspath(sources[name])
        elif D.SOURCE in trajectories.coords and str(trajectories[D.SOURCE].values[k]):
            files[name] = str(trajectories[D.SOURCE].values[k])
        else:
            raise ValueError(f"sequence {name!r} has no source file to read its audio from: give "
                             f"'sources' ({{name: path}}) or a 'source' coordinate.")
    feats = {}
    for name in names:
        n = int(trajectories[D.N_FRAMES].sel({D.SEQUENCE: name}))
        audio = read_audio(files[name], rate=rate)
        c = mfcc(audio.samples, audio.rate, fps, n_frames=n, n_mfcc=n_mfcc)
        feats[name] = c - c.mean(axis=0) if mean_normalise else c
    get = (lambda coord: [str(v) for v in trajectories[coord].values] if coord in trajectories.coords else None)
    return trajectories_dataset(
        feats, fps=fps, space="audio", speakers=get(D.SPEAKER), utterances=get(D.UTTERANCE),
        sources=[files[n] for n in names],
        attrs={"features": f"MFCC c0-c{n_mfcc - 1} ({rate} Hz, Hann window of 2 video frames centred on each "
                           f"frame, 26 mel filters 60-7600 Hz{', cepstral mean removed per clip' if mean_normalise else ''})"},
    )
