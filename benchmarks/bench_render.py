"""Rendering speed and quality: retiming (optical-flow interpolation), AAM synthesis, audio warping.

Run as ``python benchmarks/bench_render.py`` (``--clip NAME`` for another bundled GRID clip,
``--repeat N`` for more timing repeats; the best of the repeats is reported).

Retiming renders the clip (360x288, 75 frames) through a smooth time map that slows the middle
1.5x (86 output frames, most at fractional source times), flows computed inside the timing:
frames per second of *output*. Rows: DIS (OpenCV, presets medium/fast/ultrafast), Farnebäck, and
two peers with no motion model, measured in the same run: nearest-frame (shows the frame whose
time is closest: frozen, jerky) and a cross-fade of the two neighbours (ghosting).

Quality, held-out frames: every odd frame of the clip is rebuilt at time ``i + 0.5`` from frames
``i`` and ``i + 2`` of the even-only video (so the real frame is the truth) and compared with the
real frame: PSNR over the whole frame, over the mouth box (dlib mouth points 48-67 + 8 px), and
over the mouth box of the 8 held-out frames whose mouth moves most (where interpolation matters).

Synthesis renders all 75 frames of the clip from its appearance parameters with the speaker's
:class:`dynmodel.face.AppearanceModel` (fitted on the clip), on the retimed real frame as
background, through :func:`dynmodel.rendering.render_sequence`; and, for the overhead of the
sequence renderer, the same frames by calling :func:`dynmodel.face.synthesis.render` directly.

Real-frame warp path (the default renderer of every condition, :mod:`dynmodel.rendering.realframe`):
the clip and the 1080p ``tests/data/obama2s.mp4`` (frames 23-59, after its cross-fade; face models
at ``texture_scale=0.5``) rendered at amplitude 0.5 / 1.0 / 1.5 and 1.5 slowed 1.3x, each through
``render_sequence`` in modes warp, retime and synthesis interleaved with equal repeats: output frames
per second; per output frame, inside the face, against the source frame it is moved from: the ratio of
the variance of the Laplacian (mean and min), PSNR at whole source times and excess edges (a second
face). GRID also renders a timing transfer (the other clip's timing). ``--sheets DIR`` writes contact
sheets (source vs each condition, cropped to the face) as PNG; ``--report PATH`` writes them beside
the table in one HTML file (``dynmodel.report.html``).

Audio: WSOLA (:func:`dynmodel.rendering.warp_audio`) on the clip's 44.1 kHz and 16 kHz speech with
the same time map, as a real-time factor (seconds of output per second of compute), beside
``scipy.signal.resample`` to the same length (changes the pitch; a lower bound of any method).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dynmodel._dims  # noqa: F401  (imports the core first)
from dynmodel import data
from dynmodel.io import media
from dynmodel.rendering import FrameInterpolator, manipulated_dataset, render_sequence, warp_audio


def slow_middle(n_source, factor=1.5):
    fine = np.linspace(0, 1, 2001)
    rate = 1.0 - (1.0 - 1.0 / factor) * np.exp(-0.5 * ((fine - 0.5) / 0.15) ** 2)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(fine))])
    n_out = int(round((n_source - 1) / cum[-1])) + 1
    return np.interp(np.arange(n_out) / (n_out - 1), fine, cum) / cum[-1] * (n_source - 1)


def best_time(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def nearest(frames, times):
    return frames[np.clip(np.round(times).astype(int), 0, len(frames) - 1)]


def crossfade(frames, times):
    i = np.clip(np.floor(times).astype(int), 0, len(frames) - 2)
    a = (times - i)[:, None, None, None]
    return ((1 - a) * frames[i] + a * frames[i + 1] + 0.5).astype(np.uint8)


def psnr(a, b):
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return 10 * np.log10(255.0**2 / mse) if mse > 0 else np.inf


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clip", default="lbbc2a")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--sheets", help="folder for contact sheets of the warp path (PNG)")
    parser.add_argument("--only-warp", action="store_true", help="only the real-frame warp section")
    parser.add_argument("--report", help="write an HTML report (contact sheets beside the quality table) here")
    args = parser.parse_args()
    rows, sheets = bench_warp(args)
    if args.report:
        print(f"report: {write_report(args.report, rows, sheets, args)}")
    if args.only_warp:
        return
    path = data.grid_video_path(args.clip)
    frames = media.read_video(path).frames
    tm = slow_middle(len(frames))
    n_out = len(tm)
    lm = np.load(data.grid_landmarks_path())[args.clip]
    inner = lm[:, 48:68]
    x0, y0 = (np.nanmin(inner, (0, 1)) - 8).astype(int)
    x1, y1 = (np.nanmax(inner, (0, 1)) + 8).astype(int)

    def interp_with(method, preset="medium"):
        return lambda fr, t: _render_all(FrameInterpolator(fr, method, preset), t)

    rows = [
        ("DIS fast (default)", interp_with("dis", "fast")),
        ("DIS fast, linear blend", lambda fr, t: _render_all(FrameInterpolator(fr, "dis", "fast", blend="linear"), t)),
        ("DIS medium", interp_with("dis", "medium")),
        ("DIS ultrafast", interp_with("dis", "ultrafast")),
        ("Farneback", interp_with("farneback")),
        ("peer: nearest frame", nearest),
        ("peer: cross-fade", crossfade),
    ]
    from dynmodel.rendering.quality import sharpness

    even = frames[0::2]
    odd_truth = frames[1::2][: len(even) - 1]
    held_times = np.arange(len(odd_truth)) + 0.5  # in the even-only video
    print(f"# Retiming {args.clip} ({frames.shape[2]}x{frames.shape[1]}), {len(frames)} source -> "
          f"{n_out} output frames (middle slowed 1.5x); best of {args.repeat}")
    motion = [np.abs(even[i + 1, y0:y1, x0:x1].astype(float) - even[i, y0:y1, x0:x1]).mean()
              for i in range(len(odd_truth))]
    top = np.argsort(motion)[-8:]
    print("PSNR (dB) of held-out frames: whole frame, mouth box, mouth box of the 8 fastest-moving frames")
    print("and the variance of the Laplacian of the mouth box over the real frame's (mean over held-out frames)")
    print(f"{'method':24s} {'frames/s':>9s} {'ratio to DIS':>12s} {'PSNR frame':>11s} {'mouth':>7s} {'mouth, moving':>14s} "
          f"{'sharpness':>10s}")
    base = None
    for label, fn in rows:
        seconds, _ = best_time(lambda: fn(frames, tm), args.repeat)
        fps = n_out / seconds
        base = base or fps
        rebuilt = fn(even, held_times)
        whole = np.mean([psnr(r, t) for r, t in zip(rebuilt, odd_truth)])
        mouth = [psnr(r[y0:y1, x0:x1], t[y0:y1, x0:x1]) for r, t in zip(rebuilt, odd_truth)]
        sharp = np.mean([sharpness(r[y0:y1, x0:x1]) / sharpness(t[y0:y1, x0:x1]) for r, t in zip(rebuilt, odd_truth)])
        print(f"{label:24s} {fps:9.1f} {fps / base:12.2f} {whole:11.2f} {np.mean(mouth):7.2f} "
              f"{np.mean(np.asarray(mouth)[top]):14.2f} {sharp:10.3f}")

    # synthesis
    from dynmodel.face import AppearanceModel
    from dynmodel.face import synthesis as face_synthesis
    from dynmodel.landmarks.formats import load_grid_landmarks

    one = load_grid_landmarks([args.clip])
    aam = AppearanceModel().fit(one)
    app = aam.transform(one)
    c = app["trajectory"].values[0]
    ds = manipulated_dataset({args.clip: c}, {args.clip: np.arange(75.0)}, 25.0,
                             sources={args.clip: str(path)}, space="appearance",
                             manipulation="amplitude alpha=1.0")
    for v in ("scale", "rotation", "translation_x", "translation_y"):
        ds[v] = (("sequence", "frame"), app[v].values)
    interp = FrameInterpolator(frames)
    seconds, _ = best_time(lambda: render_sequence(ds, args.clip, mode="synthesis", synthesiser=aam,
                                                   interpolator=interp, audio=False), args.repeat)
    pose = np.stack([app[v].values[0] for v in ("scale", "rotation", "translation_x", "translation_y")], 1)
    direct, _ = best_time(lambda: [face_synthesis.render(aam, c[k], pose=pose[k], background=frames[k])
                                   for k in range(75)], args.repeat)
    print(f"\n# AAM synthesis of {args.clip}: {aam.n_modes_} appearance modes, 75 frames; best of {args.repeat}")
    print(f"{'method':44s} {'frames/s':>9s} {'ratio':>6s}")
    print(f"{'render_sequence(mode=synthesis)':44s} {75 / seconds:9.1f} {1.0:6.2f}")
    print(f"{'face.synthesis.render per frame (no render/)':44s} {75 / direct:9.1f} {seconds / direct:6.2f}")

    # audio
    from scipy import signal

    print(f"\n# Audio warping with the same time map ({n_out / 25.0:.2f} s of output); best of {args.repeat}")
    print(f"{'method':40s} {'rate Hz':>8s} {'x real time':>12s} {'ratio':>6s}")
    for rate in (44100, 16000):
        audio = media.read_audio(path, rate=rate)
        warp_audio(audio, tm, 25.0)  # compile
        s_w, _ = best_time(lambda: warp_audio(audio, tm, 25.0), args.repeat)
        n = int(round(n_out / 25.0 * rate))
        s_r, _ = best_time(lambda: signal.resample(audio.samples, n), args.repeat)
        print(f"{'WSOLA (dynmodel.rendering.warp_audio)':40s} {rate:8d} {n_out / 25.0 / s_w:12.0f} {1.0:6.2f}")
        print(f"{'peer: scipy.signal.resample (pitch!)':40s} {rate:8d} {n_out / 25.0 / s_r:12.0f} {s_w / s_r:6.2f}")

    # encoding
    out = render_sequence(manipulated_dataset({args.clip: np.zeros((n_out, 1))}, {args.clip: tm}, 25.0,
                                              sources={args.clip: str(path)}, manipulation="timing"),
                          args.clip, interpolator=interp)
    import tempfile
    from pathlib import Path

    folder = Path(tempfile.mkdtemp())
    s_e, _ = best_time(lambda: out.write(folder, "bench"), args.repeat)
    print(f"\n# Writing MP4 (H.264 crf 18 + AAC) and WAV: {n_out / s_e:.1f} frames/s")


POSES = ("scale", "rotation", "translation_x", "translation_y")


def _conditions(traj, name, fps, source, first=0):
    """Amplitude 0.5 / 1.0 / 1.5 about the sequence's mean, and 1.5 slowed 1.3x (as tests/rendering/test_realframe.py)."""
    from dynmodel.alignment.timemap import resample

    n = int(traj.n_frames.sel(sequence=name))
    x = traj.trajectory.sel(sequence=name).values[:n]
    pose = np.stack([traj[v].sel(sequence=name).values[:n] for v in POSES], 1)
    ok = np.isfinite(x).all(1)
    f = np.arange(n)
    x = np.stack([np.interp(f, f[ok], x[ok, m]) for m in range(x.shape[1])], 1)
    pose = np.stack([np.interp(f, f[ok], pose[ok, j]) for j in range(4)], 1)
    first, last = max(first, f[ok][0]), f[ok][-1]
    span = np.arange(first, last + 1, dtype=float)
    mean = x[first:].mean(axis=0)
    out = {}
    for label, alpha, tm in (("0.5", 0.5, span), ("1.0", 1.0, span), ("1.5", 1.5, span),
                             ("1.5 slowed", 1.5, np.linspace(first, last, int(1.3 * len(span))))):
        src = resample(x, tm)
        p = np.stack([np.interp(tm, f, pose[:, j]) for j in range(4)], 1)
        out[label] = manipulated_dataset({name: mean + alpha * (src - mean)}, {name: tm}, fps=fps,
                                         sources={name: source}, space="motion", manipulation=f"amplitude {label}",
                                         speakers={name: str(traj.speaker.sel(sequence=name).values)},
                                         source_trajectories={name: src}, poses={name: p})
    return out


