"""Time maps: built from warping paths, composed, inverted, used to resample."""

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel.alignment import timemap as tm


@st.composite
def warping_paths(draw, max_len=40):
    """A random warping path from (0, 0), as (source, reference) pairs."""
    steps = draw(st.lists(st.sampled_from([(1, 0), (0, 1), (1, 1)]), min_size=1, max_size=max_len))
    p = np.vstack([[0, 0], np.cumsum(np.array(steps), axis=0)])
    return p


@st.composite
def time_maps(draw):
    """A strictly increasing map from 0 to M - 1 on N frames, with bounded slopes."""
    n = draw(st.integers(2, 40))
    rates = np.array(draw(st.lists(st.floats(0.3, 3.0), min_size=n - 1, max_size=n - 1)))
    h = np.r_[0.0, np.cumsum(rates)]
    m = draw(st.integers(2, 60))
    return h / h[-1] * (m - 1)


def _slow_raw_time_map(path):
    ref, src = path[:, 1], path[:, 0]
    return np.array([src[ref == j].mean() for j in range(ref.max() + 1)])


@given(warping_paths(), st.booleans())
def test_time_map_from_any_path_increases_and_is_pinned(path, smooth):
    m = path[-1, 0] + 1
    n = path[-1, 1] + 1
    if m == 1 and n > 1:
        with pytest.raises(ValueError, match="no strictly increasing"):
            tm.time_map_from_path(path, smooth=smooth)
        return
    h = tm.time_map_from_path(path, smooth=smooth)
    assert h.shape == (n,)
    if n == 1:  # a one-frame reference shows the source's first frame
        assert h.tolist() == [0.0]
        return
    assert (np.diff(h) > 0).all()
    assert h[0] == 0 and h[-1] == m - 1
    assert (h >= 0).all() and (h <= m - 1).all()


@given(warping_paths())
def test_raw_time_map_matches_slow_reference(path):
    np.testing.assert_allclose(tm.raw_time_map(path), _slow_raw_time_map(path))
    # the reference axis can be either column
    np.testing.assert_allclose(tm.raw_time_map(path[:, ::-1], reference_axis=0), _slow_raw_time_map(path))


@given(warping_paths(), st.booleans())
def test_time_map_stays_between_neighbouring_runs_of_the_path(path, smooth):
    """At a reference frame, the map lies between the source times of the runs before and after.

    The first and last runs are replaced by the pinned corners (0, 0) and (N - 1, M - 1), so
    next to them the bound is the corner.
    """
    if path[-1, 0] == 0 or path[-1, 1] == 0:
        return
    h = tm.time_map_from_path(path, smooth=smooth)
    raw = tm.raw_time_map(path)
    values = np.unique(raw)  # one value per run of equal source time, increasing
    g = len(values)
    lower = np.array([values[k - 1] if 1 <= k - 1 <= g - 2 else 0.0 for k in range(g)])
    upper = np.array([values[k + 1] if 1 <= k + 1 <= g - 2 else float(path[-1, 0]) for k in range(g)])
    run = np.searchsorted(values, raw)
    assert (h >= lower[run] - 1e-9).all() and (h <= upper[run] + 1e-9).all()


def test_diagonal_path_gives_identity():
    path = np.c_[np.arange(10), np.arange(10)]
    for smooth in (False, True):
        np.testing.assert_allclose(tm.time_map_from_path(path, smooth=smooth), np.arange(10.0))
    assert tm.frozen_fraction(tm.raw_time_map(path)) == 0.0


def test_frozen_run_is_spread_over_the_run():
    # reference frames 2..5 all see source frame 2: frozen in the raw map, spread in the time map
    path = np.array([[0, 0], [1, 1], [2, 2], [2, 3], [2, 4], [2, 5], [3, 6], [4, 7]])
    raw = tm.raw_time_map(path)
    assert tm.frozen_fraction(raw) == pytest.approx(3 / 7)
    h = tm.time_map_from_path(path, smooth=False)
    assert (np.diff(h) > 0).all()
    assert h[3.5 == np.arange(8)].size == 0  # knot at the run's centre 3.5 has source time 2
    np.testing.assert_allclose(np.interp(3.5, np.arange(8), h), 2.0)


