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

__all__ = ["landmarks_dataset", "trajectories_dataset", "iter_sequences", "sequence_array",
           "frame_rate", "frame_rates", "resample_to_rate"]


def _rates(fps, names: list[str]) -> tuple[float | None, np.ndarray | None]:
    """``(fps, None)`` when every sequence has the same rate, else ``(None, per-sequence rates)``."""
    from ._validation import check_range

    if isinstance(fps, Mapping):
        missing = [n for n in names if n not in fps]
        if missing:
            raise ValueError(f"Invalid value for 'fps': no frame rate for sequence(s) {missing}; give one per "
                             "sequence or a single number.")
        rates = [fps[n] for n in names]
    elif np.ndim(fps) == 0:
        rates = [fps] * len(names)
    else:
        rates = list(fps)
        if len(rates) != len(names):
            raise ValueError(f"Invalid value for 'fps': {len(rates)} rates for {len(names)} sequences; give one "
                             "per sequence or a single number.")
    rates = np.array([check_range(f"fps of sequence {n!r}", float(r) if isinstance(r, np.floating | np.integer)
                                  else r, low=0, low_inclusive=False) for n, r in zip(names, rates)])
    if np.allclose(rates, rates[0], rtol=1e-9, atol=0):
        return float(rates[0]), None
    return None, rates


def _set_rates(ds: xr.Dataset, fps: float | None, rates: np.ndarray | None) -> xr.Dataset:
    if fps is not None:
        ds.attrs["fps"] = fps
        ds.coords[D.TIME] = (D.FRAME, np.arange(ds.sizes[D.FRAME]) / fps)
    else:
        ds[D.FRAME_RATE] = ((D.SEQUENCE,), rates)
        ds[D.FRAME_RATE].attrs["units"] = "frames per second"
        ds.attrs.pop("fps", None)
    return ds


def frame_rates(ds: xr.Dataset) -> dict:
    """The frame rate of every sequence of ``ds``: ``{name: fps}``.

    From the ``frame_rate`` variable where sequences differ, else from ``attrs["fps"]``.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset with sequences (landmarks, trajectories, aligned, ...).

    Returns
    -------
    dict
        ``{sequence name: frames per second}``.

    Examples
    --------
    >>> ds = trajectories_dataset({"a": np.zeros((4, 2)), "b": np.zeros((5, 2))}, fps={"a": 25, "b": 29.97})
    >>> frame_rates(ds)
    {'a': 25.0, 'b': 29.97}
    """
    names = [str(n) for n in ds[D.SEQUENCE].values]
    if D.FRAME_RATE in ds:
        return {n: float(r) for n, r in zip(names, np.asarray(ds[D.FRAME_RATE].values))}
    if "fps" not in ds.attrs:
        raise ValueError("the dataset records no frame rate (neither attrs['fps'] nor a 'frame_rate' "
                         "variable); build it with dynmodel's readers, or set ds.attrs['fps'].")
    return {n: float(ds.attrs["fps"]) for n in names}


def frame_rate(ds: xr.Dataset) -> float:
    """The one frame rate of every sequence of ``ds``, or an error saying how to get one.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset with sequences.

    Returns
    -------
    float
        Frames per second.

    Raises
    ------
    ValueError
        When the sequences differ in rate (resample them with :func:`resample_to_rate`) or the
        dataset records none.

    Examples
    --------
    >>> frame_rate(trajectories_dataset({"a": np.zeros((4, 2))}, fps=29.97))
    29.97
    """
    rates = frame_rates(ds)
    values = sorted(set(rates.values()))
    if len(values) > 1:
        shown = ", ".join(f"{n}: {r:g}" for n, r in list(rates.items())[:8])
        raise ValueError(f"the sequences have different frame rates ({shown}); resample them to one rate "
                         f"first with dynmodel.datasets.resample_to_rate(ds, fps={max(values):g}).")
    return values[0]


