"""Numba kernels of dynamic time warping (private; the public layer is :mod:`dynmodel.alignment.dtw`).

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

Hot paths: one feature with the squared difference computes the local cost inside the DP loop
(one pass per diagonal); several features in one group (classic DTW on multivariate data)
accumulate up to 8 features per pass and join the last 4 with the DP step (2 or 3 features are
padded with zero rows to 4); weighted groups, the Euclidean metric, ``symmetricP1`` and the path kernel
write the local costs of a diagonal first, then take the DP step. Every variant sums the
squared differences in feature order, so all give bitwise the same costs (and scipy's).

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


# ---------------------------------------------------------------------------------------------
# Inner loops over one diagonal. Each is its own function (LLVM vectorises it on its own; inlined
# into the diagonal loop it does not). They take whole 2-D arrays and row numbers rather than
# views (making a view per diagonal costs more than a short diagonal's arithmetic) and index
# with unsigned integers (no negative-index wraparound test in the loop). Every loop runs over a
# multiple of _LANES cells, and at least _MIN_TRIP: the few cells computed past the end of a
# diagonal land in padding and are never read (the guard cells are written afterwards), which
# spares the scalar loops that LLVM runs for remainders and for short trip counts (a 16-cell
# diagonal took 2.3 ns per cell in scalar code, 0.8 in vector code).
#
# Buffers: ``c`` (4, size) holds the accumulated cost of diagonals d, d-1, d-2, d-3 in rows
# ``r0..r3``; ``w`` (3, size) holds local costs of diagonals d and d-1 (rows ``l0``, ``l1``) and a
# scratch row (``_TMP``). Position ``i + 2`` of a row is row ``i`` of the matrix.

_LANES = 8
_MIN_TRIP = 32  # LLVM's vector loop needs about 20 iterations; shorter loops would run scalar
_PADCOLS = _MIN_TRIP + _LANES  # zero columns after each sequence (room for the junk cells)
_U1 = np.uint64(1)
_U2 = np.uint64(2)
_TMP = 2


@nb.njit(cache=True)
def _padded(n_len):
    if n_len <= 0:
        return np.uint64(0)
    return np.uint64(max((n_len + _LANES - 1) // _LANES * _LANES, _MIN_TRIP))


@nb.njit(cache=True)
def _sq_diff(w, r, o_w, x, yr, f, o_x, o_y, n):
    for k in range(n):
        t = x[f, o_x + k] - yr[f, o_y + k]
        w[r, o_w + k] = t * t


@nb.njit(cache=True)
def _sq_diff_add(w, r, o_w, x, yr, f, o_x, o_y, n):
    for k in range(n):
        t = x[f, o_x + k] - yr[f, o_y + k]
        w[r, o_w + k] += t * t


@nb.njit(cache=True)
def _sq_diff_add4(w, r, o_w, x, yr, f, o_x, o_y, n):
    # same summation order as one feature at a time (bitwise equal to scipy's cdist)
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        w[r, o_w + k] = (((w[r, o_w + k] + t0 * t0) + t1 * t1) + t2 * t2) + t3 * t3


@nb.njit(cache=True)
def _sq_diff2(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        w[r, o_w + k] = t0 * t0 + t1 * t1


@nb.njit(cache=True)
def _sq_diff3(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        w[r, o_w + k] = (t0 * t0 + t1 * t1) + t2 * t2


@nb.njit(cache=True)
def _sq_diff4(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        w[r, o_w + k] = ((t0 * t0 + t1 * t1) + t2 * t2) + t3 * t3


@nb.njit(cache=True)
def _sq_diff5(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    f4 = f + 4
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        t4 = x[f4, o_x + k] - yr[f4, o_y + k]
        w[r, o_w + k] = (((t0 * t0 + t1 * t1) + t2 * t2) + t3 * t3) + t4 * t4


@nb.njit(cache=True)
def _sq_diff6(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    f4 = f + 4
    f5 = f + 5
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        t4 = x[f4, o_x + k] - yr[f4, o_y + k]
        t5 = x[f5, o_x + k] - yr[f5, o_y + k]
        w[r, o_w + k] = ((((t0 * t0 + t1 * t1) + t2 * t2) + t3 * t3) + t4 * t4) + t5 * t5


@nb.njit(cache=True)
def _sq_diff7(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    f4 = f + 4
    f5 = f + 5
    f6 = f + 6
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        t4 = x[f4, o_x + k] - yr[f4, o_y + k]
        t5 = x[f5, o_x + k] - yr[f5, o_y + k]
        t6 = x[f6, o_x + k] - yr[f6, o_y + k]
        acc = ((t0 * t0 + t1 * t1) + t2 * t2) + t3 * t3
        w[r, o_w + k] = ((acc + t4 * t4) + t5 * t5) + t6 * t6


@nb.njit(cache=True)
def _sq_diff8(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    f4 = f + 4
    f5 = f + 5
    f6 = f + 6
    f7 = f + 7
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        t4 = x[f4, o_x + k] - yr[f4, o_y + k]
        t5 = x[f5, o_x + k] - yr[f5, o_y + k]
        t6 = x[f6, o_x + k] - yr[f6, o_y + k]
        t7 = x[f7, o_x + k] - yr[f7, o_y + k]
        acc = ((t0 * t0 + t1 * t1) + t2 * t2) + t3 * t3
        w[r, o_w + k] = (((acc + t4 * t4) + t5 * t5) + t6 * t6) + t7 * t7


@nb.njit(cache=True)
def _sq_diff_add8(w, r, o_w, x, yr, f, o_x, o_y, n):
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    f4 = f + 4
    f5 = f + 5
    f6 = f + 6
    f7 = f + 7
    for k in range(n):
        t0 = x[f, o_x + k] - yr[f, o_y + k]
        t1 = x[f1, o_x + k] - yr[f1, o_y + k]
        t2 = x[f2, o_x + k] - yr[f2, o_y + k]
        t3 = x[f3, o_x + k] - yr[f3, o_y + k]
        t4 = x[f4, o_x + k] - yr[f4, o_y + k]
        t5 = x[f5, o_x + k] - yr[f5, o_y + k]
        t6 = x[f6, o_x + k] - yr[f6, o_y + k]
        t7 = x[f7, o_x + k] - yr[f7, o_y + k]
        acc = (((w[r, o_w + k] + t0 * t0) + t1 * t1) + t2 * t2) + t3 * t3
        w[r, o_w + k] = (((acc + t4 * t4) + t5 * t5) + t6 * t6) + t7 * t7


@nb.njit(cache=True)
def _sq_diff_first(w, r, o_w, x, yr, f, width, o_x, o_y, n):
    """Write the squared distance over features ``f .. f + width - 1`` (``width`` 1 to 8)."""
    if width == 1:
        _sq_diff(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 2:
        _sq_diff2(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 3:
        _sq_diff3(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 4:
        _sq_diff4(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 5:
        _sq_diff5(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 6:
        _sq_diff6(w, r, o_w, x, yr, f, o_x, o_y, n)
    elif width == 7:
        _sq_diff7(w, r, o_w, x, yr, f, o_x, o_y, n)
    else:
        _sq_diff8(w, r, o_w, x, yr, f, o_x, o_y, n)


@nb.njit(cache=True)
def _fused4(c, r0, r1, r2, w, l0, has_acc, x, yr, f, g, lo, o_y, n, wd, sym1):
    """The last 4 features of the local cost and the DP step of symmetric1/2, in one pass."""
    f1 = f + 1
    f2 = f + 2
    f3 = f + 3
    if sym1:
        for k in range(n):
            i = lo + k
            t0 = x[f, i] - yr[f, o_y + k]
            t1 = x[f1, i] - yr[f1, o_y + k]
            t2 = x[f2, i] - yr[f2, o_y + k]
            t3 = x[f3, i] - yr[f3, o_y + k]
            acc = w[l0, i + _U2] if has_acc else 0.0
            ll = g * ((((acc + t0 * t0) + t1 * t1) + t2 * t2) + t3 * t3)
            a = c[r2, i + _U1]
            b = c[r1, i + _U2]
            e = c[r1, i + _U1]
            a = b if b < a else a
            a = e if e < a else a
            c[r0, i + _U2] = ll + a
    else:
        for k in range(n):
            i = lo + k
            t0 = x[f, i] - yr[f, o_y + k]
            t1 = x[f1, i] - yr[f1, o_y + k]
            t2 = x[f2, i] - yr[f2, o_y + k]
            t3 = x[f3, i] - yr[f3, o_y + k]
            acc = w[l0, i + _U2] if has_acc else 0.0
            ll = g * ((((acc + t0 * t0) + t1 * t1) + t2 * t2) + t3 * t3)
            a = c[r2, i + _U1] + wd * ll
            b = c[r1, i + _U2] + ll
            e = c[r1, i + _U1] + ll
            a = b if b < a else a
            a = e if e < a else a
            c[r0, i + _U2] = a


@nb.njit(cache=True)
def _scale(w, r, o_w, g, n):
    for k in range(n):
        w[r, o_w + k] *= g


@nb.njit(cache=True)
def _fill(w, r, o_w, v, n):
    for k in range(n):
        w[r, o_w + k] = v


@nb.njit(cache=True)
def _add_weighted(w, r, o_w, g, take_sqrt, n):
    if take_sqrt:
        for k in range(n):
            w[r, o_w + k] += g * np.sqrt(w[_TMP, k])
    else:
        for k in range(n):
            w[r, o_w + k] += g * w[_TMP, k]


@nb.njit(cache=True)
def _symmetric1(c, r0, r1, r2, w, l0, lo, n):
    for k in range(n):
        i = lo + k
        a = c[r2, i + _U1]
        b = c[r1, i + _U2]
        e = c[r1, i + _U1]
        a = b if b < a else a
        a = e if e < a else a
        c[r0, i + _U2] = w[l0, i + _U2] + a


@nb.njit(cache=True)
def _symmetric2(c, r0, r1, r2, w, l0, lo, n):
    for k in range(n):
        i = lo + k
        ll = w[l0, i + _U2]
        a = c[r2, i + _U1] + 2.0 * ll
        b = c[r1, i + _U2] + ll
        e = c[r1, i + _U1] + ll
        a = b if b < a else a
        a = e if e < a else a
        c[r0, i + _U2] = a


@nb.njit(cache=True)
def _univariate_symmetric1(c, r0, r1, r2, x, yr, g, lo, off, n):
    for k in range(n):
        i = lo + k
        t = x[0, i] - yr[0, off + k]
        a = c[r2, i + _U1]
        b = c[r1, i + _U2]
        e = c[r1, i + _U1]
        a = b if b < a else a
        a = e if e < a else a
        c[r0, i + _U2] = g * (t * t) + a


@nb.njit(cache=True)
def _univariate_symmetric2(c, r0, r1, r2, x, yr, g, lo, off, n):
    for k in range(n):
        i = lo + k
        t = x[0, i] - yr[0, off + k]
        ll = g * (t * t)
        a = c[r2, i + _U1] + 2.0 * ll
        b = c[r1, i + _U2] + ll
        e = c[r1, i + _U1] + ll
        a = b if b < a else a
        a = e if e < a else a
        c[r0, i + _U2] = a


@nb.njit(cache=True)
def _symmetric_p1(c, r0, r2, r3, w, l0, l1, lo, n):
    # C(i-1, j-2) = c[r3, i-1], l(i, j-1) = w[l1, i], C(i-1, j-1) = c[r2, i-1],
    # C(i-2, j-1) = c[r3, i-2], l(i-1, j) = w[l1, i-1]   (positions shifted by 2 guard cells)
    for k in range(n):
        i = lo + k
        ll = w[l0, i + _U2]
        a = (c[r3, i + _U1] + 2.0 * w[l1, i + _U2]) + ll
        b = c[r2, i + _U1] + 2.0 * ll
        e = (c[r3, i] + 2.0 * w[l1, i + _U1]) + ll
        a = b if b < a else a
        a = e if e < a else a
        c[r0, i + _U2] = a


@nb.njit(cache=True)
def _symmetric_steps(c, r0, r1, r2, w, l0, lo, n, steps, o_steps, wd):
    # first strict minimum wins: diagonal (1), then (i, j-1) (2), then (i-1, j) (3)
    for k in range(n):
        i = lo + k
        ll = w[l0, i + _U2]
        a = c[r2, i + _U1] + wd * ll
        b = c[r1, i + _U2] + ll
        e = c[r1, i + _U1] + ll
        s = np.int8(1)
        if b < a:
            s = np.int8(2)
        a = b if b < a else a
        if e < a:
            s = np.int8(3)
        a = e if e < a else a
        c[r0, i + _U2] = a
        steps[o_steps + k] = s


@nb.njit(cache=True)
def _symmetric_p1_steps(c, r0, r2, r3, w, l0, l1, lo, n, steps, o_steps):
    for k in range(n):
        i = lo + k
        ll = w[l0, i + _U2]
        a = (c[r3, i + _U1] + 2.0 * w[l1, i + _U2]) + ll
        b = c[r2, i + _U1] + 2.0 * ll
        e = (c[r3, i] + 2.0 * w[l1, i + _U1]) + ll
        s = np.int8(1)
        if b < a:
            s = np.int8(2)
        a = b if b < a else a
        if e < a:
            s = np.int8(3)
        a = e if e < a else a
        c[r0, i + _U2] = a
        steps[o_steps + k] = s


# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _local_costs(w, l0, x, yr, n_cols, group_start, group_weight, take_sqrt, d, lo, hi):
    """``w[l0, i + 2]`` = local cost of cell ``(i, d - i)`` for ``i`` in ``[lo, hi]`` (and junk
    up to the next multiple of the vector width)."""
    if hi < lo:
        return
    n = _padded(hi - lo + 1)
    o_y = np.uint64(n_cols - 1 - d + lo)
    o_x = np.uint64(lo)
    o_w = np.uint64(lo + _PAD)
    z = np.uint64(0)
    for g in range(group_weight.shape[0]):
        k0 = group_start[g]
        k1 = group_start[g + 1]
        gw = group_weight[g]
        direct = g == 0 and not take_sqrt
        r = l0 if direct else _TMP
        o_r = o_w if direct else z
        _sq_diff_first(w, r, o_r, x, yr, k0, (k1 - k0 - 1) % 8 + 1, o_x, o_y, n)
        for f in range(k0 + (k1 - k0 - 1) % 8 + 1, k1, 8):
            _sq_diff_add8(w, r, o_r, x, yr, f, o_x, o_y, n)
        if direct:
            if gw != 1.0:
                _scale(w, l0, o_w, gw, n)
        else:
            if g == 0:
                _fill(w, l0, o_w, 0.0, n)
            _add_weighted(w, l0, o_w, gw, take_sqrt, n)


@nb.njit(cache=True)
def _guard(c, r, lo, hi):
    c[r, lo] = np.inf
    c[r, lo + 1] = np.inf
    c[r, hi + _PAD + 1] = np.inf
    c[r, hi + _PAD + 2] = np.inf


@nb.njit(cache=True)
def _local_extended(w, l0, x, yr, group_start, group_weight, take_sqrt, d, lo, hi, m, n):
    """Local costs of diagonal ``d`` on ``[lo - 1, hi + 1]`` within the matrix, +inf around."""
    elo = max(lo - 1, max(0, d - n + 1))
    ehi = min(hi + 1, min(m - 1, d))
    _local_costs(w, l0, x, yr, n, group_start, group_weight, take_sqrt, d, elo, ehi)
    w[l0, lo] = np.inf  # row lo - 2
    if elo > lo - 1:
        w[l0, lo + 1] = np.inf
    if ehi < hi + 1:
        w[l0, hi + _PAD + 1] = np.inf
    w[l0, hi + _PAD + 2] = np.inf


@nb.njit(cache=True)
def _sweep(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi, steps, offsets):
    """The diagonal sweep over padded inputs; fills ``steps`` (packed by diagonal) if given.

    ``x`` is (features, M + _PADCOLS) and ``yr`` (features, N + _PADCOLS), the last _PADCOLS columns
    being padding (any finite value).
    """
    m = x.shape[1] - _PADCOLS
    n = yr.shape[1] - _PADCOLS
    nf = x.shape[0]
    with_steps = steps.shape[0] > 0
    size = m + 2 * _PAD + 2 * _PADCOLS
    c = np.full((4, size), np.inf)
    w = np.full((3, size), np.inf)
    plain = group_weight.shape[0] == 1 and not take_sqrt and pattern != SYMMETRIC_P1 and not with_steps
    univariate = plain and nf == 1
    fused = plain and nf >= 4  # callers pad 2 or 3 features with zero rows (see pad_features)
    g0 = group_weight[0]
    for d in range(m + n - 1):
        r0 = d % 4
        r1 = (d + 3) % 4
        r2 = (d + 2) % 4
        r3 = (d + 1) % 4
        l0 = d % 2
        l1 = (d + 1) % 2
        lo = dlo[d]
        hi = dhi[d]
        if d == 0:
            if pattern == SYMMETRIC_P1:
                _local_extended(w, l0, x, yr, group_start, group_weight, take_sqrt, 0, 0, 0, m, n)
            else:
                _local_costs(w, l0, x, yr, n, group_start, group_weight, take_sqrt, 0, 0, 0)
            c[r0, _PAD] = w[l0, _PAD]
            _guard(c, r0, 0, 0)
            continue
        ulo = np.uint64(lo)
        npad = _padded(hi - lo + 1)
        if fused:
            o_y = np.uint64(n - 1 - d + lo)
            o_w = np.uint64(lo + _PAD)
            # features 0 .. nf-5 into w (a first pass of 1 to 8 features, then 8 at a time,
            # in order), the last 4 fused with the DP step: 2 passes up to 12 features
            head = (nf - 5) % 8 + 1 if nf > 4 else 0
            if head:
                _sq_diff_first(w, l0, o_w, x, yr, 0, head, ulo, o_y, npad)
            for f in range(head, nf - 4, 8):
                _sq_diff_add8(w, l0, o_w, x, yr, f, ulo, o_y, npad)
            _fused4(c, r0, r1, r2, w, l0, nf > 4, x, yr, nf - 4, g0, ulo, o_y, npad,
                    2.0, pattern == SYMMETRIC1)
        elif univariate:
            off = np.uint64(n - 1 - d + lo)
            if pattern == SYMMETRIC1:
                _univariate_symmetric1(c, r0, r1, r2, x, yr, g0, ulo, off, npad)
            else:
                _univariate_symmetric2(c, r0, r1, r2, x, yr, g0, ulo, off, npad)
        elif pattern == SYMMETRIC_P1:
            _local_extended(w, l0, x, yr, group_start, group_weight, take_sqrt, d, lo, hi, m, n)
            if with_steps:
                _symmetric_p1_steps(c, r0, r2, r3, w, l0, l1, ulo, npad, steps, np.uint64(offsets[d]))
            else:
                _symmetric_p1(c, r0, r2, r3, w, l0, l1, ulo, npad)
        else:
            _local_costs(w, l0, x, yr, n, group_start, group_weight, take_sqrt, d, lo, hi)
            if with_steps:
                wd = 1.0 if pattern == SYMMETRIC1 else 2.0
                _symmetric_steps(c, r0, r1, r2, w, l0, ulo, npad, steps, np.uint64(offsets[d]), wd)
            elif pattern == SYMMETRIC1:
                _symmetric1(c, r0, r1, r2, w, l0, ulo, npad)
            else:
                _symmetric2(c, r0, r1, r2, w, l0, ulo, npad)
        _guard(c, r0, lo, hi)
    return c[(m + n - 2) % 4, m - 1 + _PAD]


@nb.njit(cache=True)
def pad_features(a, feature_multiple=1):
    """``a`` (features, frames) with _PADCOLS zero columns appended (input layout of the kernels),
    and zero rows up to a multiple of ``feature_multiple`` features (zeros add nothing to the
    squared distance; 4 lets the single-group kernel take 4 features per pass)."""
    nf = (a.shape[0] + feature_multiple - 1) // feature_multiple * feature_multiple
    out = np.zeros((nf, a.shape[1] + _PADCOLS))
    out[: a.shape[0], : a.shape[1]] = a
    return out


def feature_multiple(group_start, take_sqrt, pattern):
    """4 when the fused 4-features-per-pass kernel applies to 2 or 3 features (one group)."""
    single = len(group_start) == 2 and 1 < group_start[1] < 4
    return 4 if single and not take_sqrt and pattern != SYMMETRIC_P1 else 1


@nb.njit(cache=True, nogil=True)
def distance(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi):
    """Accumulated cost ``C(M-1, N-1)`` in O(M) memory (``+inf`` if no path reaches it).

    ``x`` (features, M + _PADCOLS) and ``yr`` (features, N + _PADCOLS) as made by
    :func:`pad_features` (``yr`` from ``y`` reversed in time).
    """
    return _sweep(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi,
                  np.empty(0, np.int8), np.empty(0, np.int64))


@nb.njit(cache=True, nogil=True)
def distance_and_path(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi):
    """Accumulated cost and the optimal warping path ``(K, 2)`` from ``(0, 0)`` to the corner."""
    m = x.shape[1] - _PADCOLS
    n = yr.shape[1] - _PADCOLS
    nd = m + n - 1
    offsets = np.empty(nd + 1, np.int64)
    offsets[0] = 0
    for d in range(nd):
        offsets[d + 1] = offsets[d] + max(0, dhi[d] - dlo[d] + 1)
    steps = np.empty(offsets[nd] + _PADCOLS, np.int8)
    cost = _sweep(x, yr, group_start, group_weight, take_sqrt, pattern, dlo, dhi, steps, offsets)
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


@nb.njit(cache=True, nogil=True)
def pairwise_distances(flat, flat_reversed, starts, lengths, n_features, pairs, group_start,
                       pair_weights, take_sqrt, pattern, window, band):
    """Accumulated costs of the pairs ``(a, b)`` of sequences stored end to end in ``flat``.

    Sequence ``s`` is the C-contiguous ``(n_features, lengths[s] + _PADCOLS)`` block (see
    :func:`pad_features`) starting at
    ``starts[s]`` of ``flat``; ``flat_reversed`` holds each block reversed in time at the same
    place. Each pair is aligned with the shorter sequence first (memory linear in it); the window
    is built in the ``(a, b)`` orientation and transposed when the pair is swapped, so the result
    equals ``distance`` on ``(a, b)``. ``pair_weights[p]`` are the group weights of pair ``p``.
    Unreachable corners give ``+inf``. Serial and without the GIL: callers run chunks of pairs
    in threads (dynamic scheduling copes better with a shared machine than numba's static
    ``prange`` partition did).
    """
    n_pairs = pairs.shape[0]
    out = np.empty(n_pairs)
    for p in range(n_pairs):
        a = pairs[p, 0]
        b = pairs[p, 1]
        ma = lengths[a]
        mb = lengths[b]
        row_lo, row_hi = window_rows(window, ma, mb, band)
        if ma <= mb:
            x = flat[starts[a] : starts[a] + n_features * (ma + _PADCOLS)].reshape((n_features, ma + _PADCOLS))
            yr = flat_reversed[starts[b] : starts[b] + n_features * (mb + _PADCOLS)].reshape((n_features, mb + _PADCOLS))
            dlo, dhi = diagonal_bounds(row_lo, row_hi, mb)
        else:
            x = flat[starts[b] : starts[b] + n_features * (mb + _PADCOLS)].reshape((n_features, mb + _PADCOLS))
            yr = flat_reversed[starts[a] : starts[a] + n_features * (ma + _PADCOLS)].reshape((n_features, ma + _PADCOLS))
            col_lo, col_hi = transpose_window(row_lo, row_hi, mb)
            dlo, dhi = diagonal_bounds(col_lo, col_hi, ma)
        out[p] = distance(x, yr, group_start, pair_weights[p], take_sqrt, pattern, dlo, dhi)
    return out
