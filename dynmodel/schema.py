"""Validate datasets against the declarative schemas in ``data_schema/``.

Every reader and writer in :mod:`dynmodel.io.store` calls :func:`validate`; it reports *every*
violation at once, so that a user fixes a file in one go rather than one error at a time.

Examples
--------
>>> import numpy as np, xarray as xr
>>> from dynmodel import schema
>>> ds = xr.Dataset({"trajectory": (("sequence", "frame", "mode"), np.zeros((1, 3, 2)))})
>>> problems = schema.check(ds, "trajectories")
>>> len(problems), problems[0]
(10, "missing coordinate 'sequence' (dims ('sequence',))")
"""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources

import numpy as np
import xarray as xr

from . import _dims as D

__all__ = ["SchemaError", "kinds", "load_schema", "check", "validate"]


class SchemaError(ValueError):
    """A dataset does not match its schema; ``.problems`` lists every violation."""

    def __init__(self, kind: str, problems: list[str], where: str | None = None):
        self.kind = kind
        self.problems = list(problems)
        self.where = where
        head = f"{where}: " if where else ""
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(
            f"{head}not a valid '{kind}' dataset ({len(self.problems)} problem"
            f"{'s' if len(self.problems) != 1 else ''}):\n{lines}"
        )


def _schema_root():
    """The folder of schema files: installed as ``dynmodel._schemas``, or ``data_schema/`` of a
    source checkout (when dynmodel is imported from the checkout rather than site-packages)."""
    try:
        return resources.files("dynmodel._schemas")
    except ModuleNotFoundError:
        from pathlib import Path

        return Path(__file__).resolve().parent.parent / "data_schema"


def kinds() -> list[str]:
    """Names of the dataset kinds that have a schema."""
    return sorted(p.name[:-5] for p in _schema_root().iterdir() if p.name.endswith(".toml"))


@cache
def load_schema(kind: str) -> dict:
    """Return the parsed schema of a dataset kind (see ``data_schema/README.md``)."""
    from ._validation import check_option

    check_option("kind", kind, kinds())
    text = (_schema_root() / f"{kind}.toml").read_text()
    return tomllib.loads(text)


_DTYPE_KINDS = {"float": "fc", "int": "iu", "bool": "b", "str": "OUS"}


def _check_array(name: str, what: str, da: xr.DataArray, spec: dict) -> list[str]:
    out = []
    want_dims = tuple(spec.get("dims", ()))
    if tuple(da.dims) != want_dims:
        out.append(f"{what} '{name}' has dims {tuple(da.dims)}, expected {want_dims}")
    dtype = spec.get("dtype")
    if dtype and da.dtype.kind not in _DTYPE_KINDS[dtype]:
        out.append(f"{what} '{name}' has dtype {da.dtype}, expected {dtype}")
        return out
    # xarray reductions, so that a lazy (dask / Zarr) dataset is checked chunk by chunk and is
    # never loaded whole
    if da.dtype.kind in "fc":
        n_nan = int(da.isnull().sum())
        if spec.get("nan", "forbidden") != "allowed" and n_nan:
            out.append(f"{what} '{name}' has {n_nan} NaN value(s), which this kind does not allow")
        n_inf = int(np.isinf(da).sum())
        if n_inf:
            out.append(f"{what} '{name}' has {n_inf} infinite value(s)")
    if da.dtype.kind in "fciu" and da.size and ("min" in spec or "max" in spec):
        finite = da.where(np.isfinite(da)) if da.dtype.kind in "fc" else da
        low, high = float(finite.min()), float(finite.max())
        if "min" in spec and low < spec["min"]:
            out.append(f"{what} '{name}' has values below {spec['min']} (min {low:g})")
        if "max" in spec and high > spec["max"]:
            out.append(f"{what} '{name}' has values above {spec['max']} (max {high:g})")
    return out


def _check_n_frames_fit(ds: xr.Dataset) -> list[str]:
    if D.N_FRAMES not in ds:
        return []
    frame_dim = D.FRAME if D.FRAME in ds.dims else None
    if frame_dim is None:
        return []
    n = np.asarray(ds[D.N_FRAMES].values)
    size = ds.sizes[frame_dim]
    if (n > size).any():
        return [f"'n_frames' exceeds the {size} frames of the '{frame_dim}' dimension"]
    return []


