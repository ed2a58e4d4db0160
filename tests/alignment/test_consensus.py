"""Consensus warps: the mean of the direct route and the routes through one other sequence."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.alignment import timemap as tm
from dynmodel.alignment.common import align_to_common_time_base
from dynmodel.alignment.consensus import consensus_pivots, consensus_warp
from dynmodel.alignment.graph import alignment_graph, sequences_from_dataset, warp_along_path
from dynmodel.alignment.synthetic import synthetic_family


@pytest.fixture(scope="module")
def family():
    fam = synthetic_family(n_sequences=6, n_frames=40, seed=3)
    seqs, _ = sequences_from_dataset(fam.trajectories)
    return fam, alignment_graph(seqs, weights="auto")


def test_consensus_is_the_mean_of_the_routes_composed_by_hand(family):
    _, g = family
    w = consensus_warp(g, "s4", "s1")
    routes = [["s4", "s1"]] + [["s4", r, "s1"] for r in w.pivots]
    assert sorted(w.pivots) == ["s2", "s3", "s5", "s6"] and w.routes == 5
    by_hand = [warp_along_path(g, p) for p in routes]
    np.testing.assert_allclose(w.time_map, np.mean([r.time_map for r in by_hand], axis=0), atol=1e-12)
    np.testing.assert_allclose(w.raw_time_map, np.mean([r.raw_time_map for r in by_hand], axis=0), atol=1e-12)
    assert w.frozen_fraction == tm.frozen_fraction(w.raw_time_map)
    assert w.route_frozen_fraction == pytest.approx(np.mean([r.frozen_fraction for r in by_hand]))
    assert np.all(np.diff(w.time_map) > 0) and w.time_map[0] == 0 and w.time_map[-1] == g.lengths[g.index("s4")] - 1


def test_no_pivots_is_the_direct_route_and_pivots_skip_missing_edges(family):
    fam, g = family
    direct = warp_along_path(g, ["s2", "s1"])
    np.testing.assert_array_equal(consensus_warp(g, "s2", "s1", n_pivots=0).time_map, direct.time_map)
    seqs, _ = sequences_from_dataset(fam.trajectories)
    sparse = alignment_graph(seqs, weights="auto", pairs=[("s2", "s1"), ("s2", "s3"), ("s3", "s1"), ("s4", "s1")])
    assert consensus_pivots(sparse, "s2", "s1") == ["s3"]  # s4 has no edge to s2
    assert consensus_pivots(g, "s2", "s1", n_pivots=2) == sorted(
        ["s3", "s4", "s5", "s6"], key=lambda r: (g.cost[g.index(r), g.index("s1")], r))[:2]


def test_align_records_consensus_and_refuses_it_without_a_graph(family):
    fam, _ = family
    out = align_to_common_time_base(fam.trajectories, reference="s1", consensus=True)
    plain = align_to_common_time_base(fam.trajectories, reference="s1")
    assert out.attrs["consensus"].startswith("time maps averaged") and plain.attrs["consensus"].startswith("none")
    assert 0.0 <= out.attrs["frozen_fraction_raw_path"] <= out.attrs["frozen_fraction_raw_routes"]
    expected = consensus_warp(alignment_graph(sequences_from_dataset(fam.trajectories)[0], weights="auto"), "s3", "s1")
    np.testing.assert_allclose(out["time_map"].sel(sequence="s3").values, expected.time_map, atol=1e-12)
    with pytest.raises(ValueError, match="needs method='gwddtw'"):
        align_to_common_time_base(fam.trajectories, method="wddtw", reference="s1", consensus=True)
