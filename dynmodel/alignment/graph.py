"""Graph-based DTW: the complete graph of a set of sequences and its shortest paths.

Nodes are sequences; the edge between two is the total cost of their weighted-derivative DTW
alignment (the paper's ``e = C(M, N)``; the length-normalised cost as an option). Aligning two
sequences that differ a lot (in amplitude, in shape) can fail where aligning each to a third,
intermediate sequence succeeds: Dijkstra's algorithm finds the cheapest chain, and the warp
along it is the composition of the pairwise warps (time maps, :mod:`dynmodel.alignment.timemap`).

A path is reported from the sequence being warped to the sequence whose time base it is put on,
as the paper writes it: ``"s7 → s4 → s3"`` is s7 warped to s3 through s4. An intermediate
sequence is used only when the chain through it is strictly cheaper than the direct edge
(relative tolerance 1e-12); on a tie the direct edge wins.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 1, 30)[:, None]
>>> seqs = {"a": np.sin(6 * t), "b": 2 * np.sin(6 * t**1.3), "c": 4 * np.sin(6 * t**1.6)}
>>> g = alignment_graph(seqs, weights=(1, 0, 0))
>>> g.names
['a', 'b', 'c']
>>> path_text(shortest_path(g, "c", "a"))
'c → b → a'
>>> medoid(g)
'b'
>>> h = warp_along_path(g, ["c", "b", "a"]).time_map   # c's frame at each frame of a
>>> len(h), bool(np.all(np.diff(h) > 0))
(30, True)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy.sparse.csgraph import dijkstra

from .. import _dims as D
from .._validation import check_name
from . import timemap as tm

__all__ = [
    "AlignmentGraph",
    "WarpAlongPath",
    "alignment_graph",
    "shortest_path",
    "shortest_path_tree",
    "path_text",
    "medoid",
    "warp_along_path",
    "warp_along_tree",
    "sequences_from_dataset",
    "PEER",
    "ARROW",
    "PathsOnDemand",
]

#: dimension of the second sequence of a pair in an edge-cost matrix ``(sequence, peer)``
PEER = D.PEER
#: the arrow used in path text ("s7 → s4 → s3")
ARROW = " → "
_RTOL = 1e-12


def _is_sparse(cost) -> bool:
    return hasattr(cost, "tocsr")


def _sparse_cost_matrix(n: int, index: np.ndarray, costs: np.ndarray):
    """The symmetric CSR array of the finite edge ``costs`` of the index pairs ``index`` (i < j).

    Rows' columns are sorted, zero costs stay stored (an edge), the diagonal is not stored.
    """
    from scipy.sparse import csr_array

    index = np.asarray(index, np.int64).reshape(-1, 2)
    costs = np.asarray(costs, np.float64)
    ok = np.isfinite(costs)
    i, j, c = index[ok, 0], index[ok, 1], costs[ok]
    rows, cols, data = np.concatenate([i, j]), np.concatenate([j, i]), np.concatenate([c, c])
    order = np.lexsort((cols, rows))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return csr_array((data[order], cols[order].astype(np.int64), indptr), shape=(n, n))


def _cost_at(cost, i: int, j: int) -> float:
    if i == j:
        return 0.0
    if not _is_sparse(cost):
        return float(cost[i, j])
    lo, hi = cost.indptr[i], cost.indptr[i + 1]
    k = lo + int(np.searchsorted(cost.indices[lo:hi], j))
    return float(cost.data[k]) if k < hi and cost.indices[k] == j else np.inf


def _dense(cost) -> np.ndarray:
    if not _is_sparse(cost):
        return np.asarray(cost)
    n = cost.shape[0]
    out = np.full((n, n), np.inf)
    np.fill_diagonal(out, 0.0)
    rows = np.repeat(np.arange(n), np.diff(cost.indptr))
    out[rows, cost.indices] = cost.data
    return out


def _upper_edges(cost):
    """``(i, j, cost)`` of a sparse cost's edges with ``i < j``, sorted by ``(i, j)``."""
    n = cost.shape[0]
    rows = np.repeat(np.arange(n), np.diff(cost.indptr))
    keep = rows < cost.indices
    return rows[keep], np.asarray(cost.indices[keep], np.int64), np.asarray(cost.data[keep], np.float64)


