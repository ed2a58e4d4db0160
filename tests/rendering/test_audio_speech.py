"""Real voices warped along smooth maps with local stretch 0.5-2.5, checked with pyin (librosa).

GRID speech bundled with dynmodel (male and female speakers, 16 kHz) and espeak-ng voices in
tests/data/espeak (a low male ``en+m3 -p 20``, f0 down to ~58 Hz, and ``en+f3``). What issue #13
asks on every clip and map: the duration exact to the sample, median f0 within 2 % of the
original carried through the map, >= 80 % of the frames voiced in both within 50 cents; and
what the issue's failure was (frames whose pitch broke): >= 85 % of the frames voiced in the
original stay voiced. How each is measured: ``audio_quality.pitch_agreement``.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from dynmodel.rendering.audio import warp_audio

from .audio_quality import (ESPEAK, GRID_AUDIO, STRETCHES, click_errors, click_frames,
                            _pyin, load_clip, map_from_stretch, pitch_agreement,
                            with_clicks)

pytest.importorskip("librosa")

FPS = 25.0
CLIPS = {
    "GRID male bbaf2n": GRID_AUDIO / "bbaf2n.wav",
    "GRID male pwij3p": GRID_AUDIO / "pwij3p.wav",
    "GRID female brbk7n": GRID_AUDIO / "brbk7n.wav",
    "GRID female lwbsza": GRID_AUDIO / "lwbsza.wav",
    "espeak low male en+m3 -p 20": ESPEAK / "king_en_m3_p20.wav",
    "espeak female en+f3": ESPEAK / "king_en_f3.wav",
}


#: the former fixed defaults, which the issue found breaking a low male voice
OLD_DEFAULTS = dict(window=0.032, tolerance=0.005, overlap=4)
#: share of the frames voiced in the original (through the map) that stay voiced in the output;
#: the new settings keep 94-100 % on every clip and map here, so 0.85 is the lowest / 1.1
VOICED_KEPT = 0.85


@functools.lru_cache(maxsize=None)
def source(clip):
    """The clip and its pyin f0 (the reference of every map's check)."""
    audio = load_clip(CLIPS[clip])
    return audio, _pyin(audio.samples.astype(float), audio.rate)


def measure(clip, name, **settings):
    audio, pitch = source(clip)
    tm = map_from_stretch(int(audio.duration * FPS), STRETCHES[name])
    out = warp_audio(audio, tm, FPS, **settings)
    assert out.samples.shape[0] == round(len(tm) / FPS * audio.rate)  # exact to the sample
    return pitch_agreement(audio, out, tm, FPS, source_pitch=pitch)


def check(got):
    assert got["n_voiced_both"] > 40, got
    assert abs(got["median_f0_change"]) < 0.02, got
    assert got["voiced_kept"] >= VOICED_KEPT, got
    if got["n_steady"] >= 20:  # frames whose source f0 is steady over what they hear
        assert got["within_50_cents_steady"] >= 0.80, got


def test_low_male_voice_along_the_issue_map_fails_with_the_former_defaults():
    """espeak ``en+m3 -p 20`` (f0 56-98 Hz) along the issue's map (x1.3, local stretch 0.93-2.2).

    The former 32 ms window and ± 5 ms search cannot span a pitch period of this voice (10-18
    ms): pyin finds no pitch in 23 % of the frames voiced in the original (measured 77 % kept,
    95 % with the voice's settings). Not only at the edges of voicing: counted against the
    nearest source frame, 76 frames are lost, 41 of them more than 30 ms inside a voiced
    stretch (17 and 8 with the voice's settings).
    The frames still voiced keep their pitch with both, which is why the issue's "within 50
    cents of the frames voiced in both" alone did not see it.
    """
    new = measure("espeak low male en+m3 -p 20", "issue 13 (x1.3, 0.93-2.2)")
    check(new)
    assert new["within_50_cents"] >= 0.80
    old = measure("espeak low male en+m3 -p 20", "issue 13 (x1.3, 0.93-2.2)", **OLD_DEFAULTS)
    assert old["voiced_kept"] < VOICED_KEPT, old


def test_a_pitch_shifted_output_fails_the_checks():
    """The measurement can fail: the warped speech shifted up by 0.6 semitone (+3.5 %, librosa's
    phase vocoder and resampling, which keep its length and timing)."""
    import librosa

    from dynmodel.io.media import Audio

    audio = load_clip(CLIPS["GRID male pwij3p"])
    tm = map_from_stretch(int(audio.duration * FPS), STRETCHES["issue 13 (x1.3, 0.93-2.2)"])
    out = warp_audio(audio, tm, FPS)
    up = librosa.effects.pitch_shift(out.samples.astype(float), sr=audio.rate, n_steps=0.6)
    got = pitch_agreement(audio, Audio(up.astype(np.float32), audio.rate), tm, FPS)
    assert 0.025 < got["median_f0_change"] < 0.045, got


#: measured misses, left open (``python benchmarks/audio_hard_case.py``): 77.1 % (37 of 48
#: frames) within 50 cents. Every miss is a frame whose pyin window hears >= 270 cents of source
#: glide (150-190-115 Hz in 0.3 s): 11 of those 21 frames are within 50 cents, 26 of the other 27.
#: An exact warp (WORLD resynthesis with the source's pyin f0 carried through the map) misses the
#: same frames: 66.7 % against the real source, 85.7 % against its own resynthesised source (WSOLA
#: on that source 79.2 %); pyin reads clean glides at the output's rate (10 cents/ms) 40 cents
#: high, at the source's (5 cents/ms) 13. Anchors: former settings 78 %, pytsmod WSOLA 73 %,
#: Rubber Band 63 %, TD-PSOLA (method="psola") 76.6 %, an identity-locked phase vocoder
#: 80.0-82.6 % by window but smearing clicks (79.6 % with its transients pinned), the vocoder in
#: the sped-up parts with WSOLA around transients 66.7-77.1 %; 3 of 51 WSOLA settings reach 80 %.
#: A pulse voice gliding as fast matches its ideal warp at x0.5 in 100 % of frames
#: (tests/rendering/test_audio.py)
NOT_WITHIN_50_CENTS = {("GRID male bbaf2n", "fast middle x0.5")}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(STRETCHES))
@pytest.mark.parametrize("clip", list(CLIPS))
def test_speech_keeps_its_pitch_along_smooth_maps(request, clip, name):
    got = measure(clip, name)
    check(got)
    if (clip, name) in NOT_WITHIN_50_CENTS:
        request.applymarker(pytest.mark.xfail(strict=True, reason="77 % within 50 cents (open)"))
    assert got["within_50_cents"] >= 0.80, got


@pytest.mark.parametrize("clip", ["GRID male bbaf2n", "GRID female brbk7n",
                                  "espeak low male en+m3 -p 20"])
@pytest.mark.parametrize("name", list(STRETCHES))
def test_clicks_on_speech_land_within_10_ms(rng, clip, name):
    """3 ms bursts added to the speech at known frames, along the smooth maps (stretch 0.5-2.5)."""
    audio = load_clip(CLIPS[clip])
    n = int(audio.duration * FPS)
    tm = map_from_stretch(n, STRETCHES[name])
    frames = click_frames(n)
    out = warp_audio(with_clicks(audio, FPS, frames, rng), tm, FPS)
    np.testing.assert_array_less(click_errors(out, tm, FPS, frames), 0.010)
