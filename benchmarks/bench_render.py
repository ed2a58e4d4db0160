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
    args = parser.parse_args()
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
        ("DIS medium", interp_with("dis", "medium")),
        ("DIS ultrafast", interp_with("dis", "ultrafast")),
        ("Farneback", interp_with("farneback")),
        ("peer: nearest frame", nearest),
        ("peer: cross-fade", crossfade),
    ]
    even = frames[0::2]
    odd_truth = frames[1::2][: len(even) - 1]
    held_times = np.arange(len(odd_truth)) + 0.5  # in the even-only video
    print(f"# Retiming {args.clip} ({frames.shape[2]}x{frames.shape[1]}), {len(frames)} source -> "
          f"{n_out} output frames (middle slowed 1.5x); best of {args.repeat}")
    motion = [np.abs(even[i + 1, y0:y1, x0:x1].astype(float) - even[i, y0:y1, x0:x1]).mean()
              for i in range(len(odd_truth))]
    top = np.argsort(motion)[-8:]
    print("PSNR (dB) of held-out frames: whole frame, mouth box, mouth box of the 8 fastest-moving frames")
    print(f"{'method':24s} {'frames/s':>9s} {'ratio to DIS':>12s} {'PSNR frame':>11s} {'mouth':>7s} {'mouth, moving':>14s}")
    base = None
    for label, fn in rows:
        seconds, _ = best_time(lambda: fn(frames, tm), args.repeat)
        fps = n_out / seconds
        base = base or fps
        rebuilt = fn(even, held_times)
        whole = np.mean([psnr(r, t) for r, t in zip(rebuilt, odd_truth)])
        mouth = [psnr(r[y0:y1, x0:x1], t[y0:y1, x0:x1]) for r, t in zip(rebuilt, odd_truth)]
        print(f"{label:24s} {fps:9.1f} {fps / base:12.2f} {whole:11.2f} {np.mean(mouth):7.2f} "
              f"{np.mean(np.asarray(mouth)[top]):14.2f}")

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
    seconds, _ = best_time(lambda: render_sequence(ds, args.clip, synthesiser=aam, interpolator=interp,
                                                   audio=False), args.repeat)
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


def _render_all(interp, times):
    return np.stack([interp.frame_at(t) for t in times])


if __name__ == "__main__":
    main()
