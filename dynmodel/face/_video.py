"""The video frames behind a landmarks dataset, checked against it."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping

import numpy as np
import xarray as xr

from .. import _dims as D
from ..io import media


def _frames_of(item, name: str) -> np.ndarray:
    if isinstance(item, media.Video):
        return item.frames
    if isinstance(item, np.ndarray):
        if item.ndim != 4 or item.shape[-1] != 3:
            raise ValueError(f"video of sequence {name!r}: expected (frame, height, width, 3) RGB frames, got {item.shape}.")
        return item
    if isinstance(item, str | os.PathLike):
        return media.read_video(item).frames
    raise TypeError(f"video of sequence {name!r}: expected a path, a media.Video or an array, got {type(item).__name__}.")


def iter_sequence_frames(ds: xr.Dataset, videos: Mapping | None) -> Iterator[tuple[int, str, np.ndarray]]:
    """Yield ``(index, name, frames)`` for each sequence of ``ds``; frames ``(frame, H, W, 3)`` uint8.

    ``videos`` maps sequence names to a video path, a :class:`dynmodel.io.media.Video` or an
    array of frames; by default each sequence's ``source`` coordinate is read. A video shorter
    than its landmarks is an error (frames beyond the landmarks are ignored).
    """
    names = [str(s) for s in ds[D.SEQUENCE].values]
    n = np.asarray(ds[D.N_FRAMES].values)
    if videos is not None and not isinstance(videos, Mapping):
        raise TypeError(f"'videos' must be a mapping of sequence name -> video path or frames, got {type(videos).__name__}.")
    sources = [str(s) for s in ds[D.SOURCE].values] if D.SOURCE in ds.coords else [""] * len(names)
    for k, name in enumerate(names):
        if videos is not None and name in videos:
            item = videos[name]
        elif sources[k]:
            item = sources[k]
        else:
            raise ValueError(f"no video for sequence {name!r}: pass it in 'videos' or set the dataset's 'source'.")
        frames = _frames_of(item, name)
        if len(frames) < n[k]:
            raise ValueError(f"the video of sequence {name!r} has {len(frames)} frames, shorter than its "
                             f"{int(n[k])} frames of landmarks; trim the landmarks or give the full video.")
        yield k, name, frames
