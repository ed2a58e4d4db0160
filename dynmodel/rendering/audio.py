"""Warp speech with a video time map, keeping its pitch: WSOLA with time-varying anchor points.

The time map of a manipulated sequence gives, for every output frame ``k`` (shown at ``k / fps``
seconds), the source time ``time_map[k]`` in fractional frames of the source video. The same map,
read at audio rate, tells where in the source recording every output sample should come from;
WSOLA (waveform-similarity overlap-add, Verhelst & Roelands 1993) then builds the output from
short windows of the source taken at those anchor points, each window shifted by at most a few
milliseconds so that it continues the waveform of the previous one (no phasiness, pitch kept).
A speech event at source frame ``f`` lands at the output time where the time map reaches ``f``,
within the search tolerance (half a pitch period at the voice's lowest f0, at most 8.3 ms), and
sharp transients (clicks, bursts) within a few ms, the windows around them being pinned to
their anchors — so audio and video stay in sync by construction.

The window and the search follow the voice (:func:`voice_parameters`, from a quick YIN estimate
of the clip's lowest f0 in :mod:`dynmodel.rendering.pitch`): the search spans a whole pitch
period, so each window continues the waveform in phase even for a 60 Hz voice stretched 2.5x.

Why WSOLA, and our own (measured in ``benchmarks/bench_audio.py``, see benchmarks/README.md):

- Rubber Band (``rubberband --timemap``, Debian ``rubberband-cli``) takes a time map and keeps
  the pitch as well, but is a system binary outside Python packaging, 4x slower through files,
  and does not give the exact length asked for.
- pytsmod's WSOLA takes anchor points and gives the same results with the same settings, but
  its search is 1.7x slower and it has had no release since 2023; its TD-PSOLA and librosa's
  phase vocoder take one constant rate only, not a time map.
- A pitch-synchronous method needs pitch marks, which fail on creaky and unvoiced speech; with
  the search set to the voice WSOLA already keeps the pitch (GRID and espeak voices, local
  stretch 0.5-2.5: median f0 change per frame within 0.6 %, 94-100 % of the voiced frames stay
  voiced, >= 80 % within 50 cents but on one fast-gliding clip at x0.5), and its anchors keep
  sync. pytsmod's TD-PSOLA with pyin pitch marks did no better on pitch at a constant x1.5.
  Our own TD-PSOLA along the time map (``method="psola"``, :mod:`dynmodel.rendering.psola`)
  for the voiced sped-up parts passes the same 35 of the 36 benchmark cases and misses the
  same one (76.6 % within 50 cents, WSOLA 77.1 %); in every voiced part it passes 32.
- A phase vocoder with identity phase locking (Laroche & Dolson 1999) along the map
  (``benchmarks/phase_vocoder.py``) keeps the pitch as well or better (worst median f0 change
  0.0 %) but smears or doubles clicks where the map speeds up; with the frames around each
  transient read at rate 1 it keeps clicks within 0.6 ms and passes the same 35 cases, misses
  the same one by one frame (79.6 %), at 3.3x WSOLA's time. That one (GRID ``bbaf2n`` at x0.5)
  is decided by frames whose pyin window hears >= 270 cents of glide, which an exact warp
  misses too (``benchmarks/audio_hard_case.py``).

WSOLA needs nothing beyond numpy, scipy and numba; its kernels below are private and compiled.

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
from scipy import signal
from scipy.ndimage import maximum_filter1d

from .._validation import check_option, check_range, check_type
from ..alignment.timemap import check_time_map
from ..io.media import Audio
from .pitch import lowest_f0 as lowest_f0_of
from .psola import psola

__all__ = ["warp_audio", "voice_parameters", "sample_time_map", "time_map_duration"]

#: pitch periods per WSOLA window at the lowest f0 of the voice
PERIODS_PER_WINDOW = 2.0
#: shortest window, seconds (two periods of a 60 Hz voice would be 33 ms)
MIN_WINDOW = 0.032
#: smallest search tolerance, seconds: a search spanning just one period of a high voice can
#: miss the in-phase position at its ends (a 440 Hz tone stretched 1.5x: 0.195 % off, 0.06 % at 4 ms)
MIN_TOLERANCE = 0.004
#: ``method="psola"`` uses TD-PSOLA where the local stretch is below this (a speed-up)
PSOLA_BELOW = 0.8
#: rate of the coarse first pass of the search, Hz (the search ends at full rate)
COARSE_RATE = 5500


def _check_time_map(time_map, name: str = "time_map") -> np.ndarray:
    """The time map without its NaN padding at the end, checked by the one time-map check
    (:func:`dynmodel.alignment.timemap.check_time_map`)."""
    tm = np.asarray(time_map, dtype=float)
    if tm.ndim != 1:
        raise ValueError(f"Invalid value for {name!r}: expected a 1-d array, got shape {tm.shape}.")
    tm = tm[: _n_valid(tm)]
    if tm.size == 0:
        raise ValueError(f"Invalid value for {name!r}: it has no finite values.")
    if not np.isfinite(tm).all():
        raise ValueError(f"Invalid value for {name!r}: NaN is allowed only as padding at the end.")
    return check_time_map(tm, name)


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
def _dot(a, i0, b, j0, n):  # pragma: no cover - compiled
    c = 0.0
    for i in range(n):
        c += a[i0 + i] * b[j0 + i]
    return c


@numba.njit(cache=True)
def _refine(mono, natural, anchor, n_win, lo, hi):  # pragma: no cover - compiled
    best_d, best_c = 0, -np.inf
    for d in range(lo, hi + 1):
        c = _dot(mono, natural, mono, anchor + d, n_win)
        if c > best_c:
            best_c, best_d = c, d
    return best_d


@numba.njit(cache=True)
def _wsola_positions(mono, coarse, q, centres, n_win, hop, tol, fixed):  # pragma: no cover - compiled
    """Chosen start (in the padded source) of every analysis window.

    The shift of each window from its anchor maximises its cross-correlation with the natural
    continuation of the previous window: first every ``q``-th shift on ``coarse`` (the source
    low-passed and decimated by ``q``), then every shift within ``q`` of the two best at full rate.
    A window with ``fixed[m] >= 0`` starts there (see ``_transient_starts``).
    """
    n = centres.size
    starts = np.empty(n, dtype=np.int64)
    pad = n_win + tol
    half = n_win // 2
    n_coarse = n_win // q
    for m in range(n):
        anchor = int(np.floor(centres[m] + 0.5)) - half + pad
        if fixed[m] >= 0:
            starts[m] = fixed[m]
            continue
        if m == 0:
            starts[m] = anchor
            continue
        natural = starts[m - 1] + hop
        if q == 1:
            starts[m] = anchor + _refine(mono, natural, anchor, n_win, -tol, tol)
            continue
        # candidates a multiple of q from the natural continuation, so that both sit at the
        # same phase of the decimation grid; the two best coarse peaks are refined at full rate
        # (the best coarse one may be a peak cut by the tolerance)
        first = -((natural - anchor + tol) // q)  # ceil((anchor - tol - natural) / q)
        last = (anchor + tol - natural) // q
        if last < first:
            starts[m] = anchor + _refine(mono, natural, anchor, n_win, -tol, tol)
            continue
        k1, c1, k2, c2 = first, -np.inf, first, -np.inf
        for k in range(first, last + 1):
            c = _dot(coarse, natural // q, coarse, natural // q + k, n_coarse)
            if c > c1:
                if abs(k - k1) > 1:
                    k2, c2 = k1, c1
                k1, c1 = k, c
            elif c > c2 and abs(k - k1) > 1:
                k2, c2 = k, c
        best_d, best_c = 0, -np.inf
        for k in (k1, k2):
            d = natural + k * q - anchor
            lo, hi = max(-tol, d - q), min(tol, d + q)
            for e in range(lo, hi + 1):
                c = _dot(mono, natural, mono, anchor + e, n_win)
                if c > best_c:
                    best_c, best_d = c, e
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


def _transients(mono: np.ndarray, rate: int, ratio: float = 20.0) -> np.ndarray:
    """Source samples where a sharp transient (click, burst) starts.

    The energy of the first difference (the high frequencies) in a 1 ms frame is ``ratio``
    times the largest of the 20 ms before it (frames ``t-21 .. t-2``: longer than a pitch period,
    so the glottal pulses of a voice are not transients) and reaches 5 % of the loudest frames'
    level; transients closer than 20 ms are one.
    """
    step = max(1, rate // 1000)
    d = np.diff(mono, prepend=mono[:1])
    n = d.size // step
    if n < 24:
        return np.zeros(0, dtype=np.int64)
    e = (d[: n * step].reshape(n, step) ** 2).sum(axis=1)
    # largest of frames t-21 .. t-2: a max over 20 frames (t-10 .. t+9), moved 11 frames later
    before = np.concatenate([np.full(11, np.inf), maximum_filter1d(e, 20, mode="nearest")[:-11]])
    loud = 0.05 * np.percentile(e, 99.5)
    hits = np.flatnonzero((e > ratio * before) & (e > loud) & (e > 0))
    keep = []
    for h in hits:
        if not keep or h - keep[-1] >= 20:
            keep.append(h)
    return np.asarray(keep, dtype=np.int64) * step


def _transient_starts(onsets, centres, n_win, hop, tol) -> np.ndarray:
    """Fixed starts (padded source) of the windows around each transient; -1 for the others.

    The window whose source centre is nearest a transient takes its anchor (no shift), so the
    transient lands at its mapped time; the windows that overlap it (half the overlap on each
    side) take the positions that continue it exactly (one hop apart, the source played at rate
    1 for about a window), so that their copies of the transient coincide instead of smearing
    it over ``stretch x window`` — whatever the search tolerance, which may be smaller.
    """
    pad = n_win + tol
    anchors = np.floor(centres + 0.5).astype(np.int64) - n_win // 2 + pad
    fixed = np.full(centres.size, -1, dtype=np.int64)
    reach = max(1, (n_win // hop) // 2)
    for p in onsets:
        k = int(np.clip(np.searchsorted(centres, p), 1, centres.size - 1))
        k = k - 1 if abs(centres[k - 1] - p) < abs(centres[k] - p) else k
        if fixed[k] >= 0:
            continue
        for j in range(max(0, k - reach), min(centres.size, k + reach + 1)):
            if fixed[j] < 0:
                fixed[j] = anchors[k] + (j - k) * hop
    return fixed


def voice_parameters(lowest: float, periods: float = PERIODS_PER_WINDOW) -> tuple[float, float]:
    """WSOLA window and search tolerance (seconds) for a voice whose f0 goes down to ``lowest``.

    The search spans ``±tolerance`` = one pitch period at ``lowest`` (so a window can always be
    placed in phase with the waveform it continues), at least ± 4 ms, and the window holds
    ``periods`` periods, at least 32 ms.

    Parameters
    ----------
    lowest : float
        The lowest f0 expected, Hz (see :func:`dynmodel.rendering.pitch.lowest_f0`).
    periods : float
        Pitch periods per window (at least 2).

    Returns
    -------
    window, tolerance : float
        Seconds.

    Examples
    --------
    >>> [round(v, 4) for v in voice_parameters(60.0)]      # a very low male voice
    [0.0333, 0.0083]
    >>> [round(v, 4) for v in voice_parameters(200.0)]     # a female voice
    [0.032, 0.004]
    """
    lowest = check_range("lowest", lowest, low=20.0, high=2000.0)
    periods = check_range("periods", periods, low=2.0, high=20.0)
    period = 1.0 / lowest
    return max(MIN_WINDOW, periods * period), max(MIN_TOLERANCE, 0.5 * period)


def warp_audio(
    audio: Audio,
    time_map,
    fps: float,
    window: float | None = None,
    tolerance: float | None = None,
    overlap: int = 4,
    lowest_f0: float | None = None,
    method: str = "wsola",
) -> Audio:
    """Time-scale the speech of a sequence by its video time map, keeping the pitch (WSOLA).

    The window and the search follow the voice: unless given, the lowest f0 of the recording is
    estimated (:func:`dynmodel.rendering.pitch.lowest_f0`: YIN, 0.9 x its 5th percentile, never
    below 60 Hz) and :func:`voice_parameters` gives a search of ± half a pitch period at that f0
    (the shifts tried cover one whole period; at least ± 4 ms) and a window of two periods (at
    least 32 ms; four periods kept the pitch no better and smeared clicks at stretches of 2).
    The former fixed defaults (32 ms, ± 5 ms) cannot reach a whole period of a voice below
    100 Hz: a 62-75 Hz voice stretched by up to 2.5 kept 49-67 % of its frames within 50 cents
    with them, 100 % with these (``tests/rendering/test_audio.py``); the espeak-ng low male
    voice ``en+m3 -p 20`` (f0 56-98 Hz) along a x1.3 map with local stretch 0.93-2.2 came out
    without a pitch (pyin) in 23 % of its voiced frames with them, 5 % with these
    (``tests/rendering/test_audio_speech.py``).

    Sharp transients (clicks, plosive bursts: a jump of the high-frequency energy over the
    20 ms before) are kept in sync whatever the stretch: the window nearest one is not shifted
    and the windows overlapping it continue it exactly, so its copies coincide instead of
    smearing over ``stretch x window`` (clicks on speech within 3.8 ms of their mapped time at
    local stretches 0.5-2.5, ``benchmarks/bench_audio.py``; up to 16 ms without). Other sounds
    come out at most ``tolerance`` (≤ 8.3 ms) plus a fraction of the hop from their mapped time.
    What was used is recorded in the result's ``attrs`` (``wsola_window_s``,
    ``wsola_tolerance_s``, ``wsola_overlap``, ``lowest_f0_hz`` and how it was found,
    ``lowest_f0_from``).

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
    window : float, optional
        WSOLA window length in seconds (default: from the voice, see above).
    tolerance : float, optional
        Largest shift in seconds of a window from its anchor (default: from the voice). It trades
        pitch against sync: the search must span a pitch period for a window to continue the
        waveform, and a sound can come out up to this much away from its mapped time.
    overlap : int
        Windows overlapping each output sample (4: a hop of a quarter window). More overlap
        keeps short events (plosives, clicks) that a speed-up would otherwise drop.
    lowest_f0 : float, optional
        The lowest f0 of the voice in Hz, if known (default: estimated from ``audio``).
    method : {"wsola", "psola"}
        ``"psola"``: where the map speeds the speech up (local stretch below ``PSOLA_BELOW``,
        0.8) and the voice is voiced (YIN), pitch-synchronous overlap-add
        (:mod:`dynmodel.rendering.psola`, pitch marks from the YIN estimate) instead of WSOLA;
        WSOLA elsewhere and around transients, so clicks stay in sync and the length exact.
        Measured on the 36 clip x map cases of ``benchmarks/bench_audio.py`` it is no better
        than WSOLA, not even where it was meant to help (GRID ``bbaf2n`` at x0.5: 76.6 % of
        the frames within 50 cents, WSOLA 77.1 %), and TD-PSOLA in stretched parts too was
        worse (a stretched creaky voice repeats its irregular periods: ``bbaf2n`` at x2.5
        72.7 %, WSOLA 83.3 %): so WSOLA is the default. The share of the output made by PSOLA
        is in ``attrs["psola_share"]``.

    Returns
    -------
    dynmodel.io.media.Audio
        The warped audio, lasting exactly ``n_frames / fps`` seconds, at the source's rate, with
        the settings in ``attrs``. Source samples beyond the recording's end are silence.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.io.media import Audio
    >>> t = np.arange(16000) / 16000
    >>> voice = Audio((0.3 * np.sign(np.sin(2 * np.pi * 80 * t))).astype(np.float32), 16000)
    >>> out = warp_audio(voice, np.arange(40) / 1.6, fps=25.0)     # 1.6x slower
    >>> out.duration, out.attrs["lowest_f0_from"], round(out.attrs["wsola_tolerance_s"], 4)
    (1.6, 'estimated', 0.0069)
    """
    check_type("audio", audio, Audio, "dynmodel.io.media.Audio")
    samples = np.asarray(audio.samples, dtype=np.float64)
    if samples.ndim not in (1, 2) or samples.shape[0] == 0:
        raise ValueError(f"Invalid value for 'audio': expected (sample,) or (sample, channel) with "
                         f"samples, got shape {samples.shape}.")
    if not np.isfinite(samples).all():
        raise ValueError("Invalid value for 'audio': the samples contain NaN or infinite values.")
    fps = check_range("fps", fps, low=0.0, low_inclusive=False)
    check_option("overlap", overlap, (2, 4, 8))
    check_option("method", method, ("wsola", "psola"))
    if lowest_f0 is None:
        if window is None or tolerance is None:
            lowest, source = lowest_f0_of(audio), "estimated"
        else:
            lowest, source = float("nan"), "not used"
    else:
        lowest, source = check_range("lowest_f0", lowest_f0, low=20.0, high=2000.0), "given"
    if window is None or tolerance is None:
        auto_window, auto_tolerance = voice_parameters(lowest)
        window = auto_window if window is None else window
        tolerance = auto_tolerance if tolerance is None else tolerance
    window = check_range("window", window, low=0.0, high=1.0, low_inclusive=False,
                         high_inclusive=False)
    tolerance = check_range("tolerance", tolerance, low=0.0, high=window / 2, high_inclusive=False)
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
    q = max(1, int(rate // COARSE_RATE))
    coarse = signal.resample_poly(mono, 1, q) if q > 1 else mono
    coarse = np.ascontiguousarray(np.pad(coarse, (0, n_win // q + 2)))
    onsets = _transients(mono, rate) - pad
    fixed = _transient_starts(onsets, centres, n_win, hop, tol)
    starts = _wsola_positions(mono, coarse, q, centres, n_win, hop, tol, fixed)
    win = np.hanning(n_win + 1)[:-1]  # periodic Hann: constant overlap-add at 1/2, 1/4, 1/8 hops
    out = np.stack(
        [_overlap_add(np.ascontiguousarray(padded[:, c]), starts, win, hop, n_out)
         for c in range(channels.shape[1])],
        axis=1,
    )
    if method == "psola":
        voiced, weight = psola(channels, np.ascontiguousarray(channels.mean(axis=1)), rate, src,
                               onsets, n_win, PSOLA_BELOW, out.mean(axis=1))
        out = weight[:, None] * voiced + (1 - weight[:, None]) * out
    out = out[:, 0] if samples.ndim == 1 else out
    attrs = {"warp_method": "WSOLA" if method == "wsola" else "TD-PSOLA (voiced) + WSOLA", "wsola_window_s": n_win / rate, "wsola_tolerance_s": tol / rate,
             "wsola_overlap": int(overlap), "lowest_f0_hz": lowest, "lowest_f0_from": source}
    if method == "psola":
        attrs["psola_share"] = float(weight.mean())
        attrs["psola_below_stretch"] = PSOLA_BELOW
    return Audio(samples=out.astype(np.float32), rate=rate, attrs=attrs)
