"""Read tracker output into a ``landmarks`` dataset; the 68-to-49 mapping; gap interpolation.

Readers
-------
- :func:`read_landmark_arrays`: NumPy ``.npz`` (one ``(frame, landmark, axis)`` array per
  sequence, key = sequence name) or ``.npy`` (one array), as dlib and MediaPipe output is stored
  in ``dynmodel.data`` and ``shared/data/landmarks``. The scheme follows from the number of points
  (68 dlib, 49 paper, 478 MediaPipe) unless given.
- :func:`read_openface_csv`: OpenFace 2.x ``FeatureExtraction`` CSV (columns ``frame``,
  ``timestamp``, ``success``, ``x_0..x_67``, ``y_0..y_67``; OpenFace writes a space after each
  comma, which is accepted). Frames with ``success == 0`` become NaN and invalid.

Missing detections are NaN, with ``valid`` False. :func:`interpolate_gaps` fills short gaps only
when asked, and says what it filled (variable ``interpolated`` and attribute
``gap_interpolation``).

Examples
--------
>>> from dynmodel import data
>>> from dynmodel.landmarks import formats
>>> ds = formats.read_landmark_arrays(data.grid_landmarks_path(), fps=25.0)
>>> ds.attrs["scheme"], dict(ds.sizes)
('dlib68', {'sequence': 11, 'frame': 75, 'landmark': 68, 'axis': 2})
>>> int((~ds["valid"]).sum())  # one missed detection, in bbaf2n
1
>>> filled = formats.interpolate_gaps(ds, max_gap=2)  # it is bbaf2n's first frame: not filled
>>> int((~filled["valid"]).sum()), filled.attrs["gap_interpolation"]
(1, 'linear over gaps of at most 2 frame(s): filled 0 frame(s) in 0 sequence(s)')
>>> formats.to_paper49(ds).sizes["landmark"]
49
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr

from .. import _dims as D
from ..datasets import landmarks_dataset
from .schemes import DLIB68_TO_PAPER49

__all__ = [
    "read_landmark_arrays",
    "read_openface_csv",
    "load_grid_landmarks",
    "to_paper49",
    "interpolate_gaps",
    "scheme_for_points",
]

_SCHEME_BY_POINTS = {68: "dlib68", 49: "paper49", 478: "mediapipe478"}


def scheme_for_points(n_points: int) -> str:
    """The landmark scheme with ``n_points`` points (68 -> dlib68, 49 -> paper49, 478 -> mediapipe478).

    Parameters
    ----------
    n_points : int
        Number of landmarks per frame.

    Returns
    -------
    str
        The scheme's name; ``"custom"`` for any other number.

    Examples
    --------
    >>> scheme_for_points(68), scheme_for_points(478)
    ('dlib68', 'mediapipe478')
    """
    if n_points not in _SCHEME_BY_POINTS:
        raise ValueError(
            f"Invalid number of landmarks: known schemes have {sorted(_SCHEME_BY_POINTS)} points, "
            f"got {n_points}; pass 'scheme', 'landmark_names' and 'regions' to landmarks_dataset."
        )
    return _SCHEME_BY_POINTS[n_points]


def read_landmark_arrays(
    path: str | os.PathLike,
    fps: float = 25.0,
    scheme: str | None = None,
    speakers=None,
    sources=None,
    names=None,
) -> xr.Dataset:
    """Read ``.npz`` (one array per sequence) or ``.npy`` landmark arrays into a landmarks dataset.

    Parameters
    ----------
    path : path-like
        ``.npz`` whose keys are sequence names, or ``.npy`` holding one ``(frame, landmark, axis)``
        array (the sequence is named after the file's stem).
    fps : float
        Frame rate of the videos the landmarks were tracked on.
    scheme : str, optional
        Landmark scheme; by default inferred from the number of points.
    speakers, sources : mapping or sequence, optional
        Passed to :func:`dynmodel.datasets.landmarks_dataset`.
    names : sequence of str, optional
        Read only these sequences of an ``.npz`` (in this order).

    Returns
    -------
    xarray.Dataset
        A landmarks dataset (``landmarks (sequence, frame, landmark, axis)``, ``valid``,
        ``n_frames``); NaN frames are invalid.

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; not an array file; arrays of different numbers of points (the message names
        the sequence); an unknown number of points without ``scheme``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tracks.npz"
    >>> np.savez(path, s1=np.random.default_rng(0).normal(size=(10, 68, 2)))
    >>> ds = read_landmark_arrays(path, fps=30.0)
    >>> ds.attrs["scheme"], dict(ds.landmarks.sizes)
    ('dlib68', {'sequence': 1, 'frame': 10, 'landmark': 68, 'axis': 2})
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such landmarks file: {str(path)!r}.")
    try:
        loaded = np.load(path, allow_pickle=False)
    except Exception as err:  # numpy raises several types for a bad file
        raise ValueError(f"{str(path)!r} is not a readable .npz/.npy landmarks file: {err}") from err
    if isinstance(loaded, np.ndarray):
        arrays = {path.stem: loaded}
    else:
        with loaded:
            keys = list(loaded.files) if names is None else [str(n) for n in names]
            missing = [k for k in keys if k not in loaded.files]
            if missing:
                raise ValueError(f"Invalid value for 'names': {missing} not in {str(path)!r} "
                                 f"(it has {loaded.files}).")
            arrays = {k: loaded[k] for k in keys}
    if not arrays:
        raise ValueError(f"{str(path)!r} holds no landmark arrays.")
    for name, a in arrays.items():
        if a.ndim != 3 or a.shape[2] not in (2, 3) or a.dtype.kind not in "fiu":
            raise ValueError(
                f"{str(path)!r}: sequence {name!r} should be a numeric (frame, landmark, axis) "
                f"array with 2 or 3 axes, got {a.dtype} {a.shape}."
            )
    sizes = {name: a.shape[1] for name, a in arrays.items()}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"{str(path)!r}: landmark sets of different sizes {sizes}; "
                         "every sequence must use the same scheme.")
    if scheme is None:
        scheme = scheme_for_points(next(iter(sizes.values())))
    return landmarks_dataset(arrays, fps=fps, scheme=scheme, speakers=speakers, sources=sources,
                             attrs={"landmarks_source": str(path)})


