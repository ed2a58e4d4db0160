"""Calibration of the leave-one-out typicality p-values on simulated populations.

1. Homogeneous populations (``dynmodel.dynamics.simulate_aligned``, 11 sequences each, many
   seeds): the typicality p-values should be uniform (Kolmogorov-Smirnov test) and a sequence
   should be flagged at p <= 0.05 about 5 % of the time (binomial 95 % interval given).
   The distance's and the residual's own p-values, and the textbook Hotelling-F reference
   (modes fixed in advance), are measured alongside.
2. Populations with one planted atypical sequence (timing or amplitude, several sizes): how
   often it is flagged after the Holm correction, and how often another sequence is.

Run:  python benchmarks/calibrate_typicality.py [--simulations 200] [--bootstrap 199] [--out /tmp/dyn]
Writes a table to stdout and a figure (p-value histograms and QQ plot) to ``--out``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats as st

from dynmodel.dynamics import DynamicsModel, loo_statistics, simulate_aligned, typicality
from dynmodel.io.store import atomic_path


def binomial_interval(k, n):
    lo, hi = st.binomtest(int(k), int(n)).proportion_ci(0.95)
    return lo, hi


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--simulations", type=int, default=200)
    ap.add_argument("--planted", type=int, default=40, help="simulations per planted case")
    ap.add_argument("--bootstrap", type=int, default=199)
    ap.add_argument("--sequences", type=int, default=11)
    ap.add_argument("--out", default="/tmp/dyn")
    args = ap.parse_args(argv)
    t0 = time.time()
    model = DynamicsModel()  # variance=0.95, part="both", timing_weight=0.5
    tables = []
    for seed in range(args.simulations):
        aligned, _ = simulate_aligned(n_sequences=args.sequences, seed=seed)
        tables.append(loo_statistics(model, aligned, n_bootstrap=args.bootstrap, random_state=seed).assign(seed=seed))
    null = pd.concat(tables)
    rows = []
    for col in ("typicality p-value", "distance p-value", "residual p-value", "distance p-value (Hotelling F, modes fixed)"):
        p = null[col].values
        k = int((p <= 0.05).sum())
        lo, hi = binomial_interval(k, len(p))
        rows.append({"p-value": col, "n": len(p), "KS p (uniform)": st.kstest(p, "uniform").pvalue,
                     "flagged at 0.05 (%)": 100 * k / len(p), "95 % interval (%)": f"{100 * lo:.1f}-{100 * hi:.1f}",
                     "flagged at 0.01 (%)": 100 * (p <= 0.01).mean()})
    calib = pd.DataFrame(rows).set_index("p-value")
    # family-wise: any sequence of a population flagged after Holm at 5 %
    from statsmodels.stats.multitest import multipletests
    fw = np.mean([multipletests(g["typicality p-value"].values, 0.05, "holm")[0].any() for _, g in null.groupby("seed")])
    print(f"Homogeneous populations: {args.simulations} x {args.sequences} sequences, {args.bootstrap} bootstrap draws, "
          f"modes used: median {null['modes used'].median():g}")
    print(calib.to_string(float_format=lambda v: f"{v:.3g}"))
    if args.bootstrap + 1 >= args.sequences / 0.05:
        print(f"populations with any sequence flagged after Holm at 5 %: {100 * fw:.1f} %")
    else:
        print(f"(family-wise rate after Holm not shown: with {args.bootstrap} draws the smallest p-value times "
              f"{args.sequences} exceeds 0.05; see 'other sequences flagged' below, with 999 draws)")
    power = []
    for part in ("timing", "amplitude"):
        for size in (2.0, 4.0, 6.0):
            hit = other = largest_residual = 0
            for seed in range(args.planted):
                aligned, _ = simulate_aligned(n_sequences=args.sequences, seed=10_000 + seed, plant=(0, part, size))
                res = typicality(model, aligned, n_bootstrap=999, random_state=seed).to_dataframe()
                flag = res["atypical at 5 %"]
                hit += bool(flag.iloc[0])
                other += int(flag.iloc[1:].sum())
                largest_residual += res["residual"].idxmax() == res.index[0]
            power.append({"planted in": part, "size (SD per coefficient)": size,
                          "planted sequence flagged (%)": 100 * hit / args.planted,
                          "other sequences flagged (%)": 100 * other / (args.planted * (args.sequences - 1)),
                          "planted has the largest residual (%)": 100 * largest_residual / args.planted})
    power = pd.DataFrame(power)
    print(f"\nPlanted atypical sequence ({args.planted} populations each, 999 bootstrap draws, Holm at 5 %):")
    print(power.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    print(f"\n{time.time() - t0:.0f} s")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, col in zip(axes[:2], ("typicality p-value", "residual p-value")):
        ax.hist(null[col], bins=20, range=(0, 1), density=True, color="0.6", edgecolor="white")
        ax.axhline(1, color="k", lw=1)
        ax.set(title=col, xlabel="p-value", ylabel="density")
    ax = axes[2]
    for col, style in (("typicality p-value", "-"), ("distance p-value", "-."), ("residual p-value", ":"),
                       ("distance p-value (Hotelling F, modes fixed)", "--")):
        p = np.sort(null[col].values)
        ax.plot(np.linspace(0, 1, len(p)), p, style, label=col)
    ax.plot([0, 1], [0, 1], color="0.7", lw=0.8)
    ax.set(title="QQ against uniform", xlabel="uniform quantile", ylabel="p-value quantile")
    ax.legend(fontsize=7)
    fig.suptitle(f"Leave-one-out typicality on {args.simulations} homogeneous simulated populations of {args.sequences}")
    fig.tight_layout()
    out = Path(args.out) / "typicality_calibration.png"
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    print("figure:", out)


if __name__ == "__main__":
    main()
