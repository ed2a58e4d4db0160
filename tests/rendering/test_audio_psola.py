"""``warp_audio(method="psola")``: TD-PSOLA for the voiced parts, WSOLA elsewhere (issue #13).

Measured on the 36 clip x map cases of ``benchmarks/bench_audio.py`` it is no better than the
default WSOLA (see benchmarks/README.md), so it is an option, not the default; these tests hold
it to the same checks as the default where it is meant to work: pitch against an ideal warp
(pyin), clicks within 10 ms, the length exact, a stretched tone within 0.2 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.io.media import Audio
from dynmodel.rendering import psola as psola_module
from dynmodel.rendering.audio import warp_audio

from .audio_quality import STRETCHES, map_from_stretch
from .conftest import FPS, RATE, tone
from .test_audio import (MODERATE, against_ideal_warp, click_errors, dominant_frequency, gliding_voice, pulse_voice,
                         true_pitch_agreement)


def test_identity_map_gives_back_a_voice():
    """PSOLA segments at their own pitch marks overlap-add to the input exactly."""
    voice, _ = pulse_voice(90.0, 140.0, seconds=1.0)
    x = voice.samples.astype(float)
    out, weight = psola_module.psola(x[:, None], x, RATE, np.arange(x.size, dtype=float),
                                     np.zeros(0, dtype=np.int64), 512)
    assert weight.mean() > 0.5  # most of it went through PSOLA
    np.testing.assert_allclose(out[weight > 0, 0], x[weight > 0], atol=1e-5)


FASTER = {"faster x2": np.arange(0, 74.0 / 2 + 1) * 2,
          "faster x1.4": np.arange(0, 74.0 / 1.4 + 1) * 1.4}


@pytest.mark.parametrize("name", ["fast middle x0.5", "sweep 0.5 to 2.5"])
def test_fast_glides_match_the_ideal_warp(name):
    """The pulse voice gliding 150-190-115 Hz in 0.3 s of ``test_audio.py``, against its ideal
    warp (the voice synthesised with the f0 of the source time the map gives), both by pyin."""
    tm = map_from_stretch(75, STRETCHES[name])
    out = warp_audio(gliding_voice(), tm, FPS, method="psola")
    assert out.samples.shape[0] == round(len(tm) / FPS * RATE)
    assert out.attrs["psola_share"] > 0.1  # the sped-up part (sweep: 11 %)
    cents, n_both, n_ideal, _ = against_ideal_warp(out, tm)
    assert n_both >= 0.9 * n_ideal
    assert np.mean(np.abs(cents) < 50) >= 0.95 and abs(np.median(cents)) < 5


@pytest.mark.parametrize("name", list(FASTER))
def test_a_low_voice_keeps_its_pitch_sped_up(name):
    voice, true_f0 = pulse_voice(62.0, 75.0)
    out = warp_audio(voice, FASTER[name], FPS, method="psola")
    assert out.attrs["psola_share"] > 0.8
    change, within, voiced = true_pitch_agreement(out, true_f0, FASTER[name])
    assert voiced > 0.9 and abs(change) < 0.02 and within >= 0.80


@pytest.mark.parametrize("name,time_map", MODERATE + list(FASTER.items()))
def test_clicks_on_a_hum_land_within_10_ms(rng, name, time_map):
    """Clicks over a 150 Hz hum, which YIN calls voiced: the PSOLA marks near a transient give
    way to WSOLA's pinned windows."""
    np.testing.assert_array_less(click_errors(time_map, rng, 0.004, method="psola"), 0.010)


def test_steady_tone_sped_up_by_2_keeps_its_pitch():
    x = Audio(tone(3.0, 110.0), RATE)
    out = warp_audio(x, FASTER["faster x2"], FPS, method="psola")
    assert out.attrs["psola_share"] > 0.8
    assert abs(dominant_frequency(out.samples[800:-800].astype(float), RATE) / 110.0 - 1) < 0.002


def test_pitch_marks_are_one_period_apart():
    """On a pulse voice of known f0, the marks are the pulses' period apart (within 2 %)."""
    voice, true_f0 = pulse_voice(100.0, 160.0, seconds=1.0)
    runs = psola_module.pitch_marks(voice.samples.astype(float), RATE)
    period = np.concatenate([np.diff(r) for r in runs])  # within each voiced run
    want = RATE / true_f0(np.concatenate([r[:-1] for r in runs]) / RATE)
    assert period.size > 80
    np.testing.assert_allclose(period, want, rtol=0.05)
    assert np.median(np.abs(period / want - 1)) < 0.02


def test_method_is_checked_and_recorded():
    x = Audio(tone(1.0), RATE)
    with pytest.raises(ValueError, match="'method'"):
        warp_audio(x, np.arange(3.0), FPS, method="tdpsola")
    assert warp_audio(x, np.arange(25.0), FPS).attrs["warp_method"] == "WSOLA"
    assert warp_audio(x, np.arange(25.0), FPS, method="psola").attrs["warp_method"] == \
        "TD-PSOLA (voiced) + WSOLA"


def test_stereo_channels_are_warped_alike():
    """The marks and the switch to WSOLA come from the channels' mean: both channels of a stereo
    voice get the same segments at the same places."""
    voice, _ = pulse_voice(90.0, 140.0)
    stereo = Audio(np.stack([voice.samples, 0.5 * voice.samples], axis=1), RATE)
    out = warp_audio(stereo, FASTER["faster x2"], FPS, method="psola")
    assert out.attrs["psola_share"] > 0.8
    np.testing.assert_allclose(out.samples[:, 1], 0.5 * out.samples[:, 0], atol=1e-6)
