import numpy as np
import pytest
import xarray as xr

from dynmodel import datasets, schema


def test_bundled_landmarks_validate(grid_landmarks):
    assert schema.check(grid_landmarks, "landmarks") == []


def test_every_violation_is_reported_at_once(grid_landmarks):
    ds = grid_landmarks.drop_vars("valid").drop_attrs()
    ds["n_frames"] = ds["n_frames"].astype(float)
    problems = schema.check(ds, "landmarks")
    assert "missing variable 'valid' (dims ('sequence', 'frame'))" in problems
    assert any(p.startswith("missing attribute 'fps'") for p in problems)
    assert "missing attribute 'scheme'" in problems
    assert any("'n_frames' has dtype float64, expected int" in p for p in problems)
    with pytest.raises(schema.SchemaError) as err:
        schema.validate(ds, "landmarks", where="x.nc")
    assert str(err.value).startswith("x.nc: not a valid 'landmarks' dataset (")
    assert len(err.value.problems) == len(problems)


def test_wrong_dims_order_and_nan_policy():
    ds = datasets.trajectories_dataset({"a": np.zeros((3, 2))}, fps=25.0)
    flipped = ds.assign(trajectory=ds["trajectory"].transpose("mode", "frame", "sequence"))
    assert any("expected ('sequence', 'frame', 'mode')" in p for p in schema.check(flipped, "trajectories"))


def test_consistency_checks():
    ds = datasets.trajectories_dataset({"a": np.zeros((3, 2)), "b": np.zeros((2, 2))}, fps=25.0)
    bad = ds.copy(deep=True)
    bad["valid"][1, 2] = True  # padding marked valid
    assert schema.check(bad, "trajectories") == ["1 frame(s) are marked valid but have NaN in 'trajectory'"]
    bad = ds.copy(deep=True)
    bad["n_frames"][0] = 7
    assert schema.check(bad, "trajectories") == ["'n_frames' exceeds the 3 frames of the 'frame' dimension"]


def test_time_map_must_increase():
    tm = np.array([[0.0, 1.0, 1.0, 2.0]])
    ds = xr.Dataset(
        {"time_map": (("sequence", "frame"), tm)}, coords={"sequence": ["s1"]}
    )
    assert schema._check_increasing_time_map(ds) == ["time_map of sequence s1 is not strictly increasing"]


def test_unknown_kind():
    with pytest.raises(ValueError, match="Invalid value for 'kind': allowed are"):
        schema.load_schema("landmark")


def test_not_a_dataset():
    with pytest.raises(TypeError, match="'ds' must be an xarray.Dataset"):
        schema.check(np.zeros(3), "landmarks")
