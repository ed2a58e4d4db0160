"""The ``dynmodel`` command: one subcommand per stage of the pipeline, and the demo.

Each subcommand reads and writes the datasets of ``DESIGN.md`` (netCDF files, checked against
``data_schema/``), so the stages can be run one at a time, inspected, and re-run::

    dynmodel landmarks tracker_output.npz --videos videos/ -o landmarks.nc
    dynmodel models landmarks.nc -o models/
    dynmodel project landmarks.nc --models models/ -o trajectories.nc
    dynmodel align trajectories.nc -o aligned.nc
    dynmodel dynamics aligned.nc -o dynamics.nc
    dynmodel manipulate aligned.nc --dynamics dynamics.nc --sequence lbbc2a --exaggerate 1.5 -o stim.nc
    dynmodel render stim.nc --models models/ -o stimuli/
    dynmodel stimuli plan.toml --aligned aligned.nc --dynamics dynamics.nc -o stimulus_set/
    dynmodel experiment stimulus_set/ -o experiment/
    dynmodel ratings downloads/ratings_*.csv -o ratings_report/
    dynmodel report run_folder/ -o report.html
    dynmodel demo
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import textwrap
from pathlib import Path

from . import __version__

EXAMPLES = __doc__.split("::", 1)[1]


def _weights(text: str):
    if text == "auto":
        return "auto"
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"weights are 'auto' or three numbers w0,w1,w2 (got {text!r})")
    return values


def _scale(text: str):
    try:
        low, high = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"the scale is two whole numbers LOW,HIGH such as 1,7 (got {text!r})")
    return low, high


def _tails(text):
    """``--tails``: "gaussian", "auto" or a number > 2, refused before any work."""
    if text in ("gaussian", "auto"):
        return text
    try:
        nu = float(text)
    except ValueError:
        nu = float("nan")
    if not nu > 2:
        raise argparse.ArgumentTypeError(f"must be 'gaussian', 'auto' or a number of degrees of freedom above 2 "
                                         f"(e.g. 3), got {text!r}")
    return nu


def _output_file(*suffixes):
    """An argparse type: an output file name with one of ``suffixes``, checked before any work."""
    def check(text: str) -> str:
        if not text.lower().endswith(suffixes):
            raise argparse.ArgumentTypeError(f"{text!r} must end in {' or '.join(suffixes)}")
        if Path(text).is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder; give a file name ending in {suffixes[0]}")
        return text

    return check


_DATASET = _output_file(".nc", ".zarr")


def _new_folder(text: str) -> str:
    """An output folder, checked before any work: not an existing file."""
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file; give a folder")
    return text


def _say(text: str) -> None:
    print(text, flush=True)


# -- subcommands ---------------------------------------------------------------------------------

_VIDEO_SUFFIXES = (".mp4", ".mpg", ".mpeg", ".avi", ".mov", ".mkv", ".webm")


def find_videos(folder: str, names) -> dict:
    """The video of each sequence in ``folder`` (files named after the sequences)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"--videos: no such folder {str(folder)!r}.")
    found = {}
    for name in names:
        hits = [folder / f"{name}{s}" for s in _VIDEO_SUFFIXES if (folder / f"{name}{s}").exists()]
        if not hits:
            raise FileNotFoundError(f"--videos: no video for sequence {name!r} in {str(folder)!r} "
                                    f"(looked for {name}{{{','.join(_VIDEO_SUFFIXES)}}}).")
        found[name] = str(hits[0].resolve())
    return found