def _check_valid_matches_finite(ds: xr.Dataset) -> list[str]:
    data_var = next((v for v in ("landmarks", "trajectory") if v in ds), None)
    if data_var is None or D.VALID not in ds:
        return []
    other = [d for d in ds[data_var].dims if d not in (D.SEQUENCE, D.FRAME)]
    finite = np.isfinite(ds[data_var]).all(other)
    bad = ds[D.VALID] & ~finite
    if bool(bad.any()):
        return [f"{int(bad.sum())} frame(s) are marked valid but have NaN in '{data_var}'"]
    if D.N_FRAMES in ds and D.FRAME in ds.dims:
        beyond = ds[D.VALID] & (xr.DataArray(np.arange(ds.sizes[D.FRAME]), dims=D.FRAME) >= ds[D.N_FRAMES])
        if bool(beyond.any()):
            return ["frames beyond 'n_frames' (padding) are marked valid"]
    return []


def _check_increasing_time_map(ds: xr.Dataset) -> list[str]:
    if "time_map" not in ds:
        return []
    tm = np.asarray(ds["time_map"].values, dtype=float)
    out = []
    names = ds[D.SEQUENCE].values if D.SEQUENCE in ds.coords else range(tm.shape[0])
    for name, row in zip(names, tm):
        row = row[np.isfinite(row)]
        if row.size > 1 and not (np.diff(row) > 0).all():
            out.append(f"time_map of sequence {name!s} is not strictly increasing")
    return out


def _check_one_frame_rate(ds: xr.Dataset) -> list[str]:
    has_attr, has_var = "fps" in ds.attrs, D.FRAME_RATE in ds
    if has_attr and has_var:
        return ["both attribute 'fps' and variable 'frame_rate' are present: keep one (the variable only "
                "where sequences differ in rate)"]
    if not has_attr and not has_var:
        return ["missing attribute 'fps' (one rate for every sequence) or variable 'frame_rate' (one per "
                "sequence, where they differ)"]
    if has_var and not (np.asarray(ds[D.FRAME_RATE].values) > 0).all():
        return ["variable 'frame_rate' must be positive"]
    if not has_var and D.TIME not in ds.coords:
        return ["missing coordinate 'time' (dims ('frame',)), needed when the sequences share one rate"]
    return []


_CHECKS = {
    "one_frame_rate": _check_one_frame_rate,
    "n_frames_fit": _check_n_frames_fit,
    "valid_matches_finite": _check_valid_matches_finite,
    "increasing_time_map": _check_increasing_time_map,
}


def check(ds: xr.Dataset, kind: str) -> list[str]:
    """Return every way in which ``ds`` violates the schema of ``kind`` (empty if none)."""
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"'ds' must be an xarray.Dataset, got {type(ds).__name__}.")
    spec = load_schema(kind)
    problems = []
    for dim in spec.get("dims", []):
        if dim not in ds.dims:
            problems.append(f"missing dimension '{dim}'")
    for section, what in (("coords", "coordinate"), ("variables", "variable")):
        for name, item in spec.get(section, {}).items():
            holder = ds.coords if section == "coords" else ds.data_vars
            if name not in holder:
                if not item.get("optional", False):
                    problems.append(f"missing {what} '{name}' (dims {tuple(item.get('dims', ()))})")
                continue
            problems += _check_array(name, what, ds[name], item)
    for name, item in spec.get("attrs", {}).items():
        if name not in ds.attrs:
            if not item.get("optional", False):
                problems.append(f"missing attribute '{name}'")
            continue
        value = ds.attrs[name]
        typ = item.get("type")
        if typ == "str" and not isinstance(value, str):
            problems.append(f"attribute '{name}' should be text, got {type(value).__name__}")
        elif typ in ("float", "int"):
            try:
                number = float(value)
            except (TypeError, ValueError):
                problems.append(f"attribute '{name}' should be a number, got {value!r}")
                continue
            if item.get("finite", "min" in item) and not np.isfinite(number):  # a rate, a size: finite
                problems.append(f"attribute '{name}' must be a finite number, got {value!r}")
            elif "min" in item and not number > item["min"]:
                problems.append(f"attribute '{name}' must be above {item['min']}, got {value!r}")
    checks = spec.get("checks", [])
    if "one_frame_rate" in checks:  # reported with the others: it stands for a missing attribute
        problems += _CHECKS["one_frame_rate"](ds)
    if not problems:
        for name in checks:
            if name != "one_frame_rate":
                problems += _CHECKS[name](ds)
    return problems


def validate(ds: xr.Dataset, kind: str, where: str | None = None) -> xr.Dataset:
    """Raise :class:`SchemaError` listing every violation, or return ``ds`` unchanged."""
    problems = check(ds, kind)
    if problems:
        raise SchemaError(kind, problems, where)
    return ds