@dataclass
class AlignmentGraph:
    """The complete graph of pairwise alignments of a set of sequences.

    Attributes
    ----------
    names : list of str
        The sequences (nodes), in order.
    lengths : list of int
        Number of frames of each sequence.
    cost : ndarray (n, n), or scipy.sparse.csr_array (n, n)
        Edge weights: symmetric, zero diagonal, ``inf`` where a pair was not aligned. A sparse
        graph (:func:`~dynmodel.alignment.sparse.sparse_alignment_graph`) holds a CSR array
        instead, whose stored entries are the edges (explicit zeros included) and whose missing
        entries are "no edge": 10,000 sequences need no ``n x n`` matrix (800 MB).
        :meth:`cost_between` reads either; :meth:`dense_cost` gives the matrix.
    results : dict of (int, int) to DTW result
        The alignment ``dtw(seq_i, seq_j)`` (with its warping path) of a pair ``(i, j)``,
        ``i < j``, with an edge; for the graphs built here (:class:`PathsOnDemand`) computed
        when first asked for (a warp uses only the shortest-path tree's ``n - 1`` edges).
    normalized : bool
        Whether ``cost`` holds the length-normalised costs.
    parameters : dict
        The DTW parameters used (weights, metric, step pattern, window, ...).
    """

    names: list
    lengths: list
    cost: np.ndarray
    results: dict = field(repr=False)
    normalized: bool = False
    parameters: dict = field(default_factory=dict)

    def index(self, name: str) -> int:
        where = self.__dict__.get("_where")
        if where is None or where[0] is not self.names or len(where[1]) > len(self.names):  # O(1), not list.index
            where = (self.names, {str(v): k for k, v in reversed(list(enumerate(self.names)))})
            self.__dict__["_where"] = where
        k = where[1].get(str(name))
        if k is None:
            check_name("name", str(name), self.names)
        return k

    @property
    def is_sparse(self) -> bool:
        """Whether ``cost`` is a sparse (CSR) array of the edges."""
        return _is_sparse(self.cost)

    def cost_between(self, i: int, j: int) -> float:
        """The edge cost between two sequences, for a dense or a sparse graph.

        Parameters
        ----------
        i, j : int
            Positions of the two sequences in ``names``.

        Returns
        -------
        float
            0 for ``i == j``, ``inf`` where there is no edge.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> g = alignment_graph({"a": np.sin(6 * t), "b": np.sin(6 * t**1.2)}, weights=(1, 0, 0))
        >>> bool(g.cost_between(0, 1) == g.cost[0, 1]), g.cost_between(1, 1)
        (True, 0.0)
        """
        return _cost_at(self.cost, int(i), int(j))

    def dense_cost(self) -> np.ndarray:
        """The edge costs as an ``(n, n)`` array, also for a sparse graph.

        Returns
        -------
        ndarray (n, n)
            Symmetric, zero diagonal, ``inf`` where there is no edge (``cost`` itself for a
            dense graph).

        Examples
        --------
        >>> import numpy as np
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> g = alignment_graph({"a": np.sin(6 * t), "b": np.sin(6 * t**1.2)}, weights=(1, 0, 0))
        >>> g.dense_cost().shape
        (2, 2)
        """
        return _dense(self.cost)

    def edge(self, reference: str, source: str, smooth: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The direct edge as ``(time_map, raw_time_map)``: source times at reference frames."""
        r, s = self.index(reference), self.index(source)
        if r == s:
            ident = np.arange(self.lengths[r], dtype=float)
            return ident, ident.copy()
        key = (min(r, s), max(r, s))
        if key not in self.results:
            raise ValueError(f"the pair ({reference!r}, {source!r}) was not aligned in this graph.")
        path = np.asarray(self.results[key].path)
        axis = 1 if r > s else 0  # dtw(seq_i, seq_j): column 0 indexes i, column 1 indexes j
        return (tm.time_map_from_path(path, reference_axis=axis, smooth=smooth),
                tm.raw_time_map(path, reference_axis=axis))

    def to_dataarray(self) -> xr.DataArray:
        """Edge costs as a labelled ``(sequence, peer)`` array (``NaN`` where not aligned); for a
        sparse graph, its edges ``i < j`` as a list along ``edge`` (coordinates ``edge_sequence``
        and ``edge_peer`` name the two sequences), not an ``n x n`` array."""
        if self.is_sparse:
            i, j, c = _upper_edges(self.cost)
            names = np.asarray(self.names, dtype=object)
            return xr.DataArray(c, dims=(D.EDGE,),
                                coords={"edge_sequence": (D.EDGE, names[i].astype(str)),
                                        "edge_peer": (D.EDGE, names[j].astype(str))},
                                attrs={"normalized": int(self.normalized)})
        c = np.where(np.isfinite(self.cost), self.cost, np.nan)
        return xr.DataArray(c, dims=(D.SEQUENCE, PEER),
                            coords={D.SEQUENCE: self.names, PEER: self.names},
                            attrs={"normalized": int(self.normalized)})


@dataclass
class WarpAlongPath:
    """The warp along a graph path, from its first sequence to its last.

    Attributes
    ----------
    path : list of str
        ``[source, ..., reference]``.
    time_map : ndarray (N,)
        Source time (fractional source frame) at each of the reference's ``N`` frames.
    raw_time_map : ndarray (N,)
        The same chain through the raw many-to-one correspondences; its flat steps are frozen frames.
    cost : float
        Sum of the edge costs along the path.
    frozen_fraction : float
        :func:`~dynmodel.alignment.timemap.frozen_fraction` of ``raw_time_map``.
    """

    path: list
    time_map: np.ndarray
    raw_time_map: np.ndarray
    cost: float
    frozen_fraction: float

    @property
    def text(self) -> str:
        return path_text(self.path)


def _fill_missing(name: str, x: np.ndarray) -> np.ndarray:
    """Fill NaN frames by linear interpolation over time (ends copy the nearest valid frame)."""
    bad = ~np.isfinite(x).all(axis=1)
    if not bad.any():
        return x
    if bad.all():
        raise ValueError(f"sequence {name!r} has no valid frame.")
    t = np.arange(len(x))
    out = x.copy()
    for k in range(x.shape[1]):
        out[bad, k] = np.interp(t[bad], t[~bad], x[~bad, k])
    return out


def sequences_from_dataset(trajectories: xr.Dataset) -> tuple[dict, int]:
    """The real frames of every sequence of a ``trajectories`` dataset, missing frames filled.

    Missing frames (NaN, ``valid`` False) inside a sequence are filled by linear interpolation
    over time so that DTW can compare them; returns ``(sequences, n_filled_frames)``.
    """
    from ..datasets import iter_sequences

    if not isinstance(trajectories, xr.Dataset) or "trajectory" not in trajectories:
        raise TypeError(
            "'trajectories' must be a trajectories dataset (an xarray.Dataset with a 'trajectory' "
            f"variable), got {type(trajectories).__name__}."
        )
    out, filled = {}, 0
    for name, x in _sequences(trajectories, iter_sequences):
        filled += int((~np.isfinite(x).all(axis=1)).sum())
        out[name] = _fill_missing(name, x)
    return out, filled


def _sequences(ds: xr.Dataset, iter_sequences):
    """``iter_sequences(ds, "trajectory")``, reading the array once (not one ``sel`` per sequence:
    3.6 s for 1,000 sequences) when it has the schema's layout."""
    da = ds["trajectory"]
    names = [str(v) for v in ds[D.SEQUENCE].values.tolist()]
    if da.dims != (D.SEQUENCE, D.FRAME, D.MODE) or D.N_FRAMES not in ds or len(set(names)) != len(names):
        yield from iter_sequences(ds, "trajectory")
        return
    values = np.asarray(da.values)
    n_frames = np.asarray(ds[D.N_FRAMES].values).astype(np.int64)
    for k, name in enumerate(names):
        yield name, values[k, : n_frames[k]]


def _as_sequences(sequences) -> dict:
    if isinstance(sequences, xr.Dataset):
        return sequences_from_dataset(sequences)[0]
    if not isinstance(sequences, Mapping) or len(sequences) < 2:
        raise TypeError("'sequences' must be a mapping of at least two name -> (frame, mode) arrays "
                        f"or a trajectories dataset, got {type(sequences).__name__}.")
    out = {}
    for name, x in sequences.items():
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or len(x) < 2:
            raise ValueError(f"sequence {name!r} must be a (frame, mode) array of at least 2 frames, got shape {x.shape}.")
        if not np.isfinite(x).all():
            raise ValueError(f"sequence {name!r} has NaN or infinite values; fill missing frames first "
                             "(sequences_from_dataset does so for a trajectories dataset).")
        out[str(name)] = x
    return out


def alignment_graph(sequences, weights="auto", normalized: bool = False, pairs=None,
                    step_pattern: str = "symmetric1", **dtw_kwargs) -> AlignmentGraph:
    """Align every pair of sequences (in parallel) and build the complete graph.

    The edges come from the distance-only DTW kernel (memory linear in the shorter sequence per
    pair, all cores, the GIL released), with ``weights="auto"`` estimated once per sequence
    (:func:`~dynmodel.alignment.weights.pair_weights`); a pair's warping path is computed when a
    warp first asks for it and then kept (``results``). Costs and paths are bitwise those of
    :func:`~dynmodel.alignment.dtw.dtw` on each pair. For thousands of sequences see
    :func:`~dynmodel.alignment.sparse.sparse_alignment_graph` (exact DTW on near neighbours only).

    Parameters
    ----------
    sequences : mapping of str to ndarray (frame, mode), or a trajectories dataset
    weights : "auto" or (w0, w1, w2)
        Weights of the signal and its first and second derivatives (paper eq. 4); ``"auto"``
        estimates them for every pair (eqs. 5-10). ``(1, 0, 0)`` is plain DTW.
    normalized : bool
        Use the length-normalised cost as the edge weight (default: the paper's total cost).
        Needs a step pattern with a normalised cost (``"symmetric2"`` or ``"symmetricP1"``).
    step_pattern : str
        DTW step pattern; default ``"symmetric1"``, the paper's eq. 3 (on the ground-truth
        benchmark it freezes fewer frames and errs less than ``"symmetric2"`` when amplitudes
        differ; see ``benchmarks/README.md``).
    pairs : sequence of (str, str), optional
        Align only these pairs (a sparse graph); by default all ``n (n - 1) / 2``. Pairs that
        the window or step pattern leaves without a warping path (e.g. ``symmetricP1`` when one
        sequence is more than about twice as long as the other) get no edge; they are listed in
        ``parameters["unaligned_pairs"]`` and the shortest paths go around them.
    **dtw_kwargs
        Passed to :func:`dynmodel.alignment.pairwise.pairwise_alignments` and on to
        :func:`dynmodel.alignment.dtw.dtw` (``metric``, ``step_pattern``, ``window``, ...).

    Returns
    -------
    AlignmentGraph
    """
    from .pairwise import _as_list, edge_costs

    if normalized and step_pattern == "symmetric1":
        raise ValueError("normalized=True needs a step pattern with a length-normalised cost "
                         "('symmetric2', 'symmetricP1'); got step_pattern='symmetric1'.")
    seqs = _as_sequences(sequences)
    names = list(seqs)
    n = len(names)
    if pairs is None:
        index_pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    else:
        where = {name: k for k, name in enumerate(names)}
        index_pairs = []
        for a, b in pairs:
            if a not in where or b not in where:
                raise ValueError(f"Invalid pair ({a!r}, {b!r}) in 'pairs': names allowed are {names}.")
            if a != b:
                index_pairs.append((min(where[a], where[b]), max(where[a], where[b])))
        index_pairs = sorted(set(index_pairs))
    arrays = [seqs[name] for name in names]
    n_jobs = dtw_kwargs.get("n_jobs")
    kw = {"weights": weights, "step_pattern": step_pattern, **{k: v for k, v in dtw_kwargs.items() if k != "n_jobs"}}
    checked, _ = _as_list(arrays, names)
    index = np.array(index_pairs, np.int64).reshape(-1, 2)
    # costs only (memory linear in the sequence length, all cores); paths when a warp asks
    costs = edge_costs(checked, names, index, normalized=normalized, n_jobs=n_jobs, **kw)
    return _graph_from_edge_costs(checked, names, index, costs, normalized, kw, dtw_kwargs)


def _graph_from_edge_costs(arrays, names, index, costs, normalized, kw, dtw_kwargs, sparse=False) -> AlignmentGraph:
    """The graph of checked ``arrays`` with the edge ``costs`` of the index pairs ``index``
    (``inf``: no edge); ``kw`` are the DTW settings its paths are computed with. ``sparse``: a
    CSR cost (no ``n x n`` matrix)."""
    n = len(names)
    if np.any(costs < 0):
        i, j = index[int(np.flatnonzero(costs < 0)[0])].tolist()
        raise ValueError(f"the alignment of {names[i]!r} and {names[j]!r} has cost {costs[costs < 0][0]!r}.")
    if sparse:
        cost = _sparse_cost_matrix(n, index, costs)
    else:
        cost = np.full((n, n), np.inf)
        np.fill_diagonal(cost, 0.0)
        cost[index[:, 0], index[:, 1]] = costs
        cost[index[:, 1], index[:, 0]] = costs
    unaligned = [(names[i], names[j]) for i, j in index[~np.isfinite(costs)].tolist()]
    weights = kw["weights"]
    params = {"weights": weights if isinstance(weights, str) else tuple(float(w) for w in weights),
              "step_pattern": kw["step_pattern"], **dtw_kwargs, "unaligned_pairs": unaligned}
    results = PathsOnDemand(arrays, names, cost, kw)
    return AlignmentGraph(names, [len(a) for a in arrays], cost, results, bool(normalized), params)


class PathsOnDemand(dict):
    """An alignment graph's ``results``: a pair's alignment (with its warping path) computed the
    first time it is asked for, then kept.

    A shortest-path tree uses ``n - 1`` of the ``n (n - 1) / 2`` edges: only those paths are
    computed (by :func:`~dynmodel.alignment.dtw.dtw` on the pair, as the graph's costs were),
    so the graph of 1,000 sequences holds 999 paths, not 499,500. ``key in results`` is true
    for every pair with an edge; iterating gives the pairs computed so far.
    """

    def __init__(self, arrays, names, cost, dtw_kwargs):
        super().__init__()
        self._arrays, self._names, self._cost, self._kwargs = arrays, names, cost, dtw_kwargs

    def _aligned(self, key) -> bool:
        try:
            i, j = (int(v) for v in key)
        except (TypeError, ValueError):
            return False
        return 0 <= i < j < len(self._arrays) and bool(np.isfinite(_cost_at(self._cost, i, j)))

    def __contains__(self, key) -> bool:
        return dict.__contains__(self, key) or self._aligned(key)

    def compute(self, keys, n_jobs: int | None = None) -> None:
        """Compute (and keep) the alignments of the pairs ``keys`` not computed yet, in threads."""
        import os
        from concurrent.futures import ThreadPoolExecutor

        todo = [tuple(int(v) for v in k) for k in keys if not dict.__contains__(self, tuple(k))]
        todo = [k for k in todo if self._aligned(k)]
        workers = min(n_jobs or os.cpu_count() or 1, len(todo))
        if workers <= 1:
            for k in todo:
                self[k]
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for k, res in zip(todo, pool.map(self._align, todo)):
                self[k] = res

    def _align(self, key):
        from .dtw import dtw

        i, j = key
        return dtw(self._arrays[i], self._arrays[j], return_path=True, names=(self._names[i], self._names[j]),
                   **self._kwargs)

    def __missing__(self, key):
        if not self._aligned(key):
            raise KeyError(key)
        i, j = (int(v) for v in key)
        res = self[i, j] = self._align((i, j))
        return res


def _no_path(err: ValueError) -> bool:
    text = str(err)
    return "no warping path" in text or "window too narrow" in text


def _csr(cost: np.ndarray, finite: np.ndarray | None = None):
    """The edges of a cost matrix (finite, off the diagonal; zeros are edges) as CSR arrays,
    in ``csgraph_from_dense(cost, null_value=inf)``'s order (row by row, columns sorted); a sparse
    cost's own arrays."""
    if _is_sparse(cost):
        return (np.asarray(cost.indptr, np.int64), np.asarray(cost.indices, np.int64),
                np.asarray(cost.data, np.float64))
    if finite is None:
        finite = np.isfinite(cost)
        np.fill_diagonal(finite, False)
    rows, cols = np.nonzero(finite)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=cost.shape[0]))]).astype(np.int64)
    return indptr, cols.astype(np.int64), np.asarray(cost[rows, cols], dtype=np.float64)


