"""Slow, obvious reference implementations for the DTW tests (not used by the package).

A full local cost matrix, a window mask and a plain double loop over the cells, following
dtw-python's conventions (``C(0, 0) = d(0, 0)``; a move needs its starting cell inside the
window and reached, its intermediate cells contribute their local cost wherever they are; the
first strictly smaller candidate wins).
"""

from __future__ import annotations

import numpy as np

# branches of each step pattern: a list of (di, dj) offsets from (i, j), the first being the
# cell the move starts from, followed by (di, dj, weight) of the cells whose cost it adds
PATTERNS = {
    "symmetric1": [
        ((1, 1), [(0, 0, 1.0)]),
        ((0, 1), [(0, 0, 1.0)]),
        ((1, 0), [(0, 0, 1.0)]),
    ],
    "symmetric2": [
        ((1, 1), [(0, 0, 2.0)]),
        ((0, 1), [(0, 0, 1.0)]),
        ((1, 0), [(0, 0, 1.0)]),
    ],
    "symmetricP1": [
        ((1, 2), [(0, 1, 2.0), (0, 0, 1.0)]),
        ((1, 1), [(0, 0, 2.0)]),
        ((2, 1), [(1, 0, 2.0), (0, 0, 1.0)]),
    ],
}


def keogh_pazzani(x):
    """Derivative estimate written out as a loop, per dimension."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    for i in range(1, len(x) - 1):
        out[i] = ((x[i] - x[i - 1]) + (x[i + 1] - x[i - 1]) / 2.0) / 2.0
    out[0] = out[1]
    out[-1] = out[-2]
    return out


def local_matrix(x, y, weights=(1.0, 0.0, 0.0), metric="sqeuclidean"):
    """``w0 C0 + w1 C1 + w2 C2``: the paper's eq. 4, computed matrix by matrix."""
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    y = np.asarray(y, dtype=float).reshape(len(y), -1)
    xs, ys = [x], [y]
    for q in range(1, 3):
        if any(weights[q:]):
            xs.append(keogh_pazzani(xs[-1]))
            ys.append(keogh_pazzani(ys[-1]))
    total = np.zeros((len(x), len(y)))
    for w, a, b in zip(weights, xs, ys):
        if w == 0:
            continue
        c = np.zeros((len(x), len(y)))
        for i in range(len(x)):
            for j in range(len(y)):
                s = float(np.sum((a[i] - b[j]) ** 2))
                c[i, j] = np.sqrt(s) if metric == "euclidean" else s
        total += w * c
    return total


def window_mask(m, n, window=None, window_size=None):
    i, j = np.indices((m, n))
    if window is None:
        return np.ones((m, n), bool)
    if window == "sakoechiba":
        return np.abs(i - j) <= window_size
    if window == "itakura":  # dtw-python's definition, 0-based
        return (j <= 2 * i) & (i <= 2 * j + 1) & (i >= m - 2 * n + 2 * j) & (j > n - 2 * m + 2 * i)
    raise ValueError(window)


def slow_dtw(lm, step_pattern="symmetric2", mask=None):
    """Accumulated cost and path by a double loop over a precomputed local cost matrix."""
    m, n = lm.shape
    mask = np.ones((m, n), bool) if mask is None else mask
    cost = np.full((m, n), np.inf)
    step = np.zeros((m, n), int)
    cost[0, 0] = lm[0, 0]
    branches = PATTERNS[step_pattern]
    for i in range(m):
        for j in range(n):
            if (i, j) == (0, 0) or not mask[i, j]:
                continue
            best, best_s = np.inf, 0
            for s, ((di, dj), cells) in enumerate(branches, start=1):
                if i - di < 0 or j - dj < 0 or not np.isfinite(cost[i - di, j - dj]):
                    continue
                c = cost[i - di, j - dj]
                for ci, cj, w in cells:
                    c = c + w * lm[i - ci, j - cj]
                if c < best:
                    best, best_s = c, s
            cost[i, j], step[i, j] = best, best_s
    if not np.isfinite(cost[-1, -1]):
        return np.inf, None
    path = [(m - 1, n - 1)]
    i, j = m - 1, n - 1
    while (i, j) != (0, 0):
        (di, dj), cells = branches[step[i, j] - 1]
        for ci, cj, _ in reversed(cells[:-1]):
            path.append((i - ci, j - cj))
        i, j = i - di, j - dj
        path.append((i, j))
    return float(cost[-1, -1]), np.array(path[::-1])
