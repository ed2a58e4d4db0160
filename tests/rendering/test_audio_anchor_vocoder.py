"""The phase-vocoder anchor of ``benchmarks/bench_audio.py`` (``benchmarks/phase_vocoder.py``).

It is a measuring instrument for issue #13 (the identity-locked phase vocoder that the warp was
compared with), so it is checked as one: at a stretch of 1 it gives its input back, and along a
time map it keeps a tone's pitch (checked against the tone's known frequency) and an exact length.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from dynmodel.rendering.audio import sample_time_map

from .audio_quality import STRETCHES, map_from_stretch
from .conftest import FPS, RATE

# the anchor lives beside the benchmark that uses it (bench_audio.py imports it the same way)
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import phase_vocoder as PV  # noqa: E402


def speech_like(rng, seconds=1.0, rate=RATE):
    t = np.arange(int(seconds * rate)) / rate
    f0 = 110 + 30 * np.sin(2 * np.pi * 1.5 * t)
    phase = 2 * np.pi * np.cumsum(f0) / rate
    return sum(np.cos(k * phase) / k for k in range(1, 20)) + 0.01 * rng.standard_normal(t.size)


def test_at_a_stretch_of_one_it_gives_its_input_back(rng):
    """Every analysis frame is the synthesis frame: the locked phases are the analysis phases."""
    x = speech_like(rng)
    n_fft, hop = PV.vocoder_window(RATE, 70.0)
    y = PV.phase_vocoder(x, np.arange(x.size, dtype=float), n_fft, hop)
    inner = slice(n_fft, x.size - n_fft)
    np.testing.assert_allclose(y[inner], x[inner], atol=1e-6 * np.abs(x).max())


@pytest.mark.parametrize("name", ["fast middle x0.5", "slow middle x2.5"])
def test_along_a_map_a_tone_keeps_its_pitch_and_the_length_is_exact(name):
    seconds, f = 3.0, 220.0
    x = 0.5 * np.sin(2 * np.pi * f * np.arange(int(seconds * RATE)) / RATE)
    tm = map_from_stretch(int(seconds * FPS), STRETCHES[name])
    n_out = int(round(len(tm) / FPS * RATE))
    n_fft, hop = PV.vocoder_window(RATE, 70.0)
    y = PV.phase_vocoder(x, sample_time_map(tm, FPS, RATE, n_out), n_fft, hop)
    assert y.size == n_out
    inner = y[n_fft : n_out - n_fft]
    spectrum = np.abs(np.fft.rfft(inner * np.hanning(inner.size), n=1 << 20))
    peak = np.argmax(spectrum) * RATE / (1 << 20)
    assert abs(peak / f - 1) < 0.002  # the tone test's 0.2 %


def test_pinned_transients_land_once_at_their_mapped_time(rng):
    """Sped up x0.5, a vocoder reading every frame at the map's rate holds copies of a click in
    several frames; read at rate 1 around it (``onsets``), the click is found once, on time."""
    from dynmodel.io.media import Audio
    from dynmodel.rendering.sync import detect_clicks

    x = speech_like(rng, seconds=3.0) * 0.05
    clicks = np.array([0.7, 1.5, 2.3])
    for t in clicks:
        x[int(t * RATE)] += 0.9
    tm = np.arange(int(3.0 * FPS / 2)) * 2.0
    n_out = int(round(len(tm) / FPS * RATE))
    src = sample_time_map(tm, FPS, RATE, n_out)
    n_fft, hop = PV.vocoder_window(RATE, 70.0)
    y = PV.phase_vocoder(x, src, n_fft, hop, onsets=(clicks * RATE).astype(int))
    got = detect_clicks(Audio(y.astype(np.float32), RATE), threshold=0.25, min_separation=0.05)
    np.testing.assert_allclose(got, clicks / 2, atol=0.001)
