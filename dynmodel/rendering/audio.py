"""Warp speech with a video time map, keeping its pitch: WSOLA with time-varying anchor points.

The time map of a manipulated sequence gives, for every output frame ``k`` (shown at ``k / fps``
seconds), the source time ``time_map[k]`` in fractional frames of the source video. The same map,
read at audio rate, tells where in the source recording every output sample should come from;
WSOLA (waveform-similarity overlap-add, Verhelst & Roelands 1993) then builds the output from
short windows of the source taken at those anchor points, each window shifted by at most a few
milliseconds so that it continues the waveform of the previous one (no phasiness, pitch kept).
A speech event at source frame ``f`` lands at the output time where the time map reaches ``f``,
within the search tolerance plus a fraction of the hop (under 10 ms at rates up to 1.5 with the
defaults) — so audio and video stay in sync by construction.

Why our own WSOLA rather than a library (checked when this module was written):

- ``librosa.effects.time_stretch`` (phase vocoder) takes one constant rate, and ``audiotsm``
  (last release 2017) a speed set chunk by chunk; neither takes a time map (anchor points), which
  is what keeps every sound at the time of its frame.
- ``pytsmod`` does accept anchor points but has had no release since 2023 and is not a
  dependency of dynmodel.
- ``pyrubberband`` wraps the ``rubberband`` command-line program (``--timemap``); it is well
  kept and sounds good, but needs a system binary outside Python packaging, which a
  ``pip install dynmodel`` cannot provide.

WSOLA is short, needs nothing beyond numpy and numba, and its anchors make the sync exact up to
the tolerance, which is what a stimulus needs; its kernels below are private and numba-compiled.

References
----------
Verhelst, W. & Roelands, M. (1993). An overlap-add technique based on waveform similarity (WSOLA)
for high quality time-scale modification of speech. ICASSP, 554-557.
Driedger, J. & Müller, M. (2016). A review of time-scale modification of music signals.
Applied Sciences 6(2), 57.

Examples
--------
>>> import numpy as np
>>> from dynmodel.io.media import Audio
>>> from dynmodel.rendering.audio import warp_audio
>>> rate, fps = 16000, 25.0
>>> t = np.arange(rate) / rate                      # 1 s of a 220 Hz tone = 25 video frames
>>> tone = Audio(0.5 * np.sin(2 * np.pi * 220 * t).astype(np.float32), rate)
>>> time_map = np.arange(50) / 2.0                  # 50 output frames: twice as slow
>>> out = warp_audio(tone, time_map, fps)
>>> out.duration                                    # 50 frames at 25 fps
2.0
"""

from __future__ import annotations

import numba
import numpy as np

from ..io.media import Audio

__all__ = ["warp_audio", "sample_time_map", "time_map_duration"]


def _check_time_map(time_map, name: str = "time_map") -> np.ndarray:
    tm = np.asarray(time_map, dtype=float)
    if tm.ndim != 1:
        raise ValueError(f"Invalid value for {name!r}: expected a 1-d array, got shape {tm.shape}.")
    tm = tm[: _n_valid(tm)]
    if tm.size == 0:
        raise ValueError(f"Invalid value for {name!r}: it has no finite values.")
    if not np.isfinite(tm).all():
        raise ValueError(f"Invalid value for {name!r}: NaN is allowed only as padding at the end.")
    if tm.size > 1 and not (np.diff(tm) > 0).all():
        raise ValueError(f"Invalid value for {name!r}: it must be strictly increasing.")
    if tm[0] < 0:
        raise ValueError(f"Invalid value for {name!r}: source times must be >= 0, got {tm[0]:g}.")
    return tm


def _n_valid(tm: np.ndarray) -> int:
    """Number of values before the NaN padding at the end."""
    finite = np.isfinite(tm)
    if finite.all():
        return tm.size
    last = np.flatnonzero(finite)
    return int(last[-1]) + 1 if last.size else 0


def time_map_duration(time_map, fps: float) -> float:
    """Duration in seconds of the output that a time map describes (``n_frames / fps``)."""
    return _check_time_map(time_map).size / float(fps)


