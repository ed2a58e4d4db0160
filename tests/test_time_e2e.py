"""A 29.97 fps video with speech through the whole CLI, the rate never given (issue #14).

The source is ``tests/data/obama2s.mp4`` (1920x1080, 29.97 fps, "hi everybody"), re-encoded here
with PyAV at a quarter of its size (480x270, still 29.97 fps, its own audio) so that the face
models fit in seconds; its dlib landmarks are scaled by the same factor. Two copies of it under
two names make the corpus that ``align`` needs. The stimulus (the first copy with the second's
timing) must last as long as the source to one frame, at the source's rate, with the speech in
sync: the lag of the speech envelope behind the mouth's darkness measured on the decoded pixels
and sound changes by less than one frame (the sync measure of tests/rendering/test_grid.py).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dynmodel.cli import main
from dynmodel.exceptions import ResamplingWarning
from dynmodel.io import media, store
from dynmodel.rendering.sync import envelope_lag, speech_envelope
from tests.conftest import TEST_DATA

SCALE = 0.25


def _mouth_darkness(frames, box):
    (y0, y1), (x0, x1) = box
    grey = np.stack([cv2.cvtColor(f, cv2.COLOR_RGB2GRAY)[y0:y1, x0:x1] for f in frames]).astype(float)
    thr = np.percentile(grey, 20)
    return (grey < thr).mean(axis=(1, 2))


@pytest.mark.slow
def test_29_97_fps_speech_through_the_cli_without_giving_the_rate(tmp_path, capsys):
    source = media.read_video(TEST_DATA / "obama2s.mp4")
    audio = media.read_audio(TEST_DATA / "obama2s.mp4")
    assert source.fps == pytest.approx(29.97) and len(source) == 60
    small = np.stack([cv2.resize(f, (480, 270), interpolation=cv2.INTER_AREA) for f in source.frames])
    videos = tmp_path / "videos"
    for name in ("hi_a", "hi_b"):
        media.write_video(videos / f"{name}.mp4", small, fps=source.fps, audio=audio)
    lm = np.load(TEST_DATA / "obama2s_dlib68_ours.npy") * SCALE
    np.savez(tmp_path / "tracker.npz", hi_a=lm, hi_b=lm)

    def run(*argv):
        assert main([str(a) for a in argv]) == 0, capsys.readouterr().err

    run("landmarks", tmp_path / "tracker.npz", "--videos", videos, "-o", tmp_path / "landmarks.nc")  # no --fps
    landmarks = store.open_dataset(tmp_path / "landmarks.nc")
    assert abs(landmarks.attrs["fps"] - 29.97) < 1e-3
    run("models", tmp_path / "landmarks.nc", "-o", tmp_path / "models")
    run("project", tmp_path / "landmarks.nc", "--models", tmp_path / "models", "-o", tmp_path / "traj.nc")
    run("align", tmp_path / "traj.nc", "-o", tmp_path / "aligned.nc")
    run("manipulate", tmp_path / "aligned.nc", "--sequence", "hi_a", "--timing-from", "hi_b",
        "-o", tmp_path / "stim.nc")
    run("render", tmp_path / "stim.nc", "--models", tmp_path / "models", "-o", tmp_path / "out")
    [rendered] = sorted((tmp_path / "out").glob("*.mp4"))
    info = media.probe(rendered)
    assert abs(info.fps - 29.97) < 1e-3, info.fps
    assert abs(info.n_frames - 60) <= 1, info.n_frames
    sound = media.read_audio(rendered)
    assert abs(sound.duration - 60 / source.fps) < 1 / source.fps, sound.duration
    # speech in sync: the mouth's darkness in the pixels against the speech envelope, before and after
    inner = lm[:, 60:68]
    x0, y0 = (np.nanmin(inner, (0, 1)) - 2).astype(int)
    x1, y1 = (np.nanmax(inner, (0, 1)) + 2).astype(int)
    box = ((y0, y1), (x0, x1))
    out_frames = media.read_video(rendered).frames
    before = envelope_lag(_mouth_darkness(small, box), speech_envelope(audio, source.fps, 60))
    after = envelope_lag(_mouth_darkness(out_frames, box), speech_envelope(sound, source.fps, len(out_frames)))
    print(f"frames {info.n_frames} at {info.fps:.5f} fps, sound {sound.duration:.3f} s, lag {before:.2f} -> "
          f"{after:.2f} frames")
    assert abs(after - before) < 1.0, (before, after)


@pytest.mark.slow
def test_a_mixed_25_and_29_97_fps_corpus_is_resampled_on_purpose_and_rendered_at_the_right_times(tmp_path, capsys):
    """GRID clips (25 fps) and the downscaled 29.97 fps clip in one corpus: the landmarks hold a rate
    per sequence, align resamples to 29.97 fps and says so, and a GRID face rendered with the
    29.97 fps clip's timing takes its frames at the right times from its 25 fps video."""
    from dynmodel import data, datasets

    source = media.read_video(TEST_DATA / "obama2s.mp4")
    audio = media.read_audio(TEST_DATA / "obama2s.mp4")
    small = np.stack([cv2.resize(f, (480, 270), interpolation=cv2.INTER_AREA) for f in source.frames])
    videos = tmp_path / "videos"
    media.write_video(videos / "hi.mp4", small, fps=source.fps, audio=audio)
    arrays = {"hi": np.load(TEST_DATA / "obama2s_dlib68_ours.npy") * SCALE}
    with np.load(data.grid_landmarks_path()) as z:
        for name in ("lbbc2a", "pwij3p"):
            arrays[name] = z[name]
            (videos / f"{name}.mpg").symlink_to(data.grid_video_path(name))
    np.savez(tmp_path / "tracker.npz", **arrays)

    def run(*argv):
        capsys.readouterr()
        assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
        return capsys.readouterr().err

    run("landmarks", tmp_path / "tracker.npz", "--videos", videos, "-o", tmp_path / "landmarks.nc")
    rates = datasets.frame_rates(store.open_dataset(tmp_path / "landmarks.nc"))
    assert rates == {"hi": pytest.approx(29.97, abs=1e-3), "lbbc2a": 25.0, "pwij3p": 25.0}
    run("models", tmp_path / "landmarks.nc", "-o", tmp_path / "models")
    run("project", tmp_path / "landmarks.nc", "--models", tmp_path / "models", "-o", tmp_path / "traj.nc")
    assert datasets.frame_rates(store.open_dataset(tmp_path / "traj.nc")) == rates
    with pytest.warns(ResamplingWarning, match=r"lbbc2a \(25 fps\)"):
        run("align", tmp_path / "traj.nc", "-o", tmp_path / "aligned.nc")
    aligned = store.open_dataset(tmp_path / "aligned.nc")
    assert abs(aligned.attrs["fps"] - 29.97) < 1e-3 and "ResamplingWarning" in aligned.attrs["dynmodel_warnings"]
    run("manipulate", tmp_path / "aligned.nc", "--sequence", "lbbc2a", "--timing-from", "hi",
        "-o", tmp_path / "stim.nc")
    with pytest.warns(ResamplingWarning, match="time map scaled by 0.834"):  # 25 / 29.97: frames at the same times
        run("render", tmp_path / "stim.nc", "--models", tmp_path / "models", "-o", tmp_path / "out")
    [rendered] = sorted((tmp_path / "out").glob("*.mp4"))
    info = media.probe(rendered)
    assert abs(info.fps - 29.97) < 1e-3 and abs(info.n_frames - 60) <= 1
