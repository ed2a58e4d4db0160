"""Bad input: landmark sets of different sizes, a video shorter than its landmarks, frames with no face."""

import numpy as np
import pytest

from dynmodel.datasets import landmarks_dataset
from dynmodel.face import AppearanceModel, ShapeModel, TextureModel, fit_face_models, project
from dynmodel.io import media
from dynmodel.landmarks.formats import to_paper49


def test_landmark_sets_of_different_sizes(grid):
    model = ShapeModel().fit(grid)
    with pytest.raises(ValueError, match="landmark coordinates differ from those seen in fit"):
        model.transform(to_paper49(grid))
    with pytest.raises(ValueError, match="same"):
        landmarks_dataset({"a": np.zeros((3, 68, 2)), "b": np.zeros((3, 49, 2))}, fps=25.0, scheme="dlib68")


def test_video_shorter_than_its_landmarks(one_clip):
    frames = media.read_video(str(one_clip["source"].values[0]), max_frames=50).frames
    with pytest.raises(ValueError, match="has 50 frames, shorter than its 75 frames of landmarks"):
        TextureModel().fit(one_clip, {"lbbc2a": frames})


def test_frame_with_no_face_is_left_out_and_reported(grid):
    """bbaf2n's first frame has no face: it is NaN and invalid in every output, and fits ignore it."""
    bbaf = grid.sel(sequence=["bbaf2n"])
    assert not bool(bbaf["valid"][0, 0])
    aam = AppearanceModel().fit(bbaf)
    assert aam.n_samples_ == 74
    traj = aam.transform(bbaf)
    assert not bool(traj["valid"][0, 0]) and np.isnan(traj["trajectory"][0, 0]).all()
    assert bool(traj["valid"][0, 1:].all())
    back = aam.inverse_transform(traj)
    assert np.isnan(back["landmarks"][0, 0]).all()


def test_too_few_frames_with_a_face(one_clip):
    empty = one_clip.copy()
    empty["landmarks"] = one_clip["landmarks"].where(one_clip["frame"] < 1)
    empty["valid"] = one_clip["valid"] & (one_clip["frame"] < 1)
    with pytest.raises(ValueError, match="at least 2 frames"):
        ShapeModel().fit(empty)


def test_a_single_speaker_without_video(one_clip):
    no_source = one_clip.assign_coords(source=("sequence", [""]))
    with pytest.raises(ValueError, match="no video for sequence 'lbbc2a'"):
        TextureModel().fit(no_source)
    with pytest.raises(TypeError, match="videos"):
        TextureModel().fit(one_clip, ["not", "a", "mapping"])


def test_unknown_space_and_speaker(grid):
    two = grid.sel(sequence=["lbbc2a", "swiz3n"])
    models = fit_face_models(two.sel(sequence=["lbbc2a"]))
    with pytest.raises(ValueError, match="space"):
        project(models, two, space="texture")
    with pytest.raises(ValueError, match="not seen in fit"):
        project(models, two, space="motion")
    with pytest.raises(ValueError, match="no appearance model"):
        project(models, two, space="appearance")
