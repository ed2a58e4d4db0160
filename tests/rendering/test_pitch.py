"""The quick YIN pitch estimate that sets the audio warp: against known f0 and against pyin."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.io.media import Audio
from dynmodel.rendering.pitch import F0_FLOOR, estimate_f0, lowest_f0

from .audio_quality import ESPEAK, GRID_AUDIO, _pyin, load_clip
from .conftest import RATE
from .test_audio import pulse_voice


@pytest.mark.parametrize("low, high", [(62.0, 75.0), (90.0, 140.0), (180.0, 260.0)])
def test_f0_of_a_pulse_voice_is_its_true_f0(low, high):
    voice, true_f0 = pulse_voice(low, high, seconds=2.0)
    times, f0 = estimate_f0(voice)
    ok = np.isfinite(f0)
    assert ok.mean() > 0.95
    want = true_f0(times + 0.01)  # the integration window: 20 ms from the frame start
    cents = 1200 * np.log2(f0[ok] / want[ok])
    assert np.median(np.abs(cents)) < 10
    # octave-up errors where a formant sits near 2 f0 (12 % of frames at 180-260 Hz) do not
    # move the low percentile that the warp uses
    assert np.mean(np.abs(cents) < 25) > 0.85


def test_lowest_f0_has_a_floor_and_a_margin():
    voice, _ = pulse_voice(62.0, 75.0, seconds=1.0)
    assert lowest_f0(voice) == F0_FLOOR
    high, _ = pulse_voice(200.0, 250.0, seconds=1.0)
    assert 0.9 * 200 * 0.99 < lowest_f0(high) < 0.9 * 205
    rng = np.random.default_rng(3)
    noise = Audio((0.1 * rng.standard_normal(RATE)).astype(np.float32), RATE)
    assert lowest_f0(noise) == F0_FLOOR  # no voice: the safe side


@pytest.mark.parametrize("path", [ESPEAK / "king_en_m3_p20.wav", ESPEAK / "king_en_f3.wav",
                                  GRID_AUDIO / "brbk7n.wav", GRID_AUDIO / "lwbsza.wav"])
def test_median_f0_agrees_with_pyin(path):
    pytest.importorskip("librosa")
    audio = load_clip(path)
    f_ref, voiced = _pyin(audio.samples.astype(float), audio.rate)
    _, f0 = estimate_f0(audio)
    # the frames each calls voiced differ at the edges of voicing (3.2 % on the low male voice)
    assert abs(np.nanmedian(f0) / np.median(f_ref[voiced]) - 1) < 0.04


def test_bad_input_is_refused():
    with pytest.raises(TypeError, match="'audio'"):
        estimate_f0(np.zeros(100))
    with pytest.raises(ValueError, match="'fmin'"):
        estimate_f0(Audio(np.zeros(1000, np.float32), RATE), fmin=5.0)
