import numpy as np
import pytest
from sklearn.decomposition import PCA

from dynmodel import schema
from dynmodel.face import AppearanceModel, TextureModel
from dynmodel.face.warp import sample_texture
from dynmodel.io import media


@pytest.fixture(scope="module")
def frames(one_clip):
    return media.read_video(str(one_clip["source"].values[0])).frames


@pytest.mark.parametrize("variance", [0.9, 0.99])
def test_texture_variance_kept_is_what_was_asked(one_clip, frames, variance):
    model = TextureModel(variance=variance).fit(one_clip, {"lbbc2a": frames})
    kept = np.cumsum(model.explained_variance_ratio_.values)
    assert kept[-1] >= variance and (len(kept) == 1 or kept[-2] < variance)


def test_texture_modes_match_scikit_learn_pca(one_clip, frames):
    model = TextureModel(n_modes=5).fit(one_clip, {"lbbc2a": frames})
    shapes = one_clip["landmarks"].values[0].astype(float)
    tex = np.stack([sample_texture(f, s, model.frame_) for f, s in zip(frames, shapes)]).reshape(75, -1)
    pca = PCA(n_components=5, svd_solver="arpack", random_state=0).fit(tex.astype(np.float64))
    np.testing.assert_allclose(model.explained_variance_ratio_.values, pca.explained_variance_ratio_, rtol=1e-4)


def test_appearance_round_trip_with_every_mode(one_clip, frames):
    aam = AppearanceModel(variance=1.0, shape_variance=1.0, texture_variance=1.0).fit(one_clip, {"lbbc2a": frames})
    traj = aam.transform(one_clip, {"lbbc2a": frames})
    assert schema.check(traj, "trajectories") == []
    back = aam.inverse_transform(traj)
    np.testing.assert_allclose(back["landmarks"].values, one_clip["landmarks"].values, atol=1e-6)
    # the texture comes back too: combined parameters -> texture parameters -> the sampled texture
    c, _ = aam._project(frames[7], one_clip["landmarks"].values[0, 7].astype(float))
    _, b_g = aam._split(c)
    tex = aam.texture_model_._textures(b_g)[0]
    np.testing.assert_allclose(tex, aam.texture_model_.sample(frames[7], one_clip["landmarks"].values[0, 7]),
                               atol=0.05)


def test_appearance_weights_and_variance(aam):
    tm, sm = aam.texture_model_, aam.shape_model_
    assert aam.weight_ ** 2 == pytest.approx(float(tm.explained_variance_.sum() / sm.explained_variance_.sum()))
    assert float(aam.explained_variance_ratio_.sum()) >= 0.98
    assert aam.background_.shape == (288, 360, 3) and aam.background_.dtype == np.uint8


def test_appearance_from_shape_gives_the_shape_back(aam, one_clip):
    b_s = aam.shape_model_.transform(one_clip)["trajectory"].values[0, :5]
    c = aam.appearance_from_shape(b_s)
    b_s2, _ = aam._split(c)
    # least squares: exact only within the span of the shape block of the combined modes
    resid = np.linalg.norm(b_s2 - b_s) / np.linalg.norm(b_s)
    assert resid < 0.25


def test_mediapipe_landmarks_work_too(frames):
    """The face models take any scheme: here MediaPipe's 478 points (z ignored) on 25 frames."""
    from pathlib import Path

    from dynmodel.datasets import landmarks_dataset
    from dynmodel.face import synthesis

    points = np.load(Path(__file__).resolve().parents[1] / "data" / "grid_mediapipe478_lbbc2a_25frames.npy")
    ds = landmarks_dataset({"lbbc2a": points}, fps=25.0, scheme="mediapipe478")
    aam = AppearanceModel().fit(ds, {"lbbc2a": frames})
    assert aam.shape_model_.mean_.shape == (478, 2)
    idx, orig, rec = synthesis.reconstruct(aam, ds, {"lbbc2a": frames})
    assert len(idx) == 25 and np.mean([synthesis.psnr(o, r) for o, r in zip(orig, rec)]) > 30
