"""The real-frame path on real video: every condition as sharp as the source, α = 1 ≥ 40 dB, no second face.

Measured inside the face (its landmarks' convex hull grown by 10 %), frame by frame against the
source frame each output frame shows (``time_map``); see :mod:`dynmodel.rendering.quality`.
GRID (360x288, 25 fps, a nearly still head) and obama2s (1920x1080, 29.97 fps, head motion).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dynmodel as dm
from dynmodel.alignment.timemap import resample
from dynmodel.io import media
from dynmodel.rendering import manipulated_dataset, render_sequence
from dynmodel.rendering.quality import excess_edges, face_mask, psnr, sharpness
from dynmodel.rendering.realframe import FaceWarp, warp_frame

DATA = Path(__file__).parents[1] / "data"
POSES = ("scale", "rotation", "translation_x", "translation_y")


def _conditions(traj, name, fps, source):
    """0.5 / 1.0 / 1.5 amplitude (about the sequence's own mean), and a 1.3x slow-down at 1.5."""
    n = int(traj.n_frames.sel(sequence=name))
    x = traj.trajectory.sel(sequence=name).values[:n]
    pose = np.stack([traj[v].sel(sequence=name).values[:n] for v in POSES], 1)
    ok = np.isfinite(x).all(1)
    f = np.arange(n)
    x = np.stack([np.interp(f, f[ok], x[ok, m]) for m in range(x.shape[1])], 1)  # only read where tracked
    pose = np.stack([np.interp(f, f[ok], pose[ok, j]) for j in range(4)], 1)
    first, last = f[ok][0], f[ok][-1]  # obama2s: the tracker finds the face from frame 13
    mean = x[ok].mean(axis=0)
    span = np.arange(first, last + 1, dtype=float)
    out = {}
    for label, alpha, tm in (("0.5", 0.5, span), ("1.0", 1.0, span), ("1.5", 1.5, span),
                             ("1.5 slowed", 1.5, np.linspace(first, last, int(1.3 * len(span))))):
        src = resample(x, tm)
        p = np.stack([np.interp(tm, np.arange(n), pose[:, j]) for j in range(4)], 1)
        out[label] = manipulated_dataset({name: mean + alpha * (src - mean)}, {name: tm}, fps=fps,
                                         sources={name: source}, space="motion", manipulation=f"amplitude {label}",
                                         speakers={name: str(traj.speaker.sel(sequence=name).values)},
                                         source_trajectories={name: src}, poses={name: p})
    return out


def _check(out, frames, face, ds, name, label):
    """Per-frame sharpness ratio, PSNR and excess edges against the source frame shown."""
    tm = out.time_map
    n = int(ds.n_frames[0])
    src_p = ds.source_trajectory.values[0, :n]
    pose = np.stack([ds[v].values[0, :n] for v in POSES], 1)
    ratios, worst_edges, psnrs = [], 0.0, []
    for k in range(n):  # every frame: the worst is a frame between two source frames
        j = int(np.floor(tm[k] + 0.5))  # between frames: against the one frame moved there (the nearer; halves up)
        mask = face_mask(face.image_shape(src_p[k], pose[k]), frames.shape[1:3])
        ratios.append(sharpness(out.frames[k], mask) / sharpness(frames[j], mask))
        worst_edges = max(worst_edges, excess_edges(out.frames[k], frames[j], mask))
        if abs(tm[k] - j) < 1e-6:
            psnrs.append(psnr(out.frames[k], frames[j], mask))
    ratios = np.array(ratios)
    assert len(ratios) >= 5, label
    print(label, "sharpness / source: mean", ratios.mean().round(3), "min", ratios.min().round(3))
    # every frame within 10 % of its source frame's sharpness, also between two source frames (the
    # nearer one moved along the optical flow; a blend of two warped frames lost up to 0.3 here), and
    # the condition on average; a mouth squeezed to 0.5x packs its detail closer, which raises the
    # measure (up to 1.10 on obama2s): not blur, so one frame may go to 1.15
    assert 0.9 <= ratios.min() and ratios.mean() <= 1.1 and ratios.max() <= 1.15, (label, ratios.round(3))
    return worst_edges, min(psnrs)


@pytest.fixture(scope="module")
def grid_models():
    from dynmodel.landmarks.formats import load_grid_landmarks

    lm = dm.interpolate_gaps(load_grid_landmarks(["lbbc2a", "bbaf2n"]), max_gap=2)
    models = dm.fit_face_models(lm, progress=False)
    return models, dm.project(models, lm, space="motion")


@pytest.mark.slow
def test_grid_every_condition_is_as_sharp_as_the_source(grid_models):
    models, traj = grid_models
    name = "lbbc2a"
    source = str(traj.source.sel(sequence=name).values)
    frames = media.read_video(source).frames
    synth = dm.synthesiser(models)
    face = synth[str(traj.speaker.sel(sequence=name).values)].face_warp
    for label, ds in _conditions(traj, name, 25.0, source).items():
        out = render_sequence(ds, name, synthesiser=synth, source_frames=frames, audio=False)
        assert out.mode == "warp"
        edges, worst_psnr = _check(out, frames, face, ds, name, label)
        print(label, "excess edges", round(edges, 3)); assert edges < 0.1, (label, edges)
        if label == "1.0":
            assert out.attrs["control"] == "processed original" and worst_psnr >= 40.0


@pytest.mark.slow
def test_hd_head_motion_sharp_no_second_face():
    """obama2s (1080p, 29.97 fps, a moving head): warp path vs the old median-pose synthesis."""
    lm = dm.read_landmarks(DATA / "obama2s_dlib68_ours.npy", fps=29.97, speakers=["obama"],
                           sources=[str(DATA / "obama2s.mp4")])
    # frames 0-22 are a cross-fade from the previous shot (mean brightness 57 -> 0 -> 69): a face
    # model fitted on them learns the fade as if it came with the mouth's shape, so the study's
    # footage starts at frame 23, where the picture is steady (as a user would cut it)
    lm["landmarks"][:, :23] = np.nan
    lm["valid"][:, :23] = False
    models = dm.fit_face_models(lm, progress=False, texture_scale=0.5)  # any face size; 0.5 for speed
    assert models.appearance["obama"].texture_scale == 0.5
    traj = dm.project(models, lm, space="motion")
    name = str(traj.sequence.values[0])
    frames = media.read_video(DATA / "obama2s.mp4").frames
    assert frames.shape[1:3] == (1080, 1920)
    synth = dm.synthesiser(models)
    face = synth["obama"].face_warp
    conditions = _conditions(traj, name, 29.97, str(DATA / "obama2s.mp4"))
    for label, ds in conditions.items():
        out = render_sequence(ds, name, synthesiser=synth, source_frames=frames, audio=False)
        edges, worst_psnr = _check(out, frames, face, ds, name, label)
        print(label, "excess edges", round(edges, 3)); assert edges < 0.1, (label, edges)
        if label == "1.0":
            assert worst_psnr >= 40.0
    # the detector sees the double face of synthesis at the median pose on the moving frames
    still = conditions["1.0"].drop_vars(list(POSES))
    old = render_sequence(still, name, mode="synthesis", synthesiser=synth, source_frames=frames, audio=False)
    tm = old.time_map
    worst = max(excess_edges(old.frames[k], frames[int(tm[k])], face_mask(
        face.image_shape(still.source_trajectory.values[0, k], np.stack([conditions["1.0"][v].values[0, k] for v in POSES])),
        (1080, 1920))) for k in range(0, len(tm), 6))
    print("median-pose synthesis: excess edges", round(worst, 3)); assert worst > 0.15, worst  # warp path: <= 0.074


def test_warp_frame_moves_the_face_and_only_the_face():
    """Independent check of the warp: a pattern under a shifted point moves with it (scikit-image-free:
    the expected image is the analytic translation of a blob)."""
    import cv2

    h, w = 120, 120
    yy, xx = np.mgrid[0:h, 0:w]
    blob = lambda cx, cy: (255 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / 30.0)).astype(np.uint8)
    frame = np.repeat(blob(60, 60)[..., None], 3, axis=2)
    ring = np.array([[40.0, 40], [80, 40], [80, 80], [40, 80], [60, 40], [80, 60], [60, 80], [40, 60]])
    src = np.vstack([ring, [[60.0, 60.0]]])
    dst = src.copy()
    dst[-1] = [62.0, 63.0]  # the centre moves by (2, 3): a locally affine move of the blob's core
    out = warp_frame(frame, src, dst)
    peak = np.unravel_index(np.argmax(cv2.GaussianBlur(out[..., 0].astype(float), (0, 0), 1)), (h, w))
    assert peak == (63, 62)
    assert (out[:20] == frame[:20]).all() and (out[:, :10] == frame[:, :10]).all()
    with pytest.raises(ValueError, match="'interpolation'"):
        warp_frame(frame, src, dst, interpolation="nearest-ish")
    with pytest.raises(ValueError, match="different sizes"):
        warp_frame(frame, src, dst[:-1])
    with pytest.raises(TypeError, match="'model'"):
        FaceWarp("not a model")


