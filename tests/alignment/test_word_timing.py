"""Word timing on real speech: the committed boundaries, the scoring, and the default pipeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dynmodel as dm
from dynmodel.alignment.common import PIPELINE_DEFAULTS, align_to_common_time_base
from dynmodel.alignment.word_timing import boundary_errors, grid_sentence, map_boundaries, word_boundaries, word_table

DATA = Path(__file__).resolve().parents[1] / "data" / "grid"
#: published in benchmarks/README.md (bench_word_timing.py): mean error of the default pipeline and
#: of linear stretching over the 110 ordered pairs, in frames
DEFAULT_ERROR, LINEAR_ERROR = 1.86, 5.01
#: published there too: held-out (leave-one-clip-out) error of selecting from the declared grid
HELD_OUT_ERROR = 1.86


def test_every_clip_has_its_sentence_in_order():
    table = word_table()
    assert table["clip"].nunique() == 11 and len(table) == 66
    for clip, rows in table.groupby("clip"):
        assert rows.sort_values("position")["word"].tolist() == grid_sentence(clip)
        b = word_boundaries(table)[clip]
        assert np.all(np.diff(b) >= 0) and 0 <= b[0] and b[-1] <= 75


def test_forced_alignment_agrees_with_grids_own_alignment():
    rows = [line.split() for line in (DATA / "id2_vcd_swwp2s.align").read_text().splitlines() if line.strip()]
    words = [(int(a) / 1000.0, int(b) / 1000.0) for a, b, w in rows if w != "sil"]  # frames at 25 fps
    grid = np.r_[[a for a, _ in words], words[-1][1]]
    ours = word_boundaries()["id2_vcd_swwp2s"]
    diff = np.abs(ours - grid)
    assert diff.mean() <= 0.68 * 1.5 and diff.max() <= 1.25 * 1.5  # benchmarks/README.md: 0.68 and 1.25


def test_grid_sentence_refuses_a_bad_code():
    with pytest.raises(ValueError, match="colour"):
        grid_sentence("lxbc2a")


def test_linear_scores_equal_the_obvious_computation():
    from dynmodel.landmarks.formats import load_grid_landmarks

    lm = load_grid_landmarks()
    from dynmodel.datasets import trajectories_dataset

    traj = trajectories_dataset({n: lm["landmarks"].sel(sequence=n).values[:, :, 0] for n in lm.sequence.values},
                                fps=25.0)
    aligned = align_to_common_time_base(traj, method="linear")
    b = word_boundaries()
    err = boundary_errors(aligned, b)
    # equal lengths (75 frames): linear stretching is the identity, so the error is |b_a - b_b|
    for a, c in (("lbbc2a", "swiz3n"), ("bbaf2n", "sbia1a")):
        assert float(err.sel(sequence=a, peer=c)) == pytest.approx(np.abs(b[a] - b[c]).mean())
    assert float(err.mean()) == pytest.approx(LINEAR_ERROR, abs=0.005)
    assert map_boundaries(aligned, "lbbc2a", "swiz3n", [10.0]).tolist() == [10.0]


@pytest.mark.slow
def test_default_pipeline_beats_linear_on_real_speech():
    """The README pipeline with no tuning flags, scored on the committed word boundaries."""
    from dynmodel.landmarks.formats import load_grid_landmarks

    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    trajectories = dm.project(dm.fit_face_models(landmarks, progress=False), landmarks, space="motion")
    aligned = dm.align(trajectories)
    linear = dm.align(trajectories, method="linear")
    err, lin = boundary_errors(aligned).values, boundary_errors(linear).values
    assert np.nanmean(err) <= DEFAULT_ERROR * 1.15, np.nanmean(err)
    assert np.nanmean(lin) == pytest.approx(LINEAR_ERROR, abs=0.01)
    # clip bootstrap of the paired per-clip difference excludes zero
    n = len(err)
    per_clip = lambda e: np.array([np.nanmean(np.r_[e[c], e[:, c]]) for c in range(n)])  # noqa: E731
    d = per_clip(err) - per_clip(lin)
    draws = np.random.default_rng(0).integers(0, n, size=(2000, n))
    assert np.percentile(d[draws].mean(axis=1), 97.5) < 0
    assert "audio" in aligned.attrs["features"] and aligned.attrs["step_pattern"] == "symmetric1"
    assert aligned.attrs["frozen_fraction_raw_path"] <= 0.10  # the averaged correspondence (0.010 published)
    assert aligned.attrs["frozen_fraction_time_map"] == 0.0
    assert aligned.attrs["consensus"].startswith("time maps averaged")
    # the same through dm.transfer_timing (a's movement on b's timing), the stimulus path: of the 70
    # pairs whose timing differs by > 3 frames, 71 % of the difference is carried and none ends worse
    # than stretching (benchmarks/bench_transfer.py)
    b, names = word_boundaries(), [str(s) for s in aligned.sequence.values]
    got, far = [], lin > 3.0
    for i, a in enumerate(names):
        for j, c in enumerate(names):
            if i != j:
                out = dm.transfer_timing(aligned, content=a, timing=c)
                tau = out["time_map"].values[0, : int(out["n_frames"].values[0])]
                got.append(np.abs(np.interp(b[a], tau, np.arange(tau.size)) - b[c]).mean())
    got = np.array(got)
    off = ~np.eye(len(names), dtype=bool)
    np.testing.assert_allclose(got, err[off], atol=0.05)  # the transfer is the alignment, frame for frame
    assert 1 - got[far[off]].mean() / lin[off][far[off]].mean() >= 0.71 / 1.1
    assert (got[far[off]] > lin[off][far[off]]).mean() <= 0.03


def _per_clip(e):
    n = len(e)
    return np.array([np.nanmean(np.r_[e[c, np.arange(n) != c], e[np.arange(n) != c, c]]) for c in range(n)])


@pytest.mark.slow
def test_default_is_selected_from_the_declared_grid_with_a_held_out_error_below_the_goal():
    """Nested leave-one-clip-out over the grid declared in bench_word_timing.py (audio balance 0, 0.25,
    0.5, 0.75, 1 x Savitzky-Golay 0, 5, 9; consensus routes): for each clip the setting best on the
    other ten is scored on the pairs with that clip. The mean is the held-out error of the default's
    selection (goal of issue 11: <= 2.5 frames), and the default is the setting most folds choose."""
    from dynmodel.alignment.audio import audio_trajectories
    from dynmodel.landmarks.formats import load_grid_landmarks

    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    trajectories = dm.project(dm.fit_face_models(landmarks, progress=False), landmarks, space="motion")
    audio = audio_trajectories(trajectories)
    errors = {}
    for balance in (0.0, 0.25, 0.5, 0.75, 1.0):
        features = {0.0: "face", 1.0: "audio"}.get(balance, "audio+face")
        for smoothing in (0, 5, 9):
            aligned = dm.align(trajectories, features=features, audio_balance=balance, smoothing=smoothing, audio=audio)
            errors[(balance, smoothing)] = boundary_errors(aligned).values
    n = 11
    held, chosen = np.empty(n), []
    for c in range(n):
        keep = np.arange(n) != c
        best = min(errors, key=lambda k: (np.nanmean(errors[k][np.ix_(keep, keep)]), k))
        chosen.append(best)
        held[c] = _per_clip(errors[best])[c]
    assert held.mean() <= 2.5 and held.mean() <= HELD_OUT_ERROR * 1.15, held.mean()
    linear = _per_clip(boundary_errors(dm.align(trajectories, method="linear")).values)
    d = held - linear
    draws = np.random.default_rng(0).integers(0, n, size=(2000, n))
    assert np.percentile(d[draws].mean(axis=1), 97.5) < 0
    most = max(set(chosen), key=chosen.count)
    assert most == (PIPELINE_DEFAULTS["audio_balance"], PIPELINE_DEFAULTS["smoothing"]), chosen


def test_graph_built_with_other_settings_is_refused():
    from dynmodel.alignment.graph import alignment_graph, sequences_from_dataset
    from dynmodel.alignment.synthetic import synthetic_family

    fam = synthetic_family(n_sequences=3, n_frames=30, seed=0)
    seqs, _ = sequences_from_dataset(fam.trajectories)
    g = alignment_graph(seqs, weights="auto", step_pattern="symmetric2")
    with pytest.raises(ValueError, match="step_pattern: graph 'symmetric2', asked 'symmetric1'"):
        align_to_common_time_base(fam.trajectories, graph=g)
    g1 = alignment_graph(seqs, weights="auto")
    out = align_to_common_time_base(fam.trajectories, graph=g1)
    assert out.attrs["step_pattern"] == "symmetric1" and out.attrs["metric"] == "sqeuclidean"
    built = align_to_common_time_base(fam.trajectories, smoothing=5)
    g2 = alignment_graph(seqs, weights="auto")
    g2.parameters["features"] = "face"
    with pytest.raises(ValueError, match="features"):
        align_to_common_time_base(fam.trajectories, graph=g2, smoothing=5)
    assert "Savitzky-Golay" in built.attrs["features"]


def test_default_without_audio_warns_and_says_so():
    from dynmodel.alignment.synthetic import synthetic_family
    from dynmodel.exceptions import AudioUnavailableWarning

    fam = synthetic_family(n_sequences=3, n_frames=30, seed=0)
    with pytest.warns(AudioUnavailableWarning, match="aligned on the face alone"):
        out = dm.align(fam.trajectories)
    assert "AudioUnavailableWarning" in out.attrs["dynmodel_warnings"]
    assert out.attrs["features"].startswith("face")
    with pytest.raises(ValueError, match="needs each sequence's audio track"):
        dm.align(fam.trajectories, features="audio+face")


@pytest.mark.slow
def test_forced_alignment_reproduces_the_committed_boundaries(tmp_path):
    """benchmarks/word_boundaries.py (PocketSphinx, the bench extra) writes the committed CSV again."""
    pytest.importorskip("pocketsphinx")
    import importlib.util

    import pandas as pd

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "word_boundaries.py"
    spec = importlib.util.spec_from_file_location("word_boundaries", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["-o", str(tmp_path / "wb.csv")])
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "wb.csv"), word_table())


def test_a_graph_built_outside_align_is_used_with_its_own_settings():
    from dynmodel.alignment.graph import alignment_graph, sequences_from_dataset
    from dynmodel.alignment.synthetic import synthetic_family

    fam = synthetic_family(n_sequences=3, n_frames=30, seed=0)
    g = alignment_graph(sequences_from_dataset(fam.trajectories)[0], weights="auto")
    out = dm.align(fam.trajectories, graph=g)  # no audio asked for, none claimed
    assert out.attrs["features"] == "face" and out.attrs["smoothing"] == 0
    with pytest.raises(ValueError, match="features: graph 'face'"):
        dm.align(fam.trajectories, graph=g, smoothing=9)
