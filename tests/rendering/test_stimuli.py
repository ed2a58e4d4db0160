"""Stimulus plans, counterbalanced orders and whole stimulus sets with manifests."""

from __future__ import annotations

import csv
import itertools
import json
import keyword
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel.io import media
from dynmodel.rendering.stimuli import (
    StimulusSpec,
    balanced_latin_square,
    latin_square,
    make_stimulus_set,
    presentation_orders,
    read_plan,
    sha256,
)

PLAN = {
    "name": "test set",
    "participants": 5,
    "seed": 3,
    "stimulus": [
        {"sequences": ["clip"], "manipulation": "exaggerate", "levels": [0.5, 1.0, 1.5],
         "component": "timing"},
        {"sequences": ["clip"], "manipulation": "transfer", "timing_from": "other"},
    ],
}


def test_plan_from_dict_toml_and_csv_agree(tmp_path):
    from_dict = read_plan(PLAN)
    toml = tmp_path / "plan.toml"
    toml.write_text(
        'name = "test set"\nparticipants = 5\nseed = 3\n'
        '[[stimulus]]\nsequences = ["clip"]\nmanipulation = "exaggerate"\nlevels = [0.5, 1.0, 1.5]\n'
        'component = "timing"\n'
        '[[stimulus]]\nsequences = ["clip"]\nmanipulation = "transfer"\ntiming_from = "other"\n')
    from_toml = read_plan(toml)
    csv_path = tmp_path / "plan.csv"
    pd.DataFrame([
        {"sequence": "clip", "manipulation": "exaggerate", "level": lv, "component": "timing",
         "timing_from": ""} for lv in (0.5, 1.0, 1.5)
    ] + [{"sequence": "clip", "manipulation": "transfer", "level": None, "component": "",
          "timing_from": "other"}]).to_csv(csv_path, index=False)
    from_csv = read_plan(csv_path)
    assert from_dict.stimuli == from_toml.stimuli == from_csv.stimuli
    assert [s.stimulus_id for s in from_dict.stimuli] == [
        "clip_exaggerate_0p5", "clip_exaggerate_1p0", "clip_exaggerate_1p5", "clip_transfer_from_other"]
    assert from_dict.stimuli[2].parameters == {"component": "timing", "level": 1.5}


def test_bad_plans_are_refused(tmp_path):
    with pytest.raises(ValueError, match="no stimuli"):
        read_plan({"stimulus": []})
    with pytest.raises(ValueError, match="more than once"):
        read_plan({"stimulus": [{"sequence": "a", "manipulation": "m"}] * 2})
    with pytest.raises(ValueError, match="'design'"):
        read_plan({**PLAN, "design": "abba"})
    with pytest.raises(ValueError, match="manipulation"):
        read_plan({"stimulus": [{"sequence": "a"}]})
    with pytest.raises(ValueError, match="'.toml' or '.csv'"):
        (tmp_path / "p.json").write_text("{}")
        read_plan(tmp_path / "p.json")


def _carryover_counts(rows):
    counts = {}
    for row in rows:
        for a, b in zip(row[:-1], row[1:]):
            counts[(a, b)] = counts.get((a, b), 0) + 1
    return counts


@pytest.mark.parametrize("n", range(1, 10))
def test_balanced_latin_square_balances_positions_and_carryover(n):
    sq = balanced_latin_square(n)
    rows = n if n % 2 == 0 else 2 * n
    assert sq.shape == (rows, n)
    for r in sq:  # each row is a permutation
        assert sorted(r) == list(range(n))
    for col in sq.T:  # each condition equally often in each position
        assert np.bincount(col, minlength=n).tolist() == [rows // n] * n
    if n > 1:  # every ordered pair of neighbours equally often (checked by brute force)
        counts = _carryover_counts(sq.tolist())
        pairs = [p for p in itertools.permutations(range(n), 2)]
        assert sorted(counts) == sorted(pairs)
        assert set(counts.values()) == {1 if n % 2 == 0 else 2}


def test_latin_square_is_latin():
    sq = latin_square(5)
    assert all(sorted(r) == list(range(5)) for r in sq)
    assert all(sorted(c) == list(range(5)) for c in sq.T)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 8), st.integers(1, 20), st.sampled_from(["balanced_latin", "latin", "random"]),
       st.integers(0, 2**32 - 1))
def test_orders_are_permutations_and_reproducible(n, participants, design, seed):
    a = presentation_orders(n, participants, design, seed)
    assert a.shape == (participants, n)
    assert all(sorted(r) == list(range(n)) for r in a)
    np.testing.assert_array_equal(a, presentation_orders(n, participants, design, seed))


def _manipulator(source):
    """Simple time maps in place of the dynamics model: a level slows (>1) or speeds (<1)."""
    from dynmodel.rendering import manipulated_dataset

    def manipulate(spec: StimulusSpec):
        rate = 1.0 / spec.level if spec.level else 1.3
        tm = np.arange(0, 19.0 / rate + 1e-9) * rate
        return manipulated_dataset({spec.sequence: np.zeros((len(tm), 2))}, {spec.sequence: tm},
                                   25.0, sources={spec.sequence: str(source)},
                                   manipulation=f"{spec.manipulation} timing {spec.parameters}")

    return manipulate


