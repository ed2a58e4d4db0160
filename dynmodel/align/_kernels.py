"""Numba kernels of dynamic time warping (private; the public layer is :mod:`dynmodel.align.dtw`).

The accumulated cost is computed along anti-diagonals ``d = i + j``: the cells of one diagonal
do not depend on each other, so the inner loops have no loop-carried dependency and vectorise
(SIMD), instead of waiting on the cell to the left as a row-by-row recursion does. Three (four
for the slope-constrained pattern) diagonals of accumulated cost are kept, each indexed by ``i``
with two guard cells of ``+inf`` on both sides, so the distance-only kernel needs memory linear
in the length of the shorter sequence (the caller puts it first). The path kernel also stores
one step code (int8) per cell of the window, packed by diagonal, and backtracks.

Layout: a sequence enters as ``(n_features, n_frames)`` C-contiguous float64 (one row per
feature, so the loops over a diagonal read contiguous memory); ``y`` is reversed in time so that
cell ``(i, d - i)`` reads ``y_reversed[N - 1 - d + i]``, contiguous in ``i``. Features are split
in groups (signal, 1st derivative, 2nd derivative) with one weight each: the local cost of a
cell is ``sum_g w_g * s_g`` with ``s_g`` the squared Euclidean distance between the group's
features (``sqeuclidean``) or its square root (``euclidean``).

A window is given as one column range ``[row_lo[i], row_hi[i]]`` per row, both non-decreasing
in ``i``; then every anti-diagonal meets the window in one interval of rows (see
:func:`diagonal_bounds`), which lets the guard cells stand in for the outside of the window.

Conventions (those of dtw-python, which the tests check): ``C(0, 0) = d(0, 0)``; among equal
candidate costs the first step of the pattern wins (diagonal, then ``(i, j-1)``, then
``(i-1, j)``; for ``symmetricP1`` the ``(i-1, j-2)`` branch, diagonal, ``(i-2, j-1)``); the
intermediate cells of a multi-step move contribute their local cost even if they lie outside
the window (only the cell a move starts from must be inside).
"""

from __future__ import annotations

import numba as nb
import numpy as np

SYMMETRIC1 = 0
SYMMETRIC2 = 1
SYMMETRIC_P1 = 2

_PAD = 2  # guard cells on each side of a diagonal buffer


NO_WINDOW = 0
SAKOE_CHIBA = 1
ITAKURA = 2


