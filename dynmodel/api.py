"""The lower-case functions an analysis script calls, one per step of the pipeline.

An analysis reads top to bottom like an R script::

    import dynmodel as dm

    landmarks = dm.read_landmarks("tracker_output.npz", sources=videos)  # rate from the videos
    models = dm.fit_face_models(landmarks)                           # shape, motion space, per-speaker AAMs
    trajectories = dm.project(models, landmarks, space="motion")
    aligned = dm.align(trajectories, method="gwddtw", weights="auto")
    dynamics = dm.fit_dynamics(aligned)
    print(dynamics.typicality.summary())
    stimulus = dm.exaggerate(dynamics.model, aligned, "s1", alpha=1.5, trajectories=trajectories)
    dm.render(stimulus, "stimuli/", models=models)

Every function takes and returns the labelled datasets of ``DESIGN.md``; :func:`save` and
:func:`load` write and read them (netCDF or Zarr, atomic, schema-checked).
"""

from __future__ import annotations

import os
from pathlib import Path

import xarray as xr

from .io.store import open_dataset, save_dataset

__all__ = [
    "load", "save", "save_model", "load_model",
    "read_landmarks", "track_landmarks", "landmark_groupwise", "interpolate_gaps",
    "fit_face_models", "load_face_models", "project",
    "align", "transfer_timing",
    "fit_dynamics", "load_dynamics", "save_dynamics", "typicality", "exaggerate", "mean_dynamics",
    "render", "synthesiser", "stimulus_manipulator", "make_stimuli",
]


# -- the door: every dataset a function takes is checked against its schema ---------------------

def _checked(ds, kind: str, function: str, argument: str):
    """``ds`` if it is a valid ``kind`` dataset, else a SchemaError listing every problem at once."""
    from .schema import SchemaError, check

    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"dynmodel.{function}: {argument!r} must be a {kind} dataset (xarray.Dataset), got "
                        f"{type(ds).__name__}; read one with dynmodel.load or build it with dynmodel.datasets.")
    problems = check(ds, kind)
    if problems:
        raise SchemaError(kind, problems + [f"fix these in {argument!r}, or make it with the dynmodel step "
                                            f"that writes '{kind}' datasets (DESIGN.md)"],
                          where=f"dynmodel.{function}({argument}=...)")
    return ds


# -- storage -------------------------------------------------------------------------------------

def save_model(model, path: str | os.PathLike) -> Path:
    """Write any fitted dynmodel model (face models, motion space, dynamics model) to netCDF.

    Parameters
    ----------
    model : estimator
        A fitted ``ShapeModel``, ``TextureModel``, ``AppearanceModel``, ``MotionSpace`` or
        ``DynamicsModel``.
    path : path-like
        Destination ending in ``.nc``; written atomically and checked against the model kind's schema.

    Returns
    -------
    pathlib.Path
        The path written.

    Examples
    --------
    >>> import tempfile, pathlib, dynmodel as dm
    >>> from dynmodel.dynamics import DynamicsModel, simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, seed=3)
    >>> path = dm.save_model(DynamicsModel(n_modes=2).fit(aligned), pathlib.Path(tempfile.mkdtemp()) / "m.nc")
    >>> dm.load_model(path).n_modes_
    2
    """
    from .io.models import save_model as save

    return save(model, path)


def load_model(path: str | os.PathLike):
    """Read a model written by :func:`save_model` (its class is read from the file).

    Parameters
    ----------
    path : path-like
        A ``.nc`` file written by :func:`save_model`.

    Returns
    -------
    estimator
        The fitted model.

    Examples
    --------
    See :func:`save_model`.
    """
    from .io.models import load_model as load

    return load(path)


def save(ds: xr.Dataset, path: str | os.PathLike, kind: str | None = None) -> Path:
    """Write a dataset atomically (kind defaults to the one recorded in its attrs).

    Parameters
    ----------
    ds : xarray.Dataset
        A dynmodel dataset (landmarks, trajectories, aligned, manipulated, ...).
    path : path-like
        ``.nc`` (netCDF) or ``.zarr`` (Zarr store) file to write; written to a temporary name and
        moved into place, so a failed write leaves no half-written file.
    kind : str, optional
        Schema to check the dataset against before writing; default ``ds.attrs["dynmodel_kind"]``.

    Returns
    -------
    pathlib.Path
        The file written.

    See Also
    --------
    load : Read it back.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=5, n_frames=20)
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> path = save(aligned, folder / "aligned.nc", kind="aligned")
    >>> path.name
    'aligned.nc'
    >>> back = load(path)
    >>> back.attrs["dynmodel_kind"], bool((back.time_map == aligned.time_map).all())
    ('aligned', True)
    """
    return save_dataset(ds, path, kind=kind or ds.attrs.get("dynmodel_kind"))


