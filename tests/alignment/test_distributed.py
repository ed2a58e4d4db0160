"""All-pairs DTW on a real dask cluster (two worker processes on loopback) equals the local run.

The reference is :func:`dynmodel.alignment.pairwise.pairwise_costs` (itself tested against
dtw-python and a slow obvious DTW in test_pairwise.py / test_dtw.py): the cluster runs the same
kernel block by block, so the matrices must be equal bit for bit, not merely close.
"""

from __future__ import annotations

import dask
import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel import _dims as D
from dynmodel import data, datasets
from dynmodel.alignment import (alignment_graph_distributed, pairwise_cost_matrix, pairwise_costs,
                            pairwise_costs_distributed)
from dynmodel.alignment.common import align_to_common_time_base
from dynmodel.alignment.dtw import dtw
from dynmodel.alignment.graph import alignment_graph, shortest_path, warp_along_path
from dynmodel.io import store

pytestmark = pytest.mark.slow  # worker processes start in a few seconds

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    # compile (or load) the kernels here first, so that the two workers find them in numba's cache
    pairwise_costs([np.sin(np.arange(9.0)), np.cos(np.arange(8.0))], weights="auto")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None)
    c = distributed.Client(cluster, set_as_default=False)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def unequal():
    rng = np.random.default_rng(7)
    return [np.cumsum(rng.normal(size=(n, 3)), axis=0) for n in (22, 30, 24, 38, 25, 33, 26, 21)]


@pytest.fixture(scope="module")
def grid_mouths():
    """Mouth shape (20 lip points minus their centroid) of the eleven bundled GRID clips."""
    lm = np.load(data.grid_landmarks_path())
    out = {}
    for name in lm.files:
        mouth = lm[name][:, 48:68].astype(np.float64)
        x = (mouth - mouth.mean(axis=1, keepdims=True)).reshape(len(mouth), -1)
        ok = np.isfinite(x).all(axis=1)  # one clip has an undetected frame: drop it
        out[name] = x[ok]
    return out


SETTINGS = [
    dict(),
    dict(step_pattern="symmetric1", metric="euclidean"),
    dict(step_pattern="symmetricP1", weights=(1.0, 0.5, 0.25)),
    dict(weights="auto", seed=3),
    dict(weights="auto", weights_method="expectation", step_pattern="symmetric1"),
    dict(window="sakoechiba", window_size=25, normalized=True),
    dict(window="itakura", weights=(0.0, 1.0, 0.0)),
]


