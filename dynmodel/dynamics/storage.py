"""A fitted :class:`~dynmodel.dynamics.model.DynamicsModel` to and from netCDF (never a pickle).

The generic model codec of :mod:`dynmodel.io.models` (the one every dynmodel model uses) with
the kind fixed to ``dynamics_model`` (layout: ``data_schema/dynamics_model.toml``); files go
through :mod:`dynmodel.io.store` (atomic, schema-checked on write and read).

Examples
--------
>>> import tempfile, pathlib
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> from dynmodel.dynamics import DynamicsModel
>>> aligned, _ = simulate_aligned(n_sequences=6, seed=3)
>>> model = DynamicsModel(n_modes=2).fit(aligned)
>>> path = save_model(model, pathlib.Path(tempfile.mkdtemp()) / "dynamics.nc")
>>> again = load_model(path)
>>> bool((again.transform(aligned) == model.transform(aligned)).all())
True
"""

from __future__ import annotations

import os
from pathlib import Path

import xarray as xr

from .._validation import check_type
from ..io import models
from .model import DynamicsModel

__all__ = ["model_to_dataset", "model_from_dataset", "save_model", "load_model"]

KIND = "dynamics_model"


def model_to_dataset(model: DynamicsModel) -> xr.Dataset:
    """Everything a fitted dynamics model needs, as a ``dynamics_model`` dataset.

    Parameters
    ----------
    model : DynamicsModel
        A fitted model.

    Returns
    -------
    xarray.Dataset
        Valid against ``data_schema/dynamics_model.toml``.

    Examples
    --------
    See the module's example.
    """
    check_type("model", model, DynamicsModel)
    return models.model_to_dataset(model)


def model_from_dataset(ds: xr.Dataset) -> DynamicsModel:
    """Rebuild a fitted model from :func:`model_to_dataset`'s output.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``dynamics_model`` dataset.

    Returns
    -------
    DynamicsModel

    Examples
    --------
    See the module's example.
    """
    return models.model_from_dataset(ds, kind=KIND)


def save_model(model: DynamicsModel, path: str | os.PathLike) -> Path:
    """Write a fitted model to a netCDF file (atomic, schema-checked).

    Parameters
    ----------
    model : DynamicsModel
        A fitted model.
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
    check_type("model", model, DynamicsModel)
    return models.save_model(model, path)


def load_model(path: str | os.PathLike) -> DynamicsModel:
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : path-like
        A ``.nc`` file holding a ``dynamics_model``.

    Returns
    -------
    DynamicsModel

    Examples
    --------
    See the module's example.
    """
    return models.load_model(path, kind=KIND)
