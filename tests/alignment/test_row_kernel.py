"""The row-by-row distance kernel (``_row_kernels``) gives bitwise the diagonal kernel's costs
(``_kernels``), which dtw-python and the slow reference check elsewhere; here also against the slow
double loop directly. Cases: both orientations (rows over the longer sequence), odd and even
lengths, 1 to 3 weighted groups of 1 to 13 features, both metrics, both step patterns, the windows."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.alignment import _kernels as K
from dynmodel.alignment import _row_kernels as R
from dynmodel.alignment.dtw import check_window, feature_groups

from ._reference_dtw import local_matrix, slow_dtw, window_mask

CASES = [  # lengths, features, weights, metric, step pattern, window, window size
    ((31, 40, 17, 40, 8), 10, (0.7, 0.2, 0.1), "sqeuclidean", "symmetric1", None, None),
    ((31, 40, 17, 40, 8), 13, (1.0, 2.0, 0.0), "sqeuclidean", "symmetric2", None, None),
    ((30, 41, 36, 52), 3, (0.5, 0.3, 0.2), "euclidean", "symmetric1", None, None),
    ((30, 41, 36, 52), 1, (1.0, 0.0, 0.0), "euclidean", "symmetric2", None, None),
    ((30, 41, 36, 52), 9, (0.2, 0.0, 0.8), "sqeuclidean", "symmetric1", "itakura", None),
    ((30, 37, 33, 35), 4, (0.6, 0.4, 0.0), "sqeuclidean", "symmetric2", "sakoechiba", 6),
    ((30, 37, 33, 35), 2, (1.0, 0.0, 0.0), "sqeuclidean", "symmetric1", "sakoechiba", 9),
]


def _flat(seqs, weights):
    feats = []
    for s in seqs:
        f, group_start, _ = feature_groups(s, weights, "s")
        feats.append(K.pad_features(f.T))
    lengths = np.array([len(s) for s in seqs], np.int64)
    nf = feats[0].shape[0]
    starts = np.concatenate([[0], np.cumsum((lengths + K._PADCOLS) * nf)[:-1]]).astype(np.int64)
    flat = np.concatenate([f.ravel() for f in feats])
    flat_r = np.concatenate([K.pad_features(f[:, : -K._PADCOLS][:, ::-1]).ravel() for f in feats])
    return flat, flat_r, starts, lengths, nf, group_start


@pytest.mark.parametrize("case", CASES)
def test_row_kernel_equals_the_diagonal_kernel_bitwise(rng, case):
    lengths, d, weights, metric, pattern, window, size = case
    seqs = [np.cumsum(rng.normal(size=(n, d)), axis=0) for n in lengths]
    flat, flat_r, starts, lens, nf, group_start = _flat(seqs, weights)
    used = [w for w in weights if w != 0]
    pairs = np.array([(i, j) for i in range(len(seqs)) for j in range(len(seqs)) if i != j], np.int64)
    pw = np.tile(np.array(used, float), (len(pairs), 1))
    pw *= rng.uniform(0.5, 2.0, size=(len(pairs), 1))  # a different weight per pair, as "auto" gives
    kind, band = check_window(window, size, 40, 40)
    sqrt, code = metric == "euclidean", {"symmetric1": K.SYMMETRIC1, "symmetric2": K.SYMMETRIC2}[pattern]
    rows = R.pairwise_distances(flat, starts, lens, nf, pairs, group_start, pw, sqrt, code, kind, band)
    diagonal = K.pairwise_distances(flat, flat_r, starts, lens, nf, pairs, group_start, pw, sqrt, code, kind, band)
    np.testing.assert_array_equal(rows, diagonal)
    assert np.isfinite(rows).mean() > 0.5
    for p in (0, 5, len(pairs) - 1):  # and against the slow double loop (to rounding: its sums differ)
        a, b = pairs[p]
        w = np.zeros(3)
        w[[k for k, v in enumerate(weights) if v != 0]] = pw[p]
        lm = local_matrix(seqs[a], seqs[b], tuple(w), metric)
        slow, _ = slow_dtw(lm, pattern, window_mask(len(seqs[a]), len(seqs[b]), window, size))
        np.testing.assert_allclose(rows[p], slow, rtol=1e-12)