def load(path: str | os.PathLike, kind: str | None = None, lazy: bool | None = None) -> xr.Dataset:
    """Read a dataset and check it against its schema.

    netCDF files are loaded into memory; Zarr stores stay lazy (dask arrays, read chunk by chunk)
    unless ``lazy=False``.

    Parameters
    ----------
    path : path-like
        A ``.nc`` file or ``.zarr`` store written by :func:`save`.
    kind : str, optional
        Schema to check against (``"landmarks"``, ``"trajectories"``, ``"aligned"``, ...); default the
        kind recorded in the file.
    lazy : bool, optional
        Keep the data on disk (dask arrays); default ``True`` for Zarr, ``False`` for netCDF.

    Returns
    -------
    xarray.Dataset
        The dataset, with ``attrs["dynmodel_kind"]`` set.

    Raises
    ------
    FileNotFoundError
        When there is no such file.

    See Also
    --------
    save : Write a dataset.

    Examples
    --------
    >>> load("no_such.nc")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such dataset: 'no_such.nc'.

    A round trip is shown in :func:`save`.
    """
    if lazy is None:
        lazy = Path(path).suffix == ".zarr"
    return open_dataset(path, kind=kind, load=not lazy)


# -- 1. landmarks --------------------------------------------------------------------------------

def read_landmarks(path: str | os.PathLike, fps: float | None = None, scheme: str | None = None,
                   speakers=None, sources=None, variable_rate: str = "refuse") -> xr.Dataset:
    """Read tracker output: ``.npz``/``.npy`` arrays, an OpenFace 2.x CSV, or a saved dataset.

    The frame rate comes from the source: each sequence's video (``sources``) or the CSV's
    timestamps; ``fps`` is needed only when neither gives it, and a given ``fps`` that
    disagrees with them is an error naming both.

    Parameters
    ----------
    path : path-like
        The tracker output (or a dynmodel ``.nc``/``.zarr`` landmarks dataset).
    fps : float or mapping, optional
        Frames per second, when the source does not say.
    scheme : str, optional
        Landmark scheme (default from the number of points).
    speakers, sources : mapping or sequence, optional
        Per-sequence speakers and videos (the videos give the rate, length and size checked).
    variable_rate : {"refuse", "resample"}
        What to do with a variable frame rate.

    Returns
    -------
    xarray.Dataset
        A landmarks dataset.

    Examples
    --------
    >>> import dynmodel as dm
    >>> from dynmodel import data
    >>> ds = dm.read_landmarks(data.grid_landmarks_path(), fps=25)
    >>> ds.attrs["fps"], ds.sizes["sequence"]
    (25.0, 11)
    """
    from .landmarks import formats

    path = Path(path)
    if path.suffix in (".nc", ".zarr"):
        return load(path, kind="landmarks")
    if path.suffix.lower() == ".csv":
        if speakers is not None and not isinstance(speakers, str):
            raise TypeError("an OpenFace CSV holds one speaker: give 'speakers' as one name.")
        if sources is not None and not isinstance(sources, str | os.PathLike):
            sources = list(sources)
            if len(sources) != 1:
                raise ValueError(f"Invalid value for 'sources': {str(path)!r} is read as one sequence; give one video.")
            sources = sources[0]
        return formats.read_openface_csv(path, fps=fps, speaker=speakers,
                                         source=None if sources is None else str(sources),
                                         variable_rate=variable_rate)
    if path.suffix.lower() in (".npz", ".npy"):
        return formats.read_landmark_arrays(path, fps=fps, scheme=scheme, speakers=speakers, sources=sources,
                                            variable_rate=variable_rate)
    raise ValueError(
        f"Invalid value for 'path': landmark files are .npz/.npy arrays, OpenFace .csv or dynmodel "
        f".nc/.zarr datasets, got {str(path)!r}."
    )


def track_landmarks(video: str | os.PathLike, model: str | os.PathLike, **kwargs) -> xr.Dataset:
    """Run MediaPipe's Face Landmarker on every frame of a video (needs ``dynmodel[mediapipe]``).

    Parameters
    ----------
    video : path-like
        The video to track.
    model : path-like
        MediaPipe's ``face_landmarker.task`` model file.
    **kwargs
        Passed to :func:`dynmodel.landmarks.tracker.track_video`.

    Returns
    -------
    xarray.Dataset
        A landmarks dataset of one sequence (frames where no face was found are missing).

    Examples
    --------
    >>> import dynmodel as dm
    >>> help(dm.track_landmarks)  # doctest: +ELLIPSIS
    Help on function track_landmarks in module dynmodel.api:
    ...

    Tracking needs the MediaPipe model file, so it is not run here::

        landmarks = dm.track_landmarks("speaker.mp4", model="face_landmarker.task")
    """
    from .landmarks import tracker

    return tracker.track_video(video, model_path=model, **kwargs)


