"""Render a sequence of a manipulated dataset: video by retiming or synthesis, speech warped in sync.

A ``manipulated`` dataset (``data_schema/manipulated.toml``) gives, for each sequence, the
trajectory of every output frame and the time map (source time of every output frame); datasets
made by :mod:`dynmodel.dynamics` from the projected trajectories also carry the source's own
parameters (``source_trajectory``) and head pose (``scale``, ``rotation``, ``translation_x``,
``translation_y``) at each output frame's source time. Three ways to turn it into pictures:

- ``"warp"`` (the default whenever face models are given): the speaker's real frames at the mapped
  source times (optical-flow retiming, :mod:`dynmodel.rendering.retime`), each warped from its
  tracked shape to the manipulated shape with the appearance model's texture *change* added
  (:mod:`dynmodel.rendering.realframe`). Every condition — reduced, exaggerated, timing
  transfers and the α = 1 "processed original" control — goes through this one path, so the
  conditions differ only in their dynamics.
- ``"retime"``: the real frames at the mapped source times, nothing else (what ``"warp"`` gives
  when the shape does not change; the path when no face models are given).
- ``"synthesis"``: every frame drawn from its parameters by the face model
  (:mod:`dynmodel.rendering.synthesis`), on the retimed real frame as background, at each
  frame's own head pose. Kept for comparison; the face is the model's, not the speaker's.

``mode="auto"`` (the default) takes ``"warp"`` when a face model is given and the dataset carries
the source parameters and poses; ``"retime"`` when no face model is given and the amplitude is
unchanged (``amplitude_changed``, else the ``manipulation`` text). The speech is always warped by
the same time map (:mod:`dynmodel.rendering.audio`), so audio and video stay in sync whichever
mode draws the frames.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from dynmodel import data
>>> from dynmodel.io import media
>>> from dynmodel.rendering import choose_mode, manipulated_dataset, render_sequence
>>> choose_mode("exaggerate timing alpha=1.5"), choose_mode("reduce amplitude alpha=0.5")
('retime', 'synthesis')
>>> tm = np.linspace(0, 10, 16)                       # the first 10 frames, slowed to 16
>>> ds = manipulated_dataset({"lbbc2a": np.zeros((16, 1))}, {"lbbc2a": tm}, fps=25.0,
...                          sources={"lbbc2a": str(data.grid_video_path("lbbc2a"))},
...                          manipulation="slow down timing")
>>> out = render_sequence(ds, "lbbc2a")
>>> out.mode, out.frames.shape, round(out.audio.duration, 2)
('retime', (16, 288, 360, 3), 0.64)
>>> paths = out.write(pathlib.Path(tempfile.mkdtemp()), "demo")
>>> media.probe(paths["video"]).n_frames
16
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_name, check_option
from ..io import media
from ..schema import validate
from .audio import warp_audio
from .retime import FrameInterpolator
from .synthesis import POSE_NAMES, aam_synthesiser, synthesise_frames
from .sync import mouth_opening

__all__ = ["RenderedSequence", "choose_mode", "manipulated_dataset", "render_sequence", "source_path",
           "render_dataset"]

MODES = ("auto", "warp", "retime", "synthesis")
SOURCE_VARIABLES = ("source_trajectory", *POSE_NAMES)  #: what the warp path reads from the dataset


@dataclass
class RenderedSequence:
    """The frames and warped speech of one stimulus, ready to be written.

    Parameters
    ----------
    name : str
        The sequence's name (the default file stem).
    frames : numpy.ndarray
        ``(frame, height, width, 3)`` uint8 output frames.
    audio : dynmodel.io.media.Audio or None
        The warped speech, or None.
    fps : float
        Frame rate of the output.
    mode : {"retime", "synthesis"}
        How the frames were drawn.
    time_map : numpy.ndarray
        Source time (fractional source frames) of every output frame.
    source : str
        The source video.
    manipulation : str
        What was done, in words.
    attrs : dict
        Provenance carried over from the manipulated dataset.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.rendering import manipulated_dataset
    >>> ds = manipulated_dataset({"s1": np.zeros((5, 2))}, {"s1": np.linspace(0.0, 2.0, 5)}, fps=25.0,
    ...                          sources={"s1": "s1.mp4"}, manipulation="timing slowed")
    >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
    >>> frames[:, :, :16] = 200
    >>> rendered = render_sequence(ds, "s1", source_frames=frames, audio=False)
    >>> rendered.mode, rendered.n_frames, rendered.duration
    ('retime', 5, 0.2)
    """

    name: str
    frames: np.ndarray
    audio: media.Audio | None
    fps: float
    mode: str
    time_map: np.ndarray
    source: str = ""
    manipulation: str = ""
    attrs: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        """Number of output frames.

        Examples
        --------
        >>> import numpy as np
        >>> RenderedSequence("s1", np.zeros((4, 8, 8, 3), np.uint8), None, 25.0, "retime", np.arange(4.0)).n_frames
        4
        """
        return int(len(self.frames))

    @property
    def duration(self) -> float:
        """Length in seconds (``n_frames / fps``).

        Examples
        --------
        >>> import numpy as np
        >>> RenderedSequence("s1", np.zeros((50, 8, 8, 3), np.uint8), None, 25.0, "retime", np.arange(50.0)).duration
        2.0
        """
        return self.n_frames / self.fps

    def write(self, folder, stem: str | None = None, crf: int = 6, tune: str | None = None) -> dict[str, Path | None]:
        """Write ``<stem>.mp4`` (H.264 + AAC) and ``<stem>.wav`` into ``folder``, atomically.

        Parameters
        ----------
        folder : path-like
            Where the files go.
        stem : str, optional
            File name without suffix; default the sequence's name.
        crf : int
            H.264 constant rate factor (lower is better quality). The default 6 keeps the decoded
            stimulus about as sharp as its source: over every frame of the demo's seven stimuli
            the variance of the Laplacian inside the face of decoded frames over the source
            frames' is 0.96-1.03 on average and 0.89-0.99 at the worst frame (0.89 on the two
            0.5 levels), where crf 14 (the former default) dropped single frames to 0.83 and
            crf 8 to 0.90 on every fourth frame, for about 3.7 times the bytes of crf 14 (~320 kB
            a second at 360x288).
        tune : str or None
            x264 tuning (see :func:`dynmodel.io.media.write_video`); ``'grain'`` keeps fine detail at
            higher crf but adds high frequencies the source does not have (the α = 1 control at
            crf 14: 1.06 of the source's sharpness on average, single frames 1.16).

        Returns
        -------
        dict
            ``{"video": path, "audio": path or None}`` (no WAV when there is no audio).

        Examples
        --------
        >>> import tempfile
        >>> import numpy as np
        >>> from dynmodel.io.media import probe
        >>> frames = np.full((10, 32, 32, 3), 128, np.uint8)
        >>> rendered = RenderedSequence("grey", frames, None, 25.0, "retime", np.arange(10.0))
        >>> paths = rendered.write(tempfile.mkdtemp())
        >>> paths["video"].name, paths["audio"], probe(paths["video"]).n_frames
        ('grey.mp4', None, 10)
        """
        folder = Path(folder)
        stem = stem or self.name
        video = media.write_video(folder / f"{stem}.mp4", self.frames, self.fps, audio=self.audio,
                                  crf=crf, tune=tune)
        wav = media.write_wav(folder / f"{stem}.wav", self.audio) if self.audio is not None else None
        return {"video": video, "audio": wav}


def choose_mode(manipulation: str) -> str:
    """The rendering mode a manipulation needs: ``"synthesis"`` if it names amplitude, else ``"retime"``.

    Parameters
    ----------
    manipulation : str
        The manipulation in words (a manipulated dataset's ``manipulation`` variable).

    Returns
    -------
    str
        ``"synthesis"`` when the words mention amplitude, shape or appearance; else ``"retime"``.

    Examples
    --------
    >>> choose_mode("timing exaggerated x1.5"), choose_mode("amplitude exaggerated x1.5")
    ('retime', 'synthesis')
    """
    if not isinstance(manipulation, str):
        raise TypeError(f"'manipulation' must be a str, got {type(manipulation).__name__}.")
    return "synthesis" if re.search(r"amplitude|shape|appearance", manipulation, re.I) else "retime"


def manipulated_dataset(trajectories: Mapping[str, np.ndarray], time_maps: Mapping[str, np.ndarray],
                        fps: float, sources: Mapping[str, str], manipulation="",
                        speakers=None, utterances=None, space: str = "shape",
                        attrs: dict | None = None, source_trajectories: Mapping[str, np.ndarray] | None = None,
                        poses: Mapping[str, np.ndarray] | None = None) -> xr.Dataset:
    """Build a valid ``manipulated`` dataset from per-sequence arrays (for tests, scripts, plans).

    Parameters
    ----------
    trajectories : mapping name -> array (frame, mode)
    time_maps : mapping name -> array (frame,)
        Source time of each output frame; same length as the trajectory.
    fps : float
    sources : mapping name -> str
        The video each sequence is made from.
    manipulation : str or mapping name -> str
    speakers, utterances : mapping name -> str, optional
    space : str
        The face space of the trajectories.
    attrs : dict, optional
        More attributes of the dataset.
    source_trajectories : mapping name -> array (frame, mode), optional
        The source's own (tracked) parameters at each output frame's source time, for the warp
        path (:mod:`dynmodel.rendering.realframe`); give them with ``poses``.
    poses : mapping name -> array (frame, 4), optional
        Head pose (scale, rotation, translation x, y) of the source frame at each output frame's
        source time.

    Returns
    -------
    xarray.Dataset
        Validated against ``data_schema/manipulated.toml``.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.rendering import manipulated_dataset
    >>> ds = manipulated_dataset({"s1": np.zeros((5, 2))}, {"s1": np.linspace(0.0, 2.0, 5)}, fps=25.0,
    ...                          sources={"s1": "s1.mp4"}, manipulation="timing slowed")
    >>> ds.time_map.dims, str(ds.manipulation.values[0])
    (('sequence', 'frame'), 'timing slowed')
    """
    from ..datasets import trajectories_dataset

    names = list(trajectories)
    if set(names) != set(time_maps):
        raise ValueError(f"'trajectories' and 'time_maps' must name the same sequences, got "
                         f"{sorted(names)} and {sorted(time_maps)}.")
    base = trajectories_dataset(trajectories, fps, space=space, speakers=speakers,
                                utterances=utterances, sources=sources, attrs=attrs)
    tm = np.full((len(names), base.sizes[D.FRAME]), np.nan)
    for k, name in enumerate(names):
        row = np.asarray(time_maps[name], dtype=float)
        if row.shape != (int(base[D.N_FRAMES][k]),):
            raise ValueError(f"time map of {name!r} has shape {row.shape}, but its trajectory has "
                             f"{int(base[D.N_FRAMES][k])} frames.")
        tm[k, : row.size] = row
    text = [manipulation.get(n, "") if isinstance(manipulation, Mapping) else str(manipulation)
            for n in names]
    ds = base.drop_vars(D.VALID).assign(
        time_map=((D.SEQUENCE, D.FRAME), tm),
        manipulation=((D.SEQUENCE,), np.array(text, dtype=str)),
    )
    if (source_trajectories is None) != (poses is None):
        raise ValueError("give 'source_trajectories' and 'poses' together (the warp path needs both).")
    if source_trajectories is not None:
        st = np.full(ds["trajectory"].shape, np.nan)
        ps = np.full((len(names), base.sizes[D.FRAME], 4), np.nan)
        for k, name in enumerate(names):
            n = int(base[D.N_FRAMES][k])
            for what, given, out, width in (("source_trajectories", source_trajectories, st, st.shape[2]),
                                            ("poses", poses, ps, 4)):
                row = np.asarray(given[name], dtype=float) if name in given else None
                if row is None or row.shape != (n, width):
                    raise ValueError(f"Invalid value for {what!r}: {name!r} needs shape {(n, width)}, got "
                                     f"{None if row is None else row.shape}.")
                out[k, :n] = row
        ds["source_trajectory"] = ((D.SEQUENCE, D.FRAME, D.MODE), st)
        for j, name in enumerate(POSE_NAMES):
            ds[name] = ((D.SEQUENCE, D.FRAME), ps[..., j])
    ds.attrs["dynmodel_version"] = __version__
    validate(ds, "manipulated")
    return ds


def _row(ds: xr.Dataset, sequence: str, var: str) -> np.ndarray:
    n = int(ds[D.N_FRAMES].sel({D.SEQUENCE: sequence}))
    return np.asarray(ds[var].sel({D.SEQUENCE: sequence}).values)[:n]


def _face_warp(synth):
    """The :class:`~dynmodel.rendering.realframe.FaceWarp` a synthesiser carries (None if it has none)."""
    return getattr(synth, "face_warp", None)


def _pick_synthesiser(synthesiser, speaker: str, space: str):
    if isinstance(synthesiser, Mapping) and speaker not in synthesiser:
        raise ValueError(f"the face models have no appearance model of speaker {speaker!r} (they have "
                         f"{sorted(map(str, synthesiser))}); fit the models on landmarks that include this "
                         "speaker, or render with mode='retime'.")
    synth = synthesiser[speaker] if isinstance(synthesiser, Mapping) else synthesiser
    if type(synth).__name__ == "AppearanceModel":
        synth = aam_synthesiser(synth, space=space)
    return synth


def _warped(interpolator, face, t, source_params, params, pose):
    """One output frame of the warp path: the retimed frame, its face drawn from the source frame
    through the flow and the shape warp composed (one resampling)."""
    where = interpolator.sampling_at(t)
    sampling = None if where is None else (interpolator.frames[where[0]], where[1], where[2])
    return face.warp(interpolator.frame_at(t), source_params, params, pose, sampling=sampling)


def _check_extrapolation(trajectory, face, max_sd, clamp, sequence, attrs, source=None):
    """Warn (or, asked to ``clamp``, clip and record) where the trajectory goes further from the model's
    mean than ``max_sd`` SD and than any frame of the source (``source``: the source's own parameters)."""
    import warnings

    from .._validation import check_range, check_type
    from ..exceptions import ExtrapolationWarning

    max_sd = check_range("max_sd", max_sd, 0.0, None, low_inclusive=False)
    check_type("clamp", clamp, (bool, np.bool_))
    if face is None:
        return trajectory
    sd = face.parameter_sd()
    m = min(len(sd), trajectory.shape[1])
    sd = np.maximum(sd[:m], 1e-12)
    limit = np.full(m, max_sd)
    if source is not None:  # the source's own frames were in the training set: never beyond the range
        limit = np.maximum(limit, np.nanmax(np.abs(source[:, :m]) / sd, axis=0))
    z = np.abs(trajectory[:, :m]) / sd
    beyond = z > limit
    worst = float(np.nanmax(z)) if z.size else 0.0
    attrs["largest_sd_from_mean"] = worst
    if not beyond.any():
        return trajectory
    frames = int(beyond.any(axis=1).sum())
    what = (f"sequence {sequence!r}: {frames} frame(s) reach {worst:.1f} SD from the face model's mean, beyond "
            f"max_sd={max_sd:g} SD and beyond every frame of the source")
    if clamp:  # asked for: done and recorded (attrs, the stimulus manifest), not a fallback to warn about
        trajectory = trajectory.copy()
        trajectory[:, :m] = np.clip(trajectory[:, :m], -limit * sd, limit * sd)
        attrs["clamped"] = (f"{frames} frame(s), {int(beyond.sum())} parameter value(s) clipped at "
                            f"max_sd={max_sd:g} SD (or the source's own extreme), from up to {worst:.1f} SD")
        attrs["largest_sd_from_mean"] = float(np.nanmax(np.abs(trajectory[:, :m]) / sd))
        return trajectory
    text = (f"{what}: the face model has seen no such face and draws an extrapolation; use a smaller "
            "level, or clamp=True to clip the parameters there.")
    warnings.warn(ExtrapolationWarning(text), stacklevel=3)
    attrs["dynmodel_warnings"] = (attrs.get("dynmodel_warnings", "") + "\n" if attrs.get("dynmodel_warnings")
                                  else "") + f"ExtrapolationWarning: {text}"
    return trajectory


def source_path(ds: xr.Dataset, source: str) -> str:
    """Where a dataset's source video is: a relative ``source`` is relative to the dataset's file.

    Stimulus sets archive their datasets with the source relative to ``datasets/``
    (no machine paths); a dataset made in memory keeps the path it was given.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset (``ds.encoding["source"]`` is its file, when it was read from one).
    source : str
        The path stored in its ``source`` variable.

    Returns
    -------
    str
        ``source`` resolved against the dataset file's folder when it is relative and the
        dataset came from a file; otherwise ``source`` unchanged.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset()
    >>> ds.encoding["source"] = "/study/set/datasets/s1.nc"
    >>> source_path(ds, "../../videos/s1.mp4")
    '/study/set/datasets/../../videos/s1.mp4'
    >>> source_path(ds, "/data/s1.mp4")
    '/data/s1.mp4'
    """
    file = ds.encoding.get("source")
    if source and file and not os.path.isabs(source):
        return str(Path(file).parent / source)
    return source


def render_sequence(ds: xr.Dataset, sequence: str, mode: str = "auto", synthesiser=None,
                    source_frames: np.ndarray | None = None, source_audio: media.Audio | None = None,
                    interpolator: FrameInterpolator | None = None, flow: str = "dis",
                    flow_preset: str = "fast", audio: bool = True,
                    source_poses: np.ndarray | None = None, max_sd: float = 4.0,
                    clamp: bool = False) -> RenderedSequence:
    """Render one sequence of a manipulated dataset: frames and the speech warped in sync.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``manipulated`` dataset.
    sequence : str
        Which sequence.
    mode : {'auto', 'warp', 'retime', 'synthesis'}
        How the frames are drawn (see the module docstring); ``'auto'`` takes ``'warp'`` when a
        face model is given and the dataset has the source parameters and poses.
    synthesiser : callable, AppearanceModel, or mapping speaker -> either, optional
        The face model(s): :func:`dynmodel.synthesiser` (``dm.synthesiser(models)``) gives, per
        speaker, a synthesiser that also carries the speaker's
        :class:`~dynmodel.rendering.realframe.FaceWarp` (needed for ``'warp'``). A
        :class:`dynmodel.face.AppearanceModel` is used through
        :func:`~dynmodel.rendering.synthesis.aam_synthesiser` with the dataset's ``space``.
    source_frames, source_audio : optional
        The source video's frames and audio if already decoded (default: read from the
        sequence's ``source``).
    interpolator : FrameInterpolator, optional
        Reuse a flow cache across several renderings of the same source.
    flow, flow_preset : str
        Optical flow method and DIS preset (see :class:`~dynmodel.rendering.retime.FrameInterpolator`).
    audio : bool
        Warp and keep the audio (when the source has any).
    source_poses : ndarray (source frame, 4), optional
        Head pose (scale, rotation, translation x, y) of every source frame, for datasets without
        pose variables; the pose of output frame ``k`` is interpolated at ``time_map[k]``.
    max_sd : float
        How far the manipulated trajectory may go from the face model's mean, in standard
        deviations of each parameter over the model's training frames, where the source's own
        frames do not go further (they were in the training set, so α = 1 never warns). A
        frame beyond it raises an :class:`~dynmodel.exceptions.ExtrapolationWarning` (the face
        model has seen no such face; e.g. ``α = 10`` reaches ~27 SD), recorded in
        ``attrs["dynmodel_warnings"]``. The check is per parameter, against the source's own
        extreme in that parameter, because that is where a face leaves what the model has seen:
        exaggerating the demo's least typical GRID speakers by 1.5 takes one shape mode to 5.4 and
        5.7 SD where no frame of the eleven training clips goes beyond 4.1 and 4.0 (each clip's own
        frames stay within 4.6), and the whole face beyond 99 % of the training faces (Mahalanobis
        distance 13-15 against 10.4). That is a real extrapolation, not an artefact of the measure,
        so the warning stays; ``clamp`` is the documented way to stay inside the range.
    clamp : bool
        Clip every parameter at that limit (``max_sd`` SD, or the source's own extreme if further)
        before drawing. What was clipped is recorded in ``attrs["clamped"]`` (and, for a stimulus
        set, in its manifest) instead of warning: it was asked for.

    Returns
    -------
    RenderedSequence
        ``attrs`` hold ``largest_mouth_change_px`` (largest change of the inner-lip opening from
        the source frame's, warp mode, 68-point landmarks) and ``largest_timing_change_ms`` (largest shift of an output
        frame from its source time), ``largest_sd_from_mean`` (of the parameters drawn), ``clamped``
        (what ``clamp`` clipped, when it did), and ``control`` (``"processed original"`` when the frames went
        through the warp path with no change of shape or timing).

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.rendering import manipulated_dataset
    >>> ds = manipulated_dataset({"s1": np.zeros((5, 2))}, {"s1": np.linspace(0.0, 2.0, 5)}, fps=25.0,
    ...                          sources={"s1": "s1.mp4"}, manipulation="timing slowed")
    >>> frames = np.zeros((3, 32, 32, 3), np.uint8)
    >>> frames[:, :, :16] = 200
    >>> rendered = render_sequence(ds, "s1", source_frames=frames, audio=False)
    >>> rendered.frames.shape, rendered.mode
    ((5, 32, 32, 3), 'retime')
    """
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"'ds' must be an xarray.Dataset, got {type(ds).__name__}.")
    validate(ds, "manipulated")
    names = [str(n) for n in ds[D.SEQUENCE].values]
    check_name("sequence", sequence, names)
    check_option("mode", mode, MODES)
    one = ds.sel({D.SEQUENCE: sequence})
    manipulation = str(one["manipulation"].values)
    source = source_path(ds, str(one[D.SOURCE].values))
    speaker = str(one[D.SPEAKER].values)
    space = str(ds.attrs.get("space", "appearance"))
    fps = float(ds.attrs["fps"])
    tm = _row(ds, sequence, "time_map")
    if "amplitude_changed" in ds:  # said by dynmodel.dynamics
        amplitude_changed = bool(one["amplitude_changed"].values)
    else:
        amplitude_changed = choose_mode(manipulation) == "synthesis"
    synth = _pick_synthesiser(synthesiser, speaker, space) if synthesiser is not None else None
    has_source = all(name in ds for name in SOURCE_VARIABLES)
    if mode == "auto":
        if synth is not None and _face_warp(synth) is not None and has_source:
            mode = "warp"
        elif amplitude_changed:
            mode = "synthesis"
        else:
            mode = "retime"
    if mode == "synthesis" and synth is None:
        raise ValueError(f"sequence {sequence!r} needs mode 'synthesis' ({manipulation!r} changes "
                         "amplitude) but no 'synthesiser' was given; pass the face models "
                         "(dm.render(..., models=models)), or mode='retime' to show only the timing change.")
    if mode == "warp":
        if synth is None or _face_warp(synth) is None:
            raise ValueError(f"mode 'warp' of sequence {sequence!r} needs the face models: pass "
                             "synthesiser=dm.synthesiser(models) (or models= to dm.render).")
        if not has_source:
            raise ValueError(f"mode 'warp' of sequence {sequence!r} needs the source parameters and head poses "
                             f"in the dataset ({', '.join(SOURCE_VARIABLES)}); make it with the projected "
                             "trajectories (dm.exaggerate(..., trajectories=trajectories)).")
    if interpolator is None:
        if source_frames is None:
            source_frames = media.read_video(source).frames
        interpolator = FrameInterpolator(source_frames, method=flow, preset=flow_preset)
    video_tm = tm  # the time map in frames of the source video, which may run at another rate than the data
    if source and Path(source).suffix.lower() in (".mp4", ".mpg", ".mpeg", ".avi", ".mov", ".mkv", ".webm") \
            and Path(source).exists():
        video_fps = media.probe(source).fps
        if abs(video_fps - fps) > 1e-3 * fps:  # the data were resampled to a common rate to be aligned
            from ..exceptions import ResamplingWarning, warn

            warn(ResamplingWarning(f"sequence {sequence!r} is at {fps:g} fps but its video {source!r} at "
                                   f"{video_fps:g} fps: its frames are taken at the same times (time map scaled "
                                   f"by {video_fps / fps:.4f}); the stimulus is written at {fps:g} fps"))
            video_tm = tm * (video_fps / fps)
    if video_tm[-1] > len(interpolator) - 1 + 1e-3:
        raise ValueError(f"time map of {sequence!r} reaches source frame {video_tm[-1]:.2f}, but "
                         f"{source!r} has {len(interpolator)} frames.")
    video_tm = np.minimum(video_tm, len(interpolator) - 1)
    attrs = {"speaker": speaker, "dynmodel_version": __version__,
             "largest_timing_change_ms": float(np.max(np.abs(tm - np.arange(len(tm))))) * 1000.0 / fps}
    trajectory = _row(ds, sequence, "trajectory")
    if mode in ("warp", "synthesis"):
        own = _row(ds, sequence, "source_trajectory") if "source_trajectory" in ds else None
        trajectory = _check_extrapolation(trajectory, _face_warp(synth), max_sd, clamp, sequence, attrs, own)
    if mode == "retime":
        frames = np.stack([interpolator.frame_at(t) for t in video_tm])
    elif mode == "warp":
        face = _face_warp(synth)
        source_params = _row(ds, sequence, "source_trajectory")
        poses = np.stack([_row(ds, sequence, name) for name in POSE_NAMES], axis=1)
        bad = ~(np.isfinite(trajectory).all(1) & np.isfinite(source_params).all(1) & np.isfinite(poses).all(1))
        if bad.any():
            raise ValueError(f"sequence {sequence!r}: output frames {np.flatnonzero(bad).tolist()[:10]} have NaN "
                             "parameters or pose; fill the tracking gaps first (dm.interpolate_gaps).")
        frames = np.stack([_warped(interpolator, face, t, source_params[k], trajectory[k], poses[k])
                           for k, t in enumerate(video_tm)])
        shapes = [np.stack([face.image_shape(p[k], poses[k]) for k in range(len(tm))])
                  for p in (source_params, trajectory)]
        if shapes[0].shape[1] == 68:  # inner lips 62-66 of dlib's 68 points (dynmodel.rendering.sync)
            opening = [mouth_opening(s) for s in shapes]
            attrs["largest_mouth_change_px"] = float(np.max(np.abs(opening[1] - opening[0])))
        if np.allclose(trajectory, source_params, rtol=0, atol=1e-9) and attrs["largest_timing_change_ms"] < 1e-6:
            attrs["control"] = "processed original"  # same frames, same times, through the same warp
    else:
        poses = None
        if all(name in ds for name in POSE_NAMES):
            poses = np.stack([_row(ds, sequence, name) for name in POSE_NAMES], axis=1)
        elif source_poses is not None:
            src = np.asarray(source_poses, dtype=float)
            if src.ndim != 2 or src.shape[1] != 4:
                raise ValueError(f"Invalid value for 'source_poses': expected (source frame, 4), got {src.shape}.")
            grid = np.arange(len(src))
            ok = np.isfinite(src).all(axis=1)
            poses = np.stack([np.interp(video_tm, grid[ok], src[ok, j]) for j in range(4)], axis=1)
        frames = synthesise_frames(trajectory, synth,
                                   backgrounds=lambda k: interpolator.frame_at(video_tm[k]), poses=poses)
    warped = None
    if audio:
        if source_audio is None and source and media.probe(source).has_audio:
            source_audio = media.read_audio(source)
        if source_audio is not None:
            warped = warp_audio(source_audio, tm, fps)
    return RenderedSequence(name=sequence, frames=frames, audio=warped, fps=fps, mode=mode,
                            time_map=tm, source=source, manipulation=manipulation, attrs=attrs)


def render_dataset(ds: xr.Dataset, folder, mode: str = "auto", synthesiser=None,
                   flow: str = "dis", max_sd: float = 4.0, clamp: bool = False) -> dict[str, dict[str, Path | None]]:
    """Render and write every sequence of a manipulated dataset as ``<sequence>.mp4`` and ``.wav``.

    Frames of a source used by several sequences are decoded, and their flows computed, once.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``manipulated`` dataset (checked against its schema).
    folder : path-like
        Where the files are written.
    mode : {"auto", "retime", "synthesis"}
        How the frames are drawn; ``"auto"`` follows each sequence's ``manipulation``.
    synthesiser : callable, AppearanceModel, or mapping speaker -> either, optional
        Needed for ``"synthesis"`` (see :func:`render_sequence`).
    flow : {"dis", "farneback"}
        Optical flow method for retiming.
    max_sd : float
        How far, in standard deviations of each face-model parameter, a synthesised face may go
        from the model's mean before a warning (see :func:`render_sequence`).
    clamp : bool
        Clip the parameters at that limit instead of drawing the extrapolated face (see
        :func:`render_sequence`).

    Returns
    -------
    dict
        ``{sequence: {"video": path, "audio": path or None}}``.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from dynmodel import data
    >>> from dynmodel.rendering import manipulated_dataset
    >>> source = str(data.grid_video_path("lbbc2a"))
    >>> ds = manipulated_dataset({"slow": np.zeros((8, 2))}, {"slow": np.linspace(0.0, 3.5, 8)}, fps=25.0,
    ...                          sources={"slow": source}, manipulation="timing slowed x2")
    >>> written = render_dataset(ds, tempfile.mkdtemp())
    >>> written["slow"]["video"].name, written["slow"]["audio"].name
    ('slow.mp4', 'slow.wav')
    """
    validate(ds, "manipulated")
    cache: dict[str, FrameInterpolator] = {}
    written = {}
    for name in [str(n) for n in ds[D.SEQUENCE].values]:
        source = source_path(ds, str(ds[D.SOURCE].sel({D.SEQUENCE: name}).values))
        if source not in cache:
            cache[source] = FrameInterpolator(media.read_video(source).frames, method=flow)
        out = render_sequence(ds, name, mode=mode, synthesiser=synthesiser,
                              interpolator=cache[source], max_sd=max_sd, clamp=clamp)
        written[name] = out.write(folder, name)
    return written
