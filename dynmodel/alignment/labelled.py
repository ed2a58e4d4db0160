"""The labelled layer of the alignment engine: trajectories datasets in, xarray out.

Each sequence is used on its valid slice (its first ``n_frames`` frames, see
:mod:`dynmodel.datasets`); a sequence with NaN/inf inside that slice, an empty one, a variable
with other dims than ``(sequence, frame, mode)`` or a window too narrow for the lengths gives an
error naming the sequence.

Examples
--------
>>> import numpy as np
>>> from dynmodel import datasets
>>> from dynmodel.alignment import align_trajectories, pairwise_cost_matrix
>>> t = np.linspace(0, 1, 40)
>>> ds = datasets.trajectories_dataset(
...     {"s1": np.sin(6 * t)[:, None], "s2": np.sin(6 * t[:30] ** 1.2)[:, None],
...      "s3": np.cos(5 * t)[:, None]}, fps=25.0)
>>> al = align_trajectories(ds, "s1", "s2", weights="auto")
>>> al.attrs["source"], al.attrs["target"], int(al["source_frame"][-1]), int(al["target_frame"][-1])
('s1', 's2', 39, 29)
>>> pairwise_cost_matrix(ds).dims
('sequence', 'peer')
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_name
from .. import schema
from .dtw import DTWResult, dtw, feature_groups
from .pairwise import pairwise_costs

__all__ = ["align_trajectories", "pairwise_cost_matrix", "alignment_dataset", "path_local_costs"]

_WEIGHT_ATTRS = ("weight_signal", "weight_first_derivative", "weight_second_derivative")


def _sequence(ds: xr.Dataset, name: str, var: str, modes) -> np.ndarray:
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"'ds' must be a trajectories xarray.Dataset, got {type(ds).__name__}.")
    if var not in ds:
        raise ValueError(f"Invalid value for 'var': the dataset has no variable {var!r} (it has {list(ds.data_vars)}).")
    da = ds[var]
    if D.SEQUENCE not in da.dims or D.FRAME not in da.dims or da.ndim not in (2, 3):
        raise ValueError(
            f"variable {var!r} has dims {da.dims}; expected ({D.SEQUENCE!r}, {D.FRAME!r}[, {D.MODE!r}])."
        )
    names = [str(v) for v in ds[D.SEQUENCE].values]
    check_name("sequence", name, names)
    one = da.sel({D.SEQUENCE: name})
    if modes is not None:
        if D.MODE not in one.dims:
            raise ValueError(f"'modes' given but variable {var!r} has no {D.MODE!r} dim.")
        one = one.sel({D.MODE: list(np.atleast_1d(modes))})
    n = int(ds[D.N_FRAMES].sel({D.SEQUENCE: name})) if D.N_FRAMES in ds else one.sizes[D.FRAME]
    if n < 1:
        raise ValueError(f"sequence {name!r} is empty (n_frames = {n}).")
    one = one.isel({D.FRAME: slice(0, n)}).transpose(D.FRAME, ...)
    return np.asarray(one.values, dtype=np.float64)


def path_local_costs(x, y, path, weights, metric="sqeuclidean") -> np.ndarray:
    """The weighted local cost of each cell ``(i, j)`` of a path (eq. 4's integrand).

    Examples
    --------
    >>> import numpy as np
    >>> path_local_costs(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0]), np.array([[0, 0], [1, 1], [2, 1]]),
    ...                  (1.0, 0.0, 0.0)).tolist()
    [0.0, 1.0, 1.0]
    """
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
    path = np.asarray(path)
    fx, starts, w = feature_groups(x, weights, "x")
    fy, _, _ = feature_groups(y, weights, "y")
    diff2 = (fx[path[:, 0]] - fy[path[:, 1]]) ** 2
    out = np.zeros(len(path))
    for g in range(len(w)):
        s = diff2[:, starts[g] : starts[g + 1]].sum(axis=1)
        out += w[g] * (np.sqrt(s) if metric == "euclidean" else s)
    return out


def alignment_dataset(result: DTWResult, x, y, source: str = "x", target: str = "y",
                      fps: float = 1.0, attrs: dict | None = None) -> xr.Dataset:
    """Wrap a :class:`~dynmodel.alignment.dtw.DTWResult` with a path as an ``alignment`` dataset.

    Parameters
    ----------
    result : DTWResult
        A result with its path (``return_path=True``).
    x, y : array-like
        The two aligned sequences, ``(frame, mode)`` or ``(frame,)``.
    source, target : str
        Their names.
    fps : float
        Frame rate (for the time coordinates).
    attrs : dict, optional
        Further attributes (provenance).

    Returns
    -------
    xarray.Dataset
        The path (``source_frame``, ``target_frame`` along ``step``), the local cost at every step,
        and the costs and settings in attrs.

    Examples
    --------
    >>> from dynmodel.alignment import dtw
    >>> x, y = [0.0, 1.0, 2.0], [0.0, 2.0]
    >>> ds = alignment_dataset(dtw(x, y, return_path=True), x, y, source="a", target="b")
    >>> ds.sizes["step"], ds.attrs["source"], ds.attrs["target"]
    (3, 'a', 'b')
    """
    if result.path is None:
        raise ValueError("the result has no path; align with return_path=True.")
    path = result.path
    local = path_local_costs(x, y, path, result.weights, result.metric)
    ds = xr.Dataset(
        {
            "source_frame": ((D.STEP,), path[:, 0].astype(np.int64)),
            "target_frame": ((D.STEP,), path[:, 1].astype(np.int64)),
            "source_time": ((D.STEP,), path[:, 0] / float(fps)),
            "target_time": ((D.STEP,), path[:, 1] / float(fps)),
            "local_cost": ((D.STEP,), local),
        },
        coords={D.STEP: np.arange(len(path))},
        attrs={
            "source": str(source),
            "target": str(target),
            "cost": float(result.cost),
            "normalized_cost": float(result.normalized_cost),
            **{k: float(w) for k, w in zip(_WEIGHT_ATTRS, result.weights)},
            "metric": result.metric,
            "step_pattern": result.step_pattern,
            "window": result.window or "none",
            "window_size": -1 if result.window_size is None else int(result.window_size),
            "n_frames_source": int(result.shape[0]),
            "n_frames_target": int(result.shape[1]),
            "fps": float(fps),
            "method": result.method,
            "dynmodel_version": __version__,
            **(attrs or {}),
        },
    )
    ds["local_cost"].attrs["description"] = "w0 d(x, y) + w1 d(x', y') + w2 d(x'', y'')"
    return schema.validate(ds, "alignment")


def align_trajectories(ds: xr.Dataset, source: str, target: str, var: str = "trajectory",
                       modes=None, **dtw_kwargs) -> xr.Dataset:
    """Align two sequences of a trajectories dataset; return the path as an ``alignment`` dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        A trajectories dataset (``data_schema/trajectories.toml``): ``var`` with dims
        ``(sequence, frame, mode)`` and ``n_frames``.
    source, target : str
        Names of the two sequences (rows and columns of the cost matrix).
    var : str
        The variable to align.
    modes : int or list of int, optional
        Align on these modes only (e.g. ``1``, the first shape mode as in the paper).
    **dtw_kwargs
        :func:`dynmodel.alignment.dtw.dtw` options: ``weights`` (default ``(1, 0, 0)``; ``"auto"``
        for the paper's automatic weights), ``metric``, ``step_pattern``, ``window``,
        ``window_size``, ``weights_method``, ``seed``.

    Returns
    -------
    xarray.Dataset
        Dims ``step``; variables ``source_frame``, ``target_frame``, their times, and the
        ``local_cost`` of each cell; attrs ``cost``, ``normalized_cost``, the three weights and
        the settings (see ``data_schema/alignment.toml``).

    Examples
    --------
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> trajectories = synthetic_family(n_sequences=3, n_frames=30, seed=0).trajectories
    >>> path = align_trajectories(trajectories, "s1", "s2", weights="auto")
    >>> int(path.sizes["step"]) >= max(int(trajectories.n_frames.sel(sequence=s)) for s in ("s1", "s2"))
    True
    """
    x = _sequence(ds, source, var, modes)
    y = _sequence(ds, target, var, modes)
    res = dtw(x, y, return_path=True, names=(source, target), **dtw_kwargs)
    attrs = {"variable": var}
    if isinstance(dtw_kwargs.get("weights"), str):
        attrs.update(weights_method=str(dtw_kwargs.get("weights_method", "permutation")),
                     seed=str(dtw_kwargs.get("seed", 0)))
    return alignment_dataset(res, x, y, source, target, float(ds.attrs.get("fps", 1.0)), attrs)


def pairwise_cost_matrix(ds: xr.Dataset, var: str = "trajectory", modes=None, sequences=None,
                         normalized: bool = False, **dtw_kwargs) -> xr.DataArray:
    """All-pairs DTW costs of the sequences of a trajectories dataset, computed in parallel.

    Parameters
    ----------
    ds : xarray.Dataset
        A trajectories dataset.
    var, modes
        As in :func:`align_trajectories`.
    sequences : list of str, optional
        A subset of the sequences (default all).
    normalized : bool
        ``cost / (M + N)`` instead of the total cost.
    **dtw_kwargs
        As in :func:`align_trajectories`.

    Returns
    -------
    xarray.DataArray
        Dims ``(sequence, peer)`` (both labelled by sequence name), symmetric, zero diagonal.

    Examples
    --------
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> trajectories = synthetic_family(n_sequences=3, n_frames=30, seed=0).trajectories
    >>> costs = pairwise_cost_matrix(trajectories)
    >>> costs.dims, bool((costs == costs.T).all()), float(costs.sel(sequence="s1", peer="s1"))
    (('sequence', 'peer'), True, 0.0)
    """
    names = [str(v) for v in ds[D.SEQUENCE].values] if sequences is None else [str(s) for s in sequences]
    arrays = [_sequence(ds, name, var, modes) for name in names]
    costs = pairwise_costs(arrays, names=names, normalized=normalized, **dtw_kwargs)
    attrs = {k: (v if isinstance(v, (str, int, float)) else str(v)) for k, v in dtw_kwargs.items()}
    return xr.DataArray(
        costs,
        dims=(D.SEQUENCE, D.PEER),
        coords={D.SEQUENCE: names, D.PEER: names},
        name="normalized_cost" if normalized else "cost",
        attrs={"variable": var, "dynmodel_version": __version__, **attrs},
    )