def _face_crop(face, params, pose, size, margin=0.25):
    xy = face.image_shape(params, pose)
    (x0, y0), (x1, y1) = xy.min(0), xy.max(0)
    dx, dy = margin * (x1 - x0), margin * (y1 - y0)
    return (slice(max(int(y0 - dy), 0), min(int(y1 + dy), size[0])),
            slice(max(int(x0 - dx), 0), min(int(x1 + dx), size[1])))


def _quality(out, frames, face, ds):
    """Per output frame, against the source frame it is moved from (the nearer one, halves up):
    sharpness ratio, PSNR (at whole source times only) and excess edges, inside the face."""
    from dynmodel.rendering.quality import excess_edges, face_mask, psnr, sharpness

    n = int(ds.n_frames[0])
    tm = ds.time_map.values[0, :n]
    sp = ds.source_trajectory.values[0, :n]
    pose = np.stack([ds[v].values[0, :n] for v in POSES], 1)
    ratio, db, edges = [], [], []
    for k in range(n):
        j = int(np.floor(tm[k] + 0.5))
        mask = face_mask(face.image_shape(sp[k], pose[k]), frames.shape[1:3])
        ratio.append(sharpness(out.frames[k], mask) / sharpness(frames[j], mask))
        edges.append(excess_edges(out.frames[k], frames[j], mask))
        if abs(tm[k] - j) < 1e-6:
            db.append(psnr(out.frames[k], frames[j], mask))
    return np.array(ratio), (min(db) if db else np.nan), max(edges)