def landmark_groupwise(video: str | os.PathLike, mean_landmarks=None, corrections=None, **kwargs):
    """The paper's semi-automatic landmarking: groupwise registration, landmarks from the mean image.

    Parameters
    ----------
    video : path-like
        The video whose frames are registered to each other.
    mean_landmarks : array-like, optional
        ``(landmark, 2)`` points placed on the mean image; default found automatically.
    corrections : path-like or dict, optional
        Manual corrections of chosen frames' landmarks (see :mod:`dynmodel.landmarks.corrections`).
    **kwargs
        Passed to :func:`dynmodel.landmarks.groupwise.landmark_video`.

    Returns
    -------
    landmarks : xarray.Dataset
        A landmarks dataset of one sequence.
    registration : xarray.Dataset
        The groupwise registration (mean image, per-frame warps, convergence).

    Examples
    --------
    >>> landmark_groupwise("no_such.mp4")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such media file: 'no_such.mp4'.
    """
    from .landmarks.groupwise import landmark_video

    return landmark_video(video, mean_landmarks=mean_landmarks, corrections=corrections, **kwargs)


def interpolate_gaps(landmarks: xr.Dataset, max_gap: int = 2) -> xr.Dataset:
    """Fill missing frames of at most ``max_gap`` frames by linear interpolation (reported in attrs).

    Parameters
    ----------
    landmarks : xarray.Dataset
        A landmarks dataset; missing frames are NaN (or ``valid`` is False).
    max_gap : int
        Longest run of missing frames to fill; longer gaps stay missing.

    Returns
    -------
    xarray.Dataset
        The landmarks with short gaps filled; the filled frames are recorded in attrs.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(names=["lbbc2a"])
    >>> holed = landmarks.copy(deep=True)
    >>> holed["landmarks"][0, 10:12] = np.nan
    >>> holed["valid"][0, 10:12] = False
    >>> filled = interpolate_gaps(holed, max_gap=2)
    >>> bool(np.isfinite(filled.landmarks[0, 10:12]).all()), int(filled.interpolated.sum())
    (True, 2)
    """
    _checked(landmarks, "landmarks", "interpolate_gaps", "landmarks")
    from .landmarks.formats import interpolate_gaps as fill

    return fill(landmarks, max_gap=max_gap)


# -- 2. face space -------------------------------------------------------------------------------

def fit_face_models(landmarks: xr.Dataset, videos=None, **kwargs):
    """Joint shape model, shared motion space and one appearance model per speaker.

    Parameters
    ----------
    landmarks : xarray.Dataset
        Landmarks of every sequence; speakers from the ``speaker`` coordinate.
    videos : mapping, optional
        Sequence name -> video path or frames; default each sequence's ``source``.
    **kwargs
        Passed to :func:`dynmodel.face.fit_face_models` (variances kept, ``hold_out_every``,
        ``progress``).

    Returns
    -------
    dynmodel.face.FaceModels
        ``shape``, ``motion`` and ``appearance`` (a dict speaker -> :class:`~dynmodel.face.AppearanceModel`).

    Examples
    --------
    Fitting the appearance models reads every frame of every video (seconds per speaker); the
    pipeline is::

        models = dm.fit_face_models(landmarks)
        trajectories = dm.project(models, landmarks, space="motion")

    The motion space alone is quick:

    >>> from dynmodel.face import MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(names=["lbbc2a", "bbaf2n"])
    >>> motion = MotionSpace(variance=0.95).fit(landmarks)
    >>> motion.transform(landmarks).attrs["space"]
    'motion'
    """
    _checked(landmarks, "landmarks", "fit_face_models", "landmarks")
    from .face import fit_face_models as fit

    return fit(landmarks, videos=videos, **kwargs)


def load_face_models(folder: str | os.PathLike):
    """Read face models written by ``FaceModels.save``.

    Parameters
    ----------
    folder : path-like
        The folder holding ``face_models.json`` and the models' netCDF files.

    Returns
    -------
    dynmodel.face.FaceModels
        The fitted models, ready for :func:`project` and :func:`render`.

    Examples
    --------
    >>> load_face_models("no_such_folder")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No face models in 'no_such_folder' (no face_models.json).
    """
    from .face import load_face_models as read

    return read(folder)


