"""Calibration and power of typicality on simulated populations, through the PUBLIC path.

Each population is simulated (``dynmodel.dynamics.simulate_aligned``: smooth random time warps,
amplitude changes and frame noise), its *trajectories* are aligned with ``dm.align`` (defaults:
``gwddtw``, automatic weights, the medoid as reference) and judged with ``dm.fit_dynamics``
(defaults: leave-one-out re-alignment, 999 simulated null draws, Holm at 5 %). ``--true-maps``
uses the simulation's true time maps instead of the DTW (the ideal alignment).

1. Homogeneous populations, Gaussian and heavy-tailed (Student t, df = 3, per coefficient) speaker
   effects: the uniformity of the p-values (Kolmogorov-Smirnov), the rate at 0.05, the
   family-wise rate (any Holm flag in a population), and whether the *reference's* p-values are
   distributed like the others' (two-sample KS; their rate at 0.05 and mean).
   ``contaminated`` populations are homogeneous too (Gaussian speakers, each of them with
   probability ``--contamination-rate``, default 1/n, shifted as a planted outlier is): a
   heavy-tailed mixture. Their family-wise rate is at least the share of populations with
   exactly one contaminated speaker (about 37 % at rate 1/n) times the power against a
   planted outlier, for any test (``dynmodel/dynamics/typicality.py``, item 19); the row
   reports both.
2. One planted atypical sequence (timing or amplitude, 3 and 5 SD added to each of its
   coefficients): how often it is flagged (power) and how often another sequence is.

Every rate has a binomial 95 % interval. The run is sized by ``--populations`` and ``--planted``
(CPU-heavy: about 2 s per population of 11 and 7 s per population of 30 on a loaded 2-core machine).

``--template CLIP`` makes the populations say a bundled GRID clip's face-space trajectory
instead of synthetic content (the calibration depends on the content; ``benchmarks/README.md``).

Run:  python benchmarks/calibrate_typicality.py --sequences 11 [--populations 150] [--planted 50]
          [--populations-of gaussian t3 contaminated] [--null-tails 3] [--template lbbc2a] [--first-seed 1000]
          [--planted-first-seed 300000] [--true-maps] [--realign-step-pattern none] [--out /tmp/dyn]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats as st
from statsmodels.stats.multitest import multipletests

import dynmodel as dm
from dynmodel.dynamics import simulate_aligned
from dynmodel.dynamics.typicality import TAIL_TEST_LEVEL


def interval(k, n):
    lo, hi = st.binomtest(int(k), int(n)).proportion_ci(0.95)
    return f"{100 * lo:.1f}-{100 * hi:.1f}"


def grid_template(name):
    """A bundled GRID clip's trajectory in motion space (the README's path), its valid frames."""
    from dynmodel.landmarks.formats import load_grid_landmarks

    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    trajectories = dm.project(dm.fit_face_models(landmarks), landmarks, space="motion")
    clip = trajectories.sel(sequence=name)
    return clip["trajectory"].values[clip["valid"].values]


def judged(args, seed, tails, plant=None, contamination=None):
    content = {} if args.template_array is None else {"template": args.template_array, "n_frames": 75}
    aligned, trajectories = simulate_aligned(n_sequences=args.sequences, seed=seed, tails=tails, plant=plant,
                                             contamination=contamination, **content)
    simulated = aligned
    if not args.true_maps:
        aligned = dm.align(trajectories, reference=args.reference, features="face", smoothing=0,
                           step_pattern=args.step_pattern)
    start = time.perf_counter()
    result = dm.fit_dynamics(aligned, n_bootstrap=args.bootstrap, random_state=seed, tails=args.null_tails,
                             rate_floor=args.rate_floor, null_scale=args.null_scale,
                             realign_step_pattern=args.realign_step_pattern,
                             realign_smoothing=args.realign_smoothing, confirm_smoothing=args.confirm_smoothing)
    seconds = time.perf_counter() - start
    table = result.typicality.to_dataframe()
    table.attrs["seconds"] = seconds
    table["re-aligned with"] = result.typicality.table.attrs.get("realign_step_pattern", "")
    table["re-aligned on smoothing"] = result.typicality.table.attrs.get("realign_smoothing", -1)
    table["confirmed by smoothing"] = result.typicality.table.attrs.get("confirmed by smoothing", -1)
    table["is reference"] = table.index == aligned.attrs["reference"]
    truth = simulated.attrs["coefficient_norm"]
    table["true norm"] = truth
    table["most extreme (true)"] = truth == truth.max()
    table["most central (true)"] = truth == truth.min()
    table["true medoid"] = table.index == simulated.attrs["true_medoid"]
    table["contaminated"] = table.index.isin(simulated.attrs.get("contaminated", "").split(","))
    return table


def contamination(args, population):
    if population != "contaminated":
        return None
    rate = 1.0 / args.sequences if args.contamination_rate is None else args.contamination_rate
    return (rate, args.contamination_part, args.contamination_size)


def _contaminated(tables, args, population):
    """Contaminated populations: how often exactly one speaker was contaminated, and how often
    that one was flagged (the power against a planted outlier, on the same footing)."""
    if population != "contaminated":
        return {}
    one = [t for t in tables if t["contaminated"].sum() == 1]
    caught = sum(bool(t.loc[t["contaminated"], "atypical at 5 %"].iloc[0]) for t in one)
    fw_clean = sum(bool(t.loc[~t["contaminated"], "atypical at 5 %"].any()) for t in tables)
    rate, part, size = contamination(args, population)
    return {"contamination": f"rate {rate:.3g}, {part} +{size:g} SD",
            "populations with exactly one contaminated (%)": 100 * len(one) / len(tables),
            "that one flagged (%)": 100 * caught / len(one) if one else np.nan,
            "that one flagged CI": interval(caught, len(one)) if one else "",
            "bound: exactly one x that one flagged (%)": 100 * caught / len(tables),
            "family-wise, clean speakers only (%)": 100 * fw_clean / len(tables)}


def homogeneous(args, population):
    tails = 3.0 if population == "t3" else None
    tables = [judged(args, seed, tails, contamination=contamination(args, population))
              for seed in range(args.first_seed, args.first_seed + args.populations)]
    all_p = pd.concat([t.assign(seed=args.first_seed + i) for i, t in enumerate(tables)])
    p = all_p["typicality p-value"].values
    ref = all_p.loc[all_p["is reference"], "typicality p-value"].values
    others = all_p.loc[~all_p["is reference"], "typicality p-value"].values
    k05 = int((p <= 0.05).sum())
    fw = sum(bool(t["atypical at 5 %"].any()) for t in tables)
    flagged = all_p[all_p["atypical at 5 %"]]
    return {
        "population": population, "sequences": args.sequences, "populations": args.populations,
        "KS p (uniform)": st.kstest(p, "uniform").pvalue,
        "p <= 0.05 (%)": 100 * k05 / len(p), "p <= 0.05 CI": interval(k05, len(p)),
        "family-wise (%)": 100 * fw / args.populations, "family-wise CI": interval(fw, args.populations),
        "reference p <= 0.05 (%)": 100 * (ref <= 0.05).mean(), "reference mean p": ref.mean(),
        "others mean p": others.mean(), "KS p (reference vs others)": st.ks_2samp(ref, others).pvalue,
        "p >= 0.9 (%)": 100 * (p >= 0.9).mean(),
        # selection or privilege? the members an alignment that saw the truth would find central
        "true medoid mean p": all_p.loc[all_p["true medoid"], "typicality p-value"].mean(),
        "most central (true) mean p": all_p.loc[all_p["most central (true)"], "typicality p-value"].mean(),
        "KS p (reference vs true medoid)": st.ks_2samp(
            ref, all_p.loc[all_p["true medoid"], "typicality p-value"].values).pvalue,
        "reference is the true medoid (%)": 100 * all_p.loc[all_p["is reference"], "true medoid"].mean(),
        "flagged: mean frozen frames": flagged["frozen frames"].mean() if len(flagged) else np.nan,
        "all: mean frozen frames": all_p["frozen frames"].mean(),
        "rank corr(p, frozen frames)": st.spearmanr(all_p["typicality p-value"], all_p["frozen frames"]).statistic,
        "rank corr(p, true norm)": st.spearmanr(all_p["typicality p-value"], all_p["true norm"]).statistic,
        "flagged: the population's most extreme (true) (%)":
            100 * flagged["most extreme (true)"].mean() if len(flagged) else np.nan,
        "flagged: median distance p": flagged["distance p-value"].median() if len(flagged) else np.nan,
        "flagged: median residual p": flagged["residual p-value"].median() if len(flagged) else np.nan,
        "flagged: median true norm": flagged["true norm"].median() if len(flagged) else np.nan,
        "all: median true norm": all_p["true norm"].median(),
        "mean modes used": all_p["modes used"].mean(),
        "re-aligned with symmetricP1 (%)": 100 * np.mean([t["re-aligned with"].iloc[0] == "symmetricP1" for t in tables]),
        "re-aligned on smoothing (frames)": ",".join(sorted({str(t["re-aligned on smoothing"].iloc[0]) for t in tables})),
        "confirmed by smoothing (frames)": ",".join(sorted({str(t["confirmed by smoothing"].iloc[0]) for t in tables})),
        **_gaussian_alone(tables, args),
        **_contaminated(tables, args, population),
        "seconds per population": np.mean([t.attrs.get("seconds", np.nan) for t in tables]),
    }, all_p


def _gaussian_alone(tables, args):
    """With ``--null-tails auto``: what the Gaussian default alone flagged on the same populations,
    and how many leave-one-out sets the heavy-tail test called heavy."""
    if args.null_tails != "auto":
        return {}
    fw = sum(bool(multipletests(t["typicality p-value (Gaussian null)"].values, 0.05, "holm")[0].any()) for t in tables)
    return {"family-wise, Gaussian null alone (%)": 100 * fw / len(tables),
            "heavy-tailed sets (%)": 100 * np.mean(np.concatenate(
                [t["heavy-tail test p-value"].values < TAIL_TEST_LEVEL for t in tables]))}


def planted(args, population, part, size):
    if population == "contaminated":  # its planted case is the Gaussian one's
        return None
    tails = 3.0 if population == "t3" else None
    hit = other = alone = 0
    modes = []
    for i in range(args.planted):
        seed = args.planted_first_seed + i
        table = judged(args, seed, tails, plant=(0, part, size))
        modes.append(table["modes used"].iloc[0])
        flag = table["atypical at 5 %"]
        hit += bool(flag.iloc[0])
        if args.null_tails == "auto":
            alone += bool(multipletests(table["typicality p-value (Gaussian null)"].values, 0.05, "holm")[0][0])
        other += int(flag.iloc[1:].sum())
    return {"population": population, "sequences": args.sequences, "planted in": part, "size (SD)": size,
            "populations": args.planted, "planted flagged (%)": 100 * hit / args.planted,
            "flagged CI": interval(hit, args.planted),
            "others flagged (%)": 100 * other / (args.planted * (args.sequences - 1)),
            **({"flagged by the Gaussian null alone (%)": 100 * alone / args.planted}
               if args.null_tails == "auto" else {}),
            "mean modes used": float(np.mean(modes))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sequences", type=int, default=11)
    ap.add_argument("--populations", type=int, default=150, help="homogeneous populations per distribution")
    ap.add_argument("--planted", type=int, default=50, help="populations per planted case")
    ap.add_argument("--bootstrap", type=int, default=999)
    ap.add_argument("--populations-of", nargs="+", default=["gaussian", "t3"], choices=["gaussian", "t3", "contaminated"],
                    help="gaussian, t3 and/or contaminated (Gaussian speakers, each shifted as a planted outlier "
                         "with probability --contamination-rate)")
    ap.add_argument("--contamination-rate", type=float, default=None, help="default 1 / --sequences")
    ap.add_argument("--contamination-part", default="timing", choices=["timing", "amplitude"])
    ap.add_argument("--contamination-size", type=float, default=5.0, help="SD added to each coefficient")
    ap.add_argument("--sizes", nargs="+", type=float, default=[3.0, 5.0])
    ap.add_argument("--null-tails", default="gaussian", help="the typicality's 'tails' option: gaussian, auto or a df")
    ap.add_argument("--null-scale", default="auto", help="the typicality's 'null_scale' option")
    ap.add_argument("--parts", nargs="+", default=["timing", "amplitude"], help="planted in timing and/or amplitude")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed of the homogeneous populations")
    ap.add_argument("--planted-first-seed", type=int, default=100_000, help="first seed of the planted populations")
    ap.add_argument("--rate-floor", type=lambda v: None if v == "none" else float(v), default=0.45)
    ap.add_argument("--reference", default=None,
                    help="align to this sequence (e.g. s1, a random member) instead of the medoid")
    ap.add_argument("--true-maps", action="store_true", help="use the true time maps instead of dm.align")
    ap.add_argument("--template", default=None,
                    help="say a bundled GRID clip's face-space trajectory (e.g. lbbc2a) instead of synthetic content")
    ap.add_argument("--step-pattern", default="symmetric1",
                    help="dm.align's DTW step pattern, e.g. symmetricP1 (typicality re-aligns with --realign-step-pattern)")
    ap.add_argument("--realign-step-pattern", default="auto", type=lambda v: None if v == "none" else v,
                    help="typicality's re-alignment step pattern (default auto: symmetricP1, dm.align's with "
                         "--null-tails; 'none': as dm.align did)")
    ap.add_argument("--realign-smoothing", default=None, type=lambda v: None if v == "none" else int(v),
                    help="typicality's realign_smoothing (default: as dm.align did)")
    ap.add_argument("--confirm-smoothing", default="auto", type=lambda v: v if v == "auto" else (None if v == "none" else int(v)),
                    help="typicality's confirm_smoothing (default auto: 9 frames from 20 sequences; 'none': no second "
                         "re-alignment)")
    ap.add_argument("--out", default="/tmp/dyn")
    args = ap.parse_args(argv)
    args.template_array = None if args.template is None else grid_template(args.template)
    if args.null_tails not in ("gaussian", "auto"):
        args.null_tails = float(args.null_tails)
    t0 = time.time()
    calib, power = [], []
    for population in args.populations_of if args.populations else ():
        row, _ = homogeneous(args, population)
        calib.append(row)
        print(json.dumps(row, default=str), flush=True)
    for population in args.populations_of:
        for part in args.parts:
            for size in args.sizes:
                row = planted(args, population, part, size) if args.planted else None
                if row is not None:
                    power.append(row)
                    print(json.dumps(row, default=str), flush=True)
    path = "true time maps" if args.true_maps else f"dm.align (gwddtw, reference {args.reference or 'the medoid'})"
    if args.template:
        path += f"; content: GRID {args.template} in motion space"
    if args.step_pattern != "symmetric1":
        path += f"; dm.align step pattern {args.step_pattern}"
    path += f"; re-aligned with {args.realign_step_pattern or args.step_pattern} (the realign_step_pattern option)"
    path += f", realign_smoothing={args.realign_smoothing}, confirm_smoothing={args.confirm_smoothing}"
    print(f"\nHomogeneous populations of {args.sequences} ({path}; {args.bootstrap} null draws; Holm at 5 %)")
    print(pd.DataFrame(calib).to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    if power:
        print(f"\nOne planted atypical sequence ({args.planted} populations per case)")
        print(pd.DataFrame(power).to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    print(f"\n{time.time() - t0:.0f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(calib + power).to_csv(out / f"typicality_calibration_{args.sequences}_{args.reference or 'medoid'}.csv",
                                       index=False)


if __name__ == "__main__":
    main()
