"""Video and audio reading and writing with PyAV (FFmpeg).

Frames come back as RGB ``uint8`` arrays ``(frame, height, width, 3)`` with their presentation
times in seconds; audio as ``float32`` samples in [-1, 1] with their rate. Written videos are
standard MP4 files (H.264 video, AAC audio) that any player and experiment software opens;
every write is atomic.

Examples
--------
>>> from dynmodel import data
>>> from dynmodel.io import media
>>> info = media.probe(data.grid_video_path("lbbc2a"))
>>> info.fps, info.width, info.height, info.has_audio
(25.0, 360, 288, True)
>>> video = media.read_video(data.grid_video_path("lbbc2a"))
>>> video.frames.shape
(75, 288, 360, 3)
>>> audio = media.read_audio(data.grid_video_path("lbbc2a"), rate=16000)
>>> audio.rate, round(audio.duration, 2)
(16000, 3.0)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from .store import atomic_path

__all__ = [
    "MediaInfo",
    "Video",
    "Audio",
    "probe",
    "read_video",
    "iter_frames",
    "read_audio",
    "write_video",
    "write_wav",
    "MediaError",
]


class MediaError(ValueError):
    """A media file is missing, corrupt, or lacks the stream asked for."""


@dataclass(frozen=True)
class MediaInfo:
    """What a media file holds."""

    path: Path
    fps: float
    n_frames: int
    width: int
    height: int
    duration: float
    has_audio: bool
    audio_rate: int | None
    audio_channels: int | None


@dataclass
class Video:
    """Decoded frames (RGB uint8, ``(frame, height, width, 3)``) and their times in seconds."""

    frames: np.ndarray
    times: np.ndarray
    fps: float

    def __len__(self) -> int:
        return len(self.frames)


@dataclass
class Audio:
    """Audio samples (float32 in [-1, 1], ``(sample,)`` mono or ``(sample, channel)``)."""

    samples: np.ndarray
    rate: int
    #: how the audio was made (e.g. the warp's window and search, see ``warp_audio``)
    attrs: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.samples.shape[0] / self.rate


def _open(path: str | os.PathLike) -> av.container.InputContainer:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such media file: {str(path)!r}.")
    try:
        return av.open(str(path))
    except av.error.FFmpegError as err:
        raise MediaError(f"{str(path)!r} is not a readable video or audio file: {err}") from err


def probe(path: str | os.PathLike) -> MediaInfo:
    """Describe a media file without decoding it (frame count is decoded if not in the header)."""
    with _open(path) as container:
        if not container.streams.video:
            raise MediaError(f"{str(path)!r} has no video stream.")
        v = container.streams.video[0]
        fps = float(v.average_rate or v.guessed_rate or 0)
        n = v.frames
        if not n:
            n = sum(1 for _ in container.decode(video=0))
        a = container.streams.audio[0] if container.streams.audio else None
        duration = n / fps if fps else float(container.duration or 0) / av.time_base
        return MediaInfo(
            path=Path(path),
            fps=fps,
            n_frames=int(n),
            width=v.codec_context.width,
            height=v.codec_context.height,
            duration=duration,
            has_audio=a is not None,
            audio_rate=a.rate if a is not None else None,
            audio_channels=a.codec_context.channels if a is not None else None,
        )


def iter_frames(path: str | os.PathLike, gray: bool = False):
    """Yield ``(time_seconds, frame)`` for every frame, decoding one at a time.

    A frame that fails to decode ends the iteration with a :class:`MediaError` naming the frame.
    """
    fmt = "gray" if gray else "rgb24"
    with _open(path) as container:
        if not container.streams.video:
            raise MediaError(f"{str(path)!r} has no video stream.")
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        index = 0
        try:
            for frame in container.decode(stream):
                t = float(frame.time) if frame.time is not None else index / float(stream.average_rate)
                yield t, frame.to_ndarray(format=fmt)
                index += 1
        except av.error.FFmpegError as err:
            raise MediaError(f"{str(path)!r}: decoding failed after frame {index}: {err}") from err


def read_video(path: str | os.PathLike, gray: bool = False, max_frames: int | None = None) -> Video:
    """Decode every frame of a video (or the first ``max_frames``)."""
    frames, times = [], []
    for t, img in iter_frames(path, gray=gray):
        frames.append(img)
        times.append(t)
        if max_frames is not None and len(frames) >= max_frames:
            break
    if not frames:
        raise MediaError(f"{str(path)!r} has no decodable video frames.")
    info_fps = probe(path).fps
    times = np.asarray(times, dtype=float)
    return Video(frames=np.stack(frames), times=times - times[0], fps=info_fps)


def read_audio(path: str | os.PathLike, rate: int | None = None, mono: bool = True) -> Audio:
    """Decode the audio stream of a video or audio file, optionally resampled and mixed to mono."""
    with _open(path) as container:
        if not container.streams.audio:
            raise MediaError(f"{str(path)!r} has no audio stream.")
        stream = container.streams.audio[0]
        out_rate = int(rate or stream.rate)
        layout = "mono" if mono else stream.layout.name
        resampler = av.AudioResampler(format="flt", layout=layout, rate=out_rate)
        end = None  # the stream's declared end, when its container records one (MP4 does)
        if stream.duration and stream.time_base and container.format.name.startswith("mov"):
            end = float(stream.duration * stream.time_base)
        chunks = []
        try:
            for frame in container.decode(stream):
                for res in resampler.resample(frame):
                    chunks.append(res.to_ndarray())
            for res in resampler.resample(None):
                chunks.append(res.to_ndarray())
        except av.error.FFmpegError as err:
            raise MediaError(f"{str(path)!r}: audio decoding failed: {err}") from err
    if not chunks:
        raise MediaError(f"{str(path)!r} has an empty audio stream.")
    samples = np.concatenate(chunks, axis=1)  # packed 'flt' gives (1, n*channels)
    channels = 1 if mono else len(av.AudioLayout(layout).channels)
    samples = samples.reshape(-1, channels) if channels > 1 else samples.reshape(-1)
    if end is not None:  # AAC decoders return the last frame whole: drop its padding
        samples = samples[: max(1, int(round(end * out_rate)))]
    return Audio(samples=np.ascontiguousarray(samples, dtype=np.float32), rate=out_rate)


def _fps_fraction(fps: float) -> Fraction:
    for known in (Fraction(30000, 1001), Fraction(24000, 1001), Fraction(60000, 1001)):
        if abs(float(known) - fps) < 1e-3:
            return known
    return Fraction(fps).limit_denominator(1001)


def write_video(
    path: str | os.PathLike,
    frames: np.ndarray,
    fps: float,
    audio: Audio | None = None,
    crf: int = 18,
) -> Path:
    """Write RGB frames (and optional audio) as an MP4 file: H.264 (yuv420p) and AAC.

    Parameters
    ----------
    path : path-like
        Destination, normally ending in ``.mp4``; written atomically.
    frames : ndarray, uint8, shape (frame, height, width, 3)
        RGB frames. Odd widths or heights are padded by one pixel (H.264 needs even sizes).
    fps : float
        Frame rate (29.97 and the like are written exactly as 30000/1001).
    audio : Audio, optional
        Mono or stereo samples; muxed as AAC.
    crf : int
        H.264 quality (lower is better; 18 is visually lossless).
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(
            "Invalid value for 'frames': expected a uint8 array of shape (frame, height, width, 3), "
            f"got {frames.dtype} {frames.shape}."
        )
    if len(frames) == 0:
        raise ValueError("Invalid value for 'frames': no frames to write.")
    if not fps > 0:
        raise ValueError(f"Invalid value for 'fps': must be positive, got {fps!r}.")
    h, w = frames.shape[1:3]
    pad_h, pad_w = h % 2, w % 2
    if pad_h or pad_w:
        frames = np.pad(frames, ((0, 0), (0, pad_h), (0, pad_w), (0, 0)), mode="edge")
    path = Path(path)
    with atomic_path(path) as tmp:
        with av.open(str(tmp), mode="w", format="mp4") as container:
            vstream = container.add_stream("libx264", rate=_fps_fraction(fps))
            vstream.width, vstream.height = frames.shape[2], frames.shape[1]
            vstream.pix_fmt = "yuv420p"
            vstream.options = {"crf": str(crf), "preset": "medium"}
            astream = None
            if audio is not None:
                astream = container.add_stream("aac", rate=int(audio.rate))
                astream.layout = "mono" if audio.samples.ndim == 1 else "stereo"
            for img in frames:
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
                for packet in vstream.encode(frame):
                    container.mux(packet)
            for packet in vstream.encode():
                container.mux(packet)
            if astream is not None:
                _encode_audio(container, astream, audio)
    return path


def _encode_audio(container, astream, audio: Audio) -> None:
    samples = np.clip(np.asarray(audio.samples, dtype=np.float32), -1.0, 1.0)
    planar = samples[None, :] if samples.ndim == 1 else np.ascontiguousarray(samples.T)
    layout = "mono" if samples.ndim == 1 else "stereo"
    frame_size = astream.codec_context.frame_size or 1024
    pts = 0
    for start in range(0, planar.shape[1], frame_size):
        chunk = np.ascontiguousarray(planar[:, start : start + frame_size])
        frame = av.AudioFrame.from_ndarray(chunk, format="fltp", layout=layout)
        frame.rate = int(audio.rate)
        frame.pts = pts
        pts += chunk.shape[1]
        for packet in astream.encode(frame):
            container.mux(packet)
    for packet in astream.encode(None):
        container.mux(packet)


def write_wav(path: str | os.PathLike, audio: Audio) -> Path:
    """Write audio as 16-bit PCM WAV, atomically."""
    from scipy.io import wavfile

    path = Path(path)
    pcm = np.round(np.clip(audio.samples, -1.0, 1.0) * 32767).astype(np.int16)
    with atomic_path(path) as tmp:
        wavfile.write(tmp, int(audio.rate), pcm)
    return path
