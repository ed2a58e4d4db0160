"""Pitch-synchronous overlap-add (TD-PSOLA) of the voiced parts of speech along a time map.

Pitch marks are placed one period apart (the period from the YIN f0 of
:func:`dynmodel.rendering.pitch.estimate_f0`) on the largest peak of the low-passed waveform,
inside every voiced run. Synthesis marks follow the output one source period apart; each takes
the two-period, Hann-weighted segment around the analysis mark nearest the source position the
map gives for it (Moulines & Charpentier 1990), so the pitch is kept by construction and a
voiced sound lands within half a period of its mapped time. The warp uses it only for voiced
parts, away from transients: :func:`dynmodel.rendering.audio.warp_audio` cross-fades it with its
WSOLA output by the weight this module returns.

References
----------
Moulines, E. & Charpentier, F. (1990). Pitch-synchronous waveform processing techniques for
text-to-speech synthesis using diphones. Speech Communication 9(5-6), 453-467.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import signal

from ..io.media import Audio
from .pitch import estimate_f0

#: low-pass cut-off of the waveform the marks are placed on, Hz
MARK_LOWPASS = 900.0
#: shortest voiced run given pitch marks, YIN frames (10 ms)
MIN_RUN = 3
#: a mark is moved to the waveform's peak within this share of a period of its prediction
MARK_SEARCH = 0.3
#: cross-fade between WSOLA and PSOLA at the edges of voicing, seconds
FADE = 0.005
#: YIN's threshold for the voiced runs (its default)
YIN_THRESHOLD = 0.15


def pitch_marks(mono: np.ndarray, rate: int) -> list[np.ndarray]:
    """Analysis pitch marks (sample indices of ``mono``), one array per voiced run.

    The runs are the YIN frames with an f0 (at least ``MIN_RUN`` in a row); inside each, a mark
    every period, each on the highest peak of the low-passed waveform within ``MARK_SEARCH``
    periods of where the previous mark and the local period predict it.

    Parameters
    ----------
    mono : ndarray (sample,)
        The recording, one channel.
    rate : int
        Its sample rate.

    Returns
    -------
    list of ndarray
        The marks of each voiced run, increasing sample indices.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.zeros(16000)
    >>> x[::160] = 1.0                                  # a 100 Hz pulse train
    >>> marks = np.concatenate(pitch_marks(x, 16000))
    >>> int(np.median(np.diff(marks)))                  # one period apart
    160
    """
    times, f0 = estimate_f0(Audio(mono.astype(np.float32), rate), threshold=YIN_THRESHOLD)
    if f0.size == 0:
        return []
    centre = (times + 0.02) * rate  # YIN's frames: the integration window is ~40 ms long
    sos = signal.butter(4, MARK_LOWPASS, "low", fs=rate, output="sos")
    low = signal.sosfiltfilt(sos, mono)
    voiced = np.isfinite(f0)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], voiced.astype(np.int8), [0]])))
    runs = []
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a < MIN_RUN:
            continue
        period = rate / f0[a:b]
        start = int(max(0, centre[a] - 0.005 * rate))
        stop = int(min(mono.size - 1, centre[b - 1] + 0.005 * rate))
        marks = _marks(low, start, stop, centre[a:b], period)
        if marks.size >= 3:
            runs.append(marks)
    return runs


@numba.njit(cache=True)
def _marks(low, start, stop, centre, period):  # pragma: no cover - compiled
    out = np.empty(int((stop - start) / period.min()) + 2, dtype=np.int64)
    p = np.interp(start, centre, period)
    best = start
    for i in range(start, min(stop, start + int(p))):
        if low[i] > low[best]:
            best = i
    n = 0
    out[n] = best
    n += 1
    while True:
        p = np.interp(out[n - 1], centre, period)
        guess = out[n - 1] + p
        lo = int(guess - MARK_SEARCH * p)
        hi = int(guess + MARK_SEARCH * p)
        if hi >= stop:
            break
        best = lo
        for i in range(lo, hi + 1):
            if low[i] > low[best]:
                best = i
        out[n] = best
        n += 1
    return out[:n]


@numba.njit(cache=True)
def _synthesise(x, ref, marks, run_of, src, n_out, skip, guide):  # pragma: no cover - compiled
    """PSOLA of ``x`` (one channel) at the output marks that ``src`` asks for.

    ``marks`` are all analysis marks (sorted), ``run_of`` the voiced run of each; a mark with a
    neighbour in another run is an edge and places no segment. ``skip[k]`` marks near a
    transient place none either. The first output mark of a run is moved by up to half a period
    to where its segment of ``ref`` (the source's channel mean) best matches ``guide`` (the
    output it replaces): PSOLA and WSOLA outputs out of phase at the switch lose the voicing
    (GRID bbaf2n at x0.5: 46 % of the voiced frames kept without, 94 % with). Returns the
    overlap-added segments and the sum of their weights.
    """
    y = np.zeros(n_out)
    wsum = np.zeros(n_out)
    t = 0
    n = marks.size
    inside = False
    while t < n_out:
        s = src[t]
        k = np.searchsorted(marks, s)
        if inside and k > 0 and (k == n or s - marks[k - 1] < marks[k] - s):
            k -= 1
        if k <= 0 or k >= n - 1 or run_of[k - 1] != run_of[k] or run_of[k + 1] != run_of[k] \
                or abs(s - marks[k]) > marks[k + 1] - marks[k - 1]:
            t += 1 if inside else 16
            inside = False
            continue
        if not inside:  # entering a voiced run: the first mark on the output where it is mapped
            while t < n_out - 1 and src[t] < marks[k]:
                t += 1
            while t > 0 and src[t - 1] >= marks[k]:
                t -= 1
            inside = True
            if guide.size:  # in phase with the output before the run (the WSOLA output)
                left = marks[k] - marks[k - 1]
                right = marks[k + 1] - marks[k]
                half = (left + right) // 4
                best, best_c = t, -np.inf
                for d in range(-half, half + 1):
                    c = 0.0
                    for i in range(-left, right):
                        o = t + d + i
                        if 0 <= o < n_out:
                            c += guide[o] * ref[marks[k] + i]
                    if c > best_c:
                        best, best_c = t + d, c
                t = max(0, best)
        left = marks[k] - marks[k - 1]
        right = marks[k + 1] - marks[k]
        if not skip[k]:
            for i in range(-left, right):
                o = t + i
                if o < 0 or o >= n_out:
                    continue
                if i < 0:
                    w = 0.5 - 0.5 * np.cos(np.pi * (i + left) / left)
                else:
                    w = 0.5 + 0.5 * np.cos(np.pi * i / right)
                y[o] += w * x[marks[k] + i]
                wsum[o] += w
        t += right
    return y, wsum


def psola(channels: np.ndarray, mono: np.ndarray, rate: int, src: np.ndarray,
          onsets: np.ndarray, guard: int, stretch_below: float | None = None,
          guide: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """TD-PSOLA output of every channel and its weight (0: use WSOLA, 1: use this) per sample.

    Parameters
    ----------
    channels : ndarray (sample, channel)
        The source.
    mono : ndarray (sample,)
        Its channels' mean (the marks are placed on it).
    rate : int
        Sample rate.
    src : ndarray (sample,)
        Source position (samples) of every output sample.
    onsets : ndarray
        Source samples of transients: no segment within ``guard`` samples of one, and the
        weight is 0 there (WSOLA keeps them in sync).
    guard : int
        Samples.
    stretch_below : float, optional
        Use PSOLA only where the local stretch is below this (None: wherever voiced).

    guide : ndarray (sample,), optional
        The output that PSOLA replaces (WSOLA's, channels averaged): each voiced run starts in
        phase with it.

    Returns
    -------
    out : ndarray (sample, channel)
        Normalised PSOLA output (0 where no segment reaches).
    weight : ndarray (sample,)
        Share of PSOLA in the warp's output.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.zeros(16000)
    >>> x[::160] = 1.0                                  # a 100 Hz pulse train
    >>> src = np.arange(8000) * 2.0                     # twice as fast
    >>> out, weight = psola(x[:, None], x, 16000, src, np.zeros(0, dtype=int), 512)
    >>> bool(weight.mean() > 0.9)
    True
    >>> int(np.median(np.diff(np.flatnonzero(out[:, 0] > 0.5))))   # the pitch kept
    160
    """
    n_out = src.size
    guide = np.zeros(0) if guide is None else np.ascontiguousarray(guide, dtype=float)
    runs = pitch_marks(mono, rate)
    if not runs:
        return np.zeros((n_out, channels.shape[1])), np.zeros(n_out)
    marks = np.concatenate(runs)
    run_of = np.concatenate([np.full(r.size, i) for i, r in enumerate(runs)])
    near = np.zeros(marks.size, dtype=bool)
    for p in onsets:
        near |= np.abs(marks - p) < guard
    out = np.empty((n_out, channels.shape[1]))
    wsum = None
    for c in range(channels.shape[1]):
        y, w = _synthesise(np.ascontiguousarray(channels[:, c]), mono, marks, run_of, src, n_out, near,
                           guide)
        wsum = w if wsum is None else wsum
        out[:, c] = np.where(w > 1e-3, y / np.maximum(w, 1e-3), 0.0)
    # PSOLA where its segments cover the output, away from transients (in source samples), and
    # all or nothing: PSOLA and WSOLA are not in phase, a mixture of the two would comb-filter
    weight = (wsum > 0.5).astype(float)
    if onsets.size:
        i = np.searchsorted(onsets, src)
        d = np.minimum(np.abs(src - onsets[np.clip(i - 1, 0, onsets.size - 1)]),
                       np.abs(src - onsets[np.clip(i, 0, onsets.size - 1)]))
        weight *= d > guard
    if stretch_below is not None:  # only where the map speeds the speech up this much or more
        weight *= np.gradient(src) > 1 / stretch_below
    kernel = np.hanning(max(1, int(FADE * rate)) + 2)[1:-1]
    weight = np.convolve(weight, kernel / kernel.sum(), mode="same")
    return out, np.clip(weight, 0.0, 1.0) * np.clip(wsum / 0.1, 0.0, 1.0)
