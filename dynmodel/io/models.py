"""Every fitted model to and from netCDF, by one generic codec (never a pickle).

A model is a scikit-learn estimator: its hyperparameters are ``get_params()`` and what ``fit``
learned are its attributes ending in ``_``. :func:`model_to_dataset` writes exactly those:

- an ``xarray.DataArray`` attribute ``components_`` becomes the variable ``components`` (its dims
  and coordinates kept);
- a numpy array becomes a variable (dims from the model's ``_array_dims``, else ``<name>_dim<i>``);
- a number, text, list, tuple or dict becomes JSON text in the attribute ``fitted.<name>``;
- a fitted sub-model (e.g. an appearance model's ``shape_model_``) is written the same way with
  every name prefixed (``shape_components``, dim ``shape_mode``, ...);
- an attribute no codec knows (a model's ``_fitted_codecs``) is first turned into the above.

The attribute ``fitted`` lists how each attribute was stored, so :func:`model_from_dataset`
rebuilds the model without knowing its class's fields; the model's ``_restore_cache`` (if any)
then recomputes what it derives from them. Each model kind has a schema
(``data_schema/<kind>.toml``) checked on every save and load (through :mod:`dynmodel.io.store`),
and the file records the model's class, hyperparameters and provenance.

Examples
--------
>>> import tempfile, pathlib
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> from dynmodel.dynamics import DynamicsModel
>>> aligned, _ = simulate_aligned(n_sequences=6, seed=3)
>>> model = DynamicsModel(n_modes=2).fit(aligned)
>>> path = save_model(model, pathlib.Path(tempfile.mkdtemp()) / "dynamics.nc")
>>> again = load_model(path)
>>> type(again).__name__, bool((again.transform(aligned) == model.transform(aligned)).all())
('DynamicsModel', True)
"""

from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from . import store

__all__ = ["MODEL_KINDS", "model_kind", "provenance", "model_to_dataset", "model_from_dataset",
           "save_model", "load_model"]

#: model kind (its schema in ``data_schema/``) -> the class, as ``module:Class``. Only these
#: classes are ever rebuilt from a file (a file cannot make dynmodel import anything else).
MODEL_KINDS = {
    "shape_model": "dynmodel.face.shape:ShapeModel",
    "texture_model": "dynmodel.face.texture:TextureModel",
    "appearance_model": "dynmodel.face.appearance:AppearanceModel",
    "motion_space": "dynmodel.face.motion:MotionSpace",
    "dynamics_model": "dynmodel.dynamics.model:DynamicsModel",
}

_FITTED = "fitted"          # attribute: JSON {attribute name: how it is stored}
_JSON_PREFIX = "fitted."    # attributes holding JSON values of fitted attributes


def _class_of(kind: str):
    module, name = MODEL_KINDS[kind].split(":")
    return getattr(importlib.import_module(module), name)


def model_kind(model) -> str:
    """The kind (schema name) of a model instance, or a ``TypeError`` listing the kinds.

    Examples
    --------
    >>> from dynmodel.face import ShapeModel
    >>> model_kind(ShapeModel())
    'shape_model'
    """
    for kind, path in MODEL_KINDS.items():
        module, name = path.split(":")
        if type(model).__module__ == module and type(model).__name__ == name:
            return kind
    raise TypeError(f"'model' must be a dynmodel model ({', '.join(p.split(':')[1] for p in MODEL_KINDS.values())}), "
                    f"got {type(model).__name__}.")


def _check_fitted(model, what: str) -> None:
    from sklearn.utils.validation import check_is_fitted

    check_is_fitted(model, msg=f"This {type(model).__name__} is not fitted yet: call 'fit' before '{what}'.")


def _jsonable(value):
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise TypeError(f"cannot store a {type(value).__name__} as JSON")


def provenance(model, **extra) -> dict:
    """Attributes that say which model made a result: class, version, hyperparameters (JSON).

    Every model output carries these in its ``attrs``.

    Parameters
    ----------
    model : estimator
        A dynmodel model.
    **extra
        More attributes to add (e.g. ``part="timing"``).

    Returns
    -------
    dict
        ``model`` (``"ShapeModel(n_modes=None, variance=0.95)"``), ``model_class`` (its import
        path), ``model_parameters`` (JSON) and ``dynmodel_version``, plus ``extra``.

    Examples
    --------
    >>> from dynmodel.face import ShapeModel
    >>> provenance(ShapeModel(n_modes=3))["model"]
    'ShapeModel(n_modes=3, variance=0.95)'
    """
    params = model.get_params(deep=False)
    text = ", ".join(f"{k}={v!r}" for k, v in params.items())
    return {"model": f"{type(model).__name__}({text})",
            "model_class": f"{type(model).__module__}.{type(model).__name__}",
            "model_parameters": json.dumps(_jsonable(params)),
            "dynmodel_version": __version__, **extra}


