import numpy as np
import pytest

from dynmodel import datasets


def test_padding_and_mask():
    a = np.arange(8.0).reshape(4, 2)
    b = np.ones((3, 2))
    b[1] = np.nan
    ds = datasets.trajectories_dataset({"a": a, "b": b}, fps=25.0)
    assert ds["valid"].values.tolist() == [[True] * 4, [True, False, True, False]]
    assert np.isnan(ds["trajectory"].values[1, 3]).all()
    np.testing.assert_array_equal(datasets.sequence_array(ds, "a", "trajectory"), a)
    assert datasets.sequence_array(ds, "b", "trajectory").shape == (3, 2)
    assert ds["mode"].values.tolist() == [1, 2]


def test_landmarks_from_grid(grid_landmarks):
    ds = grid_landmarks
    assert dict(ds.sizes) == {"sequence": 11, "frame": 75, "landmark": 68, "axis": 2}
    # the one missed dlib detection in bbaf2n is the only invalid frame
    assert int((~ds["valid"]).sum()) == 1
    assert set(ds["region"].values) == {"jaw", "brows", "nose", "eyes", "mouth"}


@pytest.mark.parametrize(
    "sequences, message",
    [
        ({}, "non-empty mapping"),
        ({"a": np.zeros((3, 2)), "b": np.zeros((3, 3))}, "sequence 'b' has shape"),
        ({"a": np.zeros(3)}, "expected a 2-d array"),
        ({"a": np.zeros((0, 2))}, "sequence 'a' has no frames"),
        ({"a": np.full((2, 2), np.inf)}, "infinite values"),
    ],
)
def test_bad_input(sequences, message):
    with pytest.raises((ValueError, TypeError), match=message):
        datasets.trajectories_dataset(sequences, fps=25.0)


def test_landmark_count_must_match_scheme():
    with pytest.raises(ValueError, match="68"):
        datasets.landmarks_dataset({"a": np.zeros((2, 49, 2))}, fps=25.0, scheme="dlib68")
