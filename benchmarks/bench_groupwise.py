"""Groupwise landmarking on the bundled GRID clips: accuracy against the tracker, flags, speed.

Run as ``python benchmarks/bench_groupwise.py`` (all 11 clips; ``--clips lbbc2a swiz3n`` for
some, ``--figures DIR`` to also write the figures of the first clip and its contact sheet).

What it measures, per clip (360x288, 75 frames):

- groupwise registration with DIS (dynmodel's default): seconds per frame for the whole
  groupwise loop, and the sharpness of the mean per iteration;
- the per-frame cost of one dense registration (mean → frame) with DIS and its peers in
  OpenCV (DeepFlow, TV-L1, Farneback), measured in the same run, as ratios to DIS;
- landmark error in pixels against the shipped dlib-68 tracker landmarks, per region (lips =
  dlib points 48-67, eyes 36-47, brows 17-26), over every frame but the reference frame, for

  * ``groupwise (ref frame)``: the mean image's landmarks are the tracker's landmarks of the
    reference frame (the first frame with a detection) mapped into mean space through that
    frame's deformation — the information a person gives by landmarking one image;
  * ``groupwise (average)``: the tracker landmarks of every frame mapped into mean space and
    averaged — an idealised annotation of the mean image (it has seen every frame);
  * ``Lucas-Kanade``: pyramidal LK (21x21 window, 3 levels) tracking frame to frame from the
    reference frame's tracker landmarks — the same single-frame information as the first;
- the fraction of frames flagged, and the error on flagged and unflagged frames;
- the gain of anchors: every other flagged frame is "corrected" with the tracker's landmarks;
  error on the frames within 3 of a corrected one (that are not corrected themselves), unflagged
  and flagged, with no anchors, with the error interpolated (``merge_corrections``,
  ``anchor_radius=3``) and, for flagged ones, re-registered from the anchors
  (``propagate_from_anchors``).

The tracker landmarks are not ground truth (dlib is itself least reliable on the lips), so the
errors measure agreement with dlib.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dynmodel import data
from dynmodel.io import media
from dynmodel.landmarks import corrections as corr
from dynmodel.landmarks import groupwise as G
from dynmodel.landmarks import registration as R

REGIONS = {"lips": np.arange(48, 68), "eyes": np.arange(36, 48), "brows": np.arange(17, 27)}


def region_errors(pred, truth, frames):
    err = np.linalg.norm(pred[frames] - truth[frames], axis=-1)
    return {name: float(np.nanmean(err[:, idx])) for name, idx in REGIONS.items()}


def time_peers(frames, n=5):
    gray = np.clip(np.rint(R._gray(frames.astype(np.float32))), 0, 255).astype(np.uint8)
    mean = np.clip(np.rint(gray.mean(axis=0)), 0, 255).astype(np.uint8)
    out = {}
    for flow in R.FLOW_METHODS:
        calc = R._flow_engine(flow)
        calc(mean, gray[0])
        t = time.perf_counter()
        for k in range(n):
            calc(mean, gray[k * (len(gray) // n)])
        out[flow] = (time.perf_counter() - t) / n
    return out


def one_clip(name, tracker, figures=None):
    video = media.read_video(data.grid_video_path(name))
    truth = tracker[name].astype(np.float64)
    valid = np.isfinite(truth).all(axis=(1, 2))
    ref = int(np.flatnonzero(valid)[0])
    t = time.perf_counter()
    reg = R.register_groupwise(video.frames, fps=video.fps, progress=False)
    seconds = time.perf_counter() - t
    disp = reg["displacement"].values
    p_ref = G.landmarks_to_mean_space(disp[ref], truth[ref])
    p_avg = np.mean([G.landmarks_to_mean_space(disp[n], truth[n]) for n in np.flatnonzero(valid)], axis=0)
    gw_ref = G.propagate_landmarks(disp, p_ref)
    gw_avg = G.propagate_landmarks(disp, p_avg)
    lk = np.full_like(truth, np.nan)
    lk[ref:] = G.track_lucas_kanade(video.frames[ref:], truth[ref])
    reg = G.flag_frames(reg, video.frames, p_ref)
    flagged = reg["flagged"].values
    evaluate = valid.copy()
    evaluate[ref] = False
    row = {
        "clip": name,
        "s/frame": seconds / len(video),
        "iterations": int(reg.sizes["iteration"] - 1),
        "sharpness": reg["sharpness"].values,
        "flagged": float(flagged.mean()),
        "groupwise (ref frame)": region_errors(gw_ref, truth, evaluate),
        "groupwise (average)": region_errors(gw_avg, truth, evaluate),
        "Lucas-Kanade": region_errors(lk, truth, evaluate),
        "gw flagged": region_errors(gw_ref, truth, evaluate & flagged) if (evaluate & flagged).any() else None,
        "gw unflagged": region_errors(gw_ref, truth, evaluate & ~flagged),
    }
    usable = np.flatnonzero(flagged & valid)
    if usable.size >= 2:
        # a person corrects every other flagged frame (the tracker's landmarks stand in for them)
        anchors = usable[::2]
        fixes = {int(f): truth[f] for f in anchors}
        dist = np.abs(np.arange(len(truth))[:, None] - anchors[None, :]).min(axis=1)
        near = (dist >= 1) & (dist <= 3) & valid
        near[ref] = False
        plain, _ = corr.merge_corrections(gw_ref, fixes, anchor_radius=0)
        interp, _ = corr.merge_corrections(gw_ref, fixes, anchor_radius=3)
        targets = near & flagged
        rereg = G.propagate_from_anchors(video.frames, plain, anchors, np.flatnonzero(targets), radius=3)
        if (near & ~flagged).any():
            row["unflagged nbrs: none"] = region_errors(plain, truth, near & ~flagged)
            row["unflagged nbrs: interp"] = region_errors(interp, truth, near & ~flagged)
        if targets.any():
            row["flagged nbrs: none"] = region_errors(plain, truth, targets)
            row["flagged nbrs: interp"] = region_errors(interp, truth, targets)
            row["flagged nbrs: re-register"] = region_errors(rereg, truth, targets)
    if figures is not None:
        write_figures(Path(figures), name, video, reg, gw_ref, truth, p_ref)
    return row


def write_figures(folder, name, video, reg, landmarks, truth, mean_points):
    import matplotlib

    matplotlib.use("Agg")
    from dynmodel.io.store import atomic_path
    from dynmodel.report.contact_sheet import write_contact_sheet
    from dynmodel.report.figures import groupwise as F

    folder.mkdir(parents=True, exist_ok=True)
    reg = reg.copy()
    reg["mean_landmarks"] = (("landmark", "axis"), mean_points)
    figs = {
        "mean_first_last": F.mean_images_figure(reg),
        "residual": F.residual_figure(reg),
        "landmarks_on_frames": F.landmarks_on_frames_figure(video.frames, landmarks, reg, reference=truth),
    }
    for key, fig in figs.items():
        with atomic_path(folder / f"{name}_{key}.png") as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    from dynmodel.landmarks.schemes import scheme

    write_contact_sheet(folder / f"{name}_contact_sheet.html", video.frames, landmarks, reg, title=name,
                        regions=scheme("dlib68")[1])
    print(f"figures of {name} in {folder}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clips", nargs="*", default=None)
    parser.add_argument("--figures", default=None, help="folder for the first clip's figures")
    args = parser.parse_args(argv)
    names = args.clips or data.grid_clip_names()
    tracker = np.load(data.grid_landmarks_path())
    rows = []
    for k, name in enumerate(names):
        rows.append(one_clip(name, tracker, args.figures if k == 0 else None))
        r = rows[-1]
        print(f"{name}: {r['s/frame'] * 1000:.0f} ms/frame, {r['iterations']} iterations, sharpness "
              f"{r['sharpness'][0]:.1f} -> {r['sharpness'].max():.1f}, flagged {r['flagged']:.1%}", flush=True)

    print("\nLandmark error against dlib-68 (pixels, mean over frames and points; 360x288 video)")
    print(f"{'method':<26}" + "".join(f"{reg:>8}" for reg in REGIONS))
    for method in ("groupwise (ref frame)", "groupwise (average)", "Lucas-Kanade", "gw unflagged", "gw flagged",
                   "unflagged nbrs: none", "unflagged nbrs: interp", "flagged nbrs: none", "flagged nbrs: interp",
                   "flagged nbrs: re-register"):
        vals = [r[method] for r in rows if r.get(method)]
        if not vals:
            continue
        means = {reg: np.mean([v[reg] for v in vals]) for reg in REGIONS}
        print(f"{method:<26}" + "".join(f"{means[reg]:8.2f}" for reg in REGIONS) + f"   ({len(vals)} clips)")
    print("\nPer clip, lips error (ref frame / LK) and flagged fraction")
    for r in rows:
        print(f"  {r['clip']:<16} {r['groupwise (ref frame)']['lips']:6.2f} / {r['Lucas-Kanade']['lips']:6.2f}"
              f"   flagged {r['flagged']:.1%}   sharpness " + " ".join(f"{s:.0f}" for s in r["sharpness"]))
    print(f"\nFraction of frames flagged (all clips): {np.mean([r['flagged'] for r in rows]):.1%}")
    print(f"Groupwise loop, seconds per frame (mean over clips): {np.mean([r['s/frame'] for r in rows]):.3f}")

    video = media.read_video(data.grid_video_path(names[0]))
    peers = time_peers(video.frames)
    print("\nOne dense registration (mean -> frame) at 360x288, seconds; ratio to DIS")
    for flow, sec in peers.items():
        print(f"  {flow:<10} {sec:8.4f}   x{sec / peers['dis']:.1f}")


if __name__ == "__main__":
    main()