def test_stimulus_set_is_written_with_manifest_and_conditions(tmp_path, small_clip):
    path, _ = small_clip
    folder = tmp_path / "set"
    result = make_stimulus_set(PLAN, _manipulator(path), folder)
    man = pd.read_csv(folder / "manifest.csv", keep_default_na=False)
    assert man["stimulus_id"].tolist() == [s.stimulus_id for s in read_plan(PLAN).stimuli]
    for _, row in man.iterrows():
        video = folder / row["video_file"]
        assert sha256(video) == row["video_sha256"]
        assert sha256(folder / row["audio_file"]) == row["audio_sha256"]
        assert sha256(folder / row["dataset_file"]) == row["dataset_sha256"]
        info = media.probe(video)
        assert info.n_frames == row["n_frames"] and info.has_audio
        assert row["duration_s"] == pytest.approx(row["n_frames"] / 25.0)
        assert json.loads(row["parameters"])  # parameters are JSON
    assert man.loc[man.level == "1.5", "n_frames"].item() == len(np.arange(0, 19 * 1.5 + 1e-9))
    # one PsychoPy conditions file per participant, columns valid identifiers, paths relative
    files = result.conditions_files
    assert [f.name for f in files] == [f"participant_{p:02d}.csv" for p in range(1, 6)]
    orders = []
    for f in files:
        with open(f, newline="") as fh:
            reader = csv.DictReader(fh)
            names = reader.fieldnames
            rows = list(reader)
        assert all(n.isidentifier() and not keyword.iskeyword(n) for n in names)
        assert {"trial", "stimulus_id", "video_file"} <= set(names)
        assert all((folder / r["video_file"]).exists() for r in rows)
        orders.append([r["stimulus_id"] for r in rows])
    assert all(sorted(o) == sorted(man["stimulus_id"]) for o in orders)
    assert len({tuple(o) for o in orders[:4]}) == 4  # the first four rows of the 4x4 square differ
    long = pd.read_csv(folder / "orders.csv")
    assert long.groupby("participant")["stimulus_id"].apply(list).tolist() == orders


def test_archived_datasets_hold_no_machine_paths_and_render_again(tmp_path, small_clip, monkeypatch):
    """datasets/<id>.nc keeps the source video relative to its own folder; rendered again from
    another working directory it finds the video and gives the same frames."""
    from dynmodel.io import store
    from dynmodel.rendering.sequence import render_dataset, source_path

    import shutil

    path = tmp_path / "videos" / "clip.mp4"  # a study's folder: its videos and the set side by side
    path.parent.mkdir()
    shutil.copy(small_clip[0], path)
    folder = tmp_path / "set"
    make_stimulus_set(PLAN, _manipulator(path), folder)
    man = pd.read_csv(folder / "manifest.csv", keep_default_na=False)
    row = man.iloc[0]
    ds = store.open_dataset(folder / row["dataset_file"])
    stored = str(ds["source"].values[0])
    assert stored == "../../videos/clip.mp4", stored
    assert Path(source_path(ds, stored)).resolve() == Path(path).resolve()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    written = render_dataset(ds, tmp_path / "again")
    again = media.read_video(written[str(ds.sequence.values[0])]["video"]).frames
    first = media.read_video(folder / row["video_file"]).frames
    assert again.shape == first.shape
    np.testing.assert_array_equal(again, first)  # the same render, the same encoder settings


def test_stimulus_set_refuses_a_foreign_folder_and_bad_manipulators(tmp_path, small_clip):
    path, _ = small_clip
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.txt").write_text("keep me")
    with pytest.raises(ValueError, match="not empty"):
        make_stimulus_set(PLAN, _manipulator(path), foreign)
    assert (foreign / "thesis.txt").exists()
    with pytest.raises(TypeError, match="manipulator"):
        make_stimulus_set(PLAN, lambda spec: None, tmp_path / "x")
    assert not (tmp_path / "x").exists()  # nothing half-written


def test_a_source_far_from_the_set_keeps_its_file_name_only(tmp_path):
    import xarray as xr

    from dynmodel.rendering.stimuli import _relative_source

    folder = tmp_path / "study" / "set" / "datasets"
    near = tmp_path / "study" / "videos" / "s1.mp4"           # in the project: relative
    far = tmp_path / "home" / "jane" / "private" / "s1.mp4"     # elsewhere on the machine: name only
    ds = xr.Dataset({"source": (("sequence",), np.array([str(near), str(far)], dtype=object))})
    out = _relative_source(ds, folder)
    assert out["source"].values.tolist() == ["../../videos/s1.mp4", "s1.mp4"]
    assert ds["source"].values[0] == str(near)  # the caller's dataset is not changed
