import numpy as np
import pytest

from dynmodel import data
from dynmodel.io import media


def test_grid_clip_reads_with_audio():
    path = data.grid_video_path("lbbc2a")
    video = media.read_video(path)
    assert video.frames.shape == (75, 288, 360, 3) and video.frames.dtype == np.uint8
    np.testing.assert_allclose(np.diff(video.times), 1 / 25, atol=1e-6)
    audio = media.read_audio(path)
    assert audio.rate == 44100 and abs(audio.duration - 3.0) < 0.05
    # the bundled 16 kHz wav is the same speech: their envelopes correlate strongly
    wav = media.read_audio(data.grid_audio_path("lbbc2a"))
    ours = media.read_audio(path, rate=16000)
    n = min(len(wav.samples), len(ours.samples)) // 160 * 160
    env = lambda x: np.abs(x[:n]).reshape(-1, 160).mean(1)  # noqa: E731
    assert np.corrcoef(env(wav.samples), env(ours.samples))[0, 1] > 0.9


def test_write_and_read_back_mp4(tmp_path, rng):
    frames = rng.integers(0, 255, size=(30, 101, 65, 3), dtype=np.uint8)  # odd sizes get padded
    t = np.arange(16000 * 30 // 25) / 16000
    audio = media.Audio(samples=(0.3 * np.sin(2 * np.pi * 440 * t)).astype(np.float32), rate=16000)
    path = media.write_video(tmp_path / "x.mp4", frames, fps=25.0, audio=audio)
    info = media.probe(path)
    assert (info.n_frames, info.fps, info.width, info.height) == (30, 25.0, 66, 102)
    back = media.read_audio(path)
    assert abs(back.duration - 30 / 25) < 1 / 25
    spectrum = np.abs(np.fft.rfft(back.samples[2000:14000]))
    peak = np.fft.rfftfreq(12000, 1 / back.rate)[spectrum.argmax()]
    assert abs(peak - 440) < 5


def test_ntsc_rate_is_exact(tmp_path):
    frames = np.zeros((10, 32, 32, 3), dtype=np.uint8)
    path = media.write_video(tmp_path / "ntsc.mp4", frames, fps=29.97)
    assert abs(media.probe(path).fps - 30000 / 1001) < 1e-6


def test_wav_round_trip(tmp_path):
    audio = media.Audio(samples=np.linspace(-0.5, 0.5, 800, dtype=np.float32), rate=8000)
    back = media.read_audio(media.write_wav(tmp_path / "a.wav", audio))
    np.testing.assert_allclose(back.samples, audio.samples, atol=1e-4)


def test_bad_media(tmp_path):
    bad = tmp_path / "corrupt.mp4"
    bad.write_bytes(b"\x00" * 1000)
    with pytest.raises(media.MediaError, match="corrupt.mp4' is not a readable video"):
        media.probe(bad)
    with pytest.raises(FileNotFoundError):
        media.read_video(tmp_path / "missing.mp4")
    with pytest.raises(media.MediaError, match="has no video stream"):
        media.read_video(data.grid_audio_path("lbbc2a"))
    with pytest.raises(ValueError, match="uint8 array of shape"):
        media.write_video(tmp_path / "y.mp4", np.zeros((3, 8, 8)), fps=25)
    assert not (tmp_path / "y.mp4").exists()


def test_truncated_video_fails_or_reads_fewer_frames(tmp_path):
    """A clip cut short (as by a failed download) reads what is there, never garbage shapes."""
    src = data.grid_video_path("lbbc2a").read_bytes()
    cut = tmp_path / "cut.mpg"
    cut.write_bytes(src[: len(src) // 3])
    video = media.read_video(cut)
    assert 0 < len(video) < 75
    assert video.frames.shape[1:] == (288, 360, 3)
