"""04 — Analyse the ratings that came back from the perceptual study.

Reads a ratings CSV (one row per trial: participant, speaker, manipulation, level, rating),
checks it, fits the mixed model with the maximal random effects the design supports (random
intercepts and random slopes of the level for participants and for speakers; Barr et al. 2013)

    rating ~ C(level) + (1 + level || participant) + (1 + level || speaker)

with t tests (Satterthwaite-type df). If it does not converge, the slopes are dropped one at a
time with a ModelSimplifiedWarning, and the report says what was dropped. The intercept-only
model rejects a true null in ~29 % of simulated studies when slopes vary (benchmarks/bench_ratings.py).

and writes a report to reports/generated/04_ratings/ (``--out`` for another folder). Run it on
the SIMULATED example:

    python analyses/04_analyse_ratings.py analyses/data/ratings_SIMULATED.csv

or on your own file in the same format.
"""

import argparse
from pathlib import Path

import dynmodel as dm
from dynmodel import ratings
from dynmodel.report.figures.ratings import plot_ratings_by_level
from dynmodel.report.html import Report

here = Path(__file__).resolve().parent
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("ratings", nargs="?", type=Path, default=here / "data" / "ratings_SIMULATED.csv",
                    help="ratings CSV (default: the SIMULATED example, analyses/data/ratings_SIMULATED.csv)")
parser.add_argument("--out", type=Path, default=here.parent / "reports" / "generated" / "04_ratings",
                    help="output folder (default reports/generated/04_ratings/)")
args = parser.parse_args()
ratings_file, out = args.ratings, args.out

# load and validate (every problem in the file is listed at once)
table = ratings.read_ratings(ratings_file)

# fit: the level as a factor (each level against the lowest) and as a slope
by_level = ratings.fit_ratings_model(table, level="categorical")
per_unit = ratings.fit_ratings_model(table, level="linear")

# summary
print(by_level.summary().as_text())
print()
print(per_unit.to_dataframe().to_string(index=False))

# write the report
report = Report("Ratings by manipulation level", subtitle=f"{ratings_file.name} · dynmodel {dm.__version__}")
section = report.section("Ratings")
if "SIMULATED" in ratings_file.name.upper():
    section.text("These ratings are SIMULATED (made by dynmodel.ratings.simulate_ratings), not real data.")
section.figure(plot_ratings_by_level(table), "Mean rating per manipulation level; grey lines are speakers.")
section.table(by_level.cell_means(), caption="Ratings per level")
model_text = by_level.formula + ("" if not by_level.simplified else
                                 f" (simplified: {', '.join(by_level.simplified)} dropped; the maximal model did not converge)")
report.section("Mixed model").text(model_text).table(
    by_level.to_dataframe(), caption="Each level against the lowest level"
).table(per_unit.to_dataframe(), caption="Level as a number (change per unit of level)").table(
    by_level.variance_components(), caption="Variance components"
)
path = report.write(out / "report.html")
print(f"\nreport: {path}")
