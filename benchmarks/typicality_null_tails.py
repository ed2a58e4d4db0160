"""Which null holds the family-wise rate under heavy tails, and what it costs in power.

The diagnosis behind the typicality default (issue #18): every population is simulated, aligned
once with ``dm.align`` (as ``calibrate_typicality.py`` does) and then judged by
``loo_statistics`` with several simulated nulls -- Gaussian (the default) and multivariate t with
``ν`` = 8, 5, 3 (``tails=``) -- so the nulls are compared on the same alignments. For each it
prints the family-wise rate (any Holm flag at 5 %), the rate at 0.05 and how often the planted
sequence (``s1``) is flagged, with binomial 95 % intervals. ``--vary modes`` compares the
number of modes of the distance instead (the model's, 7 -- the default cap -- and 4), with the
Gaussian null.

``--tail-information`` measures whether a leave-one-out set can tell the tails (the idea behind a
per-member tail estimate): the kurtosis of the set without a t3 population's most extreme member
against that of the set without a planted 5 SD timing outlier (Gaussian population), as an AUC.

Run:  python benchmarks/typicality_null_tails.py --sequences 11 --populations 40 --population t3
      python benchmarks/typicality_null_tails.py --sequences 11 --populations 20 --plant timing:5
      python benchmarks/typicality_null_tails.py --sequences 30 --populations 20 --vary modes --seed 0
      python benchmarks/typicality_null_tails.py --sequences 11 --populations 30 --tail-information
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd
import scipy.stats as st
from statsmodels.stats.multitest import multipletests

import dynmodel as dm
from dynmodel.dynamics import DynamicsModel, loo_statistics, simulate_aligned

NULLS = ("gaussian", 8.0, 5.0, 3.0)
MODES = (10_000, 7, 4)  # 10,000: as many as the model keeps (no cap)
VARIANTS = {"tails": NULLS, "modes": MODES, "null_scale": ("members", "data", "model"), "rate_floor": (0.45, 0.33, 0.25, None)}


def interval(k, n):
    lo, hi = st.binomtest(int(k), int(n)).proportion_ci(0.95)
    return f"{100 * lo:.1f}-{100 * hi:.1f}"


def _value(text):
    if text == "none":
        return None
    try:
        return int(text) if text.isdigit() else float(text)
    except ValueError:
        return text


def _loo_coordinates(aligned):
    """Each member's leave-one-out set in the coordinates typicality judges it in (its span)."""
    from dynmodel.dynamics.realign import realignments

    everyone, cases = realignments(aligned, consensus=False)
    q = min(DynamicsModel(min_rate=0.45).fit(everyone).n_modes_, 7, aligned.sizes["sequence"] - 4)
    out = []
    for case in cases.values():
        loo = DynamicsModel(min_rate=0.45, n_modes=q).fit(case.others)
        train = loo._features(*loo._check_same_base(case.others))
        out.append(train - train.mean(0))
    return out


def _kurtosis(rows):
    u = np.linalg.svd(rows, full_matrices=False)[0]
    n, out = len(rows), {}
    for m in (1, 2, 3, 7):
        r = n * (u[:, :m] ** 2).sum(1)
        out[f"Mardia, {m} modes"] = (r ** 2).mean()
        out[f"largest / median distance, {m} modes"] = r.max() / np.median(r)
    return out


