"""``dynmodel demo``: the whole pipeline on the bundled GRID clips, report and stimuli out.

Eleven real clips of the GRID corpus (Cooke et al. 2006, CC BY 4.0), with their dlib landmarks,
ship with the package. The demo

1. reads the tracker landmarks (one missed detection stays missing and is handled downstream),
2. fits the face models (a joint shape model, the shared motion space, one appearance model per
   speaker) and projects every frame into the motion space,
3. puts all eleven sequences on one time base with graph-based weighted derivative DTW and
   automatic weights,
4. fits the statistical model of dynamics and judges every speaker's typicality,
5. makes a small stimulus set — speakers with reduced (0.5), original (1.0) and exaggerated (1.5)
   dynamics, and one speaker with another's timing — with the speech warped in sync, a manifest
   and counterbalanced PsychoPy conditions files,
6. measures the audio-video sync of every stimulus, and
7. writes one self-contained HTML report of it all.

Every dataset is kept in the output folder (netCDF), so each stage can be inspected or re-run
from the command line.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__

__all__ = ["run_demo"]


class _Steps:
    """Numbered progress lines with the time each step took."""

    def __init__(self, total: int, quiet: bool = False):
        self.total, self.k, self.quiet = total, 0, quiet
        self.t0 = time.perf_counter()

    def __call__(self, text: str) -> None:
        self.k += 1
        if not self.quiet:
            print(f"[{self.k}/{self.total} · {time.perf_counter() - self.t0:5.1f} s] {text}", flush=True)


def _choose_render_speakers(typicality: pd.DataFrame, n: int) -> list[str]:
    """The ``n`` most typical sequences (a stimulus set starts from typical speakers)."""
    return typicality.sort_values("typicality p-value", ascending=False).index.astype(str).tolist()[:n]


def run_demo(output: str | Path = "dynmodel-demo", n_render: int = 2, progress: bool = True) -> Path:
    """Run the demo; return the path of its report.

    Parameters
    ----------
    output : path-like
        Folder for everything the demo writes (created; files in it are replaced).
    n_render : int
        How many speakers get a stimulus set (each: 3 exaggeration levels + 1 timing transfer).
    progress : bool
        Print progress lines and bars.
    """
    from . import api
    from .landmarks.formats import load_grid_landmarks
    from .render import sync
    from .report.figures import stimuli as stimulus_figures
    from .report.run import RunRecord, report_from_folder

    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    step = _Steps(8, quiet=not progress)
    record = RunRecord(out, title="dynmodel demo: the timing of talking faces",
                       subtitle=f"11 GRID corpus clips (Cooke et al. 2006, CC BY 4.0) · dynmodel {__version__}")

    step("landmarks: dlib 68-point tracker output of the 11 bundled GRID clips")
    landmarks = api.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    api.save(landmarks, out / "landmarks.nc", kind="landmarks")
    missing = int((~landmarks["valid"]).sum())
    record.text("Data", f"{landmarks.sizes['sequence']} clips of the GRID corpus, {landmarks.sizes['frame']} "
                        f"frames each at {landmarks.attrs['fps']:g} fps, {landmarks.sizes['landmark']} dlib "
                        f"landmarks per frame; {missing} frame(s) without a detection "
                        f"({landmarks.attrs.get('gap_interpolation', 'no gap filling')}).")

    step("face models: joint shape model, shared motion space, one appearance model per speaker")
    models = api.fit_face_models(landmarks, progress=progress)
    models.save(out / "models")
    record.table("Face space", models.summary().reset_index(), "What each face model keeps.", name="face_models")

    step("project every frame into the shared motion space")
    trajectories = api.project(models, landmarks, space="motion")
    api.save(trajectories, out / "trajectories.nc", kind="trajectories")

    step("align all sequences on one time base (graph-based weighted derivative DTW, automatic weights)")
    aligned = api.align(trajectories, method="gwddtw", weights="auto")
    api.save(aligned, out / "aligned.nc", kind="aligned")
    _alignment_record(record, trajectories, aligned)

    step("model the dynamics: mean, PCA of timing and amplitude, leave-one-out typicality")
    dynamics = api.fit_dynamics(aligned)
    api.save_dynamics(dynamics.model, out / "dynamics_model.nc")
    typ = dynamics.typicality.to_dataframe()
    _dynamics_record(record, dynamics, aligned)

    step("stimuli: reduced, original and exaggerated dynamics, and a timing transfer")
    speakers = _choose_render_speakers(typ, n_render)
    _face_figures(record, models, landmarks, speakers)
    others = [str(s) for s in aligned["sequence"].values if str(s) not in speakers]
    plan = {
        "name": "demo stimuli", "participants": 6, "seed": 1, "design": "balanced_latin",
        "stimulus": [
            {"sequences": speakers, "manipulation": "exaggerate", "levels": [0.5, 1.0, 1.5], "part": "both"},
            {"sequences": speakers[:1], "manipulation": "transfer", "timing_from": others[0]},
        ],
    }
    manipulator = api.stimulus_manipulator(aligned, model=dynamics.model, trajectories=trajectories)
    stimulus_set = api.make_stimuli(plan, manipulator, out / "stimuli", models=models, progress=progress)
    manifest = stimulus_set.manifest
    shown = manifest[["stimulus_id", "speaker", "manipulation", "level", "manipulation_detail",
                      "render_mode", "n_frames", "duration_s", "video_file"]].rename(columns={
        "stimulus_id": "stimulus", "manipulation_detail": "what was done", "render_mode": "frames drawn by",
        "n_frames": "frames", "duration_s": "seconds", "video_file": "video (in stimuli/)"})
    record.table("Stimuli", shown, "The stimulus set (stimuli/manifest.csv has checksums of every file; "
                 "stimuli/conditions/ has one PsychoPy conditions file per participant, in counterbalanced "
                 "order).", name="manifest")
    _stimulus_videos(record, out, manifest, landmarks, stimulus_figures)

    step("measure audio-video sync of every stimulus (mouth opening vs speech envelope)")
    sync_table = _sync_record(record, out, manifest, landmarks, stimulus_figures, sync)

    step("write the report")
    record.provenance("Provenance", f"dynmodel {__version__}; aligned: {aligned.attrs.get('method')}; "
                                    f"reference {aligned.attrs.get('reference')}; datasets in {out.resolve()}")
    report = report_from_folder(out)
    if progress:
        print(f"\nDone. Report: {report.resolve()}\nStimuli: {(out / 'stimuli').resolve()} "
              f"({len(manifest)} videos, manifest.csv, conditions/)\nDatasets: {out.resolve()}/*.nc")
        worst = float(np.nanmax(np.abs(sync_table["change in lag (frames)"]))) if len(sync_table) else float("nan")
        print(f"Largest change of audio-video lag over the stimuli: {worst:.2f} frames")
    return report


# -- the parts of the report -------------------------------------------------------------------

def _face_figures(record, models, landmarks, speakers) -> None:
    from .face import synthesis
    from .face.evaluation import heldout_reconstruction
    from .report.figures import face as face_figures

    speaker = speakers[0]
    aam = models.appearance[speaker]
    record.figure("Face space", face_figures.shape_modes_figure(models.motion),
                  "The first modes of the shared motion space (every speaker's own mean removed) at "
                  "±2 standard deviations: the same mode is the same movement for every speaker.",
                  name="motion_modes")
    record.figure("Face space", face_figures.appearance_modes_figure(aam),
                  f"The first appearance modes (shape and texture together) of {speaker}'s model at "
                  "−2, 0 and +2 standard deviations.", name="appearance_modes")
    idx, originals, recon = synthesis.reconstruct(aam, landmarks, sequence=speaker)
    record.figure("Face space", face_figures.reconstruction_figure(originals, recon, idx),
                  f"Original (top) and model-reconstructed (bottom) frames of {speaker}.",
                  name="reconstruction")
    held = heldout_reconstruction(landmarks.sel(sequence=list(speakers)), every=5)
    record.table("Face space", held.reset_index().rename(columns={"index": "speaker"}),
                 "Reconstruction of frames the models did not see: every 5th frame was left out of a "
                 "refit of each speaker's appearance model (PSNR in dB; higher is better).",
                 name="heldout_psnr")


def _alignment_record(record, trajectories, aligned) -> None:
    from .report.figures import timebase

    record.figure("Alignment", timebase.mode_before_after_figure(trajectories, aligned, mode=1),
                  "First motion mode of every sequence before (top) and after (bottom) alignment.",
                  name="mode1_before_after")
    record.figure("Alignment", timebase.graph_paths_figure(aligned),
                  "The alignment graph: nodes are sequences, edge widths their alignment costs; the "
                  "highlighted edges are the paths each sequence takes to the reference.", name="graph")
    record.figure("Alignment", timebase.time_maps_figure(aligned),
                  "Time maps: the source frame shown at each frame of the common time base.", name="time_maps")
    table = pd.DataFrame({
        "sequence": aligned["sequence"].values.astype(str),
        "frames": aligned["n_frames"].values,
        "path to the reference": aligned["path"].values.astype(str),
        "alignment cost": aligned["cost"].values,
        "frozen frames (%)": 100 * aligned["frozen_fraction"].values,
    })
    record.table("Alignment", table, f"Paths through the alignment graph to the reference "
                 f"{aligned.attrs.get('reference')} ({aligned.attrs.get('method')}).", name="alignment")


def _dynamics_record(record, dynamics, aligned) -> None:
    from .dynamics import DynamicsModel
    from .report.figures import dynamics as dynamics_figures

    typ = dynamics.typicality
    table = typ.to_dataframe()
    timing = DynamicsModel(part="timing").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
    amplitude = DynamicsModel(part="amplitude").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
    record.figure("Dynamics", dynamics_figures.dynamics_figure(
        timing, amplitude, table, fps=float(aligned.attrs["fps"]), aligned_time_maps=aligned["time_map"]),
        "Mean dynamics (black) with the first timing mode (left) and the first amplitude mode of "
        "motion mode 1 (middle) at ±2 standard deviations, and every sequence's typicality (right).",
        name="dynamics")
    record.table("Dynamics", dynamics.model.modes_table(), "Modes of the joint model of timing and amplitude.",
                 name="dynamics_modes")
    record.table("Dynamics", table.reset_index(), "Typicality of every speaker's dynamics, judged by a model "
                 "fitted without that speaker (leave-one-out), corrected for testing many. Highlighted rows "
                 "are atypical.", name="typicality", flag_column=typ.flag_column)


def _face_box(landmarks, sequence: str, margin: float = 0.25) -> tuple[slice, slice]:
    """Rows and columns of the frame around a sequence's face (all its frames' landmarks)."""
    xy = landmarks["landmarks"].sel(sequence=sequence).values.reshape(-1, 2)
    xy = xy[np.isfinite(xy).all(axis=1)]
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    dx, dy = margin * (x1 - x0), margin * (y1 - y0)
    return slice(max(int(y0 - dy), 0), int(y1 + dy)), slice(max(int(x0 - dx), 0), int(x1 + dx))


def _stimulus_videos(record, out, manifest, landmarks, stimulus_figures) -> None:
    """Links to every stimulus (with a poster frame) and a contact sheet per source sequence."""
    from .io import media

    entries = []
    for sequence, part in manifest.groupby("source_sequence", sort=False):
        source = str(landmarks["source"].sel(sequence=sequence).values)
        rows = {f"{sequence} original": media.read_video(source).frames}
        for _, row in part.iterrows():
            frames = media.read_video(out / "stimuli" / row["video_file"]).frames
            rows[str(row["stimulus_id"])] = frames
            entries.append((str(row["stimulus_id"]), out / "stimuli" / row["video_file"], frames[len(frames) // 2]))
        record.figure("Stimuli", stimulus_figures.contact_sheet(rows, n_columns=8, crop=_face_box(landmarks, sequence)),
                      f"Frames of {sequence}'s stimuli beside the original, cropped to the face and sampled "
                      "evenly over each video (so a column is the same fraction of every video).",
                      name=f"contact_{sequence}")
    record.videos("Stimuli", entries)


def _sync_record(record, out, manifest, landmarks, stimulus_figures, sync) -> pd.DataFrame:
    """Lag between mouth opening and speech envelope before and after each manipulation."""
    from .io import media

    rows = []
    fps = float(landmarks.attrs["fps"])
    for _, row in manifest.iterrows():
        seq = str(row["source_sequence"])
        source = str(landmarks["source"].sel(sequence=seq).values)
        n = int(landmarks["n_frames"].sel(sequence=seq))
        mouth_before = sync.mouth_opening(landmarks["landmarks"].sel(sequence=seq).values[:n])
        speech_before = sync.speech_envelope(media.read_audio(source), fps, n_frames=n)
        lag_before = sync.envelope_lag(mouth_before, speech_before)
        dataset = out / "stimuli" / row["dataset_file"]
        from .io.store import open_dataset

        manipulated = open_dataset(dataset, kind="manipulated")
        tm = manipulated["time_map"].values[0]
        tm = tm[np.isfinite(tm)]
        # the mouth of the stimulus: the source's mouth at the mapped source times
        mouth_after = np.interp(tm, np.arange(n), mouth_before)
        speech_after = sync.speech_envelope(media.read_audio(out / "stimuli" / row["video_file"]), fps,
                                            n_frames=len(tm))
        lag_after = sync.envelope_lag(mouth_after, speech_after)
        rows.append({"stimulus": row["stimulus_id"], "lag before (frames)": lag_before,
                     "lag after (frames)": lag_after, "change in lag (frames)": lag_after - lag_before})
        if row["manipulation"] == "transfer":
            record.figure("Sync", stimulus_figures.sync_figure(
                mouth_before, speech_before, mouth_after, speech_after, fps, lag_before=lag_before,
                lag_after=lag_after, time_map=tm, title=f"{row['stimulus_id']}: mouth and speech"),
                "Mouth opening and speech envelope of the source clip (top) and of the stimulus with "
                "another speaker's timing (middle), whose time map is at the bottom.", name=f"sync_{row['stimulus_id']}")
    table = pd.DataFrame(rows)
    record.table("Sync", table, "Lag of the speech envelope behind the mouth opening, in frames, in the "
                 "source clip and in each stimulus; a change within ±1 frame means the speech stayed in "
                 "sync with the face.", name="sync")
    return table
