"""Keogh & Pazzani's derivative estimate."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dynmodel.alignment.derivatives import derivative

from ._reference_dtw import keogh_pazzani


def test_matches_the_formula_written_as_a_loop(rng):
    x = rng.normal(size=(40, 3))
    np.testing.assert_allclose(derivative(x), keogh_pazzani(x), rtol=0, atol=0)
    np.testing.assert_allclose(derivative(x, order=2), keogh_pazzani(keogh_pazzani(x)), rtol=0, atol=0)
    np.testing.assert_array_equal(derivative(x, order=0), x)


def test_end_points_copy_their_neighbours(rng):
    x = rng.normal(size=12)
    d = derivative(x)
    assert d[0] == d[1] and d[-1] == d[-2]
    assert d[1] == ((x[1] - x[0]) + (x[2] - x[0]) / 2) / 2


def test_per_dimension_and_shape(rng):
    x = rng.normal(size=(20, 4))
    d = derivative(x)
    assert d.shape == x.shape and d.dtype == np.float64
    for k in range(4):
        np.testing.assert_array_equal(d[:, k], derivative(x[:, k]))


def test_exact_on_lines_and_parabolas():
    t = np.arange(10.0)
    np.testing.assert_allclose(derivative(3 * t + 1), 3.0)
    # interior of a parabola: 2t - 1/2 (the estimate averages the backward and central differences)
    np.testing.assert_allclose(derivative(t**2)[1:-1], 2 * t[1:-1] - 0.5)


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.integers(3, 40), elements=st.floats(-1e3, 1e3)), st.floats(-10, 10))
def test_linear_in_the_signal(x, c):
    np.testing.assert_allclose(derivative(c * x), c * derivative(x), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(derivative(x + c), derivative(x), rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("bad,match", [
    (np.zeros(2), "has 2 frame\\(s\\): a derivative needs at least 3"),
    (np.zeros((2, 2, 2)), "expected shape"),
])
def test_bad_input(bad, match):
    with pytest.raises(ValueError, match=match):
        derivative(bad, name="x")


@pytest.mark.parametrize("order", [3, -1, 1.5, True])
def test_bad_order(order):
    with pytest.raises(ValueError, match="Invalid value for 'order'"):
        derivative(np.zeros(5), order=order)
