"""01 — Align the speakers: landmarks, face models, motion-space trajectories, one time base.

Reads tracker landmarks (by default the 11 GRID clips that ship with dynmodel), fits the face
models (a joint shape model, the shared motion space, one appearance model per speaker),
projects every frame into the shared motion space and puts every sequence on one common time
base with graph-based weighted derivative DTW and automatic weights (the paper's GWDTW). It
prints the path each sequence takes through the alignment graph, its cost and the frames the
raw warping path would have frozen, and writes into reports/generated/01_align_speakers/:

    landmarks.nc, trajectories.nc, aligned.nc     the datasets (netCDF, schema-checked)
    models/                                       the face models (netCDF, face_models.json)
    report.html                                   the alignment figures and tables
    figures/, tables/                             the report's PNGs and CSVs

Run it from the repository root:

    python analyses/01_align_speakers.py
    python analyses/01_align_speakers.py tracker_output.npz --videos clips/ --fps 25

(a tracker file is .npz/.npy arrays, an OpenFace .csv or a landmarks .nc; ``--videos`` is the
folder of the videos it was tracked on, one ``<sequence>.mp4`` or similar each.) Then run
02_model_dynamics.py on the output folder.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

import dynmodel as dm
from dynmodel.alignment import dtw
from dynmodel.alignment.graph import sequences_from_dataset
from dynmodel.cli import find_videos  # sequence name -> video file in a folder
from dynmodel.sections import record_alignment  # the alignment figures and table
from dynmodel.landmarks.formats import load_grid_landmarks
from dynmodel.report.figures.dtw import alignment_figure
from dynmodel.report.run import RunRecord, report_from_folder

repo = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("landmarks", nargs="?", help="tracker output (.npz/.npy, OpenFace .csv, landmarks .nc); "
                                                 "default: the 11 bundled GRID clips")
parser.add_argument("--videos", help="folder of the videos the landmarks were tracked on")
parser.add_argument("--fps", type=float, default=25.0, help="frame rate of the tracked videos (default 25)")
parser.add_argument("--max-gap", type=int, default=2, help="fill gaps of at most this many frames (default 2)")
parser.add_argument("--reference", help="sequence whose time base all share (default: the graph's medoid)")
parser.add_argument("--pair", nargs=2, metavar=("SEQUENCE", "OTHER"),
                    help="the pair drawn in the DTW figure (default: the one the time base freezes most, "
                         "against the reference)")
parser.add_argument("--out", type=Path, default=repo / "reports" / "generated" / "01_align_speakers",
                    help="output folder (default reports/generated/01_align_speakers/)")
args = parser.parse_args()
start = time.perf_counter()

# load: tracker landmarks, each sequence's video in its 'source' coordinate
if args.landmarks is None:
    landmarks = load_grid_landmarks()
    data_text = "the 11 GRID corpus clips bundled with dynmodel (Cooke et al. 2006, CC BY 4.0), dlib 68 points"
else:
    landmarks = dm.read_landmarks(args.landmarks, fps=args.fps)
    data_text = f"{args.landmarks}"
    if args.videos:
        names = [str(n) for n in landmarks["sequence"].values]
        videos = find_videos(args.videos, names)
        landmarks = landmarks.assign_coords(source=("sequence", [videos[n] for n in names]))
landmarks = dm.interpolate_gaps(landmarks, max_gap=args.max_gap)

# validate: enough sequences, and a video for each (the appearance models sample their frames)
names = [str(n) for n in landmarks["sequence"].values]
if len(names) < 3:
    raise SystemExit(f"01: {len(names)} sequence(s) in {data_text}; a common time base and a model of "
                     "dynamics need at least 3.")
no_video = [n for n, s in zip(names, landmarks["source"].values) if not Path(str(s)).is_file()]
if no_video:
    raise SystemExit(f"01: no video for {no_video}; give --videos FOLDER (one <sequence>.mp4 or similar each).")
if args.pair and not set(args.pair) <= set(names):
    raise SystemExit(f"01: --pair {args.pair}: allowed are sequences {names}.")
padding = landmarks.sizes["frame"] * len(names) - int(landmarks["n_frames"].sum())
missing = int((~landmarks["valid"]).sum()) - padding

# fit: face models, trajectories in the shared motion space, the common time base
models = dm.fit_face_models(landmarks)
trajectories = dm.project(models, landmarks, space="motion")
aligned = dm.align(trajectories, method="gwddtw", weights="auto", reference=args.reference)
reference = aligned.attrs["reference"]

# one pair as in the paper's Fig. 1: classic DTW against weighted derivative DTW, automatic weights
signals, _ = sequences_from_dataset(trajectories)
frozen = aligned["frozen_fraction"].to_series()
pair = args.pair or [str(frozen.drop(reference).idxmax()), reference]
x, y = signals[pair[0]], signals[pair[1]]
classic = dtw(x, y, step_pattern="symmetric1", names=tuple(pair))
weighted = dtw(x, y, weights="auto", step_pattern="symmetric1", names=tuple(pair))

# summary
table = pd.DataFrame({
    "sequence": names,
    "frames": aligned["n_frames"].values,
    "path to the reference": aligned["path"].values.astype(str),
    "alignment cost": aligned["cost"].values,
    "frozen frames (%)": 100 * aligned["frozen_fraction"].values,
})
print(f"{len(names)} sequences of {data_text}; {missing} frame(s) without a detection "
      f"({landmarks.attrs.get('gap_interpolation', 'no gap filling')}).")
print(models.summary().to_string(float_format=lambda v: f"{v:.3g}"))
print(f"\nCommon time base: {reference} ({aligned.sizes['ref_frame']} frames); {aligned.attrs['method']}")
print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
print(f"\nPair {pair[0]} → {pair[1]}:\n{classic.summary()}\n{weighted.summary()}")

# write: datasets, face models, the report
out = args.out
out.mkdir(parents=True, exist_ok=True)
written = [dm.save(landmarks, out / "landmarks.nc", kind="landmarks"),
           dm.save(trajectories, out / "trajectories.nc", kind="trajectories"),
           dm.save(aligned, out / "aligned.nc", kind="aligned"),
           models.save(out / "models")]
record = RunRecord(out, title="01 — Align the speakers",
                   subtitle=f"{data_text} · dynmodel {dm.__version__}")
record.text("Data", f"{len(names)} sequences, {landmarks.sizes['landmark']} landmarks per frame at "
                    f"{landmarks.attrs['fps']:g} fps; {missing} frame(s) without a detection "
                    f"({landmarks.attrs.get('gap_interpolation', 'no gap filling')}).")
record.table("Face space", models.summary().reset_index(), "What each speaker's appearance model keeps; the shared "
             f"motion space keeps {trajectories.sizes['mode']} modes.", name="face_models")
record_alignment(record, trajectories, aligned)
record.figure("Alignment", alignment_figure(
    x, y, {"classic DTW": classic.path, "weighted derivative DTW, automatic weights": weighted.path},
    names=tuple(pair), feature=0, fps=float(aligned.attrs["fps"]),
    title=f"{pair[0]} against {pair[1]} (motion mode 1 drawn; all {x.shape[1]} modes aligned)"),
    f"As in the paper's Fig. 1: (a) motion mode 1 of {pair[0]} and {pair[1]}, then both warped by "
    f"classic DTW (b) and by weighted derivative DTW with automatic weights (c) (weights "
    f"{', '.join(f'{w:.3g}' for w in weighted.weights)}); flat stretches are repeated frames, a face "
    "that would freeze. Right: the squared-distance matrix with both paths.", name="dtw_pair")
record.table("Alignment", pd.DataFrame({
    "alignment": ["classic DTW", "weighted derivative DTW, automatic weights"],
    "weights (w0, w1, w2)": [", ".join(f"{w:.3g}" for w in r.weights) for r in (classic, weighted)],
    "total cost": [r.cost for r in (classic, weighted)],
    "path steps": [len(r.path) for r in (classic, weighted)],
    f"repeated frames of {pair[0]} (%)": [100 * np.mean(np.diff(r.path[:, 0]) == 0) for r in (classic, weighted)],
    f"repeated frames of {pair[1]} (%)": [100 * np.mean(np.diff(r.path[:, 1]) == 0) for r in (classic, weighted)],
}), f"The pair of the figure above ({classic.step_pattern}, {classic.metric}; the costs are in different "
    "units: the weighted one adds derivative costs).", name="dtw_pair")
record.provenance("Provenance", f"dynmodel {dm.__version__}; {aligned.attrs['method']}; reference "
                                f"{reference}; datasets in {out.resolve()}")
report = report_from_folder(out)
print("\nwrote:\n  " + "\n  ".join(str(p) for p in [*written, report]))
print(f"({time.perf_counter() - start:.0f} s)")
