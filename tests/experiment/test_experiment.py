"""`dynmodel experiment` without a browser: what it writes, portability, PsychoPy, bad input."""

from __future__ import annotations

import json
import re
import shutil

import pandas as pd
import pytest

from dynmodel.cli import main
from dynmodel.experiment import write_experiment
from dynmodel.experiment.online import VENDORED
from dynmodel.rendering.stimuli import read_plan

# an absolute path of this machine or another: /tmp/..., /home/..., C:\...
ABSOLUTE = re.compile(rb"(?<![\w.:/])/(?:tmp|home|work|root|Users|usr|var|private|mnt)/|[A-Za-z]:\\\\")
TEXT = (".csv", ".json", ".js", ".html", ".txt", ".css")


def _text_files(folder):
    return [p for p in folder.rglob("*") if p.is_file() and p.suffix in TEXT]


def test_experiment_folder_is_complete_and_follows_the_set(stimulus_set, tmp_path):
    folder, manifest = stimulus_set
    page = write_experiment(folder, tmp_path / "exp", attention_checks=3)
    exp = page.parent
    assert {p.name for p in (exp / "vendor").iterdir()} == set(VENDORED)
    assert "MIT License" in (exp / "vendor" / "LICENSE").read_text()
    assert sum(p.stat().st_size for p in (exp / "vendor").iterdir()) < 150_000  # small vendored files
    config = json.loads((exp / "config.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))
    assert config["question"] == "How natural does this face's movement look?"
    assert config["scale"]["values"] == [1, 2, 3, 4, 5, 6, 7] and config["attention_checks"] == 3
    orders = pd.read_csv(folder / "orders.csv")
    assert config["orders"] == [g.sort_values("trial")["stimulus_id"].tolist() for _, g in orders.groupby("participant")]
    for sid, s in config["stimuli"].items():
        assert (exp / s["video_file"]).read_bytes() == (folder / f"videos/{sid}.mp4").read_bytes()
    levels = {sid: s["level"] for sid, s in config["stimuli"].items()}
    again = read_plan(folder / "plan.toml")  # the set carries its plan, re-runnable
    assert [s.stimulus_id for s in again.stimuli] == manifest["stimulus_id"].tolist()
    assert again.rating["scale"] == [1, 7] and again.participants == 6
    assert levels["s1_exaggerate_1p5"] == 1.5 and levels["s1_transfer_from_s2"] is None
    # the page loads only files in the folder: no URL to elsewhere
    for p in (page, exp / "experiment.js", *(exp / "vendor").glob("*.js"), exp / "vendor" / "jspsych.css"):
        assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", p.read_text()), p


def test_a_copied_set_and_experiment_hold_no_absolute_path(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    copy = tmp_path / "elsewhere" / "my set"
    shutil.copytree(folder, copy)
    assert main(["experiment", str(copy), "-o", str(tmp_path / "elsewhere" / "exp")]) == 0
    files = _text_files(copy) + _text_files(tmp_path / "elsewhere" / "exp")
    assert len(files) > 10
    hits = {str(p): ABSOLUTE.findall(p.read_bytes()) for p in files}
    assert not {k: v for k, v in hits.items() if v}
    # the copied set is used: its conditions files name videos that exist beside them
    for cond in (copy / "conditions").glob("*.csv"):
        assert all((copy / v).exists() for v in pd.read_csv(cond)["video_file"])


def test_the_grep_finds_an_absolute_path():
    assert ABSOLUTE.search(b"source_file,/tmp/pytest-1/s1.mp4") and ABSOLUTE.search(b"C:\\\\Users\\\\me")
    assert not ABSOLUTE.search(b"videos/s1.mp4,https://example.org/x")


def test_conditions_files_load_in_psychopy(stimulus_set):
    data = pytest.importorskip("psychopy.data", reason="PsychoPy (pip install --no-deps psychopy six json_tricks i18next)")
    folder, manifest = stimulus_set
    files = sorted((folder / "conditions").glob("participant_*.csv"))
    assert len(files) == 6
    for f in files:
        trials = data.importConditions(str(f))
        assert [t["stimulus_id"] for t in trials] == pd.read_csv(f)["stimulus_id"].tolist()
        assert all((folder / t["video_file"]).exists() for t in trials)
        assert sorted(t["stimulus_id"] for t in trials) == sorted(manifest["stimulus_id"])
    # PsychoPy's own loop over a subset of rows, as the Builder's "Selected rows" does
    assert len(data.importConditions(str(files[0]), selection="0:3")) == 3


def test_bad_input_is_refused_before_writing(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    with pytest.raises(FileNotFoundError, match="not a stimulus set"):
        write_experiment(tmp_path, tmp_path / "exp")
    with pytest.raises(ValueError, match="inside the stimulus set"):
        write_experiment(folder, folder / "exp")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.txt").write_text("keep")
    with pytest.raises(ValueError, match="not an earlier experiment"):
        write_experiment(folder, mine)
    with pytest.raises(ValueError, match="rating.scale"):
        write_experiment(folder, tmp_path / "x", scale=(1, 30))
    assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match="rating key"):
        read_plan({"stimulus": [{"sequences": ["a"], "manipulation": "exaggerate", "levels": [1]}],
                   "rating": {"question": "q", "scale": [1, 7], "low": "a", "high": "b", "colour": "red"}})


def test_cli_refuses_a_bad_scale_at_once(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    with pytest.raises(SystemExit):
        main(["experiment", str(folder), "-o", str(tmp_path / "y"), "--scale", "seven"])
    assert not (tmp_path / "y").exists()


def test_a_set_whose_plan_asks_nothing_needs_a_question(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    copy = tmp_path / "set"
    shutil.copytree(folder, copy)
    info = json.loads((copy / "plan.json").read_text())
    info["rating"] = {}
    (copy / "plan.json").write_text(json.dumps(info))
    with pytest.raises(ValueError, match=r"\[rating\] table"):
        write_experiment(copy, tmp_path / "exp")
    page = write_experiment(copy, tmp_path / "exp", question="How old?", scale=(0, 4), low="young", high="old")
    assert '"How old?"' in (page.parent / "config.js").read_text()


def test_a_tampered_video_is_refused(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    copy = tmp_path / "set"
    shutil.copytree(folder, copy)
    (copy / "videos" / "s1_exaggerate_0p5.mp4").write_bytes(b"not a video")
    with pytest.raises(ValueError, match="checksum"):
        write_experiment(copy, tmp_path / "exp")


def test_the_researcher_s_consent_text_is_used(stimulus_set, tmp_path):
    folder, _ = stimulus_set
    sheet = tmp_path / "consent.html"
    sheet.write_text("<p>Ethics approval 2026/123: you may withdraw at any time.</p>", encoding="utf-8")
    assert main(["experiment", str(folder), "-o", str(tmp_path / "exp"), "--consent", str(sheet)]) == 0
    assert "Ethics approval 2026/123" in (tmp_path / "exp" / "config.js").read_text()
    assert main(["experiment", str(folder), "-o", str(tmp_path / "exp2"), "--consent", str(tmp_path / "no.html")]) == 2
    assert not (tmp_path / "exp2").exists()
