"""Factories for the render tests: a small synthetic talking clip and manipulated datasets."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.io import media
from dynmodel.rendering import manipulated_dataset

FPS = 25.0
RATE = 16000


def texture(rng, shape=(48, 64), margin=64):
    """A smooth random grey texture, wider than ``shape`` by ``margin`` pixels."""
    import cv2

    h, w = shape
    big = cv2.GaussianBlur(rng.random((h, w + margin)), (0, 0), 2.0)
    return (big - big.min()) / np.ptp(big)


def translated(big, shifts, shape=(48, 64)):
    """Frames of ``big`` moved left by each of ``shifts`` pixels (uint8 RGB)."""
    import cv2

    h, w = shape
    out = []
    for s in shifts:
        m = np.float32([[1, 0, s], [0, 1, 0]])  # content at x + s comes to x
        img = cv2.warpAffine(big.astype(np.float32), m, (w, h), flags=cv2.INTER_CUBIC,
                             borderMode=cv2.BORDER_REFLECT)
        out.append(np.repeat((img * 255).clip(0, 255).astype(np.uint8)[..., None], 3, axis=2))
    return np.stack(out)


def textured_frames(rng, n=12, shape=(48, 64), step=2.0):
    """A smooth random texture translated by ``step`` pixels per frame (uint8 RGB)."""
    return translated(texture(rng, shape), step * np.arange(n), shape)


def tone(seconds, freq=220.0, rate=RATE, amp=0.4):
    t = np.arange(int(round(seconds * rate))) / rate
    return (amp * np.sin(2 * np.pi * freq * t)).astype(np.float32)


@pytest.fixture(scope="session")
def small_clip(tmp_path_factory):
    """A 20-frame 64x48 MP4 with a 220 Hz tone: (path, frames)."""
    rng = np.random.default_rng(7)
    frames = textured_frames(rng, n=20)
    path = tmp_path_factory.mktemp("clip") / "clip.mp4"
    media.write_video(path, frames, FPS, audio=media.Audio(tone(20 / FPS), RATE), crf=10)
    return path, media.read_video(path).frames


def slow_middle(n_source, factor=1.3):
    """A smooth time map slowing the middle of a clip by ``factor`` (rate 1 at both ends)."""
    # output rate (source frames per output frame) dips to 1/factor in the middle, smoothly
    def rate(u):
        return 1.0 - (1.0 - 1.0 / factor) * np.exp(-0.5 * ((u - 0.5) / 0.15) ** 2)

    fine = np.linspace(0, 1, 2001)
    # output length so that the map reaches exactly the last source frame
    mean_rate = np.trapezoid(rate(fine), fine)
    n_out = int(round((n_source - 1) / mean_rate)) + 1
    u = np.arange(n_out) / (n_out - 1)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate(fine[1:]) + rate(fine[:-1])) * np.diff(fine))])
    tm = np.interp(u, fine, cum) / cum[-1] * (n_source - 1)
    return tm


@pytest.fixture
def make_manipulated():
    def make(time_maps, source, manipulation="timing", n_modes=2, trajectories=None):
        trajectories = trajectories or {k: np.zeros((len(v), n_modes)) for k, v in time_maps.items()}
        return manipulated_dataset(trajectories, time_maps, FPS,
                                   sources={k: str(source) for k in time_maps},
                                   manipulation=manipulation)

    return make
