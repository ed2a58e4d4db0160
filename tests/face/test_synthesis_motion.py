import numpy as np
import pytest
from skimage.metrics import peak_signal_noise_ratio

from dynmodel.datasets import landmarks_dataset
from dynmodel.face import MotionSpace, project, synthesis
from dynmodel.face.procrustes import apply_pose


def test_render_gives_a_whole_frame(aam):
    frame = synthesis.render(aam, np.zeros(aam.n_modes_))
    assert frame.shape == (288, 360, 3) and frame.dtype == np.uint8
    # outside the face the background is untouched
    assert np.array_equal(frame[:40], aam.background_[:40])
    # the mean face differs from the +2 SD face of mode 1 only inside the face
    plus = synthesis.render(aam, aam.mode_parameters(1)[2])
    changed = np.abs(plus.astype(int) - frame.astype(int)).sum(axis=2) > 0
    assert 0 < changed.sum() < 0.25 * changed.size


def test_reconstruction_of_training_frames_is_close(aam, one_clip):
    idx, orig, rec = synthesis.reconstruct(aam, one_clip, use_own_frame=True)
    assert len(idx) == 75
    values = [synthesis.psnr(o, r) for o, r in zip(orig[::10], rec[::10])]
    assert min(values) > 30.0


def test_psnr_matches_scikit_image(rng):
    a = rng.integers(0, 256, size=(20, 30, 3)).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-5, 6, size=a.shape), 0, 255).astype(np.uint8)
    assert synthesis.psnr(a, b) == pytest.approx(peak_signal_noise_ratio(a, b, data_range=255))
    assert synthesis.psnr(a, a) == np.inf


def test_synthesize_a_sequence_with_a_missing_frame(aam, one_clip):
    traj = aam.transform(one_clip).isel(frame=slice(0, 4))
    traj["n_frames"][:] = 4
    traj["trajectory"][0, 1] = np.nan
    traj["valid"][0, 1] = False
    frames = synthesis.synthesize(aam, traj, "lbbc2a")
    assert frames.shape == (4, 288, 360, 3)
    assert np.array_equal(frames[1], aam.background_)  # no face: the background alone
    with pytest.raises(ValueError, match="sequence"):
        synthesis.synthesize(aam, traj, "nope")


def test_shape_trajectories_drive_the_appearance(aam, one_clip):
    shape_traj = aam.shape_model_.transform(one_clip)
    frames = synthesis.synthesize(aam, shape_traj, "lbbc2a")
    assert frames.shape == (75, 288, 360, 3)


def test_the_same_movement_has_the_same_motion_parameters_for_everyone(rng):
    """Two speakers with different faces making the same movement (in their own pose) get the same trajectory."""
    base_a, base_b = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    base_a -= base_a.mean(axis=0)
    base_b = base_a + 0.3 * base_b  # a different face, of the same size (movement is measured relative to size)
    base_b -= base_b.mean(axis=0)
    base_b *= np.linalg.norm(base_a) / np.linalg.norm(base_b)
    movement = 0.05 * rng.normal(size=(3, 20, 2))  # three independent movements
    weights = rng.normal(size=(60, 3))
    moves = np.einsum("fk,kpd->fpd", weights, movement)
    moves -= moves.mean(axis=0)
    poses_a = np.column_stack([np.full(60, 80.0), rng.normal(0, 0.05, 60), 180 + rng.normal(0, 2, 60), np.full(60, 140.0)])
    poses_b = np.column_stack([np.full(60, 95.0), rng.normal(0, 0.05, 60), np.full(60, 170.0), 150 + rng.normal(0, 2, 60)])
    seqs = {"a1": apply_pose(base_a + moves, poses_a), "b1": apply_pose(base_b + moves, poses_b)}
    names = [f"p{i}" for i in range(20)]
    ds = landmarks_dataset(seqs, fps=25.0, scheme="toy", landmark_names=names, regions=["mouth"] * 20,
                           speakers=["A", "B"])
    space = MotionSpace(n_modes=3).fit(ds)
    traj = space.transform(ds)["trajectory"].values
    # the same up to what aligning two different faces changes (a first-order effect of the face difference)
    np.testing.assert_allclose(traj[0], traj[1], atol=0.1 * np.abs(traj).max())
    for k in range(3):
        assert np.corrcoef(traj[0, :, k], traj[1, :, k])[0, 1] > 0.97
    assert float(space.explained_variance_ratio_.sum()) > 0.99
    # and each speaker's motion is centred on their own mean
    np.testing.assert_allclose(traj.mean(axis=1), 0.0, atol=1e-10)


