"""Figures of the common time base: the alignment graph and its paths, time maps, modes aligned.

Each function takes datasets (an ``aligned`` dataset, ``data_schema/aligned.toml``, and for the
before/after figure the ``trajectories`` it came from) and returns a matplotlib ``Figure``; none
imports a pipeline stage.

Examples
--------
>>> import numpy as np, xarray as xr
>>> ds = xr.Dataset(
...     {"time_map": (("sequence", "ref_frame"), [[0.0, 1.0, 2.0], [0.0, 0.5, 3.0]]),
...      "raw_time_map": (("sequence", "ref_frame"), [[0.0, 1.0, 2.0], [0.0, 0.0, 3.0]]),
...      "path": ("sequence", ["a", "b → a"]), "frozen_fraction": ("sequence", [0.0, 0.5]),
...      "n_frames": ("sequence", [3, 4])},
...     coords={"sequence": ["a", "b"]}, attrs={"reference": "a"})
>>> fig = time_maps_figure(ds)
>>> len(fig.axes) >= 2
True
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from ... import _dims as D
from ..._validation import check_option
from ...datasets import frame_rate

__all__ = ["graph_paths_figure", "time_maps_figure", "mode_before_after_figure"]

_ARROW = " → "


def _names(ds: xr.Dataset) -> list[str]:
    return [str(n) for n in ds[D.SEQUENCE].values]


def _circle(n: int) -> np.ndarray:
    ang = np.pi / 2 - 2 * np.pi * np.arange(n) / n
    return np.c_[np.cos(ang), np.sin(ang)]


def _colours(n: int) -> list:
    import matplotlib

    cmap = matplotlib.colormaps["tab20" if n > 10 else "tab10"]
    return [cmap(k % cmap.N) for k in range(n)]


def graph_paths_figure(aligned: xr.Dataset, title: str | None = None) -> Figure:
    """The alignment graph: every edge (grey, thicker = cheaper) and the paths chosen (arrows).

    The complete graph is drawn as in the paper's Fig. 2, nodes on a circle; the reference is
    red, the edges of the shortest-path tree are black arrows pointing towards it, and every
    sequence's path and cost are listed beside the graph (with six nodes or fewer, every
    edge's cost is written on it).

    Parameters
    ----------
    aligned : xarray.Dataset
        An aligned dataset with ``edge_cost(sequence, peer)`` and ``path``.
    title : str, optional
        The figure's title; default one naming the reference.

    Returns
    -------
    matplotlib.figure.Figure
        The graph and, beside it, every sequence's path and cost.

    Examples
    --------
    >>> from dynmodel.alignment import align_to_common_time_base
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> trajectories = synthetic_family(n_sequences=4, n_frames=30, seed=0).trajectories
    >>> aligned = align_to_common_time_base(trajectories, reference="s1")
    >>> type(graph_paths_figure(aligned)).__name__
    'Figure'
    """
    if "edge_cost" not in aligned and "sparse_edge_cost" in aligned:
        raise ValueError("'aligned' was aligned on a sparse graph (its edges in 'sparse_edge_cost'): the graph "
                         "figure draws a complete graph of a few sequences; align a subset without graph=.")
    if "edge_cost" not in aligned:
        raise ValueError("'aligned' has no 'edge_cost': it was aligned without a graph (method 'linear').")
    names = _names(aligned)
    cost = np.asarray(aligned["edge_cost"].values, dtype=float)
    cost = np.where(np.isnan(cost), np.inf, cost)
    pos = _circle(len(names))
    ref = str(aligned.attrs.get("reference", ""))
    fig = Figure(figsize=(10, 5.5), layout="constrained")
    ax, ax_text = fig.subplots(1, 2, width_ratios=[1.2, 1])
    finite = cost[np.isfinite(cost) & (cost > 0)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (1.0, 1.0)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(cost[i, j]):
                w = 0.3 + 2.2 * (1 - (cost[i, j] - lo) / (hi - lo + 1e-300))
                ax.plot(*pos[[i, j]].T, color="0.82", lw=w, zorder=1)
                if len(names) <= 6:
                    ax.annotate(f"{cost[i, j]:.3g}", pos[[i, j]].mean(axis=0), fontsize=7, color="0.4",
                                ha="center", va="center")
    where = {n: k for k, n in enumerate(names)}
    lines = []
    for name, text in zip(names, aligned["path"].values):
        chain = str(text).split(_ARROW)
        lines.append(f"{str(text)}   (cost {float(aligned['cost'].sel({D.SEQUENCE: name})):.3g})")
        for a, b in zip(chain[:-1], chain[1:]):
            if a in where and b in where:
                ax.annotate("", xy=pos[where[b]], xytext=pos[where[a]], zorder=2,
                            arrowprops=dict(arrowstyle="-|>", color="k", lw=1.4, shrinkA=9, shrinkB=9))
    for k, name in enumerate(names):
        is_ref = name == ref
        ax.scatter(*pos[k], s=360 if is_ref else 260, color="tab:red" if is_ref else "white",
                   edgecolor="k", zorder=3)
        ax.annotate(name, pos[k], xytext=(16 * pos[k, 0], 14 * pos[k, 1]), textcoords="offset points",
                    ha="left" if pos[k, 0] > 0.2 else "right" if pos[k, 0] < -0.2 else "center",
                    va="center", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-1.3, 1.3)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title or f"alignment graph: paths to the reference {ref} (red)")
    ax_text.axis("off")
    ax_text.text(0, 1, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=8,
                 transform=ax_text.transAxes)
    ax_text.set_title(str(aligned.attrs.get("method", "")), fontsize=8, loc="left")
    return fig


def time_maps_figure(aligned: xr.Dataset, columns: int = 4) -> Figure:
    """Every sequence's time map, with the frozen frames of its raw DTW correspondence.

    One panel per sequence: the source frame shown at each reference frame by the time map
    (blue) and by the raw many-to-one path (grey steps); red dots mark the frozen frames, where
    frame-by-frame playback of the raw path would repeat the previous source frame. The diagonal
    of linear stretching is dashed.

    Parameters
    ----------
    aligned : xarray.Dataset
        An aligned dataset (``time_map`` and ``raw_time_map``).
    columns : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per sequence.

    Examples
    --------
    >>> from dynmodel.alignment import align_to_common_time_base
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> trajectories = synthetic_family(n_sequences=4, n_frames=30, seed=0).trajectories
    >>> aligned = align_to_common_time_base(trajectories, reference="s1")
    >>> len(time_maps_figure(aligned, columns=2).axes)
    4
    """
    names = _names(aligned)
    n = len(names)
    cols = max(1, min(columns, n))
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(3.0 * cols, 2.5 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, name in zip(axes, names):
        h = np.asarray(aligned["time_map"].sel({D.SEQUENCE: name}).values, dtype=float)
        j = np.arange(len(h))
        m = int(aligned[D.N_FRAMES].sel({D.SEQUENCE: name})) if D.N_FRAMES in aligned else int(round(h[-1])) + 1
        ax.plot([0, len(h) - 1], [0, m - 1], ls="--", color="0.6", lw=0.8)
        if "raw_time_map" in aligned:
            raw = np.asarray(aligned["raw_time_map"].sel({D.SEQUENCE: name}).values, dtype=float)
            ax.step(j, raw, where="mid", color="0.45", lw=0.9)
            frozen = np.r_[False, np.diff(raw) <= 1e-9]
            ax.plot(j[frozen], raw[frozen], "o", ms=2.5, color="tab:red")
        ax.plot(j, h, color="tab:blue", lw=1.4)
        label = str(aligned["path"].sel({D.SEQUENCE: name}).values) if "path" in aligned else name
        ff = float(aligned["frozen_fraction"].sel({D.SEQUENCE: name})) if "frozen_fraction" in aligned else 0.0
        ax.set_title(f"{label}\nfrozen {ff:.0%}", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[n:]:
        ax.axis("off")
    fig.supxlabel(f"frame of the reference {aligned.attrs.get('reference', '')}", fontsize=9)
    fig.supylabel("source frame", fontsize=9)
    return fig


def mode_before_after_figure(trajectories: xr.Dataset, aligned: xr.Dataset, mode: int = 1) -> Figure:
    """One mode of every sequence before (own timing) and after alignment (common time base).

    Parameters
    ----------
    trajectories : xarray.Dataset
        The trajectories that were aligned (``trajectory(sequence, frame, mode)``, ``n_frames``).
    aligned : xarray.Dataset
        Their aligned dataset.
    mode : int
        The ``mode`` coordinate value to show (modes are numbered from 1).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: the mode on each sequence's own frames, then on the common time base.

    Examples
    --------
    >>> from dynmodel.alignment import align_to_common_time_base
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> trajectories = synthetic_family(n_sequences=4, n_frames=30, seed=0).trajectories
    >>> aligned = align_to_common_time_base(trajectories, reference="s1")
    >>> len(mode_before_after_figure(trajectories, aligned, mode=1).axes)
    2
    """
    modes = [int(v) for v in trajectories[D.MODE].values]
    check_option("mode", mode, modes)
    fps = frame_rate(trajectories)
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    before, after = fig.subplots(1, 2, sharey=True)
    ref = str(aligned.attrs.get("reference", ""))
    names = _names(aligned)
    colours = _colours(len(names))
    for name, colour in zip(names, colours):
        n = int(trajectories[D.N_FRAMES].sel({D.SEQUENCE: name}))
        x = trajectories["trajectory"].sel({D.SEQUENCE: name, D.MODE: mode}).values[:n]
        y = aligned["trajectory"].sel({D.SEQUENCE: name, D.MODE: mode}).values
        colour, lw, z = ("k", 2.2, 3) if name == ref else (colour, 1.0, 2)
        label = f"{name} (reference)" if name == ref else name
        before.plot(np.arange(n) / fps, x, color=colour, lw=lw, zorder=z, label=label)
        after.plot(np.arange(len(y)) / fps, y, color=colour, lw=lw, zorder=z)
    all_after = aligned["trajectory"].sel({D.MODE: mode}).values
    after.plot(np.arange(all_after.shape[1]) / fps, np.nanmean(all_after, axis=0), color="tab:red", ls="--",
               lw=1.8, zorder=4, label="mean")

    def spread(values):
        return float(np.nanmean(np.nanstd(values, axis=0)))

    n_max = trajectories.sizes[D.FRAME]
    padded = trajectories["trajectory"].sel({D.MODE: mode}).values[:, :n_max]
    before.set_title(f"mode {mode}, own timing (spread across sequences {spread(padded):.3g})")
    after.set_title(f"mode {mode}, on the time base of {ref} (spread {spread(all_after):.3g})")
    before.set_xlabel("time in the sequence (s)")
    after.set_xlabel(f"time on the common base (s of {ref})")
    before.set_ylabel(f"mode {mode}")
    before.legend(fontsize=7, ncol=2, loc="best")
    after.legend(fontsize=7, loc="best")
    fig.suptitle(str(aligned.attrs.get("method", "")), fontsize=8)
    return fig
