import json

import numpy as np
import pytest

from dynmodel.face import MotionSpace, ShapeModel, TextureModel, fit_face_models, io, load_face_models, project
from dynmodel.face import synthesis
from dynmodel import schema
from dynmodel.io import store


def _same(a, b):
    np.testing.assert_array_equal(a["trajectory"].values, b["trajectory"].values)


def test_saved_and_loaded_models_give_identical_output(tmp_path, aam, one_clip, grid):
    two = grid.sel(sequence=["lbbc2a", "swiz3n"])
    for model, data in [(ShapeModel().fit(grid), grid), (MotionSpace().fit(two), two)]:
        again = io.load_model(io.save_model(model, tmp_path / f"{type(model).__name__}.nc"))
        _same(model.transform(data), again.transform(data))
        np.testing.assert_array_equal(model.inverse_transform(model.transform(data))["landmarks"].values,
                                      again.inverse_transform(model.transform(data))["landmarks"].values)
    tex = aam.texture_model_
    tex_again = io.load_model(io.save_model(tex, tmp_path / "texture.nc"))
    _same(tex.transform(one_clip), tex_again.transform(one_clip))
    aam_again = io.load_model(io.save_model(aam, tmp_path / "aam.nc"))
    traj = aam.transform(one_clip)
    _same(traj, aam_again.transform(one_clip))
    np.testing.assert_array_equal(synthesis.synthesize(aam, traj, "lbbc2a")[:3],
                                  synthesis.synthesize(aam_again, traj, "lbbc2a")[:3])


def test_face_models_folder_round_trip(tmp_path, grid):
    two = grid.sel(sequence=["bbaf2n", "swiz3n"])
    models = fit_face_models(two, hold_out_every=5)
    models.save(tmp_path / "models")
    again = load_face_models(tmp_path / "models")
    assert again.held_out == models.held_out and sorted(again.appearance) == ["bbaf2n", "swiz3n"]
    for space in ("shape", "motion"):
        a, b = project(models, two, space=space), project(again, two, space=space)
        np.testing.assert_array_equal(a["trajectory"].values, b["trajectory"].values)
    assert models.summary().loc["bbaf2n", "frames fitted"] == 60  # 75 - 15 held out (frame 0 is also the NaN one)
    app = project(again, two, space="appearance")
    assert schema.check(app, "trajectories") == []
    per = json.loads(app.attrs["n_modes_per_speaker"])
    assert app.sizes["mode"] == max(per.values())
    short = min(per, key=per.get)  # the speaker with fewer modes is padded with 0 (the mean), not NaN
    if per[short] < app.sizes["mode"]:
        assert (app["trajectory"].sel(sequence=short).isel(frame=slice(1, None), mode=slice(per[short], None)) == 0).all()
    assert not bool(app["valid"].sel(sequence="bbaf2n")[0])


def test_loading_something_else_is_a_clear_error(tmp_path, grid):
    path = store.save_dataset(grid, tmp_path / "landmarks.nc", kind="landmarks")
    with pytest.raises(ValueError, match="not a face model"):
        io.load_model(path)
    with pytest.raises(ValueError, match="not fitted"):
        io.save_model(ShapeModel(), tmp_path / "x.nc")
    with pytest.raises(TypeError):
        io.save_model(object(), tmp_path / "x.nc")
