"""Every subcommand of ``dynmodel``, run as a user runs it, on five real GRID clips.

The stages run once, in order, in a module fixture (each writes the file the next one reads);
each test then checks one subcommand's output against its schema and its meaning.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dynmodel import data, schema
from dynmodel.cli import main
from dynmodel.io import media, store

CLIPS = ["lbbc2a", "pwij3p", "swiz3n", "brbk7n", "sbwe5n"]


def run(*argv) -> None:
    assert main([str(a) for a in argv]) == 0, f"dynmodel {' '.join(map(str, argv))} failed"


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    with np.load(data.grid_landmarks_path()) as z:
        np.savez(d / "tracker.npz", **{k: z[k] for k in CLIPS})
    videos = data.grid_video_path(CLIPS[0]).parent
    run("landmarks", d / "tracker.npz", "--videos", videos, "-o", d / "landmarks.nc")
    run("models", d / "landmarks.nc", "-o", d / "models")
    run("project", d / "landmarks.nc", "--models", d / "models", "-o", d / "trajectories.nc")
    run("align", d / "trajectories.nc", "-o", d / "aligned.nc")
    run("dynamics", d / "aligned.nc", "-o", d / "dynamics.nc", "--n-bootstrap", 99, "--table", d / "typicality.csv")
    run("manipulate", d / "aligned.nc", "--dynamics", d / "dynamics.nc", "--trajectories", d / "trajectories.nc",
        "--sequence", "lbbc2a", "--exaggerate", 1.5, "--part", "timing", "-o", d / "faster.nc")
    run("manipulate", d / "aligned.nc", "--sequence", "lbbc2a", "--timing-from", "swiz3n", "-o", d / "transfer.nc")
    run("render", d / "faster.nc", "--models", d / "models", "-o", d / "rendered")
    (d / "plan.toml").write_text(
        'participants = 3\nseed = 2\n[[stimulus]]\nsequences = ["pwij3p"]\nmanipulation = "exaggerate"\n'
        'levels = [0.5, 1.5]\npart = "amplitude"\n'
    )
    run("stimuli", d / "plan.toml", "--aligned", d / "aligned.nc", "--dynamics", d / "dynamics.nc",
        "--trajectories", d / "trajectories.nc", "--models", d / "models", "--max-sd", 4, "--clamp", "-o", d / "set")
    run("report", d, "-o", d / "report.html")
    return d


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_landmarks_import(pipeline):
    ds = store.open_dataset(pipeline / "landmarks.nc", kind="landmarks")
    assert ds["sequence"].values.tolist() == CLIPS
    assert all(str(s).endswith(".mpg") for s in ds["source"].values)


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_models_and_project(pipeline):
    assert (pipeline / "models" / "face_models.json").exists()
    traj = store.open_dataset(pipeline / "trajectories.nc", kind="trajectories")
    assert traj.attrs["space"] == "motion" and traj.sizes["sequence"] == len(CLIPS)


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_align(pipeline):
    aligned = store.open_dataset(pipeline / "aligned.nc", kind="aligned")
    ref = aligned.attrs["reference"]
    assert ref in CLIPS and aligned.sizes["ref_frame"] == 75
    assert all(p.endswith(ref) for p in aligned["path"].values.astype(str))


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_dynamics(pipeline):
    table = pd.read_csv(pipeline / "typicality.csv")
    assert len(table) == len(CLIPS)
    p = table["typicality p-value"]
    assert ((p >= 0) & (p <= 1)).all()
    assert store.open_dataset(pipeline / "dynamics.nc").attrs["dynmodel_kind"] == "dynamics_model"


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_manipulate(pipeline):
    faster = store.open_dataset(pipeline / "faster.nc", kind="manipulated")
    tm = faster["time_map"].values[0]
    assert np.all(np.diff(tm[np.isfinite(tm)]) > 0)
    transfer = store.open_dataset(pipeline / "transfer.nc", kind="manipulated")
    assert int(transfer["n_frames"].values[0]) == 75  # swiz3n's length


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_render(pipeline):
    faster = store.open_dataset(pipeline / "faster.nc")
    video = pipeline / "rendered" / f"{faster['sequence'].values[0]}.mp4"
    info = media.probe(video)
    n = int(faster["n_frames"].values[0])
    assert info.n_frames == n and info.fps == 25.0 and info.has_audio
    assert abs(media.read_audio(video).duration - n / 25) < 1 / 25


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_stimuli(pipeline):
    manifest = pd.read_csv(pipeline / "set" / "manifest.csv")
    assert manifest["stimulus_id"].tolist() == ["pwij3p_exaggerate_0p5", "pwij3p_exaggerate_1p5"]
    assert set(manifest["render_mode"]) == {"warp"}  # real frames warped to the manipulated shape
    assert (manifest["largest_mouth_change_px"] > 0).all() and manifest["control"].isna().all()
    assert "clamped" in manifest and (manifest["largest_sd_from_mean"] > 0).all()  # --clamp, --max-sd reach it
    for _, row in manifest.iterrows():
        assert media.probe(pipeline / "set" / row["video_file"]).n_frames == row["n_frames"]
        schema.validate(store.open_dataset(pipeline / "set" / row["dataset_file"]), "manipulated")
    assert len(list((pipeline / "set" / "conditions").glob("participant_*.csv"))) == 3


@pytest.mark.slow  # the pipeline fixture runs every stage on real video (~25 s)
def test_report(pipeline):
    html = (pipeline / "report.html").read_text()
    assert "alignment graph" in html and html.count("data:image/png;base64,") >= 3


@pytest.mark.slow  # registers real video frames
def test_groupwise_step_one_writes_the_mean_image(tmp_path, capsys):
    video = data.grid_video_path("lbbc2a")
    run("landmarks", video, "--method", "groupwise", "--max-frames", 12, "--quiet", "-o", tmp_path / "lm.nc")
    out = capsys.readouterr().out
    assert "--mean-landmarks FILE" in out
    assert (tmp_path / "lm_mean.png").exists()
    reg = store.open_dataset(tmp_path / "lm_registration.nc", kind="deformations")
    assert reg.sizes["frame"] == 12


@pytest.mark.slow  # registers real video frames
def test_groupwise_with_mean_landmarks(tmp_path):
    """The full groupwise path: registration, then landmarks written on the mean image."""
    from dynmodel.landmarks.corrections import write_pts
    from dynmodel.landmarks.groupwise import landmarks_to_mean_space, register_video

    video = data.grid_video_path("lbbc2a")
    with np.load(data.grid_landmarks_path()) as z:
        tracked = z["lbbc2a"][:12]
    reg = register_video(video, max_frames=12, progress=False)
    mean_points = landmarks_to_mean_space(reg["displacement"].values[0], tracked[0])
    write_pts(tmp_path / "mean.pts", mean_points)
    run("landmarks", video, "--method", "groupwise", "--max-frames", 12, "--quiet",
        "--mean-landmarks", tmp_path / "mean.pts", "-o", tmp_path / "lm.nc")
    ds = store.open_dataset(tmp_path / "lm.nc", kind="landmarks")
    err = np.linalg.norm(ds["landmarks"].values[0, 1:, 48:] - tracked[1:, 48:], axis=-1)
    assert np.median(err) < 3.0  # lips within a few pixels of the tracker


def test_errors_say_what_to_do(tmp_path, capsys):
    assert main(["align", str(tmp_path / "missing.nc"), "-o", str(tmp_path / "a.nc")]) == 2
    assert "No such dataset" in capsys.readouterr().err
    with np.load(data.grid_landmarks_path()) as z:
        np.savez(tmp_path / "t.npz", lbbc2a=z["lbbc2a"])
    assert main(["landmarks", str(tmp_path / "t.npz"), "--videos", str(tmp_path), "-o", str(tmp_path / "l.nc")]) == 2
    assert "no video for sequence 'lbbc2a'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["manipulate", str(tmp_path / "a.nc"), "--sequence", "x", "--exaggerate", "2", "--timing-from", "y",
              "-o", str(tmp_path / "m.nc")])  # mutually exclusive


def test_entry_point_help():
    out = subprocess.run([sys.executable, "-m", "dynmodel.cli", "--help"], capture_output=True, text=True, check=True)
    for command in ("landmarks", "models", "project", "align", "dynamics", "manipulate", "render", "stimuli",
                    "report", "demo"):
        assert command in out.stdout


def test_landmarks_with_the_mediapipe_tracker(tmp_path):
    pytest.importorskip("mediapipe", reason="the optional mediapipe package is not installed")
    from pathlib import Path

    model = Path(__file__).parent / "data" / "models" / "face_landmarker.task"
    run("landmarks", data.grid_video_path("lbbc2a"), "--method", "tracker", "--model", model,
        "--max-frames", 5, "-o", tmp_path / "mp.nc")
    ds = store.open_dataset(tmp_path / "mp.nc", kind="landmarks")
    assert ds.attrs["scheme"] == "mediapipe478" and ds.sizes["frame"] == 5 and bool(ds["valid"].all())


def test_manipulate_alpha_one_is_the_identity_without_trajectories(tmp_path):
    """The README's CLI path (no --trajectories) gives the Python path's result; α = 1 changes nothing."""
    import dynmodel as dm
    from dynmodel.dynamics.simulate import simulate_aligned

    _, trajectories = simulate_aligned(n_sequences=6, seed=3, n_frames=40)
    dm.save(trajectories, tmp_path / "trajectories.nc", kind="trajectories")
    run("align", tmp_path / "trajectories.nc", "-o", tmp_path / "aligned.nc")
    run("dynamics", tmp_path / "aligned.nc", "-o", tmp_path / "dynamics.nc", "--n-bootstrap", 99)
    for alpha in (1.0, 1.5):
        run("manipulate", tmp_path / "aligned.nc", "--dynamics", tmp_path / "dynamics.nc", "--sequence", "s2",
            "--exaggerate", alpha, "-o", tmp_path / f"alpha{alpha:g}.nc")
    same = dm.load(tmp_path / "alpha1.nc", kind="manipulated")
    n = int(trajectories.n_frames.sel(sequence="s2"))
    assert int(same.n_frames[0]) == n
    np.testing.assert_array_equal(same.time_map.values[0, :n], np.arange(n, dtype=float))
    np.testing.assert_allclose(same.trajectory.values[0, :n], trajectories.trajectory.sel(sequence="s2").values[:n],
                               atol=1e-12)
    # α = 1.5 through the CLI is the README's Python path with the original trajectories given
    aligned = dm.load(tmp_path / "aligned.nc", kind="aligned")
    model = dm.load_dynamics(tmp_path / "dynamics.nc")
    python = dm.exaggerate(model, aligned, "s2", alpha=1.5, trajectories=trajectories)
    cli = dm.load(tmp_path / "alpha1.5.nc", kind="manipulated")
    np.testing.assert_allclose(cli.trajectory.values, python.trajectory.values, atol=1e-9)
    np.testing.assert_allclose(cli.time_map.values, python.time_map.values, atol=1e-9)


def test_dynamics_tails_option(tmp_path, capsys):
    """--tails auto through the CLI gives the Python path's table; a bad value is refused first."""
    import dynmodel as dm
    from dynmodel.dynamics.simulate import simulate_aligned

    _, trajectories = simulate_aligned(n_sequences=6, seed=3, n_frames=40)
    dm.save(trajectories, tmp_path / "trajectories.nc", kind="trajectories")
    run("align", tmp_path / "trajectories.nc", "-o", tmp_path / "aligned.nc")
    run("dynamics", tmp_path / "aligned.nc", "-o", tmp_path / "dynamics.nc", "--n-bootstrap", 99, "--tails", "auto",
        "--table", tmp_path / "typicality.csv")
    table = pd.read_csv(tmp_path / "typicality.csv")
    python = dm.fit_dynamics(dm.load(tmp_path / "aligned.nc", kind="aligned"), n_bootstrap=99, tails="auto")
    np.testing.assert_allclose(table["typicality p-value"].values,
                               python.typicality.to_dataframe()["typicality p-value"].values)
    assert {"heavy-tail test p-value", "typicality p-value (heavy-tailed null)"} <= set(table.columns)
    assert "tails='auto'" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:
        main(["dynamics", str(tmp_path / "aligned.nc"), "-o", str(tmp_path / "d.nc"), "--tails", "heavy"])
    assert exit_.value.code == 2 and "'gaussian', 'auto' or a number" in capsys.readouterr().err


def test_every_option_has_help():
    from dynmodel.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {a.option_strings or a.dest}" for name, p in sub.choices.items() for a in p._actions
               if not a.help]
    assert not missing


@pytest.mark.parametrize("argv", [
    ["dynamics", "aligned.nc", "-o", "x.txt"],
    ["align", "traj.nc", "-o", "aligned.csv"],
    ["dynamics", "aligned.nc", "-o", "d.nc", "--table", "t.nc"],
    ["report", ".", "-o", "report.pdf"],
])
def test_outputs_are_refused_before_any_work(argv, tmp_path, capsys):
    import time

    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exit_:
        main(argv)  # the inputs do not even exist: the output is checked first
    assert exit_.value.code == 2 and time.perf_counter() - t0 < 1.0
    assert "must end in" in capsys.readouterr().err
