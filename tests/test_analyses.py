"""The analysis scripts, run as a researcher runs them: 01 → 02 → 03 → 04 on the bundled GRID clips.

Each script runs once, in order, as a subprocess in a temporary ``--out`` (a module fixture; each
reads what the one before wrote), with a small stimulus plan (one speaker × two levels, two
participants). Each test then checks one script's files against their schemas and its report.
"""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import dynmodel as dm
from dynmodel.io import media, store

ANALYSES = Path(__file__).resolve().parents[1] / "analyses"
PLAN = """\
name = "test plan"
participants = 2
seed = 3
design = "balanced_latin"

[[stimulus]]
sequences = ["pwij3p"]
manipulation = "exaggerate"
levels = [0.5, 1.5]
part = "both"
"""


def run(script: str, *args) -> str:
    done = subprocess.run([sys.executable, str(ANALYSES / script), *map(str, args)], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, f"{script} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("analyses")
    (d / "plan.toml").write_text(PLAN)
    printed = {
        "01": run("01_align_speakers.py", "--out", d / "01"),
        "02": run("02_model_dynamics.py", "--aligned", d / "01", "--n-bootstrap", 199, "--out", d / "02"),
        "03": run("03_make_stimuli.py", d / "plan.toml", "--aligned", d / "01", "--dynamics", d / "02",
                  "--out", d / "03"),
        "04": run("04_analyse_ratings.py", "--out", d / "04"),
    }
    return d, printed


def embedded_figures(report: Path) -> list[str]:
    """The base64 PNGs a report embeds."""
    return re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", report.read_text())


def assert_report_embeds_its_figures(folder: Path, at_least: int) -> None:
    """report.html exists and embeds every PNG the run saved under figures/ (byte for byte)."""
    report = folder / "report.html"
    assert report.exists()
    embedded = set(embedded_figures(report))
    saved = sorted((folder / "figures").glob("*.png"))
    assert len(saved) >= at_least
    for png in saved:
        assert base64.b64encode(png.read_bytes()).decode("ascii") in embedded, f"{png.name} is not in the report"


@pytest.mark.slow
def test_01_writes_landmarks_trajectories_aligned_and_face_models(study):
    d, printed = study
    out = d / "01"
    landmarks = store.open_dataset(out / "landmarks.nc", kind="landmarks")
    trajectories = store.open_dataset(out / "trajectories.nc", kind="trajectories")
    aligned = store.open_dataset(out / "aligned.nc", kind="aligned")
    assert landmarks.sizes["sequence"] == trajectories.sizes["sequence"] == aligned.sizes["sequence"] == 11
    reference = aligned.attrs["reference"]
    assert aligned.sizes["ref_frame"] == int(aligned["n_frames"].sel(sequence=reference))
    assert all(str(p).endswith(reference) for p in aligned["path"].values)
    assert "gwddtw(weights=auto" in aligned.attrs["method"]
    models = dm.load_face_models(out / "models")
    assert sorted(models.appearance) == sorted(set(landmarks["speaker"].values.astype(str)))
    # the paths/costs/frozen-frames table is printed, one row per sequence
    table = printed["01"].split("frozen frames (%)")[1].split("Pair")[0]
    for name, path in zip(aligned["sequence"].values, aligned["path"].values):
        assert re.search(rf"^\s*{name}\s+\d+\s+{re.escape(str(path))}\s", table, re.M), name
    assert_report_embeds_its_figures(out, at_least=4)
    assert (out / "figures" / "dtw_pair.png").exists()
    pair = pd.read_csv(out / "tables" / "dtw_pair.csv")
    assert pair["alignment"].tolist() == ["classic DTW", "weighted derivative DTW, automatic weights"]
    assert pair["weights (w0, w1, w2)"][0] == "1, 0, 0" and pair["weights (w0, w1, w2)"][1] != "1, 0, 0"


@pytest.mark.slow
def test_02_writes_the_dynamics_model_and_the_typicality_table(study):
    d, printed = study
    out = d / "02"
    model = store.open_dataset(out / "dynamics_model.nc", kind="dynamics_model")
    assert model.attrs["dynmodel_kind"] == "dynamics_model"
    assert dm.load_dynamics(out / "dynamics_model.nc").n_sequences_ == 11
    table = pd.read_csv(out / "typicality.csv", index_col="sequence")
    assert len(table) == 11
    assert {"typicality p-value", "corrected p-value", "atypical at 5 %"} <= set(table.columns)
    assert table["typicality p-value"].between(0, 1).all()
    assert "atypical at 5 %:" in printed["02"]
    assert_report_embeds_its_figures(out, at_least=1)


@pytest.mark.slow
def test_03_writes_the_stimuli_conditions_and_the_sync_table(study):
    d, printed = study
    out = d / "03"
    manifest = pd.read_csv(out / "stimuli" / "manifest.csv")
    assert manifest["stimulus_id"].tolist() == ["pwij3p_exaggerate_0p5", "pwij3p_exaggerate_1p5"]
    for _, row in manifest.iterrows():
        store.open_dataset(out / "stimuli" / row["dataset_file"], kind="manipulated")
        info = media.probe(out / "stimuli" / row["video_file"])
        assert info.n_frames == row["n_frames"] and info.has_audio
    conditions = sorted((out / "stimuli" / "conditions").glob("participant_*.csv"))
    assert len(conditions) == 2
    orders = [pd.read_csv(c)["stimulus_id"].tolist() for c in conditions]
    assert orders[0] == orders[1][::-1]  # a balanced Latin square of two: both orders
    sync = pd.read_csv(out / "tables" / "sync.csv")
    assert len(sync) == 2 and (sync["change in lag (frames)"].abs() <= 1).all()
    assert_report_embeds_its_figures(out, at_least=1)
    hrefs = re.findall(r'<video[^>]* src="([^"]+)"', (out / "report.html").read_text())
    assert len(hrefs) == 2 and all((out / h).exists() for h in hrefs)


@pytest.mark.slow
def test_04_reports_the_simulated_ratings(study):
    d, printed = study
    report = d / "04" / "report.html"
    assert report.exists() and len(embedded_figures(report)) >= 1
    assert "SIMULATED" in report.read_text()
    assert "report:" in printed["04"]
