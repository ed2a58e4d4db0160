"""The dynamics model on the eleven bundled GRID clips: mean dynamics, first modes, typicality.

dlib-68 landmarks -> shared motion space (``dynmodel.face.motion.MotionSpace``, 95 % variance)
-> common time base (``dynmodel.alignment.common.align_to_common_time_base``: graph DTW, automatic
weights, medoid reference) -> ``fit_dynamics`` (joint timing+amplitude model, ``min_rate``
floor) and separate timing and amplitude models for the figure.

Run:  python benchmarks/grid_dynamics.py [--min-rate 0.1] [--out /tmp/dyn]
Writes ``grid_dynamics.png``, ``grid_dynamics_summary.html`` and ``grid_aligned.nc`` to ``--out``
and prints the summary and typicality tables.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--min-rate", type=float, default=0.1, help="rate floor (<= 0: none)")
    ap.add_argument("--bootstrap", type=int, default=999)
    ap.add_argument("--out", default="/tmp/dyn")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    from dynmodel.alignment.common import align_to_common_time_base
    from dynmodel.dynamics import DynamicsModel, fit_dynamics, typicality
    from dynmodel.face.motion import MotionSpace
    from dynmodel.io import store
    from dynmodel.io.store import atomic_path
    from dynmodel.landmarks.formats import load_grid_landmarks
    from dynmodel.report.figures.dynamics import dynamics_figure

    pd.set_option("display.width", 200)
    out = Path(args.out)
    min_rate = args.min_rate if args.min_rate > 0 else None
    t0 = time.time()
    landmarks = load_grid_landmarks()
    trajectories = MotionSpace(variance=0.95).fit(landmarks).transform(landmarks)
    aligned = align_to_common_time_base(trajectories)
    store.save_dataset(aligned, out / "grid_aligned.nc", kind="aligned")
    print(f"{trajectories.sizes['mode']} motion modes; reference {aligned.attrs['reference']}; "
          f"{time.time() - t0:.0f} s to align")
    result = fit_dynamics(aligned, min_rate=min_rate, n_bootstrap=args.bootstrap, random_state=0)
    print(result.summary().as_text())
    with atomic_path(out / "grid_dynamics_summary.html") as tmp:
        tmp.write_text(result.summary().as_html())
    timing = DynamicsModel(n_modes=3, part="timing", min_rate=min_rate).fit(aligned)
    amplitude = DynamicsModel(n_modes=3, part="amplitude").fit(aligned)
    print("Timing-only model\n" + timing.modes_table().round(1).to_string())
    print("Amplitude-only model\n" + amplitude.modes_table().round(1).to_string())
    for part in ("timing", "amplitude"):
        table = typicality(DynamicsModel(part=part, min_rate=min_rate), aligned, n_bootstrap=args.bootstrap).to_dataframe()
        print(f"\nTypicality, {part}-only model\n" + table.round(3).to_string())
    fig = dynamics_figure(timing.mode_curves(sd=(-2, 0, 2)), amplitude.mode_curves(sd=(-2, 0, 2)),
                          result.typicality.to_dataframe(), fps=aligned.attrs["fps"], aligned_time_maps=aligned.time_map,
                          title=f"GRID: 11 clips on {aligned.attrs['reference']}'s time base (graph DTW), "
                                f"shared motion space, min_rate={min_rate}")
    with atomic_path(out / "grid_dynamics.png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    print(f"\nfigure: {out / 'grid_dynamics.png'}  ({time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
