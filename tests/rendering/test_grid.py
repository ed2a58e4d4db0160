"""On the real GRID clips: sync before and after a timing manipulation, real files, AAM synthesis."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel import data
from dynmodel.io import media
from dynmodel.rendering import (
    envelope_lag,
    manipulated_dataset,
    mouth_opening,
    render_sequence,
    speech_envelope,
    warp_audio,
)

from .conftest import FPS, slow_middle

CLIP = "lbbc2a"


@pytest.fixture(scope="module")
def grid_dlib():
    return dict(np.load(data.grid_landmarks_path()))


def _filled(x):
    x = np.asarray(x, float)
    ok = np.isfinite(x)
    i = np.arange(x.size)
    return np.interp(i, i[ok], x[ok])


@pytest.mark.parametrize("name", data.grid_clip_names())
def test_mouth_speech_lag_is_kept_by_a_timing_manipulation(grid_dlib, name):
    """Inner-lip opening (dlib 62/66) vs speech envelope, before and after a 1.3x slow-down in the
    middle: the video shows source frame time_map[k] at output frame k, the audio is warped."""
    tm = slow_middle(75, 1.3)
    audio = media.read_audio(data.grid_audio_path(name))  # 16 kHz wav
    mouth = _filled(mouth_opening(grid_dlib[name]))
    before = envelope_lag(mouth, speech_envelope(audio, FPS, 75))
    after = envelope_lag(np.interp(tm, np.arange(75), mouth),
                         speech_envelope(warp_audio(audio, tm, FPS), FPS, len(tm)))
    assert abs(before) < 2  # a plausible lag (the method can fail: see test_sync)
    # README: the lag changes by at most 0.28 frame on all 11 clips (bbaf2n: 0.285); margin 1.5x
    assert abs(after - before) <= 0.28 * 1.5, (before, after)


def _mouth_darkness(frames, box):
    (y0, y1), (x0, x1) = box
    g = frames[:, y0:y1, x0:x1].astype(float).mean(-1)
    return g, lambda thr: (g < thr).mean(axis=(1, 2))


@pytest.fixture(scope="module")
def grid_source():
    path = data.grid_video_path(CLIP)
    return path, media.read_video(path).frames, media.read_audio(path)


def test_rendered_grid_stimulus_decodes_and_stays_in_sync_end_to_end(tmp_path, grid_dlib, grid_source):
    """Everything measured on the decoded MP4: frame count, rate, audio duration, and the lag of the
    speech envelope behind the mouth opening measured from the pixels (dark inner-mouth area)."""
    path, frames, audio = grid_source
    tm = slow_middle(75, 1.3)
    ds = manipulated_dataset({CLIP: np.zeros((len(tm), 1))}, {CLIP: tm}, FPS, sources={CLIP: str(path)},
                             manipulation="slow down the middle timing x1.3")
    out = render_sequence(ds, CLIP, source_frames=frames, source_audio=audio)
    files = out.write(tmp_path, "stim")
    info = media.probe(files["video"])
    assert (info.n_frames, info.fps, info.has_audio) == (len(tm), FPS, True)
    video = media.read_video(files["video"]).frames
    sound = media.read_audio(files["video"])
    assert abs(sound.duration - len(tm) / FPS) < 1 / FPS
    assert abs(media.read_audio(files["audio"]).duration - len(tm) / FPS) < 1e-3
    inner = grid_dlib[CLIP][:, 60:68]
    x0, y0 = (np.nanmin(inner, (0, 1)) - 2).astype(int)
    x1, y1 = (np.nanmax(inner, (0, 1)) + 2).astype(int)
    g0, dark0 = _mouth_darkness(frames, ((y0, y1), (x0, x1)))
    _, dark1 = _mouth_darkness(video, ((y0, y1), (x0, x1)))
    thr = np.percentile(g0, 20)
    before = envelope_lag(dark0(thr), speech_envelope(audio, FPS, 75))
    after = envelope_lag(dark1(thr), speech_envelope(sound, FPS, len(video)))
    # measured 0.043 frame on lbbc2a (0.029 before encoding: the codecs add ~0.015); margin 1.5x.
    # The measure itself, not the sync, varies more between clips (bbaf2n: 0.46 decoded, 0.29
    # before encoding; see test_mouth_speech_lag_is_kept_by_a_timing_manipulation)
    assert abs(after - before) <= 0.043 * 1.5, (before, after)
    # and the mouth signal of the rendered pixels follows the time map
    np.testing.assert_array_less(0.9, np.corrcoef(dark1(thr), np.interp(tm, np.arange(75), dark0(thr)))[0, 1])


def test_timing_transfer_between_grid_speakers_renders_on_the_other_speakers_time_base(grid_source):
    from dynmodel.alignment.common import transfer_timing
    from dynmodel.face.motion import MotionSpace
    from dynmodel.landmarks.formats import load_grid_landmarks

    path, frames, audio = grid_source
    lm = load_grid_landmarks([CLIP, "swiz3n", "brbk7n"])
    traj = MotionSpace(n_modes=6).fit(lm).transform(lm)
    ds = transfer_timing(traj, content=CLIP, timing="swiz3n")
    out = render_sequence(ds, CLIP, source_frames=frames, source_audio=audio)
    assert out.mode == "retime"  # only the timing changed
    assert out.n_frames == 75 and out.audio.duration == pytest.approx(3.0)
    assert not np.allclose(out.time_map, np.arange(75))


def test_amplitude_exaggeration_by_aam_synthesis_opens_the_mouth_wider(grid_source):
    from dynmodel.face import AppearanceModel
    from dynmodel.landmarks.formats import load_grid_landmarks

    path, frames, audio = grid_source
    lm = load_grid_landmarks([CLIP])
    aam = AppearanceModel().fit(lm)
    app = aam.transform(lm)
    c = app["trajectory"].values[0]
    mean = c.mean(0)
    names = {a: f"amp_{a}" for a in (0.5, 1.0, 1.5)}
    ds = manipulated_dataset({n: mean + a * (c - mean) for a, n in names.items()},
                             {n: np.arange(75.0) for n in names.values()}, FPS,
                             sources={n: str(path) for n in names.values()}, space="appearance",
                             manipulation={n: f"exaggerate amplitude alpha={a}" for a, n in names.items()})
    for v in ("scale", "rotation", "translation_x", "translation_y"):
        ds[v] = (("sequence", "frame"), np.repeat(app[v].values, 3, axis=0))
    inner = lm["landmarks"].values[0, :, 60:68]
    x0, y0 = (np.nanmin(inner, (0, 1)) - 2).astype(int)
    x1, y1 = (np.nanmax(inner, (0, 1)) + 2).astype(int)
    thr = np.percentile(frames[:, y0:y1, x0:x1].mean(-1), 20)
    spread = {}
    for a, n in names.items():
        out = render_sequence(ds, n, synthesiser=aam, source_frames=frames, audio=False)
        assert out.mode == "synthesis" and out.frames.shape == frames.shape
        dark = (out.frames[:, y0:y1, x0:x1].mean(-1) < thr).mean(axis=(1, 2))
        spread[a] = dark.std()  # how much the mouth area changes over the sentence
        if a == 1.0:  # the model's reconstruction of the real frames
            mse = ((out.frames.astype(float) - frames) ** 2)[:, y0:y1, x0:x1].mean()
            assert 10 * np.log10(255**2 / mse) > 22  # PSNR (dB) in the mouth region
    assert spread[0.5] < spread[1.0] < spread[1.5]


def test_dynamics_model_exaggeration_renders_by_the_mode_it_needs(tmp_path, grid_source):
    """dynmodel.dynamics.exaggerate on the GRID clips: every level renders through the real-frame
    warp path; timing only gives exactly the retimed real frames (no shape change); timing +
    amplitude warps them; full synthesis stays available; all decode in sync."""
    from dynmodel.alignment.common import align_to_common_time_base
    from dynmodel.dynamics import DynamicsModel
    from dynmodel.dynamics.manipulate import exaggerate
    from dynmodel.face import AppearanceModel
    from dynmodel.face.motion import MotionSpace
    from dynmodel.landmarks.formats import load_grid_landmarks
    from dynmodel.rendering import motion_synthesiser

    path, frames, audio = grid_source
    lm = load_grid_landmarks()
    space = MotionSpace(n_modes=6).fit(lm)
    traj = space.transform(lm)
    aligned = align_to_common_time_base(traj)
    model = DynamicsModel(variance=0.95).fit(aligned)
    aam = AppearanceModel().fit(load_grid_landmarks([CLIP]))
    synth = motion_synthesiser(space, aam, CLIP)
    poses = np.stack([traj[v].sel(sequence=CLIP).values for v in
                      ("scale", "rotation", "translation_x", "translation_y")], 1)
    for part, mode in (("timing", "auto"), ("both", "auto"), ("both", "synthesis")):
        ds = exaggerate(model, aligned, CLIP, 1.5, part=part, trajectories=traj)
        name = str(ds.sequence.values[0])
        out = render_sequence(ds, name, mode=mode, synthesiser=synth, source_frames=frames, source_audio=audio,
                              source_poses=poses)
        assert out.mode == ("warp" if mode == "auto" else mode)
        retimed = render_sequence(ds, name, mode="retime", source_frames=frames, audio=False).frames
        diff = np.abs(out.frames.astype(int) - retimed)
        if part == "timing":  # the shape does not change: the warp path gives the retimed frames back
            assert diff.max() <= 1 and out.attrs["largest_mouth_change_px"] < 1e-9
        else:  # the face moved, everything far from it is the retimed real frame
            assert diff.max() > 20 and diff[:, :30].max() <= 1
        files = out.write(tmp_path, name)
        info = media.probe(files["video"])
        assert info.n_frames == out.n_frames == int(ds.n_frames[0]) and info.fps == FPS
        assert abs(media.read_audio(files["video"]).duration - out.n_frames / FPS) < 1 / FPS
    with pytest.raises(ValueError, match="'speaker'"):
        motion_synthesiser(space, aam, "nobody")
    with pytest.raises(TypeError, match="'space'"):
        motion_synthesiser(aam, aam, CLIP)


def _f0_track(x, rate, fmin=70.0, fmax=300.0):
    """F0 (Hz) of voiced 40 ms frames by autocorrelation (independent of WSOLA)."""
    n, hop = int(0.04 * rate), int(0.01 * rate)
    starts = range(0, len(x) - n, hop)
    rms = np.array([np.sqrt(np.mean(x[i : i + n] ** 2)) for i in starts])
    out = []
    for r, i in zip(rms, starts):
        if r < 0.3 * np.percentile(rms, 95):
            continue
        f = x[i : i + n] - x[i : i + n].mean()
        ac = np.correlate(f, f, "full")[n - 1 :]
        ac = ac / ac[0]
        lo, hi = int(rate / fmax), int(rate / fmin)
        k = lo + int(np.argmax(ac[lo:hi]))
        if ac[k] < 0.6:
            continue
        a, b, c = ac[k - 1 : k + 2]
        out.append(rate / (k + 0.5 * (a - c) / (a - 2 * b + c)))
    return np.asarray(out)


@pytest.mark.parametrize("name", ["pwij3p", "bbaf2n", "sbia1a", "lbbc2a"])  # low male ... female voices
def test_speech_pitch_is_kept_by_a_1p5_stretch(name):
    audio = media.read_audio(data.grid_audio_path(name))
    before = np.median(_f0_track(audio.samples.astype(float), audio.rate))
    tm = np.arange(0, 74 * 1.5 + 1) / 1.5
    after = np.median(_f0_track(warp_audio(audio, tm, FPS).samples.astype(float), audio.rate))
    assert abs(after / before - 1) < 0.05, (before, after)  # (median over the clips: about 1 %)
    # the measurement can fail: resampling to the same length lowers the pitch (by a third)
    resampled = np.interp(np.arange(int(len(audio.samples) * 1.5)) / 1.5, np.arange(len(audio.samples)),
                          audio.samples)
    assert np.median(_f0_track(resampled, audio.rate, fmin=50.0)) < 0.9 * before