def project(models, landmarks: xr.Dataset, space: str = "motion", videos=None) -> xr.Dataset:
    """Every frame of every sequence into face space: a trajectories dataset.

    Parameters
    ----------
    models : dynmodel.face.FaceModels
        As returned by :func:`fit_face_models`.
    landmarks : xarray.Dataset
        Landmarks of the sequences to project.
    space : {"motion", "shape", "appearance"}
        ``"motion"`` (default): the shared motion space, comparable across speakers; ``"shape"``: the
        joint shape model; ``"appearance"``: each sequence in its speaker's own appearance model.
    videos : mapping, optional
        Needed for ``space="appearance"`` (default: each sequence's ``source``).

    Returns
    -------
    xarray.Dataset
        A trajectories dataset (``trajectory`` over ``sequence``, ``frame``, ``mode``) with the
        per-frame pose.

    Examples
    --------
    >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(names=["lbbc2a", "bbaf2n"])
    >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks), appearance={})
    >>> trajectories = project(models, landmarks, space="shape")
    >>> trajectories.attrs["space"], trajectories.sizes["sequence"]
    ('shape', 2)
    """
    _checked(landmarks, "landmarks", "project", "landmarks")
    from .face import project as proj

    return proj(models, landmarks, videos=videos, space=space)


# -- 3. alignment --------------------------------------------------------------------------------

def align(trajectories: xr.Dataset, method: str = "gwddtw", reference: str | None = None,
          weights="auto", features: str | None = None, audio_balance: float | None = None,
          smoothing: int | None = None, consensus: bool | None = None, **kwargs) -> xr.Dataset:
    """All sequences on one common time base.

    The defaults (:data:`dynmodel.alignment.common.PIPELINE_DEFAULTS`) are those chosen by
    leave-one-clip-out selection on real speech (``benchmarks/bench_word_timing.py``):
    graph-based weighted derivative DTW with automatic weights, squared Euclidean metric,
    ``symmetric1`` steps, on the face trajectories together with MFCCs of each clip's own audio
    (balance 0.75 on the audio), both smoothed over 9 frames (Savitzky-Golay), each time map the
    consensus of the graph's routes (the direct one and those through one other sequence). Without readable
    audio the face alone is used, with an ``AudioUnavailableWarning``. A ``graph=`` built outside
    ``align`` (e.g. ``alignment_graph_distributed``) compared the trajectories as given: unless
    ``features``/``smoothing`` are given, the alignment then uses those (``"face"``, no
    smoothing), and the attrs say so.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset (``dm.project``).
    method : {"gwddtw", "wddtw", "ddtw", "dtw", "linear"}
        See :mod:`dynmodel.alignment.common`.
    reference : str, optional
        The reference sequence (default: the medoid of the graph).
    weights : "auto" or (w0, w1, w2)
        Derivative weights of ``"wddtw"``/``"gwddtw"``.
    features : {"auto", "audio+face", "face", "audio"}, optional
        What the alignment compares (:func:`dynmodel.alignment.common.alignment_features`);
        default ``"auto"``.
    audio_balance : float, optional
        Share of the audio in the cost for audio+face (default 0.75).
    smoothing : int, optional
        Savitzky-Golay window in frames applied to the features (default 9; 0: none).
    consensus : bool, optional
        Average each time map over the graph's routes
        (:func:`dynmodel.alignment.consensus.consensus_warp`); default ``True`` for
        ``"gwddtw"``, ``False`` (and refused) for the other methods.
    **kwargs
        ``metric``, ``step_pattern``, ``smooth``, ``normalized``, ``graph``, ``audio``, ``window``,
        ... as :func:`dynmodel.alignment.common.align_to_common_time_base` takes.

    Returns
    -------
    xarray.Dataset
        An ``aligned`` dataset; its attrs say the features, metric, step pattern and weights used.

    Examples
    --------
    >>> import dynmodel as dm
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> fam = synthetic_family(n_sequences=3, n_frames=30, seed=0)
    >>> aligned = dm.align(fam.trajectories, features="face")
    >>> aligned.attrs["step_pattern"], aligned.attrs["metric"]
    ('symmetric1', 'sqeuclidean')
    """
    from . import _dims as D
    from .alignment.common import PIPELINE_DEFAULTS, align_to_common_time_base
    from .datasets import resample_to_rate
    from .exceptions import ATTR, IgnoredOptionWarning, warn

    _checked(trajectories, "trajectories", "align", "trajectories")
    notes = []
    if D.FRAME_RATE in trajectories:  # sequences of different rates: one rate, on purpose and said
        trajectories = resample_to_rate(trajectories)
    if method in ("dtw", "ddtw", "linear") and weights not in (None, "auto"):
        notes.append(IgnoredOptionWarning(f"'weights' {weights!r} has no effect with method={method!r} (only the "
                                          "weighted methods 'wddtw' and 'gwddtw' use it); drop it or choose a "
                                          "weighted method"))
    if kwargs.get("window_size") is not None and not kwargs.get("window"):
        notes.append(IgnoredOptionWarning(f"'window_size' {kwargs['window_size']!r} has no effect without 'window' "
                                          "(e.g. window='sakoechiba'); give both or neither"))
        kwargs.pop("window_size")
    if method in ("dtw", "ddtw", "linear"):
        weights = None
    graph = kwargs.get("graph")
    outside = graph is not None and "features" not in getattr(graph, "parameters", {})
    if features is None:
        features = "face" if outside else PIPELINE_DEFAULTS["features"]
    if smoothing is None:
        smoothing = 0 if outside else PIPELINE_DEFAULTS["smoothing"]
    if audio_balance is None:
        audio_balance = PIPELINE_DEFAULTS["audio_balance"]
    if consensus is None:
        consensus = PIPELINE_DEFAULTS["consensus"] and method == "gwddtw"
    aligned = align_to_common_time_base(trajectories, reference=reference, method=method, weights=weights,
                                        features=features, audio_balance=audio_balance, smoothing=smoothing,
                                        consensus=consensus, **kwargs)
    earlier = [x for x in trajectories.attrs.get(ATTR, "").split("\n") if x]
    if earlier:  # warnings of the inputs (e.g. the resampling) stay with the result
        mine = [x for x in aligned.attrs.get(ATTR, "").split("\n") if x]
        aligned.attrs[ATTR] = "\n".join(dict.fromkeys(earlier + mine))
    for note in notes:
        aligned = warn(note, aligned)
    return aligned


