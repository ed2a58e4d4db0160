"""Row-by-row distance-only DTW kernel for many pairs (private; used by :mod:`.pairwise`).

The anti-diagonal kernel of :mod:`._kernels` reads both sequences along each diagonal and writes
the local costs of a diagonal in several passes (one per group of up to 8 features, then one per
weighted group, then the DP step). For the distance-only cost of ``symmetric1`` and
``symmetric2`` this module runs the DP row by row instead, each row being one frame of the longer
sequence against every frame of the shorter one:

1. the row's local costs for all columns at once: the row frame's features are scalars, the
   shorter sequence is stored feature-major (``(features, frames)``, contiguous in frames), so
   each pass over the columns is one contiguous load per feature and vectorises (SIMD); two rows
   are computed per pass (the column loads are shared, the two sums are independent chains);
2. the DP over the two rows: without a window in one loop over the columns, the second row one
   cell behind the first (two dependency chains of ``min`` and ``+`` that overlap); with a
   window row by row, the part from the previous row first (vectorised), then the serial pass
   along the row (the cell to the left).

The ``min`` of the candidate costs is the same whatever the order of the comparisons, so the
accumulated cost is the diagonal kernel's. Memory: a few rows of the shorter sequence's length
(O(min(M, N)) per pair). The sum over features
is the same left-to-right sum as in :mod:`._kernels` (first feature, then one at a time, in
feature order; the groups' weighted sum ``((w0 s0) + w1 s1) + w2 s2``), and no fast-math
reassociation is allowed, so the costs are bitwise those of the diagonal kernel (and of scipy's
``cdist`` and dtw-python, which the tests check). The transposed cell ``(j, i)`` has the same
local cost (``(a - b)^2 == (b - a)^2`` exactly) and the symmetric patterns are symmetric, so
running the rows over the longer sequence gives the same accumulated cost.

Layout of the inputs: the sequences stored end to end in one flat array, sequence ``s`` being the
C-contiguous ``(n_features, lengths[s] + _PADCOLS)`` block at ``starts[s]`` (as
:func:`._kernels.pairwise_distances` takes them; the padding columns let every vector loop run
over whole lanes: the junk past the end of a row is never read).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._kernels import _PADCOLS, NO_WINDOW, SYMMETRIC1, transpose_window, window_rows

_LANES = 8


# Passes over the columns adding up to 8 features' squared differences to the running sums of two
# rows at once (each column's features are loaded once for both rows, and the two rows' sums are
# independent chains of additions, which hides the latency of the left-to-right sum). The sums
# start from ``ia``/``ib`` (a row of zeros for a group's first pass: ``0 + t^2 == t^2`` exactly).
# One function per number of features per pass (8, 4, 2, 1).


@nb.njit(cache=True)
def _pass8(oa, ob, ia, ib, xa, xb, col, f, n):
    a0 = xa[f + 0]
    a1 = xa[f + 1]
    a2 = xa[f + 2]
    a3 = xa[f + 3]
    a4 = xa[f + 4]
    a5 = xa[f + 5]
    a6 = xa[f + 6]
    a7 = xa[f + 7]
    b0 = xb[f + 0]
    b1 = xb[f + 1]
    b2 = xb[f + 2]
    b3 = xb[f + 3]
    b4 = xb[f + 4]
    b5 = xb[f + 5]
    b6 = xb[f + 6]
    b7 = xb[f + 7]
    for j in range(n):
        c0 = col[f + 0, j]
        c1 = col[f + 1, j]
        c2 = col[f + 2, j]
        c3 = col[f + 3, j]
        c4 = col[f + 4, j]
        c5 = col[f + 5, j]
        c6 = col[f + 6, j]
        c7 = col[f + 7, j]
        at0 = a0 - c0
        at1 = a1 - c1
        at2 = a2 - c2
        at3 = a3 - c3
        at4 = a4 - c4
        at5 = a5 - c5
        at6 = a6 - c6
        at7 = a7 - c7
        oa[j] = (((((((ia[j] + at0 * at0) + at1 * at1) + at2 * at2) + at3 * at3) + at4 * at4) + at5 * at5) + at6 * at6) + at7 * at7
        bt0 = b0 - c0
        bt1 = b1 - c1
        bt2 = b2 - c2
        bt3 = b3 - c3
        bt4 = b4 - c4
        bt5 = b5 - c5
        bt6 = b6 - c6
        bt7 = b7 - c7
        ob[j] = (((((((ib[j] + bt0 * bt0) + bt1 * bt1) + bt2 * bt2) + bt3 * bt3) + bt4 * bt4) + bt5 * bt5) + bt6 * bt6) + bt7 * bt7


@nb.njit(cache=True)
def _pass4(oa, ob, ia, ib, xa, xb, col, f, n):
    a0 = xa[f + 0]
    a1 = xa[f + 1]
    a2 = xa[f + 2]
    a3 = xa[f + 3]
    b0 = xb[f + 0]
    b1 = xb[f + 1]
    b2 = xb[f + 2]
    b3 = xb[f + 3]
    for j in range(n):
        c0 = col[f + 0, j]
        c1 = col[f + 1, j]
        c2 = col[f + 2, j]
        c3 = col[f + 3, j]
        at0 = a0 - c0
        at1 = a1 - c1
        at2 = a2 - c2
        at3 = a3 - c3
        oa[j] = (((ia[j] + at0 * at0) + at1 * at1) + at2 * at2) + at3 * at3
        bt0 = b0 - c0
        bt1 = b1 - c1
        bt2 = b2 - c2
        bt3 = b3 - c3
        ob[j] = (((ib[j] + bt0 * bt0) + bt1 * bt1) + bt2 * bt2) + bt3 * bt3


@nb.njit(cache=True)
def _pass2(oa, ob, ia, ib, xa, xb, col, f, n):
    a0 = xa[f + 0]
    a1 = xa[f + 1]
    b0 = xb[f + 0]
    b1 = xb[f + 1]
    for j in range(n):
        c0 = col[f + 0, j]
        c1 = col[f + 1, j]
        at0 = a0 - c0
        at1 = a1 - c1
        oa[j] = (ia[j] + at0 * at0) + at1 * at1
        bt0 = b0 - c0
        bt1 = b1 - c1
        ob[j] = (ib[j] + bt0 * bt0) + bt1 * bt1


@nb.njit(cache=True)
def _pass1(oa, ob, ia, ib, xa, xb, col, f, n):
    a0 = xa[f + 0]
    b0 = xb[f + 0]
    for j in range(n):
        c0 = col[f + 0, j]
        at0 = a0 - c0
        oa[j] = ia[j] + at0 * at0
        bt0 = b0 - c0
        ob[j] = ib[j] + bt0 * bt0


@nb.njit(cache=True)
def _pass(oa, ob, ia, ib, xa, xb, col, f, width, n):
    if width == 8:
        _pass8(oa, ob, ia, ib, xa, xb, col, f, n)
    elif width == 4:
        _pass4(oa, ob, ia, ib, xa, xb, col, f, n)
    elif width == 2:
        _pass2(oa, ob, ia, ib, xa, xb, col, f, n)
    else:
        _pass1(oa, ob, ia, ib, xa, xb, col, f, n)


@nb.njit(cache=True)
def _combine(w, s, g, g_index, take_sqrt, n):
    """``w = w_0 s`` (first group) or ``w += w_g s`` (``sqrt(s)`` for the Euclidean metric)."""
    if take_sqrt:
        if g_index == 0:
            for j in range(n):
                w[j] = 0.0 + g * np.sqrt(s[j])
        else:
            for j in range(n):
                w[j] += g * np.sqrt(s[j])
    elif g_index == 0:
        if g != 1.0:
            for j in range(n):
                w[j] = g * s[j]
        else:
            for j in range(n):
                w[j] = s[j]
    else:
        for j in range(n):
            w[j] += g * s[j]


@nb.njit(cache=True)
def _two_rows_local_costs(wa, wb, sa, sb, zeros, xa, xb, col, group_start, group_weight, take_sqrt, n):
    """``wa[j]``, ``wb[j]`` = local costs of row frames ``xa``, ``xb`` against column ``j`` (as
    ``_kernels._local_costs``: ``sum_g w_g s_g``, each ``s_g`` summed left to right)."""
    for g in range(group_weight.shape[0]):
        k0 = group_start[g]
        k1 = group_start[g + 1]
        f = k0
        ia = zeros
        ib = zeros
        while f < k1:
            width = 8 if k1 - f >= 8 else (4 if k1 - f >= 4 else (2 if k1 - f >= 2 else 1))
            _pass(sa, sb, ia, ib, xa, xb, col, f, width, n)
            ia = sa
            ib = sb
            f += width
        _combine(wa, sa, group_weight[g], g, take_sqrt, n)
        _combine(wb, sb, group_weight[g], g, take_sqrt, n)


@nb.njit(cache=True)
def _from_previous_row(t, p, w, lo, n, diagonal_weight):
    """``t[k]`` = the best of the two moves into cell ``lo + k`` from the previous row.

    ``p`` is the previous row shifted by one (``p[j + 1]`` is column ``j``, ``p[0]`` the guard).
    """
    for k in range(n):
        j = lo + k
        a = p[j] + diagonal_weight * w[j]  # (i - 1, j - 1)
        e = p[j + 1] + w[j]  # (i - 1, j)
        t[k] = e if e < a else a


@nb.njit(cache=True)
def _from_previous_row1(t, p, lo, n):
    for k in range(n):
        j = lo + k
        a = p[j]
        e = p[j + 1]
        t[k] = e if e < a else a


@nb.njit(cache=True)
def _dp_row(w, t, p, q, i, lo, hi, q_lo, q_hi, sym1):
    """Row ``i`` of the accumulated cost into ``q`` from the previous row ``p``; ``q`` held row
    ``i - 2`` on columns ``[q_lo, q_hi]``. Returns the columns now held (empty: ``(0, -1)``)."""
    for j in range(q_lo, min(q_hi, lo - 1) + 1):  # back to +inf outside this row's window
        q[j + 1] = np.inf
    for j in range(max(q_lo, hi + 1), q_hi + 1):
        q[j + 1] = np.inf
    width = hi - lo + 1
    if width <= 0:
        return 0, -1
    if sym1:
        _from_previous_row1(t, p, lo, width)
    else:
        _from_previous_row(t, p, w, lo, width, 2.0)
    if i == 0 and lo == 0:  # cell (0, 0): its local cost alone
        t[0] = 0.0 if sym1 else w[0]
    left = q[lo]  # +inf: column lo - 1 is outside the window
    if sym1:
        for k in range(width):
            a = t[k]
            a = left if left < a else a
            left = w[lo + k] + a
            q[lo + k + 1] = left
    else:
        for k in range(width):
            a = t[k]
            b = left + w[lo + k]
            left = b if b < a else a
            q[lo + k + 1] = left
    return lo, hi


@nb.njit(cache=True)
def _dp_two_full_rows(wa, wb, p, qa, qb, n, sym1):
    """Rows ``i`` (into ``qa``) and ``i + 1`` (into ``qb``) from row ``i - 1`` (``p``), ``i >= 1``,
    without a window. One loop over the columns runs both rows, row ``i + 1`` one cell behind:
    two independent chains of ``min`` and ``+``, so each waits on the other's latency less."""
    a_left = np.inf
    b_left = np.inf
    a_prev = np.inf  # qa at column j - 1
    if sym1:
        for j in range(n):
            a = p[j]
            e = p[j + 1]
            a = e if e < a else a
            a = a_left if a_left < a else a
            a_left = wa[j] + a
            qa[j + 1] = a_left
            b = a_prev
            e = a_left
            b = e if e < b else b
            b = b_left if b_left < b else b
            b_left = wb[j] + b
            qb[j + 1] = b_left
            a_prev = a_left
    else:
        for j in range(n):
            la = wa[j]
            a = p[j] + 2.0 * la
            e = p[j + 1] + la
            a = e if e < a else a
            e = a_left + la
            a_left = e if e < a else a
            qa[j + 1] = a_left
            lb = wb[j]
            b = a_prev + 2.0 * lb
            e = a_left + lb
            b = e if e < b else b
            e = b_left + lb
            b_left = e if e < b else b
            qb[j + 1] = b_left
            a_prev = a_left


