"""Every face model of a study at once: :func:`fit_face_models`, :func:`project`, save and load.

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import fit_face_models, project
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> models = fit_face_models(ds)
>>> sorted(models.appearance)
['lbbc2a']
>>> traj = project(models, ds, space="motion")
>>> traj.attrs["space"], traj.sizes["sequence"]
('motion', 1)
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .. import _dims as D
from .._validation import check_int, check_option
from ..io.store import atomic_path
from . import _common as C
from .appearance import AppearanceModel
from .io import load_model, save_model
from .motion import MotionSpace
from .shape import ShapeModel

__all__ = ["FaceModels", "fit_face_models", "project", "load_face_models", "hold_out"]

SPACES = ("shape", "motion", "appearance")


@dataclass
class FaceModels:
    """The face models of a set of recordings.

    Parameters
    ----------
    shape : ShapeModel
        One shape model of every speaker together.
    motion : MotionSpace
        The shared motion space (each speaker's mean removed, pooled PCA).
    appearance : dict of str to AppearanceModel
        One appearance model per speaker (each with its own shape and texture model), for rendering.
    held_out : str
        Which frames were kept out of the fit (``""`` if none).

    Examples
    --------
    >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"]).isel(frame=slice(0, 25))
    >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks))
    >>> models.motion.speaker_means_.sizes["speaker"], models.appearance  # no appearance models fitted
    (2, {})
    """

    shape: ShapeModel
    motion: MotionSpace
    appearance: dict[str, AppearanceModel] = field(default_factory=dict)
    held_out: str = ""

    def summary(self) -> pd.DataFrame:
        """One row per speaker: modes and variance kept by each model.

        Returns
        -------
        pandas.DataFrame
            Indexed by speaker, then a row each for the joint shape model and the motion space.

        Examples
        --------
        >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"]).isel(frame=slice(0, 25))
        >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks))
        >>> models.summary().index.tolist()
        ['all (joint shape model)', 'all (shared motion space)']
        """
        rows = []
        for spk, aam in self.appearance.items():
            rows.append({
                "speaker": spk,
                "frames fitted": aam.n_samples_,
                "shape modes": aam.shape_model_.n_modes_,
                "shape variance kept": float(aam.shape_model_.explained_variance_ratio_.sum()),
                "texture modes": aam.texture_model_.n_modes_,
                "texture variance kept": float(aam.texture_model_.explained_variance_ratio_.sum()),
                "appearance modes": aam.n_modes_,
                "appearance variance kept": float(aam.explained_variance_ratio_.sum()),
                "texture pixels": aam.texture_model_.frame_.n_pixels,
            })
        rows.append({"speaker": "all (joint shape model)", "frames fitted": self.shape.n_samples_,
                     "shape modes": self.shape.n_modes_,
                     "shape variance kept": float(self.shape.explained_variance_ratio_.sum())})
        rows.append({"speaker": "all (shared motion space)", "frames fitted": self.motion.n_samples_,
                     "shape modes": self.motion.n_modes_,
                     "shape variance kept": float(self.motion.explained_variance_ratio_.sum())})
        return pd.DataFrame(rows).set_index("speaker")

    def save(self, folder: str | os.PathLike) -> Path:
        """Write every model to ``folder`` as netCDF files, with an index ``face_models.json``.

        Parameters
        ----------
        folder : path-like
            The folder (created if missing).

        Returns
        -------
        pathlib.Path
            The index file ``face_models.json``.

        Examples
        --------
        >>> import tempfile
        >>> from dynmodel.face import load_face_models
        >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"]).isel(frame=slice(0, 25))
        >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks))
        >>> index = models.save(tempfile.mkdtemp())
        >>> index.name, load_face_models(index.parent).motion.n_modes_ == models.motion.n_modes_
        ('face_models.json', True)
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        files = {"shape": "shape_model.nc", "motion": "motion_space.nc", "appearance": {}}
        save_model(self.shape, folder / files["shape"])
        save_model(self.motion, folder / files["motion"])
        for spk, aam in self.appearance.items():
            name = f"appearance_{re.sub(r'[^A-Za-z0-9_.-]', '_', spk)}.nc"
            save_model(aam, folder / name)
            files["appearance"][spk] = name
        index = folder / "face_models.json"
        with atomic_path(index) as tmp:
            tmp.write_text(json.dumps({"files": files, "held_out": self.held_out}, indent=1))
        return index


