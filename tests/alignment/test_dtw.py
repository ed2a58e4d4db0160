"""DTW, derivative DTW and weighted derivative DTW against dtw-python and a slow reference."""

from __future__ import annotations

import dtw as dtw_python
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dynmodel.alignment import _kernels as K
from dynmodel.alignment.derivatives import derivative
from dynmodel.alignment.dtw import STEP_PATTERNS, dtw

from ._reference_dtw import local_matrix, slow_dtw, window_mask

PATTERNS = list(STEP_PATTERNS)
WINDOWS = [(None, None), ("sakoechiba", 6), ("itakura", None)]


def reference(x, y, metric, pattern, window, window_size):
    """dtw-python's distance, normalised distance and path on the same conventions."""
    kw = {"window_type": "none"} if window is None else {"window_type": window}
    if window == "sakoechiba":
        kw["window_args"] = {"window_size": window_size}
    res = dtw_python.dtw(x, y, dist_method=metric, step_pattern=pattern, **kw)
    return res.distance, res.normalizedDistance, np.stack([res.index1, res.index2], axis=1)


def check_same(x, y, metric, pattern, window, window_size):
    d_ref, nd_ref, p_ref = reference(x, y, metric, pattern, window, window_size)
    res = dtw(x, y, metric=metric, step_pattern=pattern, window=window, window_size=window_size)
    assert res.cost == pytest.approx(d_ref, rel=1e-12)
    assert res.path.shape == p_ref.shape
    np.testing.assert_array_equal(res.path, p_ref)
    if np.isnan(nd_ref):
        assert np.isnan(res.normalized_cost)
    else:
        assert res.normalized_cost == pytest.approx(nd_ref, rel=1e-12)
    only = dtw(x, y, metric=metric, step_pattern=pattern, window=window, window_size=window_size,
               return_path=False)
    assert only.cost == res.cost and only.path is None


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("window,window_size", WINDOWS)
@pytest.mark.parametrize("metric", ["sqeuclidean", "euclidean"])
def test_matches_dtw_python_on_random_data(rng, pattern, window, window_size, metric):
    # feature counts 1-10: every kernel variant (one feature; 2-3 padded to 4; 4 features per
    # pass with a first pass of 1, 2 or 3)
    for m, n, d in [(30, 30, 1), (41, 37, 3), (25, 33, 2), (50, 47, 1), (23, 29, 5), (31, 26, 6),
                    (20, 20, 7), (28, 24, 10)]:
        size = None if window_size is None else window_size + abs(m - n)
        check_same(rng.normal(size=(m, d)), rng.normal(size=(n, d)), metric, pattern, window, size)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("window,window_size", [(None, None), ("sakoechiba", 20), ("itakura", None)])
def test_matches_dtw_python_on_grid_mouths(mouth_trajectories, mouth_opening, pattern, window, window_size):
    # pixel-integer landmarks: many exact ties, so the paths also test the tie-breaking order
    a, b = mouth_trajectories["lbbc2a"], mouth_trajectories["lbax4n"][:62]
    check_same(a, b, "sqeuclidean", pattern, window, window_size)
    check_same(a, b, "euclidean", pattern, window, window_size)
    check_same(mouth_opening["sbia1a"][:70], mouth_opening["pwij3p"], "sqeuclidean", pattern, window, window_size)


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("metric", ["sqeuclidean", "euclidean"])
@pytest.mark.parametrize("window,window_size", [(None, None), ("sakoechiba", 5), ("itakura", None)])
def test_weighted_derivative_dtw_matches_slow_reference(rng, pattern, metric, window, window_size):
    for m, n, weights in [(24, 21, (1.0, 2.5, 0.7)), (18, 22, (0.0, 1.0, 0.0)), (20, 20, (0.3, 0.0, 4.0))]:
        x = np.cumsum(rng.normal(size=(m, 2)), axis=0)
        y = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        lm = local_matrix(x, y, weights, metric)
        cost, path = slow_dtw(lm, pattern, window_mask(m, n, window, window_size))
        res = dtw(x, y, weights=weights, metric=metric, step_pattern=pattern, window=window,
                  window_size=window_size)
        assert res.cost == pytest.approx(cost, rel=1e-10)
        np.testing.assert_array_equal(res.path, path)
        assert res.weights == weights
        # and dtw-python on the same precomputed local cost matrix
        kw = {"window_type": window or "none"}
        if window == "sakoechiba":
            kw["window_args"] = {"window_size": window_size}
        ref = dtw_python.dtw(lm, step_pattern=pattern, **kw)
        assert res.cost == pytest.approx(ref.distance, rel=1e-10)