@nb.njit(cache=True)
def window_rows(kind, m, n, band):
    """Column range ``[lo[i], hi[i]]`` of each row of an ``m`` by ``n`` window (may be empty).

    Sakoe-Chiba: ``|i - j| <= band``. Itakura: dtw-python's parallelogram (slopes 1/2 and 2)
    in 0-based indices: ``j <= 2i``, ``i <= 2j + 1``, ``i >= m - 2n + 2j``, ``j > n - 2m + 2i``.
    """
    lo = np.empty(m, np.int64)
    hi = np.empty(m, np.int64)
    for i in range(m):
        if kind == SAKOE_CHIBA:
            lo[i] = max(0, i - band)
            hi[i] = min(n - 1, i + band)
        elif kind == ITAKURA:
            lo[i] = max(0, i // 2, n - 2 * m + 2 * i + 1)
            hi[i] = min(n - 1, 2 * i, (i - m + 2 * n) // 2)
        else:
            lo[i] = 0
            hi[i] = n - 1
    return lo, hi


@nb.njit(cache=True)
def diagonal_bounds(row_lo, row_hi, n_cols):
    """For each anti-diagonal ``d = i + j`` the rows ``[lo[d], hi[d]]`` of its window cells."""
    n_rows = row_lo.shape[0]
    nd = n_rows + n_cols - 1
    lo = np.empty(nd, np.int64)
    hi = np.empty(nd, np.int64)
    a = 0
    b = -1
    for d in range(nd):
        while a < n_rows and a + row_hi[a] < d:
            a += 1
        while b + 1 < n_rows and b + 1 + row_lo[b + 1] <= d:
            b += 1
        lo[d] = a
        hi[d] = b
    return lo, hi


@nb.njit(cache=True)
def transpose_window(row_lo, row_hi, n_cols):
    """Column ranges ``[col_lo[j], col_hi[j]]`` (in rows) of a monotone row-range window."""
    n_rows = row_lo.shape[0]
    col_lo = np.empty(n_cols, np.int64)
    col_hi = np.empty(n_cols, np.int64)
    a = 0
    b = -1
    for j in range(n_cols):
        while a < n_rows and row_hi[a] < j:
            a += 1
        while b + 1 < n_rows and row_lo[b + 1] <= j:
            b += 1
        col_lo[j] = a
        col_hi[j] = b
    return col_lo, col_hi


@nb.njit(cache=True)
def _local_costs(out, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi):
    """``out[i + PAD]`` = local cost of cell ``(i, d - i)`` for ``i`` in ``[lo, hi]``."""
    off = yr.shape[1] - 1 - d
    n_groups = group_weight.shape[0]
    for i in range(lo, hi + 1):
        out[i + _PAD] = 0.0
    for g in range(n_groups):
        k0 = group_start[g]
        xk = x[k0]
        yk = yr[k0]
        for i in range(lo, hi + 1):
            t = xk[i] - yk[off + i]
            tmp[i] = t * t
        for k in range(k0 + 1, group_start[g + 1]):
            xk = x[k]
            yk = yr[k]
            for i in range(lo, hi + 1):
                t = xk[i] - yk[off + i]
                tmp[i] += t * t
        w = group_weight[g]
        if take_sqrt:
            for i in range(lo, hi + 1):
                out[i + _PAD] += w * np.sqrt(tmp[i])
        else:
            for i in range(lo, hi + 1):
                out[i + _PAD] += w * tmp[i]


@nb.njit(cache=True)
def _guard(buf, lo, hi):
    buf[lo] = np.inf
    buf[lo + 1] = np.inf
    buf[hi + _PAD + 1] = np.inf
    buf[hi + _PAD + 2] = np.inf


@nb.njit(cache=True)
def _local_extended(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi, m, n):
    """Local costs of diagonal ``d`` on ``[lo - 1, hi + 1]`` within the matrix, +inf around."""
    vlo = max(0, d - n + 1)
    vhi = min(m - 1, d)
    elo = max(lo - 1, vlo)
    ehi = min(hi + 1, vhi)
    for i in range(lo - _PAD, hi + _PAD + 1):
        if i + _PAD >= 0 and i + _PAD < lcur.shape[0]:
            lcur[i + _PAD] = np.inf
    _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, elo, ehi)


@nb.njit(cache=True)
def _univariate_sq_distance(x, yr, w, pattern, dlo, dhi):
    """Fast path: one feature, squared difference, symmetric1/2; returns ``C(M-1, N-1)``."""
    m = x.shape[0]
    n = yr.shape[0]
    c2 = np.full(m + 2 * _PAD, np.inf)
    c1 = np.full(m + 2 * _PAD, np.inf)
    c0 = np.full(m + 2 * _PAD, np.inf)
    t = x[0] - yr[n - 1]
    c0[_PAD] = w * (t * t)
    _guard(c0, 0, 0)
    for d in range(1, m + n - 1):
        c2, c1, c0 = c1, c0, c2
        lo = dlo[d]
        hi = dhi[d]
        off = n - 1 - d
        if pattern == SYMMETRIC1:
            for i in range(lo, hi + 1):
                t = x[i] - yr[off + i]
                a = c2[i + 1]
                b = c1[i + 2]
                c = c1[i + 1]
                a = b if b < a else a
                a = c if c < a else a
                c0[i + 2] = w * (t * t) + a
        else:
            for i in range(lo, hi + 1):
                t = x[i] - yr[off + i]
                ll = w * (t * t)
                a = c2[i + 1] + 2.0 * ll
                b = c1[i + 2] + ll
                c = c1[i + 1] + ll
                a = b if b < a else a
                a = c if c < a else a
                c0[i + 2] = a
        _guard(c0, lo, hi)
    return c0[m - 1 + _PAD]


@nb.njit(cache=True, nogil=True)
def distance(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi):
    """Accumulated cost ``C(M-1, N-1)`` in O(M) memory (``+inf`` if no path reaches it)."""
    nf, m = x.shape
    n = yr.shape[1]
    if nf == 1 and not take_sqrt and pattern != SYMMETRIC_P1:
        return _univariate_sq_distance(x[0], yr[0], group_weight[0], pattern, dlo, dhi)
    size = m + 2 * _PAD
    c3 = np.full(size, np.inf)
    c2 = np.full(size, np.inf)
    c1 = np.full(size, np.inf)
    c0 = np.full(size, np.inf)
    lcur = np.full(size, np.inf)
    lprev = np.full(size, np.inf)
    tmp = np.empty(m)
    if pattern == SYMMETRIC_P1:
        _local_extended(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, 0, 0, 0, m, n)
    else:
        _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, 0, 0, 0)
    c0[_PAD] = lcur[_PAD]
    _guard(c0, 0, 0)
    for d in range(1, m + n - 1):
        c3, c2, c1, c0 = c2, c1, c0, c3
        lo = dlo[d]
        hi = dhi[d]
        if pattern == SYMMETRIC1:
            _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi)
            for i in range(lo, hi + 1):
                a = c2[i + 1]
                b = c1[i + 2]
                c = c1[i + 1]
                a = b if b < a else a
                a = c if c < a else a
                c0[i + 2] = lcur[i + 2] + a
        elif pattern == SYMMETRIC2:
            _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi)
            for i in range(lo, hi + 1):
                ll = lcur[i + 2]
                a = c2[i + 1] + 2.0 * ll
                b = c1[i + 2] + ll
                c = c1[i + 1] + ll
                a = b if b < a else a
                a = c if c < a else a
                c0[i + 2] = a
        else:
            lprev, lcur = lcur, lprev
            _local_extended(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi, m, n)
            for i in range(lo, hi + 1):
                ll = lcur[i + 2]
                a = (c3[i + 1] + 2.0 * lprev[i + 2]) + ll
                b = c2[i + 1] + 2.0 * ll
                c = (c3[i] + 2.0 * lprev[i + 1]) + ll
                a = b if b < a else a
                a = c if c < a else a
                c0[i + 2] = a
        _guard(c0, lo, hi)
    return c0[m - 1 + _PAD]


