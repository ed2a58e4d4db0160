"""Groupwise registration and landmark propagation, on frames made from one real GRID image."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from dynmodel import data
from dynmodel.io import media, store
from dynmodel.landmarks import groupwise as G
from dynmodel.landmarks import registration as R

SCALE = 0.5  # 180x144: keeps the tests fast
N_FRAMES = 6


def _smooth_fields(rng, n, h, w, amplitude):
    gy, gx = np.mgrid[0:h, 0:w].astype(float)
    u = np.zeros((n, h, w, 2))
    for k in range(n):
        for c in range(2):
            for _ in range(3):
                cx, cy = rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h
                s = rng.uniform(0.1, 0.25) * w
                u[k, ..., c] += rng.uniform(-amplitude, amplitude) * np.exp(
                    -((gx - cx) ** 2 + (gy - cy) ** 2) / (2 * s * s))
    return u - u.mean(axis=0)  # the base image is the group's average shape


def _frames_from(image, u):
    """frame_n(z) = image(z + w_n(z)), w_n the inverse of u_n (scipy, independent of the code)."""
    h, w = image.shape[:2]
    gy, gx = np.mgrid[0:h, 0:w].astype(float)
    frames = []
    for un in u:
        wv = -un.copy()
        for _ in range(60):
            wv = -np.stack([ndimage.map_coordinates(un[..., c], [gy + wv[..., 1], gx + wv[..., 0]],
                                                    order=1, mode="nearest") for c in range(2)], -1)
        fr = np.stack([ndimage.map_coordinates(image[..., ch].astype(float), [gy + wv[..., 1], gx + wv[..., 0]],
                                               order=3, mode="nearest") for ch in range(3)], -1)
        frames.append(np.clip(np.rint(fr), 0, 255).astype(np.uint8))
    return np.stack(frames)


@pytest.fixture(scope="module")
def synthetic():
    import cv2

    image = media.read_video(data.grid_video_path("lbbc2a"), max_frames=1).frames[0]
    image = cv2.resize(image, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_AREA)
    h, w = image.shape[:2]
    u = _smooth_fields(np.random.default_rng(0), N_FRAMES, h, w, amplitude=1.5)
    frames = _frames_from(image, u)
    landmarks = np.load(data.grid_landmarks_path())["lbbc2a"][0] * SCALE
    reg = R.register_groupwise(frames, n_iterations=6, fps=25.0, progress=False)
    face = np.zeros((h, w), bool)
    face[int(0.15 * h): int(0.85 * h), int(0.25 * w): int(0.75 * w)] = True
    return dict(image=image, u=u, frames=frames, landmarks=landmarks, reg=reg, face=face)


def test_recovered_maps_match_the_known_deformations(synthetic):
    err = np.linalg.norm(synthetic["reg"]["displacement"].values - synthetic["u"], axis=-1)[:, synthetic["face"]]
    magnitude = np.linalg.norm(synthetic["u"], axis=-1)[:, synthetic["face"]]
    # tolerance: median 0.2 px, 95th percentile 0.5 px (the known maps move up to ~3 px)
    assert np.percentile(magnitude, 95) > 1.0
    assert np.median(err) < 0.2
    assert np.percentile(err, 95) < 0.5


def test_propagated_landmarks_match_the_known_ones(synthetic):
    lm, u = synthetic["landmarks"], synthetic["u"]
    known = np.stack([lm + np.stack([ndimage.map_coordinates(un[..., c], [lm[:, 1], lm[:, 0]], order=1)
                                     for c in range(2)], -1) for un in u])
    got = G.propagate_landmarks(synthetic["reg"], lm)
    assert np.abs(got - known).max() < 0.5  # pixels, every landmark of every frame
    assert np.abs(known - lm).max() > 1.0  # and the landmarks did move


def test_deformations_average_to_zero_and_the_mean_gets_sharper(synthetic):
    reg = synthetic["reg"]
    assert np.abs(reg["displacement"].values.mean(axis=0)).max() < 0.05
    sharp = reg["sharpness"].values
    assert sharp.max() > sharp[0] * 1.1
    gray_base = R._gray(synthetic["image"].astype(float))
    best = R._gray(reg["mean_image"].values[int(np.argmax(sharp))])
    first = R._gray(reg["mean_image"].values[0])
    face = synthetic["face"]
    assert np.abs(best - gray_base)[face].mean() < 0.5 * np.abs(first - gray_base)[face].mean()


def test_deformations_dataset_is_valid_and_round_trips(synthetic, tmp_path):
    reg = G.flag_frames(synthetic["reg"], synthetic["frames"], synthetic["landmarks"])
    path = store.save_dataset(reg, tmp_path / "reg.nc", kind="deformations")
    back = store.open_dataset(path, kind="deformations")
    assert np.abs(back["displacement"].values - reg["displacement"].values).max() <= 0.0051
    np.testing.assert_array_equal(back["flagged"].values, reg["flagged"].values)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 29), st.floats(0, 19)), min_size=1, max_size=8))
def test_bilinear_sampling_matches_scipy(points):
    field = np.random.default_rng(1).normal(size=(20, 30, 2))
    xy = np.array(points)
    want = np.stack([ndimage.map_coordinates(field[..., c], [xy[:, 1], xy[:, 0]], order=1) for c in range(2)], -1)
    np.testing.assert_allclose(G._bilinear(field, xy), want, atol=1e-9)


def test_landmarks_to_mean_space_inverts_propagation(synthetic):
    disp = synthetic["reg"]["displacement"].values
    q = G.propagate_landmarks(disp, synthetic["landmarks"])[2]
    p = G.landmarks_to_mean_space(disp[2], q)
    np.testing.assert_allclose(p, synthetic["landmarks"], atol=1e-3)


def test_inverse_displacement_composes_to_identity():
    h, w = 30, 40
    gy, gx = np.mgrid[0:h, 0:w].astype(float)
    u = np.stack([2 * np.sin(gy / 9.0), 1.5 * np.cos(gx / 11.0)], -1).astype(np.float32)
    v = R.invert_displacement(u)
    # y + v(y) + u(y + v(y)) = y, with u sampled by scipy
    back = v + np.stack([ndimage.map_coordinates(u[..., c], [gy + v[..., 1], gx + v[..., 0]], order=1, mode="nearest")
                         for c in range(2)], -1)
    assert np.abs(back[3:-3, 3:-3]).max() < 0.02


def test_jacobian_determinant_of_affine_maps_and_folds():
    h, w = 12, 14
    gy, gx = np.mgrid[0:h, 0:w].astype(float)
    a = np.array([[0.2, 0.1], [-0.05, 0.3]])  # x -> x + A x
    u = np.stack([a[0, 0] * gx + a[0, 1] * gy, a[1, 0] * gx + a[1, 1] * gy], -1)
    np.testing.assert_allclose(R.jacobian_determinant(u), np.linalg.det(np.eye(2) + a))
    fold = np.zeros((h, w, 2)); fold[..., 0] = -2.0 * gx  # x -> -x: folds everywhere
    assert (R.jacobian_determinant(fold) <= 0).all()


def test_robust_threshold_flags_the_outlier_only():
    rng = np.random.default_rng(2)
    values = np.r_[rng.normal(2.0, 0.1, 50), 5.0]
    t = G.robust_threshold(values, k=3.0)
    assert np.flatnonzero(values > t).tolist() == [50]
    assert not (np.full(10, 1.5) > G.robust_threshold(np.full(10, 1.5))).any()


def test_a_blink_is_flagged(synthetic):
    frames = synthetic["frames"].copy()
    lm = synthetic["landmarks"]
    eye = lm[36:42].mean(axis=0).astype(int)
    frames[3, eye[1] - 3: eye[1] + 4, eye[0] - 6: eye[0] + 7] = frames[3, eye[1] - 8, eye[0]]  # eyelid shut
    reg = R.register_groupwise(frames, n_iterations=3, fps=25.0, progress=False)
    reg = G.flag_frames(reg, frames, lm)
    assert reg["flagged"].values[3]
    assert reg["residual"].values[3] == reg["residual"].values.max()


def test_lucas_kanade_follows_a_translation(synthetic):
    import cv2

    image = synthetic["image"]
    shifts = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5]])
    frames = np.stack([cv2.warpAffine(image, np.float32([[1, 0, dx], [0, 1, dy]]), image.shape[1::-1],
                                      flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE) for dx, dy in shifts])
    pts = synthetic["landmarks"][17:48]
    tracked = G.track_lucas_kanade(frames, pts)
    np.testing.assert_allclose(tracked - pts, np.broadcast_to(shifts[:, None], tracked.shape), atol=0.3)


# ---- landmark_video end to end, corrections, and bad input -------------------------------------

@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clip")
    video = media.read_video(data.grid_video_path("lbbc2a"), max_frames=8)
    path = media.write_video(folder / "short.mp4", video.frames, fps=25.0)
    mean_lm = np.load(data.grid_landmarks_path())["lbbc2a"][0].astype(np.float64)
    csv = folder / "mean.csv"
    csv.write_text("landmark,x,y\n" + "".join(f"{k},{float(x)!r},{float(y)!r}\n" for k, (x, y) in enumerate(mean_lm)))
    lds, reg = G.landmark_video(path, mean_landmarks=csv, n_iterations=2, progress=False)
    return dict(folder=folder, path=path, mean_lm=mean_lm, csv=csv, lds=lds, reg=reg)


def test_landmark_video_gives_valid_datasets(clip, tmp_path):
    lds, reg = clip["lds"], clip["reg"]
    assert dict(lds.sizes) == {"sequence": 1, "frame": 8, "landmark": 68, "axis": 2}
    assert lds.attrs["scheme"] == "dlib68"
    store.save_dataset(lds, tmp_path / "lm.nc", kind="landmarks")
    store.save_dataset(reg, tmp_path / "reg.nc", kind="deformations")
    np.testing.assert_allclose(lds["landmarks"].values[0], G.propagate_landmarks(reg, clip["mean_lm"]))


def test_a_corrected_frame_comes_back_exactly_as_written(clip):
    fixes = clip["folder"] / "fix.csv"
    # numbers a person would type, some not exactly representable in binary
    fixes.write_text("frame,landmark,x,y\n5,57,181.3,243.7\n5,58,176.1,241.9\n2,0,100.01,150.0\n")
    lds, reg = G.landmark_video(clip["path"], mean_landmarks=clip["csv"], corrections=fixes,
                                registration=clip["reg"], progress=False, anchor_radius=0)
    got = lds["landmarks"].values[0]
    assert got[5, 57, 0] == 181.3 and got[5, 57, 1] == 243.7
    assert got[5, 58, 0] == 176.1 and got[5, 58, 1] == 241.9
    assert got[2, 0, 0] == 100.01 and got[2, 0, 1] == 150.0
    assert lds.attrs["corrected_frames"] == "2,5"
    assert reg["corrected"].values.tolist() == [False, False, True, False, False, True, False, False]
    # points not corrected, in frames far from any correction, are unchanged
    np.testing.assert_array_equal(got[5, :57], clip["lds"]["landmarks"].values[0, 5, :57])
    np.testing.assert_array_equal(got[0], clip["lds"]["landmarks"].values[0, 0])


def test_a_one_frame_video_is_refused(tmp_path, clip):
    one = media.read_video(clip["path"], max_frames=1)
    path = media.write_video(tmp_path / "one.mp4", one.frames, fps=25.0)
    with pytest.raises(ValueError, match="at least 2"):
        G.landmark_video(path, mean_landmarks=clip["csv"], progress=False)
    with pytest.raises(ValueError, match="at least 2"):
        R.register_groupwise(one.frames, fps=one.fps, progress=False)


def test_landmarks_outside_the_image_are_refused(clip):
    bad = clip["mean_lm"].copy()
    bad[3] = (400.0, 10.0)
    with pytest.raises(ValueError, match=r"landmark\(s\) \[3\] lie outside the 360x288 image"):
        G.landmark_video(clip["path"], mean_landmarks=bad, registration=clip["reg"], progress=False)


def test_mismatched_landmark_counts_are_refused(clip):
    fixes = clip["folder"] / "short_0003.pts"
    fixes.write_text("version: 1\nn_points: 2\n{\n1 2\n3 4\n}\n")
    with pytest.raises(ValueError, match="has 2 points, expected 68"):
        G.landmark_video(clip["path"], mean_landmarks=clip["csv"], corrections=fixes,
                         registration=clip["reg"], progress=False)
    with pytest.raises(ValueError, match="outside 0..67"):
        csv = clip["folder"] / "too_many.csv"
        csv.write_text("frame,landmark,x,y\n1,70,3.0,4.0\n")
        G.landmark_video(clip["path"], mean_landmarks=clip["csv"], corrections=csv,
                         registration=clip["reg"], progress=False)
    with pytest.raises(ValueError, match="frame 9 is outside 0..7"):
        csv = clip["folder"] / "late.csv"
        csv.write_text("frame,landmark,x,y\n9,1,3.0,4.0\n")
        G.landmark_video(clip["path"], mean_landmarks=clip["csv"], corrections=csv,
                         registration=clip["reg"], progress=False)


def test_bad_parameters_name_themselves(synthetic):
    frames = synthetic["frames"]
    with pytest.raises(ValueError, match="'flow'"):
        R.register_groupwise(frames, flow="lucas", fps=25.0, progress=False)
    with pytest.raises(ValueError, match="'n_iterations'"):
        R.register_groupwise(frames, n_iterations=0, fps=25.0, progress=False)
    with pytest.raises(ValueError, match="needs 'fps'.*never guessed"):  # plain frames carry no rate
        R.register_groupwise(frames, progress=False)
    with pytest.raises(ValueError, match="'frames'"):
        R.register_groupwise(frames[..., :2], fps=25.0, progress=False)
    with pytest.raises(ValueError, match="'method'"):
        G.landmark_video("x.mp4", method="aam")


def test_register_video_and_the_mean_image_to_landmark(clip, tmp_path):
    import cv2

    reg = G.register_video(clip["path"], n_iterations=1, progress=False, max_frames=4)
    assert reg.sizes["frame"] == 4 and reg.attrs["source"] == str(clip["path"])
    path = G.save_mean_image(reg, tmp_path / "mean.png")
    image = cv2.imread(str(path))[..., ::-1]
    best = int(np.argmax(reg["sharpness"].values))
    assert np.abs(image.astype(float) - reg["mean_image"].values[best]).max() <= 0.5
    with pytest.raises(ValueError, match="tracker_model"):
        G.landmark_video(clip["path"], mean_landmarks=None, registration=clip["reg"], progress=False)


def test_corrections_stay_exact_with_anchors(clip):
    fixes = clip["folder"] / "fix_all.csv"
    lm = clip["lds"]["landmarks"].values[0, 4] + 0.7
    fixes.write_text("frame,landmark,x,y\n" + "".join(f"4,{k},{x!r},{y!r}\n" for k, (x, y) in enumerate(lm.tolist())))
    lds, _ = G.landmark_video(clip["path"], mean_landmarks=clip["csv"], corrections=fixes,
                              registration=clip["reg"], progress=False, anchor_radius=3)
    got = lds["landmarks"].values[0]
    np.testing.assert_array_equal(got[4], lm)
    before = clip["lds"]["landmarks"].values[0]
    # neighbours move part of the way (tapered: 2/3 at one frame, 1/3 at two), far frames not at all
    np.testing.assert_allclose(got[3] - before[3], 0.7 * 2 / 3, atol=1e-9)
    np.testing.assert_allclose(got[6] - before[6], 0.7 * 1 / 3, atol=1e-9)
    np.testing.assert_array_equal(got[0], before[0])


def test_propagate_from_anchors_follows_a_translation(synthetic):
    import cv2

    image = synthetic["image"]
    shifts = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5], [4.0, 2.0]])
    frames = np.stack([cv2.warpAffine(image, np.float32([[1, 0, dx], [0, 1, dy]]), image.shape[1::-1],
                                      flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE) for dx, dy in shifts])
    pts = synthetic["landmarks"][17:68]
    truth = pts[None] + shifts[:, None]
    start = np.zeros_like(truth)  # wrong everywhere except at the anchors
    start[[0, 4]] = truth[[0, 4]]
    got = G.propagate_from_anchors(frames, start, anchors=[0, 4], targets=[1, 2, 3], radius=3)
    np.testing.assert_allclose(got[1:4], truth[1:4], atol=0.3)
    np.testing.assert_array_equal(got[[0, 4]], truth[[0, 4]])
    far = G.propagate_from_anchors(frames, start, anchors=[0], targets=[4], radius=3)
    np.testing.assert_array_equal(far[4], start[4])  # no anchor within 3 frames: unchanged


def test_the_automatic_tracker_landmarks_the_mean_image(clip):
    from pathlib import Path

    from dynmodel.landmarks import tracker

    if not tracker.mediapipe_available():
        pytest.skip("the optional mediapipe package is not installed")
    model = Path(__file__).resolve().parents[1] / "data" / "models" / "face_landmarker.task"
    lds, reg = G.landmark_video(clip["path"], mean_landmarks=None, registration=clip["reg"],
                                tracker_model=model, progress=False)
    assert lds.attrs["scheme"] == "mediapipe478" and lds.sizes["landmark"] == 478
    # the mean image's MediaPipe mouth corners lie near dlib's (different schemes, same corners)
    mean_pts = reg["mean_landmarks"].values
    for mp_index, dlib_index in ((61, 48), (291, 54)):
        assert np.linalg.norm(mean_pts[mp_index] - clip["mean_lm"][dlib_index]) < 6.0


def test_lucas_kanade_method_starts_from_the_given_first_frame(clip):
    lds, reg = G.landmark_video(clip["path"], mean_landmarks=clip["mean_lm"], method="lucas-kanade",
                                registration=clip["reg"], progress=False)
    got = lds["landmarks"].values[0]
    np.testing.assert_allclose(got[0], clip["mean_lm"], atol=1e-4)  # float32 inside OpenCV
    assert "Lucas-Kanade" in lds.attrs["method"] and got.shape == (8, 68, 2)