@settings(max_examples=60)
@given(time_maps())
def test_compose_with_inverse_is_identity(h):
    m = int(round(h[-1])) + 1
    g = tm.invert(h, m)
    assert (np.diff(g) > 0).all()
    # the only error is from sampling each map at whole frames: at most one frame's step of the other
    np.testing.assert_allclose(tm.compose(h, g), np.arange(len(h)), atol=np.diff(g).max() + 1e-9)
    np.testing.assert_allclose(tm.compose(g, h), np.arange(m), atol=np.diff(h).max() + 1e-9)


def test_compose_of_affine_maps_is_exact():
    # reference 11 frames -> middle 21 frames (slope 2) -> source 41 frames (slope 2)
    a = np.linspace(0, 20, 11)
    b = np.linspace(0, 40, 21)
    np.testing.assert_allclose(tm.compose(a, b), np.linspace(0, 40, 11))
    np.testing.assert_allclose(tm.invert(a), np.linspace(0, 10, 21))


@given(st.integers(1, 30), st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_resample_is_exact_at_integer_times(m, d, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(m, d)) * 10 ** rng.uniform(-3, 3)
    times = rng.permutation(np.arange(m)).astype(float)
    for method in ("linear", "pchip"):
        np.testing.assert_array_equal(tm.resample(x, times, method=method), x[times.astype(int)])


def test_resample_matches_numpy_interp_between_frames():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(12, 3))
    t = np.sort(rng.uniform(0, 11, size=30))
    expected = np.column_stack([np.interp(t, np.arange(12), x[:, k]) for k in range(3)])
    np.testing.assert_allclose(tm.resample(x, t), expected)


def test_resample_dataarray_keeps_labels():
    x = xr.DataArray(np.arange(8.0).reshape(4, 2), dims=("frame", "mode"), coords={"mode": [1, 2]})
    out = tm.resample(x, [0.0, 0.5, 3.0])
    assert out.dims == ("ref_frame", "mode")
    assert out["mode"].values.tolist() == [1, 2]
    np.testing.assert_allclose(out.values[:, 0], [0.0, 1.0, 6.0])


def test_linear_time_map():
    np.testing.assert_allclose(tm.linear_time_map(5, 9), [0, 2, 4, 6, 8])
    assert tm.linear_time_map(1, 9).tolist() == [0.0]
    with pytest.raises(ValueError, match="n_source"):
        tm.linear_time_map(3, 0)


@pytest.mark.parametrize(
    "path, match",
    [
        (np.zeros((0, 2), int), "shape"),
        (np.array([[1, 0], [2, 1]]), "warping path"),
        (np.array([[0, 0], [2, 1]]), "warping path"),
        (np.array([[0, 0], [0, 0]]), "warping path"),
        (np.array([[0, 0], [1, 0.5]]), "integer"),
    ],
)
def test_bad_paths_are_refused(path, match):
    with pytest.raises(ValueError, match=match):
        tm.time_map_from_path(path)


def test_bad_maps_are_refused():
    with pytest.raises(ValueError, match="strictly increasing"):
        tm.invert([0.0, 1.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="NaN"):
        tm.compose([0.0, np.nan], [0.0, 1.0])
    with pytest.raises(ValueError, match="covers only"):
        tm.compose([0.0, 5.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="NaN"):
        tm.resample(np.array([[0.0], [np.nan]]), [0.5])
    with pytest.raises(ValueError, match="reference_axis"):
        tm.raw_time_map([[0, 0]], reference_axis=2)


@settings(max_examples=60)
@given(time_maps(), st.data())
def test_composition_of_increasing_maps_increases_and_is_pinned(h, data):
    m = int(round(h[-1])) + 1
    rates = np.array(data.draw(st.lists(st.floats(0.3, 3.0), min_size=m - 1, max_size=m - 1)))
    k = data.draw(st.integers(2, 50))
    g = np.r_[0.0, np.cumsum(rates)] / rates.sum() * (k - 1)  # middle (m frames) -> source (k frames)
    c = tm.compose(h, g)
    assert (np.diff(c) > 0).all()
    assert c[0] == 0 and c[-1] == pytest.approx(k - 1)
    # the composition is g evaluated at h: compare with scipy's linear interpolant
    from scipy.interpolate import interp1d

    np.testing.assert_allclose(c, interp1d(np.arange(m), g)(np.clip(h, 0, m - 1)))
