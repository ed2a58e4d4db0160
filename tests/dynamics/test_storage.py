import numpy as np
import pytest
import xarray as xr

from dynmodel import schema
from dynmodel.dynamics import DynamicsModel, load_model, model_to_dataset, save_model
from dynmodel.io import store


@pytest.mark.parametrize("part,n_modes", [("both", 3), ("timing", None), ("amplitude", 2)])
def test_save_load_identical(tmp_path, aligned, part, n_modes):
    model = DynamicsModel(n_modes=n_modes, part=part, timing_weight=0.3).fit(aligned)
    path = save_model(model, tmp_path / "model.nc")
    again = load_model(path)
    assert again.get_params() == model.get_params()
    xr.testing.assert_identical(again.transform(aligned), model.transform(aligned))
    scores = model.transform(aligned)
    xr.testing.assert_identical(again.inverse_transform(scores), model.inverse_transform(scores))
    xr.testing.assert_identical(again.mode_curves(), model.mode_curves())
    xr.testing.assert_identical(model_to_dataset(again), model_to_dataset(model))
    assert again.modes_table().equals(model.modes_table())


def test_stored_file_is_schema_checked_netcdf(tmp_path, aligned):
    path = save_model(DynamicsModel(n_modes=2).fit(aligned), tmp_path / "m.nc")
    assert path.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"  # netCDF-4 / HDF5, not a pickle
    ds = store.open_dataset(path)
    assert ds.attrs["dynmodel_kind"] == "dynamics_model"
    broken = ds.drop_vars("components")
    with pytest.raises(schema.SchemaError, match="components"):
        store.save_dataset(broken, tmp_path / "bad.nc", kind="dynamics_model")
    with pytest.raises(ValueError, match="not fitted"):
        save_model(DynamicsModel(), tmp_path / "x.nc")
