"""Features for alignment: what of a trajectory carries timing rather than tracker jitter.

Each function takes and returns a ``trajectories`` dataset and records what it did in
``attrs["features"]``, so an aligned dataset says which features it was aligned on.

- :func:`smooth_trajectories`: a Savitzky–Golay filter along time (a local polynomial fit; it
  removes frame-to-frame jitter and keeps the shape of movements a few frames long);
- :func:`select_modes`: the first ``n`` modes only (the later modes of a face space are mostly
  tracker jitter);
- :func:`standardise`: every mode (or the whole block) scaled to unit pooled standard deviation;
- :func:`combine`: two feature sets of the same sequences (e.g. face and audio) stacked with an
  explicit balance: with the squared Euclidean metric the local cost is
  ``(1 - balance) · C_first + balance · C_second`` when each block has unit mean square.

Examples
--------
>>> import numpy as np
>>> from dynmodel.datasets import trajectories_dataset
>>> rng = np.random.default_rng(0)
>>> t = np.linspace(0, 2 * np.pi, 60)
>>> x = np.c_[np.sin(t), np.cos(t)] + 0.1 * rng.standard_normal((60, 2))
>>> ds = trajectories_dataset({"a": x}, fps=25.0)
>>> sm = smooth_trajectories(ds, window=7)
>>> bool(np.abs(np.diff(sm.trajectory[0], axis=0)).mean() < np.abs(np.diff(ds.trajectory[0], axis=0)).mean())
True
>>> sm.attrs["features"]
'Savitzky-Golay smoothing (7 frames, order 2)'
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy.signal import savgol_filter

from .. import _dims as D
from .._validation import check_int, check_option, check_range

__all__ = ["smooth_trajectories", "select_modes", "standardise", "combine", "describe"]


def describe(ds: xr.Dataset) -> str:
    """What the features of ``ds`` are.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``trajectories`` dataset.

    Returns
    -------
    str
        ``attrs["features"]``, or ``""`` when no step of this module has touched ``ds``.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.datasets import trajectories_dataset
    >>> describe(trajectories_dataset({"a": np.zeros((4, 6))}, fps=25.0))
    ''
    """
    return str(ds.attrs.get("features", ""))


def _add(ds: xr.Dataset, text: str) -> xr.Dataset:
    prior = describe(ds)
    ds.attrs["features"] = f"{prior}; {text}" if prior else text
    return ds


def _filled(x: np.ndarray) -> np.ndarray:
    """NaN frames filled by linear interpolation over time (ends: nearest value)."""
    ok = np.isfinite(x).all(axis=1)
    if ok.all() or not ok.any():
        return x
    idx = np.arange(len(x))
    return np.stack([np.interp(idx, idx[ok], x[ok, j]) for j in range(x.shape[1])], axis=1)


def smooth_trajectories(trajectories: xr.Dataset, window: int = 7, order: int = 2) -> xr.Dataset:
    """Savitzky–Golay smoothing of every trajectory along time.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset. Frames missing inside a sequence are interpolated for the
        filter and stay missing (NaN) in the result.
    window : int
        Odd window length in frames (0 or 1: no smoothing). Sequences shorter than the window
        are smoothed with the longest odd window they hold.
    order : int
        Degree of the local polynomial, below ``window``.

    Returns
    -------
    xarray.Dataset
        A copy with smoothed ``trajectory`` and the smoothing stated in ``attrs["features"]``.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.datasets import trajectories_dataset
    >>> ds = trajectories_dataset({"a": np.arange(10.0)[:, None] ** 2}, fps=25.0)
    >>> np.allclose(smooth_trajectories(ds, 5, 2).trajectory[0, :, 0], np.arange(10.0) ** 2)
    True
    """
    window = check_int("window", window, low=0)
    if window <= 1:
        return trajectories
    if window % 2 == 0:
        raise ValueError(f"Invalid value for 'window': a Savitzky-Golay window has an odd number of frames, got {window}.")
    order = check_int("order", order, low=0, high=window - 1)
    out = trajectories.copy(deep=True)
    x = out["trajectory"].values
    for k, n in enumerate(out[D.N_FRAMES].values.astype(int)):
        w = min(window, n if n % 2 else n - 1)
        if w <= order:
            continue
        v = x[k, :n]
        missing = ~np.isfinite(v).all(axis=1)
        if missing.all():
            continue
        s = savgol_filter(_filled(v), w, order, axis=0, mode="interp")
        s[missing] = np.nan
        x[k, :n] = s
    out["trajectory"].values[:] = x
    return _add(out, f"Savitzky-Golay smoothing ({window} frames, order {order})")


def select_modes(trajectories: xr.Dataset, n_modes: int | None) -> xr.Dataset:
    """The first ``n_modes`` modes (``None``: all).

    Parameters
    ----------
    trajectories : xarray.Dataset
    n_modes : int or None

    Returns
    -------
    xarray.Dataset

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.datasets import trajectories_dataset
    >>> ds = trajectories_dataset({"a": np.zeros((4, 6))}, fps=25.0)
    >>> select_modes(ds, 2).sizes["mode"]
    2
    """
    if n_modes is None:
        return trajectories
    n_modes = check_int("n_modes", n_modes, low=1)
    have = trajectories.sizes[D.MODE]
    if n_modes >= have:
        return trajectories
    out = trajectories.isel({D.MODE: slice(0, n_modes)}).copy()
    return _add(out, f"modes 1-{n_modes} of {have}")


def standardise(trajectories: xr.Dataset, per_mode: bool = False) -> xr.Dataset:
    """Scale to unit pooled mean square per frame (the whole block) or per mode.

    The pooled statistics use every valid frame of every sequence. ``per_mode=False`` keeps the
    modes' relative sizes (a PCA's variance order) and makes the squared distance between two
    frames average about 2 whatever the space's units.

    Parameters
    ----------
    trajectories : xarray.Dataset
    per_mode : bool
        Each mode centred and scaled to unit standard deviation instead.

    Returns
    -------
    xarray.Dataset

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.datasets import trajectories_dataset
    >>> ds = trajectories_dataset({"a": np.c_[np.arange(5.0), 10 * np.arange(5.0)]}, fps=25.0)
    >>> z = standardise(ds, per_mode=True).trajectory.values[0]
    >>> np.round(z.std(axis=0), 6).tolist()
    [1.0, 1.0]
    """
    x = trajectories["trajectory"].values
    flat = x.reshape(-1, x.shape[-1])
    flat = flat[np.isfinite(flat).all(axis=1)]
    if flat.size == 0:
        raise ValueError("'trajectories' has no valid frame to standardise.")
    centre = flat.mean(axis=0)
    if per_mode:
        scale = flat.std(axis=0)
        scale[scale == 0] = 1.0
        text = "each mode standardised"
    else:
        scale = np.full(x.shape[-1], np.sqrt(((flat - centre) ** 2).sum(axis=1).mean()) or 1.0)
        text = "standardised (unit mean square per frame)"
    out = trajectories.copy(deep=True)
    out["trajectory"].values[:] = (x - centre) / scale
    return _add(out, text)


def combine(first: xr.Dataset, second: xr.Dataset, balance: float = 0.5) -> xr.Dataset:
    """Two feature sets of the same sequences side by side, with an explicit balance.

    Each is standardised (:func:`standardise`, whole block) and scaled by ``sqrt(1 - balance)``
    and ``sqrt(balance)``, so that under the squared Euclidean metric the local cost is
    ``(1 - balance) · C_first + balance · C_second``.

    Parameters
    ----------
    first, second : xarray.Dataset
        ``trajectories`` datasets with the same sequences and frames (e.g. face and audio).
    balance : float
        Share of ``second`` in the cost, in [0, 1].

    Returns
    -------
    xarray.Dataset
        ``space`` is ``"<first>+<second>"``; modes numbered 1..(m1 + m2).

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.datasets import trajectories_dataset
    >>> a = trajectories_dataset({"s": np.arange(8.0).reshape(4, 2)}, fps=25.0, space="shape")
    >>> b = trajectories_dataset({"s": np.ones((4, 3))}, fps=25.0, space="audio")
    >>> both = combine(a, b, balance=0.25)
    >>> both.sizes["mode"], both.attrs["space"]
    (5, 'shape+audio')
    """
    balance = check_range("balance", balance, low=0.0, high=1.0)
    names_a = [str(n) for n in first[D.SEQUENCE].values]
    names_b = [str(n) for n in second[D.SEQUENCE].values]
    if names_a != names_b or first.sizes[D.FRAME] != second.sizes[D.FRAME]:
        raise ValueError(f"the two feature sets must have the same sequences and frames; got {names_a} "
                         f"({first.sizes[D.FRAME]} frames) and {names_b} ({second.sizes[D.FRAME]} frames).")
    a = standardise(first)["trajectory"].values * np.sqrt(1.0 - balance)
    b = standardise(second)["trajectory"].values * np.sqrt(balance)
    out = first.drop_vars([D.MODE, "trajectory"]).copy()
    out["trajectory"] = ((D.SEQUENCE, D.FRAME, D.MODE), np.concatenate([a, b], axis=2))
    out = out.assign_coords({D.MODE: np.arange(1, a.shape[2] + b.shape[2] + 1)})
    if D.VALID in out:
        out[D.VALID] = out[D.VALID] & second[D.VALID] if D.VALID in second else out[D.VALID]
    space_a, space_b = str(first.attrs.get("space", "first")), str(second.attrs.get("space", "second"))
    out.attrs["space"] = f"{space_a}+{space_b}"
    out.attrs["features"] = (f"[{describe(first) or space_a}] and [{describe(second) or space_b}], each standardised, "
                             f"balance {balance:g} on {space_b}")
    return out
