"""All-pairs DTW (parallel kernel and thread pool) and the labelled layer over datasets."""

from __future__ import annotations

import dtw as dtw_python
import numpy as np
import pytest
import xarray as xr

from dynmodel import _dims as D
from dynmodel import datasets, schema
from dynmodel.alignment import align_trajectories, pairwise_cost_matrix
from dynmodel.alignment.dtw import dtw
from dynmodel.alignment.labelled import path_local_costs
from dynmodel.alignment.pairwise import pairwise_alignments, pairwise_costs

from ._reference_dtw import local_matrix


def family(rng, lengths=(30, 41, 36, 30, 52, 44), d=3):
    return [np.cumsum(rng.normal(size=(n, d)), axis=0) for n in lengths]


SETTINGS = [
    {},
    {"weights": "auto"},
    {"weights": "auto", "weights_method": "expectation", "metric": "euclidean"},
    {"weights": (1.0, 2.0, 0.0), "step_pattern": "symmetric1", "window": "itakura"},
    {"weights": (0.5, 0.0, 3.0), "step_pattern": "symmetricP1"},
    {"window": "sakoechiba", "window_size": 25, "metric": "euclidean"},
]


@pytest.mark.parametrize("kw", SETTINGS)
def test_pairwise_costs_equal_each_pair_aligned_alone(rng, kw):
    seqs = family(rng)
    c = pairwise_costs(seqs, **kw)
    np.testing.assert_array_equal(c, pairwise_costs(seqs, n_jobs=1, **kw))  # threads change nothing
    assert c.shape == (6, 6)
    np.testing.assert_array_equal(c, c.T)
    np.testing.assert_array_equal(np.diag(c), 0.0)
    for i in range(6):
        for j in range(i + 1, 6):
            assert c[i, j] == dtw(seqs[i], seqs[j], return_path=False, **kw).cost


@pytest.mark.parametrize("kw", SETTINGS)
def test_pairwise_alignments_equal_each_pair_aligned_alone(rng, kw):
    seqs = family(rng)
    res = pairwise_alignments(seqs, **kw)
    assert sorted(res) == [(i, j) for i in range(6) for j in range(i + 1, 6)]
    costs = pairwise_costs(seqs, **kw)
    for (i, j), r in res.items():
        alone = dtw(seqs[i], seqs[j], **kw)
        assert r.cost == alone.cost == costs[i, j]
        np.testing.assert_array_equal(r.path, alone.path)


def test_pairs_and_names(rng):
    seqs = dict(zip(["s1", "s2", "s3"], family(rng, (20, 25, 22))))
    res = pairwise_alignments(seqs, pairs=[(2, 0), (1, 2)], n_jobs=1)
    assert list(res) == [(2, 0), (1, 2)]
    assert res[2, 0].shape == (22, 20)
    with pytest.raises(ValueError, match="Invalid value for 'pairs'"):
        pairwise_alignments(seqs, pairs=[(0, 3)])


def test_normalized(rng):
    seqs = family(rng, (20, 30, 25))
    c = pairwise_costs(seqs, step_pattern="symmetric2")
    nc = pairwise_costs(seqs, normalized=True, step_pattern="symmetric2")
    assert nc[0, 1] == pytest.approx(c[0, 1] / 50)


def test_real_mouths_against_dtw_python(mouth_trajectories):
    names = list(mouth_trajectories)
    seqs = [mouth_trajectories[name][: 75 - 4 * k] for k, name in enumerate(names)]  # unequal lengths
    c = pairwise_costs(seqs, names=names, step_pattern="symmetric2")
    for i in range(4):
        for j in range(i + 1, 4):
            ref = dtw_python.dtw(seqs[i], seqs[j], dist_method="sqeuclidean", step_pattern="symmetric2")
            assert c[i, j] == pytest.approx(ref.distance, rel=1e-12)


@pytest.mark.parametrize("bad,match", [
    ({"s2": np.array([[0.0], [np.nan], [1.0]])}, "sequence 's2' has NaN or inf"),
    ({"s2": np.zeros((0, 1))}, "sequence 's2' is empty"),
    ({"s2": np.zeros((5, 2))}, "sequence 's2' has 2 features per frame"),
])
def test_bad_sequences_are_named(bad, match):
    seqs = {"s1": np.arange(5.0)[:, None], **bad, "s3": np.arange(6.0)[:, None]}
    with pytest.raises(ValueError, match=match):
        pairwise_costs(seqs)
    with pytest.raises(ValueError, match=match):
        pairwise_alignments(seqs)


def test_narrow_window_names_the_pair():
    seqs = {"s1": np.arange(5.0), "s2": np.arange(15.0), "s3": np.arange(6.0)}
    with pytest.raises(ValueError, match="sequences 's1' \\(5 frames\\) and 's2' \\(15 frames\\)"):
        pairwise_costs(seqs, window="sakoechiba", window_size=3)
    with pytest.raises(ValueError, match="no warping path.*'s1' \\(5 frames\\) and 's2' \\(15 frames\\)"):
        pairwise_costs(seqs, step_pattern="symmetricP1")


# ------------------------------------------------------------------ labelled layer

