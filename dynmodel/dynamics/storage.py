"""A fitted :class:`~dynmodel.dynamics.model.DynamicsModel` to and from netCDF (never a pickle).

The layout is ``data_schema/dynamics_model.toml``; files go through :mod:`dynmodel.io.store`
(atomic, schema-checked on write and read).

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

import json

import numpy as np
import xarray as xr

from .. import _dims as D
from ..io import store
from .model import DynamicsModel

__all__ = ["model_to_dataset", "model_from_dataset", "save_model", "load_model"]

KIND = "dynamics_model"


def model_to_dataset(model: DynamicsModel) -> xr.Dataset:
    """Everything a fitted model needs, as a ``dynamics_model`` dataset.

    Parameters
    ----------
    model : DynamicsModel
        A fitted model.

    Returns
    -------
    xarray.Dataset
        Components, explained variance, means and parameters (the layout of
        ``data_schema/dynamics_model.toml``).

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel(n_modes=2).fit(aligned)
    >>> ds = model_to_dataset(model)
    >>> ds.sizes["dynamics_mode"]
    2
    """
    model._check_fitted("model_to_dataset")
    coords = {D.DYNAMICS_MODE: model.components_[D.DYNAMICS_MODE].values, D.MODE: model._coords[D.MODE]}
    if D.TIME in model._coords:
        coords[D.TIME] = model._coords[D.TIME]
    ds = xr.Dataset(
        {
            "components": ((D.DYNAMICS_MODE, "feature"), model.components_.values),
            "explained_variance": ((D.DYNAMICS_MODE,), model.explained_variance_.values),
            "explained_variance_ratio": ((D.DYNAMICS_MODE,), model.explained_variance_ratio_.values),
            "timing_share": ((D.DYNAMICS_MODE,), model.timing_share_.values),
            "mean_amplitude": ((D.REF_FRAME, D.MODE), model._mean_amplitude),
            "mean_log_rate": ((D.REF_FRAME,), np.append(model._mean_log_rate, np.nan)),
            "mean_time_map": ((D.REF_FRAME,), model.mean_time_map_.values),
            "interval_weight": ((D.REF_FRAME,), np.append(model._sqrt_wi, np.nan)),
            "frame_weight": ((D.REF_FRAME,), model._sqrt_wf),
            "feature_mean": (("feature",), model._feature_mean),
        },
        coords=coords,
        attrs={
            "model": "dynmodel.dynamics.DynamicsModel",
            "n_modes": "" if model.n_modes is None else str(int(model.n_modes)),
            "variance": float(model.variance),
            "part": model.part,
            "timing_weight": float(model.timing_weight),
            "timing_scale": float(model.block_scale_["timing"]),
            "amplitude_scale": float(model.block_scale_["amplitude"]),
            "timing_total_variance": float(model.total_variance_["timing"]),
            "amplitude_total_variance": float(model.total_variance_["amplitude"]),
            "mean_start": float(model._mean_start),
            "min_rate": "" if model.min_rate is None else float(model.min_rate),
            "mean_speed_change": float(model.mean_speed_change_),
            "n_timing_features": int(model._n_timing),
            "n_sequences": int(model.n_sequences_),
            "sequences": json.dumps(model.sequences_),
            "fps": float(model.fps_),
            "reference": model.reference_,
        },
    )
    return ds


def model_from_dataset(ds: xr.Dataset) -> DynamicsModel:
    """Rebuild a fitted model from :func:`model_to_dataset`'s output.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``dynamics_model`` dataset (checked against its schema).

    Returns
    -------
    DynamicsModel
        The fitted model.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel(n_modes=2).fit(aligned)
    >>> import tempfile, pathlib
    >>> from dynmodel.io.store import open_dataset
    >>> path = save_model(model, pathlib.Path(tempfile.mkdtemp()) / "dynamics.nc")
    >>> again = model_from_dataset(open_dataset(path, kind="dynamics_model"))
    >>> bool((again.transform(aligned) == model.transform(aligned)).all())
    True
    """
    from ..schema import validate

    validate(ds, KIND)
    a = ds.attrs
    model = DynamicsModel(n_modes=int(a["n_modes"]) if str(a["n_modes"]) else None, variance=float(a["variance"]),
                          part=str(a["part"]), timing_weight=float(a["timing_weight"]),
                          min_rate=None if str(a["min_rate"]) == "" else float(a["min_rate"]))
    modes = ds[D.DYNAMICS_MODE].values
    model.components_ = xr.DataArray(ds["components"].values, dims=(D.DYNAMICS_MODE, "feature"),
                                     coords={D.DYNAMICS_MODE: modes})
    for name in ("explained_variance", "explained_variance_ratio", "timing_share"):
        setattr(model, name + "_", xr.DataArray(ds[name].values, dims=D.DYNAMICS_MODE, coords={D.DYNAMICS_MODE: modes}))
    model.n_modes_ = len(modes)
    model.n_sequences_ = int(a["n_sequences"])
    model.block_scale_ = {"timing": float(a["timing_scale"]), "amplitude": float(a["amplitude_scale"])}
    model.total_variance_ = {"timing": float(a["timing_total_variance"]), "amplitude": float(a["amplitude_total_variance"])}
    model._mean_amplitude = ds["mean_amplitude"].values
    model._mean_log_rate = ds["mean_log_rate"].values[:-1]
    model._sqrt_wi = ds["interval_weight"].values[:-1]
    model._sqrt_wf = ds["frame_weight"].values
    model._mean_start = float(a["mean_start"])
    model._feature_mean = ds["feature_mean"].values
    model.mean_speed_change_ = float(a["mean_speed_change"])
    model._n_timing = int(a["n_timing_features"])
    model._n_ref, model._n_face_modes = model._mean_amplitude.shape
    coords = {D.MODE: ds[D.MODE].values}
    if D.TIME in ds.coords:
        coords[D.TIME] = (D.REF_FRAME, ds[D.TIME].values)
    model._coords = coords
    model.mean_amplitude_ = xr.DataArray(model._mean_amplitude, dims=(D.REF_FRAME, D.MODE), coords=coords)
    tcoords = {k: v for k, v in coords.items() if k != D.MODE}
    model.mean_log_rate_ = xr.DataArray(ds["mean_log_rate"].values, dims=D.REF_FRAME, coords=tcoords)
    model.mean_time_map_ = xr.DataArray(ds["mean_time_map"].values, dims=D.REF_FRAME, coords=tcoords)
    model.fps_ = float(a["fps"])
    model.reference_ = str(a["reference"])
    model.sequences_ = json.loads(a["sequences"])
    return model


def save_model(model: DynamicsModel, path) -> "Path":  # noqa: F821
    """Write a fitted model to a netCDF file (atomic, schema-checked).

    Parameters
    ----------
    model : DynamicsModel
        A fitted model.
    path : path-like
        The ``.nc`` file to write.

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
    >>> model = DynamicsModel(n_modes=2).fit(aligned)
    >>> path = save_model(model, pathlib.Path(tempfile.mkdtemp()) / "dynamics.nc")
    >>> load_model(path).n_modes_
    2
    """
    return store.save_dataset(model_to_dataset(model), path, kind=KIND)


def load_model(path) -> DynamicsModel:
    """Read a model written by :func:`save_model`.

    Parameters
    ----------
    path : path-like
        The model's netCDF file.

    Returns
    -------
    DynamicsModel
        The fitted model (its transform gives the same scores as the saved one's).

    Examples
    --------
    >>> load_model("no_such_model.nc")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such dataset: 'no_such_model.nc'.
    """
    return model_from_dataset(store.open_dataset(path, kind=KIND))