def test_a_retimed_frame_is_warped_from_its_source_frame_in_one_resampling(rng):
    """warp_frame(sampling=...) draws the face from the source frame through the flow map and the shape
    warp composed: with no displacement exactly the retimed frame; with one, the two-step result
    (within grey-level noise) but sharper."""
    import cv2

    from dynmodel.rendering.quality import sharpness
    from dynmodel.rendering.retime import FrameInterpolator

    from .conftest import texture, translated

    frames = translated(texture(rng, (96, 96)), [0.0, 2.5, 5.0], (96, 96))
    frames = np.clip(frames + rng.normal(0.0, 6.0, frames.shape), 0, 255).astype(np.uint8)  # fine detail
    interp = FrameInterpolator(frames)
    for t in (1.0, 1.3, 1.5):
        j, mx, my = interp.sampling_at(t)
        retimed = interp.frame_at(t)
        np.testing.assert_array_equal(cv2.remap(frames[j], mx, my, cv2.INTER_LANCZOS4,
                                                borderMode=cv2.BORDER_REPLICATE), retimed)
        shape = np.array([[30.0, 30], [66, 30], [66, 66], [30, 66], [48, 48]])
        once = warp_frame(retimed, shape, shape, sampling=(frames[j], mx, my))
        np.testing.assert_array_equal(once, retimed)  # α = 1 stays bit-exact
        moved = shape.copy()
        moved[4] += [0.6, 1.7]
        once = warp_frame(retimed, shape, moved, sampling=(frames[j], mx, my))
        twice = warp_frame(retimed, shape, moved)
        inner = (slice(34, 62), slice(34, 62))
        assert np.abs(once.astype(float) - twice)[inner].mean() < 4.0
        if t != 1.0:  # a fractional flow and a fractional warp: two resamplings soften, one less
            assert sharpness(once[inner]) > 1.03 * sharpness(twice[inner]), (t, sharpness(once[inner]),
                                                                             sharpness(twice[inner]))
    assert FrameInterpolator(frames, blend="linear").sampling_at(1.5) is None


