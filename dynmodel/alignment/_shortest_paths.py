"""Numba kernels of the all-pairs shortest-path distances of an alignment graph (private).

:func:`dynmodel.alignment.graph.medoid` needs, for every sequence, the sum of its shortest-path
distances to all others: ``n`` single-source problems. scipy's ``dijkstra`` solves them one
after the other, with the GIL held (22 s for the complete graph of 1,000 sequences). Here each
source is one call of a kernel that releases the GIL, run in a thread pool:

- :func:`dense_distances`: Dijkstra without a heap, ``O(n²)`` per source (the best order for a
  complete graph: scanning a row of the cost matrix costs what relaxing its edges does);
- :func:`sparse_distances`: Dijkstra with a binary heap on a CSR graph, ``O(E log n)`` per
  source (the k-nearest-neighbour graphs of large corpora).

Both give bitwise scipy's distances: a node's distance is the minimum, over the nodes settled
before it, of their distance plus the edge (floating-point addition of non-negative costs never
decreases, so nodes settled later cannot lower it), which does not depend on how ties in the
settling order are broken.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def dense_distances(cost, sources, out):
    """``out[k]`` = distances from ``sources[k]`` in the graph of ``cost`` (inf = no edge; diagonal ignored)."""
    n = cost.shape[0]
    done = np.empty(n, np.bool_)
    for k in range(sources.shape[0]):
        s = sources[k]
        dist = out[k]
        for v in range(n):
            dist[v] = np.inf
            done[v] = False
        dist[s] = 0.0
        u = s
        best = 0.0
        while u >= 0:
            done[u] = True
            row = cost[u]
            nxt = -1
            nbest = np.inf
            # relax u's edges and find the next node to settle in the same pass
            for v in range(n):
                if not done[v]:
                    c = best + row[v]
                    d = dist[v]
                    if c < d:
                        d = c
                        dist[v] = c
                    if d < nbest:
                        nbest = d
                        nxt = v
            u = nxt
            best = nbest


@nb.njit(cache=True, nogil=True)
def sparse_distances(indptr, indices, data, sources, out):
    """As :func:`dense_distances` on a symmetric CSR graph (``indptr``, ``indices``, ``data``):
    :func:`sparse_distances_bounded` with an infinite margin, so that no source is ever pruned
    (``best * inf`` is inf, or nan for a zero sum: the bound test is false either way) and every
    row is complete, the same bits."""
    complete = np.empty(sources.shape[0], np.bool_)
    best = np.full(1, np.inf)
    sparse_distances_bounded(indptr, indices, data, sources, out, complete, best, np.inf)


@nb.njit(cache=True, nogil=True)
def sparse_distances_bounded(indptr, indices, data, sources, out, complete, best, margin):
    """:func:`sparse_distances`, stopping a source as soon as it cannot have the smallest sum.

    While Dijkstra settles the nodes in increasing distance ``d``, the sum of the distances of a
    source is at least (sum of those settled) + (nodes left) * ``d``; once that bound exceeds
    ``best[0] * margin`` (the smallest complete sum so far, with a margin for the order of the
    summation) the source is dropped (``complete[k] = False``, its row left partial). A complete
    row is bitwise :func:`sparse_distances`' row. ``best`` is shared by the threads (a stale
    value only prunes less).
    """
    n = indptr.shape[0] - 1
    done = np.empty(n, np.bool_)
    cap = indices.shape[0] + n + 1
    heap_d = np.empty(cap)
    heap_v = np.empty(cap, np.int64)
    for k in range(sources.shape[0]):
        s = sources[k]
        dist = out[k]
        for v in range(n):
            dist[v] = np.inf
            done[v] = False
        dist[s] = 0.0
        size = 1
        heap_d[0] = 0.0
        heap_v[0] = s
        settled = 0
        partial = 0.0
        complete[k] = True
        while size > 0:
            d = heap_d[0]
            u = heap_v[0]
            size -= 1
            if size > 0:
                ld = heap_d[size]
                lv = heap_v[size]
                i = 0
                while True:
                    c = 2 * i + 1
                    if c >= size:
                        break
                    if c + 1 < size and heap_d[c + 1] < heap_d[c]:
                        c += 1
                    if heap_d[c] < ld:
                        heap_d[i] = heap_d[c]
                        heap_v[i] = heap_v[c]
                        i = c
                    else:
                        break
                heap_d[i] = ld
                heap_v[i] = lv
            if done[u] or d > dist[u]:
                continue
            done[u] = True
            settled += 1
            partial += d
            if partial + (n - settled) * d > best[0] * margin:
                complete[k] = False
                break
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                if done[v] or v == u:
                    continue
                c = d + data[e]
                if c < dist[v]:
                    dist[v] = c
                    i = size
                    size += 1
                    while i > 0:
                        p = (i - 1) // 2
                        if heap_d[p] > c:
                            heap_d[i] = heap_d[p]
                            heap_v[i] = heap_v[p]
                            i = p
                        else:
                            break
                    heap_d[i] = c
                    heap_v[i] = v
        if complete[k]:
            total = 0.0
            for v in range(n):
                total += dist[v]
            if total < best[0]:
                best[0] = total
