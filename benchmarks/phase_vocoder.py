"""Anchor for issue #13: a phase vocoder with identity phase locking along a time map.

Measured against dynmodel's WSOLA in ``bench_audio.py`` (rows ``pv-locked``: everywhere;
``wsola+pv``: only in the voiced parts sped up, local stretch < 0.8, WSOLA elsewhere and around
transients, its phases following WSOLA's up to where it takes over) and in ``audio_hard_case.py``.
It is not in the package: it kept the pitch no better than WSOLA (see benchmarks/README.md).

Why it was tried: where a map speeds speech up WSOLA drops whole hops of the source and joins
what is left by waveform similarity; a phase vocoder joins no waveforms: every output frame takes
the short-time spectrum of the source at the position the map gives for it, and each harmonic's
phase advances by the source's own advance over one synthesis hop, so every harmonic keeps its
instantaneous frequency (Flanagan & Golden 1966). Identity phase locking (Laroche & Dolson 1999)
advances only the spectral peaks and gives every other bin its peak's advance, keeping the phase
relations around each harmonic as in the source (no phasiness). The window holds
``PERIODS_PER_WINDOW`` periods of the voice's lowest f0 (harmonics resolved) and the synthesis
hop is an eighth of it: at a local stretch of 0.5 the analysis frames, two synthesis hops apart
in the source, still overlap by 75 %.

References
----------
Flanagan, J. L. & Golden, R. M. (1966). Phase vocoder. Bell System Technical Journal 45(9),
1493-1509.
Laroche, J. & Dolson, M. (1999). Improved phase vocoder time-scale modification of audio. IEEE
Transactions on Speech and Audio Processing 7(3), 323-332.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import fft

from dynmodel.io.media import Audio
from dynmodel.rendering.audio import sample_time_map, warp_audio
from dynmodel.rendering.pitch import estimate_f0

#: window length in periods of the lowest f0 of the voice (harmonics resolved by a Hann window)
PERIODS_PER_WINDOW = 4.0
#: synthesis hops per window
OVERLAP = 8
#: ``warp_hybrid``: the vocoder where the local stretch is below this (a speed-up)
BELOW = 0.8
#: ``warp_hybrid``: cross-fade between WSOLA and the vocoder, seconds
FADE = 0.005


def vocoder_window(rate: int, lowest_f0: float) -> tuple[int, int]:
    """Window length and synthesis hop (samples) for a voice whose f0 goes down to ``lowest_f0``.

    Parameters
    ----------
    rate : int
        Sample rate.
    lowest_f0 : float
        Hz.

    Returns
    -------
    n_fft, hop : int
        ``PERIODS_PER_WINDOW`` periods (rounded down to a multiple of ``OVERLAP``) and an
        ``OVERLAP``-th of it.

    Examples
    --------
    >>> vocoder_window(16000, 62.5)
    (1024, 128)
    """
    n = int(round(PERIODS_PER_WINDOW * rate / lowest_f0)) // OVERLAP * OVERLAP
    return n, n // OVERLAP


def _frames(x: np.ndarray, starts: np.ndarray, n: int) -> np.ndarray:
    """Frames ``x[s : s + n]`` for every start (``x`` padded so that all are inside)."""
    return x[starts[:, None] + np.arange(n)[None, :]]


@numba.njit(cache=True)
def _lock_phases(mag, phase, advance, follow, guide_phase, reset):  # pragma: no cover - compiled
    """Synthesis phases, frame by frame: the guide's where ``follow``, the analysis phases where
    ``reset``, else identity locking.

    ``phase[k]``: the analysis phases of output frame ``k``; ``advance[k]``: each bin's phase
    advance in the source over one synthesis hop, ending at that frame (principal value around
    the bin's nominal advance). A peak (larger than its two neighbours on each side) takes its
    phase in the previous output frame plus its advance; every other bin the phase of the peak
    whose region (up to half-way to the next peak) it lies in, plus its analysis phase
    difference to that peak.
    """
    n_frames, n_bins = mag.shape
    out = np.empty((n_frames, n_bins))
    prev = np.zeros(n_bins)
    peaks = np.empty(n_bins, dtype=np.int64)
    for k in range(n_frames):
        if follow[k] or reset[k] or k == 0:
            for b in range(n_bins):
                out[k, b] = guide_phase[k, b] if follow[k] else phase[k, b]
            prev = out[k]
            continue
        m = mag[k]
        n_peaks = 0
        for b in range(2, n_bins - 2):
            if m[b] > m[b - 1] and m[b] >= m[b + 1] and m[b] > m[b - 2] and m[b] >= m[b + 2]:
                peaks[n_peaks] = b
                n_peaks += 1
        if n_peaks == 0:
            for b in range(n_bins):
                out[k, b] = prev[b] + advance[k, b]
        else:
            j = 0
            for b in range(n_bins):
                while j + 1 < n_peaks and b >= (peaks[j] + peaks[j + 1] + 1) // 2:
                    j += 1
                p = peaks[j]
                out[k, b] = prev[p] + advance[k, p] + phase[k, b] - phase[k, p]
        prev = out[k]
    return out


def phase_vocoder(x: np.ndarray, src: np.ndarray, n_fft: int, hop: int,
                  guide: np.ndarray | None = None, follow: np.ndarray | None = None,
                  onsets: np.ndarray | None = None) -> np.ndarray:
    """One channel time-scaled along ``src`` by a phase vocoder with identity phase locking.

    Parameters
    ----------
    x : ndarray (sample,)
        The source channel.
    src : ndarray (sample,)
        Source position (samples) of every output sample.
    n_fft, hop : int
        Window length and synthesis hop (see :func:`vocoder_window`).
    guide : ndarray (sample,), optional
        An output of the same length whose phases the vocoder takes where ``follow`` is true.
    follow : ndarray of bool (sample,), optional
        Output samples where the vocoder follows ``guide`` (read at its frames' centres).
    onsets : ndarray, optional
        Source samples of transients. The frames whose windows reach the output time where the
        map sends one read the source at rate 1 around it, from phases reset to the analysis
        phases: there the output is the source itself, the transient lands at its mapped time,
        once (otherwise frames read at other rates would each hold a copy of it).

    Returns
    -------
    ndarray (sample,)
        The output, ``src.size`` samples.

    Examples
    --------
    >>> import numpy as np
    >>> rate = 16000
    >>> x = np.sin(2 * np.pi * 150 * np.arange(rate) / rate)
    >>> y = phase_vocoder(x, np.arange(rate // 2) * 2.0, 1024, 128)     # twice as fast
    >>> spectrum = np.abs(np.fft.rfft(y[1000:7000] * np.hanning(6000)))
    >>> round(float(np.argmax(spectrum) * rate / 6000))                 # the pitch kept
    149
    """
    n_out = src.size
    half = n_fft // 2
    window = np.hanning(n_fft + 1)[:-1]
    centres = np.arange(0, n_out + hop, hop)
    pos = np.interp(centres, np.arange(n_out), src)
    reset = np.zeros(centres.size, dtype=np.bool_)
    reach = OVERLAP // 2
    for p in ([] if onsets is None else onsets):
        if not src[0] <= p <= src[-1]:
            continue
        mapped = np.interp(p, src, np.arange(n_out))  # output sample where the map sends it
        k = int(round(mapped / hop))
        run = np.arange(max(0, k - reach), min(centres.size, k + reach + 1))
        pos[run] = p + (centres[run] - mapped)
        reset[run[0]] = True
    pos = np.floor(pos + 0.5).astype(np.int64)
    pad = n_fft + hop
    xp = np.pad(np.asarray(x, float), (pad, pad + max(0, int(pos.max()) - x.size) + n_fft))
    spec = fft.rfft(_frames(xp, pos - half + pad, n_fft) * window, axis=1)
    before = fft.rfft(_frames(xp, pos - half - hop + pad, n_fft) * window, axis=1)
    nominal = 2 * np.pi * hop * np.arange(spec.shape[1]) / n_fft
    advance = np.angle(spec) - np.angle(before) - nominal
    advance = nominal + advance - 2 * np.pi * np.round(advance / (2 * np.pi))
    if guide is None or follow is None:
        follow_frames = np.zeros(centres.size, dtype=np.bool_)
        guide_phase = np.zeros((centres.size, spec.shape[1]))
    else:
        follow_frames = np.asarray(follow, bool)[np.minimum(centres, n_out - 1)]
        gp = np.pad(np.asarray(guide, float), (pad, pad + n_fft))
        guide_phase = np.angle(fft.rfft(_frames(gp, centres - half + pad, n_fft) * window, axis=1))
    phases = _lock_phases(np.abs(spec), np.angle(spec), advance, follow_frames, guide_phase, reset)
    frames = fft.irfft(np.abs(spec) * np.exp(1j * phases), n=n_fft, axis=1) * window
    y = np.zeros(n_out + n_fft + hop)
    wsum = np.zeros_like(y)
    for k, c in enumerate(centres):
        y[c : c + n_fft] += frames[k]
        wsum[c : c + n_fft] += window**2
    y, wsum = y[half : half + n_out], wsum[half : half + n_out]
    return np.where(wsum > 1e-8, y / np.maximum(wsum, 1e-8), 0.0)


def _lowest(audio: Audio) -> float:
    from dynmodel.rendering.pitch import lowest_f0

    return lowest_f0(audio)


def warp_everywhere(audio: Audio, time_map, fps: float, pin_transients: bool = False) -> Audio:
    """The whole recording along ``time_map`` (as ``warp_audio``'s) by the locked phase vocoder
    (with ``pin_transients``, the transients that ``warp_audio`` finds read at rate 1)."""
    x = np.asarray(audio.samples, float)
    n_out = int(round(len(time_map) / fps * audio.rate))
    src = sample_time_map(time_map, fps, audio.rate, n_out)
    n_fft, hop = vocoder_window(audio.rate, _lowest(audio))
    mono = x if x.ndim == 1 else x.mean(axis=1)
    onsets = None
    if pin_transients:
        from dynmodel.rendering.audio import _transients

        onsets = _transients(mono, audio.rate)
    y = phase_vocoder(mono, src, n_fft, hop, onsets=onsets)
    return Audio(y.astype(np.float32), audio.rate)


def warp_hybrid(audio: Audio, time_map, fps: float, below: float = BELOW,
                voiced_only: bool = True) -> Audio:
    """WSOLA (``warp_audio``) with the voiced parts sped up (YIN voiced, local stretch below
    ``below``, farther than a WSOLA window from a transient) made by the locked phase vocoder,
    cross-fading over ``FADE``; the vocoder's phases follow WSOLA's up to where it takes over."""
    from dynmodel.rendering.audio import _transients

    x = np.asarray(audio.samples, float)
    x = x if x.ndim == 1 else x.mean(axis=1)
    wsola = warp_audio(audio, time_map, fps)
    w = np.asarray(wsola.samples, float)
    w = w if w.ndim == 1 else w.mean(axis=1)
    rate = audio.rate
    src = sample_time_map(time_map, fps, rate, w.size)
    times, f0 = estimate_f0(audio)
    # YIN frames: the integration window is ~40 ms long (as in dynmodel.rendering.psola)
    voiced = np.interp(src / rate, times + 0.02, np.isfinite(f0).astype(float), left=0, right=0)
    use = ((voiced > 0.5) | (not voiced_only)) & (np.gradient(src) > 1 / below)
    onsets = _transients(x, rate)
    guard = int(round(wsola.attrs["wsola_window_s"] * rate))
    if onsets.size:
        i = np.searchsorted(onsets, src)
        d = np.minimum(np.abs(src - onsets[np.clip(i - 1, 0, onsets.size - 1)]),
                       np.abs(src - onsets[np.clip(i, 0, onsets.size - 1)]))
        use &= d > guard
    kernel = np.hanning(max(1, int(FADE * rate)) + 2)[1:-1]
    weight = np.clip(np.convolve(use.astype(float), kernel / kernel.sum(), mode="same"), 0, 1)
    n_fft, hop = vocoder_window(rate, wsola.attrs["lowest_f0_hz"])
    pv = phase_vocoder(x, src, n_fft, hop, guide=w, follow=weight < 1e-3)
    y = weight * pv + (1 - weight) * w
    return Audio(y.astype(np.float32), rate, attrs={"vocoder_share": float(weight.mean())})
