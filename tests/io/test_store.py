import os

import numpy as np
import pytest
import xarray as xr

from dynmodel import datasets, schema
from dynmodel.io import store


def test_netcdf_round_trip_is_identical(grid_landmarks, tmp_path):
    path = store.save_dataset(grid_landmarks, tmp_path / "lm.nc", kind="landmarks")
    back = store.open_dataset(path)
    assert back.attrs["dynmodel_kind"] == "landmarks"
    xr.testing.assert_identical(back.drop_attrs(), grid_landmarks.drop_attrs())
    assert back["valid"].dtype == bool


def test_zarr_round_trip(grid_landmarks, tmp_path):
    path = store.save_dataset(grid_landmarks, tmp_path / "lm.zarr", kind="landmarks")
    back = store.open_dataset(path)
    xr.testing.assert_identical(back.drop_attrs(), grid_landmarks.drop_attrs())
    # overwriting a store replaces it whole
    store.save_dataset(grid_landmarks.isel(sequence=[0]), path, kind="landmarks")
    assert store.open_dataset(path).sizes["sequence"] == 1


def test_invalid_dataset_is_never_written(tmp_path):
    ds = datasets.trajectories_dataset({"a": np.zeros((3, 2))}, fps=25.0).drop_attrs()
    with pytest.raises(schema.SchemaError):
        store.save_dataset(ds, tmp_path / "t.nc", kind="trajectories")
    assert os.listdir(tmp_path) == []


def test_failed_write_leaves_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "t.nc"
    good = datasets.trajectories_dataset({"a": np.zeros((3, 2))}, fps=25.0)
    store.save_dataset(good, path, kind="trajectories")
    before = path.read_bytes()
    bad = good.assign_attrs(extra={"a": 1})  # netCDF cannot hold a dict
    with pytest.raises(TypeError, match="store it as JSON"):
        store.save_dataset(bad, path)
    with pytest.raises(RuntimeError):
        with store.atomic_path(path) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("crash mid-write")
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["t.nc"]


def test_corrupt_and_missing_files(tmp_path):
    corrupt = tmp_path / "c.nc"
    corrupt.write_bytes(b"not a netcdf file at all")
    with pytest.raises(ValueError, match="c.nc' is not a readable h5netcdf dataset"):
        store.open_dataset(corrupt)
    with pytest.raises(FileNotFoundError, match="No such dataset"):
        store.open_dataset(tmp_path / "none.nc")
    with pytest.raises(ValueError, match="must end in '.nc'"):
        store.save_dataset(xr.Dataset(), tmp_path / "x.csv")


def test_kind_mismatch_and_schema_check_on_read(tmp_path, grid_landmarks):
    path = store.save_dataset(grid_landmarks, tmp_path / "lm.nc", kind="landmarks")
    with pytest.raises(ValueError, match="holds a 'landmarks' dataset, expected 'trajectories'"):
        store.open_dataset(path, kind="trajectories")
    # a file edited by hand into an invalid state is caught when read, with its path
    broken = grid_landmarks.drop_vars("n_frames")
    broken.attrs["dynmodel_kind"] = "landmarks"
    broken.to_netcdf(tmp_path / "edited.nc", engine="h5netcdf")
    with pytest.raises(schema.SchemaError, match="edited.nc: not a valid 'landmarks'"):
        store.open_dataset(tmp_path / "edited.nc")


def test_lazy_zarr_is_checked_without_loading_it(tmp_path, rng):
    """Opening a Zarr store lazily validates it chunk by chunk: the data stay dask arrays."""
    ds = datasets.trajectories_dataset({f"s{k}": rng.normal(size=(20, 3)) for k in range(6)}, fps=25.0)
    path = store.save_dataset(ds.chunk({"sequence": 2}), tmp_path / "t.zarr", kind="trajectories")
    lazy = store.open_dataset(path, load=False)
    assert lazy["trajectory"].chunks is not None  # still lazy after the schema check
    xr.testing.assert_identical(lazy.load().drop_attrs(), ds.drop_attrs())
    # a violation inside a chunk is still found
    bad = ds.copy(deep=True)
    bad["trajectory"][3, 5, 1] = np.inf
    bad_path = tmp_path / "bad.zarr"
    bad.chunk({"sequence": 2}).to_zarr(bad_path, zarr_format=2, consolidated=True)
    with pytest.raises(schema.SchemaError, match="1 infinite value"):
        store.open_dataset(bad_path, kind="trajectories", load=False)