@nb.njit(cache=True, nogil=True)
def distance_and_path(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi):
    """Accumulated cost and the optimal warping path ``(K, 2)`` from ``(0, 0)`` to the corner."""
    nf, m = x.shape
    n = yr.shape[1]
    nd = m + n - 1
    offsets = np.empty(nd + 1, np.int64)
    offsets[0] = 0
    for d in range(nd):
        offsets[d + 1] = offsets[d] + max(0, dhi[d] - dlo[d] + 1)
    steps = np.zeros(offsets[nd], np.int8)
    size = m + 2 * _PAD
    c3 = np.full(size, np.inf)
    c2 = np.full(size, np.inf)
    c1 = np.full(size, np.inf)
    c0 = np.full(size, np.inf)
    lcur = np.full(size, np.inf)
    lprev = np.full(size, np.inf)
    tmp = np.empty(m)
    if pattern == SYMMETRIC_P1:
        _local_extended(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, 0, 0, 0, m, n)
    else:
        _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, 0, 0, 0)
    c0[_PAD] = lcur[_PAD]
    _guard(c0, 0, 0)
    for d in range(1, nd):
        c3, c2, c1, c0 = c2, c1, c0, c3
        lo = dlo[d]
        hi = dhi[d]
        base = offsets[d] - lo
        if pattern == SYMMETRIC_P1:
            lprev, lcur = lcur, lprev
            _local_extended(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi, m, n)
            for i in range(lo, hi + 1):
                ll = lcur[i + 2]
                a = (c3[i + 1] + 2.0 * lprev[i + 2]) + ll
                b = c2[i + 1] + 2.0 * ll
                c = (c3[i] + 2.0 * lprev[i + 1]) + ll
                s = 1
                if b < a:
                    a = b
                    s = 2
                if c < a:
                    a = c
                    s = 3
                c0[i + 2] = a
                steps[base + i] = s
        else:
            _local_costs(lcur, tmp, x, yr, group_start, group_weight, take_sqrt, d, lo, hi)
            wd = 1.0 if pattern == SYMMETRIC1 else 2.0
            for i in range(lo, hi + 1):
                ll = lcur[i + 2]
                a = c2[i + 1] + wd * ll
                b = c1[i + 2] + ll
                c = c1[i + 1] + ll
                s = 1
                if b < a:
                    a = b
                    s = 2
                if c < a:
                    a = c
                    s = 3
                c0[i + 2] = a
                steps[base + i] = s
        _guard(c0, lo, hi)
    cost = c0[m - 1 + _PAD]
    path = np.empty((nd, 2), np.int64)
    if not np.isfinite(cost):
        return cost, path[:0]
    i = m - 1
    j = n - 1
    k = 0
    path[0, 0] = i
    path[0, 1] = j
    while i > 0 or j > 0:
        d = i + j
        s = steps[offsets[d] + i - dlo[d]]
        if pattern == SYMMETRIC_P1:
            if s == 1:
                j -= 1
                k += 1
                path[k, 0] = i
                path[k, 1] = j
                i -= 1
                j -= 1
            elif s == 2:
                i -= 1
                j -= 1
            else:
                i -= 1
                k += 1
                path[k, 0] = i
                path[k, 1] = j
                i -= 1
                j -= 1
        else:
            if s == 1:
                i -= 1
                j -= 1
            elif s == 2:
                j -= 1
            else:
                i -= 1
        k += 1
        path[k, 0] = i
        path[k, 1] = j
    return cost, path[: k + 1][::-1].copy()


