"""The whole loop in a real browser: stimulus set → `dynmodel experiment` → headless Chromium
participants rate every video → their downloaded CSVs → `dynmodel ratings` and analyses/04."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dynmodel.cli import main

from . import participant

pytestmark = [pytest.mark.browser, pytest.mark.slow,
              pytest.mark.skipif(not participant.available(), reason="needs Debian chromium + chromium-driver")]

ROOT = Path(__file__).resolve().parents[2]
SLOPE = 2.0  # the scripted participants' rating rises by 2 points per unit of level


def _rater(manifest, participant_offset, rng):
    level = dict(zip(manifest["stimulus_id"], manifest["level"]))

    def rate(stimulus_id):
        lv = float(level[stimulus_id]) if level[stimulus_id] != "" else 1.0
        return int(np.clip(np.round(4 + SLOPE * (lv - 1) + participant_offset + rng.normal(0, 0.5)), 1, 7))

    return rate


def test_scripted_participants_rate_every_video_and_the_level_effect_is_recovered(stimulus_set, tmp_path):
    folder, manifest = stimulus_set
    # the set and its experiment are used from a copy elsewhere (portable: relative paths only)
    copy = tmp_path / "lab_pc" / "set"
    shutil.copytree(folder, copy)
    assert main(["experiment", str(copy), "-o", str(tmp_path / "lab_pc" / "exp")]) == 0
    exp = tmp_path / "hosted" / "exp"
    shutil.copytree(tmp_path / "lab_pc" / "exp", exp)
    shutil.rmtree(tmp_path / "lab_pc")
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    shots = ROOT / "reports" / "generated" / "experiment_screenshots"
    shots.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(5)
    offsets = [0.4, -0.6, 0.1]
    n_stimuli = len(manifest)
    with participant.browser(downloads) as driver:
        # participant 1 opens the folder's index.html straight from disk (offline, file://)
        seen = participant.take_study(driver, (exp / "index.html").as_uri() + "?participant=1",
                                      _rater(manifest, offsets[0], rng), screenshots=shots)
        runs = [seen]
        participant.wait_for_downloads(downloads, 1)
        with participant.serve(exp) as url:  # the others take it from a web server (as on Pavlovia)
            runs.append(participant.take_study(driver, f"{url}?participant=2", _rater(manifest, offsets[1], rng)))
            participant.wait_for_downloads(downloads, 2)
            # a link without ?participant=: the participant types 9, which is order ((9 - 1) mod 6) + 1 = 3
            runs.append(participant.take_study(driver, url, _rater(manifest, offsets[2], rng), type_participant="9"))
            participant.wait_for_downloads(downloads, 3)
    for run in runs:
        assert sorted(run["videos"]) == sorted(manifest["stimulus_id"])  # every video, once
        assert run["checks"] == 2
        assert all(p["ended"] and p["decoded"] for p in run["played"])  # each watched to its end
    orders = pd.read_csv(folder / "orders.csv")
    for run, order in zip(runs, (1, 2, 3)):  # each saw the set's counterbalanced order
        assert run["videos"] == orders[orders.participant == order].sort_values("trial")["stimulus_id"].tolist()
    files = sorted(downloads.glob("ratings_p0*.csv"))
    assert [f.name[:11] for f in files] == ["ratings_p01", "ratings_p02", "ratings_p09"]
    assert pd.read_csv(files[2])["order"].eq(3).all()
    assert pd.read_csv(files[0])["rating"].size == n_stimuli

    out = tmp_path / "analysis"
    assert main(["ratings", str(downloads), "-o", str(out)]) == 0
    analysed = pd.read_csv(out / "ratings_analysed.csv")
    assert analysed["participant"].nunique() == len(offsets) and analysed["level"].notna().all()
    from dynmodel import ratings

    fit = ratings.fit_ratings_model(analysed, level="linear").to_dataframe().set_index("term").loc["per unit of level"]
    assert fit["CI 2.5 %"] < SLOPE < fit["CI 97.5 %"]
    # and the estimate is close to the scripted effect (three participants and the maximal model's
    # random slopes by participant and speaker: the interval is honest and wide, the estimate is not)
    assert abs(fit["estimate"] - SLOPE) < 0.25 * SLOPE, fit
    html = (out / "report.html").read_text()
    assert "per unit of level" in html and "Ratings change by" in html

    # analyses/04 reads the same table
    result = subprocess.run([sys.executable, str(ROOT / "analyses" / "04_analyse_ratings.py"),
                             str(out / "ratings_analysed.csv"), "--out", str(tmp_path / "04")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "04" / "report.html").exists()
