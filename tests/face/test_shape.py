import numpy as np
import pytest
import xarray as xr
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.exceptions import NotFittedError

from dynmodel import schema
from dynmodel.face import ShapeModel
from dynmodel.face.procrustes import similarity_align


def test_all_modes_reconstruct_the_landmarks_exactly(grid):
    model = ShapeModel(variance=1.0).fit(grid)
    back = model.inverse_transform(model.transform(grid))
    xr.testing.assert_allclose(back["landmarks"], grid["landmarks"].astype(float), atol=1e-8)
    np.testing.assert_array_equal(back["valid"].values, grid["valid"].values)


@pytest.mark.parametrize("variance", [0.5, 0.8, 0.9, 0.95, 0.99])
def test_retained_variance_is_what_was_asked(one_clip, variance):
    model = ShapeModel(variance=variance).fit(one_clip)
    kept = np.cumsum(model.explained_variance_ratio_.values)
    assert kept[-1] >= variance  # enough
    assert len(kept) == 1 or kept[-2] < variance  # and no more modes than needed


def test_modes_match_scikit_learn_pca_of_the_aligned_shapes(one_clip):
    model = ShapeModel(n_modes=10).fit(one_clip)
    shapes = one_clip["landmarks"].values[0].astype(float)
    aligned, _ = similarity_align(shapes, model.reference_.values)
    pca = PCA(n_components=10).fit(aligned.reshape(len(aligned), -1))
    np.testing.assert_allclose(model.explained_variance_.values, pca.explained_variance_, rtol=1e-8)
    np.testing.assert_allclose(model.explained_variance_ratio_.values, pca.explained_variance_ratio_, rtol=1e-8)
    dots = np.abs((model.components_.values.reshape(10, -1) * pca.components_).sum(axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-6)  # same modes up to sign


def test_transform_gives_a_valid_trajectories_dataset(grid):
    model = ShapeModel().fit(grid)
    traj = model.transform(grid)
    assert schema.check(traj, "trajectories") == []
    assert traj.attrs["space"] == "shape" and "ShapeModel" in traj.attrs["model"]
    # bbaf2n's frame 0 has no face: NaN and invalid, every other frame valid
    assert not bool(traj["valid"].sel(sequence="bbaf2n").isel(frame=0))
    assert np.isnan(traj["trajectory"].sel(sequence="bbaf2n").isel(frame=0)).all()
    assert int(traj["valid"].sum()) == 11 * 75 - 1
    assert list(traj["speaker"].values) == list(grid["speaker"].values)


def test_pose_free_inverse_is_in_the_model_frame(one_clip):
    model = ShapeModel().fit(one_clip)
    traj = model.transform(one_clip).drop_vars(["scale", "rotation", "translation_x", "translation_y"])
    back = model.inverse_transform(traj)
    assert back.attrs["frame"] == "model"
    centre = back["landmarks"].mean("landmark")
    np.testing.assert_allclose(centre.values, 0.0, atol=1e-9)


def test_sklearn_contract(one_clip):
    model = ShapeModel(variance=0.9)
    assert model.get_params() == {"variance": 0.9, "n_modes": None}
    assert clone(model).variance == 0.9
    with pytest.raises(NotFittedError, match="fit"):
        model.transform(one_clip)
    with pytest.raises(ValueError, match="variance"):
        ShapeModel(variance=1.5).fit(one_clip)
    with pytest.raises(ValueError, match="n_modes"):
        ShapeModel(n_modes=10_000).fit(one_clip)
