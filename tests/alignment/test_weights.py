"""Automatic weights of weighted derivative DTW (paper eqs. 5-10)."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.alignment import weights as W
from dynmodel.alignment.derivatives import derivative
from dynmodel.alignment.weights import automatic_weights, signal_weights


def walk(rng, n, d=2):
    return np.cumsum(rng.normal(size=(n, d)), axis=0)


def test_seeded_and_reproducible(rng):
    x, y = walk(rng, 60), walk(rng, 70)
    assert automatic_weights(x, y, seed=11) == automatic_weights(x, y, seed=11)
    assert automatic_weights(x, y, seed=11) != automatic_weights(x, y, seed=12)
    g1, g2 = np.random.default_rng(5), np.random.default_rng(5)
    assert automatic_weights(x, y, seed=g1) == automatic_weights(x, y, seed=g2)


def test_permutation_estimator_follows_the_paper(rng):
    # eqs. 5, 6 and 10 written out with the same permutation as the implementation draws
    s = walk(rng, 50, 3)
    d1, d2 = derivative(s, 1), derivative(s, 2)
    p = np.random.default_rng(7).permutation(len(s))
    num = np.sum((s[p] - s) ** 2)
    expected = (1.0, num / np.sum((d1[p] - d1) ** 2), num / np.sum((d2[p] - d2) ** 2))
    np.testing.assert_allclose(signal_weights(s, rng=np.random.default_rng(7)), expected, rtol=1e-12)


def test_average_of_the_two_signals(rng):
    x, y = walk(rng, 40), walk(rng, 55)
    g = np.random.default_rng(3)
    wx, wy = signal_weights(x, rng=g), signal_weights(y, rng=g)
    np.testing.assert_allclose(automatic_weights(x, y, seed=3), (np.array(wx) + np.array(wy)) / 2, rtol=1e-12)
    assert automatic_weights(x, seed=3) == signal_weights(x, rng=np.random.default_rng(3))


def test_expectation_closed_form(rng):
    s = walk(rng, 80, 2)
    num = s.var(axis=0).sum()
    expected = (1.0, num / derivative(s, 1).var(axis=0).sum(), num / derivative(s, 2).var(axis=0).sum())
    np.testing.assert_allclose(signal_weights(s, method="expectation"), expected, rtol=1e-12)


def test_numerator_expectation_is_two_t_var(rng):
    # the identity behind the closed form: E sum_t (s_P(t) - s_t)^2 = 2 T var(s)
    s = rng.normal(size=30)
    g = np.random.default_rng(0)
    mean = np.mean([np.sum((s[g.permutation(30)] - s) ** 2) for _ in range(20000)])
    assert mean == pytest.approx(2 * 30 * s.var(), rel=0.01)


def test_permutation_estimator_converges_to_the_expectation(rng):
    s = walk(rng, 200, 2)
    exact = np.array(signal_weights(s, method="expectation"))
    errors = []
    for n_perm in (1, 30, 1000):
        est = np.array(signal_weights(s, rng=np.random.default_rng(1), n_permutations=n_perm))
        errors.append(np.max(np.abs(est[1:] / exact[1:] - 1)))
    assert errors[-1] < 0.02
    assert errors[-1] < errors[0]


@pytest.mark.parametrize("method", ["permutation", "expectation"])
@pytest.mark.parametrize("c", [0.1, 3.0, 40.0])
def test_scaling_a_derivative_by_c_scales_its_weight_by_one_over_c_squared(rng, method, c, monkeypatch):
    s = walk(rng, 60, 2)
    base = signal_weights(s, method=method, rng=np.random.default_rng(2))
    real = W.derivative
    monkeypatch.setattr(W, "derivative", lambda a, q, name="x": (c if q == 1 else 1.0) * real(a, q, name=name))
    scaled = signal_weights(s, method=method, rng=np.random.default_rng(2))
    assert scaled[1] == pytest.approx(base[1] / c**2, rel=1e-12)
    assert scaled[2] == pytest.approx(base[2], rel=1e-12)


def test_weights_are_the_ratio_for_a_time_stretched_sine():
    # sampling the same sine twice as densely halves its derivative: w1 grows about 4x
    t1, t2 = np.linspace(0, 4 * np.pi, 200), np.linspace(0, 4 * np.pi, 400)
    w1 = signal_weights(np.sin(t1), method="expectation")[1]
    w2 = signal_weights(np.sin(t2), method="expectation")[1]
    assert w2 / w1 == pytest.approx(4.0, rel=0.02)


def test_euclidean_metric_gets_square_roots(rng):
    x, y = walk(rng, 40), walk(rng, 50)
    sq = automatic_weights(x, y, seed=1)
    eu = automatic_weights(x, y, seed=1, metric="euclidean")
    np.testing.assert_allclose(eu, np.sqrt(sq))


def test_invariant_to_signal_scale_and_offset(rng):
    x = walk(rng, 50)
    a = signal_weights(x, method="expectation")
    b = signal_weights(7.0 * x + 100.0, method="expectation")
    np.testing.assert_allclose(a, b, rtol=1e-9)


@pytest.mark.parametrize("signal,match", [
    (np.full(20, 3.0), "sequence 'x' is constant"),
    (np.full((20, 2), -1.0), "sequence 'x' is constant"),
    (np.linspace(0, 1e6, 30) + 5e5, "constant first derivative"),
    (np.stack([np.arange(20.0), 2 * np.arange(20.0)], axis=1), "constant first derivative"),
    (np.array([0.0, np.nan, 1.0, 2.0]), "NaN or inf"),
    (np.zeros(0), "is empty"),
    (np.array([1.0, 2.0]), "a derivative needs at least 3"),
    (np.array([1.0, 2.0, 0.0]), "constant first derivative"),  # 3 frames: one interior estimate
])
@pytest.mark.parametrize("method", ["permutation", "expectation"])
def test_constant_and_bad_signals_give_a_clear_error(signal, match, method):
    with pytest.raises(ValueError, match=match):
        automatic_weights(signal, np.sin(np.arange(20.0)), method=method)


def test_the_second_signal_is_named(rng):
    with pytest.raises(ValueError, match="sequence 's3' is constant"):
        automatic_weights(walk(rng, 20), np.zeros(20), names=("s7", "s3"))


def test_short_signals_never_divide_by_zero():
    # 4 frames: some permutations leave a derivative unchanged; they are redrawn
    for seed in range(30):
        w = automatic_weights(np.array([0.0, 1.0, 5.0, 6.0]), np.array([2.0, 0.0, 1.0, 4.0, 0.0]), seed=seed)
        assert np.all(np.isfinite(w)) and w[1] > 0 and w[2] > 0


@pytest.mark.parametrize("kw,match", [
    ({"method": "exact"}, "Invalid value for 'method'"),
    ({"metric": "cosine"}, "Invalid value for 'metric'"),
    ({"n_permutations": 0}, "Invalid value for 'n_permutations'"),
])
def test_bad_options(rng, kw, match):
    with pytest.raises(ValueError, match=match):
        automatic_weights(walk(rng, 20), **kw)