def cmd_landmarks(args) -> None:
    from . import api

    if args.method == "import":
        if len(args.inputs) != 1:
            raise ValueError("--method import reads one tracker-output file; give one (or import each "
                             "separately).")
        from .landmarks.formats import sequence_names

        sources = None
        if args.videos:  # the videos give each sequence's frame rate, length and size
            names = sequence_names(args.inputs[0])
            found = find_videos(args.videos, names)
            sources = [found[n] for n in names]
        ds = api.read_landmarks(args.inputs[0], fps=args.fps, scheme=args.scheme, sources=sources,
                                variable_rate=args.variable_rate)
    elif args.method == "tracker":
        if not args.model:
            raise ValueError("--method tracker needs --model PATH (MediaPipe's "
                             "face_landmarker.task; dynmodel never downloads it).")
        import xarray as xr

        parts = [api.track_landmarks(v, model=args.model, max_frames=args.max_frames) for v in args.inputs]
        ds = xr.concat(parts, dim="sequence") if len(parts) > 1 else parts[0]
    else:  # groupwise
        if len(args.inputs) != 1:
            raise ValueError("--method groupwise landmarks one video; give one.")
        if not args.mean_landmarks and not args.model:
            _register_only(args)
            return
        ds, registration = api.landmark_groupwise(
            args.inputs[0], mean_landmarks=args.mean_landmarks, corrections=args.corrections,
            tracker_model=args.model, max_frames=args.max_frames, progress=not args.quiet)
        stem = Path(args.output).with_suffix("")
        api.save(registration, f"{stem}_registration.nc", kind="deformations")
        flagged = np.flatnonzero(registration["flagged"].values).tolist()
        _say(f"registration: {stem}_registration.nc — {len(flagged)} frame(s) flagged for review: {flagged}")
        if flagged:
            from .io import media
            from .report.contact_sheet import write_contact_sheet

            frames = media.read_video(args.inputs[0], max_frames=args.max_frames).frames
            sheet = write_contact_sheet(f"{stem}_review.html", frames, ds["landmarks"].values[0], registration,
                                        title=Path(args.inputs[0]).name)
            _say(f"review the flagged frames in {sheet}; write corrections as described there and re-run "
                 f"with --corrections FILE")
    if args.interpolate_gaps:
        ds = api.interpolate_gaps(ds, max_gap=args.interpolate_gaps)
        _say(ds.attrs.get("gap_interpolation", ""))
    path = api.save(ds, args.output, kind="landmarks")
    padding = ds.sizes["frame"] * ds.sizes["sequence"] - int(ds["n_frames"].sum())
    missing = int((~ds["valid"]).sum()) - padding
    _say(f"landmarks: {path} — {ds.sizes['sequence']} sequence(s), {ds.sizes['landmark']} points "
         f"({ds.attrs['scheme']}), {missing} frame(s) without a detection")


def _register_only(args) -> None:
    """Step 1 of groupwise landmarking: the mean image for the user to landmark."""
    from . import api
    from .landmarks.groupwise import register_video, save_mean_image

    registration = register_video(args.inputs[0], max_frames=args.max_frames, progress=not args.quiet)
    stem = Path(args.output).with_suffix("")
    api.save(registration, f"{stem}_registration.nc", kind="deformations")
    image = save_mean_image(registration, f"{stem}_mean.png")
    _say(f"mean image: {image}\nregistration: {stem}_registration.nc\n"
         f"Next: place the landmarks on the mean image (a .pts file, or a CSV with columns landmark,x,y), "
         f"then run\n  dynmodel landmarks {args.inputs[0]} --method groupwise --mean-landmarks FILE -o {args.output}")


def cmd_models(args) -> None:
    from . import api

    landmarks = api.load(args.landmarks, kind="landmarks")
    models = api.fit_face_models(landmarks, shape_variance=args.shape_variance,
                                 texture_variance=args.texture_variance, motion_variance=args.motion_variance,
                                 texture_scale=args.texture_scale)
    folder = models.save(args.output)
    _say(f"face models: {folder}")
    _say(models.summary().to_string(index=False))


def cmd_project(args) -> None:
    from . import api

    landmarks = api.load(args.landmarks, kind="landmarks")
    models = api.load_face_models(args.models)
    traj = api.project(models, landmarks, space=args.space)
    path = api.save(traj, args.output, kind="trajectories")
    _say(f"trajectories: {path} — {traj.sizes['sequence']} sequence(s) × {traj.sizes['mode']} {args.space} modes")


