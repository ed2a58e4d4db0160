"""Does the ratings analysis keep its 5 %? False positives and interval coverage by simulation.

Simulated studies (``dynmodel.ratings.simulate_ratings``: by default 24 participants x 4
speakers x 3 levels x 2 repeats, ratings rounded to a 1-7 scale, the design of
``analyses/04_analyse_ratings.py``) under two truths:

- *intercept-only*: participants and speakers differ in their mean rating only;
- *random slopes*: they also differ in how the level moves them (slope SD ``--slope-sd``, 0.3 by
  default, for participants and for speakers) -- the usual case.

Each study is analysed with the default model (maximal random effects,
``(1 + level || participant) + (1 + level || speaker)``, t tests with Satterthwaite-type df)
and with random intercepts only. Reported: the rate of p < 0.05 for the level effect when it is
truly zero (false positives), the coverage of the 95 % interval for a true effect of 0.6 per
unit of level, both with binomial 95 % intervals, for the level as a number (``per unit of level``)
and as a factor (highest level vs the lowest).

Run:  python benchmarks/bench_ratings.py [--studies 400] [--participants 24] [--speakers 4]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import pandas as pd
import scipy.stats as st

from dynmodel import ratings


def interval(k, n):
    lo, hi = st.binomtest(int(k), int(n)).proportion_ci(0.95)
    return f"{100 * lo:.1f}-{100 * hi:.1f}"


def one_study(truth, slope_sd, effect, seed, args):
    sd = slope_sd if truth == "random slopes" else 0.0
    table = ratings.simulate_ratings(n_participants=args.participants, speakers=[f"s{k}" for k in range(args.speakers)],
                                     effect_per_level=effect, participant_slope_sd=sd, speaker_slope_sd=sd, seed=seed)
    out = {}
    for model in ("maximal", "intercepts"):
        for level, term in (("linear", "per unit of level"), ("categorical", "level 1.5 vs reference")):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                row = ratings.fit_ratings_model(table, level=level, random_effects=model).to_dataframe().set_index("term").loc[term]
            true = effect  # per unit of level, and level 1.5 vs 0.5 is one unit
            out[(model, level)] = (row["p-value"] < 0.05, row["CI 2.5 %"] <= true <= row["CI 97.5 %"],
                                   any("ModelSimplified" in type(w.message).__name__ for w in caught))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--studies", type=int, default=400)
    ap.add_argument("--participants", type=int, default=24)
    ap.add_argument("--speakers", type=int, default=4)
    ap.add_argument("--slope-sd", type=float, default=0.3)
    args = ap.parse_args(argv)
    t0 = time.time()
    rows = []
    for truth in ("intercept-only", "random slopes"):
        null = [one_study(truth, args.slope_sd, 0.0, seed, args) for seed in range(args.studies)]
        alt = [one_study(truth, args.slope_sd, 0.6, 100_000 + seed, args) for seed in range(args.studies)]
        for key in null[0]:
            fp = sum(s[key][0] for s in null)
            cover = sum(s[key][1] for s in alt)
            simplified = sum(s[key][2] for s in null + alt)
            rows.append({"truth": truth, "model": key[0], "level as": "number" if key[1] == "linear" else "factor (1.5 vs 0.5)",
                         "false positives (%)": 100 * fp / args.studies, "FP 95 % CI": interval(fp, args.studies),
                         "coverage (%)": 100 * cover / args.studies, "coverage 95 % CI": interval(cover, args.studies),
                         "simplified (%)": 100 * simplified / (2 * args.studies)})
    table = pd.DataFrame(rows)
    print(f"{args.studies} simulated studies per truth and effect ({args.participants} participants x {args.speakers} "
          f"speakers x 3 levels x 2 repeats, 1-7 scale; slope SD {args.slope_sd:g}); {time.time() - t0:.0f} s")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.1f}"))


if __name__ == "__main__":
    main()