def transfer_timing(data: xr.Dataset, content: str, timing: str, trajectories: xr.Dataset | None = None,
                    **kwargs) -> xr.Dataset:
    """``content``'s movement with ``timing``'s timing: a manipulated dataset of ``timing``'s length.

    ``data`` is an aligned dataset (the warp goes through the common time base) or a trajectories
    dataset (the two are aligned along their shortest graph path).

    Parameters
    ----------
    data : xarray.Dataset
        An aligned dataset (from :func:`align`) or a trajectories dataset.
    content : str
        The sequence whose movement is shown.
    timing : str
        The sequence whose timing it is played with.
    trajectories : xarray.Dataset, optional
        With an aligned ``data``: the trajectories it was aligned from (to work on the source frames).
    **kwargs
        With a trajectories ``data``: passed to :func:`dynmodel.alignment.common.transfer_timing`.

    Returns
    -------
    xarray.Dataset
        A manipulated dataset of one sequence, ready for :func:`render`.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=5, n_frames=20)
    >>> out = transfer_timing(aligned, "s2", "s3", trajectories=trajectories)
    >>> out.attrs["dynmodel_kind"]
    'manipulated'
    """
    if not isinstance(data, xr.Dataset):
        raise TypeError(f"dynmodel.transfer_timing: 'data' must be an aligned or trajectories dataset, got "
                        f"{type(data).__name__}.")
    _checked(data, "aligned" if "ref_frame" in data.dims else "trajectories", "transfer_timing", "data")
    if trajectories is not None:
        _checked(trajectories, "trajectories", "transfer_timing", "trajectories")
    if "ref_frame" in data.dims:
        from .dynamics import transfer_timing as through_common

        return through_common(data, content, timing, trajectories=trajectories)
    from .alignment.common import transfer_timing as direct

    return direct(data, content, timing, **kwargs)


# -- 4. dynamics ---------------------------------------------------------------------------------

def fit_dynamics(aligned: xr.Dataset, **kwargs):
    """Fit the statistical model of dynamics and judge every sequence's typicality.

    Parameters
    ----------
    aligned : xarray.Dataset
        An aligned dataset (from :func:`align`), at least 5 sequences.
    **kwargs
        Passed to :func:`dynmodel.dynamics.fit_dynamics` (``n_modes``, ``variance``, ``part``,
        ``level``, ``correction``, ``n_bootstrap``, ``random_state``, ...).

    Returns
    -------
    dynmodel.dynamics.DynamicsResults
        ``model`` (a fitted :class:`~dynmodel.dynamics.DynamicsModel`), ``typicality`` (a
        :class:`~dynmodel.dynamics.TypicalityResults`) and their summary.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> results = fit_dynamics(aligned, n_bootstrap=99)
    >>> results.model.n_modes_ >= 1, results.sequences
    (True, ['s1', 's2', 's3', 's4', 's5', 's6'])
    """
    _checked(aligned, "aligned", "fit_dynamics", "aligned")
    from .dynamics import fit_dynamics as fit

    return fit(aligned, **kwargs)


