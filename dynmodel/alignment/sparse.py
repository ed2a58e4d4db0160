"""Sparse alignment graphs for large corpora: exact DTW only on candidate edges.

The complete graph of ``n`` sequences has ``n (n - 1) / 2`` edges: 50 million DTW alignments for
10,000 sequences, hours on a small machine. The common time base needs far fewer.
:func:`nearest_neighbour_pairs` proposes two kinds of candidate edge from a cheap proxy — the
squared Euclidean distance between copies linearly stretched to ``n_frames`` frames (the cost of
a linear alignment of the downsampled copies; one matrix product for all pairs, in blocks of
rows):

- every sequence with its ``n_neighbors`` proxy-nearest others (the short hops);
- every sequence with each of ``n_hubs`` *hubs*, the sequences with the smallest sum of proxy
  distances to all others (the proxy's medoids).

The hubs matter most. On the complete graph the shortest-path tree is nearly a star: at
n = 1,000 (``benchmarks/bench_scale.py``) a sequence's path to the medoid has 1.4 hops on average,
and its edges are far from near-neighbour edges (median rank 26 among a sequence's exact-DTW
neighbours), so a k-nearest-neighbour graph, even on exact DTW, changes most paths (87 % with the
10 exact nearest neighbours). With 20 hubs the medoid is found among them, three quarters of
the tree's edges are in the sparse graph and the error of the time maps against the true warps
is the complete graph's (0.565 against 0.564 frames).

:func:`sparse_alignment_graph` runs exact DTW on the candidate edges only (``n (n_neighbors +
n_hubs)`` at most) and builds a sparse graph (its cost a CSR array: no ``n x n`` matrix). A
candidate graph that falls into pieces (possible only without hubs) is joined, piece by piece,
by its proxy-nearest pair between pieces, so every sequence has a path to the reference.

Examples
--------
>>> from dynmodel.alignment.synthetic import synthetic_family
>>> from dynmodel.alignment.common import align_to_common_time_base
>>> ds = synthetic_family(n_sequences=30, n_frames=40, seed=2).trajectories
>>> g = sparse_alignment_graph(ds, n_neighbors=5, n_hubs=3)
>>> bool(len(g.parameters["sparse"]["pairs"]) < 30 * 29 // 2)
True
>>> aligned = align_to_common_time_base(ds, graph=g)
>>> aligned.sizes["sequence"]
30
"""

from __future__ import annotations

import numpy as np

from .._validation import check_int
from . import timemap as tm
from .graph import AlignmentGraph, _as_sequences, _graph_from_edge_costs

__all__ = ["nearest_neighbour_pairs", "sparse_alignment_graph"]


def _downsampled(arrays, n_frames: int) -> np.ndarray:
    """Each sequence linearly stretched to ``n_frames`` frames, flattened: ``(n, n_frames · n_features)``."""
    return np.stack([tm.resample(a, tm.linear_time_map(n_frames, len(a))).ravel() for a in arrays])


def _proxy_rows(x, norms, rows):
    """Squared Euclidean distances of rows ``rows`` of ``x`` to all rows (``inf`` to themselves)."""
    d = norms[rows, None] + norms[None, :] - 2.0 * (x[rows] @ x.T)
    np.maximum(d, 0.0, out=d)
    d[np.arange(len(rows)), rows] = np.inf
    return d