def _distances_and_predecessors(graph: AlignmentGraph, source: int) -> tuple[np.ndarray, np.ndarray]:
    from scipy.sparse import csr_matrix

    # the graph csgraph_from_dense(cost with an inf diagonal, null_value=inf) gives, without
    # copying the matrix (a sparse graph of 10,000 sequences: 800 MB): explicit zeros stay edges
    n = graph.cost.shape[0]
    indptr, indices, data = _csr(graph.cost)
    dist, pred = dijkstra(csr_matrix((data, indices, indptr), shape=(n, n)), directed=False, indices=source,
                          return_predecessors=True)
    pred = pred.astype(np.int64)
    # on a tie between the direct edge and a chain, take the direct edge
    lo, hi = indptr[source], indptr[source + 1]
    cols, direct = indices[lo:hi], data[lo:hi]
    tie = direct <= dist[cols] * (1 + _RTOL)
    pred[cols[tie]] = source
    return dist, pred


def _walk(pred: np.ndarray, root: int, v: int) -> list[int]:
    chain = [v]
    while chain[-1] != root:
        p = int(pred[chain[-1]])
        if p < 0:
            return []
        chain.append(p)
    return chain


def _not_connected(graph: AlignmentGraph, source: str, target: str) -> ValueError:
    """The error for two sequences with no path between them, saying which edges are missing and why."""
    n = len(graph.names)
    iu = np.triu_indices(n, 1) if not graph.is_sparse else ([], [])
    missing = [(graph.names[i], graph.names[j]) for i, j in zip(*iu) if not np.isfinite(graph.cost[i, j])]
    if graph.is_sparse:  # no list of the missing pairs: say how many
        return ValueError(
            f"no path from {source!r} to {target!r}: the sparse graph is not connected "
            f"({len(_upper_edges(graph.cost)[0])} edges for {n} sequences); use more neighbours "
            "(n_neighbors), a wider window (or none) or a less constrained step pattern."
        )
    p = graph.parameters
    rule = ", ".join(f"{k}={p[k]!r}" for k in ("step_pattern", "window", "window_size") if p.get(k) is not None)
    first = ""
    if missing:
        a, b = missing[0]
        first = (f" (first: {a!r}, {graph.lengths[graph.index(a)]} frames, and {b!r}, "
                 f"{graph.lengths[graph.index(b)]} frames)")
    return ValueError(
        f"no path from {source!r} to {target!r}: the graph is not connected. {len(missing)} of "
        f"{len(iu[0])} pairs have no edge because no warping path joins their corners under "
        f"{rule or 'the DTW settings'}{first}; use a wider window (or none) or a less constrained "
        "step pattern."
    )


