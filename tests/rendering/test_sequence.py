"""Rendering a manipulated dataset to real files: MP4 (H.264 + AAC) and WAV that decode back."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel import schema
from dynmodel.io import media
from dynmodel.rendering import choose_mode, render_dataset, render_sequence

from .conftest import FPS
from .test_synthesis import MouthModel


def test_choose_mode_follows_what_was_manipulated():
    assert choose_mode("exaggerate timing alpha=1.5") == "retime"
    assert choose_mode("transfer timing from s2") == "retime"
    assert choose_mode("exaggerate timing+amplitude alpha=1.5") == "synthesis"
    assert choose_mode("reduce Amplitude") == "synthesis"
    with pytest.raises(TypeError):
        choose_mode(1.5)


def test_manipulated_dataset_is_valid(small_clip, make_manipulated):
    path, _ = small_clip
    ds = make_manipulated({"a": np.arange(10) * 1.5, "b": np.linspace(0, 19, 30)}, path)
    assert schema.check(ds, "manipulated") == []
    assert ds["time_map"].sel(sequence="a").isnull().sum() == 20  # NaN padding


@pytest.mark.parametrize("time_map", [np.linspace(0, 19, 31), np.arange(0, 19, 1.7), np.arange(20.0)])
def test_written_files_decode_with_the_expected_frames_rate_and_audio(tmp_path, small_clip,
                                                                       make_manipulated, time_map):
    path, frames = small_clip
    ds = make_manipulated({"clip": time_map}, path)
    out = render_sequence(ds, "clip")
    assert out.mode == "retime" and out.n_frames == len(time_map)
    files = out.write(tmp_path, "stim")
    info = media.probe(files["video"])
    assert info.n_frames == len(time_map)
    assert info.fps == pytest.approx(FPS)
    assert info.has_audio
    video = media.read_video(files["video"])
    assert len(video) == len(time_map)
    audio = media.read_audio(files["video"])
    assert abs(audio.duration - len(time_map) / FPS) < 1 / FPS
    wav = media.read_audio(files["audio"])
    assert abs(wav.duration - len(time_map) / FPS) < 1e-3
    # integer source times show the source frame (up to H.264 coding)
    k = int(np.flatnonzero(np.isclose(time_map, np.round(time_map)))[-1])
    src = frames[int(round(time_map[k]))].astype(float)
    assert np.abs(video.frames[k].astype(float) - src).mean() < 3.0


def test_synthesis_mode_needs_and_uses_a_synthesiser(small_clip, make_manipulated):
    path, _ = small_clip
    ds = make_manipulated({"clip": np.arange(10.0)}, path, manipulation="exaggerate amplitude alpha=1.5",
                          trajectories={"clip": np.linspace(0, 5, 10)[:, None]})
    with pytest.raises(ValueError, match="synthesiser"):
        render_sequence(ds, "clip")
    out = render_sequence(ds, "clip", synthesiser={"clip": MouthModel()}, audio=False)
    assert out.mode == "synthesis" and out.audio is None
    heights = (out.frames[:, :, 15, 0] == 20).sum(axis=1)
    np.testing.assert_array_equal(heights, 2 * np.round(np.linspace(0, 5, 10)).astype(int) + 1)
    # the background is the retimed source frame (here: frame k itself)
    retimed = render_sequence(ds, "clip", mode="retime", audio=False)
    np.testing.assert_array_equal(out.frames[:, 0], retimed.frames[:, 0])


def test_render_dataset_writes_every_sequence(tmp_path, small_clip, make_manipulated):
    path, _ = small_clip
    ds = make_manipulated({"a": np.arange(8.0), "b": np.linspace(2, 12, 13)}, path)
    written = render_dataset(ds, tmp_path)
    assert sorted(written) == ["a", "b"]
    assert media.probe(written["b"]["video"]).n_frames == 13


def test_bad_requests_are_refused(small_clip, make_manipulated):
    path, _ = small_clip
    ds = make_manipulated({"clip": np.arange(10.0)}, path)
    with pytest.raises(ValueError, match="'sequence'"):
        render_sequence(ds, "nope")
    with pytest.raises(ValueError, match="'mode'"):
        render_sequence(ds, "clip", mode="morph")
    long = make_manipulated({"clip": np.arange(30.0)}, path)
    with pytest.raises(ValueError, match="reaches source frame"):
        render_sequence(long, "clip")
    with pytest.raises(TypeError):
        render_sequence(ds.to_dataframe(), "clip")


def test_stimuli_are_encoded_keeping_fine_detail(tmp_path, rng):
    """RenderedSequence.write's default crf keeps a textured face's fine detail through H.264 (decoded,
    variance of the Laplacian within 10 % of the frames written); x264 at crf 18 loses more; tune works."""
    import cv2

    from dynmodel.rendering import RenderedSequence
    from dynmodel.rendering.quality import sharpness

    base = cv2.GaussianBlur(rng.random((96, 96)), (0, 0), 1.0)
    frames = np.stack([np.repeat(((np.roll(base, k, axis=1) - base.min()) / np.ptp(base) * 160 + 40)[..., None],
                                 3, axis=2) for k in range(8)]).astype(np.uint8)
    frames = np.clip(frames + rng.normal(0, 4, frames.shape), 0, 255).astype(np.uint8)  # skin-like grain
    kept = {}
    for label, options in (("default", {}), ("crf 18", {"crf": 18}), ("grain", {"crf": 18, "tune": "grain"})):
        paths = RenderedSequence("face", frames, None, FPS, "retime", np.arange(8.0)).write(
            tmp_path, label.replace(" ", ""), **options)
        decoded = media.read_video(paths["video"]).frames
        kept[label] = np.array([sharpness(d) / sharpness(f) for d, f in zip(decoded, frames)])
    assert 0.9 <= kept["default"].min() and kept["default"].max() <= 1.1, kept
    assert kept["crf 18"].mean() < kept["default"].mean() - 0.03 and kept["grain"].mean() > kept["crf 18"].mean(), kept
    with pytest.raises(ValueError, match="'tune'"):
        media.write_video(tmp_path / "x.mp4", frames, FPS, tune="grainy")
