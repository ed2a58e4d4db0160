"""WSOLA audio warping: clicks land where the time map sends them, pitch is kept, lengths exact."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel.io.media import Audio
from dynmodel.rendering.audio import sample_time_map, warp_audio
from dynmodel.rendering.pitch import estimate_f0
from dynmodel.rendering.sync import detect_clicks

from .audio_quality import STRETCHES, map_from_stretch
from .conftest import FPS, RATE, slow_middle, tone

CLICK_FRAMES = np.array([4.0, 15.0, 27.5, 40.0, 52.0, 63.0, 71.0])


def clicks_on_noise(rng, n_frames=75, rate=RATE, burst=0.0):
    """Quiet noise and a 150 Hz hum (a voiced background) with a click at each CLICK_FRAME.

    A click is one sample, or a 4 ms decaying noise burst (a clapperboard or a plosive).
    """
    n = int(n_frames / FPS * rate)
    x = 0.005 * rng.standard_normal(n) + 0.02 * np.sin(2 * np.pi * 150 * np.arange(n) / rate)
    length = max(1, int(burst * rate))
    for f in CLICK_FRAMES:
        s = int(round(f / FPS * rate))
        x[s : s + length] += 0.9 * np.exp(-np.arange(length) / (length / 4)) * np.sign(
            rng.standard_normal(length))
    return Audio(x.astype(np.float32), rate)


def expected_click_times(time_map):
    """Output time (s) at which the time map reaches each click's source frame, for the clicks
    inside the output (which ends one frame after its last frame, at the map's last slope)."""
    tm = np.append(time_map, 2 * time_map[-1] - time_map[-2])
    inside = (CLICK_FRAMES >= tm[0]) & (CLICK_FRAMES < tm[-1])
    return np.interp(CLICK_FRAMES[inside], tm, np.arange(len(tm))) / FPS


MODERATE = [
    ("identity", np.arange(75.0)),
    ("slower x1.5", np.arange(0, 74.0 * 1.5 + 1) / 1.5),
    ("faster x1.4", np.arange(0, 74.0 / 1.4 + 1) * 1.4),
    ("slow middle x1.3", slow_middle(75, 1.3)),
    ("slow middle x1.5", slow_middle(75, 1.5)),
    ("late start", 3.0 + np.arange(60) * 1.15),
]
EXTREME = [
    ("slower x2", np.arange(0, 74.0 * 2 + 1) / 2),
    ("faster x2", np.arange(0, 74.0 / 2 + 1) * 2),
]


def click_errors(time_map, rng, burst, **kwargs):
    out = warp_audio(clicks_on_noise(rng, burst=burst), time_map, FPS, **kwargs)
    want = expected_click_times(time_map)
    # a speed-up drops material between windows, so a click may come out up to ~7x quieter
    got = detect_clicks(out, threshold=0.1)
    assert got.size == want.size, (got, want)
    return np.abs(got - want)


@pytest.mark.parametrize("burst", [0.0, 0.002, 0.004])
@pytest.mark.parametrize("name, time_map", MODERATE)
def test_clicks_land_at_mapped_times_within_10_ms(rng, name, time_map, burst):
    np.testing.assert_array_less(click_errors(time_map, rng, burst), 0.010)


@pytest.mark.parametrize("burst", [0.0, 0.004])
@pytest.mark.parametrize("name, time_map", EXTREME)
def test_clicks_at_twice_or_half_the_speed(rng, name, time_map, burst):
    """The window nearest a transient is not shifted and its neighbours continue it, so a click
    lands at its mapped time at rates of 2 too (the former fixed settings: 12.6 ms)."""
    np.testing.assert_array_less(click_errors(time_map, rng, burst), 0.010)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-0.4, 0.4), min_size=4, max_size=8), st.integers(0, 2**31 - 1))
def test_clicks_in_sync_for_random_smooth_time_maps(log_rates, seed):
    rng = np.random.default_rng(seed)
    # a smooth random rate curve (0.67x..1.5x) integrated into a strictly increasing map
    knots = np.interp(np.linspace(0, 1, 400), np.linspace(0, 1, len(log_rates)), log_rates)
    cum = np.concatenate([[0.0], np.cumsum(np.exp(knots))])
    n_out = int(74 / np.mean(np.exp(knots))) + 1
    tm = np.interp(np.linspace(0, cum[-1], n_out), cum, np.linspace(0, 74, cum.size))
    np.testing.assert_array_less(click_errors(tm, rng, 0.002), 0.010)