def test_sqeuclidean_weighted_equals_dtw_on_stacked_features(rng):
    x = np.cumsum(rng.normal(size=(40, 3)), axis=0)
    y = np.cumsum(rng.normal(size=(35, 3)), axis=0)
    w = (1.0, 3.0, 0.5)

    def stacked(a):
        return np.hstack([a, np.sqrt(w[1]) * derivative(a, 1), np.sqrt(w[2]) * derivative(a, 2)])

    a = dtw(x, y, weights=w)
    b = dtw(stacked(x), stacked(y))
    assert a.cost == pytest.approx(b.cost, rel=1e-12)
    np.testing.assert_array_equal(a.path, b.path)
    # with the Euclidean metric the two differ
    assert dtw(x, y, weights=w, metric="euclidean").cost != pytest.approx(
        dtw(stacked(x), stacked(y), metric="euclidean").cost, rel=1e-6)


def test_derivative_dtw_is_dtw_on_derivatives(rng):
    x, y = rng.normal(size=30).cumsum(), rng.normal(size=26).cumsum()
    a = dtw(x, y, weights=(0.0, 1.0, 0.0), step_pattern="symmetric1")
    b = dtw(derivative(x), derivative(y), step_pattern="symmetric1")
    assert a.cost == b.cost
    np.testing.assert_array_equal(a.path, b.path)


def test_automatic_weights_are_used_and_reported(rng):
    from dynmodel.alignment.weights import automatic_weights

    x, y = rng.normal(size=(40, 2)).cumsum(0), rng.normal(size=(45, 2)).cumsum(0)
    res = dtw(x, y, weights="auto", seed=4)
    assert res.weights == automatic_weights(x, y, seed=4)
    assert res.cost == dtw(x, y, weights=res.weights).cost
    eu = dtw(x, y, weights="auto", metric="euclidean", weights_method="expectation")
    sq = automatic_weights(x, y, method="expectation")
    np.testing.assert_allclose(eu.weights, np.sqrt(sq))


@pytest.mark.parametrize("m,n", [(1, 1), (1, 5), (5, 1), (2, 3), (3, 2)])
def test_tiny_sequences(m, n):
    x, y = np.arange(m, dtype=float), np.arange(n, dtype=float) * 0.5
    for pattern in ("symmetric1", "symmetric2"):
        res = dtw(x, y, step_pattern=pattern)
        cost, path = slow_dtw(local_matrix(x, y), pattern)
        assert res.cost == pytest.approx(cost)
        np.testing.assert_array_equal(res.path, path)


def test_distance_only_matches_path_kernel_in_both_orientations(rng):
    for pattern in PATTERNS:
        for window, size in WINDOWS:
            x, y = rng.normal(size=(37, 2)), rng.normal(size=(31, 2))
            for a, b in ((x, y), (y, x)):
                full = dtw(a, b, step_pattern=pattern, window=window, window_size=size)
                only = dtw(a, b, step_pattern=pattern, window=window, window_size=size, return_path=False)
                assert only.cost == full.cost