def test_render_warp_needs_source_parameters(grid_models):
    models, traj = grid_models
    name = "lbbc2a"
    n = int(traj.n_frames.sel(sequence=name))
    ds = manipulated_dataset({name: traj.trajectory.sel(sequence=name).values[:n]}, {name: np.arange(n, dtype=float)},
                             fps=25.0, sources={name: str(traj.source.sel(sequence=name).values)}, space="motion",
                             speakers={name: name}, manipulation="amplitude 1.5")
    with pytest.raises(ValueError, match="source parameters and head poses"):
        render_sequence(ds, name, mode="warp", synthesiser=dm.synthesiser(models), audio=False)
    with pytest.raises(ValueError, match="together"):
        manipulated_dataset({name: np.zeros((3, 2))}, {name: np.arange(3.0)}, fps=25.0, sources={name: ""},
                            source_trajectories={name: np.zeros((3, 2))})


def test_levels_the_model_has_not_seen_warn_and_can_be_clamped(grid_models):
    """α = 10 on the amplitude: an ExtrapolationWarning saying how far (SD), recorded; clamp=True clips."""
    from dynmodel.exceptions import ExtrapolationWarning

    models, traj = grid_models
    name = "lbbc2a"
    source = str(traj.source.sel(sequence=name).values)
    frames = media.read_video(source).frames[:30]
    ten = _conditions(traj, name, 25.0, source)["1.0"].isel(frame=slice(0, 30))
    ten["n_frames"][:] = 30
    x = ten["source_trajectory"].values
    ten["trajectory"].values[:] = x.mean(axis=1, keepdims=True) + 10 * (x - x.mean(axis=1, keepdims=True))
    synth = dm.synthesiser(models)
    with pytest.warns(ExtrapolationWarning, match="beyond every frame of the source"):
        wild = render_sequence(ten, name, synthesiser=synth, source_frames=frames, audio=False)
    assert wild.attrs["largest_sd_from_mean"] > 4 and "ExtrapolationWarning" in wild.attrs["dynmodel_warnings"]
    import warnings

    with warnings.catch_warnings():  # clamping was asked for: done and recorded, no warning
        warnings.simplefilter("error", ExtrapolationWarning)
        tame = render_sequence(ten, name, synthesiser=synth, source_frames=frames, audio=False, clamp=True)
    assert tame.attrs["largest_mouth_change_px"] < wild.attrs["largest_mouth_change_px"]
    assert "clipped at max_sd=4 SD" in tame.attrs["clamped"] and "dynmodel_warnings" not in tame.attrs
    own = np.nanmax(np.abs(ten["source_trajectory"].values[0]) / synth[name].face_warp.parameter_sd(), axis=0)
    assert tame.attrs["largest_sd_from_mean"] <= max(4.0, own.max()) + 1e-9 < wild.attrs["largest_sd_from_mean"]
    with warnings.catch_warnings():  # the source's own frames never count as unseen (α = 1)
        warnings.simplefilter("error", ExtrapolationWarning)
        render_sequence(ten.assign(trajectory=ten["source_trajectory"]), name, synthesiser=synth,
                        source_frames=frames, audio=False, max_sd=0.5)
    with pytest.raises(ValueError, match="'max_sd'"):
        render_sequence(ten, name, synthesiser=synth, source_frames=frames, audio=False, max_sd=-1)
    with pytest.raises(TypeError, match="'clamp'"):
        render_sequence(ten, name, synthesiser=synth, source_frames=frames, audio=False, clamp="yes")


