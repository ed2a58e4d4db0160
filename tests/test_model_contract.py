"""One contract for every dynmodel model (scikit-learn's, with xarray in and out).

Every model -- the face models, the motion space and the dynamics model -- is checked the same
way: scikit-learn's own data-free estimator checks, ``clone``, ``get_params``/``set_params``,
``check_is_fitted`` and sklearn's ``NotFittedError``, ``fit`` returns ``self`` and leaves the
hyperparameters alone, provenance on every output, a save/load round trip through netCDF that
gives the same outputs, ``inverse_transform(transform(x)) == x`` with every mode kept, and new
data with other coordinates refused.
"""

import numpy as np
import pytest
import sklearn.exceptions
import xarray as xr
from sklearn.base import clone
from sklearn.utils import estimator_checks
from sklearn.utils.validation import check_is_fitted

from dynmodel import _dims as D
from dynmodel.dynamics import DynamicsModel, simulate_aligned
from dynmodel.exceptions import NotFittedError
from dynmodel.face import AppearanceModel, MotionSpace, ShapeModel, TextureModel
from dynmodel.io import models as model_io
from dynmodel.landmarks.formats import load_grid_landmarks

MODELS = {"ShapeModel": ShapeModel, "TextureModel": TextureModel, "AppearanceModel": AppearanceModel,
          "MotionSpace": MotionSpace, "DynamicsModel": DynamicsModel}
# texture and appearance models sample every frame of a real video to fit (several seconds)
FITTED = [pytest.param(n, marks=pytest.mark.slow) if n in ("TextureModel", "AppearanceModel") else n
          for n in MODELS]

# the checks of sklearn.utils.estimator_checks that need no numpy data (the others feed numpy
# arrays, which these xarray models refuse by design: they need labelled dims and coordinates)
SKLEARN_CHECKS = ["check_estimator_cloneable", "check_estimator_repr", "check_no_attributes_set_in_init",
                  "check_get_params_invariance", "check_set_params",
                  "check_do_not_raise_errors_in_init_or_set_params", "check_valid_tag_types",
                  "check_estimator_tags_renamed", "check_mixin_order", "check_parameters_default_constructible"]


@pytest.fixture(scope="module")
def landmarks():
    """Two speakers' clips (the motion space removes each speaker's mean)."""
    return load_grid_landmarks(["lbbc2a", "bbaf2n"])


@pytest.fixture(scope="module")
def one_clip(landmarks):
    return landmarks.isel(sequence=[0])


@pytest.fixture(scope="module")
def aligned():
    return simulate_aligned(n_sequences=6, n_frames=30, seed=5)[0]


def _data(name, landmarks, aligned):
    if name == "DynamicsModel":
        return aligned
    return landmarks if name == "MotionSpace" else landmarks.isel(sequence=[0])


def _full(name):
    """The model with every mode kept, so that inverse_transform(transform(x)) is exact."""
    return {"ShapeModel": ShapeModel(variance=1.0), "TextureModel": TextureModel(variance=1.0),
            "AppearanceModel": AppearanceModel(variance=1.0, shape_variance=1.0),
            "MotionSpace": MotionSpace(variance=1.0), "DynamicsModel": DynamicsModel(variance=1.0)}[name]


class _Fitted(dict):
    """Each model with every mode kept, fitted on first use (so unselected tests fit nothing)."""

    def __init__(self, landmarks, aligned):
        super().__init__()
        self.landmarks, self.aligned = landmarks, aligned

    def __missing__(self, name):
        self[name] = _full(name).fit(_data(name, self.landmarks, self.aligned))
        return self[name]


@pytest.fixture(scope="module")
def fitted(landmarks, aligned):
    return _Fitted(landmarks, aligned)


def _first_output(out):
    return out["trajectory"] if isinstance(out, xr.Dataset) else out


@pytest.mark.parametrize("check", SKLEARN_CHECKS)
@pytest.mark.parametrize("name", MODELS)
def test_sklearn_estimator_checks(name, check):
    getattr(estimator_checks, check)(name, MODELS[name]())