def cmd_align(args) -> None:
    from . import api

    traj = api.load(args.trajectories, kind="trajectories")
    kwargs = {"step_pattern": args.step_pattern} if args.step_pattern else {}
    if args.window or args.window_size is not None:  # a size without a window is warned about
        kwargs.update(window=args.window, window_size=args.window_size)
    if args.metric:
        kwargs["metric"] = args.metric
    aligned = api.align(traj, method=args.method, reference=args.reference, weights=args.weights,
                        normalized=args.normalized, features=args.features, audio_balance=args.audio_balance,
                        smoothing=args.smoothing, consensus=args.consensus, **kwargs)
    path = api.save(aligned, args.output, kind="aligned")
    _say(f"aligned: {path} — reference {aligned.attrs['reference']}, {aligned.sizes['ref_frame']} frames")
    _say(f"  features: {aligned.attrs.get('features', '')}")
    _say(f"  frozen frames: raw path {100 * aligned.attrs['frozen_fraction_raw_path']:.1f} %, "
         f"time map {100 * aligned.attrs['frozen_fraction_time_map']:.1f} %")
    for name, p, c, f in zip(aligned["sequence"].values, aligned["path"].values, aligned["cost"].values,
                             aligned["frozen_fraction"].values):
        _say(f"  {name:>16}: {p:<40} cost {c:10.4g}  frozen {100 * f:4.1f} %")


def cmd_dynamics(args) -> None:
    from . import api

    aligned = api.load(args.aligned, kind="aligned")
    result = api.fit_dynamics(aligned, part=args.part, variance=args.variance, level=args.level,
                              n_bootstrap=args.n_bootstrap, tails=args.tails)
    path = api.save_dynamics(result.model, args.output)
    _say(f"dynamics model: {path}")
    _say(result.typicality.summary().as_text())
    if args.table:
        from .io.store import atomic_path

        with atomic_path(args.table) as tmp:
            result.typicality.to_dataframe().to_csv(tmp, index=False)
        _say(f"typicality table: {args.table}")


def cmd_manipulate(args) -> None:
    from . import api

    aligned = api.load(args.aligned, kind="aligned")
    traj = api.load(args.trajectories, kind="trajectories") if args.trajectories else None
    if args.timing_from:
        out = api.transfer_timing(aligned, content=args.sequence, timing=args.timing_from, trajectories=traj)
    else:
        if not args.dynamics:
            raise SystemExit("dynmodel manipulate: --exaggerate and --mean need --dynamics MODEL.nc "
                             "(made by 'dynmodel dynamics').")
        model = api.load_dynamics(args.dynamics)
        if args.mean:
            out = api.mean_dynamics(model, aligned, sequence=args.sequence, part=args.part, trajectories=traj,
                                    keep_duration=args.keep_duration)
        elif args.exaggerate is not None:
            out = api.exaggerate(model, aligned, args.sequence, args.exaggerate, part=args.part, trajectories=traj,
                                 keep_duration=args.keep_duration)
        else:
            raise SystemExit("dynmodel manipulate: say what to do: --exaggerate ALPHA, --mean or --timing-from NAME.")
    path = api.save(out, args.output, kind="manipulated")
    for name, text, n in zip(out["sequence"].values, out["manipulation"].values, out["n_frames"].values):
        _say(f"manipulated: {path} — {name}: {text} ({int(n)} frames)")


def _extrapolation_options(p) -> None:
    """``--max-sd`` and ``--clamp`` of the commands that draw manipulated faces."""
    p.add_argument("--max-sd", type=float, default=4.0, metavar="SD",
                   help="warn where a face parameter goes further than SD standard deviations from the face "
                        "model's mean and beyond the source's own frames (default 4)")
    p.add_argument("--clamp", action="store_true",
                   help="clip the parameters there instead of drawing an extrapolated face (recorded in the "
                        "manifest's 'clamped' column)")