def bench_warp(args):
    """The warp path against retime and synthesis, per condition; returns rows and contact sheets."""
    from pathlib import Path

    import warnings

    import dynmodel as dm
    from dynmodel.exceptions import ExtrapolationWarning
    from dynmodel.landmarks.formats import load_grid_landmarks

    data_path = Path(__file__).parents[1] / "tests" / "data"
    cases = []
    other = "bbaf2n" if args.clip != "bbaf2n" else "lbbc2a"
    lm = dm.interpolate_gaps(load_grid_landmarks([args.clip, other]), max_gap=2)
    models = dm.fit_face_models(lm, progress=False)
    traj = dm.project(models, lm, space="motion")
    src = str(traj.source.sel(sequence=args.clip).values)
    conditions = _conditions(traj, args.clip, float(lm.attrs["fps"]), src)
    conditions[f"transfer ({other}'s timing)"] = dm.transfer_timing(dm.align(traj), content=args.clip, timing=other,
                                                                    trajectories=traj)
    cases.append((f"GRID {args.clip}", models, traj, args.clip, media.read_video(src).frames, conditions))
    hd = data_path / "obama2s.mp4"
    if hd.exists():
        lm = dm.read_landmarks(data_path / "obama2s_dlib68_ours.npy", fps=media.probe(hd).fps, speakers=["obama"],
                               sources=[str(hd)])
        lm["landmarks"][:, :23] = np.nan  # frames 0-22: a cross-fade from the previous shot
        lm["valid"][:, :23] = False
        models = dm.fit_face_models(lm, progress=False, texture_scale=0.5)
        traj = dm.project(models, lm, space="motion")
        name = str(traj.sequence.values[0])
        cases.append(("1080p obama2s", models, traj, name, media.read_video(hd).frames,
                      _conditions(traj, name, float(lm.attrs["fps"]), str(hd), first=23)))
    print(f"# Real-frame warp path vs retime and synthesis (render_sequence, interleaved); best of {args.repeat}")
    print("# per output frame, inside the face, against the source frame it is moved from: sharpness ratio "
          "(variance of the Laplacian), PSNR at whole source times, excess edges (second face)")
    print(f"{'clip':14s} {'condition':26s} {'mode':10s} {'frames/s':>9s} {'ratio to warp':>13s} "
          f"{'sharpness mean (min)':>21s} {'PSNR dB':>8s} {'edges':>6s}")
    rows, sheets = [], []
    for label, models, traj, name, frames, conditions in cases:
        synth = dm.synthesiser(models)
        face = synth[str(traj.speaker.sel(sequence=name).values)].face_warp
        drawn = {}
        for cond, ds in conditions.items():
            times = {m: np.inf for m in ("warp", "retime", "synthesis")}
            outs = {}
            with warnings.catch_warnings(record=True) as caught:  # said once below, not per repeat
                warnings.simplefilter("always", ExtrapolationWarning)
                _timed(ds, str(ds.sequence.values[0]), synth, frames, times, outs, args.repeat)
            if caught:
                print(f"  ({label} {cond}: {str(caught[0].message).split(': the face')[0]}; drawn as asked)")
            n = int(ds.n_frames[0])
            for mode, out in outs.items():
                ratio, db, edges = _quality(out, frames, face, ds)
                rows.append({"clip": label, "condition": cond, "mode": mode, "frames/s": n / times[mode],
                             "time / warp's": times[mode] / times["warp"], "sharpness mean": ratio.mean(),
                             "sharpness min": ratio.min(), "PSNR at whole times (dB)": db, "excess edges": edges})
                print(f"{label:14s} {cond:26s} {mode:10s} {n / times[mode]:9.1f} {times['warp'] / times[mode]:13.2f} "
                      f"{ratio.mean():14.3f} ({ratio.min():.3f}) {db:8.1f} {edges:6.3f}")
            drawn[cond] = (outs["warp"].frames, ds.time_map.values[0, :n])
        one = conditions["1.0"]
        crop = _face_crop(face, one.source_trajectory.values[0, 0], np.array([one[v].values[0, 0] for v in POSES]),
                          frames.shape[1:3])
        sheets.append((label, _sheet(frames, drawn, crop, label)))
    if args.sheets:
        folder = Path(args.sheets)
        folder.mkdir(parents=True, exist_ok=True)
        for label, fig in sheets:
            fig.savefig(folder / f"contact_{label.split()[-1]}.png", dpi=80)
    return rows, sheets