def shortest_path(graph: AlignmentGraph, source: str, target: str) -> list[str]:
    """The cheapest chain of sequences from ``source`` to ``target`` (both included)."""
    s, t = graph.index(source), graph.index(target)
    _, pred = _distances_and_predecessors(graph, t)
    chain = _walk(pred, t, s)
    if not chain:
        raise _not_connected(graph, source, target)
    return [graph.names[k] for k in chain]


def shortest_path_tree(graph: AlignmentGraph, reference: str) -> dict:
    """For every sequence, its cheapest path to ``reference`` and that path's cost.

    Returns
    -------
    dict of str to (list of str, float)
        ``{name: ([name, ..., reference], cost)}``; the reference's own path is ``[reference]``
        with cost 0.
    """
    r = graph.index(reference)
    dist, pred = _distances_and_predecessors(graph, r)
    out = {}
    for v, name in enumerate(graph.names):
        chain = _walk(pred, r, v)
        if not chain:
            raise _not_connected(graph, name, reference)
        out[name] = ([graph.names[k] for k in chain], float(dist[v]))
    return out


def path_text(path: Sequence[str]) -> str:
    """A path as the paper writes it: ``path_text(["s7", "s4", "s3"]) == "s7 → s4 → s3"``."""
    return ARROW.join(str(p) for p in path)


