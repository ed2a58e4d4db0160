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
from scipy.sparse.csgraph import csgraph_from_dense, dijkstra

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
    "sequences_from_dataset",
    "PEER",
    "ARROW",
]

#: dimension of the second sequence of a pair in an edge-cost matrix ``(sequence, peer)``
PEER = D.PEER
#: the arrow used in path text ("s7 → s4 → s3")
ARROW = " → "
_RTOL = 1e-12


@dataclass
class AlignmentGraph:
    """The complete graph of pairwise alignments of a set of sequences.

    Attributes
    ----------
    names : list of str
        The sequences (nodes), in order.
    lengths : list of int
        Number of frames of each sequence.
    cost : ndarray (n, n)
        Edge weights: symmetric, zero diagonal, ``inf`` where a pair was not aligned.
    results : dict of (int, int) to DTW result
        The alignment of every computed pair ``(i, j)``, ``i < j``, of ``dtw(seq_i, seq_j)``.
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
        return self.names.index(check_name("name", str(name), self.names))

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
        """Edge costs as a labelled ``(sequence, peer)`` array (``NaN`` where not aligned)."""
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
    for name, x in iter_sequences(trajectories, "trajectory"):
        filled += int((~np.isfinite(x).all(axis=1)).sum())
        out[name] = _fill_missing(name, x)
    return out, filled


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
    from .pairwise import pairwise_alignments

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
    try:
        results = pairwise_alignments(arrays, pairs=index_pairs, names=names, weights=weights,
                                      return_path=True, step_pattern=step_pattern, **dtw_kwargs)
        unaligned = []
    except ValueError as err:
        if not _no_path(err):
            raise
        # a window or step pattern leaves some pairs without a path: align the others one by one
        # and leave these out of the graph (no edge); the graph's paths go around them
        results, unaligned = {}, []
        for pair in index_pairs:
            try:
                results.update(pairwise_alignments(arrays, pairs=[pair], names=names, weights=weights,
                                                   return_path=True, step_pattern=step_pattern,
                                                   **{**dtw_kwargs, "n_jobs": 1}))
            except ValueError as err_pair:
                if not _no_path(err_pair):
                    raise
                unaligned.append((names[pair[0]], names[pair[1]]))
    cost = np.full((n, n), np.inf)
    np.fill_diagonal(cost, 0.0)
    for (i, j), res in results.items():
        c = float(res.normalized_cost if normalized else res.cost)
        if normalized and np.isnan(c):
            raise ValueError(f"normalized=True needs a step pattern with a length-normalised cost "
                             f"(symmetric2, symmetricP1); got step_pattern={res.step_pattern!r}.")
        if not np.isfinite(c) or c < 0:
            raise ValueError(f"the alignment of {names[i]!r} and {names[j]!r} has cost {c!r}.")
        cost[i, j] = cost[j, i] = c
    params = {"weights": weights if isinstance(weights, str) else tuple(float(w) for w in weights),
              "step_pattern": step_pattern, **dtw_kwargs, "unaligned_pairs": unaligned}
    return AlignmentGraph(names, [len(a) for a in arrays], cost, dict(results), bool(normalized), params)


def _no_path(err: ValueError) -> bool:
    text = str(err)
    return "no warping path" in text or "window too narrow" in text


def _distances_and_predecessors(graph: AlignmentGraph, source: int) -> tuple[np.ndarray, np.ndarray]:
    c = graph.cost.copy()
    np.fill_diagonal(c, np.inf)  # csgraph_from_dense: inf = no edge, explicit zeros stay edges
    dist, pred = dijkstra(csgraph_from_dense(c, null_value=np.inf), directed=False, indices=source,
                          return_predecessors=True)
    pred = pred.astype(np.int64)
    # on a tie between the direct edge and a chain, take the direct edge
    for v in range(len(dist)):
        if v != source and np.isfinite(graph.cost[source, v]) and graph.cost[source, v] <= dist[v] * (1 + _RTOL):
            pred[v] = source
    return dist, pred


def _walk(pred: np.ndarray, root: int, v: int) -> list[int]:
    chain = [v]
    while chain[-1] != root:
        p = int(pred[chain[-1]])
        if p < 0:
            return []
        chain.append(p)
    return chain


def shortest_path(graph: AlignmentGraph, source: str, target: str) -> list[str]:
    """The cheapest chain of sequences from ``source`` to ``target`` (both included)."""
    s, t = graph.index(source), graph.index(target)
    _, pred = _distances_and_predecessors(graph, t)
    chain = _walk(pred, t, s)
    if not chain:
        raise ValueError(f"no path from {source!r} to {target!r}: the graph is not connected.")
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
            raise ValueError(f"no path from {name!r} to {reference!r}: the graph is not connected.")
        out[name] = ([graph.names[k] for k in chain], float(dist[v]))
    return out


def path_text(path: Sequence[str]) -> str:
    """A path as the paper writes it: ``path_text(["s7", "s4", "s3"]) == "s7 → s4 → s3"``."""
    return ARROW.join(str(p) for p in path)


def medoid(graph: AlignmentGraph) -> str:
    """The sequence whose shortest-path distances to all others have the smallest sum."""
    c = graph.cost.copy()
    np.fill_diagonal(c, np.inf)
    dist = dijkstra(csgraph_from_dense(c, null_value=np.inf), directed=False)
    return graph.names[int(np.argmin(dist.sum(axis=1)))]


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
        cost += float(graph.cost[graph.index(reference), graph.index(source)])
    return WarpAlongPath(path, h, raw, cost, tm.frozen_fraction(raw))
