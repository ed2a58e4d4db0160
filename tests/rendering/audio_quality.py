"""Quality of warped speech, as issue #13 measures it (shared by the tests and bench_audio.py).

- ``map_from_stretch``: a smooth time map from a local-stretch curve (output time per source time).
- ``pitch_agreement``: pyin f0 of the output against the original's f0 carried through the map.
- ``with_clicks`` / ``click_errors``: 3 ms bursts added to speech at known frames, found again.

pyin (librosa) is the independent pitch reference: the module imports librosa only when called.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy import signal

from dynmodel.io.media import Audio
from dynmodel.rendering.audio import sample_time_map
from dynmodel.rendering.sync import detect_clicks

REPO = Path(__file__).resolve().parents[2]
GRID_AUDIO = REPO / "dynmodel" / "data" / "grid" / "audio"
ESPEAK = REPO / "tests" / "data" / "espeak"
PYIN_RATE = 16000
HOP = 160  # 10 ms at PYIN_RATE
FRAME = 1024  # pyin window, 64 ms at PYIN_RATE
#: frames quieter than this (dB below the clip's loudest) are not voice
QUIET_DB = -30.0
#: a frame is steady when the source f0 it hears moves by at most this, cents
STEADY_CENTS = 50.0


def map_from_stretch(n_source: int, stretch) -> np.ndarray:
    """Time map (source frame of each output frame) whose local stretch is ``stretch(u)``.

    ``u`` runs over the source from 0 to 1; a stretch of 2 spends two output frames per source
    frame there. The map starts at source frame 0 and stays within ``n_source - 1``.
    """
    u = np.linspace(0.0, 1.0, 4001)
    s = stretch(u)
    out = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(u))]) * (n_source - 1)
    n_out = int(np.floor(out[-1])) + 1
    return np.interp(np.arange(n_out), out, u * (n_source - 1))


def _bump(centre, width):
    return lambda u: np.exp(-0.5 * ((u - centre) / width) ** 2)


#: smooth maps with local stretch from 0.5 to 2.5 (name, stretch curve)
STRETCHES = {
    "slow middle x2.5": lambda u: 1 + 1.5 * _bump(0.5, 0.15)(u),
    "fast middle x0.5": lambda u: 1 - 0.5 * _bump(0.5, 0.15)(u),
    "sweep 0.5 to 2.5": lambda u: 0.5 * 5.0 ** u,
    "wave 0.5-2.5": lambda u: np.sqrt(1.25) * np.sqrt(5.0) ** np.sin(2 * np.pi * 2 * u),
    "issue 13 (x1.3, 0.93-2.2)": lambda u: 0.93 + 1.27 * _bump(0.55, 0.12)(u),
}


def local_stretch_range(time_map) -> tuple[float, float]:
    step = np.diff(np.asarray(time_map, float))
    return float(1 / step.max()), float(1 / step.min())


def load_clip(path) -> Audio:
    from dynmodel.io import media

    return media.read_audio(path)


def _pyin(x: np.ndarray, rate: int):
    import librosa

    if rate != PYIN_RATE:
        x = signal.resample_poly(x, PYIN_RATE, rate)
    f0, voiced, _ = librosa.pyin(x.astype(np.float64), fmin=50.0, fmax=500.0, sr=PYIN_RATE,
                                 frame_length=FRAME, hop_length=HOP, center=True)
    # pyin calls much of the silence and breath "voiced" at its 50 Hz floor (GRID clips: at
    # -36 dB median, 95 % below -31.6 dB of the loudest frame; voice frames: 99 % above -31.5 dB)
    rms = librosa.feature.rms(y=x.astype(np.float64), frame_length=FRAME, hop_length=HOP,
                              center=True)[0][: f0.size]
    loud = rms >= rms.max() * 10 ** (QUIET_DB / 20)
    return f0, voiced & loud


def frame_comparison(original: Audio, warped: Audio, time_map, fps: float, source_pitch=None) -> dict:
    """Per output pyin frame: its f0, the reference it is judged against and what it hears.

    The frame-by-frame part of :func:`pitch_agreement` (see there for the reference): returns
    arrays ``f_out``, ``v_out`` (the output's pyin), ``f_map`` (the reference), ``ok_src`` (the
    reference is voiced) and ``glide`` (cents the source's f0 moves over what the frame hears).
    """
    x = np.asarray(original.samples, float)
    y = np.asarray(warped.samples, float)
    x = x.mean(axis=1) if x.ndim == 2 else x
    y = y.mean(axis=1) if y.ndim == 2 else y
    f_src, v_src = _pyin(x, original.rate) if source_pitch is None else source_pitch
    f_out, v_out = _pyin(y, warped.rate)
    t_out = np.arange(f_out.size) * HOP / PYIN_RATE
    n_out = y.size
    src = sample_time_map(time_map, fps, warped.rate, n_out)

    def source_frame(t):  # fractional source pyin frame heard at output time t (s)
        i = np.clip(np.round(t * warped.rate).astype(int), 0, n_out - 1)
        return src[i] / original.rate * PYIN_RATE / HOP

    pos = source_frame(t_out)
    lo = np.clip(np.floor(pos).astype(int), 0, f_src.size - 1)
    hi = np.clip(lo + 1, 0, f_src.size - 1)
    w = pos - lo
    ok_src = v_src[lo] & v_src[hi] & (pos <= f_src.size - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f_map = np.exp((1 - w) * np.log(f_src[lo]) + w * np.log(f_src[hi]))
    # the source frames whose windows lie within the output window's source span
    half = FRAME / 2 / PYIN_RATE
    first = np.ceil(source_frame(t_out - half) + FRAME / 2 / HOP).astype(int)
    last = np.floor(source_frame(t_out + half) - FRAME / 2 / HOP).astype(int)
    span = (last > first) & (first >= 0) & (last < f_src.size)
    log_f = np.where(v_src, np.log(np.where(v_src, f_src, 1.0)), 0.0)
    cum_log = np.concatenate([[0.0], np.cumsum(log_f)])
    cum_v = np.concatenate([[0], np.cumsum(v_src)])
    a, b = np.clip(first, 0, f_src.size), np.clip(last + 1, 0, f_src.size)
    n_span = np.maximum(b - a, 1)
    all_voiced = (cum_v[b] - cum_v[a]) == (b - a)
    f_map = np.where(span, np.exp((cum_log[b] - cum_log[a]) / n_span), f_map)
    ok_src = np.where(span, all_voiced & ok_src, ok_src)
    # how much the source's f0 moves over what the output frame hears (the source frames whose
    # centres lie within its window's span; at least the two around its centre)
    a = np.clip(np.floor(source_frame(t_out - half)).astype(int), 0, f_src.size - 1)
    b = np.clip(np.ceil(source_frame(t_out + half)).astype(int), 0, f_src.size - 1)
    a, b = np.minimum(a, lo), np.maximum(b, hi)
    log_v = np.where(v_src, np.log2(np.where(v_src, f_src, 1.0)), np.nan)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        glide = np.array([np.nanmax(log_v[i : j + 1]) - np.nanmin(log_v[i : j + 1])
                          for i, j in zip(a, b)]) * 1200
    return {"f_out": f_out, "v_out": v_out, "f_map": f_map, "ok_src": ok_src, "glide": glide}


def pitch_agreement(original: Audio, warped: Audio, time_map, fps: float,
                    source_pitch=None) -> dict:
    """pyin f0 of the output against the original's, carried through the map, frame by frame.

    Every 10 ms output frame is compared with the original's pyin f0 at the source time the map
    gives for it (linear in log f0 between the two nearest source frames, both voiced). Where the
    map speeds the speech up, an output frame's 64 ms pyin window hears more than 64 ms of the
    source, the span of several source frames: there the reference is the mean log f0 of the
    source frames whose windows lie in that span (all voiced): pyin on the output averages over
    the same stretch of the source (GRID ``bbaf2n`` at x0.5, glides of 150-190-115 Hz in 0.3 s:
    70 % of frames within 50 cents of the point reference, 77 % of this one).
    ``within_50_cents_steady`` is the share among the frames whose source f0 moves by at most
    ``STEADY_CENTS`` over what they hear (``n_steady`` of them).

    Returns ``median_f0_change`` (median of the per-frame ratios, minus 1),
    ``ratio_of_medians`` (median output f0 / median reference f0 over the same frames, minus 1:
    on ~100 frames of two or three pitch levels a few frames at the gap move it by 2 %),
    ``within_50_cents``, ``n_voiced_both`` and ``voiced_kept`` (the share of frames voiced in the
    reference that are voiced in the output too: an output joined out of phase loses its
    periodicity, and pyin calls it unvoiced).
    """
    c = frame_comparison(original, warped, time_map, fps, source_pitch)
    f_out, v_out, f_map, ok_src, glide = (c[k] for k in ("f_out", "v_out", "f_map", "ok_src", "glide"))
    both = ok_src & v_out & np.isfinite(f_map) & np.isfinite(f_out)
    ratio = f_out[both] / f_map[both]
    cents = 1200 * np.log2(ratio)
    steady = glide[both] <= STEADY_CENTS
    if not both.any():
        nan = float("nan")
        return {"median_f0_change": nan, "ratio_of_medians": nan, "within_50_cents": 0.0,
                "n_voiced_both": 0, "voiced_kept": 0.0,
                "within_50_cents_steady": 0.0, "n_steady": 0, "median_f0": nan, "min_f0": nan}
    return {
        "median_f0_change": float(np.median(ratio) - 1),
        "ratio_of_medians": float(np.median(f_out[both]) / np.median(f_map[both]) - 1),
        "within_50_cents": float(np.mean(np.abs(cents) < 50)),
        "within_50_cents_steady": float(np.mean(np.abs(cents[steady]) < 50)) if steady.any() else 0.0,
        "n_steady": int(steady.sum()),
        "n_voiced_both": int(both.sum()),
        "voiced_kept": float(both.sum() / max(1, (ok_src & np.isfinite(f_map)).sum())),
        "median_f0": float(np.median(f_map[both])),
        "min_f0": float(np.percentile(f_map[both], 2)),
    }


def click_frames(n_source: int) -> np.ndarray:
    """Source frames of the clicks: every ~9 frames, from frame 3 to 4 frames before the end."""
    return np.arange(3.0, n_source - 4, 8.7)


def with_clicks(audio: Audio, fps: float, frames, rng, burst: float = 0.003) -> Audio:
    """Speech scaled to peak 0.15 with a decaying noise burst of peak 0.95 at each frame."""
    x = np.asarray(audio.samples, float)
    x = 0.15 * x / np.abs(x).max()
    length = max(1, int(burst * audio.rate))
    for f in frames:
        s = int(round(f / fps * audio.rate))
        b = 0.95 * np.exp(-np.arange(length) / (length / 4)) * np.sign(rng.standard_normal(length))
        b[0] = 0.95
        x[s : s + length] += b[: x.size - s]
    return Audio(x.astype(np.float32), audio.rate)


def expected_times(time_map, frames) -> np.ndarray:
    tm = np.asarray(time_map, float)
    tm = np.append(tm, 2 * tm[-1] - tm[-2])
    frames = np.asarray(frames, float)
    inside = (frames >= tm[0]) & (frames < tm[-1])
    return np.interp(frames[inside], tm, np.arange(tm.size))


def click_errors(warped: Audio, time_map, fps: float, frames) -> np.ndarray:
    """Seconds between each click found in ``warped`` and its mapped time (raises if a click is
    lost or a spurious one appears)."""
    want = expected_times(time_map, frames) / fps
    got = detect_clicks(warped, threshold=0.25, min_separation=0.05)
    if got.size != want.size:
        raise AssertionError(f"found {got.size} clicks, expected {want.size}: {got} vs {want}")
    return np.abs(got - want)