def save_dynamics(model, path: str | os.PathLike) -> Path:
    """Write a fitted dynamics model to netCDF.

    Parameters
    ----------
    model : dynmodel.dynamics.DynamicsModel
        A fitted model.
    path : path-like
        The ``.nc`` file to write (atomically).

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel().fit(aligned)
    >>> path = save_dynamics(model, pathlib.Path(tempfile.mkdtemp()) / "dynamics.nc")
    >>> load_dynamics(path).n_modes_ == model.n_modes_
    True
    """
    from .dynamics import save_model

    return save_model(model, path)


def load_dynamics(path: str | os.PathLike):
    """Read a dynamics model written by :func:`save_dynamics`.

    Parameters
    ----------
    path : path-like
        The model's netCDF file.

    Returns
    -------
    dynmodel.dynamics.DynamicsModel
        The fitted model.

    Examples
    --------
    >>> load_dynamics("no_such.nc")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such dataset: 'no_such.nc'.

    A round trip is shown in :func:`save_dynamics`.
    """
    from .dynamics import load_model

    return load_model(path)


def typicality(model, aligned: xr.Dataset, level: float = 0.05, **kwargs):
    """Leave-one-out typicality of every sequence, corrected for testing many.

    Parameters
    ----------
    model : dynmodel.dynamics.DynamicsModel
        A fitted model (its parameters are reused for every leave-one-out fit).
    aligned : xarray.Dataset
        The aligned dataset to judge, at least 5 sequences.
    level : float
        Family-wise error rate at which a sequence is flagged as atypical.
    **kwargs
        Passed to :func:`dynmodel.dynamics.typicality` (``correction``, ``n_bootstrap``,
        ``random_state``, ``modes``).

    Returns
    -------
    dynmodel.dynamics.TypicalityResults
        One row per sequence: distances, p-values, corrected p-values, flags.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> result = typicality(DynamicsModel().fit(aligned), aligned, level=0.05, n_bootstrap=99)
    >>> result.level, len(result.table), result.correction
    (0.05, 6, 'holm')
    """
    _checked(aligned, "aligned", "typicality", "aligned")
    from .dynamics import typicality as judge

    return judge(model, aligned, level=level, **kwargs)


def exaggerate(model, aligned: xr.Dataset, sequence, alpha: float, part: str = "both", modes=None,
               trajectories: xr.Dataset | None = None, keep_duration: bool = False) -> xr.Dataset:
    """``mean + α·(x − mean)`` of one or more sequences' dynamics: a manipulated dataset.

    Timing is modelled as log rates, so exaggerating timing also changes a sequence's length;
    ``keep_duration=True`` keeps the source's length (only *when* things happen changes).

    Parameters
    ----------
    model : dynmodel.dynamics.DynamicsModel
        A fitted model.
    aligned : xarray.Dataset
        The aligned dataset the model was fitted on.
    sequence : str or list of str
        The sequence(s) to manipulate.
    alpha : float
        1 keeps the sequence, 0 gives the mean, > 1 exaggerates, < 0 anti-caricatures.
    part : {"both", "timing", "amplitude"}
        Which part of the dynamics to scale.
    modes : sequence of int, optional
        Scale only these modes of the dynamics model (1-based); default all.
    trajectories : xarray.Dataset, optional
        The source trajectories (so the result is on the sequence's own frames).
    keep_duration : bool
        Keep the source's length when timing changes.

    Returns
    -------
    xarray.Dataset
        A manipulated dataset, ready for :func:`render`.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel().fit(aligned)
    >>> out = exaggerate(model, aligned, "s2", alpha=1.5, part="amplitude", trajectories=trajectories)
    >>> out.sizes["sequence"], out.sizes["frame"] == int(aligned.n_frames.sel(sequence="s2"))
    (1, True)
    """
    _checked(aligned, "aligned", "exaggerate", "aligned")
    if trajectories is not None:
        _checked(trajectories, "trajectories", "exaggerate", "trajectories")
    from .dynamics import exaggerate as manipulate

    return manipulate(model, aligned, sequence, alpha, part=part, modes=modes, trajectories=trajectories,
                      keep_duration=keep_duration)