def dominant_frequency(x, rate):
    x = x - x.mean()
    n = 1 << 20
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n=n))
    k = int(np.argmax(spec))
    # parabolic refinement of the peak bin
    a, b, c = np.log(spec[k - 1 : k + 2])
    return (k + 0.5 * (a - c) / (a - 2 * b + c)) * rate / n


@pytest.mark.parametrize("freq", [110.0, 220.0, 440.0])
def test_steady_tone_stretched_by_1p5_keeps_its_pitch(freq):
    x = Audio(tone(3.0, freq), RATE)
    tm = np.arange(0, 74 * 1.5 + 1) / 1.5
    out = warp_audio(x, tm, FPS)
    assert out.duration == pytest.approx(len(tm) / FPS)
    f = dominant_frequency(out.samples[800:-800].astype(float), RATE)
    assert abs(f / freq - 1) < 0.002  # the bound; README: within 0.13 %
    # the measurement can fail: plain resampling to the same length lowers the pitch by 1.5
    naive = np.interp(np.arange(out.samples.size) / 1.5, np.arange(x.samples.size), x.samples)
    assert abs(dominant_frequency(naive[800:-800], RATE) / freq - 1) > 0.3


def test_tone_level_stays_steady_under_a_varying_map():
    x = Audio(tone(3.0, 200.0), RATE)
    out = warp_audio(x, slow_middle(75, 1.5), FPS).samples.astype(float)
    frame = RATE // 100
    rms = np.sqrt(np.mean(out[: out.size // frame * frame].reshape(-1, frame) ** 2, axis=1))[2:-2]
    assert rms.min() > 0.9 * rms.max()  # no dropouts or phasing dips between windows


def test_identity_map_gives_back_the_input(rng):
    x = Audio((0.3 * rng.standard_normal(RATE)).astype(np.float32), RATE)
    out = warp_audio(x, np.arange(25.0), FPS)
    assert out.samples.shape == x.samples.shape
    np.testing.assert_allclose(out.samples, x.samples, atol=1e-5)


def test_stereo_channels_are_warped_alike(rng):
    mono = tone(2.0, 300.0)
    x = Audio(np.stack([mono, 0.5 * mono], axis=1), RATE)
    out = warp_audio(x, np.arange(0, 49 * 1.3 + 1) / 1.3, FPS)
    assert out.samples.shape == (int(round(len(np.arange(0, 49 * 1.3 + 1)) / FPS * RATE)), 2)
    np.testing.assert_allclose(out.samples[:, 1], 0.5 * out.samples[:, 0], atol=1e-6)


def test_sample_time_map_matches_a_slow_reference():
    tm = np.array([0.0, 0.5, 2.0, 2.5, np.nan, np.nan])
    fps, rate = 10.0, 40
    got = sample_time_map(tm, fps, rate)
    want = []
    for s in range(int(4 / fps * rate)):
        k = s * fps / rate  # output frame
        if k <= 3:
            want.append(np.interp(k, [0, 1, 2, 3], tm[:4]) * rate / fps)
        else:  # past the last frame: the last slope
            want.append((tm[3] + (k - 3) * (tm[3] - tm[2])) * rate / fps)
    np.testing.assert_allclose(got, want)


@pytest.mark.parametrize("tm, match", [
    ([0.0, 2.0, 1.0], "strictly increasing"),
    ([0.0, np.nan, 2.0], "padding"),
    ([np.nan, np.nan], "no finite"),
    ([-1.0, 0.0], ">= 0"),
    (np.zeros((2, 2)), "1-d"),
])
def test_bad_time_maps_are_refused(tm, match):
    with pytest.raises(ValueError, match=match):
        warp_audio(Audio(tone(1.0), RATE), tm, FPS)


def test_bad_audio_is_refused():
    with pytest.raises(TypeError, match="'audio'"):
        warp_audio(np.zeros(100), np.arange(3.0), FPS)
    with pytest.raises(ValueError, match="NaN"):
        warp_audio(Audio(np.full(1000, np.nan, np.float32), RATE), np.arange(3.0), FPS)
    with pytest.raises(ValueError, match="'tolerance'"):
        warp_audio(Audio(tone(1.0), RATE), np.arange(3.0), FPS, tolerance=0.05)


# --- low voices: the window and search follow the voice (issue #13) ---------------------------

OLD_DEFAULTS = dict(window=0.032, tolerance=0.005, overlap=4)


def pulse_voice(f0_low, f0_high, seconds=3.0, rate=RATE):
    """A glottal pulse train through three formants, f0 rising from ``f0_low`` to ``f0_high``
    and back (raised cosine): a voice whose true f0 is known at every instant."""
    from scipy import signal

    n = int(seconds * rate)
    t = np.arange(n) / rate
    f0 = f0_low + (f0_high - f0_low) * 0.5 * (1 - np.cos(2 * np.pi * t / seconds))
    pulses = np.zeros(n)
    pulses[np.flatnonzero(np.diff(np.floor(np.cumsum(f0) / rate)) > 0)] = 1.0
    y = pulses
    for centre, bandwidth in [(500, 80), (1500, 120), (2500, 200)]:
        r, theta = np.exp(-np.pi * bandwidth / rate), 2 * np.pi * centre / rate
        y = signal.lfilter([1 - r], [1, -2 * r * np.cos(theta), r * r], y)
    return Audio((0.3 * y / np.abs(y).max()).astype(np.float32), rate), lambda s: np.interp(s, t, f0)


def true_pitch_agreement(out, true_f0, time_map):
    """Median f0 change and share of frames within 50 cents: YIN on the output against the
    voice's true f0 at the source time the map gives for each frame."""
    times, f0 = estimate_f0(out)
    src = sample_time_map(time_map, FPS, out.rate, out.samples.shape[0])
    # a YIN frame's f0 is that of its integration window (one 50 Hz period after its start)
    centre = np.clip(((times + 0.01) * out.rate).astype(int), 0, src.size - 1)
    want = true_f0(src[centre] / out.rate)
    ok = np.isfinite(f0)
    cents = 1200 * np.log2(f0[ok] / want[ok])
    return np.median(f0[ok]) / np.median(want[ok]) - 1, np.mean(np.abs(cents) < 50), ok.mean()


STRETCHED = ["slow middle x2.5", "sweep 0.5 to 2.5", "issue 13 (x1.3, 0.93-2.2)"]


@pytest.mark.parametrize("name", STRETCHED)
def test_a_low_voice_keeps_its_pitch_where_stretched_by_up_to_2p5(name):
    """62-75 Hz: periods of 13-16 ms, beyond the former ± 5 ms search."""
    voice, true_f0 = pulse_voice(62.0, 75.0)
    tm = map_from_stretch(75, STRETCHES[name])
    out = warp_audio(voice, tm, FPS)
    change, within, voiced = true_pitch_agreement(out, true_f0, tm)
    assert voiced > 0.9
    assert abs(change) < 0.02 and within >= 0.80
    # the former defaults break it: windows joined out of phase
    _, within_old, _ = true_pitch_agreement(warp_audio(voice, tm, FPS, **OLD_DEFAULTS), true_f0, tm)
    assert within_old < 0.80


def pulses(f0, rate=RATE):
    """The glottal pulse train of ``pulse_voice`` for a given f0 per sample, through its formants."""
    from scipy import signal

    y = np.zeros(f0.size)
    y[np.flatnonzero(np.diff(np.floor(np.cumsum(f0) / rate)) > 0)] = 1.0
    for centre, bandwidth in [(500, 80), (1500, 120), (2500, 200)]:
        r, theta = np.exp(-np.pi * bandwidth / rate), 2 * np.pi * centre / rate
        y = signal.lfilter([1 - r], [1, -2 * r * np.cos(theta), r * r], y)
    return (0.3 * y / np.abs(y).max()).astype(np.float32)


def glide_f0(seconds):
    """f0 of a voice gliding 150-190-115 Hz in 0.3 s (as fast as GRID bbaf2n), every 0.6 s."""
    return np.interp(seconds % 0.6, [0, 0.1, 0.3, 0.6], [150, 190, 115, 150])


def gliding_voice() -> Audio:
    """Three seconds of a pulse voice at :func:`glide_f0`."""
    return Audio(pulses(glide_f0(np.arange(3 * RATE) / RATE)), RATE)


def against_ideal_warp(out, tm):
    """pyin of a warped :func:`gliding_voice` against its ideal warp (the voice synthesised with
    the f0 of the source time the map gives for each output sample): (cents of the frames voiced
    in both, their count, the frames voiced in the ideal, the ideal's pyin)."""
    from .audio_quality import _pyin

    ideal = pulses(glide_f0(sample_time_map(tm, FPS, RATE, out.samples.shape[0]) / RATE))
    (f_out, v_out), (f_ideal, v_ideal) = _pyin(out.samples.astype(float), RATE), _pyin(ideal, RATE)
    both = v_out & v_ideal
    return 1200 * np.log2(f_out[both] / f_ideal[both]), both.sum(), v_ideal.sum(), (f_ideal, v_ideal)


@pytest.mark.parametrize("name", ["fast middle x0.5", "sweep 0.5 to 2.5"])
def test_fast_glides_match_the_ideal_warp(name):
    """A pulse voice gliding 150-190-115 Hz in 0.3 s (as fast as GRID bbaf2n), warped, against
    its ideal warp: the same voice synthesised with the f0 of the source time the map gives for
    each output sample. pyin hears both through the same windows, so a glide cannot pass for a
    pitch error (measured 100 % of frames within 50 cents, median 0 cents)."""
    from .audio_quality import _pyin

    voice = gliding_voice()
    tm = map_from_stretch(75, STRETCHES[name])
    out = warp_audio(voice, tm, FPS)
    cents, n_both, n_ideal, (f_ideal, v_ideal) = against_ideal_warp(out, tm)
    assert n_both >= 0.9 * n_ideal
    assert np.mean(np.abs(cents) < 50) >= 0.95 and abs(np.median(cents)) < 5
    # the check can fail: the source played through the map at varying speed (pitch x 1/stretch)
    src = sample_time_map(tm, FPS, RATE, out.samples.shape[0])
    varispeed = np.interp(src, np.arange(voice.samples.size), voice.samples)
    f_vs, v_vs = _pyin(varispeed, RATE)
    both = v_vs & v_ideal
    assert np.mean(np.abs(1200 * np.log2(f_vs[both] / f_ideal[both])) < 50) < 0.7


def test_settings_follow_the_voice_and_are_recorded():
    low, _ = pulse_voice(62.0, 75.0, seconds=1.0)
    high, _ = pulse_voice(180.0, 240.0, seconds=1.0)
    tm = np.arange(30) / 1.2
    a, b = warp_audio(low, tm, FPS), warp_audio(high, tm, FPS)
    assert a.attrs["lowest_f0_from"] == "estimated" and a.attrs["lowest_f0_hz"] == 60.0  # floor
    assert a.attrs["wsola_tolerance_s"] == pytest.approx(1 / 120, abs=1 / RATE)  # half a period
    assert a.attrs["wsola_window_s"] >= 2 / 60 - 4 / RATE  # two periods
    assert 150 < b.attrs["lowest_f0_hz"] < 185
    assert b.attrs["wsola_tolerance_s"] == 0.004 and b.attrs["wsola_window_s"] == pytest.approx(0.032)
    given = warp_audio(high, tm, FPS, lowest_f0=100.0)
    assert given.attrs["lowest_f0_from"] == "given" and given.attrs["wsola_tolerance_s"] == 0.005
    fixed = warp_audio(high, tm, FPS, **OLD_DEFAULTS)
    assert fixed.attrs["lowest_f0_from"] == "not used" and fixed.attrs["wsola_overlap"] == 4


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="'overlap'"):
        warp_audio(Audio(tone(1.0), RATE), np.arange(3.0), FPS, overlap=3)
    with pytest.raises(ValueError, match="'lowest_f0'"):
        warp_audio(Audio(tone(1.0), RATE), np.arange(3.0), FPS, lowest_f0=5.0)
    with pytest.raises(ValueError, match="'fps'"):
        warp_audio(Audio(tone(1.0), RATE), np.arange(3.0), 0.0)