@pytest.mark.parametrize("name", FITTED)
def test_unfitted_model_raises_sklearns_error(name, landmarks, aligned):
    model = MODELS[name]()
    with pytest.raises(sklearn.exceptions.NotFittedError, match="fit"):
        check_is_fitted(model)
    with pytest.raises(sklearn.exceptions.NotFittedError, match=f"This {name} is not fitted"):
        model.transform(_data(name, landmarks, aligned))
    assert NotFittedError is sklearn.exceptions.NotFittedError
    with pytest.raises(sklearn.exceptions.NotFittedError):
        model_io.save_model(model, "never-written.nc")


@pytest.mark.parametrize("name", FITTED)
def test_clone_and_params(name, fitted):
    model = fitted[name]
    check_is_fitted(model)
    copy = clone(model)
    assert copy.get_params() == model.get_params()
    with pytest.raises(sklearn.exceptions.NotFittedError):
        check_is_fitted(copy)
    params = model.get_params()
    key = "variance"
    copy.set_params(**{key: 0.5})
    assert copy.get_params()[key] == 0.5 and model.get_params() == params
    with pytest.raises(ValueError, match="Invalid parameter"):
        copy.set_params(no_such_parameter=1)


@pytest.mark.parametrize("name", FITTED)
def test_fit_returns_self_and_keeps_parameters(name, landmarks, aligned):
    model = MODELS[name](n_modes=2)
    before = model.get_params()
    assert model.fit(_data(name, landmarks, aligned)) is model
    assert model.get_params() == before
    public = {k for k in vars(model) if not k.endswith("_") and not k.startswith("_")}
    assert public == set(before), "fit must add only attributes ending in '_'"


@pytest.mark.parametrize("name", FITTED)
def test_n_modes_true_is_refused(name, landmarks, aligned):
    with pytest.raises(TypeError, match="'n_modes' must be an integer, got bool"):
        MODELS[name](n_modes=True).fit(_data(name, landmarks, aligned))


@pytest.mark.parametrize("name", FITTED)
def test_outputs_carry_provenance(name, fitted, landmarks, aligned):
    model = fitted[name]
    out = model.transform(_data(name, landmarks, aligned))
    assert out.attrs["model_class"] == f"{type(model).__module__}.{name}"
    assert out.attrs["model"].startswith(f"{name}(")
    assert "dynmodel_version" in out.attrs and "model_parameters" in out.attrs
    if hasattr(model, "inverse_transform"):
        assert model.inverse_transform(out).attrs["model_class"] == out.attrs["model_class"]


@pytest.mark.parametrize("name", FITTED)
def test_save_load_round_trip(name, fitted, landmarks, aligned, tmp_path):
    model = fitted[name]
    path = model_io.save_model(model, tmp_path / f"{name}.nc")
    again = model_io.load_model(path)
    assert type(again) is type(model) and again.get_params() == model.get_params()
    check_is_fitted(again)
    data = _data(name, landmarks, aligned)
    xr.testing.assert_identical(_first_output(again.transform(data)), _first_output(model.transform(data)))
    xr.testing.assert_identical(model_io.model_to_dataset(again), model_io.model_to_dataset(model))


def test_load_refuses_another_kind(fitted, tmp_path):
    from dynmodel.dynamics import load_model as load_dynamics
    from dynmodel.face import load_model as load_face

    shape = model_io.save_model(fitted["ShapeModel"], tmp_path / "shape.nc")
    dynamics = model_io.save_model(fitted["DynamicsModel"], tmp_path / "dynamics.nc")
    with pytest.raises(ValueError, match="expected 'dynamics_model'"):
        load_dynamics(shape)
    with pytest.raises(ValueError, match="not a face model"):
        load_face(dynamics)


@pytest.mark.parametrize("name", ["ShapeModel", "MotionSpace", pytest.param("AppearanceModel", marks=pytest.mark.slow)])
def test_inverse_transform_of_transform_is_identity_for_face_models(name, fitted, landmarks, aligned):
    model = fitted[name]
    ds = _data(name, landmarks, aligned)
    back = model.inverse_transform(model.transform(ds))
    got = back["landmarks"].sel(axis=["x", "y"])
    want = ds["landmarks"].sel(axis=["x", "y"]).isel(frame=slice(0, got.sizes["frame"]))
    ok = np.isfinite(want.values)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(got.values[ok], want.values[ok], atol=1e-6)