def mean_dynamics(model, aligned: xr.Dataset, sequence: str | None = None, part: str = "both",
                  trajectories: xr.Dataset | None = None, keep_duration: bool = False) -> xr.Dataset:
    """The group's mean dynamics shown on one sequence's face.

    Parameters
    ----------
    model : dynmodel.dynamics.DynamicsModel
        A fitted model.
    aligned : xarray.Dataset
        The aligned dataset the model was fitted on.
    sequence : str, optional
        Whose face (and, for ``part="amplitude"``, timing) carries the mean; default the reference.
    part : {"both", "timing", "amplitude"}
        Which part of the dynamics is replaced by the mean.
    trajectories : xarray.Dataset, optional
        The source trajectories.
    keep_duration : bool
        Keep the source's length when timing changes.

    Returns
    -------
    xarray.Dataset
        A manipulated dataset of one sequence.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, trajectories = simulate_aligned(n_sequences=6, n_frames=30)
    >>> out = mean_dynamics(DynamicsModel().fit(aligned), aligned, "s3", trajectories=trajectories)
    >>> dict(out.trajectory.sizes)
    {'sequence': 1, 'frame': 30, 'mode': 3}
    """
    _checked(aligned, "aligned", "mean_dynamics", "aligned")
    if trajectories is not None:
        _checked(trajectories, "trajectories", "mean_dynamics", "trajectories")
    from .dynamics import mean_dynamics as mean

    return mean(model, aligned, sequence=sequence, part=part, trajectories=trajectories,
                keep_duration=keep_duration)


# -- 5. stimuli ----------------------------------------------------------------------------------

def synthesiser(models, space: str = "motion") -> dict:
    """Per-speaker frame synthesisers for rendering manipulated trajectories (amplitude changes).

    ``space="motion"`` (the demo's and the default): shared-motion parameters drive each
    speaker's own appearance model; ``"appearance"`` or ``"shape"``: the speaker's own AAM
    parameters.

    Parameters
    ----------
    models : dynmodel.face.FaceModels
        Fitted face models with one appearance model per speaker.
    space : {"motion", "appearance", "shape"}
        The face space of the trajectories to render.

    Returns
    -------
    dict
        ``{speaker: synthesiser}``, as :func:`render` and :func:`make_stimuli` take; a synthesiser
        maps one frame's parameters to an image.

    Examples
    --------
    >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(names=["lbbc2a"])
    >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks), appearance={})
    >>> synthesiser(models)  # no appearance models, no synthesisers
    {}
    """
    from .rendering.synthesis import aam_synthesiser, motion_synthesiser

    if space == "motion":
        return {spk: motion_synthesiser(models.motion, aam, spk) for spk, aam in models.appearance.items()}
    return {spk: aam_synthesiser(aam, space=space) for spk, aam in models.appearance.items()}


def render(manipulated: xr.Dataset, folder: str | os.PathLike, models=None, mode: str = "auto",
           **kwargs) -> dict:
    """Render every sequence of a manipulated dataset as MP4 (H.264 + AAC) and WAV in ``folder``.

    ``models`` (face models) are needed when the amplitude changed; timing-only manipulations
    retime the real frames.

    Parameters
    ----------
    manipulated : xarray.Dataset
        A manipulated dataset (from :func:`exaggerate`, :func:`transfer_timing`, ...).
    folder : path-like
        Where the videos and sounds are written.
    models : dynmodel.face.FaceModels, optional
        Needed to synthesise frames when the amplitude changed.
    mode : {"auto", "retime", "synthesise"}
        ``"auto"`` retimes real frames when only timing changed and synthesises otherwise.
    **kwargs
        Passed to :func:`dynmodel.rendering.render_dataset` (frame interpolation, audio, codec).

    Returns
    -------
    dict
        Sequence name -> the :class:`~dynmodel.rendering.RenderedSequence` written.

    Examples
    --------
    >>> render(None, "stimuli")
    Traceback (most recent call last):
    ...
    TypeError: dynmodel.render: 'manipulated' must be a manipulated dataset (xarray.Dataset), got NoneType; read one with dynmodel.load or build it with dynmodel.datasets.

    Rendering decodes and encodes real video; ``dynmodel demo`` and the gallery show it.
    """
    _checked(manipulated, "manipulated", "render", "manipulated")
    from .rendering import render_dataset

    synth = synthesiser(models, space=manipulated.attrs.get("space", "motion")) if models is not None else None
    return render_dataset(manipulated, folder, mode=mode, synthesiser=synth, **kwargs)


