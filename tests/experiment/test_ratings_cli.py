"""`dynmodel ratings` on per-participant CSVs like the experiment downloads."""

from __future__ import annotations

import pandas as pd
import pytest

from dynmodel import ratings
from dynmodel.cli import main
from dynmodel.exceptions import QualityWarning


def _files(folder, n=6, failed=()):
    table = ratings.simulate_ratings(n_participants=n, speakers=["s1", "s2"], effect_per_level=2.0, seed=4)
    folder.mkdir()
    for k, (p, part) in enumerate(table.groupby("participant")):
        part = part.assign(trial=range(1, len(part) + 1), attention_checks=2,
                           attention_checks_passed=1 if p in failed else 2)
        extra = part.iloc[:1].assign(manipulation="transfer", level=None, trial=len(part) + 1)
        pd.concat([part, extra]).to_csv(folder / f"ratings_{p}.csv", index=False)
    return table


def test_ratings_leaves_out_inattentive_participants_and_unlevelled_stimuli(tmp_path):
    _files(tmp_path / "dl", failed=("p03",))
    with pytest.warns(QualityWarning, match="p03"):
        assert main(["ratings", str(tmp_path / "dl"), "-o", str(tmp_path / "out")]) == 0
    analysed = pd.read_csv(tmp_path / "out" / "ratings_analysed.csv")
    assert sorted(analysed["participant"].unique()) == ["p01", "p02", "p04", "p05", "p06"]
    assert analysed["level"].notna().all() and set(analysed["manipulation"]) == {"exaggerate"}
    html = (tmp_path / "out" / "report.html").read_text()
    assert "failed attention checks: p03" in html and "without a level (transfer)" in html
    assert main(["ratings", str(tmp_path / "dl"), "-o", str(tmp_path / "all"), "--min-attention", "0"]) == 0
    assert pd.read_csv(tmp_path / "all" / "ratings_analysed.csv")["participant"].nunique() == 6


def test_ratings_refuses_a_participant_in_two_files_and_missing_files(tmp_path, capsys):
    _files(tmp_path / "dl", n=3)
    (tmp_path / "dl" / "ratings_p01_again.csv").write_bytes((tmp_path / "dl" / "ratings_p01.csv").read_bytes())
    assert main(["ratings", str(tmp_path / "dl"), "-o", str(tmp_path / "out")]) == 2
    assert "more than one file" in capsys.readouterr().err
    assert main(["ratings", str(tmp_path / "nothing.csv"), "-o", str(tmp_path / "out")]) == 2
    assert "No such ratings file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
