"""03 — Make the stimuli: manipulated dynamics rendered as video, with the speech kept in sync.

Reads what 01_align_speakers.py and 02_model_dynamics.py wrote (landmarks, trajectories, the
common time base, the face models, the dynamics model and its typicality table) and a stimulus
plan (a TOML file: which speakers, which manipulation, which levels, how many participants, which
counterbalancing design; the format is in dynmodel/rendering/stimuli.py). It checks the plan
against the data, makes every stimulus (the dynamics model exaggerates or reduces timing and
amplitude; a transfer puts one speaker's movement on another's timing; the speech is warped with
the same time map), measures the lag between mouth opening and speech envelope before and after
each manipulation, and writes into reports/generated/03_make_stimuli/:

    stimuli/                 the stimulus set: stimuli/<id>.mp4 and .wav, datasets/<id>.nc,
                             manifest.csv (sha256 of every file), orders.csv, plan.json and
                             conditions/participant_NN.csv (one PsychoPy conditions file each)
    report.html              the manifest, contact sheets, the videos and the sync table
    figures/, tables/        the report's PNGs and CSVs

Run it from the repository root after 01 and 02:

    python analyses/03_make_stimuli.py                        # analyses/plans/example_plan.toml
    python analyses/03_make_stimuli.py my_plan.toml --aligned run/01 --dynamics run/02

Then run the study with the conditions files, and 04_analyse_ratings.py on its ratings.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

import dynmodel as dm
from dynmodel.sections import record_stimuli, record_sync  # contact sheets, videos, sync table
from dynmodel.rendering.stimuli import presentation_orders, read_plan
from dynmodel.report.run import RunRecord, report_from_folder

repo = Path(__file__).resolve().parents[1]
generated = repo / "reports" / "generated"
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("plan", nargs="?", type=Path, default=repo / "analyses" / "plans" / "example_plan.toml",
                    help="stimulus plan (.toml or .csv); default analyses/plans/example_plan.toml")
parser.add_argument("--aligned", type=Path, default=generated / "01_align_speakers",
                    help="01's output folder (default reports/generated/01_align_speakers/)")
parser.add_argument("--dynamics", type=Path, default=generated / "02_model_dynamics",
                    help="02's output folder (default reports/generated/02_model_dynamics/)")
parser.add_argument("--out", type=Path, default=generated / "03_make_stimuli",
                    help="output folder (default reports/generated/03_make_stimuli/)")
args = parser.parse_args()
start = time.perf_counter()

# load (datasets are checked against their schemas as they are read)
landmarks = dm.load(args.aligned / "landmarks.nc", kind="landmarks")
trajectories = dm.load(args.aligned / "trajectories.nc", kind="trajectories")
aligned = dm.load(args.aligned / "aligned.nc", kind="aligned")
models = dm.load_face_models(args.aligned / "models")
model = dm.load_dynamics(args.dynamics / "dynamics_model.nc")
typicality = pd.read_csv(args.dynamics / "typicality.csv", index_col="sequence")
plan = read_plan(args.plan)

# validate: the dynamics model is this time base's, the plan names sequences that exist
names = [str(s) for s in aligned["sequence"].values]
if model.reference_ != aligned.attrs["reference"] or model.n_sequences_ != len(names):
    raise SystemExit(f"03: the dynamics model ({model.n_sequences_} sequences, reference {model.reference_}) was "
                     f"not fitted on {args.aligned / 'aligned.nc'} ({len(names)}, reference "
                     f"{aligned.attrs['reference']}): re-run 02 on it.")
used = {s.sequence for s in plan.stimuli} | {str(s.parameters["timing_from"]) for s in plan.stimuli
                                             if "timing_from" in s.parameters}
unknown = sorted(used - set(names))
if unknown:
    raise SystemExit(f"03: the plan {args.plan} names {unknown}, which are not among the sequences {names}.")
speaker = dict(zip(names, aligned["speaker"].values.astype(str)))
no_model = sorted({speaker[s.sequence] for s in plan.stimuli} - set(models.appearance))
if no_model:
    raise SystemExit(f"03: no appearance model for speaker(s) {no_model}: re-run 01.")
flag = next(c for c in typicality.columns if c.startswith("atypical at"))
atypical = sorted({s.sequence for s in plan.stimuli if typicality.loc[s.sequence, flag]})
orders = presentation_orders(len(plan.stimuli), plan.participants, plan.design, plan.seed)
per_position = np.stack([(orders == k).sum(axis=0) for k in range(len(plan.stimuli))])
balance = (f"{plan.participants} participants, {plan.design} design: each stimulus is at each trial position "
           f"{per_position.min()}" + (f" to {per_position.max()} times" if per_position.min() != per_position.max()
                                      else " times (balanced)"))

# make: every stimulus of the plan, rendered, with a manifest and counterbalanced orders
manipulator = dm.stimulus_manipulator(aligned, model=model, trajectories=trajectories)
stimulus_set = dm.make_stimuli(plan, manipulator, args.out / "stimuli", models=models)
manifest = stimulus_set.manifest

# summary (the sync table is measured while the report is written, below)
shown = manifest[["stimulus_id", "speaker", "manipulation", "level", "manipulation_detail", "render_mode",
                  "n_frames", "duration_s"]].rename(columns={
    "stimulus_id": "stimulus", "manipulation_detail": "what was done", "render_mode": "frames drawn by",
    "n_frames": "frames", "duration_s": "seconds"})
print(f"plan {args.plan.name}: {len(plan.stimuli)} stimuli; {balance}")
if atypical:
    print(f"note: {', '.join(atypical)} flagged atypical ({flag}) by 02: a stimulus set usually starts "
          "from typical speakers")
print(shown.to_string(index=False))

# write the report
out = args.out
record = RunRecord(out, title="03 — Make the stimuli", subtitle=f"{args.plan.name} · dynmodel {dm.__version__}")
record.text("Plan", f"{plan.name}: {len(plan.stimuli)} stimuli from {len(used)} sequences of {args.aligned}; "
                    f"{balance}." + (f" Flagged atypical by 02: {', '.join(atypical)}." if atypical else ""))
record.table("Plan", typicality.loc[sorted(used)].reset_index()[
    ["sequence", "distance (Mahalanobis)", "typicality p-value", "corrected p-value", flag]],
    "Typicality (from 02) of the sequences the plan uses.", name="plan_typicality", flag_column=flag)
record.table("Stimuli", shown, "The stimulus set (stimuli/manifest.csv has checksums of every file; "
             "stimuli/conditions/ has one PsychoPy conditions file per participant, in counterbalanced order).",
             name="manifest")
record_stimuli(record, out, manifest, landmarks)
sync_table = record_sync(record, out, manifest, landmarks)
record.provenance("Provenance", f"dynmodel {dm.__version__}; plan {args.plan.resolve()}; aligned "
                                f"{(args.aligned / 'aligned.nc').resolve()}; dynamics "
                                f"{(args.dynamics / 'dynamics_model.nc').resolve()}")
report = report_from_folder(out)
print(sync_table.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
print(f"largest change of audio-video lag: {np.nanmax(np.abs(sync_table['change in lag (frames)'])):.2f} frames")
print(f"\nwrote:\n  {stimulus_set.folder / 'manifest.csv'} ({len(manifest)} videos)\n  "
      f"{stimulus_set.folder / 'conditions'} ({len(stimulus_set.conditions_files)} conditions files)\n  {report}")
print(f"({time.perf_counter() - start:.0f} s)")