def load_grid_landmarks(names=None, scheme: str = "dlib68") -> xr.Dataset:
    """The dlib-68 landmarks of the bundled GRID clips, ``source`` pointing at each clip's video.

    ``scheme="paper49"`` gives the paper's 49 points. The one missed detection (a frame of
    ``bbaf2n``) stays NaN and invalid.

    Parameters
    ----------
    names : sequence of str, optional
        The clips to load (default all eleven), e.g. ``["lbbc2a", "bbaf2n"]``.
    scheme : {"dlib68", "paper49"}
        All 68 points or the paper's 49.

    Returns
    -------
    xarray.Dataset
        A landmarks dataset at 25 fps, one sequence per clip.

    Examples
    --------
    >>> ds = load_grid_landmarks(["lbbc2a", "bbaf2n"], scheme="paper49")
    >>> ds.sizes["landmark"], int(ds.valid.sum())  # one missed detection in bbaf2n
    (49, 149)
    """
    from .. import data

    path = data.grid_landmarks_path()
    with np.load(path) as z:
        keys = sorted(z.files) if names is None else [str(n) for n in names]
    sources = [str(data.grid_video_path(k)) for k in keys]
    ds = read_landmark_arrays(path, fps=25.0, sources=sources, names=keys)
    if scheme == "paper49":
        return to_paper49(ds)
    if scheme != "dlib68":
        raise ValueError(f"Invalid value for 'scheme': allowed are 'dlib68', 'paper49', got {scheme!r}.")
    return ds


