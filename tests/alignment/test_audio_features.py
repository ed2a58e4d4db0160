"""MFCCs at the video frame rate, checked against an obvious implementation and real audio."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.alignment.audio import _hz_to_mel, audio_trajectories, mel_filterbank, mfcc


def test_one_frame_equals_the_textbook_recipe():
    rng = np.random.default_rng(0)
    rate, fps = 16000, 25.0
    x = rng.standard_normal(rate)
    got = mfcc(x, rate, fps, n_frames=25)
    k = 10  # frame 10: window of 1280 samples centred on 10 / 25 s
    win = 1280
    y = np.r_[x[0], x[1:] - 0.97 * x[:-1]]
    seg = y[int(round(k * rate / fps)) - win // 2: int(round(k * rate / fps)) - win // 2 + win] * np.hanning(win)
    n_fft = 2048
    spec = np.abs(np.fft.fft(seg, n_fft)[: n_fft // 2 + 1]) ** 2  # full FFT, not rfft
    log_mel = np.log(mel_filterbank(26, n_fft, rate, 60.0, 7600.0) @ spec)
    n = np.arange(26)
    dct = np.array([np.sqrt((1 if q == 0 else 2) / 26) * np.sum(log_mel * np.cos(np.pi * q * (2 * n + 1) / 52))
                    for q in range(13)])
    np.testing.assert_allclose(got[k], dct, rtol=1e-9, atol=1e-9)


def test_a_tone_lights_the_filter_at_its_frequency():
    rate, n_fft = 16000, 2048
    fb = mel_filterbank(26, n_fft, rate, 60.0, 7600.0)
    centres = np.argmax(fb, axis=1) * rate / n_fft
    for f in (300.0, 1000.0, 3000.0):
        spec = np.zeros(n_fft // 2 + 1)
        spec[int(round(f * n_fft / rate))] = 1.0
        best = int(np.argmax(fb @ spec))
        assert abs(_hz_to_mel(centres[best]) - _hz_to_mel(f)) <= (_hz_to_mel(7600) - _hz_to_mel(60)) / 27


def test_real_clip_audio_on_video_frames():
    from dynmodel.landmarks.formats import load_grid_landmarks

    lm = load_grid_landmarks(["lbbc2a"])
    audio = audio_trajectories(lm)
    assert audio.sizes["frame"] == 75 and audio.attrs["space"] == "audio"
    c0 = audio["trajectory"].values[0, :, 0]
    # speech (words 12-51 by forced alignment) is louder than the silence before it
    assert c0[20:45].mean() > c0[:8].mean() + 3


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="'samples'"):
        mfcc(np.zeros((10, 2)), 16000, 25.0)
    with pytest.raises(ValueError, match="no source file"):
        from dynmodel.alignment.synthetic import synthetic_family

        audio_trajectories(synthetic_family(n_sequences=2, n_frames=10, seed=0).trajectories.drop_vars("source"))