@pytest.mark.parametrize("m,n", [(10, 10), (13, 7), (7, 13), (40, 21), (21, 40), (9, 30)])
@pytest.mark.parametrize("window,size", [("sakoechiba", 0), ("sakoechiba", 3), ("itakura", None), (None, None)])
def test_window_rows_match_the_window_masks(m, n, window, size):
    if window == "sakoechiba" and abs(m - n) > size:
        size = abs(m - n) + size
    kind = {None: K.NO_WINDOW, "sakoechiba": K.SAKOE_CHIBA, "itakura": K.ITAKURA}[window]
    lo, hi = K.window_rows(kind, m, n, -1 if size is None else size)
    mask = np.zeros((m, n), bool)
    for i in range(m):
        mask[i, lo[i] : hi[i] + 1] = True
    np.testing.assert_array_equal(mask, window_mask(m, n, window, size))
    # the transposed window is the mask's transpose
    clo, chi = K.transpose_window(lo, hi, n)
    tmask = np.zeros((n, m), bool)
    for j in range(n):
        tmask[j, clo[j] : chi[j] + 1] = True
    np.testing.assert_array_equal(tmask, mask.T)


# ------------------------------------------------------------------ properties of every path

def step_weights(path, pattern):
    """Weight of each path cell: 1 for the first, 2 after a diagonal move (not symmetric1)."""
    moves = np.diff(path, axis=0)
    diagonal = (moves == 1).all(axis=1)
    w = np.ones(len(path))
    if pattern != "symmetric1":
        w[1:][diagonal] = 2.0
    return w


sequences = st.integers(1, 30).flatmap(
    lambda m: arrays(np.float64, (m, 2), elements=st.floats(-100, 100, allow_nan=False, width=32)))


@settings(max_examples=60, deadline=None)
@given(x=sequences, y=sequences, pattern=st.sampled_from(PATTERNS),
       metric=st.sampled_from(["sqeuclidean", "euclidean"]),
       weights=st.sampled_from([(1.0, 0.0, 0.0), (1.0, 0.5, 2.0), (0.0, 1.0, 0.0)]))
def test_path_properties(x, y, pattern, metric, weights):
    m, n = len(x), len(y)
    if weights[1] or weights[2]:
        if min(m, n) < 3:
            return
    try:
        res = dtw(x, y, step_pattern=pattern, metric=metric, weights=weights)
    except ValueError as err:  # only the slope-constrained pattern can leave no path
        assert pattern == "symmetricP1" and "no warping path" in str(err)
        return
    p = res.path
    assert tuple(p[0]) == (0, 0) and tuple(p[-1]) == (m - 1, n - 1)  # boundaries
    moves = np.diff(p, axis=0)
    assert ((moves >= 0) & (moves <= 1)).all() and (moves.sum(axis=1) >= 1).all()  # monotone, continuous
    assert max(m, n) <= len(p) <= m + n - 1
    local = local_matrix(x, y, weights, metric)[p[:, 0], p[:, 1]]
    assert res.cost == pytest.approx(float(np.sum(step_weights(p, pattern) * local)), rel=1e-9, abs=1e-9)
    if pattern == "symmetricP1":  # no two horizontal or vertical moves in a row
        straight = ~(moves == 1).all(axis=1)
        assert not (straight[1:] & straight[:-1]).any()


# ------------------------------------------------------------------ bad input