def resample_to_rate(ds: xr.Dataset, fps: float | None = None) -> xr.Dataset:
    """Resample every sequence to one frame rate by linear interpolation in time (warned, recorded).

    Every float variable over ``(sequence, frame, ...)`` is interpolated from its frame times
    ``k / rate`` onto ``j / fps``; a new frame next to a missing one is missing. Sequences already
    at ``fps`` are unchanged. A :class:`~dynmodel.exceptions.ResamplingWarning` says which
    sequences were resampled, also in ``attrs["dynmodel_warnings"]`` and ``attrs["resampling"]``.

    Parameters
    ----------
    ds : xarray.Dataset
        A landmarks or trajectories dataset.
    fps : float, optional
        The target rate; by default the highest rate among the sequences.

    Returns
    -------
    xarray.Dataset
        The dataset at one rate (``attrs["fps"]``, no ``frame_rate`` variable).

    Examples
    --------
    >>> import warnings
    >>> ds = trajectories_dataset({"a": np.arange(26.0)[:, None], "b": np.arange(31.0)[:, None]},
    ...                           fps={"a": 25, "b": 30})
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     one = resample_to_rate(ds)
    >>> one.attrs["fps"], one["n_frames"].values.tolist(), float(one["trajectory"][0, 30, 0])
    (30.0, [31, 31], 25.0)
    """
    from ._validation import check_range
    from .exceptions import ResamplingWarning, warn

    rates = frame_rates(ds)
    target = max(rates.values()) if fps is None else check_range("fps", fps, low=0, low_inclusive=False)
    n_old = np.asarray(ds[D.N_FRAMES].values)
    changed = [n for n, r in rates.items() if abs(r - target) > 1e-9 * target]
    if not changed:
        out = ds.drop_vars(D.FRAME_RATE, errors="ignore")
        return _set_rates(out, target, None)
    n_new = np.array([int(np.floor((k - 1) * target / r + 1e-9)) + 1 for k, r in zip(n_old, rates.values())])
    size = int(n_new.max())
    names = list(rates)
    out = xr.Dataset(coords={k: v for k, v in ds.coords.items() if D.FRAME not in v.dims}, attrs=dict(ds.attrs))
    for var, da in ds.data_vars.items():
        if var == D.FRAME_RATE:
            continue
        if D.FRAME not in da.dims:
            out[var] = da
            continue
        if da.dims[:2] != (D.SEQUENCE, D.FRAME) or da.dtype.kind not in "fcb":
            raise ValueError(f"resample_to_rate: variable {var!r} has dims {da.dims}; only (sequence, frame, ...) "
                             "variables can be resampled.")
        if var == D.VALID:
            continue
        old = np.asarray(da.values, dtype=float)
        new = np.full((old.shape[0], size, *old.shape[2:]), np.nan)
        for s, name in enumerate(names):
            t_old = np.arange(n_old[s]) / rates[name]
            t_new = np.arange(n_new[s]) / target
            flat = old[s, : n_old[s]].reshape(n_old[s], -1)
            new[s, : n_new[s]] = np.stack([np.interp(t_new, t_old, col) for col in flat.T], axis=-1).reshape(
                n_new[s], *old.shape[2:])
        out[var] = (da.dims, new.astype(bool) if da.dtype.kind == "b" else new, da.attrs)
    main = next(v for v in ("landmarks", "trajectory") if v in out)
    other = tuple(range(2, out[main].ndim))
    valid = np.isfinite(out[main].values).all(axis=other) if other else np.isfinite(out[main].values)
    out[D.VALID] = ((D.SEQUENCE, D.FRAME), valid & (np.arange(size)[None, :] < n_new[:, None]))
    out[D.N_FRAMES] = ((D.SEQUENCE,), n_new)
    out = _set_rates(out, target, None)
    shown = ", ".join(f"{n} ({rates[n]:g} fps)" for n in changed)
    out.attrs["resampling"] = f"linear interpolation in time to {target:g} fps: {shown}"
    return warn(ResamplingWarning(f"sequences of different frame rates resampled to {target:g} fps by linear "
                                  f"interpolation: {shown}; to choose the rate, resample first with "
                                  "dynmodel.datasets.resample_to_rate(ds, fps=...)"), out)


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
    fps : float, or mapping / sequence of float
        Frames per second: one number, or one per sequence (where they differ the dataset holds
        a ``frame_rate`` variable instead of ``attrs["fps"]``).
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
    fps, rates = _rates(fps, [str(n) for n in sequences])
    coords.update(
        {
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
        attrs={"scheme": scheme, "dynmodel_version": __version__, **(attrs or {})},
    )
    ds["landmarks"].attrs["units"] = "pixels"
    return _set_rates(ds, fps, rates)


def trajectories_dataset(
    sequences: Mapping[str, np.ndarray],
    fps: float,
    space: str = "shape",
    speakers=None,
    utterances=None,
    sources=None,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Build a ``trajectories`` dataset from one ``(frame, mode)`` array per sequence.

    ``fps`` is one number or one per sequence, as for :func:`landmarks_dataset`.
    """
    arrays = _check_sequences(sequences, 2, "(frame, mode)")
    data, n = _pad_stack(arrays)
    valid = np.isfinite(data).all(axis=2)
    coords = _sequence_coords(list(sequences), speakers, utterances, sources)
    fps, rates = _rates(fps, [str(k) for k in sequences])
    coords[D.MODE] = (D.MODE, np.arange(1, data.shape[2] + 1))
    ds = xr.Dataset(
        {
            "trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), data),
            D.VALID: ((D.SEQUENCE, D.FRAME), valid),
            D.N_FRAMES: ((D.SEQUENCE,), n),
        },
        coords=coords,
        attrs={"space": space, "dynmodel_version": __version__, **(attrs or {})},
    )
    return _set_rates(ds, fps, rates)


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
