"""Face space at GRID resolution: texture sampling and synthesis speed, held-out reconstruction.

Run as ``python benchmarks/bench_face.py`` (``--clip NAME`` for another bundled GRID clip,
``--repeat N`` timing repeats, the best reported; ``--no-psnr`` to skip the reconstruction table;
``--figures DIR`` to write the mode and reconstruction figures as PNGs).

Speed, on one core (BLAS and OpenCV limited to one thread), per frame of the 360x288 clip, with
the clip's :class:`dynmodel.face.AppearanceModel` (fitted on the clip):

- ``texture sampling``: the colour texture inside a frame's 68 landmarks, warped into the mean
  shape (:func:`dynmodel.face.warp.sample_texture`: one sparse barycentric product and one
  ``cv2.remap``); ``+ projection``: the same and its texture parameters;
- ``synthesis``: a whole frame from appearance parameters (:func:`dynmodel.face.synthesis.render`:
  shape and texture from the parameters, per-triangle affine maps by a numba kernel, one
  ``cv2.remap`` of texture and soft mask, compositing on the background frame);
- peers measured in the same run on the same frame: scikit-image's ``PiecewiseAffineTransform``
  with ``skimage.transform.warp`` (order 1) — the whole-frame warp of the mean-shape texture
  image to the frame's shape (the peer of synthesis; the estimate is timed with it, as a
  per-frame shape needs a new one) and the frame into the mean shape (the peer of sampling).

Reconstruction: :func:`dynmodel.face.evaluation.heldout_reconstruction` on all eleven clips,
every 5th frame held out of each speaker's model fit, plus one joint model of all speakers.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import dynmodel._dims  # noqa: F401  (imports the core first)


def _best(fn, repeat: int, n: int) -> float:
    """Best over ``repeat`` runs of the mean seconds per call of ``fn(i)`` for i in range(n)."""
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for i in range(n):
            fn(i)
        best = min(best, (time.perf_counter() - t) / n)
    return best


def speed(clip: str, repeat: int) -> None:
    import cv2
    from skimage.transform import PiecewiseAffineTransform, warp

    from dynmodel.face import AppearanceModel, synthesis
    from dynmodel.face.warp import sample_texture, texture_image
    from dynmodel.io import media
    from dynmodel.landmarks.formats import load_grid_landmarks

    ds = load_grid_landmarks([clip])
    frames = media.read_video(str(ds["source"].values[0])).frames
    shapes = ds["landmarks"].values[0].astype(float)
    ok = np.isfinite(shapes).all(axis=(1, 2))
    frames, shapes = frames[ok], shapes[ok]
    aam = AppearanceModel().fit(ds, {clip: media.read_video(str(ds["source"].values[0]))})
    frame = aam.texture_model_.frame_
    params = aam.transform(ds)["trajectory"].values[0][ok]
    n = len(frames)
    synthesis.render(aam, params[0])  # compile the kernels before timing
    sample_texture(frames[0], shapes[0], frame)

    t_sample = _best(lambda i: sample_texture(frames[i], shapes[i], frame), repeat, n)
    t_project = _best(lambda i: aam.texture_model_._project(sample_texture(frames[i], shapes[i], frame)[None]),
                      repeat, n)
    t_render = _best(lambda i: synthesis.render(aam, params[i]), repeat, n)

    ref_img = texture_image(aam.texture_model_._textures(np.zeros(aam.texture_model_.n_modes_))[0], frame)
    ref_img = np.clip(ref_img, 0, 255).astype(np.float64) / 255.0
    h, w = frames.shape[1:3]
    m = max(1, n // 5)  # scikit-image is slow: time a fifth of the frames

    def _estimate(dst, src):
        if hasattr(PiecewiseAffineTransform, "from_estimate"):
            return PiecewiseAffineTransform.from_estimate(dst, src)
        t = PiecewiseAffineTransform()
        t.estimate(dst, src)
        return t

    def sk_synth(i):
        tform = _estimate(shapes[i], frame.shape)  # output (frame) -> input (mean shape) coordinates
        return warp(ref_img, tform, output_shape=(h, w), order=1)

    def sk_sample(i):
        tform = _estimate(frame.shape, shapes[i])  # output (mean shape) -> input (frame)
        return warp(frames[i], tform, output_shape=(frame.height, frame.width), order=1)

    t_sk_synth = _best(sk_synth, max(1, repeat // 2), m)
    t_sk_sample = _best(sk_sample, max(1, repeat // 2), m)

    print(f"\nSpeed on one core, clip {clip} ({w}x{h}, {n} frames); texture {frame.n_pixels} pixels "
          f"({frame.width}x{frame.height} mean-shape frame), {aam.texture_model_.n_modes_} texture modes, "
          f"{aam.n_modes_} appearance modes")
    print(f"{'what':44s} {'ms/frame':>9s} {'frames/s':>9s} {'ratio':>12s}")
    rows = [
        ("texture sampling (dynmodel)", t_sample, f"{t_sk_sample / t_sample:8.0f}x faster"),
        ("texture sampling + projection (dynmodel)", t_project, ""),
        ("texture sampling (scikit-image PiecewiseAffine)", t_sk_sample, "1 (peer)"),
        ("synthesis of a whole frame (dynmodel)", t_render, f"{t_sk_synth / t_render:8.0f}x faster"),
        ("whole-frame warp (scikit-image PiecewiseAffine)", t_sk_synth, "1 (peer)"),
    ]
    for name, t, ratio in rows:
        print(f"{name:44s} {t * 1e3:9.2f} {1.0 / t:9.0f} {ratio:>12s}")
    print("targets: texture sampling > 200 frames/s; synthesis < 5 ms per frame")
    _ = cv2  # (imported for setNumThreads in main)


def reconstruction(figures: Path | None, clip: str) -> None:
    import pandas as pd

    from dynmodel.face import AppearanceModel, hold_out, synthesis
    from dynmodel.face.evaluation import heldout_reconstruction
    from dynmodel.landmarks.formats import load_grid_landmarks

    ds = load_grid_landmarks()
    t = time.perf_counter()
    table = heldout_reconstruction(ds, every=5, joint=True)
    seconds = time.perf_counter() - t
    pd.set_option("display.width", 200)
    cols = ["frames fitted", "frames held out", "appearance modes", "texture PSNR held out (dB)",
            "texture PSNR training (dB)", "face PSNR held out (dB)", "frame PSNR held out (dB)",
            "shape RMSE held out (px)"]
    print(f"\nReconstruction, every 5th frame held out of each model fit ({seconds:.0f} s)")
    print(table[cols].round(2).to_string())
    per = table.drop(index="all speakers (joint)")
    print("mean over the 11 per-speaker models: "
          + ", ".join(f"{c} {per[c].mean():.2f}" for c in cols[3:]))
    if figures is None:
        return
    from dynmodel.io.store import atomic_path
    from dynmodel.report.figures import face as F

    figures.mkdir(parents=True, exist_ok=True)
    one = ds.sel(sequence=[clip])
    train, held = hold_out(one, 5)
    aam = AppearanceModel().fit(train)
    idx, orig, rec = synthesis.reconstruct(aam, one)
    pick = [j for j, f in enumerate(idx) if held[0, f]][:5]
    pts = one["landmarks"].values[0][np.isfinite(one["landmarks"].values[0]).all(axis=(1, 2))]
    (x0, y0), (x1, y1) = pts.min(axis=(0, 1)).astype(int) - 15, pts.max(axis=(0, 1)).astype(int) + 15
    orig, rec = orig[:, max(y0, 0):y1, max(x0, 0):x1], rec[:, max(y0, 0):y1, max(x0, 0):x1]
    figs = {
        f"{clip}_shape_modes": F.modes_figure(synthesis.mode_images(aam, "shape"), "shape",
                                              title=f"{clip}: first shape modes (mean texture)"),
        f"{clip}_appearance_modes": F.modes_figure(synthesis.mode_images(aam, "appearance"), "appearance",
                                                   title=f"{clip}: first appearance modes"),
        f"{clip}_reconstruction": F.reconstruction_figure(
            orig[pick], rec[pick], labels=[f"frame {idx[j]} (held out)" for j in pick],
            title=f"{clip}: held-out frames and their reconstruction (on the background frame)"),
        "psnr_texture": F.psnr_figure(table, "texture"),
        f"{clip}_variance": F.explained_variance_figure({
            "shape": aam.shape_model_.explained_variance_ratio_.values,
            "texture": aam.texture_model_.explained_variance_ratio_.values,
            "appearance": aam.explained_variance_ratio_.values}),
    }
    for name, fig in figs.items():
        with atomic_path(figures / f"{name}.png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    print(f"figures written to {figures}: {', '.join(figs)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clip", default="lbbc2a")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--no-psnr", action="store_true")
    parser.add_argument("--figures", type=Path, default=None)
    args = parser.parse_args()
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    with threadpool_limits(1):
        speed(args.clip, args.repeat)
        if not args.no_psnr:
            reconstruction(args.figures, args.clip)


if __name__ == "__main__":
    main()