def medoid(graph: AlignmentGraph) -> str:
    """The sequence whose shortest-path distances to all others have the smallest sum."""
    if graph.is_sparse:
        return graph.names[_sparse_medoid(graph.cost)]
    return graph.names[int(np.argmin(_distance_sums(graph.cost)))]


def _sparse_medoid(cost, n_jobs: int | None = None, block: int = 64) -> int:
    """``argmin(_distance_sums(cost))`` of a sparse cost, pruning the sources that cannot win.

    The sources run best candidates first (most edges: the hubs), so that the smallest sum is
    known early and most other sources stop after a few settled nodes
    (:func:`~dynmodel.alignment._shortest_paths.sparse_distances_bounded`). A source that is not
    pruned has its distances summed as ``_distance_sums`` sums them; a pruned one's sum exceeds
    the smallest by more than the margin, so the argmin (first on ties) is the same.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from . import _shortest_paths as SP

    n = cost.shape[0]
    indptr, indices, data = _csr(cost)
    order = np.argsort(-np.diff(indptr), kind="stable")
    best = np.array([np.inf])
    sums = np.full(n, np.inf)
    spans = [order[k:k + block] for k in range(0, n, block)]

    def run(sources):
        sources = np.ascontiguousarray(sources, dtype=np.int64)
        out = np.empty((len(sources), n))
        complete = np.zeros(len(sources), np.bool_)
        SP.sparse_distances_bounded(indptr, indices, data, sources, out, complete, best, 1.0 + 1e-9)
        sums[sources[complete]] = out[complete].sum(axis=1)

    workers = min(n_jobs or os.cpu_count() or 1, len(spans))
    if workers <= 1:
        for span in spans:
            run(span)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(run, spans))
    return int(np.argmin(sums))


def _distance_sums(cost: np.ndarray, n_jobs: int | None = None, block: int = 256) -> np.ndarray:
    """Each node's sum of shortest-path distances (bitwise scipy's ``dijkstra(...).sum(axis=1)``).

    The ``n`` single-source problems run in a thread pool over GIL-free kernels
    (:mod:`dynmodel.alignment._shortest_paths`), dense or sparse by the graph's density, in
    blocks of rows so that memory stays ``O(block · n)``.
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from . import _shortest_paths as SP

    n = cost.shape[0]
    if _is_sparse(cost):
        dense, finite = False, None
    else:
        finite = np.isfinite(cost)
        np.fill_diagonal(finite, False)
        dense = finite.sum() > n * n / 8
    if dense:
        c = np.array(cost, dtype=np.float64, order="C")
        np.fill_diagonal(c, np.inf)
    else:  # no copy of the matrix: its edges as CSR
        indptr, indices, data = _csr(cost, finite)
    del finite
    sums = np.empty(n)
    spans = [(k, min(k + block, n)) for k in range(0, n, block)]

    def run(span):
        sources = np.arange(*span, dtype=np.int64)
        out = np.empty((len(sources), n))
        # the kernels' outer loop is serial: split the block so that every thread has work
        if dense:
            SP.dense_distances(c, sources, out)
        else:
            SP.sparse_distances(indptr, indices, data, sources, out)
        sums[span[0]:span[1]] = out.sum(axis=1)

    workers = min(n_jobs or os.cpu_count() or 1, len(spans))
    if workers <= 1:
        for span in spans:
            run(span)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(run, spans))
    return sums


