"""Time maps: warping paths turned into strictly increasing fractional maps, and their algebra.

A DTW warping path is many-to-one: several reference frames can be matched to one source frame
(the source *freezes*) and one reference frame to several source frames (the source *skips*).
Played back frame by frame, that repeats frames of a face. A **time map** instead gives, for
every frame ``j`` of the reference, the (fractional) source frame ``h(j)`` to show there; it is
strictly increasing, starts at 0 and ends at the source's last frame (the boundary condition of
DTW), and a trajectory is *resampled* at ``h(j)`` by interpolation.

Conventions used throughout :mod:`dynmodel.alignment`:

- a time map is a 1-d float array of length ``N`` (the number of reference frames) holding
  source times in source frames, ``h[0] == 0`` and ``h[-1] == M - 1``;
- ``compose(to_middle, to_source)`` follows a chain reference → middle → source;
- :func:`frozen_fraction` is the fraction of reference frames after the first whose source time
  does not advance (0 for a strictly increasing map, the many-to-one runs of a raw path
  otherwise).

These functions work on numpy arrays (they are the arithmetic of time maps);
:func:`resample` also takes and returns a labelled :class:`xarray.DataArray`.

Examples
--------
>>> import numpy as np
>>> path = np.array([[0, 0], [0, 1], [1, 2], [2, 3], [3, 3]])   # (source, reference) pairs
>>> h = time_map_from_path(path, smooth=False)
>>> h.tolist()
[0.0, 0.5, 1.0, 3.0]
>>> raw_time_map(path).tolist()   # the many-to-one correspondence: frame 1 repeats source 0
[0.0, 0.0, 1.0, 2.5]
>>> frozen_fraction(raw_time_map(path))
0.3333333333333333
>>> resample(np.array([[0.0], [10.0], [20.0], [30.0]]), h).ravel().tolist()
[0.0, 5.0, 10.0, 30.0]
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy.interpolate import PchipInterpolator

from .. import _dims as D
from .._validation import check_option

__all__ = [
    "time_map_from_path",
    "raw_time_map",
    "linear_time_map",
    "compose",
    "invert",
    "resample",
    "frozen_fraction",
    "check_time_map",
]


def _check_path(path, reference_axis: int) -> tuple[np.ndarray, np.ndarray]:
    check_option("reference_axis", reference_axis, (0, 1))
    p = np.asarray(path)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
        raise ValueError(f"'path' must be a (K, 2) array of index pairs, got shape {p.shape}.")
    if not np.issubdtype(p.dtype, np.integer):
        if not np.all(np.isfinite(p)) or not np.all(p == np.round(p)):
            raise ValueError("'path' must hold integer frame indices.")
        p = p.astype(np.int64)
    ref, src = p[:, reference_axis], p[:, 1 - reference_axis]
    steps = np.diff(p, axis=0)
    if (p[0] != 0).any() or (steps < 0).any() or (steps > 1).any() or (steps.sum(axis=1) == 0).any():
        raise ValueError(
            "'path' must be a warping path: start at (0, 0), and every step advance one or both "
            "indices by exactly 1."
        )
    return ref, src


def raw_time_map(path, reference_axis: int = 1) -> np.ndarray:
    """The many-to-one correspondence of a warping path: mean source frame at each reference frame.

    Non-decreasing but not strictly: a run of reference frames matched to one source frame gives
    equal values (the frozen frames). This is what frame-by-frame playback of a DTW alignment
    shows; :func:`time_map_from_path` turns it into a proper time map.

    Parameters
    ----------
    path : array of int, shape (K, 2)
        Warping path of index pairs from ``(0, 0)`` to the last frames of both sequences.
    reference_axis : {0, 1}
        Column of ``path`` that indexes the reference (default 1: ``dtw(source, reference)``).

    Returns
    -------
    ndarray of float, shape (N,)
        ``N`` = number of reference frames.

    Examples
    --------
    >>> raw_time_map([[0, 0], [1, 0], [2, 1], [2, 2]]).tolist()
    [0.5, 2.0, 2.0]
    """
    ref, src = _check_path(path, reference_axis)
    n_ref = int(ref[-1]) + 1
    sums = np.bincount(ref, weights=src.astype(float), minlength=n_ref)
    counts = np.bincount(ref, minlength=n_ref)
    return sums / counts


def _knots(raw: np.ndarray, n_source: int) -> tuple[np.ndarray, np.ndarray]:
    """Strictly increasing knots through a non-decreasing staircase, endpoints pinned."""
    n_ref = len(raw)
    # group reference frames that share one source time: one knot at the centre of each group
    starts = np.flatnonzero(np.r_[True, np.diff(raw) != 0])
    ends = np.r_[starts[1:], n_ref]
    centres = (starts + ends - 1) / 2.0
    values = raw[starts]
    # the first and last groups are replaced by the pinned endpoints (0, 0) and (N-1, M-1)
    inner = slice(1, len(starts) - 1)
    r = np.r_[0.0, centres[inner], n_ref - 1.0]
    s = np.r_[0.0, values[inner], n_source - 1.0]
    return r, s


def time_map_from_path(path, reference_axis: int = 1, smooth: bool = True,
                       n_source: int | None = None) -> np.ndarray:
    """Turn a warping path into a strictly increasing fractional time map.

    The raw correspondence (:func:`raw_time_map`) is a staircase. Each run of reference frames
    that share one source time becomes a single knot at the run's centre; the endpoints are
    pinned to ``(0, 0)`` and ``(N - 1, M - 1)`` (the path's corners). The map interpolates the
    knots, linearly (``smooth=False``) or with a monotone cubic spline (``smooth=True``, scipy's
    :class:`~scipy.interpolate.PchipInterpolator`, which cannot overshoot), so it is strictly
    increasing either way.

    Parameters
    ----------
    path : array of int, shape (K, 2)
        Warping path.
    reference_axis : {0, 1}
        Column of ``path`` that indexes the reference (default 1: ``dtw(source, reference)``).
    smooth : bool
        Monotone spline (default) or piecewise-linear interpolation of the knots.
    n_source : int, optional
        Number of source frames; by default the path's last source index + 1.

    Returns
    -------
    ndarray of float, shape (N,)
        Source time (fractional source frame) at each reference frame (``[0.0]`` for a
        one-frame reference).

    Raises
    ------
    ValueError
        If ``path`` is not a warping path, or the source has a single frame while the
        reference has several (no increasing map exists).

    Examples
    --------
    >>> path = [[0, 0], [1, 1], [1, 2], [1, 3], [2, 4]]
    >>> time_map_from_path(path, smooth=False).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0]
    """
    ref, src = _check_path(path, reference_axis)
    m = int(src[-1]) + 1 if n_source is None else int(n_source)
    if n_source is not None and m != int(src[-1]) + 1:
        raise ValueError(f"'n_source' is {m} but the path ends at source frame {int(src[-1])}.")
    raw = raw_time_map(path, reference_axis)
    n = len(raw)
    if n == 1:
        return np.zeros(1)
    if m == 1:
        raise ValueError(
            f"the source has 1 frame and the reference {n}: no strictly increasing time map exists."
        )
    r, s = _knots(raw, m)
    grid = np.arange(n, dtype=float)
    if smooth and len(r) > 2:
        h = PchipInterpolator(r, s)(grid)
    else:
        h = np.interp(grid, r, s)
    h[0], h[-1] = 0.0, m - 1.0
    return _force_increasing(h)


def _force_increasing(h: np.ndarray) -> np.ndarray:
    # guard against rounding ties (spline values equal to the last bit); never moves a value by
    # more than a few ulps on maps built from knots
    bad = np.diff(h) <= 0
    if bad.any():
        for k in np.flatnonzero(bad):
            h[k + 1] = np.nextafter(h[k], np.inf)
    return h


def linear_time_map(n_reference: int, n_source: int) -> np.ndarray:
    """Linear stretching: source time ``j·(M-1)/(N-1)`` at reference frame ``j``.

    Examples
    --------
    >>> linear_time_map(3, 5).tolist()
    [0.0, 2.0, 4.0]
    """
    for name, value in (("n_reference", n_reference), ("n_source", n_source)):
        if int(value) < 1:
            raise ValueError(f"'{name}' must be at least 1, got {value!r}.")
    if n_reference == 1:
        return np.zeros(1)
    return np.linspace(0.0, n_source - 1.0, int(n_reference))


def check_time_map(time_map, name: str = "time_map", strict: bool = True) -> np.ndarray:
    """Return ``time_map`` as a float array, or raise ``ValueError`` saying what is wrong."""
    h = np.asarray(time_map, dtype=float)
    if h.ndim != 1 or h.size == 0:
        raise ValueError(f"'{name}' must be a non-empty 1-d array, got shape {h.shape}.")
    if not np.isfinite(h).all():
        raise ValueError(f"'{name}' has NaN or infinite values.")
    d = np.diff(h)
    if strict and (d <= 0).any():
        raise ValueError(f"'{name}' must be strictly increasing; it is not at index {int(np.argmax(d <= 0)) + 1}.")
    if not strict and (d < 0).any():
        raise ValueError(f"'{name}' must be non-decreasing; it decreases at index {int(np.argmax(d < 0)) + 1}.")
    if h[0] < 0:
        raise ValueError(f"'{name}' starts before source frame 0: source times must be >= 0, got {h[0]:g}.")
    return h


def compose(to_middle, to_source) -> np.ndarray:
    """Follow two time maps in a chain: reference → middle, then middle → source.

    ``to_middle`` gives middle-sequence times at each reference frame; ``to_source`` gives
    source times at each middle frame. The result gives source times at each reference frame:
    ``to_source`` evaluated (by linear interpolation) at ``to_middle``. Strictly increasing maps
    compose to a strictly increasing map.

    Examples
    --------
    >>> compose([0.0, 1.5, 3.0], [0.0, 2.0, 4.0, 6.0]).tolist()
    [0.0, 3.0, 6.0]
    """
    a = check_time_map(to_middle, "to_middle", strict=False)
    b = check_time_map(to_source, "to_source", strict=False)
    if a[-1] > len(b) - 1 + 1e-9:
        raise ValueError(
            f"'to_middle' reaches middle frame {a[-1]:g}, but 'to_source' covers only "
            f"{len(b)} middle frames."
        )
    return np.interp(a, np.arange(len(b), dtype=float), b)


def invert(time_map, n_source: int | None = None) -> np.ndarray:
    """Invert a strictly increasing time map: reference time at each source frame.

    Parameters
    ----------
    time_map : array, shape (N,)
        Source times at reference frames, from 0 to ``M - 1``.
    n_source : int, optional
        Number of source frames ``M``; by default ``round(time_map[-1]) + 1``.

    Examples
    --------
    >>> invert([0.0, 2.0, 4.0]).tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0]
    """
    h = check_time_map(time_map)
    m = int(round(h[-1])) + 1 if n_source is None else int(n_source)
    if m < 1:
        raise ValueError(f"'n_source' must be at least 1, got {n_source!r}.")
    g = np.interp(np.arange(m, dtype=float), h, np.arange(len(h), dtype=float))
    return g


def resample(trajectory, times, method: str = "linear"):
    """Evaluate a ``(frame, mode)`` trajectory at fractional frame times.

    Exact at integer times (the trajectory's own frames). Times outside ``[0, M - 1]`` are
    clipped to the ends.

    Parameters
    ----------
    trajectory : ndarray (frame, ...) or xarray.DataArray with a ``frame`` dimension
    times : array of float, shape (N,)
        Fractional source frames (a time map).
    method : {"linear", "pchip"}
        Linear interpolation (default) or a monotone cubic (no overshoot between frames).

    Returns
    -------
    ndarray (N, ...) or xarray.DataArray with ``frame`` replaced by ``ref_frame``

    Examples
    --------
    >>> resample(np.arange(4.0)[:, None] ** 2, [0, 1.5, 3]).ravel().tolist()
    [0.0, 2.5, 9.0]
    """
    check_option("method", method, ("linear", "pchip"))
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or not np.isfinite(t).all():
        raise ValueError("'times' must be a 1-d array of finite values.")
    if isinstance(trajectory, xr.DataArray):
        if D.FRAME not in trajectory.dims:
            raise ValueError(f"'trajectory' must have a '{D.FRAME}' dimension, got {trajectory.dims}.")
        da = trajectory.transpose(D.FRAME, ...)
        values = resample(da.values, t, method)
        coords = {k: v for k, v in da.coords.items() if D.FRAME not in v.dims}
        return xr.DataArray(values, dims=(D.REF_FRAME, *da.dims[1:]), coords=coords, attrs=da.attrs)
    x = np.asarray(trajectory, dtype=float)
    if x.ndim == 0 or len(x) == 0:
        raise ValueError(f"'trajectory' must have at least one frame, got shape {x.shape}.")
    if not np.isfinite(x).all():
        raise ValueError("'trajectory' has NaN or infinite values; fill missing frames first.")
    m = len(x)
    t = np.clip(t, 0.0, m - 1.0)
    if m == 1:
        return np.repeat(x, len(t), axis=0)
    if method == "pchip":
        out = PchipInterpolator(np.arange(m, dtype=float), x, axis=0)(t)
    else:
        lo = np.minimum(np.floor(t).astype(np.int64), m - 2)
        frac = (t - lo).reshape((-1,) + (1,) * (x.ndim - 1))
        out = x[lo] * (1.0 - frac) + x[lo + 1] * frac
    # exact at integer times whatever the arithmetic above did
    integer = t == np.round(t)
    out[integer] = x[t[integer].astype(np.int64)]
    return out


def frozen_fraction(time_map, tol: float = 1e-9) -> float:
    """Fraction of reference frames after the first whose source time does not advance.

    Parameters
    ----------
    time_map : array, shape (N,)
        A non-decreasing map, usually :func:`raw_time_map` of a warping path (a strictly
        increasing time map gives 0).
    tol : float
        An advance of at most ``tol`` frames counts as frozen.

    Examples
    --------
    >>> frozen_fraction([0.0, 0.0, 0.0, 1.0, 2.0])
    0.5
    """
    h = check_time_map(time_map, strict=False)
    if len(h) < 2:
        return 0.0
    return float(np.mean(np.diff(h) <= tol))
