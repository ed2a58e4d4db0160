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
    "is_variable_rate",
    "constant_rate_indices",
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
    frame_rate: Fraction | None = None
    frame_times: np.ndarray | None = None
    variable_frame_rate: bool = False


@dataclass
class Video:
    """Decoded frames (RGB uint8, ``(frame, height, width, 3)``) and their times in seconds."""

    frames: np.ndarray
    times: np.ndarray
    fps: float
    notes: tuple = ()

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
        raise MediaError(f"{str(path)!r} is not a readable video or audio file ({err}); check that it is one, "
                         "or re-encode it (e.g. ffmpeg -i IN OUT.mp4).") from err


#: a frame step further than this fraction of the nominal step from it makes a variable frame rate
VFR_TOLERANCE = 0.25


def _frame_times(container, stream) -> np.ndarray:
    """Presentation times (s) of every video frame, from the packets' timestamps (no decoding)."""
    pts = [p.pts for p in container.demux(stream) if p.pts is not None and p.size]
    if not pts or stream.time_base is None:
        return np.zeros(0)
    t = np.sort(np.asarray(pts, dtype=float)) * float(stream.time_base)
    return t - t[0]


def is_variable_rate(times: np.ndarray, fps: float, tolerance: float = VFR_TOLERANCE) -> bool:
    """True when some step between frame times differs from ``1 / fps`` by more than ``tolerance`` of it.

    Parameters
    ----------
    times : ndarray
        Frame times in seconds, increasing.
    fps : float
        The nominal frame rate.
    tolerance : float
        The largest deviation of a step allowed, as a fraction of ``1 / fps``.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_variable_rate(np.arange(10) / 25, 25.0)
    False
    >>> is_variable_rate(np.array([0, 0.04, 0.08, 0.2, 0.24]), 25.0)
    True
    """
    if len(times) < 3 or not fps > 0:
        return False
    return bool((np.abs(np.diff(times) * fps - 1.0) > tolerance).any())


def probe(path: str | os.PathLike) -> MediaInfo:
    """Describe a media file without decoding it (frame count is decoded if not in the header).

    The frame rate is the stream's own rational rate (``frame_rate``, e.g. 30000/1001; ``fps``
    is the same as a float); ``frame_times`` are the frames' presentation times from the packet
    timestamps, and ``variable_frame_rate`` says whether they are unevenly spaced (a step more
    than a quarter frame from the nominal one).

    Parameters
    ----------
    path : path-like
        A video file.

    Returns
    -------
    MediaInfo

    Examples
    --------
    >>> from dynmodel import data
    >>> info = probe(data.grid_video_path("lbbc2a"))
    >>> info.frame_rate, info.variable_frame_rate, len(info.frame_times)
    (Fraction(25, 1), False, 75)
    """
    with _open(path) as container:
        if not container.streams.video:
            raise MediaError(f"{str(path)!r} has no video stream; give the video the landmarks were tracked on.")
        v = container.streams.video[0]
        rate = v.average_rate or v.guessed_rate or v.base_rate
        if not rate or not float(rate) > 0:
            raise MediaError(f"{str(path)!r} records no frame rate; re-encode it at a constant rate "
                             "(e.g. ffmpeg -i IN -r 25 OUT.mp4) or give 'fps'.")
        frame_rate = Fraction(rate.numerator, rate.denominator)
        fps = float(frame_rate)
        try:
            times = _frame_times(container, v)
        except av.error.FFmpegError as err:
            raise MediaError(f"{str(path)!r} is corrupt (reading its packets failed: {err}); "
                             "re-encode or re-download it.") from err
        n = v.frames or len(times)
        if not n:
            container.seek(0)
            n = sum(1 for _ in container.decode(video=0))
        a = container.streams.audio[0] if container.streams.audio else None
        duration = n / fps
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
            frame_rate=frame_rate,
            frame_times=times,
            variable_frame_rate=is_variable_rate(times, fps),
        )


