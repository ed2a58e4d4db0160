"""Constructors and accessors for the datasets of ``DESIGN.md`` (the shared core of every stage).

Sequences of unequal length share one array along ``frame``, padded with NaN; ``n_frames``
says how many frames are real and ``valid`` marks frames with every value present.

Examples
--------
>>> import numpy as np
>>> from dynmodel import datasets
>>> ds = datasets.trajectories_dataset({"a": np.zeros((4, 2)), "b": np.ones((3, 2))}, fps=25.0)
>>> dict(ds.sizes)
{'sequence': 2, 'frame': 4, 'mode': 2}
>>> ds["n_frames"].values.tolist()
[4, 3]
>>> [name for name, x in datasets.iter_sequences(ds, "trajectory")]
['a', 'b']
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import numpy as np
import xarray as xr

from . import __version__
from . import _dims as D

__all__ = ["landmarks_dataset", "trajectories_dataset", "iter_sequences", "sequence_array"]


def _pad_stack(arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    n = np.array([len(a) for a in arrays], dtype=np.int64)
    out = np.full((len(arrays), int(n.max()), *arrays[0].shape[1:]), np.nan, dtype=np.float64)
    for k, a in enumerate(arrays):
        out[k, : len(a)] = a
    return out, n


def _sequence_coords(names, speakers, utterances, sources) -> dict:
    names = [str(n) for n in names]

    def per_sequence(value, what):
        if value is None:
            return names
        if isinstance(value, Mapping):
            return [str(value.get(n, n)) for n in names]
        value = [str(v) for v in value]
        if len(value) != len(names):
            raise ValueError(f"'{what}' has {len(value)} entries for {len(names)} sequences.")
        return value

    return {
        D.SEQUENCE: (D.SEQUENCE, names),
        D.SPEAKER: (D.SEQUENCE, per_sequence(speakers, "speakers")),
        D.UTTERANCE: (D.SEQUENCE, per_sequence(utterances, "utterances")),
        D.SOURCE: (D.SEQUENCE, per_sequence(sources, "sources") if sources is not None else [""] * len(names)),
    }


def _check_sequences(sequences: Mapping[str, np.ndarray], ndim: int, what: str) -> list[np.ndarray]:
    if not isinstance(sequences, Mapping) or not sequences:
        raise TypeError(f"'sequences' must be a non-empty mapping of name -> array, got {type(sequences).__name__}.")
    arrays = []
    shape = None
    for name, a in sequences.items():
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != ndim:
            raise ValueError(f"sequence {name!r}: expected a {ndim}-d array ({what}), got shape {a.shape}.")
        if len(a) == 0:
            raise ValueError(f"sequence {name!r} has no frames.")
        if shape is not None and a.shape[1:] != shape:
            raise ValueError(
                f"sequence {name!r} has shape {a.shape[1:]} per frame, but the first sequence has "
                f"{shape}: all sequences must have the same {what.split(',', 1)[1].strip(' )')}."
            )
        if np.isinf(a).any():
            raise ValueError(f"sequence {name!r} has infinite values; use NaN for missing values.")
        shape = a.shape[1:]
        arrays.append(a)
    return arrays


def landmarks_dataset(
    sequences: Mapping[str, np.ndarray],
    fps: float,
    scheme: str,
    landmark_names: Sequence[str] | None = None,
    regions: Sequence[str] | None = None,
    speakers=None,
    utterances=None,
    sources=None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a ``landmarks`` dataset from one ``(frame, landmark, axis)`` array per sequence.

    Parameters
    ----------
    sequences : mapping of str to ndarray (frame, landmark, axis)
        Pixel positions; NaN where a detection is missing.
    fps : float
        Frames per second (the same for every sequence).
    scheme : str
        Landmark scheme (``"dlib68"``, ``"paper49"``, ``"mediapipe478"`` or any name when
        ``landmark_names`` and ``regions`` are given).
    speakers, utterances, sources : mapping or sequence, optional
        Per-sequence labels; by default the sequence name.
    """
    arrays = _check_sequences(sequences, 3, "(frame, landmark, axis)")
    n_landmarks, n_axes = arrays[0].shape[1:]
    if landmark_names is None or regions is None:
        from .landmarks.schemes import scheme as named_scheme

        names, regs = named_scheme(scheme)
        landmark_names = landmark_names or names
        regions = regions or regs
    if len(landmark_names) != n_landmarks or len(regions) != n_landmarks:
        raise ValueError(
            f"the arrays have {n_landmarks} landmarks but scheme {scheme!r} has {len(landmark_names)}."
        )
    if n_axes not in (2, 3):
        raise ValueError(f"landmarks must have 2 (x, y) or 3 (x, y, z) axes, got {n_axes}.")
    data, n = _pad_stack(arrays)
    valid = np.isfinite(data).all(axis=(2, 3))
    coords = _sequence_coords(list(sequences), speakers, utterances, sources)
    coords.update(
        {
            D.TIME: (D.FRAME, np.arange(data.shape[1]) / float(fps)),
            D.LANDMARK_NAME: (D.LANDMARK, list(landmark_names)),
            D.REGION: (D.LANDMARK, list(regions)),
            D.AXIS: (D.AXIS, ["x", "y", "z"][:n_axes]),
        }
    )
    ds = xr.Dataset(
        {
            "landmarks": ((D.SEQUENCE, D.FRAME, D.LANDMARK, D.AXIS), data),
            D.VALID: ((D.SEQUENCE, D.FRAME), valid),
            D.N_FRAMES: ((D.SEQUENCE,), n),
        },
        coords=coords,
        attrs={"fps": float(fps), "scheme": scheme, "dynmodel_version": __version__, **(attrs or {})},
    )
    ds["landmarks"].attrs["units"] = "pixels"
    return ds