def test_stimulus_set_passes_max_sd_and_clamp_and_records_them(grid_models, tmp_path):
    """make_stimulus_set: α = 10 warns at the default max_sd, not with a wide max_sd; clamp=True clips
    without a warning and the manifest says what was clipped (and how far each face went)."""
    import warnings

    import pandas as pd

    from dynmodel.exceptions import ExtrapolationWarning
    from dynmodel.rendering import make_stimulus_set

    models, traj = grid_models
    name = "lbbc2a"
    source = str(traj.source.sel(sequence=name).values)
    base = _conditions(traj, name, 25.0, source)["1.0"].isel(frame=slice(10, 22))
    base["n_frames"][:] = 12
    base["time_map"].values[:] = np.arange(10.0, 22.0)
    x = base["source_trajectory"].values
    levels = {"ten": 10.0, "one": 1.0}

    def manipulator(spec):
        mean = x.mean(axis=1, keepdims=True)
        return base.assign(trajectory=(base["trajectory"].dims, mean + levels[spec.manipulation] * (x - mean)))

    plan = {"participants": 1, "stimulus": [{"sequence": name, "manipulation": m} for m in levels]}
    synth = dm.synthesiser(models)
    with pytest.warns(ExtrapolationWarning, match="beyond every frame of the source"):
        make_stimulus_set(plan, manipulator, tmp_path / "a", synthesiser=synth, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtrapolationWarning)
        wide = make_stimulus_set(plan, manipulator, tmp_path / "b", synthesiser=synth, progress=False, max_sd=1e3)
        tame = make_stimulus_set(plan, manipulator, tmp_path / "c", synthesiser=synth, progress=False, clamp=True)
    man = pd.read_csv(tmp_path / "c" / "manifest.csv", keep_default_na=False).set_index("manipulation")
    assert "clipped at max_sd=4 SD" in man.loc["ten", "clamped"] and man.loc["one", "clamped"] == ""
    far = wide.manifest.set_index("manipulation")["largest_sd_from_mean"]
    assert far["ten"] > 10 > man.loc["ten", "largest_sd_from_mean"] and man.loc["one", "largest_sd_from_mean"] == far["one"]
    assert (tame.manifest["largest_mouth_change_px"] <= wide.manifest["largest_mouth_change_px"]).all()
    with pytest.raises(ValueError, match="'max_sd'"):
        make_stimulus_set(plan, manipulator, tmp_path / "d", synthesiser=synth, progress=False, max_sd=0)
