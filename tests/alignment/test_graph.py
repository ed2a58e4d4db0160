"""Graph-based DTW: shortest paths against brute force, composition against the truth."""

import itertools

import numpy as np
import pytest

from dynmodel.alignment import graph as G
from dynmodel.alignment import timemap as tm
from dynmodel.alignment.dtw import dtw
from dynmodel.alignment.synthetic import synthetic_family


def _graph_with_costs(cost):
    """An AlignmentGraph over given edge costs (no alignments: for the path logic only)."""
    n = len(cost)
    return G.AlignmentGraph([f"s{k + 1}" for k in range(n)], [10] * n, np.asarray(cost, float), {})


def _brute_force(cost, s, t):
    """Cheapest simple path from s to t by enumerating every one; ties go to fewer hops."""
    n = len(cost)
    best = (cost[s][t], 1, [s, t])
    others = [k for k in range(n) if k not in (s, t)]
    for r in range(1, len(others) + 1):
        for middle in itertools.permutations(others, r):
            chain = [s, *middle, t]
            c = sum(cost[a][b] for a, b in zip(chain[:-1], chain[1:]))
            if c < best[0] * (1 - 1e-12):
                best = (c, len(chain) - 1, chain)
    return best


@pytest.mark.parametrize("via_cost, expect", [(4.0, ["s3", "s2", "s1"]),  # 4 + 4 < 10: via s2
                                              (6.0, ["s3", "s1"]),        # 6 + 6 > 10: direct
                                              (5.0, ["s3", "s1"]),        # 5 + 5 = 10: a tie, direct
                                              (5 * (1 - 1e-14), ["s3", "s1"])])  # rounding: direct
def test_intermediate_is_taken_when_and_only_when_cheaper(via_cost, expect):
    cost = [[0, via_cost, 10], [via_cost, 0, via_cost], [10, via_cost, 0]]
    g = _graph_with_costs(cost)
    assert G.shortest_path(g, "s3", "s1") == expect
    tree = G.shortest_path_tree(g, "s1")
    assert tree["s3"][0] == expect
    assert tree["s3"][1] == pytest.approx(min(10.0, 2 * via_cost))
    assert tree["s1"] == (["s1"], 0.0)


def test_shortest_paths_match_brute_force_on_random_graphs():
    rng = np.random.default_rng(11)
    for _ in range(20):
        n = 5
        c = rng.uniform(0.1, 10, size=(n, n)) ** 2
        c = np.triu(c, 1) + np.triu(c, 1).T
        g = _graph_with_costs(c)
        for s, t in itertools.permutations(range(n), 2):
            want_cost, _, want_chain = _brute_force(c, s, t)
            tree = G.shortest_path_tree(g, f"s{t + 1}")
            chain, cost = tree[f"s{s + 1}"]
            assert cost == pytest.approx(want_cost)
            assert chain == [f"s{k + 1}" for k in want_chain]
        # the medoid minimises the sum of shortest-path distances (brute force)
        sums = [sum(_brute_force(c, s, t)[0] for t in range(n) if t != s) for s in range(n)]
        assert G.medoid(g) == f"s{int(np.argmin(sums)) + 1}"


def test_zero_cost_edges_are_edges():
    g = _graph_with_costs([[0, 0, 5], [0, 0, 0], [5, 0, 0]])
    assert G.shortest_path(g, "s3", "s1") == ["s3", "s2", "s1"]


def test_real_alignments_take_the_amplitude_continuum():
    """With the squared Euclidean cost, a sequence of intermediate amplitude is a cheaper bridge."""
    t = np.linspace(0, 1, 40)[:, None]
    seqs = {"a": np.sin(6 * t), "b": 2 * np.sin(6 * t**1.3), "c": 4 * np.sin(6 * t**1.6)}
    g = G.alignment_graph(seqs, weights=(1, 0, 0))
    assert G.path_text(G.shortest_path(g, "c", "a")) == "c → b → a"
    assert g.cost[0, 2] > g.cost[0, 1] + g.cost[1, 2]
    # a far-away third sequence is not used
    seqs["b"] = -3 * np.sin(6 * t**1.3)
    g = G.alignment_graph(seqs, weights=(1, 0, 0))
    assert G.shortest_path(g, "c", "a") == ["c", "a"]


def test_edges_are_the_pairwise_dtw():
    rng = np.random.default_rng(0)
    seqs = {f"x{k}": np.cumsum(rng.normal(size=(20 + 3 * k, 2)), axis=0) for k in range(3)}
    g = G.alignment_graph(seqs, weights=(1, 1, 0), step_pattern="symmetric2")
    res = dtw(seqs["x0"], seqs["x2"], weights=(1, 1, 0), step_pattern="symmetric2")
    assert g.cost[0, 2] == pytest.approx(res.cost) and g.cost[2, 0] == g.cost[0, 2]
    # the edge in both directions: one map is the other's correspondence seen from the other side
    h20, raw20 = g.edge("x2", "x0", smooth=False)  # x0's frame at each frame of x2
    np.testing.assert_allclose(raw20, tm.raw_time_map(res.path, reference_axis=1))
    h02, _ = g.edge("x0", "x2", smooth=False)
    assert len(h20) == 26 and len(h02) == 20
    gn = G.alignment_graph(seqs, weights=(1, 1, 0), normalized=True, step_pattern="symmetric2")
    assert gn.cost[0, 2] == pytest.approx(res.cost / (20 + 26))
    da = g.to_dataarray()
    assert da.dims == ("sequence", "peer") and float(da.sel(sequence="x2", peer="x0")) == g.cost[2, 0]


