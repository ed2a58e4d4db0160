"""Figures of a perceptual study's ratings."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

__all__ = ["plot_ratings_by_level"]


def plot_ratings_by_level(table: pd.DataFrame, fitted: pd.DataFrame | None = None, title: str = "Ratings by manipulation level"):
    """Mean rating per level (±95 % CI over participants), one thin line per speaker.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``participant``, ``speaker``, ``level``, ``rating``.
    fitted : pandas.DataFrame, optional
        Model predictions per level (columns ``level``, ``prediction``), drawn as a dashed line.
    title : str
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One panel.

    Examples
    --------
    >>> from dynmodel.ratings import simulate_ratings
    >>> fig = plot_ratings_by_level(simulate_ratings(n_participants=4, seed=0))
    >>> len(fig.axes)
    1
    """
    fig = Figure(figsize=(6, 4))  # no pyplot: no global backend state, nothing to close
    ax = fig.add_subplot()
    for speaker, part in table.groupby("speaker"):
        m = part.groupby("level")["rating"].mean()
        ax.plot(m.index, m.values, color="0.7", lw=1, marker=".", label=None)
        ax.annotate(str(speaker), (m.index[-1], m.values[-1]), fontsize=7, color="0.45",
                    xytext=(3, 0), textcoords="offset points", va="center")
    per_participant = table.groupby(["level", "participant"])["rating"].mean().reset_index()
    g = per_participant.groupby("level")["rating"]
    mean, sem, n = g.mean(), g.std(ddof=1) / np.sqrt(g.count()), g.count()
    from scipy import stats

    half = stats.t.ppf(0.975, n - 1) * sem
    ax.errorbar(mean.index, mean.values, yerr=half.values, color="#1f3a5f", lw=2.2, capsize=4,
                marker="o", label="mean over participants (95 % CI)")
    if fitted is not None:
        ax.plot(fitted["level"], fitted["prediction"], "--", color="#c0392b", label="mixed model")
    ax.set_xlabel("manipulation level (1 = original)")
    ax.set_ylabel("rating")
    ax.set_title(title)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig
