"""Figures of pairwise alignment: two signals before and after warping, and the cost matrix.

In the style of the paper's Fig. 1: (a) the two signals on their own time axes, then, for each
alignment given, the two signals warped along its path (one sample per path step; flat runs are
frames that repeat, i.e. a face that would freeze), and the local cost matrix with every path
drawn on it. Takes plain arrays (and paths), never imports a pipeline stage.

Examples
--------
>>> import numpy as np
>>> from dynmodel.report.figures.dtw import alignment_figure
>>> t = np.linspace(0, 1, 30)
>>> path = np.stack([np.arange(30), np.arange(30)], axis=1)
>>> fig = alignment_figure(np.sin(6 * t), np.sin(6 * t + 0.3), path)
>>> len(fig.axes)
4
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["alignment_figure", "projection_for_plot"]


def projection_for_plot(x: np.ndarray, y: np.ndarray, feature: int | None = None):
    """1-d views of two (frames, features) signals: one feature, or their pooled first PC.

    Parameters
    ----------
    x, y : numpy.ndarray
        ``(frame, feature)`` (or ``(frame,)``) signals with the same features.
    feature : int, optional
        The feature to show (0-based); default the first principal component of both pooled.

    Returns
    -------
    x_1d, y_1d : numpy.ndarray
        ``(frame,)`` views of ``x`` and ``y``.
    label : str
        What the views are, for the axis label.

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.arange(6.0).reshape(3, 2), np.arange(4.0).reshape(2, 2)
    >>> a, b, label = projection_for_plot(x, y, feature=1)
    >>> a.tolist(), b.tolist()
    ([1.0, 3.0, 5.0], [1.0, 3.0])
    """
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    y = np.asarray(y, dtype=float).reshape(len(y), -1)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x has {x.shape[1]} features and y has {y.shape[1]}: they must match.")
    if feature is not None:
        if not 0 <= feature < x.shape[1]:
            raise ValueError(f"Invalid value for 'feature': allowed are 0..{x.shape[1] - 1} or None, got {feature!r}.")
        return x[:, feature], y[:, feature], f"feature {feature}"
    if x.shape[1] == 1:
        return x[:, 0], y[:, 0], "signal"
    pooled = np.concatenate([x, y])
    mean = pooled.mean(axis=0)
    _, _, vt = np.linalg.svd(pooled - mean, full_matrices=False)
    pc = vt[0] * np.sign(vt[0][np.argmax(np.abs(vt[0]))])
    return (x - mean) @ pc, (y - mean) @ pc, "first principal component"


def _sq_cost(x, y):
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    y = np.asarray(y, dtype=float).reshape(len(y), -1)
    return ((x[:, None, :] - y[None, :, :]) ** 2).sum(axis=2)


def alignment_figure(x, y, paths, names=("x", "y"), feature: int | None = None,
                     cost_matrix=None, fps: float | None = None, title: str | None = None) -> Figure:
    """Two signals before and after alignment, and the cost matrix with the path(s).

    Parameters
    ----------
    x, y : array_like, shape (M,) / (M, D) and (N,) / (N, D)
        The two sequences (``x`` indexes the rows of the path, ``y`` the columns).
    paths : ndarray (K, 2) or dict of str to ndarray (K, 2)
        One warping path, or several labelled ones (e.g. ``{"DTW": p0, "wddtw": p1}``), each
        from ``(0, 0)`` to ``(M-1, N-1)``.
    names : tuple of str
        Labels of ``x`` and ``y``.
    feature : int, optional
        Feature to plot for multivariate signals; default their pooled first principal component.
    cost_matrix : ndarray (M, N), optional
        Matrix drawn under the paths; default the squared Euclidean distance between frames.
    fps : float, optional
        Label the original time axes in seconds.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from dynmodel.alignment import dtw
    >>> x, y = [0.0, 1.0, 2.0, 1.0, 0.0], [0.0, 2.0, 1.0, 0.0]
    >>> fig = alignment_figure(x, y, dtw(x, y, return_path=True).path, names=("a", "b"))
    >>> type(fig).__name__, len(fig.axes) >= 2
    ('Figure', True)
    """
    if not isinstance(paths, dict):
        paths = {"path": paths}
    if not paths:
        raise ValueError("'paths' is empty: give at least one warping path.")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    m, n = len(x), len(y)
    checked = {}
    for label, p in paths.items():
        p = np.asarray(p)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
            raise ValueError(f"path {label!r} must have shape (K, 2), got {p.shape}.")
        if tuple(p[0]) != (0, 0) or tuple(p[-1]) != (m - 1, n - 1):
            raise ValueError(f"path {label!r} must run from (0, 0) to ({m - 1}, {n - 1}), got {tuple(p[0])} to {tuple(p[-1])}.")
        checked[label] = p
    sx, sy, what = projection_for_plot(x, y, feature)
    cm = _sq_cost(x, y) if cost_matrix is None else np.asarray(cost_matrix, dtype=float)
    if cm.shape != (m, n):
        raise ValueError(f"'cost_matrix' must have shape ({m}, {n}), got {cm.shape}.")

    k = len(checked)
    fig = Figure(figsize=(11, 2.6 * (k + 1)), layout="constrained")  # no pyplot: no global state
    grid = fig.add_gridspec(k + 1, 2, width_ratios=[1.7, 1])
    colours = ("tab:blue", "tab:red")
    ax = fig.add_subplot(grid[0, 0])
    tx = np.arange(m) / fps if fps else np.arange(m)
    ty = np.arange(n) / fps if fps else np.arange(n)
    ax.plot(tx, sx, color=colours[0], label=f"{names[0]} ({m} frames)")
    ax.plot(ty, sy, color=colours[1], label=f"{names[1]} ({n} frames)")
    ax.set_title(f"(a) original signals ({what})", loc="left")
    ax.set_xlabel("time (s)" if fps else "frame")
    ax.legend(loc="best", fontsize="small")
    letters = "bcdefgh"
    for row, (label, p) in enumerate(checked.items(), start=1):
        ax = fig.add_subplot(grid[row, 0])
        ax.plot(sx[p[:, 0]], color=colours[0], label=names[0])
        ax.plot(sy[p[:, 1]], color=colours[1], label=names[1])
        frozen_x = float(np.mean(np.diff(p[:, 0]) == 0))
        frozen_y = float(np.mean(np.diff(p[:, 1]) == 0))
        ax.set_title(f"({letters[row - 1]}) warped by {label}", loc="left")
        ax.text(0.99, 0.03, f"{len(p)} steps; repeated frames: {names[0]} {frozen_x:.0%}, "
                f"{names[1]} {frozen_y:.0%}", transform=ax.transAxes, ha="right", va="bottom",
                fontsize="small", color="0.3")
        ax.set_xlabel("path step")
    ax = fig.add_subplot(grid[:, 1])
    im = ax.imshow(cm, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.8, label="local cost" if cost_matrix is not None else "squared distance")
    for (label, p), c in zip(checked.items(), ("white", "tab:orange", "tab:pink", "black")):
        ax.plot(p[:, 1], p[:, 0], color=c, lw=1.3, label=label)
    ax.set_xlabel(f"{names[1]} frame")
    ax.set_ylabel(f"{names[0]} frame")
    ax.set_title("cost matrix and warping path" + ("s" if k > 1 else ""), loc="left")
    if k > 1:
        ax.legend(loc="upper left", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig
