"""The common time base at corpus scale (issue #17): the engine computes costs for all pairs but
paths only for the edges a warp uses, and every sequence's share of the automatic weights once.
The result must be the one the engine gave before, bit for bit (reference file written by
``_make_scale_reference.py`` on the commit before the rewrite)."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.alignment import weights as W
from dynmodel.alignment.common import align_to_common_time_base
from dynmodel.alignment.dtw import dtw
from dynmodel.alignment.graph import AlignmentGraph, alignment_graph
from dynmodel.datasets import trajectories_dataset
from dynmodel.schema import validate

from ._make_scale_reference import OUT, SETTINGS, digest


def _reference(key):
    ref = np.load(OUT)
    names = [str(v) for v in ref[f"{key}_names"]]
    splits = np.cumsum(ref[f"{key}_lengths"])[:-1]
    seqs = dict(zip(names, np.split(ref[f"{key}_inputs"].astype(np.float64), splits)))
    return ref, trajectories_dataset(seqs, fps=25.0)


@pytest.mark.parametrize("key", ["grid", "synthetic"])
def test_common_time_base_identical_to_the_engine_before(key):
    ref, ds = _reference(key)
    aligned = align_to_common_time_base(ds, **SETTINGS)
    assert aligned.attrs["reference"] == str(ref[f"{key}_reference"])
    assert aligned["path"].values.astype(str).tolist() == ref[f"{key}_path"].tolist()
    for var in ("time_map", "raw_time_map", "cost"):
        np.testing.assert_array_equal(aligned[var].values, ref[f"{key}_{var}"], err_msg=var)
    assert digest(aligned["edge_cost"].values) == str(ref[f"{key}_edge_cost_sha256"])
    assert digest(aligned["trajectory"].values) == str(ref[f"{key}_trajectory_sha256"])


def test_graph_holds_paths_only_for_the_tree_edges():
    _, ds = _reference("synthetic")
    sub = ds.isel(sequence=slice(0, 40))
    g = alignment_graph(sub, weights="auto", step_pattern="symmetric1")
    assert len(g.results) == 0
    aligned = align_to_common_time_base(sub, graph=g, **{k: v for k, v in SETTINGS.items()})
    n_edges = sum(p.count("→") for p in aligned["path"].values)
    assert 0 < len(g.results) <= 39 <= n_edges  # one path per tree edge, however many warps use it
    i, j = next(iter(g.results))
    direct = dtw(g.results._arrays[i], g.results._arrays[j], weights="auto", step_pattern="symmetric1")
    np.testing.assert_array_equal(g.results[i, j].path, direct.path)
    assert g.results[i, j].cost == direct.cost == g.cost[i, j]


@pytest.mark.parametrize("method", ["permutation", "expectation"])
@pytest.mark.parametrize("seed", [0, 11])
@pytest.mark.parametrize("metric", ["sqeuclidean", "euclidean"])
def test_pair_weights_equal_the_per_pair_estimator(method, seed, metric):
    rng = np.random.default_rng(seed)
    signals = [np.cumsum(rng.normal(size=(int(n), 3)), axis=0) for n in rng.integers(5, 12, size=9)]
    pairs = [(a, b) for a in range(9) for b in range(9) if a != b]
    got = W.pair_weights(signals, pairs, method=method, seed=seed, metric=metric)
    want = np.array([W.automatic_weights(signals[a], signals[b], method=method, seed=seed, metric=metric)
                     for a, b in pairs])
    np.testing.assert_array_equal(got, want)


def test_pair_weights_with_a_generator_seed_runs_on_pair_by_pair():
    rng = np.random.default_rng(3)
    signals = [np.cumsum(rng.normal(size=(20, 2)), axis=0) for _ in range(4)]
    pairs = [(0, 1), (0, 2), (1, 3)]
    got = W.pair_weights(signals, pairs, seed=np.random.default_rng(5))
    g = np.random.default_rng(5)
    want = [W.automatic_weights(signals[a], signals[b], seed=g) for a, b in pairs]
    np.testing.assert_array_equal(got, want)


def test_pair_weights_names_a_constant_sequence():
    signals = [np.cos(0.7 * np.arange(10.0)), np.ones(10), np.sin(np.arange(10.0))]
    with pytest.raises(ValueError, match="'flat' is constant"):
        W.pair_weights(signals, [(0, 1)], names=["cos", "flat", "sin"])


def test_sparse_graph_edges_are_the_complete_graphs_and_paths_go_through_them():
    from dynmodel.alignment.sparse import nearest_neighbour_pairs, sparse_alignment_graph

    _, ds = _reference("synthetic")
    sub = ds.isel(sequence=slice(0, 60))
    full = alignment_graph(sub, weights="auto", step_pattern="symmetric1")
    g = sparse_alignment_graph(sub, n_neighbors=6, n_hubs=0)
    pairs = g.parameters["sparse"]["pairs"]
    assert 60 * 6 // 2 <= len(pairs) < 60 * 59 // 2 / 4
    assert g.is_sparse and g.cost.nnz == 2 * len(pairs)  # no n x n matrix: the edges only
    cost = g.dense_cost()
    edge = np.isfinite(cost)
    np.testing.assert_array_equal(cost[edge], full.cost[edge])  # exact DTW on the candidates
    assert edge[pairs[:, 0], pairs[:, 1]].all() and edge.sum() == 60 + 2 * len(pairs)
    aligned = align_to_common_time_base(sub, graph=g)
    for text in aligned["path"].values:  # every hop is a candidate edge
        hops = [g.index(v) for v in text.split(" → ")]
        assert all(edge[a, b] for a, b in zip(hops[:-1], hops[1:]))
    # the same graph with its cost as a dense matrix (inf off the edges) gives the same time base
    dense = AlignmentGraph(g.names, g.lengths, cost, g.results, g.normalized, g.parameters)
    on_dense = align_to_common_time_base(sub, graph=dense)
    assert on_dense.attrs["reference"] == aligned.attrs["reference"]
    for var in ("path", "time_map", "raw_time_map", "cost"):
        np.testing.assert_array_equal(aligned[var].values, on_dense[var].values, err_msg=var)
    # the edge list in the output: one entry per candidate edge, naming its two sequences
    assert "edge_cost" not in aligned and aligned.sizes["edge"] == len(pairs)
    i = [g.index(v) for v in aligned["edge_sequence"].values]
    j = [g.index(v) for v in aligned["edge_peer"].values]
    np.testing.assert_array_equal(aligned["sparse_edge_cost"].values, full.cost[i, j])
    validate(aligned, "aligned")
    from dynmodel.report.figures.timebase import graph_paths_figure

    with pytest.raises(ValueError, match="sparse graph"):  # the figure of a complete graph says so
        graph_paths_figure(aligned)


def test_nearest_neighbour_pairs_against_a_slow_obvious_search():
    from dynmodel.alignment import timemap as tm
    from dynmodel.alignment.sparse import nearest_neighbour_pairs

    rng = np.random.default_rng(6)
    seqs = [np.cumsum(rng.normal(size=(int(n), 2)), axis=0) for n in rng.integers(20, 40, size=25)]
    got = {tuple(p) for p in nearest_neighbour_pairs(seqs, n_neighbors=3, n_frames=8, block=7).tolist()}
    x = [tm.resample(s, tm.linear_time_map(8, len(s))).ravel() for s in seqs]
    want = set()
    for i in range(25):
        d = [((x[i] - x[j]) ** 2).sum() if j != i else np.inf for j in range(25)]
        want |= {tuple(sorted((i, int(j)))) for j in np.argsort(d)[:3]}
    assert want <= got and len(got - want) <= 2  # plus at most the pairs that join pieces


def test_nearest_neighbour_pairs_join_separate_clusters():
    from dynmodel.alignment.sparse import nearest_neighbour_pairs

    t = np.linspace(0, 1, 20)[:, None]
    seqs = [np.sin(6 * t) + 0.01 * k for k in range(4)] + [100 + np.cos(5 * t) + 0.01 * k for k in range(4)]
    pairs = nearest_neighbour_pairs(seqs, n_neighbors=2)
    across = [(a, b) for a, b in pairs.tolist() if (a < 4) != (b < 4)]
    assert len(across) == 1


def test_hubs_join_every_sequence_to_the_proxy_medoids():
    from dynmodel.alignment import timemap as tm
    from dynmodel.alignment.sparse import nearest_neighbour_pairs

    rng = np.random.default_rng(9)
    seqs = [np.cumsum(rng.normal(size=(int(n), 2)), axis=0) for n in rng.integers(20, 40, size=25)]
    knn = {tuple(p) for p in nearest_neighbour_pairs(seqs, n_neighbors=3, n_frames=8).tolist()}
    got = {tuple(p) for p in nearest_neighbour_pairs(seqs, n_neighbors=3, n_frames=8, n_hubs=2, block=6).tolist()}
    x = np.array([tm.resample(s, tm.linear_time_map(8, len(s))).ravel() for s in seqs])
    sums = [sum(((x[i] - x[j]) ** 2).sum() for j in range(25)) for i in range(25)]  # slow and obvious
    hubs = np.argsort(sums)[:2]
    star = {tuple(sorted((int(h), i))) for h in hubs for i in range(25) if i != h}
    assert got == knn | star


def test_sparse_graph_with_hubs_finds_the_complete_graphs_time_base():
    # measured on these 120 sequences: without hubs 80 % of the tree paths differ from the complete
    # graph's and the time maps by 0.43 frame on average; with 10 hubs 15 % and 0.076 frame
    from dynmodel.alignment.sparse import sparse_alignment_graph

    _, ds = _reference("synthetic")
    sub = ds.isel(sequence=slice(0, 120))
    full = align_to_common_time_base(sub, **SETTINGS)
    for hubs, most_paths, most_frames in ((0, 1.0, 1.0), (10, 0.23, 0.11)):
        g = sparse_alignment_graph(sub, n_neighbors=5, n_hubs=hubs)
        assert len(g.parameters["sparse"]["pairs"]) < 120 * 119 // 2 / 4
        sparse = align_to_common_time_base(sub, graph=g, **SETTINGS)
        assert sparse.attrs["reference"] == full.attrs["reference"]
        paths = (sparse["path"].values != full["path"].values).mean()
        frames = np.abs(sparse["time_map"].values - full["time_map"].values).mean()
        if hubs:
            assert paths < most_paths and frames < most_frames
        else:
            assert paths > 0.5 and frames > 0.3  # what the hubs are for


def test_pruned_sparse_medoid_is_the_argmin_of_all_distance_sums():
    from dynmodel.alignment.graph import _distance_sums, _sparse_cost_matrix, _sparse_medoid

    rng = np.random.default_rng(11)
    for n, k, hubs in ((200, 4, 0), (400, 6, 3), (150, 3, 1)):
        x = rng.normal(size=(n, 4))
        d = ((x[:, None] - x[None]) ** 2).sum(-1)
        np.fill_diagonal(d, np.inf)
        near = np.argsort(d, axis=1)[:, :k]
        pairs = [np.column_stack([np.repeat(np.arange(n), k), near.ravel()])]
        pairs += [np.column_stack([np.delete(np.arange(n), h), np.full(n - 1, h)]) for h in range(hubs)]
        pairs = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
        costs = np.round(d[pairs[:, 0], pairs[:, 1]], 1)  # rounded: ties between sums
        cost = _sparse_cost_matrix(n, pairs, costs)
        assert _sparse_medoid(cost, block=16) == int(np.argmin(_distance_sums(cost)))
    # two pieces: every sum is infinite, the first sequence wins as argmin's first
    cost = _sparse_cost_matrix(4, np.array([[0, 1], [2, 3]]), np.array([1.0, 2.0]))
    assert _sparse_medoid(cost) == int(np.argmin(_distance_sums(cost))) == 0
