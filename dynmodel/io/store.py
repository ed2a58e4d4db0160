"""Datasets and models on disk: netCDF (h5netcdf) by default, Zarr for data that outgrow memory.

Every write is atomic: the dataset is written to a temporary file in the destination folder and
renamed over the destination only once it is complete, so a crash never leaves a half-written
file. Every read and write is checked against the dataset kind's schema (``data_schema/``).

Examples
--------
>>> import numpy as np, xarray as xr, tempfile, pathlib
>>> from dynmodel.io import store
>>> ds = xr.Dataset({"x": ("t", np.arange(3.0))}, attrs={"fps": 25.0})
>>> path = pathlib.Path(tempfile.mkdtemp()) / "x.nc"
>>> store.save_dataset(ds, path)
PosixPath('...x.nc')
>>> float(store.open_dataset(path)["x"].sum())
3.0
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from ..schema import validate

__all__ = ["save_dataset", "open_dataset", "atomic_path", "KIND_ATTR"]

KIND_ATTR = "dynmodel_kind"


class atomic_path:
    """Context manager giving a temporary path beside ``path``, renamed onto it on success.

    Use it for every file dynmodel writes (videos, CSVs, figures) so that no half-written output
    is ever left behind.

    Parameters
    ----------
    path : path-like
        The file (or folder) to write.
    directory : bool
        Give a temporary folder instead of a file (e.g. for a Zarr store or a stimulus set).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> dest = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_path(dest) as tmp:
    ...     _ = tmp.write_text("done")
    >>> dest.read_text()
    'done'
    """

    def __init__(self, path: str | os.PathLike, directory: bool = False):
        self.path = Path(path)
        self.directory = directory

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        suffix = "".join(self.path.suffixes)
        if self.directory:
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.path.stem}.", suffix=".tmp" + suffix,
                                             dir=self.path.parent))
        else:
            fd, name = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=".tmp" + suffix,
                                        dir=self.path.parent)
            os.close(fd)
            self.tmp = Path(name)
            os.chmod(self.tmp, 0o666 & ~_umask())
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            if self.directory and self.path.exists():
                old = self.path.with_name(f".{self.path.name}.old")
                os.replace(self.path, old)
                os.replace(self.tmp, self.path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(self.tmp, self.path)
        elif self.tmp.is_dir():
            shutil.rmtree(self.tmp, ignore_errors=True)
        else:
            self.tmp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _engine_for(path: Path) -> str:
    if path.suffix == ".zarr":
        return "zarr"
    if path.suffix in (".nc", ".nc4", ".h5", ".netcdf"):
        return "h5netcdf"
    raise ValueError(
        f"Invalid value for 'path': the file name must end in '.nc' (netCDF) or '.zarr' (Zarr), "
        f"got {str(path)!r}."
    )


def _prepare(ds: xr.Dataset, kind: str | None) -> xr.Dataset:
    ds = ds.copy()
    ds.attrs.setdefault("dynmodel_version", __version__)
    if kind is not None:
        ds.attrs[KIND_ATTR] = kind
    # netCDF attributes cannot hold None, booleans or nested containers: say so plainly.
    for key, value in list(ds.attrs.items()):
        if value is None:
            ds.attrs[key] = ""
        elif isinstance(value, bool | np.bool_):
            ds.attrs[key] = int(value)
        elif isinstance(value, dict):
            raise TypeError(
                f"attribute {key!r} is a dict, which netCDF cannot store; store it as JSON text."
            )
    for name in ds.variables:
        if ds[name].dtype.kind == "O":
            ds[name] = ds[name].astype(str)
    return ds


def save_dataset(ds: xr.Dataset, path: str | os.PathLike, kind: str | None = None) -> Path:
    """Validate ``ds`` against the schema of ``kind`` (if given) and write it atomically.

    Parameters
    ----------
    ds : xarray.Dataset
    path : path-like
        Ends in ``.nc`` (netCDF via h5netcdf) or ``.zarr`` (Zarr store).
    kind : str, optional
        Dataset kind of ``data_schema/`` (``"landmarks"``, ``"trajectories"``, ...). When given,
        the dataset is validated before anything is written and the kind is recorded in the
        file's ``dynmodel_kind`` attribute, so that :func:`open_dataset` checks it again.

    Returns
    -------
    pathlib.Path
        The path written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> ds = load_grid_landmarks(["lbbc2a"])
    >>> path = save_dataset(ds, pathlib.Path(tempfile.mkdtemp()) / "landmarks.nc", kind="landmarks")
    >>> open_dataset(path).attrs["dynmodel_kind"]
    'landmarks'
    """
    path = Path(path)
    engine = _engine_for(path)
    ds = _prepare(ds, kind)
    if kind is not None:
        validate(ds, kind, where=str(path))
    if engine == "zarr":
        with atomic_path(path, directory=True) as tmp:
            ds.to_zarr(tmp, mode="w", zarr_format=2, consolidated=True)
    else:
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    return path


def open_dataset(path: str | os.PathLike, kind: str | None = None, load: bool = True) -> xr.Dataset:
    """Read a dataset written by :func:`save_dataset` and check it against its schema.

    Parameters
    ----------
    path : path-like
    kind : str, optional
        Expected kind; by default the kind recorded in the file (if any) is checked.
    load : bool
        Load into memory and close the file (default). ``False`` keeps it lazy (dask/Zarr).

    Returns
    -------
    xarray.Dataset
        The dataset, checked against its schema.

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ValueError
        If the file cannot be read as netCDF/Zarr (the message names the path), or it is of
        another kind than ``kind``.
    dynmodel.schema.SchemaError
        If it does not match its schema; every violation is listed.

    Examples
    --------
    >>> open_dataset("no_such.nc")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such dataset: 'no_such.nc'.
    """
    path = Path(path)
    engine = _engine_for(path)
    if not path.exists():
        raise FileNotFoundError(f"No such dataset: {str(path)!r}.")
    try:
        if engine == "zarr":
            ds = xr.open_zarr(path)
        else:
            ds = xr.open_dataset(path, engine="h5netcdf")
        if load:
            ds = ds.load()
            ds.close()
    except Exception as err:  # h5py/zarr raise many types for a corrupt file
        raise ValueError(f"{str(path)!r} is not a readable {engine} dataset: {err}") from err
    found = ds.attrs.get(KIND_ATTR)
    if kind is not None and found is not None and found != kind:
        raise ValueError(f"{str(path)!r} holds a '{found}' dataset, expected '{kind}'.")
    check_kind = kind or found
    if check_kind:
        validate(ds, check_kind, where=str(path))
    return ds