def load_face_models(folder: str | os.PathLike) -> FaceModels:
    """Read the models :meth:`FaceModels.save` wrote.

    Parameters
    ----------
    folder : path-like
        The folder holding ``face_models.json``.

    Returns
    -------
    FaceModels
        The fitted models.

    Examples
    --------
    >>> load_face_models("no_such_folder")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No face models in 'no_such_folder' (no face_models.json).
    """
    folder = Path(folder)
    index = folder / "face_models.json"
    if not index.exists():
        raise FileNotFoundError(f"No face models in {str(folder)!r} (no face_models.json).")
    meta = json.loads(index.read_text())
    files = meta["files"]
    return FaceModels(shape=load_model(folder / files["shape"]), motion=load_model(folder / files["motion"]),
                      appearance={spk: load_model(folder / f) for spk, f in files["appearance"].items()},
                      held_out=meta.get("held_out", ""))


def hold_out(landmarks: xr.Dataset, every: int = 5, offset: int = 0) -> tuple[xr.Dataset, np.ndarray]:
    """Mark every ``every``-th frame (from ``offset``) as missing, for fitting without it.

    Parameters
    ----------
    landmarks : xarray.Dataset
        A landmarks dataset.
    every : int
        Hold out one frame in this many (at least 2).
    offset : int
        The first frame held out.

    Returns
    -------
    train : xarray.Dataset
        The landmarks with the held-out frames NaN and invalid.
    held : numpy.ndarray
        ``(sequence, frame)`` boolean mask of the held-out (formerly valid) frames.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> train, held = hold_out(load_grid_landmarks(["lbbc2a"]), every=5)
    >>> int(held.sum()), train.attrs["held_out"]
    (15, 'every 5th frame from frame 0 (15 frames)')
    """
    every = check_int("every", every, low=2)
    ok = C.valid_mask(landmarks)
    held = ok & ((np.arange(ok.shape[1]) - offset) % every == 0)[None, :]
    train = landmarks.copy()
    train["landmarks"] = landmarks["landmarks"].where(~xr.DataArray(held, dims=(D.SEQUENCE, D.FRAME)))
    train[D.VALID] = landmarks[D.VALID] & ~xr.DataArray(held, dims=(D.SEQUENCE, D.FRAME))
    train.attrs["held_out"] = f"every {every}th frame from frame {offset} ({int(held.sum())} frames)"
    return train, held


def fit_face_models(landmarks: xr.Dataset, videos: Mapping | None = None, shape_variance: float = 0.95,
                    texture_variance: float = 0.99, appearance_variance: float = 0.98,
                    motion_variance: float = 0.95, hold_out_every: int | None = None,
                    progress: bool = True, texture_scale: float | None = None) -> FaceModels:
    """Fit the joint shape model, the shared motion space and one appearance model per speaker.

    Parameters
    ----------
    landmarks : xarray.Dataset
        Landmarks of every sequence; speakers from the ``speaker`` coordinate.
    videos : mapping, optional
        Sequence name -> video path or frames; default each sequence's ``source``.
    shape_variance, texture_variance, appearance_variance, motion_variance : float
        Fractions of variance kept by each model.
    hold_out_every : int, optional
        Leave every n-th frame out of every fit (to measure reconstruction on unseen frames).
    progress : bool
        Show a progress bar over the speakers' appearance models.
    texture_scale : float, optional
        Texture resolution relative to the faces in the video (default 1: the video's own). An HD
        face has hundreds of thousands of texture pixels; 0.25-0.5 fits much faster and changes
        only the resolution of the texture change the real-frame renderer adds. Recorded in each
        appearance model's parameters (``texture_scale``).

    Returns
    -------
    FaceModels
        The joint shape model, the motion space and one appearance model per speaker.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> ds = load_grid_landmarks(["lbbc2a"])
    >>> full = fit_face_models(ds, progress=False).appearance["lbbc2a"]
    >>> half = fit_face_models(ds, progress=False, texture_scale=0.5).appearance["lbbc2a"]
    >>> half.texture_scale, round(half.texture_model_.frame_.n_pixels / full.texture_model_.frame_.n_pixels, 1)
    (0.5, 0.3)
    """
    C.check_landmarks_ds(landmarks)
    held = ""
    if hold_out_every is not None:
        landmarks, _ = hold_out(landmarks, hold_out_every)
        held = landmarks.attrs["held_out"]
    shape = ShapeModel(variance=shape_variance).fit(landmarks)
    motion = MotionSpace(variance=motion_variance).fit(landmarks)
    speakers = [str(s) for s in landmarks[D.SPEAKER].values]
    appearance = {}
    from tqdm.auto import tqdm

    for spk in tqdm(sorted(set(speakers)), desc="appearance models", unit="speaker", disable=not progress,
                    leave=False):
        sel = landmarks.isel({D.SEQUENCE: [k for k, s in enumerate(speakers) if s == spk]})
        appearance[spk] = AppearanceModel(variance=appearance_variance, shape_variance=shape_variance,
                                          texture_variance=texture_variance,
                                          texture_scale=texture_scale).fit(sel, videos)
    return FaceModels(shape=shape, motion=motion, appearance=appearance, held_out=held)