def constant_rate_indices(times: np.ndarray, fps: float) -> np.ndarray:
    """For a constant-rate grid ``k / fps`` over ``times``' span, the index of the nearest frame.

    This is how dynmodel resamples a variable-frame-rate video (and its landmarks, with the same
    indices) to a constant rate.

    Parameters
    ----------
    times : ndarray
        Frame times in seconds from 0, increasing.
    fps : float
        The constant rate wanted.

    Returns
    -------
    ndarray of int
        One frame index per frame of the constant-rate grid.

    Examples
    --------
    >>> constant_rate_indices(np.array([0, 0.04, 0.14, 0.16]), 25.0).tolist()
    [0, 1, 1, 2, 3]
    """
    times = np.asarray(times, dtype=float)
    grid = np.arange(int(np.floor(times[-1] * fps + 0.5)) + 1) / fps
    right = np.clip(np.searchsorted(times, grid), 1, len(times) - 1)
    left = right - 1
    return np.where(grid - times[left] <= times[right] - grid, left, right)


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


def read_video(path: str | os.PathLike, gray: bool = False, max_frames: int | None = None,
               variable_rate: str = "refuse") -> Video:
    """Decode every frame of a video (or the first ``max_frames``).

    Parameters
    ----------
    path : path-like
        The video.
    gray : bool
        Decode to grey levels instead of RGB.
    max_frames : int, optional
        Only the first frames.
    variable_rate : {"refuse", "resample"}
        What to do with a variable-frame-rate video: refuse it (a :class:`MediaError` saying how
        to re-encode it), or resample it to its nominal constant rate by taking the frame nearest
        to each ``k / fps`` (a :class:`~dynmodel.exceptions.ResamplingWarning`, noted in
        ``Video.notes``).

    Returns
    -------
    Video

    Examples
    --------
    >>> from dynmodel import data
    >>> read_video(data.grid_video_path("lbbc2a"), max_frames=3).times.tolist()
    [0.0, 0.04, 0.08]
    """
    from .._validation import check_option

    check_option("variable_rate", variable_rate, ("refuse", "resample"))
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
    times = times - times[0]
    notes = ()
    if is_variable_rate(times, info_fps):
        steps = np.diff(times) * 1000
        what = (f"{str(path)!r} has a variable frame rate (frame steps from {steps.min():.1f} to "
                f"{steps.max():.1f} ms at a nominal {info_fps:g} fps)")
        if variable_rate == "refuse":
            raise MediaError(f"{what}; re-encode it at a constant rate (ffmpeg -i IN -fps_mode cfr "
                             f"-r {info_fps:g} OUT.mp4) or pass variable_rate='resample'.")
        from ..exceptions import ResamplingWarning, warn

        index = constant_rate_indices(times, info_fps)
        note = f"{what}: resampled to {info_fps:g} fps by taking the nearest frame ({len(index)} frames)"
        warn(ResamplingWarning(note))
        frames = [frames[i] for i in index]
        times = np.arange(len(index)) / info_fps
        notes = (note,)
    return Video(frames=np.stack(frames), times=times, fps=info_fps, notes=notes)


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
    tune: str | None = None,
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
    tune : {'film', 'grain', 'animation', 'stillimage'}, optional
        x264's tuning (default: none); ``'grain'`` keeps fine detail that the default smooths away
        at a given crf (see :meth:`dynmodel.rendering.RenderedSequence.write`).

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> frames = np.full((4, 32, 32, 3), 128, np.uint8)
    >>> path = write_video(pathlib.Path(tempfile.mkdtemp()) / "grey.mp4", frames, 25.0, tune="grain")
    >>> probe(path).n_frames
    4
    """
    from .._validation import check_option

    if tune is not None:
        check_option("tune", tune, ("film", "grain", "animation", "stillimage"))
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
            vstream.options = {"crf": str(crf), "preset": "medium", **({"tune": tune} if tune else {})}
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