def test_inverse_transform_of_transform_is_identity_for_dynamics(fitted, aligned):
    model = fitted["DynamicsModel"]
    assert model.n_modes_ == aligned.sizes[D.SEQUENCE] - 1  # every mode kept (rank K - 1)
    back = model.inverse_transform(model.transform(aligned))
    xr.testing.assert_allclose(back["time_map"].reset_coords(drop=True),
                               aligned["time_map"].reset_coords(drop=True), rtol=1e-9, atol=1e-9)
    xr.testing.assert_allclose(back["trajectory"].reset_coords(drop=True),
                               aligned["trajectory"].reset_coords(drop=True), rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_texture_model_reconstructs_its_training_textures(fitted, landmarks):
    """TextureModel has no inverse_transform (it yields textures, not a dataset of frames): its
    projection and reconstruction kernels are checked for the same identity instead."""
    model = fitted["TextureModel"]
    textures, _ = model._sample_all(landmarks.isel(sequence=[0]), None)
    textures = textures.reshape(len(textures), -1).astype(np.float32)
    back = model._textures(model._project(textures)).reshape(len(textures), -1)
    np.testing.assert_allclose(back, textures, atol=2e-2 * np.abs(textures).max())


def test_dynamics_components_are_labelled(fitted, aligned):
    comps = fitted["DynamicsModel"].components_
    assert comps.dims == (D.DYNAMICS_MODE, "feature")
    part = comps["feature_part"].values
    n_ref, n_modes = aligned.sizes[D.REF_FRAME], aligned.sizes[D.MODE]
    assert (part == "log_rate").sum() == n_ref - 1 and (part == "start").sum() == 1
    assert (part == "amplitude").sum() == n_ref * n_modes
    amp = comps.isel(feature=part == "amplitude")
    assert sorted(set(amp["feature_mode"].values.tolist())) == aligned[D.MODE].values.tolist()
    assert amp["feature_ref_frame"].values.max() == n_ref - 1


@pytest.mark.parametrize("name", [n for n in FITTED if n != "DynamicsModel"])
def test_face_models_refuse_other_landmarks(name, fitted, landmarks, aligned):
    landmarks = _data(name, landmarks, aligned)
    other = landmarks.assign_coords(landmark_name=("landmark", [f"p{i}" for i in range(landmarks.sizes["landmark"])]))
    with pytest.raises(ValueError, match="differ from those seen in fit"):
        fitted[name].transform(other)


def test_dynamics_model_refuses_other_coordinates(fitted, aligned):
    other = aligned.assign_coords({D.MODE: aligned[D.MODE].values + 10})
    with pytest.raises(ValueError, match="differ from those seen in fit"):
        fitted["DynamicsModel"].transform(other)
    with pytest.raises(ValueError, match="differ from those seen in fit"):
        fitted["DynamicsModel"].transform(aligned.isel(ref_frame=slice(0, -2)))


def test_a_model_file_of_the_old_layout_is_refused_with_a_hint(fitted, tmp_path):
    """A file written field by field (before the generic codec) says what to do, not just which
    attributes it lacks."""
    from dynmodel.io import store

    ds = model_io.model_to_dataset(fitted["ShapeModel"])
    old = ds.drop_attrs().assign_attrs(model="ShapeModel", parameters="{}", mean_scale=1.0)
    old.attrs[store.KIND_ATTR] = "shape_model"
    path = tmp_path / "old.nc"
    old.to_netcdf(path, engine="h5netcdf")
    with pytest.raises(ValueError, match="older dynmodel.*fit the model again"):
        model_io.load_model(path)


def test_a_fitted_attribute_missing_from_the_schema_is_refused(fitted):
    import copy

    model = copy.deepcopy(fitted["DynamicsModel"])
    model.new_statistic_ = 1.5
    with pytest.raises(ValueError, match=r"does not declare: \['fitted.new_statistic_'\]"):
        model_io.model_to_dataset(model)