def trajectories_dataset(
    sequences: Mapping[str, np.ndarray],
    fps: float,
    space: str = "shape",
    speakers=None,
    utterances=None,
    sources=None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a ``trajectories`` dataset from one ``(frame, mode)`` array per sequence."""
    arrays = _check_sequences(sequences, 2, "(frame, mode)")
    data, n = _pad_stack(arrays)
    valid = np.isfinite(data).all(axis=2)
    coords = _sequence_coords(list(sequences), speakers, utterances, sources)
    coords[D.TIME] = (D.FRAME, np.arange(data.shape[1]) / float(fps))
    coords[D.MODE] = (D.MODE, np.arange(1, data.shape[2] + 1))
    return xr.Dataset(
        {
            "trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), data),
            D.VALID: ((D.SEQUENCE, D.FRAME), valid),
            D.N_FRAMES: ((D.SEQUENCE,), n),
        },
        coords=coords,
        attrs={"fps": float(fps), "space": space, "dynmodel_version": __version__, **(attrs or {})},
    )


def sequence_array(ds: xr.Dataset, name: str, var: str) -> np.ndarray:
    """The real (unpadded) frames of one sequence of ``ds[var]`` as a numpy array."""
    if name not in ds[D.SEQUENCE].values:
        raise KeyError(f"no sequence {name!r}; the dataset has {ds[D.SEQUENCE].values.tolist()}.")
    one = ds[var].sel({D.SEQUENCE: name})
    frame_dim = D.FRAME if D.FRAME in one.dims else D.REF_FRAME
    n = int(ds[D.N_FRAMES].sel({D.SEQUENCE: name})) if frame_dim == D.FRAME else one.sizes[frame_dim]
    return np.asarray(one.isel({frame_dim: slice(0, n)}).values)


def iter_sequences(ds: xr.Dataset, var: str) -> Iterator[tuple[str, np.ndarray]]:
    """Yield ``(name, array)`` for every sequence, each trimmed to its real frames."""
    for name in ds[D.SEQUENCE].values.tolist():
        yield str(name), sequence_array(ds, name, var)
