"""Example data shipped with dynmodel: eleven GRID corpus clips and their dlib landmarks.

See ``dynmodel/data/README.md`` for provenance; the GRID corpus (Cooke et al., 2006) is
distributed under CC BY 4.0.

Examples
--------
>>> from dynmodel import data
>>> names = data.grid_clip_names()
>>> len(names), names[0]
(11, 'bbaf2n')
>>> data.grid_video_path("lbbc2a").name
'lbbc2a.mpg'
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = [
    "data_dir",
    "grid_clip_names",
    "grid_video_path",
    "grid_audio_path",
    "grid_landmarks_path",
]


def data_dir() -> Path:
    """Return the folder that holds the bundled example data."""
    return Path(str(resources.files("dynmodel") / "data"))


def grid_clip_names() -> list[str]:
    """Return the sentence codes of the bundled GRID clips, sorted."""
    return sorted(p.stem for p in (data_dir() / "grid" / "video").glob("*.mpg"))


def _check_name(name: str) -> None:
    from .._validation import check_name

    check_name("name", name, grid_clip_names(), what="GRID clip")


def grid_video_path(name: str) -> Path:
    """Path of a bundled GRID clip (MPEG-1 video with MP2 audio)."""
    _check_name(name)
    return data_dir() / "grid" / "video" / f"{name}.mpg"


def grid_audio_path(name: str) -> Path:
    """Path of a bundled GRID clip's audio, 16 kHz mono WAV."""
    _check_name(name)
    return data_dir() / "grid" / "audio" / f"{name}.wav"


def grid_landmarks_path() -> Path:
    """Path of the dlib 68-point landmarks of all bundled GRID clips (one array per clip)."""
    return data_dir() / "grid" / "landmarks" / "grid_dlib68.npz"