@pytest.mark.parametrize(
    "x,y,kw,match",
    [
        (np.array([0.0, np.nan, 1.0]), np.zeros(3), {}, r"sequence 'x' has NaN or inf values in 1 frame\(s\) \(first at frame 1\)"),
        (np.zeros(3), np.array([0.0, np.inf]), {}, "sequence 'y' has NaN or inf"),
        (np.zeros(0), np.zeros(3), {}, "sequence 'x' is empty"),
        (np.zeros((3, 2)), np.zeros((4, 3)), {}, "sequence 'y' has 3 features per frame but the other sequence has 2"),
        (np.zeros((3, 2, 1)), np.zeros(3), {}, "sequence 'x': expected shape"),
        (np.zeros(10), np.zeros(20), {"window": "sakoechiba", "window_size": 5}, "window too narrow.*differ by 10 frames"),
        (np.zeros(10), np.zeros(30), {"window": "itakura"}, "window too narrow: the Itakura parallelogram"),
        (np.zeros(5), np.zeros(20), {"step_pattern": "symmetricP1"}, "no warping path joins the corners"),
        (np.zeros(5), np.zeros(5), {"step_pattern": "asymmetric"}, "Invalid value for 'step_pattern'"),
        (np.zeros(5), np.zeros(5), {"metric": "cityblock"}, "Invalid value for 'metric'"),
        (np.zeros(5), np.zeros(5), {"window": "band"}, "Invalid value for 'window'"),
        (np.zeros(5), np.zeros(5), {"window": "sakoechiba"}, "Invalid value for 'window_size'"),
        (np.zeros(5), np.zeros(5), {"window_size": 3}, "'window_size' is only used with window='sakoechiba'"),
        (np.zeros(5), np.zeros(5), {"weights": (1.0, -1.0, 0.0)}, "Invalid value for 'weights'"),
        (np.zeros(5), np.zeros(5), {"weights": (0.0, 0.0, 0.0)}, "Invalid value for 'weights'"),
        (np.zeros(5), np.zeros(5), {"weights": (1.0, 1.0)}, "Invalid value for 'weights'"),
        (np.zeros(5), np.zeros(5), {"weights": "automatic"}, "Invalid value for 'weights'"),
        (np.zeros(2), np.zeros(5), {"weights": (1.0, 1.0, 0.0)}, "sequence 'x' has 2 frame"),
        (np.zeros(5), np.zeros(5), {"weights": "auto"}, "sequence 'x' is constant"),
        (np.arange(6.0), np.arange(5.0) ** 2, {"weights": "auto"}, "sequence 'x' has a constant first derivative"),
        (np.ones(5), np.ones(5), {"weights": "auto", "weights_method": "exact"}, "Invalid value for 'weights_method'"),
    ],
)
def test_bad_input_gives_a_clear_error(x, y, kw, match):
    with pytest.raises(ValueError, match=match):
        dtw(x, y, **kw)


def test_errors_name_the_sequences():
    with pytest.raises(ValueError, match="sequence 's7' has NaN"):
        dtw(np.array([1.0, np.nan]), np.zeros(3), names=("s7", "s3"))
    with pytest.raises(ValueError, match="'s7' \\(10 frames\\) and 's3' \\(20 frames\\)"):
        dtw(np.zeros(10), np.zeros(20), window="sakoechiba", window_size=2, names=("s7", "s3"))
    with pytest.raises(TypeError, match="'weights' must be 'auto' or three numbers"):
        dtw(np.zeros(3), np.zeros(3), weights=None)


def test_itakura_on_every_small_shape(rng):
    # thin parallelograms: some anti-diagonals hold no window cell, yet a path exists
    for m in range(2, 13):
        for n in range(2, 13):
            x, y = rng.normal(size=(m, 2)), rng.normal(size=(n, 2))
            for pattern in PATTERNS:
                try:
                    d_ref, _, p_ref = reference(x, y, "sqeuclidean", pattern, "itakura", None)
                except ValueError:
                    with pytest.raises(ValueError, match="window too narrow|no warping path"):
                        dtw(x, y, step_pattern=pattern, window="itakura")
                    continue
                res = dtw(x, y, step_pattern=pattern, window="itakura")
                assert res.cost == pytest.approx(d_ref, rel=1e-12)
                np.testing.assert_array_equal(res.path, p_ref)
                assert dtw(x, y, step_pattern=pattern, window="itakura", return_path=False).cost == res.cost


def test_summary_in_plain_words(rng):
    x, y = rng.normal(size=(30, 2)).cumsum(0), rng.normal(size=(25, 2)).cumsum(0)
    text = dtw(x, y, weights="auto", window="sakoechiba", window_size=8, step_pattern="symmetric2").summary()
    assert text.startswith("weighted derivative DTW (wddtw) of 30 and 25 frames")
    assert "sakoechiba, half-width 8 frames" in text and "cost / (M + N)" in text
    assert dtw(x, y, weights=(0, 1, 0)).method == "derivative DTW"
    assert "path" not in dtw(x, y, return_path=False).summary()
    assert "path" not in dtw([1.0], [2.0]).summary()  # a single cell: nothing repeats