@pytest.mark.parametrize("kw", SETTINGS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
def test_equals_the_local_matrix_bit_for_bit(client, unequal, kw):
    local = pairwise_costs(unequal, **kw)
    for block_size in (3, 8):  # blocks that do not divide n, and one block for everything
        got = pairwise_costs_distributed(unequal, client, block_size=block_size, progress=False, **kw)
        np.testing.assert_array_equal(got, local)
    kw.pop("normalized", None)
    assert got[1, 6] == dtw(unequal[1], unequal[6], return_path=False, **kw).cost or "window" in kw


@pytest.mark.parametrize("weights", [(1.0, 0.0, 0.0), (1.0, 1.0, 0.5), "auto"])
def test_grid_mouths_fixed_and_automatic_weights(client, grid_mouths, weights):
    local = pairwise_costs(grid_mouths, weights=weights)
    got = pairwise_costs_distributed(grid_mouths, client, block_size=4, weights=weights, progress=False)
    np.testing.assert_array_equal(got, local)
    assert np.all(got[np.triu_indices(len(got), 1)] > 0)


def test_the_current_client_is_the_default(client, unequal):
    with client.as_current():
        got = pairwise_costs_distributed(unequal[:4], progress=False)
    np.testing.assert_array_equal(got, pairwise_costs(unequal[:4]))


def test_progress_bar_counts_blocks(client, unequal, capsys):
    pairwise_costs_distributed(unequal, client, block_size=3, progress=True)
    err = capsys.readouterr().err
    assert "DTW blocks" in err and "6/6" in err  # 3 row blocks: 3 diagonal + 3 off-diagonal


def _trajectories(rng, n=7):
    seqs = {f"s{k}": np.cumsum(rng.normal(size=(int(rng.integers(15, 40)), 4)), axis=0) for k in range(n)}
    return datasets.trajectories_dataset(seqs, fps=25.0)


def _fail_if_computed(*args, **kwargs):
    raise AssertionError("the client computed the lazy dataset")


def test_zarr_store_read_by_the_workers(client, tmp_path):
    ds = _trajectories(np.random.default_rng(1))
    path = store.save_dataset(ds, tmp_path / "x.zarr", kind="trajectories")
    local = pairwise_cost_matrix(store.open_dataset(path), weights="auto", modes=[1, 3])
    lazy = store.open_dataset(path, load=False)
    assert lazy["trajectory"].chunks is not None
    with dask.config.set(scheduler=_fail_if_computed):  # the client never reads the trajectories
        got = pairwise_costs_distributed(lazy, client, block_size=2, weights="auto", modes=[1, 3], progress=False)
    # (a path is opened with store.open_dataset, whose schema check reads the values once)
    by_path = pairwise_costs_distributed(str(path), client, block_size=3, weights="auto", modes=[1, 3],
                                         progress=False)
    xr.testing.assert_identical(got, local)
    xr.testing.assert_identical(by_path, local)
    names = ["s5", "s0", "s3"]
    sub = pairwise_costs_distributed(lazy, client, subset=names, block_size=1, normalized=True, progress=False)
    xr.testing.assert_identical(sub, pairwise_cost_matrix(ds, sequences=names, normalized=True))


def test_matrix_written_block_by_block_into_a_zarr_store(client, unequal, tmp_path):
    got = pairwise_costs_distributed(unequal, client, block_size=3, progress=False, out=tmp_path / "c.zarr")
    assert got.chunks is not None and got.dims == (D.SEQUENCE, D.PEER) and got.name == "cost"
    np.testing.assert_array_equal(got.values, pairwise_costs(unequal))
    assert got.encoding["chunks"] == (3, 3)
    ds = _trajectories(np.random.default_rng(8))
    path = store.save_dataset(ds, tmp_path / "t.zarr", kind="trajectories")
    lazy = store.open_dataset(path, load=False)
    got = pairwise_costs_distributed(lazy, client, block_size=2, normalized=True, progress=False,
                                     out=tmp_path / "n.zarr")
    xr.testing.assert_identical(got.load(), pairwise_cost_matrix(ds, normalized=True))
    with pytest.raises(ValueError, match="'out'.*'.zarr'"):
        pairwise_costs_distributed(unequal, client, out=tmp_path / "c.nc")
    bad = [x.copy() for x in unequal]
    bad[2][0, 0] = np.inf
    with pytest.raises(ValueError, match="sequence 'seq2'"):
        pairwise_costs_distributed(bad, client, names=[f"seq{k}" for k in range(8)], out=tmp_path / "bad.zarr")
    assert not (tmp_path / "bad.zarr").exists()
    with pytest.raises(ValueError, match="no warping path"):  # found by a worker, after the store was begun
        pairwise_costs_distributed([np.zeros(5), np.zeros(30), np.zeros(8)], client, step_pattern="symmetricP1",
                                   progress=False, out=tmp_path / "nopath.zarr")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.zarr", "n.zarr", "t.zarr"]  # no half-written store


def test_in_memory_dataset_labelled_as_pairwise_cost_matrix(client):
    ds = _trajectories(np.random.default_rng(2), n=5)
    got = pairwise_costs_distributed(ds, client, block_size=2, step_pattern="symmetric1", progress=False)
    xr.testing.assert_identical(got, pairwise_cost_matrix(ds, step_pattern="symmetric1"))
    assert got.dims == (D.SEQUENCE, D.PEER)


def test_graph_and_common_time_base_equal_the_local_ones(client, grid_mouths):
    names = ["lbbc2a", "lbax4n", "sbia1a", "pwij3p", "swiz3n"]
    ds = datasets.trajectories_dataset({k: grid_mouths[k] for k in names}, fps=25.0)
    g_local = alignment_graph(ds)
    g = alignment_graph_distributed(ds, client, block_size=2, progress=False)
    np.testing.assert_array_equal(g.cost, g_local.cost)
    assert len(g.results) == 0  # no path computed until a warp needs one
    w = warp_along_path(g, shortest_path(g, "swiz3n", "lbbc2a"))
    w_local = warp_along_path(g_local, shortest_path(g_local, "swiz3n", "lbbc2a"))
    np.testing.assert_array_equal(w.time_map, w_local.time_map)
    xr.testing.assert_identical(align_to_common_time_base(ds, graph=g), align_to_common_time_base(ds))


def test_graph_pairs_without_a_path_get_no_edge(client):
    rng = np.random.default_rng(4)
    seqs = {"short": rng.normal(size=(10, 2)), "mid": rng.normal(size=(18, 2)), "long": rng.normal(size=(40, 2))}
    kw = dict(weights=(1.0, 0.0, 0.0), step_pattern="symmetricP1")
    g_local = alignment_graph(seqs, **kw)
    g = alignment_graph_distributed(seqs, client, progress=False, **kw)
    np.testing.assert_array_equal(g.cost, g_local.cost)
    assert g.parameters["unaligned_pairs"] == g_local.parameters["unaligned_pairs"] != []
    kw = dict(weights=(1.0, 0.0, 0.0), step_pattern="symmetric2", window="sakoechiba", window_size=10)
    g = alignment_graph_distributed(seqs, client, progress=False, **kw)
    np.testing.assert_array_equal(g.cost, alignment_graph(seqs, **kw).cost)
    assert ("short", "long") in g.parameters["unaligned_pairs"]
    # a sparse graph: the given pairs only, in chunks of pairs, the same edges as the local graph
    pairs = [("short", "mid"), ("long", "mid")]
    g = alignment_graph_distributed(seqs, client, progress=False, pairs=pairs, **kw)
    np.testing.assert_array_equal(g.cost, alignment_graph(seqs, pairs=pairs, **kw).cost)
    assert np.isinf(g.cost[0, 2]) and g.parameters["unaligned_pairs"] == [("mid", "long")]


def test_sparse_graph_on_the_cluster_equals_the_local_one(client):
    from dynmodel.alignment.sparse import sparse_alignment_graph
    from dynmodel.alignment.synthetic import synthetic_family

    ds = synthetic_family(n_sequences=40, n_frames=30, seed=8).trajectories
    g_local = sparse_alignment_graph(ds, n_neighbors=4, n_hubs=2)
    g = sparse_alignment_graph(ds, n_neighbors=4, n_hubs=2, client=client, block_size=16)
    assert g.is_sparse and g_local.is_sparse and np.isinf(g.dense_cost()).any()
    np.testing.assert_array_equal(g.dense_cost(), g_local.dense_cost())
    xr.testing.assert_identical(align_to_common_time_base(ds, graph=g), align_to_common_time_base(ds, graph=g_local))


def test_no_client_says_how_to_start_one(unequal):
    with pytest.raises(ValueError, match=r"no current dask client.*LocalCluster"):
        pairwise_costs_distributed(unequal)
    with pytest.raises(TypeError, match="'client' must be a distributed.Client"):
        pairwise_costs_distributed(unequal, client="tcp://127.0.0.1:8786")


def test_nan_sequence_named_on_the_client(client, unequal):
    bad = {f"seq{k}": x for k, x in enumerate(unequal)}
    bad["seq4"] = bad["seq4"].copy()
    bad["seq4"][5, 1] = np.nan
    with pytest.raises(ValueError, match="sequence 'seq4' has NaN"):
        pairwise_costs_distributed(bad, client, progress=False)


def test_nan_sequence_named_by_the_worker_reading_the_store(client, tmp_path):
    ds = _trajectories(np.random.default_rng(5))
    traj = ds["trajectory"].values.copy()
    traj[4, 3, 0] = np.nan  # inside s4's frames: the schema allows it (valid is False there)
    ds["trajectory"] = (ds["trajectory"].dims, traj)
    ds[D.VALID] = ((D.SEQUENCE, D.FRAME), np.isfinite(traj).all(axis=2))
    path = store.save_dataset(ds, tmp_path / "nan.zarr", kind="trajectories")
    with pytest.raises(ValueError, match="sequence 's4' has NaN or inf values in 1 frame"):
        pairwise_costs_distributed(store.open_dataset(path, load=False), client, block_size=2, progress=False)


def test_bad_arguments(client, unequal, tmp_path):
    with pytest.raises(ValueError, match="'block_size'.*got 0"):
        pairwise_costs_distributed(unequal, client, block_size=0)
    with pytest.raises(ValueError, match="'seed'.*integer seed"):
        pairwise_costs_distributed(unequal, client, weights="auto", seed=np.random.default_rng(0))
    with pytest.raises(ValueError, match="'sequences'.*'.zarr'"):
        pairwise_costs_distributed(str(tmp_path / "x.nc"), client)
    ds = _trajectories(np.random.default_rng(6), n=3)
    with pytest.raises(ValueError, match="'subset'.*nope"):
        pairwise_costs_distributed(ds, client, subset=["s1", "nope"])
    with pytest.raises(ValueError, match="no warping path joins the corners of sequences 'sequence 0'"):
        pairwise_costs_distributed([np.zeros(5), np.zeros(30)], client, step_pattern="symmetricP1", progress=False)


@given(n=st.integers(1, 40), block_size=st.integers(1, 45))
@settings(max_examples=60, deadline=None)
def test_blocks_cover_every_pair_once(n, block_size):
    from dynmodel.alignment.distributed import _block_matrix, _block_pairs, _members, _spans

    spans = _spans(n, block_size)
    seen = []
    for k, rows in enumerate(spans):
        for cols in spans[k:]:
            members = np.array(_members(rows, cols))
            pairs = members[_block_pairs(rows, cols)]
            seen += [tuple(p) for p in pairs.tolist()]
            block = _block_matrix(rows, cols, np.arange(len(pairs), dtype=float) + 1)
            assert block.shape == (rows[1] - rows[0], cols[1] - cols[0])
    assert sorted(seen) == [(i, j) for i in range(n) for j in range(i + 1, n)]


def _read(path):
    from dynmodel.io.store import open_dataset

    return open_dataset(path, kind="aligned")


def test_zarr_corpus_through_the_cluster_to_a_zarr_store_block_by_block(client, tmp_path):
    from dynmodel.alignment.blockwise import align_to_zarr
    from dynmodel.alignment.sparse import sparse_alignment_graph
    from dynmodel.alignment.synthetic import synthetic_family
    from dynmodel.io.store import open_dataset, save_dataset

    ds = synthetic_family(n_sequences=30, n_frames=30, length_spread=0.2, seed=4).trajectories
    corpus = save_dataset(ds, tmp_path / "corpus.zarr", kind="trajectories")
    lazy = open_dataset(corpus, kind="trajectories", load=False)
    assert lazy["trajectory"].chunks is not None  # read from the store, not in memory
    g = sparse_alignment_graph(lazy, n_neighbors=4, n_hubs=3, client=client, block_size=8)
    local = sparse_alignment_graph(ds, n_neighbors=4, n_hubs=3)
    np.testing.assert_array_equal(g.dense_cost(), local.dense_cost())
    out = align_to_zarr(lazy, tmp_path / "aligned.zarr", g, block_size=7)
    assert xr.open_zarr(out)["trajectory"].chunks[0] == (7, 7, 7, 7, 2)  # one chunk per block
    whole = save_dataset(align_to_common_time_base(ds, graph=local), tmp_path / "whole.zarr", kind="aligned")
    xr.testing.assert_identical(_read(out), _read(whole))


def test_zarr_output_of_a_complete_graph_and_no_store_left_on_failure(tmp_path):
    from dynmodel.alignment.blockwise import align_to_zarr
    from dynmodel.alignment.synthetic import synthetic_family
    from dynmodel.io.store import save_dataset

    ds = synthetic_family(n_sequences=9, n_frames=25, seed=5).trajectories
    g = alignment_graph(ds)
    out = align_to_zarr(ds, tmp_path / "aligned.zarr", g, block_size=4, reference="s3")
    whole = save_dataset(align_to_common_time_base(ds, graph=g, reference="s3"), tmp_path / "whole.zarr",
                         kind="aligned")
    xr.testing.assert_identical(_read(out), _read(whole))
    bad = ds.copy(deep=True)
    bad["trajectory"][8] = np.nan  # the last block fails, after two blocks were written
    with pytest.raises(ValueError, match="no valid frame"):
        align_to_zarr(bad, tmp_path / "failed.zarr", g, block_size=4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aligned.zarr", "whole.zarr"]
    with pytest.raises(ValueError, match="'.zarr' store"):
        align_to_zarr(ds, tmp_path / "aligned.nc", g)
