"""Face models to and from netCDF: the generic model codec of :mod:`dynmodel.io.models`.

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

import os
from pathlib import Path

import xarray as xr

from ..io import models

__all__ = ["save_model", "load_model", "model_to_dataset", "model_from_dataset", "FACE_KINDS"]

#: the kinds of face model (schemas in ``data_schema/``)
FACE_KINDS = ("shape_model", "texture_model", "appearance_model", "motion_space")


def _check_face_model(model) -> None:
    kind = models.model_kind(model)
    if kind not in FACE_KINDS:
        raise TypeError(f"'model' must be a face model (ShapeModel, TextureModel, AppearanceModel, "
                        f"MotionSpace), got {type(model).__name__}.")


def model_to_dataset(model) -> xr.Dataset:
    """The netCDF-ready dataset of a fitted face model.

    Parameters
    ----------
    model : ShapeModel, TextureModel, AppearanceModel or MotionSpace
        A fitted face model.

    Returns
    -------
    xarray.Dataset
        Valid against the schema of the model's kind.

    Examples
    --------
    See the module's example.
    """
    _check_face_model(model)
    return models.model_to_dataset(model)


def model_from_dataset(ds: xr.Dataset):
    """A fitted face model from the dataset :func:`model_to_dataset` made.

    Parameters
    ----------
    ds : xarray.Dataset
        A face model dataset.

    Returns
    -------
    ShapeModel, TextureModel, AppearanceModel or MotionSpace

    Examples
    --------
    See the module's example.
    """
    model = models.model_from_dataset(ds)
    _check_face_model(model)
    return model


def save_model(model, path: str | os.PathLike) -> Path:
    """Write a fitted face model to a netCDF file (``.nc``), atomically and schema-checked.

    Parameters
    ----------
    model : ShapeModel, TextureModel, AppearanceModel or MotionSpace
        A fitted face model.
    path : path-like
        Destination ending in ``.nc``.

    Returns
    -------
    pathlib.Path
        The path written.

    Examples
    --------
    See the module's example.
    """
    _check_face_model(model)
    return models.save_model(model, path)


def load_model(path: str | os.PathLike):
    """Read a face model written by :func:`save_model` (its kind is read from the file).

    Parameters
    ----------
    path : path-like
        A ``.nc`` file holding a face model.

    Returns
    -------
    ShapeModel, TextureModel, AppearanceModel or MotionSpace

    Examples
    --------
    See the module's example.
    """
    from ..io import store

    ds = store.open_dataset(path)
    kind = ds.attrs.get(store.KIND_ATTR)
    if kind not in FACE_KINDS:
        raise ValueError(f"{str(path)!r} holds a {kind!r} dataset, not a face model "
                         f"(one of {', '.join(FACE_KINDS)}).")
    return models.model_from_dataset(ds, kind)
