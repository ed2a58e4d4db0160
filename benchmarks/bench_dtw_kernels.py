"""Benchmark: the row-by-row distance kernel against the anti-diagonal one (issue #17).

Both kernels run the same all-pairs problem, interleaved (old, new, old, new, ...) with the same
number of repeats, on one thread; their CPU seconds are compared as a ratio (the machine is shared:
ratios vary less than times). Every case checks that the two give bitwise the same costs.
Problem: ``n`` members of ``synthetic_family(n_frames=75, n_modes=10, length_spread=0.1, seed=1)``
(the corpus benchmark's), all ``n (n - 1) / 2`` pairs; ``auto``: per-pair automatic weights of
the 3 groups (signal, 1st and 2nd derivatives: 30 features), the corpus benchmark's setting.

Run: ``python benchmarks/bench_dtw_kernels.py [n] [repeats]`` (default 150 sequences, 3 repeats).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from dynmodel.alignment import _kernels as K
from dynmodel.alignment import _row_kernels as R
from dynmodel.alignment.dtw import feature_groups
from dynmodel.alignment.graph import sequences_from_dataset
from dynmodel.alignment.pairwise import _as_list
from dynmodel.alignment.synthetic import synthetic_family
from dynmodel.alignment.weights import pair_weights

CASES = [  # label, weights, step pattern, Euclidean metric, window, band
    ("auto, symmetric1", "auto", K.SYMMETRIC1, False, K.NO_WINDOW, -1),
    ("auto, symmetric2", "auto", K.SYMMETRIC2, False, K.NO_WINDOW, -1),
    ("auto, symmetric1, euclidean", "auto", K.SYMMETRIC1, True, K.NO_WINDOW, -1),
    ("auto, symmetric1, itakura", "auto", K.SYMMETRIC1, False, K.ITAKURA, -1),
    ("plain 10 modes, symmetric1", (1.0, 0.0, 0.0), K.SYMMETRIC1, False, K.NO_WINDOW, -1),
    ("plain, symmetric2, sakoechiba 10", (1.0, 0.0, 0.0), K.SYMMETRIC2, False, K.SAKOE_CHIBA, 10),
]


def inputs(arrays, pairs, w_groups, pattern, take_sqrt, pw):
    """The kernels' inputs, as ``pairwise.pair_costs`` makes them."""
    feats = []
    for a in arrays:
        f, group_start, _ = feature_groups(a, w_groups, "x")
        feats.append(f.T)
    used = np.array([q for q, w in enumerate(w_groups) if w != 0])
    pw = np.ascontiguousarray(pw[:, used])
    fm = K.feature_multiple(group_start, take_sqrt, pattern)
    padded = [K.pad_features(f, fm) for f in feats]
    nf = padded[0].shape[0]
    if fm > 1:
        group_start = np.array([0, nf], np.int64)
    lengths = np.array([f.shape[1] for f in feats], np.int64)
    starts = np.concatenate([[0], np.cumsum((lengths + K._PADCOLS) * nf)[:-1]]).astype(np.int64)
    flat = np.concatenate([p.ravel() for p in padded])
    flat_r = np.concatenate([K.pad_features(f[:, ::-1], fm).ravel() for f in feats])
    return flat, flat_r, starts, lengths, nf, group_start, pw


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 150
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    ds = synthetic_family(n_sequences=n, n_frames=75, n_modes=10, length_spread=0.1, seed=1).trajectories
    arrays, names = _as_list(list(sequences_from_dataset(ds)[0].values()), None)
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], np.int64)
    print(f"{n} sequences, {len(pairs)} pairs, {repeats} interleaved repeats, one thread")
    for label, weights, pattern, take_sqrt, window, band in CASES:
        if weights == "auto":
            pw, w_groups = pair_weights(arrays, pairs, "permutation", 0, "sqeuclidean", names), (1.0, 1.0, 1.0)
        else:
            pw, w_groups = np.tile(np.array(weights), (len(pairs), 1)), weights
        flat, flat_r, starts, lengths, nf, gs, pw = inputs(arrays, pairs, w_groups, pattern, take_sqrt, pw)
        old_args = [flat, flat_r, starts, lengths, nf, pairs, gs, pw, take_sqrt, pattern, window, band]
        new_args = [flat, starts, lengths, nf, pairs, gs, pw, take_sqrt, pattern, window, band]
        K.pairwise_distances(*old_args[:5], pairs[:2], gs, pw[:2], *old_args[8:])  # compiled or loaded
        R.pairwise_distances(*new_args[:4], pairs[:2], gs, pw[:2], *new_args[7:])
        t_old = t_new = 0.0
        for _ in range(repeats):
            t0 = time.process_time()
            old = K.pairwise_distances(*old_args)
            t_old += time.process_time() - t0
            t0 = time.process_time()
            new = R.pairwise_distances(*new_args)
            t_new += time.process_time() - t0
        print(f"  {label:34s} bitwise equal {np.array_equal(old, new)}; diagonal {t_old / repeats:6.3f} CPU-s, "
              f"rows {t_new / repeats:6.3f} CPU-s: ratio {t_new / t_old:.2f}", flush=True)


if __name__ == "__main__":
    main()