@nb.njit(cache=True)
def _distance_rows(x, col, group_start, group_weight, take_sqrt, pattern, row_lo, row_hi, full, work):
    """Accumulated cost of rows ``x`` (features, M + pad) against columns ``col`` (features, N + pad).

    ``row_lo[i] .. row_hi[i]`` is row ``i``'s window (non-decreasing bounds, maybe empty);
    ``full``: no window (every row ``[0, N - 1]``). ``work`` is (9, at least N + _LANES + 1)
    scratch; its rows 5, 6 and 8 (the DP rows, where ``[j + 1]`` is column ``j`` and ``[0]`` a
    +inf guard) must be +inf, row 7 zeros.
    """
    m = x.shape[1] - _PADCOLS
    n = col.shape[1] - _PADCOLS
    nf = x.shape[0]
    wa, wb, sa, sb, t, zeros = work[0], work[1], work[2], work[3], work[4], work[7]
    p, q, r = work[5], work[6], work[8]
    xa = np.empty(nf)
    xb = np.empty(nf)
    sym1 = pattern == SYMMETRIC1
    n_all = (n + _LANES - 1) // _LANES * _LANES
    q_lo, q_hi, p_lo, p_hi = 0, -1, 0, -1  # the columns q and p hold
    for i in range(0, m, 2):
        i1 = min(i + 1, m - 1)  # (the last row twice when M is odd)
        for f in range(nf):
            xa[f] = x[f, i]
            xb[f] = x[f, i1]
        _two_rows_local_costs(wa, wb, sa, sb, zeros, xa, xb, col, group_start, group_weight, take_sqrt, n_all)
        if full and i > 0 and i + 1 < m:
            _dp_two_full_rows(wa, wb, p, q, r, n, sym1)
            p, q, r = r, p, q
            continue
        lo, hi = _dp_row(wa, t, p, q, i, row_lo[i], row_hi[i], q_lo, q_hi, sym1)
        p, q = q, p
        q_lo, q_hi, p_lo, p_hi = p_lo, p_hi, lo, hi
        if i + 1 < m:
            lo, hi = _dp_row(wb, t, p, q, i + 1, row_lo[i + 1], row_hi[i + 1], q_lo, q_hi, sym1)
            p, q = q, p
            q_lo, q_hi, p_lo, p_hi = p_lo, p_hi, lo, hi
    return p[n]


