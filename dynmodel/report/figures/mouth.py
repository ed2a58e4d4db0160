"""How big a manipulation is: the mouth opening over time, source against each stimulus.

A reader of a stimulus report should see the size of the change, not take it on trust: each
stimulus's mouth opening (pixels, from the shape it was drawn at) is plotted over the output time,
on top of the source's own mouth opening, with the largest change written in the legend.

Examples
--------
>>> import numpy as np
>>> from dynmodel.report.figures.mouth import mouth_opening_figure
>>> t = np.arange(50) / 25
>>> fig = mouth_opening_figure({"source": (t, 5 + 3 * np.sin(6 * t)), "1.5": (t, 5 + 4.5 * np.sin(6 * t))},
...                            title="lbbc2a")
>>> len(fig.axes), [line.get_label() for line in fig.axes[0].get_lines()]
(1, ['source', '1.5'])
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

__all__ = ["mouth_opening_figure"]


def mouth_opening_figure(curves: Mapping[str, tuple[np.ndarray, np.ndarray]], title: str | None = None,
                         source: str = "source") -> Figure:
    """Mouth opening (pixels) over time (s) of a source and its stimuli, one line each.

    Parameters
    ----------
    curves : mapping label -> (time, opening)
        ``time`` in seconds of each frame and the mouth opening in pixels; the entry labelled
        ``source`` is drawn black and thick, the others in colour.
    title : str, optional
    source : str
        The label of the source's curve.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not curves:
        raise ValueError("Invalid value for 'curves': nothing to plot.")
    fig = Figure(figsize=(7.5, 3.0), layout="constrained")
    ax = fig.add_subplot()
    for label, (t, y) in curves.items():
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        if t.shape != y.shape:
            raise ValueError(f"curve {label!r}: {t.shape} times but {y.shape} openings.")
        if label == source:
            ax.plot(t, y, color="black", lw=2.2, label=label, zorder=3)
        else:
            ax.plot(t, y, lw=1.3, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mouth opening (px)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    if title:
        ax.set_title(title, fontsize=10)
    return fig