def _fitted_state(model) -> dict:
    state = {k: v for k, v in vars(model).items() if k.endswith("_") and not k.startswith("_")}
    for name, (encode, _) in getattr(model, "_fitted_codecs", {}).items():
        if name in state:
            state.update(encode(state.pop(name)))
    return state


def _encode(model, prefix: str, data: list, attrs: dict, layout: dict) -> None:
    """Add ``model``'s fitted state to ``data`` (DataArrays) and ``attrs``, names prefixed."""
    array_dims = getattr(model, "_array_dims", {})
    for name, value in _fitted_state(model).items():
        base = prefix + name[:-1]
        if isinstance(value, xr.DataArray):
            da = value
            renames = {d: prefix + d for d in da.dims} | {c: prefix + c for c in da.coords}
            da = da.rename({k: v for k, v in renames.items() if k != v}) if prefix else da
            data.append(da.rename(base))
            layout[name] = {"dataarray": sorted(str(c) for c in value.coords)}
        elif isinstance(value, np.ndarray):
            dims = array_dims.get(name, tuple(f"{name[:-1]}_dim{i}" for i in range(value.ndim)))
            data.append(xr.DataArray(value, dims=tuple(prefix + d for d in dims), name=base))
            layout[name] = "array"
        elif hasattr(value, "get_params") and hasattr(value, "fit"):
            sub = {}
            kind = model_kind(value)
            sub_prefix = prefix + name[:-1].removesuffix("_model") + "_"
            attrs[_JSON_PREFIX + prefix + name] = json.dumps(
                {"kind": kind, "prefix": sub_prefix, "parameters": _jsonable(value.get_params(deep=False))})
            _encode(value, sub_prefix, data, attrs, sub)
            layout[name] = {"estimator": sub}
        else:
            try:
                text = json.dumps(_jsonable(value))
            except TypeError as err:
                raise TypeError(f"{type(model).__name__}.{name} ({type(value).__name__}) cannot be saved: "
                                f"add a codec for it to the model's '_fitted_codecs'.") from err
            attrs[_JSON_PREFIX + prefix + name] = text
            layout[name] = "tuple" if isinstance(value, tuple) else "json"


def model_to_dataset(model) -> xr.Dataset:
    """The netCDF-ready dataset of a fitted model: its hyperparameters and everything ``fit`` learned.

    Parameters
    ----------
    model : estimator
        A fitted dynmodel model (face models, motion space, dynamics model).

    Returns
    -------
    xarray.Dataset
        Valid against the schema of the model's kind (``data_schema/<kind>.toml``).

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> from dynmodel.face import ShapeModel
    >>> ds = model_to_dataset(ShapeModel(n_modes=2).fit(load_grid_landmarks(["lbbc2a"])))
    >>> ds["components"].dims, ds.attrs["model_class"]
    (('mode', 'landmark', 'axis'), 'dynmodel.face.shape.ShapeModel')
    """
    kind = model_kind(model)
    _check_fitted(model, "model_to_dataset")
    data, attrs, layout = [], {}, {}
    _encode(model, "", data, attrs, layout)
    try:
        ds = xr.merge(data, join="exact", compat="equals", combine_attrs="drop")
    except ValueError as err:
        raise ValueError(f"the fitted attributes of this {type(model).__name__} disagree on a coordinate "
                         f"and cannot share one file: {err}") from err
    ds.attrs.update(provenance(model))
    ds.attrs.update(attrs)
    ds.attrs[_FITTED] = json.dumps(layout, sort_keys=True)
    ds.attrs[store.KIND_ATTR] = kind
    from ..schema import load_schema, validate

    spec = load_schema(kind)
    declared = {*spec.get("coords", {}), *spec.get("variables", {}), *spec.get("attrs", {})}
    undeclared = sorted({str(n) for n in ds.variables} - declared) + sorted(
        a for a in ds.attrs if a.startswith(_JSON_PREFIX) and a not in declared)
    if undeclared:
        raise ValueError(f"{type(model).__name__} has fitted attributes that data_schema/{kind}.toml does not "
                         f"declare: {undeclared}; add them to the schema so that every file is described.")
    return validate(ds, kind)