def _timed(ds, name, synth, frames, times, outs, repeat):
    for _ in range(repeat):
        for mode in times:  # interleaved, a fresh flow cache each time
            interp = FrameInterpolator(frames)
            t = time.perf_counter()
            outs[mode] = render_sequence(ds, name, mode=mode, synthesiser=synth, interpolator=interp, audio=False)
            times[mode] = min(times[mode], time.perf_counter() - t)


def _sheet(frames, drawn, crop, label, n_columns=6):
    """Source vs every condition, cropped to the face; each column shows the same source time
    (the timing changes' rows: the output frame nearest it, often between two source frames)."""
    from dynmodel.report.figures.stimuli import contact_sheet

    first_tm = drawn["1.0"][1]
    times = np.linspace(first_tm[0], first_tm[-1], n_columns + 2)[1:-1]
    rows = {"source": frames}
    indices = {"source": [int(round(t)) for t in times]}
    for cond, (video, tm) in drawn.items():
        rows[cond] = video
        indices[cond] = [int(np.argmin(np.abs(tm - t))) for t in times]
    return contact_sheet(rows, indices=indices, crop=crop,
                         title=f"{label}: source vs amplitude 0.5 / 1.0 / 1.5 / timing changes (warp path)")


def write_report(path, rows, sheets, args):
    """One HTML file: per clip, its contact sheet beside the table of every condition's measures."""
    import pandas as pd

    from dynmodel.report.html import Report

    table = pd.DataFrame(rows)
    report = Report("Rendering quality: every condition from the real frames",
                    subtitle=f"benchmarks/bench_render.py --only-warp --repeat {args.repeat}; speeds measured "
                             "on a shared machine (noisy: compare ratios within a run)")
    report.section("How it is measured").text(
        "Every condition is rendered by render_sequence in the three modes, interleaved with equal repeats: "
        "'warp' (the default: the real frame at the output frame's source time, retimed by optical flow - the "
        "nearer source frame moved along the flow - then warped piecewise-affine to the manipulated shape, plus "
        "the appearance model's texture change), 'retime' (the real frames at the new times, no change of shape) "
        "and 'synthesis' (the full AAM drawn on the retimed frame). Each output frame is compared inside the face "
        "(its landmarks' hull grown by 10 %) with the source frame it is moved from: sharpness is the variance "
        "of the Laplacian over the source's (target: within 10 % on every frame), PSNR is taken at whole source "
        "times (target for the alpha = 1 'processed original': 40 dB or more), excess edges is the edge energy "
        "the source has nowhere near (a second face raises it several-fold; the old median-pose synthesis on "
        "the moving HD head reached 0.21).")
    for label, fig in sheets:
        part = table[table["clip"] == label].drop(columns="clip")
        section = report.section(label)
        section.figure(fig, f"{label}: the source (top row) and each condition through the warp path, cropped "
                            "to the face; a column is one source time (under each frame: the source's frame number in the top row, the stimulus's own frame number below; the HD stimuli start at source frame 23, after the cross-fade).")
        section.table(part.round(3), f"{label}: speed and quality of every condition and mode.")
    return report.write(path)


def _render_all(interp, times):
    return np.stack([interp.frame_at(t) for t in times])


if __name__ == "__main__":
    main()