def nearest_neighbour_pairs(sequences, n_neighbors: int = 10, n_frames: int = 16, block: int = 256,
                            n_hubs: int = 0) -> np.ndarray:
    """Candidate edges of a sparse alignment graph: every sequence with its proxy-nearest others
    (and with the hubs).

    Parameters
    ----------
    sequences : list of array_like (n_frames, n_features)
        The sequences (lengths may differ).
    n_neighbors : int
        Neighbours per sequence (the union over sequences is returned, so a sequence may have
        more edges than this).
    n_frames : int
        Length of the linearly stretched copies the proxy compares.
    block : int
        Rows of the proxy distance matrix held at once (memory ``block · n`` floats).
    n_hubs : int
        Also join every sequence to each of this many hubs: the sequences with the smallest sum
        of proxy distances to all others (ties: the first).

    Returns
    -------
    ndarray of int64, shape (n_pairs, 2)
        Sorted pairs ``(i, j)``, ``i < j``, without repeats; a graph on them is connected
        (pieces are joined by their proxy-nearest pair).

    Examples
    --------
    >>> import numpy as np
    >>> seqs = [np.full((10, 1), v) + np.linspace(0, 1, 10)[:, None] for v in (0.0, 0.1, 5.0, 5.1)]
    >>> nearest_neighbour_pairs(seqs, n_neighbors=1).tolist()
    [[0, 1], [1, 2], [2, 3]]
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    arrays = [np.asarray(a, dtype=np.float64).reshape(len(a), -1) for a in sequences]
    n = len(arrays)
    k = check_int("n_neighbors", n_neighbors, low=1)
    n_frames = check_int("n_frames", n_frames, low=2)
    block = check_int("block", block, low=1)
    if n < 2:
        return np.zeros((0, 2), np.int64)
    n_hubs = min(check_int("n_hubs", n_hubs, low=0), n)
    k = min(k, n - 1)
    x = _downsampled(arrays, n_frames)
    norms = np.einsum("ij,ij->i", x, x)
    found = []
    sums = np.empty(n)
    for start in range(0, n, block):
        rows = np.arange(start, min(start + block, n))
        d = _proxy_rows(x, norms, rows)
        near = np.argpartition(d, k - 1, axis=1)[:, :k]
        found.append(np.column_stack([np.repeat(rows, k), near.ravel()]))
        d[np.arange(len(rows)), rows] = 0.0
        sums[rows] = d.sum(axis=1)
    if n_hubs:
        everyone = np.arange(n)
        for hub in np.argsort(sums, kind="stable")[:n_hubs].tolist():
            others = everyone[everyone != hub]
            found.append(np.column_stack([others, np.full(n - 1, hub)]))
    pairs = np.sort(np.concatenate(found), axis=1)
    pairs = np.unique(pairs, axis=0)
    while True:  # join the pieces of the proxy graph, the smallest first, by its nearest pair
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        n_pieces, label = connected_components(graph, directed=False)
        if n_pieces == 1:
            return pairs
        sizes = np.bincount(label)
        piece = int(np.argmin(sizes))
        members = np.flatnonzero(label == piece)
        d = _proxy_rows(x, norms, members)
        d[:, members] = np.inf
        r, c = np.unravel_index(int(np.argmin(d)), d.shape)
        pairs = np.unique(np.vstack([pairs, np.sort([[members[r], c]], axis=1)]), axis=0)


def sparse_alignment_graph(sequences, n_neighbors: int = 10, n_frames: int = 16, n_hubs: int = 20, weights="auto",
                           normalized: bool = False, step_pattern: str = "symmetric1", client=None,
                           block_size=None, **dtw_kwargs) -> AlignmentGraph:
    """The alignment graph on the k-nearest-neighbour candidate edges (exact DTW on each).

    Parameters
    ----------
    sequences : mapping of str to ndarray (frame, mode), or a trajectories dataset
        As for :func:`~dynmodel.alignment.graph.alignment_graph`.
    n_neighbors, n_frames, n_hubs
        As in :func:`nearest_neighbour_pairs` (default 20 hubs: see the module docstring).
    weights, normalized, step_pattern, **dtw_kwargs
        As in :func:`~dynmodel.alignment.graph.alignment_graph`: the edges are what the complete
        graph would hold for the same pairs, bit for bit.
    client : distributed.Client, optional
        Run the exact DTW of the candidate edges on this dask cluster
        (in chunks of pairs, ``block_size`` pairs per task, as
        :func:`~dynmodel.alignment.distributed.alignment_graph_distributed` runs ``pairs``); the
        graph is bitwise the local one.

    Returns
    -------
    AlignmentGraph
        A sparse graph: ``cost`` is a CSR array holding the candidate edges only (no ``n x n``
        matrix; :meth:`~dynmodel.alignment.graph.AlignmentGraph.dense_cost` gives one, ``inf`` off
        the edges); ``parameters["sparse"]`` records
        ``n_neighbors``, ``n_frames``, ``n_hubs`` and the index ``pairs`` aligned.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> seqs = {f"s{k}": (1 + k / 4) * np.sin(6 * t ** (1 + k / 10)) for k in range(6)}
    >>> g = sparse_alignment_graph(seqs, n_neighbors=2, n_hubs=1, weights=(1, 0, 0))
    >>> g.is_sparse, int(np.isfinite(g.dense_cost()).sum() - 6) // 2 < 15
    (True, True)
    """
    from .pairwise import _as_list, edge_costs

    if normalized and step_pattern == "symmetric1":
        raise ValueError("normalized=True needs a step pattern with a length-normalised cost "
                         "('symmetric2', 'symmetricP1'); got step_pattern='symmetric1'.")
    seqs = _as_sequences(sequences)
    names = list(seqs)
    arrays, names = _as_list([seqs[k] for k in names], names)
    pairs = nearest_neighbour_pairs(arrays, n_neighbors, n_frames, n_hubs=n_hubs)
    kw = {"weights": weights, "step_pattern": step_pattern, **{k: v for k, v in dtw_kwargs.items() if k != "n_jobs"}}
    if client is None:
        costs = edge_costs(arrays, names, pairs, normalized=normalized, n_jobs=dtw_kwargs.get("n_jobs"), **kw)
    else:
        from .distributed import _block_size, _check_seed, _get_client, _pairs_on_cluster

        if "n_jobs" in dtw_kwargs:
            raise TypeError("sparse_alignment_graph with a client takes no 'n_jobs': the cluster's threads "
                            "are the parallelism.")
        client = _get_client(client)
        _check_seed(kw)
        chunk = None if block_size is None else _block_size(client, len(names), block_size)
        costs = _pairs_on_cluster(client, arrays, names, pairs, False, {**kw, "normalized": normalized, "n_jobs": 1},
                                  chunk)
    graph = _graph_from_edge_costs(arrays, names, pairs, costs, normalized, kw, dtw_kwargs, sparse=True)
    graph.parameters["sparse"] = {"n_neighbors": int(n_neighbors), "n_frames": int(n_frames), "n_hubs": int(n_hubs),
                                  "pairs": pairs}
    return graph