def test_motion_transfer_and_rendering(grid):
    two = grid.sel(sequence=["lbbc2a", "swiz3n"])
    space = MotionSpace().fit(two)
    traj = space.transform(two)
    back = space.inverse_transform(traj)
    assert np.nanmax(np.abs(back["landmarks"].values - two["landmarks"].values)) < 1.5  # pixels, 95 % kept
    on_b = space.inverse_transform(traj, speaker="swiz3n")  # lbbc2a's movement on swiz3n's face
    assert on_b["landmarks"].shape == back["landmarks"].shape
    with pytest.raises(ValueError, match="not seen in fit"):
        space.inverse_transform(traj, speaker="nobody")


def test_render_motion_on_own_and_other_speaker(grid, aam):
    two = grid.sel(sequence=["lbbc2a", "swiz3n"])
    space = MotionSpace().fit(two)
    traj = space.transform(two).isel(frame=slice(0, 3))
    traj["n_frames"][:] = 3
    own = synthesis.render_motion(space, aam, traj, "lbbc2a")
    moved = synthesis.render_motion(space, aam, traj.drop_vars(["scale", "rotation", "translation_x", "translation_y"]),
                                    "swiz3n", speaker="lbbc2a")  # swiz3n's movement, lbbc2a's face and pose
    assert own.shape == moved.shape == (3, 288, 360, 3)


def test_mode_images(aam):
    shape_imgs = synthesis.mode_images(aam, "shape", modes=(1, 2))
    app_imgs = synthesis.mode_images(aam, "appearance", modes=(1,))
    assert set(shape_imgs) == {1, 2} and shape_imgs[1].shape[0] == 3
    minus, mean, plus = (im.astype(int) for im in app_imgs[1])
    assert np.abs(plus - mean).mean() > 0.5 and np.abs(minus - mean).mean() > 0.5
    with pytest.raises(ValueError, match="modes"):
        synthesis.mode_images(aam, "shape", modes=(999,))


def test_per_frame_api_agrees_with_the_sequence_api(grid, aam, one_clip):
    shapes = one_clip["landmarks"].values[0, :3].astype(float)
    b, pose = aam.shape_model_.project_shapes(shapes)
    traj = aam.shape_model_.transform(one_clip)
    np.testing.assert_allclose(b, traj["trajectory"].values[0, :3])
    np.testing.assert_allclose(aam.shape_model_.shapes_from_parameters(b[:1], pose[0])[0],
                               aam.shape_model_.inverse_transform(traj)["landmarks"].values[0, 0], atol=1e-9)
    two = grid.sel(sequence=["lbbc2a", "swiz3n"])
    space = MotionSpace().fit(two)
    mt = space.transform(two).isel(frame=slice(0, 2))
    mt["n_frames"][:] = 2
    seq = synthesis.render_motion(space, aam, mt, "lbbc2a")
    pose0 = [float(mt[v].values[0, 1]) for v in ("scale", "rotation", "translation_x", "translation_y")]
    one = synthesis.render_motion_frame(space, aam, mt["trajectory"].values[0, 1], "lbbc2a", pose=pose0)
    np.testing.assert_array_equal(seq[1], one)