@pytest.fixture
def padded_dataset(rng):
    seqs = {"s1": np.cumsum(rng.normal(size=(30, 2)), 0), "s2": np.cumsum(rng.normal(size=(24, 2)), 0),
            "s3": np.cumsum(rng.normal(size=(27, 2)), 0)}
    return datasets.trajectories_dataset(seqs, fps=25.0), seqs


def test_align_trajectories_uses_the_valid_slice(padded_dataset):
    ds, seqs = padded_dataset
    assert ds.sizes[D.FRAME] == 30  # s2 and s3 are padded with NaN
    al = align_trajectories(ds, "s2", "s3", weights="auto", step_pattern="symmetric1")
    ref = dtw(seqs["s2"], seqs["s3"], weights="auto", step_pattern="symmetric1")
    assert schema.check(al, "alignment") == []
    assert al.attrs["cost"] == ref.cost
    np.testing.assert_array_equal(np.stack([al["source_frame"], al["target_frame"]], 1), ref.path)
    np.testing.assert_allclose(al["source_time"], ref.path[:, 0] / 25.0)
    assert (al.attrs["weight_signal"], al.attrs["weight_first_derivative"],
            al.attrs["weight_second_derivative"]) == ref.weights
    assert al.attrs["source"] == "s2" and al.attrs["method"] == "weighted derivative DTW (wddtw)"
    # symmetric1: the cost is the sum of the local costs along the path
    assert float(al["local_cost"].sum()) == pytest.approx(ref.cost, rel=1e-12)


def test_local_costs_along_the_path_match_the_reference(rng):
    x, y = rng.normal(size=(12, 2)), rng.normal(size=(10, 2))
    res = dtw(x, y, weights=(1.0, 0.4, 2.0), metric="euclidean")
    lm = local_matrix(x, y, (1.0, 0.4, 2.0), "euclidean")
    np.testing.assert_allclose(path_local_costs(x, y, res.path, res.weights, "euclidean"),
                               lm[res.path[:, 0], res.path[:, 1]], rtol=1e-12)


def test_modes_selection(padded_dataset):
    ds, seqs = padded_dataset
    al = align_trajectories(ds, "s1", "s2", modes=1)
    assert al.attrs["cost"] == dtw(seqs["s1"][:, 0], seqs["s2"][:, 0]).cost


def test_pairwise_cost_matrix(padded_dataset):
    ds, seqs = padded_dataset
    cm = pairwise_cost_matrix(ds, weights="auto")
    assert cm.dims == (D.SEQUENCE, D.PEER)
    assert cm[D.SEQUENCE].values.tolist() == ["s1", "s2", "s3"] == cm[D.PEER].values.tolist()
    np.testing.assert_array_equal(cm.values, pairwise_costs(list(seqs.values()), weights="auto"))
    assert float(cm.sel({D.SEQUENCE: "s1", D.PEER: "s3"})) == dtw(seqs["s1"], seqs["s3"], weights="auto").cost
    sub = pairwise_cost_matrix(ds, sequences=["s3", "s1"], normalized=True)
    assert sub.name == "normalized_cost" and sub.shape == (2, 2)


def test_peer_dim_is_the_graphs():
    from dynmodel.alignment import graph

    assert graph.PEER == D.PEER


def test_labelled_errors_name_the_sequence(padded_dataset):
    ds, _ = padded_dataset
    bad = ds.copy(deep=True)
    bad["trajectory"][1, 5, 0] = np.nan  # inside the valid slice of s2
    with pytest.raises(ValueError, match="sequence 's2' has NaN or inf values in 1 frame\\(s\\) \\(first at frame 5\\)"):
        align_trajectories(bad, "s1", "s2")
    with pytest.raises(ValueError, match="sequence 's2' has NaN"):
        pairwise_cost_matrix(bad)
    with pytest.raises(ValueError, match="no sequence 's9'"):
        align_trajectories(ds, "s1", "s9")
    with pytest.raises(ValueError, match="Invalid value for 'var'"):
        align_trajectories(ds, "s1", "s2", var="landmarks")
    with pytest.raises(ValueError, match="window too narrow.*'s1' \\(30 frames\\) and 's2' \\(24 frames\\)"):
        align_trajectories(ds, "s1", "s2", window="sakoechiba", window_size=2)
    empty = ds.copy(deep=True)
    empty[D.N_FRAMES][0] = 0
    with pytest.raises(ValueError, match="sequence 's1' is empty"):
        align_trajectories(empty, "s1", "s2")
    with pytest.raises(TypeError, match="'ds' must be a trajectories xarray.Dataset"):
        align_trajectories(xr.DataArray([1.0]), "s1", "s2")


def test_alignment_dataset_round_trips_through_the_store(padded_dataset, tmp_path):
    from dynmodel.io.store import open_dataset, save_dataset

    ds, _ = padded_dataset
    al = align_trajectories(ds, "s1", "s3", weights="auto", step_pattern="symmetric1")
    back = open_dataset(save_dataset(al, tmp_path / "al.nc", kind="alignment"), kind="alignment")
    xr.testing.assert_equal(back[["source_frame", "target_frame", "local_cost"]],
                                al[["source_frame", "target_frame", "local_cost"]])
    assert np.isnan(back.attrs["normalized_cost"]) and back.attrs["cost"] == al.attrs["cost"]