def _decode(cls, params: dict, ds: xr.Dataset, prefix: str, layout: dict):
    model = cls(**params)
    codecs = getattr(cls, "_fitted_codecs", {})
    state = {}
    for name, how in layout.items():
        base = prefix + name[:-1]
        if isinstance(how, dict) and "dataarray" in how:
            da = ds[base]
            keep = {prefix + c for c in how["dataarray"]}
            da = da.drop_vars([c for c in da.coords if c not in keep])
            if prefix:
                da = da.rename({k: k[len(prefix):] for k in [*da.dims, *da.coords] if k.startswith(prefix)})
            da = da.copy()
            da.name = None
            state[name] = da
        elif how == "array":
            state[name] = ds[base].values.copy()
        elif isinstance(how, dict):  # a fitted sub-model
            info = json.loads(ds.attrs[_JSON_PREFIX + prefix + name])
            state[name] = _decode(_class_of(info["kind"]), info["parameters"], ds, info["prefix"], how["estimator"])
        else:
            value = json.loads(ds.attrs[_JSON_PREFIX + prefix + name])
            state[name] = tuple(value) if how == "tuple" else value
    for name, (_, decode) in codecs.items():
        state.update(decode(state))
    for name, value in state.items():
        setattr(model, name, value)
    restore = getattr(model, "_restore_cache", None)
    if restore is not None:
        restore()
    return model


def model_from_dataset(ds: xr.Dataset, kind: str | None = None):
    """Rebuild a fitted model from the dataset :func:`model_to_dataset` made.

    Parameters
    ----------
    ds : xarray.Dataset
        A model dataset (its kind is read from the ``dynmodel_kind`` attribute).
    kind : str, optional
        The kind expected (``"shape_model"``, ``"dynamics_model"``, ...); a file of another kind is
        refused.

    Returns
    -------
    estimator
        A fitted model whose outputs equal those of the one saved.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> from dynmodel.face import ShapeModel
    >>> model = ShapeModel(n_modes=2).fit(load_grid_landmarks(["lbbc2a"]))
    >>> model_from_dataset(model_to_dataset(model)).n_modes_
    2
    """
    from .._validation import check_option, check_type
    from ..schema import validate

    check_type("ds", ds, xr.Dataset)
    found = ds.attrs.get(store.KIND_ATTR)
    if found not in MODEL_KINDS:
        raise ValueError(f"Invalid value for 'ds': not a dynmodel model (its {store.KIND_ATTR!r} attribute is "
                         f"{found!r}; model kinds are {', '.join(MODEL_KINDS)}).")
    if kind is not None:
        check_option("kind", kind, MODEL_KINDS)
        if found != kind:
            raise ValueError(f"Invalid value for 'ds': it holds a {found!r}, expected a {kind!r}.")
    validate(ds, found)
    cls = _class_of(found)
    return _decode(cls, json.loads(ds.attrs["model_parameters"]), ds, "", json.loads(ds.attrs[_FITTED]))


def save_model(model, path: str | os.PathLike) -> Path:
    """Write a fitted model to a netCDF file (``.nc``), atomically and schema-checked.

    Parameters
    ----------
    model : estimator
        A fitted dynmodel model.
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
    ds = model_to_dataset(model)
    return store.save_dataset(ds, path, kind=ds.attrs[store.KIND_ATTR])


def load_model(path: str | os.PathLike, kind: str | None = None):
    """Read a model written by :func:`save_model` (its class is read from the file).

    Parameters
    ----------
    path : path-like
        A ``.nc`` file written by :func:`save_model`.
    kind : str, optional
        The kind expected; a file holding another kind of model is refused.

    Returns
    -------
    estimator
        The fitted model.

    Examples
    --------
    See the module's example.
    """
    from ..schema import SchemaError

    try:
        ds = store.open_dataset(path, kind=kind)
    except SchemaError as err:
        if any(_FITTED in p for p in err.problems) and err.kind in MODEL_KINDS:
            raise ValueError(f"{str(path)!r} is a {err.kind!r} written by an older dynmodel (before one codec "
                             f"stored every model); it cannot be read: fit the model again and save it.") from err
        raise
    found = ds.attrs.get(store.KIND_ATTR)
    if found not in MODEL_KINDS:
        raise ValueError(f"{str(path)!r} holds a {found!r} dataset, not a dynmodel model "
                         f"(one of {', '.join(MODEL_KINDS)}).")
    return model_from_dataset(ds, kind)