def cmd_render(args) -> None:
    from . import api

    manipulated = api.load(args.manipulated, kind="manipulated")
    models = api.load_face_models(args.models) if args.models else None
    written = api.render(manipulated, args.output, models=models, mode=args.mode, max_sd=args.max_sd,
                         clamp=args.clamp)
    for name, files in written.items():
        _say(f"{name}: {files['video']}" + (f" + {files['audio']}" if files.get("audio") else ""))


def cmd_stimuli(args) -> None:
    from . import api
    from .rendering.stimuli import read_plan

    aligned = api.load(args.aligned, kind="aligned")
    model = api.load_dynamics(args.dynamics) if args.dynamics else None
    traj = api.load(args.trajectories, kind="trajectories") if args.trajectories else None
    models = api.load_face_models(args.models) if args.models else None
    plan = read_plan(args.plan)
    manipulator = api.stimulus_manipulator(aligned, model=model, trajectories=traj)
    result = api.make_stimuli(plan, manipulator, args.output, models=models, max_sd=args.max_sd, clamp=args.clamp)
    _say(f"stimulus set: {result.folder} — {len(result.manifest)} stimuli; manifest {result.folder / 'manifest.csv'}, "
         f"PsychoPy conditions files in {result.folder / 'conditions'}")


def cmd_experiment(args) -> None:
    from .experiment import write_experiment

    texts = {}
    for name in ("consent", "instructions", "debrief"):
        path = getattr(args, name)
        if path is not None:
            if not Path(path).is_file():
                raise FileNotFoundError(f"--{name}: no such file {path!r} (an HTML fragment).")
            texts[name] = Path(path).read_text(encoding="utf-8")
    page = write_experiment(args.stimulus_set, args.output, question=args.question, scale=args.scale,
                            low=args.low, high=args.high, title=args.title,
                            attention_checks=args.attention_checks, must_watch=not args.answer_while_playing,
                            **texts)
    _say(f"experiment: {page.parent} — open {page} in a browser (add ?participant=1), or upload the "
         f"folder to Pavlovia/JATOS; each participant's ratings come back as a CSV for 'dynmodel ratings'")


def cmd_ratings(args) -> None:
    from .report.study import analyse_ratings_files

    result = analyse_ratings_files(args.ratings, args.output, min_attention=args.min_attention)
    _say(result.summary)
    _say(f"report: {result.report}\nratings analysed: {result.table_file}")


def cmd_report(args) -> None:
    from .report.run import report_from_folder

    path = report_from_folder(args.folder, args.output)
    _say(f"report: {path}")


def cmd_demo(args) -> None:
    from .demo import run_demo

    run_demo(args.output, n_render=args.render, progress=not args.quiet)


