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
from .._validation import check_option
from ..datasets import landmarks_dataset
from .schemes import DLIB68_TO_PAPER49

__all__ = [
    "read_landmark_arrays",
    "read_openface_csv",
    "load_grid_landmarks",
    "to_paper49",
    "interpolate_gaps",
    "scheme_for_points",
    "sequence_names",
    "resolve_frame_rates",
    "check_coordinates",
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


_VIDEO_SUFFIXES = (".mp4", ".mpg", ".mpeg", ".avi", ".mov", ".mkv", ".webm", ".m4v")
#: two frame rates closer than this (relative) are the same rate (29.97 written as 30000/1001)
RATE_TOLERANCE = 1e-3
#: (left, right) outer eye corners of each scheme, for the check that x and y are not swapped
_EYE_CORNERS = {"dlib68": (36, 45), "paper49": (19, 28), "mediapipe478": (33, 263)}


def _per_sequence(value, names: list[str], what: str) -> dict:
    if value is None:
        return {}
    if isinstance(value, str | os.PathLike):
        value = [value]
    if isinstance(value, dict):
        return {n: value[n] for n in names if n in value}
    value = list(value)
    if len(value) != len(names):
        raise ValueError(f"Invalid value for {what!r}: {len(value)} entries for {len(names)} sequences "
                         f"({', '.join(names[:6])}{' ...' if len(names) > 6 else ''}); give one per sequence.")
    return dict(zip(names, value))


def _videos_of(sources: dict) -> dict:
    """The sources that are video files, probed: ``{name: MediaInfo}``."""
    from ..io import media

    infos = {}
    for name, src in sources.items():
        if not src or Path(str(src)).suffix.lower() not in _VIDEO_SUFFIXES:
            continue
        if not Path(str(src)).exists():
            raise FileNotFoundError(f"No such video for sequence {name!r}: {str(src)!r}; give the video the "
                                    "landmarks were tracked on (its frame rate and length are read from it).")
        infos[name] = media.probe(src)
    return infos


def resolve_frame_rates(names: list[str], fps, known: dict, where: str) -> dict:
    """The frame rate of each sequence: from its video or file timestamps (``known``), else ``fps``.

    A given ``fps`` that disagrees with a known rate is an error naming both; a sequence with no
    known rate and no ``fps`` is an error too (dynmodel never assumes a rate).

    Parameters
    ----------
    names : list of str
        The sequences.
    fps : float, mapping or None
        The rate the user gave (one number or one per sequence), or None.
    known : dict
        ``{name: (rate, what)}``: the rate read from the source and where it was read
        (e.g. ``"video 'x.mp4'"``).
    where : str
        The input, for messages.

    Returns
    -------
    dict
        ``{name: fps}``.

    Examples
    --------
    >>> resolve_frame_rates(["a"], None, {"a": (29.97, "video 'a.mp4'")}, "t.npz")
    {'a': 29.97}
    >>> resolve_frame_rates(["a"], 25, {"a": (29.97, "video 'a.mp4'")}, "t.npz")
    Traceback (most recent call last):
    ValueError: 't.npz': 'fps' is 25 but the video 'a.mp4' of sequence 'a' runs at 29.97 fps; leave 'fps' out (dynmodel reads the rate from the source) or give the right video.
    """
    from .._validation import check_range

    given = {}
    if fps is not None:
        one = not isinstance(fps, dict) and np.ndim(fps) == 0  # one rate for every sequence
        given = {n: fps for n in names} if one else _per_sequence(fps, names, "fps")
        given = {n: check_range("fps", float(r) if isinstance(r, np.number) else r, low=0, low_inclusive=False)
                 for n, r in given.items()}
    out, unknown = {}, []
    for name in names:
        rate, what = known.get(name, (None, None))
        if rate is not None and name in given and abs(given[name] - rate) > RATE_TOLERANCE * rate:
            raise ValueError(f"{where!r}: 'fps' is {given[name]:g} but the {what} of sequence {name!r} runs at "
                             f"{rate:g} fps; leave 'fps' out (dynmodel reads the rate from the source) or give "
                             "the right video.")
        if rate is None:
            rate = given.get(name)
        if rate is None:
            unknown.append(name)
        out[name] = rate
    if unknown:
        raise ValueError(f"{where!r}: the frame rate of sequence(s) {unknown[:6]} is unknown; give the videos the "
                         "landmarks were tracked on (sources=..., or --videos FOLDER), from which dynmodel reads "
                         "it, or give 'fps' (--fps) explicitly.")
    return out


def check_coordinates(name: str, xy: np.ndarray, scheme: str, where: str, size: tuple | None = None) -> None:
    """Refuse landmarks that are not in pixels of the video: normalised to [0, 1], or x/y swapped.

    Parameters
    ----------
    name : str
        The sequence (for the message).
    xy : ndarray (frame, landmark, axis)
        The landmarks.
    scheme : str
        The landmark scheme (the eye corners tell whether x and y are swapped).
    where : str
        The input file, for the message.
    size : (width, height), optional
        The video's size, when known.

    Returns
    -------
    None

    Raises
    ------
    ValueError
        Saying which and what to do.

    Examples
    --------
    >>> check_coordinates("a", np.full((2, 68, 2), 0.5), "dlib68", "t.npz")
    Traceback (most recent call last):
    ValueError: 't.npz': the landmarks of sequence 'a' all lie within [0, 1]: they look normalised to the image size; multiply x by the video's width and y by its height (dynmodel works in pixels), then read them again.
    """
    pts = np.asarray(xy, dtype=float)[..., :2]
    finite = np.isfinite(pts).all(axis=-1)
    if not finite.any():
        return
    x, y = pts[..., 0][finite], pts[..., 1][finite]
    if x.min() >= -0.05 and y.min() >= -0.05 and x.max() <= 1.05 and y.max() <= 1.05:
        raise ValueError(f"{where!r}: the landmarks of sequence {name!r} all lie within [0, 1]: they look "
                         "normalised to the image size; multiply x by the video's width and y by its height "
                         "(dynmodel works in pixels), then read them again.")
    corners = _EYE_CORNERS.get(scheme)
    if corners is not None and pts.shape[1] > max(corners):
        d = pts[:, corners[1]] - pts[:, corners[0]]
        d = d[np.isfinite(d).all(axis=-1)]
        if len(d) and np.median(np.abs(d[:, 1])) > 2 * np.median(np.abs(d[:, 0])):
            raise ValueError(f"{where!r}: in sequence {name!r} the eyes lie one above the other: x and y look "
                             "swapped (columns in the order y, x); swap them (xy[..., ::-1]) and read again.")
    if size is not None:
        w, h = size
        outside = (x.max() > 1.1 * w) or (y.max() > 1.1 * h) or x.min() < -0.1 * w or y.min() < -0.1 * h
        if outside:
            raise ValueError(f"{where!r}: the landmarks of sequence {name!r} reach x {x.min():.0f}..{x.max():.0f}, "
                             f"y {y.min():.0f}..{y.max():.0f}, outside its {w}x{h} video; check that they were "
                             "tracked on this video and are in its pixels.")


_NTSC = tuple(k * 1000 / 1001 for k in (24, 30, 60, 120))


def _rate_from_timestamps(t: np.ndarray, frames: np.ndarray) -> tuple[float, str | None]:
    """The constant frame rate that explains the timestamps to their written precision.

    Trackers write timestamps rounded (OpenFace: to the millisecond). Each candidate rate (the
    integer nearest the span's rate, and the NTSC rates 24000/1001, 30000/1001, 60000/1001, ...)
    predicts every timestamp; one that does so to within the rounding is the rate. When two do
    (a short file cannot tell 30 from 29.97), the integer is taken and a note says so (for a
    warning); when none does, the span's own rate is returned.

    Examples
    --------
    >>> t = np.round(np.arange(90) / (30000 / 1001), 3)  # 29.97 fps, millisecond timestamps
    >>> rate, note = _rate_from_timestamps(t, np.arange(1, 91))
    >>> round(rate, 5), note
    (29.97003, None)
    >>> _rate_from_timestamps(np.arange(6) * 0.04, np.arange(1, 7))
    (25.0, None)
    >>> _rate_from_timestamps(np.array([0.1, 0.133, 0.167]), np.array([4, 5, 6]))[0]
    30.0
    """
    t = np.asarray(t, dtype=float) - t[0]
    k = np.asarray(frames, dtype=float) - frames[0]
    decimals = next((d for d in range(1, 7) if np.allclose(t * 10 ** d, np.round(t * 10 ** d), atol=1e-6)), 9)
    half = 0.6 * 10.0 ** -decimals
    span_rate = float(k[-1] / t[-1])
    candidates = sorted({float(round(span_rate))} | set(_NTSC), key=lambda c: abs(c - span_rate))
    fits = [c for c in candidates if c > 0 and np.abs(t - k / c).max() <= half]
    if not fits:
        return span_rate, None
    if len(fits) > 1:
        best = min(fits, key=lambda c: abs(c - round(c)))  # the integer rate
        return best, (f"timestamps over {t[-1]:.3f} s written to {decimals} decimal(s) cannot tell "
                      f"{' from '.join(f'{c:g}' for c in sorted(fits))} fps apart; {best:g} fps taken; give 'fps' or the "
                      "video to be sure")
    return fits[0], None


def _snap(rate: float) -> float:
    """``rate`` or the integer or NTSC rate within 1 % of it (the nominal rate of uneven timestamps)."""
    best = min([float(round(rate)), *_NTSC], key=lambda c: abs(c - rate))
    return best if abs(best - rate) <= 0.01 * rate else rate


def _match_videos(arrays: dict, infos: dict, scheme: str, where: str, variable_rate: str):
    """Check each sequence against its video (length, size, constant rate); resample where asked."""
    from ..exceptions import ResamplingWarning
    from ..io import media

    notes = []
    for name, info in infos.items():
        a = arrays[name]
        if info.variable_frame_rate:
            steps = np.diff(info.frame_times) * 1000
            what = (f"the video {str(info.path)!r} of sequence {name!r} has a variable frame rate (frame steps "
                    f"{steps.min():.1f} to {steps.max():.1f} ms at a nominal {info.fps:g} fps)")
            if variable_rate == "refuse":
                raise ValueError(f"{where!r}: {what}; re-encode it at a constant rate (ffmpeg -i IN -fps_mode cfr "
                                 f"-r {info.fps:g} OUT.mp4) and track that, or pass variable_rate='resample'.")
            if len(a) != len(info.frame_times):
                raise ValueError(f"{where!r}: sequence {name!r} has {len(a)} frames of landmarks but its video "
                                 f"{str(info.path)!r} has {len(info.frame_times)}; track the whole video.")
            index = media.constant_rate_indices(info.frame_times, info.fps)
            arrays[name] = a[index]
            notes.append(ResamplingWarning(f"{what}: resampled to {info.fps:g} fps by taking the nearest frame "
                                           f"({len(a)} -> {len(index)} frames); the video is resampled the same way"))
            continue
        if len(a) != info.n_frames:
            raise ValueError(f"{where!r}: sequence {name!r} has {len(a)} frames of landmarks but its video "
                             f"{str(info.path)!r} has {info.n_frames} ({info.duration:.2f} s); landmarks must cover "
                             "every frame (NaN where the tracker found no face): track the whole video, or cut "
                             "the video to the tracked frames.")
        check_coordinates(name, a, scheme, where, size=(info.width, info.height))
    return arrays, notes


def sequence_names(path: str | os.PathLike) -> list[str]:
    """The names of the sequences a tracker-output file holds (to find their videos before reading).

    Parameters
    ----------
    path : path-like
        ``.npz`` (its keys), ``.npy`` (its stem) or CSV (its stem, or the stems of its ``input``
        column's videos).

    Returns
    -------
    list of str

    Examples
    --------
    >>> from dynmodel import data
    >>> sequence_names(data.grid_landmarks_path())[:2]
    ['bbaf2n', 'brbk7n']
    """
    import zipfile

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such landmarks file: {str(path)!r}.")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return list(z.files)
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as err:
            raise ValueError(f"{str(path)!r}: file is corrupt or not an .npz archive ({err}); export the "
                             "tracker output again.") from err
    if suffix == ".csv":
        import pandas as pd

        try:
            head = pd.read_csv(path, skipinitialspace=True, nrows=0)
            cols = [str(c).strip() for c in head.columns]
            col = next((c for c in ("input", "filename", "video", "file") if c in cols), None)
            if col is not None:
                values = pd.read_csv(path, skipinitialspace=True, usecols=lambda c: str(c).strip() == col)
                stems = list(dict.fromkeys(Path(str(v)).stem for v in values.iloc[:, 0]))
                if len(stems) > 1:
                    return stems
        except Exception as err:
            raise ValueError(f"{str(path)!r} is not a readable CSV file ({err}); export it again.") from err
    return [path.stem]


def read_landmark_arrays(
    path: str | os.PathLike,
    fps: float | None = None,
    scheme: str | None = None,
    speakers=None,
    sources=None,
    names=None,
    variable_rate: str = "refuse",
) -> xr.Dataset:
    """Read ``.npz`` (one array per sequence) or ``.npy`` landmark arrays into a landmarks dataset.

    Parameters
    ----------
    path : path-like
        ``.npz`` whose keys are sequence names, or ``.npy`` holding one ``(frame, landmark, axis)``
        array (the sequence is named after the file's stem).
    fps : float or mapping, optional
        Frame rate of the videos the landmarks were tracked on. Read from each sequence's video
        when ``sources`` are videos (a given ``fps`` that disagrees is an error); needed when
        they are not. Sequences of different rates give a per-sequence ``frame_rate`` variable.
    scheme : str, optional
        Landmark scheme; by default inferred from the number of points.
    speakers, sources : mapping or sequence, optional
        Passed to :func:`dynmodel.datasets.landmarks_dataset`. Sources that are video files
        are probed: their frame rate, frame count and size are checked against the landmarks.
    names : sequence of str, optional
        Read only these sequences of an ``.npz`` (in this order).
    variable_rate : {"refuse", "resample"}
        A variable-frame-rate video is refused, or resampled to its nominal rate (nearest frame,
        warned and recorded; :func:`dynmodel.io.media.read_video` resamples its frames the same way).

    Returns
    -------
    xarray.Dataset
        A landmarks dataset.

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; not an array file or a corrupt one; arrays of different numbers of points
        (the message names the sequence); an unknown number of points without ``scheme``; an
        unknown or disagreeing frame rate; landmarks shorter or longer than their video;
        coordinates normalised to [0, 1] or with x and y swapped.

    Examples
    --------
    >>> from dynmodel import data
    >>> ds = read_landmark_arrays(data.grid_landmarks_path(), names=["lbbc2a"],
    ...                           sources=[str(data.grid_video_path("lbbc2a"))])
    >>> ds.attrs["fps"]  # from the video
    25.0
    """
    import zipfile

    from .._validation import check_option
    from ..exceptions import warn

    check_option("variable_rate", variable_rate, ("refuse", "resample"))
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such landmarks file: {str(path)!r}.")
    try:
        loaded = np.load(path, allow_pickle=False)
    except Exception as err:  # numpy raises several types for a bad file
        raise ValueError(f"{str(path)!r} is not a readable .npz/.npy landmarks file ({err}); it may be "
                         "corrupt: export the tracker output again.") from err
    if isinstance(loaded, np.ndarray):
        arrays = {path.stem: loaded}
    else:
        with loaded:
            keys = list(loaded.files) if names is None else [str(n) for n in names]
            missing = [k for k in keys if k not in loaded.files]
            if missing:
                raise ValueError(f"Invalid value for 'names': {missing} not in {str(path)!r} "
                                 f"(it has {loaded.files}).")
            try:
                arrays = {k: loaded[k] for k in keys}
            except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as err:
                raise ValueError(f"{str(path)!r}: file is corrupt ({type(err).__name__}: {err}); export the "
                                 "tracker output again.") from err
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
    seq_names = list(arrays)
    infos = _videos_of(_per_sequence(sources, seq_names, "sources"))
    arrays, notes = _match_videos(arrays, infos, scheme, str(path), variable_rate)
    for name, a in arrays.items():
        if name not in infos:
            check_coordinates(name, a, scheme, str(path))
    known = {n: (i.fps, f"video {str(i.path)!r}") for n, i in infos.items()}
    rates = resolve_frame_rates(seq_names, fps, known, str(path))
    ds = landmarks_dataset(arrays, fps=rates, scheme=scheme, speakers=speakers, sources=sources,
                           attrs={"landmarks_source": str(path)})
    for note in notes:
        ds = warn(note, ds)
    return ds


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
    ds = read_landmark_arrays(path, sources=sources, names=keys)  # 25 fps, from the videos
    if scheme == "paper49":
        return to_paper49(ds)
    check_option("scheme", scheme, ("dlib68", "paper49"))
    return ds


def read_openface_csv(
    path: str | os.PathLike,
    name: str | None = None,
    fps: float | None = None,
    speaker: str | None = None,
    source: str | None = None,
    min_confidence: float = 0.5,
    variable_rate: str = "refuse",
) -> xr.Dataset:
    """Read an OpenFace 2.x (or py-feat) CSV (``x_0..x_67``, ``y_0..y_67`` in pixels) into a dlib68 dataset.

    Parameters
    ----------
    path : path-like
        CSV written by OpenFace's ``FeatureExtraction`` (or ``FaceLandmarkVid``).
    name : str, optional
        Sequence name; default the file's stem (or each video's stem, for a CSV of several).
    fps : float, optional
        Frame rate. Read from the ``timestamp`` column (or the ``source`` video); a given
        ``fps`` that disagrees with them is an error naming both.
    speaker, source : str, optional
        Labels of the sequence; a ``source`` video is checked against the landmarks (rate,
        length, size).
    min_confidence : float
        Frames whose ``confidence`` column is below this are missing (NaN, invalid), with a
        :class:`~dynmodel.exceptions.QualityWarning` that counts them.
    variable_rate : {"refuse", "resample"}
        Unevenly spaced timestamps are refused, or resampled to the median step's rate (nearest
        frame; warned and recorded).

    Returns
    -------
    xarray.Dataset
        A landmarks dataset: frame ``k`` is the video's frame ``k`` (OpenFace counts from 1, so a
        CSV whose tracking starts at frame 4 has three missing frames first, warned).

    Notes
    -----
    Rows with ``success == 0`` (OpenFace found no face) become NaN; frames missing from the
    ``frame`` column are NaN too (:class:`~dynmodel.exceptions.FilledFramesWarning`). With
    several faces (``face_id``), only the lowest id is kept. A CSV holding several videos (an
    ``input``/``filename`` column, as py-feat writes) gives one sequence per video; frame numbers
    that restart without such a column are refused.

    Examples
    --------
    >>> import tempfile, pathlib, warnings
    >>> import pandas as pd
    >>> from dynmodel import data
    >>> xy = np.load(data.grid_landmarks_path())["lbbc2a"][:3]
    >>> table = pd.DataFrame({"frame": [4, 5, 6], "timestamp": [0.1, 0.133, 0.167], "success": 1,
    ...                       **{f"x_{i}": xy[:, i, 0] for i in range(68)},
    ...                       **{f"y_{i}": xy[:, i, 1] for i in range(68)}})
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "lbbc2a.csv"
    >>> table.to_csv(path, index=False)
    >>> with warnings.catch_warnings(record=True):
    ...     warnings.simplefilter("always")
    ...     ds = read_openface_csv(path)
    >>> ds.attrs["fps"], ds["valid"].values[0].tolist()  # 30 fps from the timestamps; frames 1-3 missing
    (30.0, [False, False, False, True, True, True])
    """
    import pandas as pd

    from .._validation import check_option, check_range
    from ..exceptions import FilledFramesWarning, FrameRateWarning, QualityWarning, ResamplingWarning, warn
    from ..io import media

    check_option("variable_rate", variable_rate, ("refuse", "resample"))
    check_range("min_confidence", min_confidence, low=0, high=1)
    path = Path(path)
    where = str(path)
    if not path.exists():
        raise FileNotFoundError(f"No such OpenFace CSV: {where!r}.")
    try:
        table = pd.read_csv(path, skipinitialspace=True)
    except Exception as err:
        raise ValueError(f"{where!r} is not a readable CSV file ({err}); export it from the tracker again.") from err
    table.columns = [str(c).strip() for c in table.columns]
    wanted = [f"x_{i}" for i in range(68)] + [f"y_{i}" for i in range(68)]
    missing = [c for c in wanted if c not in table.columns]
    if missing:
        raise ValueError(f"{where!r} is not an OpenFace 2.x landmarks CSV: missing columns "
                         f"{missing[:4]}{' ...' if len(missing) > 4 else ''} (of x_0..x_67, y_0..y_67).")
    if table.empty:
        raise ValueError(f"{where!r} has no rows; track the video again.")
    bad = [c for c in wanted + ["frame", "timestamp", "success", "confidence"]
           if c in table.columns and not pd.api.types.is_numeric_dtype(table[c])]
    if bad:
        raise ValueError(f"{where!r}: column(s) {bad[:4]} hold text where numbers are expected; check the file "
                         "(a header repeated in the middle, or a broken line).")
    video_col = next((c for c in ("input", "filename", "video", "file") if c in table.columns), None)
    groups = ([(Path(str(v)).stem, t) for v, t in table.groupby(video_col, sort=False)]
              if video_col is not None and table[video_col].nunique() > 1 else [(name or path.stem, table)])
    seqs, rates, known, notes, confidences = {}, {}, {}, [], {}
    for seq, part in groups:
        if "face_id" in part.columns:
            part = part[part["face_id"] == part["face_id"].min()]
        frames = part["frame"].to_numpy(int) if "frame" in part.columns else np.arange(1, len(part) + 1)
        if (np.diff(frames) <= 0).any():
            row = int(np.flatnonzero(np.diff(frames) <= 0)[0]) + 3  # header line and 1-based lines
            raise ValueError(f"{where!r}: frame numbers do not increase (at line {row}): the CSV seems to hold "
                             "several videos; write one CSV per video, or add an 'input' column naming each "
                             "row's video.")
        if frames.min() < 1:
            raise ValueError(f"{where!r}: frame numbers start at {frames.min()}, but OpenFace counts frames from 1; "
                             "check the file.")
        xy = np.stack([part[wanted[:68]].to_numpy(float), part[wanted[68:]].to_numpy(float)], axis=-1)
        if "success" in part.columns:
            xy[part["success"].to_numpy(int) == 0] = np.nan
        conf = None
        if "confidence" in part.columns:
            conf_rows = part["confidence"].to_numpy(float)
            low = conf_rows < min_confidence
            low_new = low & np.isfinite(xy).all(axis=(1, 2))
            if low_new.any():
                notes.append(QualityWarning(f"{where!r}, sequence {seq!r}: {int(low_new.sum())} frame(s) with "
                                            f"confidence below {min_confidence:g} taken as missing; lower "
                                            "min_confidence to keep them"))
            xy[low] = np.nan
            conf = np.full(int(frames.max()), np.nan)
            conf[frames - 1] = conf_rows
        out = np.full((int(frames.max()), 68, 2), np.nan)
        out[frames - 1] = xy  # frame k of the video (1-based in OpenFace) is frame k - 1 here
        absent = int(frames.max()) - len(frames)
        if absent:
            first = int(frames.min())
            notes.append(FilledFramesWarning(
                f"{where!r}, sequence {seq!r}: {absent} frame(s) absent from the CSV"
                + (f" (tracking starts at frame {first})" if first > 1 else "")
                + " kept as missing frames so that frames stay on the video's time; interpolate_gaps fills short gaps"))
        if "timestamp" in part.columns and len(part) >= 2:
            t = part["timestamp"].to_numpy(float)
            steps = np.diff(t) / np.diff(frames)
            if not (steps > 0).all():
                raise ValueError(f"{where!r}: timestamps of sequence {seq!r} do not increase; check the file, or "
                                 "drop the timestamp column and give 'fps'.")
            step = float(np.median(steps))
            uneven = bool((np.abs(steps / step - 1.0) > media.VFR_TOLERANCE).any())
            rate, ambiguous = (_snap(1.0 / step), None) if uneven else _rate_from_timestamps(t, frames)
            if ambiguous and fps is None and source is None:
                notes.append(FrameRateWarning(f"{where!r}, sequence {seq!r}: {ambiguous}"))
            if uneven:
                what = (f"sequence {seq!r} has unevenly spaced timestamps (steps {1000 * steps.min():.1f} to "
                        f"{1000 * steps.max():.1f} ms): a variable frame rate")
                if variable_rate == "refuse":
                    raise ValueError(f"{where!r}: {what}; re-encode the video at a constant rate and track it "
                                     "again, or pass variable_rate='resample'.")
                t_all = np.full(len(out), np.nan)
                t_all[frames - 1] = t - t[0]
                keep = np.isfinite(t_all)
                index = media.constant_rate_indices(t_all[keep], rate)
                out = out[keep][index]
                conf = conf[keep][index] if conf is not None else None
                notes.append(ResamplingWarning(f"{where!r}: {what}; resampled to {rate:g} fps by taking the "
                                               f"nearest frame"))
            known[seq] = (rate, "timestamps")
        seqs[seq] = out
        confidences[seq] = conf
    names = list(seqs)
    sources_ = {n: source for n in names} if source is not None else {}
    infos = _videos_of(sources_)
    for n, info in infos.items():
        if n in known and abs(known[n][0] - info.fps) > RATE_TOLERANCE * info.fps:
            raise ValueError(f"{where!r}: the timestamps of sequence {n!r} run at {known[n][0]:g} fps but its video "
                             f"{str(info.path)!r} at {info.fps:g} fps; check that the CSV belongs to this video.")
        known[n] = (info.fps, f"video {str(info.path)!r}")
    seqs, more = _match_videos(seqs, infos, "dlib68", where, variable_rate)
    for n, a in seqs.items():
        if n not in infos:
            check_coordinates(n, a, "dlib68", where)
    rates = resolve_frame_rates(names, fps, known, where)
    ds = landmarks_dataset(seqs, fps=rates, scheme="dlib68", speakers=[speaker or n for n in names],
                           sources=[source or where for _ in names], attrs={"landmarks_source": where})
    if any(c is not None for c in confidences.values()):
        conf = np.full(ds["valid"].shape, np.nan)
        for k, n in enumerate(names):
            c = confidences[n]
            if c is not None:
                conf[k, : min(len(c), conf.shape[1])] = c[: conf.shape[1]]
        ds["confidence"] = (("sequence", "frame"), conf)
        ds["confidence"].attrs["description"] = "the tracker's confidence of each frame (NaN where absent)"
    for note in notes + more:
        ds = warn(note, ds)
    return ds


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