def test_composition_equals_the_direct_map_on_exactly_warped_data():
    fam = synthetic_family(n_sequences=3, n_frames=50, gain_spread=0.0, offset_spread=0.0, drift=0.0,
                           noise=0.0, seed=3)
    g = G.alignment_graph(fam.trajectories, weights=(1, 0, 0))
    truth = fam.true_time_map("s1", "s3")
    composed = G.warp_along_path(g, ["s3", "s2", "s1"])
    direct = G.warp_along_path(g, ["s3", "s1"])
    assert (np.diff(composed.time_map) > 0).all()
    assert composed.cost == pytest.approx(g.cost[2, 1] + g.cost[1, 0])
    assert np.abs(composed.time_map - direct.time_map).mean() < 0.5
    assert np.abs(composed.time_map - truth).mean() < 0.5
    assert np.abs(direct.time_map - truth).mean() < 0.5
    # the exact maps compose exactly (up to interpolation between frames)
    np.testing.assert_allclose(tm.compose(fam.true_time_map("s1", "s2"), fam.true_time_map("s2", "s3")),
                               truth, atol=0.05)


def test_frozen_fraction_along_a_path_comes_from_the_raw_maps():
    t = np.linspace(0, 1, 30)[:, None]
    seqs = {"a": np.sin(6 * t), "b": np.sin(6 * t**2)}
    g = G.alignment_graph(seqs, weights=(1, 0, 0))
    w = G.warp_along_path(g, ["b", "a"])
    assert w.frozen_fraction == tm.frozen_fraction(g.edge("a", "b")[1]) > 0
    assert tm.frozen_fraction(w.time_map) == 0
    assert G.warp_along_path(g, ["a"]).frozen_fraction == 0


def test_sparse_graph_and_errors():
    t = np.linspace(0, 1, 20)[:, None]
    seqs = {"a": t, "b": t**2, "c": t**3}
    g = G.alignment_graph(seqs, weights=(1, 0, 0), pairs=[("a", "b")])
    assert np.isinf(g.cost[0, 2])
    with pytest.raises(ValueError, match="not connected"):
        G.shortest_path(g, "c", "a")
    with pytest.raises(ValueError, match="not aligned"):
        g.edge("a", "c")
    with pytest.raises(ValueError, match="no sequence"):
        G.shortest_path(g, "z", "a")
    with pytest.raises(ValueError, match="Invalid pair"):
        G.alignment_graph(seqs, pairs=[("a", "q")])
    with pytest.raises(ValueError, match="NaN"):
        G.alignment_graph({"a": t, "b": np.r_[t[:-1], [[np.nan]]]})
    with pytest.raises(TypeError, match="at least two"):
        G.alignment_graph({"a": t})
    with pytest.raises(ValueError, match="normalised"):
        G.alignment_graph(seqs, weights=(1, 0, 0), normalized=True, step_pattern="symmetric1")


def test_missing_frames_of_a_dataset_are_filled():
    from dynmodel.datasets import trajectories_dataset

    x = np.linspace(0, 1, 10)[:, None] * [1.0, 2.0]
    y = x.copy()
    y[4] = np.nan
    seqs, filled = G.sequences_from_dataset(trajectories_dataset({"x": x, "y": y}, fps=25.0))
    assert filled == 1
    np.testing.assert_allclose(seqs["y"], x)


def test_pairs_without_a_path_get_no_edge_and_paths_go_around():
    """symmetricP1 cannot join a 25-frame and a 70-frame sequence: the 45-frame one bridges them."""
    seqs = {f"n{n}": np.sin(np.linspace(0, 3, n))[:, None] for n in (25, 45, 70)}
    g = G.alignment_graph(seqs, weights=(1, 0, 0), step_pattern="symmetricP1")
    assert g.parameters["unaligned_pairs"] == [("n25", "n70")]
    assert np.isinf(g.cost[0, 2]) and np.isfinite(g.cost[0, 1]) and np.isfinite(g.cost[1, 2])
    assert G.shortest_path(g, "n25", "n70") == ["n25", "n45", "n70"]
    w = G.warp_along_path(g, ["n25", "n45", "n70"])
    assert len(w.time_map) == 70 and w.time_map[-1] == 24
    with pytest.raises(ValueError, match="not aligned"):
        G.warp_along_path(g, ["n25", "n70"])


@pytest.mark.parametrize("density", [1.0, 0.3])
def test_numba_dijkstra_kernels_are_scipys_distances_bit_for_bit(density):
    """The medoid's kernels (dense, CSR, and CSR with the pruning bound) against scipy's dijkstra."""
    from scipy.sparse.csgraph import dijkstra

    from dynmodel.alignment import _shortest_paths as SP

    rng = np.random.default_rng(3)
    n = 40
    cost = rng.gamma(2.0, 1.0, (n, n))
    cost = np.triu(cost, 1) + np.triu(cost, 1).T
    off = np.triu(rng.random((n, n)) > density, 1)
    cost[off | off.T] = np.inf
    np.fill_diagonal(cost, 0.0)
    want = dijkstra(np.where(np.isfinite(cost), cost, 0.0), directed=False)
    sources = np.arange(n, dtype=np.int64)
    dense, sparse, bounded = (np.empty((n, n)) for _ in range(3))
    SP.dense_distances(cost, sources, dense)
    indptr, indices, data = G._csr(cost)
    SP.sparse_distances(indptr, indices, data, sources, sparse)
    complete, best = np.empty(n, np.bool_), np.full(1, np.inf)
    SP.sparse_distances_bounded(indptr, indices, data, sources, bounded, complete, best, 1.0)
    assert np.array_equal(dense, want) and np.array_equal(sparse, want)
    # pruned rows stop early; the complete ones are exact and the smallest sum is among them
    assert np.array_equal(bounded[complete], want[complete])
    assert want.sum(axis=1).argmin() in np.flatnonzero(complete)