def tail_information(args):
    planted, extreme = [], []
    for i in range(args.populations):
        _, trajectories = simulate_aligned(n_sequences=args.sequences, seed=100_000 + i, plant=(0, "timing", 5.0))
        planted.append(_kurtosis(_loo_coordinates(dm.align(trajectories, features="face", smoothing=0))[0]))
        truth, trajectories = simulate_aligned(n_sequences=args.sequences, seed=200 + i, tails=3.0)
        k = int(np.argmax(truth.attrs["coefficient_norm"]))
        extreme.append(_kurtosis(_loo_coordinates(dm.align(trajectories, features="face", smoothing=0))[k]))
    rows = []
    for key in planted[0]:
        a, b = np.array([p[key] for p in planted]), np.array([e[key] for e in extreme])
        auc = (b[:, None] > a[None]).mean() + 0.5 * (b[:, None] == a[None]).mean()
        rows.append({"statistic of the leave-one-out set": key, "without a planted outlier (median)": np.median(a),
                     "without a t3 population's most extreme (median)": np.median(b), "AUC": auc})
    print(f"Can a leave-one-out set of {args.sequences - 1} tell the tails? ({args.populations} populations each)")
    print(pd.DataFrame(rows).to_string(index=False, float_format=lambda v: f"{v:.2f}"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sequences", type=int, default=11)
    ap.add_argument("--populations", type=int, default=40)
    ap.add_argument("--population", default="gaussian", help="gaussian or t3 (speaker effects)")
    ap.add_argument("--plant", default=None, help="e.g. timing:5 or amplitude:5 (planted in s1)")
    ap.add_argument("--bootstrap", type=int, default=999)
    ap.add_argument("--vary", choices=tuple(VARIANTS), default="tails")
    ap.add_argument("--values", nargs="+", default=None,
                    help="the values of the varied option (default: all of VARIANTS[vary]); 'auto', numbers or names")
    ap.add_argument("--seed", type=int, default=None, help="first seed (default 200, planted 100000)")
    ap.add_argument("--tail-information", action="store_true", help="see the module docstring")
    args = ap.parse_args(argv)
    if args.tail_information:
        return tail_information(args)
    variants = VARIANTS[args.vary] if args.values is None else tuple(_value(v) for v in args.values)
    tails = None if args.population == "gaussian" else 3.0
    plant = None if args.plant is None else (0, args.plant.split(":")[0], float(args.plant.split(":")[1]))
    flags = {v: [] for v in variants}
    rate = {v: [] for v in variants}
    s1_parts = {v: [] for v in variants}  # the planted member's distance and residual p-values
    for i in range(args.populations):
        seed = (args.seed if args.seed is not None else 200 if plant is None else 100_000) + i
        _, trajectories = simulate_aligned(n_sequences=args.sequences, seed=seed, tails=tails, plant=plant)
        aligned = dm.align(trajectories, features="face", smoothing=0)
        for v in variants:
            option = {"modes": min(v, args.sequences - 4)} if args.vary == "modes" else {args.vary: v}
            if args.vary == "modes" and v == 10_000:  # the model's own number of modes, without the default cap
                option = {"modes": int(DynamicsModel().fit(aligned).n_modes_)}
            table = loo_statistics(DynamicsModel(), aligned, n_bootstrap=args.bootstrap, random_state=seed, **option)
            p = table["typicality p-value"].values
            s1_parts[v].append(table[["distance p-value", "residual p-value"]].values[0])
            flags[v].append(multipletests(p, 0.05, "holm")[0])
            rate[v].append(p <= 0.05)
    rows = []
    for v in variants:
        f = np.array(flags[v])
        fw, s1, r = int(f.any(1).sum()), int(f[:, 0].sum()), np.concatenate(rate[v])
        name = "the model's" if (args.vary == "modes" and v == 10_000) else v
        rows.append({args.vary: name, "populations": args.populations,
                     "family-wise (%)": 100 * fw / len(f), "family-wise CI": interval(fw, len(f)),
                     "p <= 0.05 (%)": 100 * r.mean(), "p <= 0.05 CI": interval(r.sum(), r.size),
                     "s1 flagged (%)": 100 * s1 / len(f), "s1 flagged CI": interval(s1, len(f)),
                     "s1 median p (distance; residual)": "{:.3f}; {:.3f}".format(*np.median(s1_parts[v], 0))})
    print(f"{args.population} populations of {args.sequences}, planted {args.plant or 'nothing'}")
    print(pd.DataFrame(rows).to_string(index=False, float_format=lambda v: f"{v:.1f}"))


if __name__ == "__main__":
    main()