def sample_time_map(time_map, fps: float, rate: int, n_out: int | None = None) -> np.ndarray:
    """Source position (in samples) of every output sample, from a per-frame time map.

    The map is linear between output frames and extended past the last frame with the slope of
    its last step (slope 1 for a one-frame map), so the output lasts exactly ``n_frames / fps``.

    Parameters
    ----------
    time_map : array (frame,)
        Source time of each output frame, in fractional source frames; strictly increasing,
        NaN padding at the end allowed.
    fps : float
        Frame rate of both the source and the output video.
    rate : int
        Audio sample rate.
    n_out : int, optional
        Number of output samples (default ``round(n_frames / fps * rate)``).

    Returns
    -------
    ndarray (sample,)
        Fractional source sample index of each output sample.

    Examples
    --------
    >>> sample_time_map([0.0, 2.0, 4.0], fps=10.0, rate=10)   # 2x fast: one sample per frame
    array([0., 2., 4.])
    """
    tm = _check_time_map(time_map)
    if not fps > 0:
        raise ValueError(f"Invalid value for 'fps': must be positive, got {fps!r}.")
    slope = tm[-1] - tm[-2] if tm.size > 1 else 1.0
    frames_out = np.append(np.arange(tm.size, dtype=float), tm.size)
    frames_src = np.append(tm, tm[-1] + slope)
    if n_out is None:
        n_out = int(round(tm.size / fps * rate))
    t_out = np.arange(n_out) * (fps / rate)  # output samples in output frames
    return np.interp(t_out, frames_out, frames_src) * (rate / fps)


@numba.njit(cache=True)
def _wsola_positions(mono, centres, n_win, hop, tol):  # pragma: no cover - compiled
    """Chosen start (in the padded source) of every analysis window."""
    n = centres.size
    starts = np.empty(n, dtype=np.int64)
    pad = n_win + tol
    half = n_win // 2
    for m in range(n):
        anchor = int(np.floor(centres[m] + 0.5)) - half + pad
        if m == 0:
            starts[m] = anchor
            continue
        natural = starts[m - 1] + hop
        best_d, best_c = 0, -np.inf
        for d in range(-tol, tol + 1):
            c = 0.0
            s = anchor + d
            for i in range(n_win):
                c += mono[natural + i] * mono[s + i]
            if c > best_c:
                best_c, best_d = c, d
        starts[m] = anchor + best_d
    return starts


@numba.njit(cache=True)
def _overlap_add(x, starts, window, hop, n_out):  # pragma: no cover - compiled
    n_win = window.size
    half = n_win // 2
    y = np.zeros(n_out + n_win + hop)
    wsum = np.zeros(n_out + n_win + hop)
    for m in range(starts.size):
        o = m * hop  # output window start; centre m*hop - half lies at index m*hop in y - half
        for i in range(n_win):
            y[o + i] += window[i] * x[starts[m] + i]
            wsum[o + i] += window[i]
    out = np.empty(n_out)
    for i in range(n_out):
        w = wsum[i + half]
        out[i] = y[i + half] / w if w > 1e-8 else 0.0
    return out