def read_openface_csv(
    path: str | os.PathLike,
    name: str | None = None,
    fps: float | None = None,
    speaker: str | None = None,
    source: str | None = None,
) -> xr.Dataset:
    """Read an OpenFace 2.x CSV (``x_0..x_67``, ``y_0..y_67`` in pixels) into a dlib68 dataset.

    Parameters
    ----------
    path : path-like
        CSV written by OpenFace's ``FeatureExtraction`` (or ``FaceLandmarkVid``).
    name : str, optional
        Sequence name; default the file's stem.
    fps : float, optional
        Frame rate; by default from the median step of the ``timestamp`` column.
    speaker, source : str, optional
        Labels of the sequence.

    Notes
    -----
    Rows with ``success == 0`` (OpenFace found no face) become NaN; frames missing from the
    ``frame`` column (which counts from 1) are NaN too. With several faces (``face_id``), only
    the lowest id is kept.

    Returns
    -------
    xarray.Dataset
        A ``dlib68`` landmarks dataset of one sequence.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> columns = ["frame", "timestamp", "success"] + [f"x_{i}" for i in range(68)] + [f"y_{i}" for i in range(68)]
    >>> rows = [[1, 0.0, 1] + [100.0] * 136, [2, 0.04, 0] + [0.0] * 136]  # no face in frame 2
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "clip.csv"
    >>> _ = path.write_text(", ".join(columns) + "".join("\\n" + ", ".join(map(str, r)) for r in rows))
    >>> ds = read_openface_csv(path)
    >>> ds.attrs["fps"], ds.valid.values.tolist()
    (25.0, [[True, False]])
    """
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such OpenFace CSV: {str(path)!r}.")
    try:
        table = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:
        raise ValueError(f"{str(path)!r} is not a readable CSV file: {err}") from err
    table.columns = [str(c).strip() for c in table.columns]
    wanted = [f"x_{i}" for i in range(68)] + [f"y_{i}" for i in range(68)]
    missing = [c for c in wanted if c not in table.columns]
    if missing:
        raise ValueError(f"{str(path)!r} is not an OpenFace 2.x landmarks CSV: missing columns "
                         f"{missing[:4]}{' ...' if len(missing) > 4 else ''} (of x_0..x_67, y_0..y_67).")
    if table.empty:
        raise ValueError(f"{str(path)!r} has no rows.")
    if "face_id" in table.columns:
        table = table[table["face_id"] == table["face_id"].min()]
    frame_numbers = table["frame"].to_numpy(int) if "frame" in table.columns else np.arange(1, len(table) + 1)
    if fps is None:
        if "timestamp" not in table.columns or len(table) < 2:
            raise ValueError(f"{str(path)!r} has no 'timestamp' column to infer the frame rate from; pass 'fps'.")
        t = table["timestamp"].to_numpy(float)
        steps = np.diff(t) / np.maximum(np.diff(frame_numbers), 1)
        step = float(np.median(steps[steps > 0])) if (steps > 0).any() else 0.0
        if not step > 0:
            raise ValueError(f"{str(path)!r}: timestamps do not increase; pass 'fps'.")
        fps = round(1.0 / step, 3)
    xy = np.stack([table[wanted[:68]].to_numpy(float), table[wanted[68:]].to_numpy(float)], axis=-1)
    if "success" in table.columns:
        xy[table["success"].to_numpy(int) == 0] = np.nan
    first = int(frame_numbers.min())
    out = np.full((int(frame_numbers.max()) - first + 1, 68, 2), np.nan)
    out[frame_numbers - first] = xy
    name = name or path.stem
    return landmarks_dataset({name: out}, fps=fps, scheme="dlib68", speakers=[speaker or name],
                             sources=[source or str(path)], attrs={"landmarks_source": str(path)})


