"""Landmark files a person writes: .pts (iBUG) and CSV, read, write, merge."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dynmodel.landmarks import corrections as C

coords = arrays(np.float64, st.tuples(st.integers(1, 70), st.just(2)),
                elements=st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False))


@settings(max_examples=40, deadline=None)
@given(points=coords, one_based=st.booleans())
def test_pts_round_trip_is_exact(tmp_path_factory, points, one_based):
    path = C.write_pts(tmp_path_factory.mktemp("pts") / "a.pts", points, one_based=one_based)
    back = C.read_pts(path, one_based=one_based)
    if one_based:
        np.testing.assert_allclose(back, points, atol=1e-9)
    else:
        np.testing.assert_array_equal(back, points)


def test_pts_file_as_written_by_hand(tmp_path):
    path = tmp_path / "mean.pts"
    path.write_text("version: 1\nn_points:  3\n{\n10 20\n30.5 40.25\n  1e2 7 \n}\n")
    np.testing.assert_array_equal(C.read_pts(path), [[10, 20], [30.5, 40.25], [100, 7]])
    np.testing.assert_array_equal(C.read_pts(path, one_based=True), [[9, 19], [29.5, 39.25], [99, 6]])


@pytest.mark.parametrize("text, match", [
    ("version: 1\nn_points: 3\n{\n1 2\n3 4\n}\n", "says n_points: 3 but holds 2 rows"),
    ("version: 1\n{\n1 2\n}\n", "not an iBUG .pts file"),
    ("version: 1\nn_points: 1\n{\n1 a\n}\n", "not two numbers"),
    ("version: 1\nn_points: 1\n{\n1 nan\n}\n", "NaN"),
])
def test_bad_pts_files_say_what_is_wrong(tmp_path, text, match):
    path = tmp_path / "bad.pts"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        C.read_pts(path)


def test_missing_files_raise_file_not_found(tmp_path):
    for read in (C.read_pts, C.read_landmarks_file, C.read_corrections):
        with pytest.raises(FileNotFoundError):
            read(tmp_path / "nothing.pts")


def test_mean_landmarks_csv(tmp_path):
    path = tmp_path / "mean.csv"
    path.write_text("landmark,x,y\n1,3.5,4\n0,1,2\n")
    np.testing.assert_array_equal(C.read_landmarks_file(path), [[1, 2], [3.5, 4]])
    path.write_text("landmark,x,y\n0,1,2\n0,3,4\n")
    with pytest.raises(ValueError, match="every point once"):
        C.read_landmarks_file(path)
    path.write_text("point,x,y\n0,1,2\n")
    with pytest.raises(ValueError, match="missing \\['landmark'\\]"):
        C.read_landmarks_file(path)
    other = tmp_path / "mean.txt"
    other.write_text("x")
    with pytest.raises(ValueError, match="allowed are .pts or .csv"):
        C.read_landmarks_file(other)


def test_corrections_csv_partial_and_duplicates(tmp_path):
    path = tmp_path / "fix.csv"
    path.write_text("frame,landmark,x,y\n4,2,1.1,2.2\n4,0,3.3,4.4\n7,1,5,6\n")
    fixes = C.read_corrections(path, n_landmarks=3)
    assert sorted(fixes) == [4, 7]
    np.testing.assert_array_equal(fixes[4], [[3.3, 4.4], [np.nan, np.nan], [1.1, 2.2]])
    path.write_text("frame,landmark,x,y\n4,2,1,2\n4,2,1,3\n")
    with pytest.raises(ValueError, match="given twice"):
        C.read_corrections(path, n_landmarks=3)
    path.write_text("frame,landmark,x,y\n-1,2,1,2\n")
    with pytest.raises(ValueError, match="count from 0"):
        C.read_corrections(path, n_landmarks=3)
    path.write_text("frame,landmark,x,y\n1,2,1,\n")
    with pytest.raises(ValueError, match="line 2"):
        C.read_corrections(path, n_landmarks=3)


def test_corrections_from_a_folder_of_pts(tmp_path):
    C.write_pts(tmp_path / "clip_0012.pts", [[1.0, 2.0], [3.0, 4.0]])
    C.write_pts(tmp_path / "clip_0003.pts", [[5.0, 6.0], [7.0, 8.0]])
    fixes = C.read_corrections(tmp_path, n_landmarks=2)
    assert sorted(fixes) == [3, 12]
    np.testing.assert_array_equal(fixes[12], [[1, 2], [3, 4]])
    C.write_pts(tmp_path / "noframe.pts", [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(ValueError, match="must end in its frame number"):
        C.read_corrections(tmp_path)


@pytest.mark.parametrize("name", ["template.csv", "template_folder"])
def test_template_reads_back_exactly(tmp_path, name):
    rng = np.random.default_rng(3)
    lms = rng.uniform(0, 300, size=(10, 5, 2))
    path = C.write_corrections_template(tmp_path / name, lms, frames=[2, 7])
    fixes = C.read_corrections(path, n_landmarks=5)
    assert sorted(fixes) == [2, 7]
    np.testing.assert_array_equal(fixes[7], lms[7])
    merged, corrected = C.merge_corrections(lms, fixes)
    np.testing.assert_array_equal(merged, lms)
    assert corrected.sum() == 10


def test_merge_puts_exact_values_and_leaves_the_rest():
    lms = np.random.default_rng(4).uniform(0, 100, (6, 3, 2))
    fix = np.full((3, 2), np.nan)
    fix[1] = (12.3, 45.6)
    merged, corrected = C.merge_corrections(lms, {4: fix})
    assert merged[4, 1, 0] == 12.3 and merged[4, 1, 1] == 45.6
    np.testing.assert_array_equal(np.delete(merged.reshape(-1, 2), 4 * 3 + 1, axis=0),
                                  np.delete(lms.reshape(-1, 2), 4 * 3 + 1, axis=0))
    assert corrected.sum() == 1 and corrected[4, 1]


def test_anchors_interpolate_the_error_between_corrected_frames():
    lms = np.zeros((7, 1, 2))
    merged, _ = C.merge_corrections(lms, {1: np.array([[2.0, 0.0]]), 5: np.array([[6.0, 0.0]])}, anchor_radius=4)
    # frames 2-4: error interpolated 2 -> 6, tapered by 1 - d/4 (d = distance to nearest correction)
    expected = [2.0 * 0.75, 2.0, 3.0 * 0.75, 4.0 * 0.5, 5.0 * 0.75, 6.0, 6.0 * 0.75]
    np.testing.assert_allclose(merged[:, 0, 0], expected)
    np.testing.assert_array_equal(merged[:, 0, 1], 0.0)


def test_merge_refuses_mismatched_input():
    lms = np.zeros((4, 3, 2))
    with pytest.raises(ValueError, match="has 2 points, but the landmarks have 3"):
        C.merge_corrections(lms, {1: np.zeros((2, 2))})
    with pytest.raises(ValueError, match="frame 4 is outside 0..3"):
        C.merge_corrections(lms, {4: np.zeros((3, 2))})
    with pytest.raises(ValueError, match="'landmarks'"):
        C.merge_corrections(np.zeros((4, 3)), {})