@nb.njit(cache=True, nogil=True)
def pairwise_distances(flat, starts, lengths, n_features, pairs, group_start, pair_weights, take_sqrt,
                       pattern, window, band):
    """Accumulated costs of the pairs ``(a, b)`` (``symmetric1`` or ``symmetric2``), row by row.

    As :func:`._kernels.pairwise_distances` (bitwise the same costs), without the time-reversed
    copy: the rows run over the longer sequence of each pair, the window (built in the
    ``(a, b)`` orientation) transposed when ``b`` is the longer one. Serial and without the GIL.
    """
    n_pairs = pairs.shape[0]
    out = np.empty(n_pairs)
    longest = 0
    for s in range(lengths.shape[0]):
        longest = max(longest, lengths[s])
    size = longest + 2 * _LANES
    work = np.zeros((9, size))
    for k in range(n_pairs):
        a = pairs[k, 0]
        b = pairs[k, 1]
        ma = lengths[a]
        mb = lengths[b]
        row_lo, row_hi = window_rows(window, ma, mb, band)
        if ma < mb:
            a, b = b, a
            ma, mb = mb, ma
            row_lo, row_hi = transpose_window(row_lo, row_hi, ma)
        x = flat[starts[a] : starts[a] + n_features * (ma + _PADCOLS)].reshape((n_features, ma + _PADCOLS))
        col = flat[starts[b] : starts[b] + n_features * (mb + _PADCOLS)].reshape((n_features, mb + _PADCOLS))
        work[5:7] = np.inf
        work[8] = np.inf
        out[k] = _distance_rows(x, col, group_start, pair_weights[k], take_sqrt, pattern, row_lo, row_hi,
                                window == NO_WINDOW, work)
    return out