def to_paper49(ds: xr.Dataset) -> xr.Dataset:
    """Keep the paper's 49 points of a dlib68 dataset (no jaw, no inner mouth corners).

    Parameters
    ----------
    ds : xarray.Dataset
        A ``dlib68`` landmarks dataset (a ``paper49`` one is returned as it is).

    Returns
    -------
    xarray.Dataset
        The same frames with 49 landmarks, ``attrs["scheme"] = "paper49"``.

    Examples
    --------
    >>> to_paper49(load_grid_landmarks(["lbbc2a"])).attrs["scheme"]
    'paper49'
    """
    scheme = ds.attrs.get("scheme")
    if scheme == "paper49":
        return ds
    if scheme != "dlib68" or ds.sizes[D.LANDMARK] != 68:
        raise ValueError(f"Invalid value for 'ds': to_paper49 needs a dlib68 dataset of 68 points, "
                         f"got scheme {scheme!r} with {ds.sizes[D.LANDMARK]} points.")
    out = ds.isel({D.LANDMARK: DLIB68_TO_PAPER49})
    out.attrs = {**ds.attrs, "scheme": "paper49"}
    return out


def _fill_gaps(x: np.ndarray, valid: np.ndarray, n: int, max_gap: int) -> np.ndarray:
    """Indices filled in one sequence; ``x`` (frame, ...) is changed in place."""
    filled = []
    k = 0
    while k < n:
        if valid[k]:
            k += 1
            continue
        start = k
        while k < n and not valid[k]:
            k += 1
        if start == 0 or k == n or k - start > max_gap:
            continue  # a gap at either end, or too long: left missing
        before, after = x[start - 1], x[k]
        for j in range(start, k):
            w = (j - start + 1) / (k - start + 1)
            x[j] = (1 - w) * before + w * after
            filled.append(j)
    return np.array(filled, dtype=int)


def interpolate_gaps(ds: xr.Dataset, max_gap: int = 2) -> xr.Dataset:
    """Fill gaps of at most ``max_gap`` missing frames by linear interpolation; report what was filled.

    Only gaps with a valid frame on both sides are filled; gaps at the start or end of a sequence
    and longer gaps stay NaN and invalid. The result has a boolean ``interpolated``
    ``(sequence, frame)`` variable and a ``gap_interpolation`` attribute saying how many frames of
    which sequences were filled.

    Parameters
    ----------
    ds : xarray.Dataset
        A landmarks dataset.
    max_gap : int
        Longest run of missing frames to fill (at least 1).

    Returns
    -------
    xarray.Dataset
        The landmarks with short gaps filled, an ``interpolated`` variable and a
        ``gap_interpolation`` attribute.

    Examples
    --------
    >>> import numpy as np
    >>> ds = load_grid_landmarks(["lbbc2a"])
    >>> ds["landmarks"][0, 30:33] = np.nan  # a gap of three frames
    >>> ds["valid"][0, 30:33] = False
    >>> int(interpolate_gaps(ds, max_gap=2).interpolated.sum()), int(interpolate_gaps(ds, max_gap=3).interpolated.sum())
    (0, 3)
    """
    if not isinstance(max_gap, int | np.integer) or max_gap < 1:
        raise ValueError(f"Invalid value for 'max_gap': a whole number of frames >= 1, got {max_gap!r}.")
    values = ds["landmarks"].values.copy()
    valid = ds[D.VALID].values.copy()
    interpolated = np.zeros_like(valid)
    touched = []
    for s, name in enumerate(ds[D.SEQUENCE].values):
        filled = _fill_gaps(values[s], valid[s], int(ds[D.N_FRAMES].values[s]), max_gap)
        if filled.size:
            valid[s, filled] = True
            interpolated[s, filled] = True
            touched.append(str(name))
    out = ds.copy()
    out["landmarks"] = ds["landmarks"].copy(data=values)
    out[D.VALID] = ds[D.VALID].copy(data=valid)
    out["interpolated"] = ((D.SEQUENCE, D.FRAME), interpolated)
    out["interpolated"].attrs["description"] = "True where the landmarks were filled by interpolation"
    out.attrs["gap_interpolation"] = (
        f"linear over gaps of at most {max_gap} frame(s): filled {int(interpolated.sum())} frame(s) "
        f"in {len(touched)} sequence(s)" + (f" ({', '.join(touched)})" if touched else "")
    )
    return out