# -- the parser ----------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dynmodel",
        description="Measure, model and manipulate the timing of facial movement: landmarks → face "
                    "space → alignment on a common time base → model of dynamics → stimuli with the "
                    "speech kept in sync → reports.",
        epilog="Typical run, one stage at a time:" + textwrap.indent(EXAMPLES, "  "),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"dynmodel {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error (for reporting bugs)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("landmarks", help="landmarks for every frame: import tracker output, run a tracker, or groupwise propagation")
    p.add_argument("inputs", nargs="+", help="tracker output (.npz/.npy/OpenFace .csv) or video(s)")
    p.add_argument("-o", "--output", required=True, type=_DATASET, help="landmarks dataset to write (.nc)")
    p.add_argument("--method", choices=["import", "tracker", "groupwise"], default="import",
                   help="import tracker output (default), run MediaPipe on videos, or the paper's groupwise propagation")
    p.add_argument("--fps", type=float, help="frame rate of the tracked videos (import only), when neither --videos "
                   "nor the file's timestamps give it; an --fps that disagrees with them is an error")
    p.add_argument("--variable-rate", choices=["refuse", "resample"], default="refuse",
                   help="a variable-frame-rate video: refuse it (default) or resample it to its nominal rate (warned)")
    p.add_argument("--scheme", help="landmark scheme (default: from the number of points)")
    p.add_argument("--model", help="MediaPipe face_landmarker.task file (--method tracker)")
    p.add_argument("--mean-landmarks", help="landmarks of the mean image (.pts/.csv; --method groupwise)")
    p.add_argument("--corrections", help="corrected frames (.pts folder or .csv; --method groupwise)")
    p.add_argument("--videos", help="folder of the videos the landmarks were tracked on (import; "
                   "files named after the sequences), needed later for texture models and rendering")
    p.add_argument("--max-frames", type=int, help="only the first N frames of each video")
    p.add_argument("--interpolate-gaps", type=int, default=0, metavar="N",
                   help="fill gaps of at most N missing frames by linear interpolation (reported)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_landmarks)

    p = sub.add_parser("models", help="fit the face models: joint shape model, shared motion space, per-speaker AAMs")
    p.add_argument("landmarks", help="landmarks dataset (.nc); videos from its 'source' coordinate")
    p.add_argument("-o", "--output", required=True, type=_new_folder, help="folder for the models")
    p.add_argument("--shape-variance", type=float, default=0.95,
                   help="fraction of shape variance the shape model keeps (default 0.95)")
    p.add_argument("--texture-variance", type=float, default=0.99,
                   help="fraction of texture variance each appearance model keeps (default 0.99)")
    p.add_argument("--motion-variance", type=float, default=0.95,
                   help="fraction of movement variance the shared motion space keeps (default 0.95)")
    p.add_argument("--texture-scale", type=float, metavar="S",
                   help="texture resolution relative to the video's faces (default 1; e.g. 0.5 for HD video: "
                        "a quarter of the texture pixels, faster; recorded in the models)")
    p.set_defaults(func=cmd_models)

    p = sub.add_parser("project", help="every frame into face space: the trajectories dataset")
    p.add_argument("landmarks", help="landmarks dataset, from 'dynmodel landmarks'")
    p.add_argument("--models", required=True, help="folder written by 'dynmodel models'")
    p.add_argument("--space", choices=["motion", "shape", "appearance"], default="motion",
                   help="motion (default: comparable across speakers), shape, or appearance")
    p.add_argument("-o", "--output", required=True, type=_DATASET, help="trajectories dataset to write (.nc)")
    p.set_defaults(func=cmd_project)

    p = sub.add_parser("align", help="all sequences on one common time base (graph-based weighted derivative DTW)")
    p.add_argument("trajectories", help="trajectories dataset (.nc or .zarr), from 'dynmodel project'")
    p.add_argument("-o", "--output", required=True, type=_DATASET, help="aligned dataset to write (.nc)")
    p.add_argument("--method", choices=["gwddtw", "wddtw", "ddtw", "dtw", "linear"], default="gwddtw",
                   help="gwddtw: graph-based (default); wddtw: weighted derivative DTW; ddtw; dtw; linear")
    p.add_argument("--reference", help="sequence whose time base is the common one (default: the graph's medoid)")
    p.add_argument("--weights", type=_weights, default="auto", help="'auto' (default) or w0,w1,w2")
    p.add_argument("--normalized", action="store_true", help="length-normalised costs on the graph's edges")
    p.add_argument("--step-pattern", help="symmetric1 (the paper's, default), symmetric2 or symmetricP1 "
                   "(slope-constrained: limits frozen frames)")
    p.add_argument("--window", choices=["sakoechiba", "itakura"], help="global constraint")
    p.add_argument("--window-size", type=int, help="Sakoe-Chiba band half-width in frames")
    p.add_argument("--metric", choices=["sqeuclidean", "euclidean"], help="frame distance (default sqeuclidean)")
    p.add_argument("--features", choices=["auto", "audio+face", "face", "audio"],
                   help="what is compared: auto (default: audio+face when the sources have audio, else face), "
                        "audio+face, face, audio (MFCCs of each clip's own track)")
    p.add_argument("--audio-balance", type=float, help="share of the audio for audio+face (default 0.75)")
    p.add_argument("--smoothing", type=int,
                   help="Savitzky-Golay window in frames over the features (default 9; 0: none)")
    p.add_argument("--consensus", action=argparse.BooleanOptionalAction, default=None,
                   help="gwddtw: average each time map over the graph's routes through one other sequence "
                        "(default: on for gwddtw)")
    p.set_defaults(func=cmd_align)

    p = sub.add_parser("dynamics", help="model the dynamics: mean, PCA of timing and amplitude, typicality")
    p.add_argument("aligned", help="aligned dataset, from 'dynmodel align'")
    p.add_argument("-o", "--output", required=True, type=_DATASET, help="dynamics model to write (.nc)")
    p.add_argument("--part", choices=["both", "timing", "amplitude"], default="both",
                   help="model timing and amplitude together (default), or one of them")
    p.add_argument("--variance", type=float, default=0.95, help="variance kept by the PCA (default 0.95)")
    p.add_argument("--level", type=float, default=0.05, help="flag atypical sequences at this level (default 0.05)")
    p.add_argument("--n-bootstrap", type=int, default=999,
                   help="simulated draws per sequence for the typicality p-values (default 999)")
    p.add_argument("--tails", type=_tails, default="gaussian",
                   help="tails of the typicality's population: gaussian (default), auto (a heavy-tailed null "
                        "must agree where the other speakers look heavy-tailed) or the degrees of freedom of a "
                        "heavy-tailed null, e.g. 3 (docs: methods, typicality)")
    p.add_argument("--table", type=_output_file(".csv"), help="also write the typicality table as CSV")
    p.set_defaults(func=cmd_dynamics)

    p = sub.add_parser("manipulate", help="exaggerate, reduce or average dynamics, or transfer another speaker's timing")
    p.add_argument("aligned", help="aligned dataset, from 'dynmodel align'")
    p.add_argument("--sequence", required=True, help="whose face and voice the stimulus shows")
    p.add_argument("--dynamics", help="dynamics model (.nc) for --exaggerate and --mean")
    p.add_argument("--trajectories", help="original trajectories (default: those dm.align stored in the aligned dataset)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--exaggerate", type=float, metavar="ALPHA", help="mean + ALPHA·(x − mean): >1 exaggerates, <1 reduces")
    what.add_argument("--mean", action="store_true", help="the group's mean dynamics on this face")
    what.add_argument("--timing-from", metavar="NAME", help="this sequence's movement with NAME's timing")
    p.add_argument("--part", choices=["both", "timing", "amplitude"], default="both",
                   help="what to manipulate (default both)")
    p.add_argument("--keep-duration", action="store_true",
                   help="keep the sequence's length when timing changes (only when things happen changes)")
    p.add_argument("-o", "--output", required=True, type=_DATASET, help="manipulated dataset to write (.nc)")
    p.set_defaults(func=cmd_manipulate)

    p = sub.add_parser("render", help="render manipulated sequences as MP4 (H.264 + AAC) and WAV, speech in sync")
    p.add_argument("manipulated", help="manipulated dataset, from 'dynmodel manipulate'")
    p.add_argument("-o", "--output", required=True, type=_new_folder, help="folder for the videos")
    p.add_argument("--models", help="face models folder (needed when amplitude changed; with it every sequence "
                                    "renders from the real frames, warped to the manipulated shape)")
    p.add_argument("--mode", choices=["auto", "warp", "retime", "synthesis"], default="auto",
                   help="warp the real frames (the default with --models), retime them only, or full AAM "
                        "synthesis; auto (default) picks warp with models, retime without")
    _extrapolation_options(p)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("stimuli", help="a stimulus set from a plan: videos, manifest, counterbalanced orders")
    p.add_argument("plan", help="plan file (.toml/.json/.csv); see dynmodel.rendering.stimuli.read_plan")
    p.add_argument("--aligned", required=True, help="aligned dataset, from 'dynmodel align'")
    p.add_argument("--dynamics", help="dynamics model (.nc), for exaggeration levels and mean dynamics")
    p.add_argument("--trajectories", help="original trajectories (exact source values; optional)")
    p.add_argument("--models", help="face models folder (needed for amplitude manipulations)")
    p.add_argument("-o", "--output", required=True, type=_new_folder,
                   help="folder for the stimulus set (new, empty, or an earlier set, replaced whole)")
    _extrapolation_options(p)
    p.set_defaults(func=cmd_stimuli)

    p = sub.add_parser("experiment", help="a stimulus set as an online rating study (self-contained jsPsych folder)",
                       description="Write a jsPsych rating study of a stimulus set: consent, instructions, every "
                                   "video in the participant's counterbalanced order with the plan's question and "
                                   "scale, attention checks, and a ratings CSV at the end. It runs from the folder "
                                   "(offline) or on any static host (Pavlovia, JATOS).")
    p.add_argument("stimulus_set", help="stimulus set folder (from 'dynmodel stimuli' or the demo's stimuli/)")
    p.add_argument("-o", "--output", required=True, type=_new_folder,
                   help="folder for the experiment (new, empty, or an earlier experiment)")
    p.add_argument("--question", help="what participants are asked (default: the plan's [rating] question)")
    p.add_argument("--scale", type=_scale, metavar="LOW,HIGH",
                   help="the answers, whole numbers LOW to HIGH, e.g. 1,7 (default: the plan's)")
    p.add_argument("--low", help="what the lowest answer means (default: the plan's)")
    p.add_argument("--high", help="what the highest answer means (default: the plan's)")
    p.add_argument("--title", help="title on the consent page (default: the plan's name)")
    p.add_argument("--attention-checks", type=int, metavar="N",
                   help="attention checks spread through the trials (default 2)")
    p.add_argument("--consent", metavar="FILE.html",
                   help="your information sheet and consent text (an HTML fragment; default: a short generic text)")
    p.add_argument("--instructions", metavar="FILE.html", help="instructions before the first video (HTML fragment)")
    p.add_argument("--debrief", metavar="FILE.html", help="what participants read at the end (HTML fragment)")
    p.add_argument("--answer-while-playing", action="store_true",
                   help="let participants answer before the video has ended (default: they watch it to the end)")
    p.set_defaults(func=cmd_experiment)

    p = sub.add_parser("ratings", help="analyse the ratings of a study: mixed model of rating by manipulation level",
                       description="Read the ratings CSVs of a study (one per participant, as the experiment "
                                   "downloads them, or one combined file), fit rating ~ level + "
                                   "(1|participant) + (1|speaker), and write an HTML report.")
    p.add_argument("ratings", nargs="+", help="ratings CSV file(s) or folder(s) of them")
    p.add_argument("-o", "--output", required=True, type=_new_folder, help="folder for the report and the table analysed")
    p.add_argument("--min-attention", type=float, default=1.0, metavar="FRACTION",
                   help="leave out participants who passed fewer than this fraction of the attention checks "
                        "(default 1: all; 0 keeps everyone)")
    p.set_defaults(func=cmd_ratings)

    p = sub.add_parser("report", help="an HTML report of a run folder (the datasets and stimuli in it)")
    p.add_argument("folder", help="run folder (e.g. the demo's output folder)")
    p.add_argument("-o", "--output", required=True, type=_output_file(".html"), help="HTML file to write")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("demo", help="the whole pipeline on the bundled GRID clips: report and stimuli out")
    p.add_argument("-o", "--output", default="dynmodel-demo", help="output folder (default ./dynmodel-demo)")
    p.add_argument("--render", type=int, default=2, help="how many speakers to make stimuli of (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_demo)
    return parser


def _what_to_do(err: BaseException) -> str:
    """The hint added to an error message when the error itself does not say what to do."""
    import zipfile

    if hasattr(err, "problems") and hasattr(err, "kind"):  # a dataset that does not match its schema
        return (f"fix these, or make the file again with the dynmodel step that writes '{err.kind}' datasets "
                "(see 'dynmodel --help')")
    if isinstance(err, PermissionError):
        return "check that you may read the input and write in the output's folder, or choose another path"
    if isinstance(err, IsADirectoryError):
        return "give a file name, not an existing folder"
    if isinstance(err, NotADirectoryError):
        return "a part of the path is a file where a folder is expected: choose another path"
    if isinstance(err, FileNotFoundError):
        return "check the path"
    if isinstance(err, zipfile.BadZipFile):
        return "the file is corrupt or not an .npz archive: export the tracker output again"
    if isinstance(err, KeyError):
        return "check the names given against the ones in the input"
    if isinstance(err, MemoryError):
        return "the data do not fit in memory: process fewer sequences at a time, or use a .zarr store"
    if isinstance(err, OSError):
        return "check the path, the disk space and the file's integrity"
    if type(err).__module__.startswith("cv2"):
        return ("an image operation of OpenCV failed: check that the landmarks belong to the video and lie "
                "inside its frames (re-run with --debug for the details)")
    return ""


def _error_line(command: str, err: BaseException) -> str:
    """``dynmodel X: error: ...`` for a user error, saying what to do."""
    text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)
    if isinstance(err, KeyError):
        text = f"no entry {text!r}"
    if isinstance(err, OSError) and err.filename is not None and str(err.filename) not in text:
        text = f"{text} ({str(err.filename)!r})"
    if not hasattr(err, "problems"):  # one line; a schema error lists its problems one per line
        text = " ".join(text.split())
    text = text.strip() or type(err).__name__
    hint = _what_to_do(err)
    if hint:
        text = f"{text.rstrip('.')}; {hint}."
    return f"dynmodel {command}: error: {text}"


def _user_errors() -> tuple:
    """Exception types that mean bad input or environment (shown as one line, no traceback)."""
    import zipfile

    types = [ValueError, TypeError, KeyError, OSError, zipfile.BadZipFile, MemoryError]
    try:
        import cv2

        types.append(cv2.error)
    except ImportError:  # pragma: no cover - OpenCV is a dependency
        pass
    return tuple(types)


def _format_warning(command: str):
    """A ``warnings.formatwarning`` that gives each warning as one line (a recorder still records)."""

    def format(message, category, filename, lineno, line=None):
        text = " ".join(str(message).split())
        return f"dynmodel {command}: warning: {category.__name__}: {text}\n"

    return format


def main(argv: list[str] | None = None) -> int:
    """Run the ``dynmodel`` command; return its exit status (0 done, 2 an error, 1 interrupted).

    A user error (bad input, missing or corrupt file, unwritable output) is one line
    ``dynmodel COMMAND: error: ...`` on stderr saying what to do, never a traceback;
    ``--debug`` shows the traceback. Every dynmodel warning is one line on stderr.

    Examples
    --------
    >>> main(["align", "no_such_file.nc", "-o", "out.nc"])
    2
    """
    import warnings

    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # accepted before or after the subcommand
    parser = build_parser()
    args = parser.parse_args([a for a in argv if a != "--debug"])
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    formatwarning = warnings.formatwarning
    if not debug:
        warnings.formatwarning = _format_warning(args.command)
    try:
        try:
            args.func(args)
        except KeyboardInterrupt:
            print(f"dynmodel {args.command}: interrupted; no output was left half-written.", file=sys.stderr)
            return 1
        except _user_errors() as err:
            if debug:
                raise
            print(_error_line(args.command, err), file=sys.stderr)
            return 2
        except Exception as err:  # a bug: still one line, with how to report it
            if debug:
                raise
            print(f"dynmodel {args.command}: internal error: {type(err).__name__}: {err}; re-run with "
                  f"--debug for the traceback and report it at dynmodel's issue tracker.", file=sys.stderr)
            return 3
    finally:
        warnings.formatwarning = formatwarning
    return 0


if __name__ == "__main__":
    sys.exit(main())
