"""02 — Model the dynamics: mean timing and amplitude, their modes, and each speaker's typicality.

Reads the common time base that 01_align_speakers.py wrote (aligned.nc, with trajectories.nc to
check that the two belong together), fits the statistical model of dynamics (timing as the log
rate of each time map, amplitude as the trajectory on the common time base, one PCA of both) and
judges every sequence's typicality by a model fitted without it (leave-one-out), corrected for
testing many and flagged at 5 %. Writes into reports/generated/02_model_dynamics/:

    dynamics_model.nc      the fitted model (netCDF; read it back with dm.load_dynamics)
    typicality.csv         one row per sequence: distances, p-values, flag
    report.html            the dynamics figure, the modes and the typicality table
    figures/, tables/      the report's PNGs and CSVs

Run it from the repository root after 01:

    python analyses/02_model_dynamics.py
    python analyses/02_model_dynamics.py --aligned my_run/01/ --level 0.01

Then run 03_make_stimuli.py.
"""

import argparse
import time
from pathlib import Path

import dynmodel as dm
from dynmodel.sections import record_dynamics  # the dynamics figure and tables
from dynmodel.io.store import atomic_path
from dynmodel.report.run import RunRecord, report_from_folder

repo = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--aligned", type=Path, default=repo / "reports" / "generated" / "01_align_speakers",
                    help="01's output folder (aligned.nc, trajectories.nc); "
                         "default reports/generated/01_align_speakers/")
parser.add_argument("--level", type=float, default=0.05,
                    help="flag sequences atypical at this level (default 0.05)")
parser.add_argument("--n-bootstrap", type=int, default=999,
                    help="draws of the simulated null per sequence (default 999)")
parser.add_argument("--out", type=Path, default=repo / "reports" / "generated" / "02_model_dynamics",
                    help="output folder (default reports/generated/02_model_dynamics/)")
args = parser.parse_args()
start = time.perf_counter()

# load (each file is checked against its schema as it is read)
aligned = dm.load(args.aligned / "aligned.nc", kind="aligned")
trajectories = dm.load(args.aligned / "trajectories.nc", kind="trajectories")

# validate: the two files are one run's, and there are enough speakers to judge each by the others
names = [str(s) for s in aligned["sequence"].values]
if names != [str(s) for s in trajectories["sequence"].values]:
    raise SystemExit(f"02: aligned.nc has sequences {names}, trajectories.nc "
                     f"{[str(s) for s in trajectories['sequence'].values]}: they are not from the same run of 01.")
if (aligned["n_frames"].values != trajectories["n_frames"].values).any():
    raise SystemExit("02: the sequences of aligned.nc and trajectories.nc have different lengths: re-run 01.")
if len(names) < 5:
    raise SystemExit(f"02: {len(names)} sequences; leave-one-out typicality needs at least 5 (4 to judge each one).")
if not 0 < args.level < 1:
    raise SystemExit(f"02: --level must be between 0 and 1, got {args.level}.")

# fit: the model of dynamics and every sequence's leave-one-out typicality
dynamics = dm.fit_dynamics(aligned, level=args.level, n_bootstrap=args.n_bootstrap)
typicality = dynamics.typicality.to_dataframe()
typicality.index.name = "sequence"

# summary
summary = dynamics.summary()
print(summary.as_text())

# write: the model, the typicality table, the report
out = args.out
out.mkdir(parents=True, exist_ok=True)
model_path = dm.save_dynamics(dynamics.model, out / "dynamics_model.nc")
with atomic_path(out / "typicality.csv") as tmp:
    typicality.to_csv(tmp)
record = RunRecord(out, title="02 — Model the dynamics",
                   subtitle=f"{len(names)} sequences from {args.aligned} · dynmodel {dm.__version__}")
record.text("Data", f"{len(names)} sequences on the common time base of {aligned.attrs['reference']} "
                    f"({aligned.sizes['ref_frame']} frames, {aligned.sizes['mode']} motion modes); "
                    f"aligned by {aligned.attrs['method']}.")
record.text("Dynamics", summary.parts[0][1])  # the model in words
record_dynamics(record, dynamics, aligned)
record.provenance("Provenance", f"dynmodel {dm.__version__}; level {args.level:g}, "
                                f"{dynamics.typicality.correction} correction, {args.n_bootstrap} draws, seed "
                                f"{dynamics.typicality.random_state}; aligned: "
                                f"{(args.aligned / 'aligned.nc').resolve()}")
report = report_from_folder(out)
flagged = dynamics.typicality.atypical()
print(f"atypical at {100 * args.level:g} %: {', '.join(flagged) if flagged else 'none'}")
print(f"\nwrote:\n  {model_path}\n  {out / 'typicality.csv'}\n  {report}")
print(f"({time.perf_counter() - start:.0f} s)")