def stimulus_manipulator(aligned: xr.Dataset, model=None, trajectories: xr.Dataset | None = None):
    """The function that turns each entry of a stimulus plan into a manipulated dataset.

    Plan entries (see :mod:`dynmodel.rendering.stimuli`) use the manipulations ``"exaggerate"``
    (``level`` = α; ``part`` = ``"both"``, ``"timing"`` or ``"amplitude"``; optional ``modes`` and
    ``keep_duration``),
    ``"mean"`` (the group's mean dynamics on the sequence's face) and ``"transfer"``
    (``timing_from`` = the sequence whose timing is used).

    Parameters
    ----------
    aligned : xarray.Dataset
        The aligned dataset the stimuli are made from.
    model : dynmodel.dynamics.DynamicsModel, optional
        Needed for ``"exaggerate"`` and ``"mean"``.
    trajectories : xarray.Dataset, optional
        The source trajectories.

    Returns
    -------
    callable
        ``manipulate(spec) -> xarray.Dataset`` for a :class:`~dynmodel.rendering.StimulusSpec`, as
        :func:`make_stimuli` takes.

    Examples
    --------
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> from dynmodel.rendering import StimulusSpec
    >>> aligned, trajectories = simulate_aligned(n_sequences=5, n_frames=20)
    >>> manipulate = stimulus_manipulator(aligned, trajectories=trajectories)
    >>> spec = StimulusSpec("s2_timing_s3", "s2", "transfer", parameters={"timing_from": "s3"})
    >>> manipulate(spec).attrs["dynmodel_kind"]
    'manipulated'
    """
    _checked(aligned, "aligned", "stimulus_manipulator", "aligned")
    if trajectories is not None:
        _checked(trajectories, "trajectories", "stimulus_manipulator", "trajectories")
    allowed = ("exaggerate", "mean", "transfer")

    def manipulate(spec):
        params = dict(spec.parameters)
        part = params.get("part", params.get("component", "both"))
        if spec.manipulation not in allowed:
            raise ValueError(f"Invalid value for 'manipulation' of stimulus {spec.stimulus_id!r}: allowed are "
                             f"{list(allowed)}, got {spec.manipulation!r}.")
        if spec.manipulation == "transfer":
            if "timing_from" not in params:
                raise ValueError(f"stimulus {spec.stimulus_id!r}: a 'transfer' needs 'timing_from'.")
            return transfer_timing(aligned, spec.sequence, str(params["timing_from"]), trajectories=trajectories)
        if model is None:
            raise ValueError(f"stimulus {spec.stimulus_id!r}: '{spec.manipulation}' needs a dynamics model.")
        keep = bool(params.get("keep_duration", False))
        if spec.manipulation == "mean":
            return mean_dynamics(model, aligned, spec.sequence, part=part, trajectories=trajectories,
                                 keep_duration=keep)
        if spec.level is None:
            raise ValueError(f"stimulus {spec.stimulus_id!r}: 'exaggerate' needs a 'level' (alpha).")
        return exaggerate(model, aligned, spec.sequence, float(spec.level), part=part,
                          modes=params.get("modes"), trajectories=trajectories, keep_duration=keep)

    return manipulate


def make_stimuli(plan, manipulator, folder: str | os.PathLike, models=None, space: str = "motion", **kwargs):
    """A folder of stimuli from a plan, with a manifest and counterbalanced presentation orders.

    Parameters
    ----------
    plan : dynmodel.rendering.StimulusPlan or path-like
        The plan (or its TOML file).
    manipulator : callable
        ``spec -> manipulated dataset``, e.g. from :func:`stimulus_manipulator`.
    folder : path-like
        The stimulus set's folder (videos, ``manifest.csv``, ``orders.csv``, ``plan.json``).
    models : dynmodel.face.FaceModels, optional
        Needed for amplitude manipulations.
    space : {"motion", "appearance", "shape"}
        The face space of the trajectories.
    **kwargs
        Passed to :func:`dynmodel.rendering.make_stimulus_set`.

    Returns
    -------
    dynmodel.rendering.StimulusSet
        The set written: its manifest, orders and folder.

    Examples
    --------
    >>> make_stimuli("no_such_plan.toml", None, "stimuli")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such plan file: 'no_such_plan.toml'.
    """
    from .rendering.stimuli import make_stimulus_set

    synth = synthesiser(models, space=space) if models is not None else None
    return make_stimulus_set(plan, manipulator, folder, synthesiser=synth, **kwargs)
