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

__all__ = ["save_dataset", "open_dataset", "atomic_path", "KIND_ATTR", "CHECKSUM_ATTR", "dataset_checksum",
           "remove_stale_temporaries"]

KIND_ATTR = "dynmodel_kind"
#: the command that writes each kind of dataset, for messages
_MADE_BY = {"landmarks": "dynmodel landmarks", "trajectories": "dynmodel project", "aligned": "dynmodel align",
            "dynamics_model": "dynmodel dynamics", "manipulated": "dynmodel manipulate",
            "deformations": "dynmodel landmarks --method groupwise"}


_TMP_TAG = ".tmp-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def remove_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove the temporary files a killed write of ``path`` left behind; return what was removed.

    Temporaries are named ``.NAME.tmp-PID-RANDOM...`` beside ``path``; those of a process that no
    longer runs are stale (a write in progress in a live process is left alone).

    Parameters
    ----------
    path : path-like
        The target whose temporaries are looked for.

    Returns
    -------
    list of pathlib.Path
        What was removed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / ".x.nc.tmp-999999999-abc.nc").write_text("left by a killed write")
    >>> [p.name for p in remove_stale_temporaries(d / "x.nc")]
    ['.x.nc.tmp-999999999-abc.nc']
    """
    path = Path(path)
    removed = []
    if not path.parent.is_dir():
        return removed
    for old in path.parent.glob(f".{path.name}{_TMP_TAG}*"):
        try:
            pid = int(old.name[len(path.name) + 1 + len(_TMP_TAG):].split("-", 1)[0])
        except ValueError:
            continue
        if pid == os.getpid() or _alive(pid):
            continue
        if old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink(missing_ok=True)
        removed.append(old)
    backup = path.with_name(f".{path.name}.old")
    if backup.is_dir() and path.exists():  # a directory swap killed after its first step
        shutil.rmtree(backup, ignore_errors=True)
        removed.append(backup)
    return removed


class atomic_path:
    """Context manager giving a temporary path beside ``path``, renamed onto it on success.

    Use it for every file dynmodel writes (videos, CSVs, figures) so that no half-written output
    is ever left behind. The temporary is named ``.NAME.tmp-PID-RANDOM``: a later write of the
    same target removes those of killed processes (:func:`remove_stale_temporaries`).

    Parameters
    ----------
    path : path-like
        The destination.
    directory : bool
        The output is a directory (a Zarr store, a folder of files).

    Raises
    ------
    IsADirectoryError
        When ``path`` is an existing directory and a file is to be written (nothing is written).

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
        if not self.directory and self.path.is_dir():
            raise IsADirectoryError(f"{str(self.path)!r} is an existing folder; give a file name for the output "
                                    f"(e.g. {str(self.path / ('out' + (self.path.suffix or '.nc')))!r}).")
        if self.directory and self.path.exists() and not self.path.is_dir():
            raise FileExistsError(f"{str(self.path)!r} is an existing file, where a folder is to be written; "
                                  "remove it or choose another path.")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(self.path)
        suffix = "".join(self.path.suffixes)
        prefix = f".{self.path.name}{_TMP_TAG}{os.getpid()}-"
        if self.directory:
            self.tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=suffix, dir=self.path.parent))
            os.chmod(self.tmp, 0o777 & ~_umask())
        else:
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=self.path.parent)
            os.close(fd)
            self.tmp = Path(name)
            os.chmod(self.tmp, 0o666 & ~_umask())
        return self.tmp

    def _discard(self) -> None:
        if self.tmp.is_dir():
            shutil.rmtree(self.tmp, ignore_errors=True)
        else:
            self.tmp.unlink(missing_ok=True)

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            if self.directory and self.path.exists():
                old = self.path.with_name(f".{self.path.name}.old")
                shutil.rmtree(old, ignore_errors=True)
                os.replace(self.path, old)
                os.replace(self.tmp, self.path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(self.tmp, self.path)
        except BaseException:
            self._discard()
            raise


def _engine_for(path: Path) -> str:
    if path.suffix == ".zarr":
        return "zarr"
    if path.suffix in (".nc", ".nc4", ".h5", ".netcdf"):
        return "h5netcdf"
    raise ValueError(
        f"Invalid value for 'path': the file name must end in '.nc' (netCDF) or '.zarr' (Zarr), "
        f"got {str(path)!r}; add the suffix (e.g. {path.name or 'out'}.nc)."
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


#: the attribute holding the sha256 of a netCDF file's variables and attributes, checked on read
CHECKSUM_ATTR = "dynmodel_sha256"


def _plain(value):
    """An attribute value as plain Python (what netCDF gives back may be numpy scalars or arrays)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray | list | tuple):
        return [_plain(v) for v in np.asarray(value).ravel().tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


def dataset_checksum(ds: xr.Dataset) -> str:
    """sha256 of every variable's values, dims and attributes and of the dataset's attributes.

    The same dataset gives the same checksum before writing and after reading back, so that
    :func:`open_dataset` detects any change of the file's content.

    Parameters
    ----------
    ds : xarray.Dataset
        Any dataset (loaded into memory as it is hashed).

    Returns
    -------
    str
        The hexadecimal sha256.

    Examples
    --------
    >>> ds = xr.Dataset({"x": ("t", np.arange(3.0))}, attrs={"fps": 25.0})
    >>> dataset_checksum(ds) == dataset_checksum(ds.copy(deep=True))
    True
    >>> dataset_checksum(ds) == dataset_checksum(ds.assign_attrs(fps=25.5))
    False
    """
    import hashlib
    import json

    h = hashlib.sha256()
    attrs = {k: _plain(v) for k, v in ds.attrs.items() if k != CHECKSUM_ATTR}
    h.update(json.dumps(attrs, sort_keys=True, default=str).encode())
    for name in sorted(map(str, ds.variables)):
        var = ds.variables[name]
        values = np.asarray(var.values)
        head = {"name": name, "dims": list(var.dims), "shape": list(values.shape),
                "attrs": {k: _plain(v) for k, v in var.attrs.items()}}
        h.update(json.dumps(head, sort_keys=True, default=str).encode())
        kind = values.dtype.kind
        if kind in "OUS":
            h.update("\x00".join(str(v) for v in values.ravel().tolist()).encode())
        elif kind == "b":
            h.update(np.ascontiguousarray(values, dtype=bool).tobytes())
        elif kind in "iu":
            h.update(np.ascontiguousarray(values, dtype=np.int64).tobytes())
        elif kind in "fc":
            h.update(np.ascontiguousarray(values, dtype=np.complex128 if kind == "c" else np.float64).tobytes())
        else:
            h.update(str(values.tolist()).encode())
    return h.hexdigest()


def _netcdf_encoding(ds: xr.Dataset) -> dict:
    """HDF5's fletcher32 checksum filter on every variable that has chunked storage."""
    out = {}
    for name in ds.variables:
        var = ds.variables[name]
        if var.ndim and var.size and var.dtype.kind not in "OUS":
            out[name] = {"fletcher32": True, "chunksizes": tuple(int(n) for n in var.shape)}
    return out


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
        ds.attrs[CHECKSUM_ATTR] = dataset_checksum(ds)
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf", encoding=_netcdf_encoding(ds))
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
        raise ValueError(f"{str(path)!r} is not a readable {engine} dataset: the file is corrupt or of another "
                         f"format ({type(err).__name__}: {' '.join(str(err).split())[:200]}); write it again with "
                         "the dynmodel step that made it.") from err
    stored = ds.attrs.get(CHECKSUM_ATTR)
    if engine != "zarr" and load and stored is not None:
        try:
            found_sum = dataset_checksum(ds)
        except Exception as err:  # a value damaged so that it cannot even be serialised
            found_sum = f"unreadable ({err})"
        if str(stored) != found_sum:
            raise ValueError(f"{str(path)!r}: file is corrupt (its content does not match the checksum stored "
                             "when it was written); write it again with the dynmodel step that made it.")
    ds.attrs.pop(CHECKSUM_ATTR, None)
    found = ds.attrs.get(KIND_ATTR)
    if kind is not None and found is not None and found != kind:
        step = _MADE_BY.get(kind)
        raise ValueError(f"{str(path)!r} holds a '{found}' dataset, expected '{kind}'; give a '{kind}' dataset"
                         + (f" (as '{step}' writes)." if step else "."))
    check_kind = kind or found
    if check_kind:
        validate(ds, check_kind, where=str(path))
    return ds
