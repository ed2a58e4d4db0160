import numpy as np
import pytest

from dynmodel import data, schema
from dynmodel.datasets import landmarks_dataset
from dynmodel.landmarks import formats
from dynmodel.landmarks.schemes import DLIB68_TO_PAPER49
from tests.landmarks.conftest import DATA


def test_bundled_npz_reads_as_a_valid_landmarks_dataset():
    ds = formats.read_landmark_arrays(data.grid_landmarks_path(), fps=25.0)
    assert schema.check(ds, "landmarks") == []
    raw = np.load(data.grid_landmarks_path())
    np.testing.assert_array_equal(ds["landmarks"].sel(sequence="swiz3n").values, raw["swiz3n"])
    assert int((~ds["valid"]).sum()) == 1 and not bool(ds["valid"].sel(sequence="bbaf2n")[0])


def test_npy_and_mediapipe_style_arrays(tmp_path, rng):
    arr = np.load(DATA / "grid_mediapipe478_lbbc2a_25frames.npy")[:5]
    np.save(tmp_path / "clip.npy", arr)
    ds = formats.read_landmark_arrays(tmp_path / "clip.npy", fps=30.0)
    assert ds.attrs["scheme"] == "mediapipe478" and list(ds["axis"].values) == ["x", "y", "z"]
    assert ds["sequence"].values.tolist() == ["clip"] and ds.attrs["fps"] == 30.0
    assert set(ds["region"].values) == {"jaw", "brows", "nose", "eyes", "mouth"}


def test_landmark_sets_of_different_sizes_are_refused(tmp_path, rng):
    np.savez(tmp_path / "mixed.npz", a=rng.normal(size=(3, 68, 2)), b=rng.normal(size=(3, 49, 2)))
    with pytest.raises(ValueError, match="different sizes"):
        formats.read_landmark_arrays(tmp_path / "mixed.npz")
    np.savez(tmp_path / "odd.npz", a=rng.normal(size=(3, 50, 2)))
    with pytest.raises(ValueError, match="known schemes"):
        formats.read_landmark_arrays(tmp_path / "odd.npz")
    (tmp_path / "bad.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        formats.read_landmark_arrays(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        formats.read_landmark_arrays(tmp_path / "none.npz")


def test_openface_csv():
    ds = formats.read_openface_csv(DATA / "openface_lbbc2a_6frames.csv", name="lbbc2a")
    assert schema.check(ds, "landmarks") == []
    assert ds.attrs["fps"] == 25.0 and ds.sizes["frame"] == 6
    assert ds["valid"].values[0].tolist() == [True, True, True, False, True, True]
    dlib = np.load(data.grid_landmarks_path())["lbbc2a"][:6]
    got = ds["landmarks"].values[0]
    ok = ds["valid"].values[0]
    np.testing.assert_allclose(got[ok], dlib[ok] + 0.3, atol=0.051)
    assert np.isnan(got[3]).all()


def test_openface_csv_that_is_not_one(tmp_path):
    (tmp_path / "x.csv").write_text("frame, timestamp, x_0\n1, 0.0, 3\n")
    with pytest.raises(ValueError, match="missing columns"):
        formats.read_openface_csv(tmp_path / "x.csv")


def test_paper49_mapping(grid68):
    ds49 = formats.to_paper49(grid68)
    assert ds49.attrs["scheme"] == "paper49" and ds49.sizes["landmark"] == 49
    np.testing.assert_array_equal(ds49["landmarks"].values, grid68["landmarks"].values[:, :, DLIB68_TO_PAPER49])
    names = ds49["landmark_name"].values.tolist()
    assert not any(n.startswith("jaw") for n in names)
    assert "mouth_inner_0" not in names and "mouth_inner_4" not in names  # dlib 60 and 64
    with pytest.raises(ValueError, match="dlib68"):
        formats.to_paper49(ds49.assign_attrs(scheme="mediapipe478"))


def test_gap_interpolation_is_explicit_and_reported(rng):
    seq = rng.normal(size=(10, 68, 2)) + 100
    truth = seq.copy()
    seq[0] = np.nan  # at the start: not filled
    seq[4:6] = np.nan  # a 2-frame gap: filled
    seq[7] = np.linspace(seq[6], seq[8], 3)[1]  # so that frame 7 is on the line for a later check
    truth[7] = seq[7]
    seq[7] = np.nan  # a 1-frame gap: filled exactly (the point is on the line)
    ds = landmarks_dataset({"s": seq}, fps=25.0, scheme="dlib68")
    out = formats.interpolate_gaps(ds, max_gap=2)
    assert out["valid"].values[0].tolist() == [False] + [True] * 9
    assert out["interpolated"].values[0].nonzero()[0].tolist() == [4, 5, 7]
    assert "filled 3 frame(s) in 1 sequence(s) (s)" in out.attrs["gap_interpolation"]
    np.testing.assert_allclose(out["landmarks"].values[0, 7], truth[7])
    np.testing.assert_allclose(out["landmarks"].values[0, 4], seq[3] + (seq[6] - seq[3]) / 3)
    assert schema.check(out, "landmarks") == []
    short = formats.interpolate_gaps(ds, max_gap=1)
    assert short["interpolated"].values[0].nonzero()[0].tolist() == [7]
    with pytest.raises(ValueError, match="max_gap"):
        formats.interpolate_gaps(ds, max_gap=0)
