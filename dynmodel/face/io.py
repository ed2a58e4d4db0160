"""Face models to and from netCDF (through :mod:`dynmodel.io.store`; never pickles).

Each model kind has a schema in ``data_schema/`` (``shape_model``, ``texture_model``,
``appearance_model``, ``motion_space``), checked on every save and load. A loaded model gives
exactly the output of the one that was saved.

Examples
--------
>>> import tempfile, pathlib
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import ShapeModel, io
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> model = ShapeModel().fit(ds)
>>> path = io.save_model(model, pathlib.Path(tempfile.mkdtemp()) / "shape.nc")
>>> again = io.load_model(path)
>>> bool((again.transform(ds)["trajectory"] == model.transform(ds)["trajectory"]).all())
True
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import xarray as xr

from .. import _dims as D
from ..io import store
from .appearance import AppearanceModel
from .motion import MotionSpace
from .shape import ShapeModel
from .texture import CHANNEL, PIXEL, TextureModel
from .warp import frame_from_points

__all__ = ["save_model", "load_model", "model_to_dataset", "model_from_dataset"]

_KINDS = {ShapeModel: "shape_model", TextureModel: "texture_model",
          AppearanceModel: "appearance_model", MotionSpace: "motion_space"}


def _modes(n: int) -> np.ndarray:
    return np.arange(1, n + 1)


def _params_attr(model) -> str:
    return json.dumps(model.get_params())


def _shape_vars(m: ShapeModel, prefix: str, mode_dim: str) -> tuple[dict, dict, dict]:
    data = {
        f"{prefix}mean": ((D.LANDMARK, D.AXIS), m.mean_.values),
        f"{prefix}reference": ((D.LANDMARK, D.AXIS), m.reference_.values),
        f"{prefix}components": ((mode_dim, D.LANDMARK, D.AXIS), m.components_.values),
        f"{prefix}explained_variance": ((mode_dim,), m.explained_variance_.values),
        f"{prefix}explained_variance_ratio": ((mode_dim,), m.explained_variance_ratio_.values),
    }
    coords = {mode_dim: _modes(m.n_modes_), D.LANDMARK_NAME: (D.LANDMARK, m.landmark_names_),
              D.REGION: (D.LANDMARK, m.regions_), D.AXIS: ["x", "y"]}
    attrs = {f"{prefix}parameters": _params_attr(m), f"{prefix}n_samples": m.n_samples_,
             f"{prefix}total_variance": m.total_variance_, f"{prefix}mean_scale": m.mean_scale_,
             "scheme": m.scheme_}
    return data, coords, attrs


def _shape_from(ds: xr.Dataset, prefix: str) -> ShapeModel:
    m = ShapeModel(**json.loads(ds.attrs[f"{prefix}parameters"]))
    mode_dim = ds[f"{prefix}components"].dims[0]
    modes = _modes(ds.sizes[mode_dim])
    m.mean_ = xr.DataArray(ds[f"{prefix}mean"].values, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
    m.reference_ = xr.DataArray(ds[f"{prefix}reference"].values, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
    m.components_ = xr.DataArray(ds[f"{prefix}components"].values, dims=(D.MODE, D.LANDMARK, D.AXIS),
                                 coords={D.MODE: modes, D.AXIS: ["x", "y"]})
    for name in ("explained_variance", "explained_variance_ratio"):
        setattr(m, name + "_", xr.DataArray(ds[f"{prefix}{name}"].values, dims=D.MODE, coords={D.MODE: modes}))
    m.n_modes_ = int(len(modes))
    m.n_samples_ = int(ds.attrs[f"{prefix}n_samples"])
    m.total_variance_ = float(ds.attrs[f"{prefix}total_variance"])
    m.mean_scale_ = float(ds.attrs[f"{prefix}mean_scale"])
    m.landmark_names_ = [str(v) for v in ds[D.LANDMARK_NAME].values]
    m.regions_ = [str(v) for v in ds[D.REGION].values]
    m.scheme_ = str(ds.attrs.get("scheme", ""))
    return m


def _texture_vars(m: TextureModel, prefix: str, mode_dim: str) -> tuple[dict, dict, dict]:
    data = {
        f"{prefix}mean": ((PIXEL, CHANNEL), m.mean_.values),
        f"{prefix}components": ((mode_dim, PIXEL, CHANNEL), m.components_.values),
        f"{prefix}explained_variance": ((mode_dim,), m.explained_variance_.values),
        f"{prefix}explained_variance_ratio": ((mode_dim,), m.explained_variance_ratio_.values),
        "reference_shape": ((D.LANDMARK, D.AXIS), m.frame_.shape),
        "triangles": (("triangle", "vertex"), m.frame_.triangles.astype(np.int32)),
    }
    coords = {mode_dim: _modes(m.n_modes_), CHANNEL: list(m.mean_[CHANNEL].values),
              D.LANDMARK_NAME: (D.LANDMARK, m.landmark_names_), D.AXIS: ["x", "y"]}
    attrs = {f"{prefix}parameters": _params_attr(m), f"{prefix}n_samples": m.n_samples_,
             f"{prefix}total_variance": m.total_variance_, "frame_pad": m.frame_.pad}
    return data, coords, attrs


def _texture_from(ds: xr.Dataset, prefix: str) -> TextureModel:
    m = TextureModel(**json.loads(ds.attrs[f"{prefix}parameters"]))
    mode_dim = ds[f"{prefix}components"].dims[0]
    modes = _modes(ds.sizes[mode_dim])
    channels = [str(c) for c in ds[CHANNEL].values]
    m.frame_ = frame_from_points(ds["reference_shape"].values, ds["triangles"].values, int(ds.attrs["frame_pad"]))
    m.mean_ = xr.DataArray(ds[f"{prefix}mean"].values, dims=(PIXEL, CHANNEL), coords={CHANNEL: channels})
    m.components_ = xr.DataArray(ds[f"{prefix}components"].values, dims=(D.MODE, PIXEL, CHANNEL),
                                 coords={D.MODE: modes, CHANNEL: channels})
    for name in ("explained_variance", "explained_variance_ratio"):
        setattr(m, name + "_", xr.DataArray(ds[f"{prefix}{name}"].values, dims=D.MODE, coords={D.MODE: modes}))
    m.n_modes_ = int(len(modes))
    m.n_samples_ = int(ds.attrs[f"{prefix}n_samples"])
    m.total_variance_ = float(ds.attrs[f"{prefix}total_variance"])
    m.landmark_names_ = [str(v) for v in ds[D.LANDMARK_NAME].values]
    m._cache()
    return m


def model_to_dataset(model) -> xr.Dataset:
    """The netCDF-ready dataset of a fitted face model."""
    kind = _KINDS.get(type(model))
    if kind is None:
        raise TypeError(f"'model' must be one of {[c.__name__ for c in _KINDS]}, got {type(model).__name__}.")
    if not hasattr(model, "n_modes_"):
        raise ValueError(f"Invalid value for 'model': this {type(model).__name__} is not fitted; call 'fit' first.")
    if isinstance(model, ShapeModel):
        data, coords, attrs = _shape_vars(model, "", D.MODE)
    elif isinstance(model, TextureModel):
        data, coords, attrs = _texture_vars(model, "", D.MODE)
    elif isinstance(model, MotionSpace):
        data = {
            "mean": ((D.LANDMARK, D.AXIS), model.mean_.values),
            "speaker_means": ((D.SPEAKER, D.LANDMARK, D.AXIS), model.speaker_means_.values),
            "components": ((D.MODE, D.LANDMARK, D.AXIS), model.components_.values),
            "explained_variance": ((D.MODE,), model.explained_variance_.values),
            "explained_variance_ratio": ((D.MODE,), model.explained_variance_ratio_.values),
        }
        coords = {D.MODE: _modes(model.n_modes_), D.SPEAKER: model.speakers_, D.AXIS: ["x", "y"],
                  D.LANDMARK_NAME: (D.LANDMARK, model.landmark_names_), D.REGION: (D.LANDMARK, model.regions_)}
        attrs = {"parameters": _params_attr(model), "n_samples": model.n_samples_,
                 "total_variance": model.total_variance_, "mean_scale": model.mean_scale_, "scheme": model.scheme_}
    else:
        data, coords, attrs = _shape_vars(model.shape_model_, "shape_", "shape_mode")
        d2, c2, a2 = _texture_vars(model.texture_model_, "texture_", "texture_mode")
        data.update(d2), coords.update(c2), attrs.update(a2)
        data.update({
            "components": ((D.MODE, "parameter"), model.components_.values),
            "explained_variance": ((D.MODE,), model.explained_variance_.values),
            "explained_variance_ratio": ((D.MODE,), model.explained_variance_ratio_.values),
            "background": (("row", "col", "rgb"), model.background_),
            "background_pose": (("pose_parameter",), np.asarray(model.background_pose_, dtype=np.float64)),
        })
        coords[D.MODE] = _modes(model.n_modes_)
        attrs.update({"parameters": _params_attr(model), "weight": model.weight_, "n_samples": model.n_samples_,
                      "total_variance": model.total_variance_})
    attrs["model"] = type(model).__name__
    return xr.Dataset(data, coords=coords, attrs=attrs)


def model_from_dataset(ds: xr.Dataset):
    """A fitted face model from the dataset :func:`model_to_dataset` made."""
    name = ds.attrs.get("model")
    if name == "ShapeModel":
        return _shape_from(ds, "")
    if name == "TextureModel":
        return _texture_from(ds, "")
    if name == "MotionSpace":
        m = MotionSpace(**json.loads(ds.attrs["parameters"]))
        modes = _modes(ds.sizes[D.MODE])
        m.mean_ = xr.DataArray(ds["mean"].values, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
        m.speakers_ = [str(s) for s in ds[D.SPEAKER].values]
        m.speaker_means_ = xr.DataArray(ds["speaker_means"].values, dims=(D.SPEAKER, D.LANDMARK, D.AXIS),
                                        coords={D.SPEAKER: m.speakers_, D.AXIS: ["x", "y"]})
        m.components_ = xr.DataArray(ds["components"].values, dims=(D.MODE, D.LANDMARK, D.AXIS),
                                     coords={D.MODE: modes, D.AXIS: ["x", "y"]})
        for v in ("explained_variance", "explained_variance_ratio"):
            setattr(m, v + "_", xr.DataArray(ds[v].values, dims=D.MODE, coords={D.MODE: modes}))
        m.n_modes_ = int(len(modes))
        m.n_samples_ = int(ds.attrs["n_samples"])
        m.total_variance_ = float(ds.attrs["total_variance"])
        m.mean_scale_ = float(ds.attrs["mean_scale"])
        m.landmark_names_ = [str(v) for v in ds[D.LANDMARK_NAME].values]
        m.regions_ = [str(v) for v in ds[D.REGION].values]
        m.scheme_ = str(ds.attrs.get("scheme", ""))
        return m
    if name == "AppearanceModel":
        m = AppearanceModel(**json.loads(ds.attrs["parameters"]))
        shape_model, texture_model = _shape_from(ds, "shape_"), _texture_from(ds, "texture_")
        m.shape_model_, m.texture_model_ = shape_model, texture_model
        modes = _modes(ds.sizes[D.MODE])
        m.weight_ = float(ds.attrs["weight"])
        m.components_ = xr.DataArray(ds["components"].values, dims=(D.MODE, "parameter"), coords={D.MODE: modes})
        for v in ("explained_variance", "explained_variance_ratio"):
            setattr(m, v + "_", xr.DataArray(ds[v].values, dims=D.MODE, coords={D.MODE: modes}))
        m.total_variance_ = float(ds.attrs["total_variance"])
        m.n_modes_ = int(len(modes))
        m.n_samples_ = int(ds.attrs["n_samples"])
        m.n_shape_modes_ = shape_model.n_modes_
        m.background_ = np.asarray(ds["background"].values, dtype=np.uint8)
        m.background_pose_ = np.asarray(ds["background_pose"].values, dtype=np.float64)
        m.frame_size_ = tuple(int(v) for v in m.background_.shape[:2])
        m._cache()
        return m
    raise ValueError(f"not a dynmodel face model: attribute 'model' is {name!r}, expected one of "
                     f"{[c.__name__ for c in _KINDS]}.")


def save_model(model, path: str | os.PathLike) -> Path:
    """Write a fitted face model to a netCDF file (``.nc``), atomically and schema-checked.

    Parameters
    ----------
    model : ShapeModel, TextureModel, AppearanceModel or MotionSpace
        A fitted face model.
    path : path-like
        The ``.nc`` file to write.

    Returns
    -------
    pathlib.Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dynmodel.face import MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"])
    >>> path = save_model(MotionSpace(n_modes=4).fit(landmarks), pathlib.Path(tempfile.mkdtemp()) / "motion.nc")
    >>> load_model(path).n_modes_
    4
    """
    return store.save_dataset(model_to_dataset(model), path, kind=_KINDS[type(model)])


def load_model(path: str | os.PathLike):
    """Read a face model written by :func:`save_model` (its kind is read from the file).

    Parameters
    ----------
    path : path-like
        The model's netCDF file.

    Returns
    -------
    ShapeModel, TextureModel, AppearanceModel or MotionSpace
        The fitted model, giving exactly the saved one's output.

    Raises
    ------
    ValueError
        When the file holds a dataset that is not a face model.

    Examples
    --------
    >>> load_model("no_such_model.nc")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such dataset: 'no_such_model.nc'.
    """
    ds = store.open_dataset(path)
    kind = ds.attrs.get(store.KIND_ATTR)
    if kind not in _KINDS.values():
        raise ValueError(f"{str(path)!r} holds a {kind!r} dataset, not a face model "
                         f"(one of {sorted(_KINDS.values())}).")
    return model_from_dataset(ds)