def warp_along_path(graph: AlignmentGraph, path: Sequence[str], smooth: bool = True) -> WarpAlongPath:
    """Compose the pairwise warps along ``path = [source, ..., reference]``.

    The time map from the reference to the sequence before it is composed with the map from
    that one to the one before, and so on back to the source: the result gives the source's
    (fractional) frame at every frame of the reference.
    """
    path = [str(p) for p in path]
    if not path:
        raise ValueError("'path' must name at least one sequence.")
    ref = path[-1]
    n = graph.lengths[graph.index(ref)]
    h = np.arange(n, dtype=float)
    raw = h.copy()
    cost = 0.0
    for reference, source in zip(path[::-1][:-1], path[::-1][1:]):
        edge, edge_raw = graph.edge(reference, source, smooth=smooth)
        h = tm.compose(h, edge)
        raw = tm.compose(raw, edge_raw)
        cost += graph.cost_between(graph.index(reference), graph.index(source))
    return WarpAlongPath(path, h, raw, cost, tm.frozen_fraction(raw))


def warp_along_tree(graph: AlignmentGraph, paths: Mapping, smooth: bool = True,
                    n_jobs: int | None = None) -> dict:
    """:func:`warp_along_path` of many paths to one reference, each edge and each sub-path once.

    ``paths`` maps names to ``[name, ..., reference]`` (a shortest-path tree, as
    :func:`shortest_path_tree` gives, or direct edges). Paths that share their end share its
    warp: the warp of ``[v, u, ..., reference]`` is that of ``[u, ..., reference]`` composed with
    the edge ``u → v``, so a tree of ``n`` sequences costs ``n - 1`` compositions and edges,
    however deep it is. The warping paths of the edges used are computed first, in a thread pool
    (for a graph whose paths are computed on demand). Every warp is bitwise what
    :func:`warp_along_path` gives.

    Returns
    -------
    dict of str to WarpAlongPath

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> g = alignment_graph({"a": np.sin(6 * t), "b": 2 * np.sin(6 * t**1.3), "c": 4 * np.sin(6 * t**1.6)},
    ...                     weights=(1, 0, 0))
    >>> tree = {name: p for name, (p, _) in shortest_path_tree(g, "a").items()}
    >>> warps = warp_along_tree(g, tree)
    >>> bool(np.array_equal(warps["c"].time_map, warp_along_path(g, tree["c"]).time_map))
    True
    """
    paths = {str(k): [str(p) for p in v] for k, v in paths.items()}
    if not paths:
        return {}
    edges = sorted({(min(graph.index(a), graph.index(b)), max(graph.index(a), graph.index(b)))
                    for p in paths.values() for a, b in zip(p[:-1], p[1:]) if a != b})
    if isinstance(graph.results, PathsOnDemand):
        graph.results.compute(edges, n_jobs)
    memo = {}

    def warp(path: tuple):
        if path in memo:
            return memo[path]
        if len(path) == 1:
            h = np.arange(graph.lengths[graph.index(path[0])], dtype=float)
            out = (h, h.copy(), 0.0)
        else:
            h, raw, cost = warp(path[1:])
            edge, edge_raw = graph.edge(path[1], path[0], smooth=smooth)
            out = (tm.compose(h, edge), tm.compose(raw, edge_raw),
                   cost + graph.cost_between(graph.index(path[1]), graph.index(path[0])))
        memo[path] = out
        return out

    result = {}
    for name, path in sorted(paths.items(), key=lambda item: len(item[1])):  # short first: no deep recursion
        if not path:
            raise ValueError(f"the path of {name!r} must name at least one sequence.")
        h, raw, cost = warp(tuple(path))
        result[name] = WarpAlongPath(path, h, raw, cost, tm.frozen_fraction(raw))
    return {name: result[name] for name in paths}