def warp_audio(
    audio: Audio,
    time_map,
    fps: float,
    window: float = 0.032,
    tolerance: float = 0.005,
    overlap: int = 4,
) -> Audio:
    """Time-scale the speech of a sequence by its video time map, keeping the pitch (WSOLA).

    Parameters
    ----------
    audio : dynmodel.io.media.Audio
        The source sequence's audio, starting with its first video frame; mono or
        ``(sample, channel)``.
    time_map : array (frame,)
        Source time (fractional frames of the source video) of each output frame; strictly
        increasing, NaN padding at the end allowed.
    fps : float
        Frame rate of the source and the output video.
    window : float
        WSOLA window length in seconds (32 ms: three periods of a low voice).
    tolerance : float
        Largest shift in seconds of a window from its anchor. It trades pitch against sync: the
        search must span a pitch period for a window to continue the waveform (5 ms each way
        covers voices down to 100 Hz), and a sound can come out up to about this much plus a
        fraction of the hop away from its mapped time. Measured on the GRID voices and on clicks
        (``tests/rendering/test_audio.py``): with the defaults, the median F0 of speech moves by about
        1 % (at most 4.4 %, low male voices) and clicks land within 8.2 ms at rates from 1/1.5 to
        1.5 (12.6 ms at 2); ``window=0.024, tolerance=0.004`` keeps clicks within 9 ms up to a rate
        of 2 but shifts low voices' F0 by 4-8 %.
    overlap : int
        Windows overlapping each output sample (4: a hop of a quarter window). More overlap
        keeps short events (plosives, clicks) that a speed-up would otherwise drop.

    Returns
    -------
    dynmodel.io.media.Audio
        The warped audio, lasting exactly ``n_frames / fps`` seconds, at the source's rate.
        Source samples beyond the recording's end are silence.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> rate, fps = 16000, 25.0
    >>> t = np.arange(rate) / rate
    >>> tone = Audio(np.sin(2 * np.pi * 200 * t).astype(np.float32), rate)  # 1 s at 200 Hz
    >>> slow = warp_audio(tone, np.linspace(0.0, 24.0, 50), fps)  # 25 frames played over 50
    >>> slow.duration
    2.0
    >>> spectrum = np.abs(np.fft.rfft(slow.samples))
    >>> float(np.fft.rfftfreq(len(slow.samples), 1 / rate)[spectrum.argmax()])  # pitch kept
    200.0
    """
    if not isinstance(audio, Audio):
        raise TypeError(f"'audio' must be a dynmodel.io.media.Audio, got {type(audio).__name__}.")
    samples = np.asarray(audio.samples, dtype=np.float64)
    if samples.ndim not in (1, 2) or samples.shape[0] == 0:
        raise ValueError(f"Invalid value for 'audio': expected (sample,) or (sample, channel) with "
                         f"samples, got shape {samples.shape}.")
    if not np.isfinite(samples).all():
        raise ValueError("Invalid value for 'audio': the samples contain NaN or infinite values.")
    if not 0 < window < 1:
        raise ValueError(f"Invalid value for 'window': allowed is 0 < window < 1 s, got {window!r}.")
    if overlap not in (2, 4, 8):
        raise ValueError(f"Invalid value for 'overlap': allowed are 2, 4, 8, got {overlap!r}.")
    if not 0 <= tolerance < window / 2:
        raise ValueError(f"Invalid value for 'tolerance': allowed is 0 <= tolerance < window/2 "
                         f"({window / 2:g} s), got {tolerance!r}.")
    rate = int(audio.rate)
    tm = _check_time_map(time_map)
    n_out = int(round(tm.size / fps * rate))
    n_win = max(8, int(round(window * rate)) // overlap * overlap)
    hop = n_win // overlap
    tol = int(round(tolerance * rate))
    src = sample_time_map(tm, fps, rate, n_out)
    # one analysis window centred on the source position of every output window centre
    centres = np.interp(np.arange(0, n_out + hop, hop), np.arange(n_out), src)
    channels = samples[:, None] if samples.ndim == 1 else samples
    pad = n_win + tol
    # room past the end for the last window and its natural continuation
    extra = int(max(0.0, centres.max() - channels.shape[0])) + n_win + tol + hop + 1
    padded = np.pad(channels, ((pad, pad + extra), (0, 0)))
    mono = np.ascontiguousarray(padded.mean(axis=1))
    starts = _wsola_positions(mono, centres, n_win, hop, tol)
    win = np.hanning(n_win + 1)[:-1]  # periodic Hann: constant overlap-add at 1/2, 1/4, 1/8 hops
    out = np.stack(
        [_overlap_add(np.ascontiguousarray(padded[:, c]), starts, win, hop, n_out)
         for c in range(channels.shape[1])],
        axis=1,
    )
    out = out[:, 0] if samples.ndim == 1 else out
    return Audio(samples=out.astype(np.float32), rate=rate)