@nb.njit(cache=True, parallel=True)
def pairwise_distances(flat, flat_reversed, starts, lengths, n_features, pairs, group_start,
                       pair_weights, take_sqrt, pattern, window, band):
    """Accumulated costs of the pairs ``(a, b)`` of sequences stored end to end in ``flat``.

    Sequence ``s`` is the C-contiguous ``(n_features, lengths[s])`` block starting at
    ``starts[s]`` of ``flat``; ``flat_reversed`` holds each block reversed in time at the same
    place. Each pair is aligned with the shorter sequence first (memory linear in it); the window
    is built in the ``(a, b)`` orientation and transposed when the pair is swapped, so the result
    equals ``distance`` on ``(a, b)``. ``pair_weights[p]`` are the group weights of pair ``p``.
    Unreachable corners give ``+inf``.
    """
    n_pairs = pairs.shape[0]
    out = np.empty(n_pairs)
    for p in nb.prange(n_pairs):
        a = pairs[p, 0]
        b = pairs[p, 1]
        ma = lengths[a]
        mb = lengths[b]
        row_lo, row_hi = window_rows(window, ma, mb, band)
        if ma <= mb:
            x = flat[starts[a] : starts[a] + n_features * ma].reshape((n_features, ma))
            yr = flat_reversed[starts[b] : starts[b] + n_features * mb].reshape((n_features, mb))
            dlo, dhi = diagonal_bounds(row_lo, row_hi, mb)
        else:
            x = flat[starts[b] : starts[b] + n_features * mb].reshape((n_features, mb))
            yr = flat_reversed[starts[a] : starts[a] + n_features * ma].reshape((n_features, ma))
            col_lo, col_hi = transpose_window(row_lo, row_hi, mb)
            dlo, dhi = diagonal_bounds(col_lo, col_hi, ma)
        out[p] = distance(x, yr, group_start, pair_weights[p], take_sqrt, pattern, dlo, dhi)
    return out
