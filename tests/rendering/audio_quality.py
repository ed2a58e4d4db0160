"""Quality of warped speech, as issue #13 measures it (shared by the tests and bench_audio.py).

- ``map_from_stretch``: a smooth time map from a local-stretch curve (output time per source time).
- ``pitch_agreement``: pyin f0 of the output against the original's f0 carried through the map.
- ``with_clicks`` / ``click_errors``: 3 ms bursts added to speech at known frames, found again.

pyin (librosa) is the independent pitch reference: the module imports librosa only when called.
"""

from __future__ import annotations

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
                                 frame_length=1024, hop_length=HOP, center=True)
    return f0, voiced


def pitch_agreement(original: Audio, warped: Audio, time_map, fps: float,
                    source_pitch=None) -> dict:
    """Median f0 change (fraction) and share of frames within 50 cents, frames voiced in both.

    Every 10 ms output frame is compared with the original's pyin f0 at the source time the map
    gives for it (linear in log f0 between the two nearest source frames, both voiced).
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
    idx = np.clip(np.round(t_out * warped.rate).astype(int), 0, n_out - 1)
    pos = src[idx] / original.rate * PYIN_RATE / HOP  # fractional source pyin frame
    lo = np.clip(np.floor(pos).astype(int), 0, f_src.size - 1)
    hi = np.clip(lo + 1, 0, f_src.size - 1)
    w = pos - lo
    ok_src = v_src[lo] & v_src[hi] & (pos <= f_src.size - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f_map = np.exp((1 - w) * np.log(f_src[lo]) + w * np.log(f_src[hi]))
    both = ok_src & v_out & np.isfinite(f_map) & np.isfinite(f_out)
    cents = 1200 * np.log2(f_out[both] / f_map[both])
    return {
        "median_f0_change": float(np.median(f_out[both]) / np.median(f_map[both]) - 1),
        "within_50_cents": float(np.mean(np.abs(cents) < 50)),
        "n_voiced_both": int(both.sum()),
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
