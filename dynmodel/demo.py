"""``dynmodel demo``: the whole pipeline on the bundled GRID clips, report and stimuli out.

Eleven real clips of the GRID corpus (Cooke et al. 2006, CC BY 4.0), with their dlib landmarks,
ship with the package. The demo

1. reads the tracker landmarks (one missed detection stays missing and is handled downstream),
2. fits the face models (a joint shape model, the shared motion space, one appearance model per
   speaker) and projects every frame into the motion space,
3. puts all eleven sequences on one time base with graph-based weighted derivative DTW and
   automatic weights, on the face trajectories together with each clip's own speech (MFCCs),
   the defaults chosen on the clips' word timing (``benchmarks/bench_word_timing.py``),
4. fits the statistical model of dynamics and judges every speaker's typicality,
5. makes a small stimulus set — the most and the least typical speakers with reduced (0.5),
   original (1.0, the "processed original" control) and exaggerated (1.5) dynamics, and one
   speaker with another's timing, every one rendered from the speaker's real frames (retimed, then
   warped to the manipulated shape) — with the speech warped in sync, a manifest (with the
   largest change in mouth opening and in timing of each stimulus) and counterbalanced PsychoPy
   conditions files. Exaggerating the least typical speakers by 1.5 takes a few face-model
   parameters beyond anything the model was trained on (5.4-5.7 SD where the eleven clips reach
   4.1 at most, see :func:`dynmodel.rendering.render_sequence`): the demo clamps them there
   (``clamp=True``) and says so in the manifest's ``clamped`` column and the report, rather
   than drawing an extrapolated face or showing a smaller level that hides the change (the
   clipping touches 15-17 parameter values in 13-14 frames; the largest change in mouth opening
   stays 1.78 px and goes from 3.81 to 3.55 px),
6. measures the audio-video sync of every stimulus, and
7. writes one self-contained HTML report of it all.

Every dataset is kept in the output folder (netCDF), so each stage can be inspected or re-run
from the command line.
"""

from __future__ import annotations

import time
from pathlib import Path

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
    """The most and the least typical sequences (then the next most, next least, ... up to ``n``).

    Exaggerating a typical speaker changes little (their dynamics are near the mean, and
    ``mean + α·(x − mean)`` scales the difference); the least typical shows what the method does.

    Examples
    --------
    >>> t = pd.DataFrame({"typicality p-value": [0.5, 0.01, 0.9, 0.2]}, index=["a", "b", "c", "d"])
    >>> _choose_render_speakers(t, 2), _choose_render_speakers(t, 3)
    (['c', 'b'], ['c', 'b', 'a'])
    """
    order = typicality.sort_values("typicality p-value", ascending=False).index.astype(str).tolist()
    picked = []
    while order and len(picked) < n:
        picked.append(order.pop(0))
        if order and len(picked) < n:
            picked.append(order.pop())
    return picked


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
    from . import api, sections
    from .landmarks.formats import load_grid_landmarks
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

    step("align all sequences on one time base (graph-based weighted derivative DTW on face and audio)")
    aligned = api.align(trajectories)
    api.save(aligned, out / "aligned.nc", kind="aligned")
    sections.record_alignment(record, trajectories, aligned)
    sections.record_word_timing(record, aligned)

    step("model the dynamics: mean, PCA of timing and amplitude, leave-one-out typicality")
    dynamics = api.fit_dynamics(aligned)
    api.save_dynamics(dynamics.model, out / "dynamics_model.nc")
    typ = dynamics.typicality.to_dataframe()
    sections.record_dynamics(record, dynamics, aligned)

    step("stimuli: reduced, original and exaggerated dynamics, and a timing transfer")
    speakers = _choose_render_speakers(typ, n_render)
    sections.record_face_space(record, models, landmarks, speakers)
    others = [str(s) for s in aligned["sequence"].values if str(s) not in speakers]
    plan = {
        "name": "demo stimuli", "participants": 6, "seed": 1, "design": "balanced_latin",
        "rating": {"question": "How natural does this face's movement look?", "scale": [1, 7],
                   "low": "not at all natural", "high": "completely natural"},
        "stimulus": [
            {"sequences": speakers, "manipulation": "exaggerate", "levels": [0.5, 1.0, 1.5], "part": "both"},
            # the least typical speaker's timing on the most typical's face: a large timing change
            {"sequences": speakers[:1], "manipulation": "transfer",
             "timing_from": speakers[-1] if len(speakers) > 1 else others[0]},
        ],
    }
    manipulator = api.stimulus_manipulator(aligned, model=dynamics.model, trajectories=trajectories)
    # clamp: the least typical speakers at 1.5 leave the face model's range (see the module docstring)
    stimulus_set = api.make_stimuli(plan, manipulator, out / "stimuli", models=models, progress=progress,
                                    clamp=True)
    manifest = stimulus_set.manifest
    shown = manifest[["stimulus_id", "speaker", "manipulation", "level", "manipulation_detail",
                      "render_mode", "control", "largest_mouth_change_px", "largest_timing_change_ms",
                      "clamped", "n_frames", "duration_s", "video_file"]].rename(columns={
        "stimulus_id": "stimulus", "manipulation_detail": "what was done", "render_mode": "frames drawn by",
        "largest_mouth_change_px": "largest change in mouth opening (px)",
        "largest_timing_change_ms": "largest shift in time (ms)",
        "clamped": "face-model parameters clamped (beyond 4 SD and the source's own range)",
        "n_frames": "frames", "duration_s": "seconds", "video_file": "video (in stimuli/)"})
    n_clamped = int((manifest["clamped"].astype(str) != "").sum())
    record.table("Stimuli", shown, "The stimulus set (stimuli/manifest.csv has checksums of every file; "
                 "stimuli/conditions/ has one PsychoPy conditions file per participant, in counterbalanced "
                 f"order). {n_clamped} of {len(manifest)} stimuli took face-model parameters beyond 4 SD from the "
                 "model's mean and beyond every frame of their source (the model has seen no such face); "
                 "they were clamped there, as the 'clamped' column says.", name="manifest")
    record.text("Stimuli", "The plan that made these stimuli is stimuli/plan.toml (a plan's format: see "
                "dynmodel.rendering.stimuli); edit it and run 'dynmodel stimuli stimuli/plan.toml --aligned "
                "aligned.nc --dynamics dynamics_model.nc --models models -o my_set/', then 'dynmodel "
                "experiment my_set/ -o my_experiment/' for an online rating study.",
                link=("open plan.toml", out / "stimuli" / "plan.toml"))
    sections.record_stimuli(record, out, manifest, landmarks)
    sections.record_mouth_opening(record, out, manifest, models)

    step("measure audio-video sync of every stimulus (mouth opening vs speech envelope)")
    sync_table = sections.record_sync(record, out, manifest, landmarks)

    step("write the report")
    record.provenance("Provenance", f"dynmodel {__version__}; aligned: {aligned.attrs.get('method')}; "
                                    f"reference {aligned.attrs.get('reference')}; datasets (*.nc) in the report's folder; "
                                    "the stimuli's plan in stimuli/plan.toml")
    report = report_from_folder(out)
    if progress:
        print(f"\nDone. Report: {report.resolve()}\nStimuli: {(out / 'stimuli').resolve()} "
              f"({len(manifest)} videos, manifest.csv, conditions/)\nDatasets: {out.resolve()}/*.nc")
        if len(sync_table):
            print(sections.sync_sentence(sync_table, float(landmarks.attrs["fps"])))
        print(f"Online rating study: dynmodel experiment {out / 'stimuli'} -o {out / 'experiment'}")
    return report
