"""Consensus warps: the time map to the reference averaged over the routes of the alignment graph.

A sequence's warp to the reference carries the errors of one pairwise DTW. Routed through
another sequence ``r`` (``source → r → reference``) it carries those of two other alignments,
which are largely independent of the direct one. :func:`consensus_warp` averages the time maps
of the direct route and of the routes through each of up to ``n_pivots`` other sequences (those
with the cheapest edges to the reference), so the independent errors partly cancel. The mean of
monotone maps that run corner to corner is again one, so the result is a proper time map; the
raw (many-to-one) correspondences are averaged the same way, and ``frozen_fraction`` is that of
the average (``route_frozen_fraction`` says how much the single routes freeze).

On the word-timing benchmark (``benchmarks/bench_word_timing.py``) this is where the graph
helps: with ``symmetric1`` costs the shortest path is the direct edge for every pair, so the
shortest-path tree equals direct alignment, while the consensus of the graph's two-step routes
lowers the boundary error of every audio+face setting tried.

Examples
--------
>>> import numpy as np
>>> from dynmodel.alignment.graph import alignment_graph
>>> t = np.linspace(0, 1, 40)[:, None]
>>> g = alignment_graph({f"s{k}": np.sin(6 * t ** (1 + 0.1 * k)) for k in range(5)}, weights=(1, 0, 0))
>>> w = consensus_warp(g, "s3", "s0")
>>> w.routes
4
>>> bool(np.all(np.diff(w.time_map) > 0)), float(w.time_map[0]), float(w.time_map[-1])
(True, 0.0, 39.0)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import check_int, check_name
from . import timemap as tm
from .graph import AlignmentGraph, PathsOnDemand, WarpAlongPath, warp_along_path

__all__ = ["ConsensusWarp", "consensus_warp", "consensus_pivots", "N_PIVOTS"]

#: Routes through at most this many other sequences are averaged (a cost bound: ``n_pivots``
#: warping paths per sequence, not ``n``; all of them for the 11 bundled clips).
N_PIVOTS = 10


@dataclass
class ConsensusWarp(WarpAlongPath):
    """A :class:`~dynmodel.alignment.graph.WarpAlongPath` averaged over several routes.

    Attributes
    ----------
    path : list of str
        ``[source, reference]`` (the direct route; the others go through one pivot each).
    time_map, raw_time_map : ndarray (N,)
        The mean of the routes' time maps and raw correspondences.
    cost : float
        The direct edge's cost.
    frozen_fraction : float
        Frozen fraction of the averaged raw correspondence.
    routes : int
        Number of routes averaged (the direct one included).
    pivots : list of str
        The sequences the other routes go through.
    route_frozen_fraction : float
        Mean frozen fraction of the single routes' raw correspondences.
    """

    routes: int = 1
    pivots: list = None
    route_frozen_fraction: float = 0.0


def consensus_pivots(graph: AlignmentGraph, source: str, reference: str, n_pivots: int = N_PIVOTS) -> list[str]:
    """The sequences a consensus warp routes through: the cheapest edges to the reference.

    Parameters
    ----------
    graph : AlignmentGraph
    source, reference : str
        Sequence names.
    n_pivots : int
        At most this many (sequences without an edge to both ends are skipped).

    Returns
    -------
    list of str
        Ordered by the cost of their edge to ``reference``, ties by name.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.alignment.graph import alignment_graph
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> g = alignment_graph({k: np.sin(6 * t ** p) for k, p in [("a", 1), ("b", 1.1), ("c", 1.5), ("d", 1.2)]},
    ...                     weights=(1, 0, 0))
    >>> consensus_pivots(g, "c", "a", n_pivots=1)
    ['b']
    """
    check_name("source", str(source), graph.names)
    check_name("reference", str(reference), graph.names)
    n_pivots = check_int("n_pivots", n_pivots, low=0)
    i, j = graph.index(source), graph.index(reference)
    cost = graph.cost_between  # a sparse graph's CSR cost holds no inf: read it through the graph
    candidates = [(cost(k, j), name) for k, name in enumerate(graph.names)
                  if k not in (i, j) and np.isfinite(cost(k, j)) and np.isfinite(cost(i, k))]
    return [name for _, name in sorted(candidates)[:n_pivots]]


def consensus_warp(graph: AlignmentGraph, source: str, reference: str, n_pivots: int = N_PIVOTS,
                   smooth: bool = True, warp: Callable | None = None) -> ConsensusWarp:
    """The mean warp of ``source`` to ``reference`` over the direct route and the routes via one pivot.

    Parameters
    ----------
    graph : AlignmentGraph
        A graph with the edges of the routes (a complete graph has all of them).
    source, reference : str
        Sequence names.
    n_pivots : int
        Routes through at most this many other sequences (:func:`consensus_pivots`); 0: the
        direct route alone.
    smooth : bool
        Monotone-spline edge maps (as :func:`~dynmodel.alignment.graph.warp_along_path`).
    warp : callable, optional
        ``warp(path) -> WarpAlongPath``, e.g. a cache of composed paths (default:
        :func:`~dynmodel.alignment.graph.warp_along_path` on ``graph``).

    Returns
    -------
    ConsensusWarp

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.alignment.graph import alignment_graph, warp_along_path
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> g = alignment_graph({k: np.sin(6 * t ** p) for k, p in [("a", 1), ("b", 1.1), ("c", 1.5)]},
    ...                     weights=(1, 0, 0))
    >>> w = consensus_warp(g, "c", "a")
    >>> mean = (warp_along_path(g, ["c", "a"]).time_map + warp_along_path(g, ["c", "b", "a"]).time_map) / 2
    >>> w.routes, w.pivots, bool(np.allclose(w.time_map, mean))
    (2, ['b'], True)
    """
    source, reference = str(source), str(reference)
    pivots = consensus_pivots(graph, source, reference, n_pivots)
    if warp is None:
        def warp(path):
            return warp_along_path(graph, path, smooth=smooth)
    if source == reference:
        direct = warp([reference])
        return ConsensusWarp(direct.path, direct.time_map, direct.raw_time_map, 0.0, direct.frozen_fraction,
                             routes=1, pivots=[], route_frozen_fraction=direct.frozen_fraction)
    paths = [[source, reference]] + [[source, r, reference] for r in pivots]
    if isinstance(graph.results, PathsOnDemand):  # the warping paths of every edge used, in a thread pool
        graph.results.compute(sorted({tuple(sorted((graph.index(a), graph.index(b))))
                                      for p in paths for a, b in zip(p[:-1], p[1:])}))
    warps = [warp(p) for p in paths]
    h = np.mean([w.time_map for w in warps], axis=0)
    raw = np.mean([w.raw_time_map for w in warps], axis=0)
    return ConsensusWarp(paths[0], h, raw, float(warps[0].cost), tm.frozen_fraction(raw), routes=len(paths),
                         pivots=pivots, route_frozen_fraction=float(np.mean([w.frozen_fraction for w in warps])))