def project(models: FaceModels, landmarks: xr.Dataset, videos: Mapping | None = None,
            space: str = "motion") -> xr.Dataset:
    """Every frame of every sequence into one face space: a trajectories dataset.

    Parameters
    ----------
    models : FaceModels
    landmarks : xarray.Dataset
    videos : mapping, optional
        Needed for ``space="appearance"`` (default: each sequence's ``source``).
    space : {"motion", "shape", "appearance"}
        ``"motion"`` (default): the shared motion space, comparable across speakers.
        ``"shape"``: the joint shape model. ``"appearance"``: each sequence in its speaker's own
        appearance model; speakers with fewer modes than the most are padded with 0 (the mean),
        and ``attrs["n_modes_per_speaker"]`` says how many each really has.

    Returns
    -------
    xarray.Dataset
        A ``trajectories`` dataset (``attrs["space"]`` says which), with the model's provenance.

    Examples
    --------
    >>> from dynmodel.face import FaceModels, ShapeModel, MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"]).isel(frame=slice(0, 25))
    >>> models = FaceModels(shape=ShapeModel().fit(landmarks), motion=MotionSpace().fit(landmarks))
    >>> project(models, landmarks, space="motion").attrs["space"]
    'motion'
    """
    check_option("space", space, SPACES)
    if space == "shape":
        return models.shape.transform(landmarks)
    if space == "motion":
        return models.motion.transform(landmarks)
    speakers = [str(s) for s in landmarks[D.SPEAKER].values]
    missing = sorted(set(speakers) - set(models.appearance))
    if missing:
        raise ValueError(f"no appearance model for speakers {missing}; the models have {sorted(models.appearance)}.")
    n_max = max(models.appearance[s].n_modes_ for s in set(speakers))
    parts = []
    for k, spk in enumerate(speakers):
        t = models.appearance[spk].transform(landmarks.isel({D.SEQUENCE: [k]}), videos)
        if t.sizes[D.MODE] < n_max:
            t = t.pad({D.MODE: (0, n_max - t.sizes[D.MODE])}, constant_values=0.0)
            t["trajectory"] = t["trajectory"].where(t[D.VALID])
            t = t.assign_coords({D.MODE: np.arange(1, n_max + 1)})
        parts.append(t)
    out = xr.concat(parts, dim=D.SEQUENCE, data_vars="minimal", coords="minimal", compat="override",
                    join="outer")
    out[D.VALID] = out[D.VALID].fillna(False).astype(bool)
    out[D.N_FRAMES] = out[D.N_FRAMES].astype(np.int64)
    out.attrs = {**parts[0].attrs, "n_modes_per_speaker": json.dumps(
        {s: models.appearance[s].n_modes_ for s in sorted(set(speakers))})}
    return out
