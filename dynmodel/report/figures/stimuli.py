"""Figures of stimuli: contact sheets of original and manipulated frames, and audio-video sync.

Every function takes plain arrays (frames, signals, time maps) and returns a matplotlib
``Figure``; nothing here imports a pipeline stage.

Examples
--------
>>> import numpy as np
>>> from dynmodel.report.figures import stimuli as F
>>> rows = {"original": np.zeros((10, 8, 8, 3), np.uint8), "slowed": np.zeros((15, 8, 8, 3), np.uint8)}
>>> fig = F.contact_sheet(rows, n_columns=4)
>>> len(fig.axes)
8
>>> t = np.arange(50)
>>> fig = F.sync_figure(np.sin(t / 5), np.sin((t - 1) / 5), np.sin(t / 6), np.sin((t - 1) / 6),
...                     fps=25.0, lag_before=1.0, lag_after=1.1, time_map=t * 0.8)
>>> len(fig.axes)
3
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["contact_sheet", "sync_figure"]


def contact_sheet(rows: Mapping[str, np.ndarray], n_columns: int = 6,
                  indices: Mapping[str, Sequence[int]] | None = None,
                  crop: tuple[slice, slice] | None = None, title: str | None = None,
                  column_width: float = 1.6) -> Figure:
    """Frames of several videos side by side, one row per video.

    Parameters
    ----------
    rows : mapping label -> ndarray uint8 (frame, height, width, 3)
        The videos, e.g. ``{"original": ..., "exaggerated 1.5": ...}``.
    n_columns : int
        Frames shown per row, evenly spaced over each video's length (so the same column is the
        same fraction of each video), unless ``indices`` says which.
    indices : mapping label -> sequence of int, optional
        The frame indices to show for each row (e.g. the output frames whose source time is the
        same, to compare content).
    crop : (slice, slice), optional
        Region (rows, columns) of every frame to show, e.g. around the mouth.
    title : str, optional
        The figure's title.
    column_width : float
        Width in inches of each column.

    Returns
    -------
    matplotlib.figure.Figure
        One row of frames per video.

    Examples
    --------
    >>> import numpy as np
    >>> video = np.zeros((20, 16, 16, 3), np.uint8)
    >>> fig = contact_sheet({"original": video, "exaggerated 1.5": video}, n_columns=4)
    >>> len(fig.axes)
    8
    """
    if not rows:
        raise ValueError("Invalid value for 'rows': no videos to show.")
    if n_columns < 1:
        raise ValueError(f"Invalid value for 'n_columns': must be at least 1, got {n_columns}.")
    crop = crop or (slice(None), slice(None))
    first = np.asarray(next(iter(rows.values())))[0][crop]
    aspect = first.shape[0] / max(first.shape[1], 1)
    ncol = n_columns if indices is None else max(len(v) for v in indices.values())
    fig = Figure(figsize=(column_width * ncol + 1.2, column_width * aspect * len(rows) + 0.6 + (0.3 if title else 0)))
    axes = fig.subplots(len(rows), ncol, squeeze=False)
    for r, (label, frames) in enumerate(rows.items()):
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3:
            raise ValueError(f"row {label!r}: expected (frame, height, width, 3), got {frames.shape}.")
        n = len(frames)
        idx = (list(indices[label]) if indices is not None and label in indices
               else np.round(np.linspace(0, n - 1, ncol)).astype(int).tolist())
        for c in range(ncol):
            ax = axes[r, c]
            ax.set_xticks([])
            ax.set_yticks([])
            if c >= len(idx):
                ax.set_axis_off()
                continue
            k = int(np.clip(idx[c], 0, n - 1))
            ax.imshow(frames[k][crop])
            ax.set_xlabel(f"frame {k}", fontsize=7)
            if c == 0:
                ax.set_ylabel(label, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.06, top=0.9 if title else 0.97,
                        wspace=0.04, hspace=0.25)
    return fig


def _z(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    s = np.nanstd(x)
    return (x - np.nanmean(x)) / (s if s > 0 else 1.0)


def lag_in_words(lag: float, fps: float) -> str:
    """A measured audio-video lag in plain words (no signed "lags by -x").

    Parameters
    ----------
    lag : float
        Lag of the speech behind the mouth, in frames (positive: the sound follows the mouth).
    fps : float

    Returns
    -------
    str

    Examples
    --------
    >>> lag_in_words(-0.26, 25.0)
    'audio and mouth within 10 ms of each other (speech 10 ms ahead)'
    >>> lag_in_words(0.5, 25.0)
    'audio and mouth within 20 ms of each other (speech 20 ms behind)'
    """
    ms = 1000.0 * abs(lag) / fps
    if not np.isfinite(ms):
        return "audio-video lag not measurable"
    if round(ms) == 0:
        return "audio and mouth in step (within 1 ms)"
    side = "behind" if lag > 0 else "ahead"
    return f"audio and mouth within {ms:.0f} ms of each other (speech {ms:.0f} ms {side})"


def sync_figure(mouth_before, speech_before, mouth_after, speech_after, fps: float,
                lag_before: float | None = None, lag_after: float | None = None,
                time_map=None, title: str | None = None) -> Figure:
    """Mouth opening and speech envelope before and after a manipulation (and its time map).

    Parameters
    ----------
    mouth_before, speech_before : array (frame,)
        Mouth opening and speech envelope of the original, per frame.
    mouth_after, speech_after : array (frame,)
        The same of the manipulated stimulus.
    fps : float
    lag_before, lag_after : float, optional
        Measured lags (frames, speech after mouth), shown in the panel titles.
    time_map : array (frame,), optional
        Source frame of each output frame; drawn in a third panel.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> mouth = np.sin(np.arange(50) / 3.0)
    >>> fig = sync_figure(mouth, mouth, mouth, mouth, fps=25.0, lag_before=0.0, lag_after=0.0,
    ...                   time_map=np.arange(50.0))
    >>> len(fig.axes) >= 3
    True
    """
    n_panels = 3 if time_map is not None else 2
    fig = Figure(figsize=(8.0, 2.2 * n_panels + 0.3))
    axes = fig.subplots(n_panels, 1, squeeze=False)[:, 0]
    for ax, (m, s, lag, what) in zip(axes, ((mouth_before, speech_before, lag_before, "original"),
                                            (mouth_after, speech_after, lag_after, "manipulated"))):
        t = np.arange(len(m)) / fps
        ax.plot(t, _z(m), color="tab:red", label="mouth opening (inner lips)")
        ax.plot(np.arange(len(s)) / fps, _z(s), color="tab:blue", label="speech envelope (RMS)")
        head = what if lag is None else f"{what}: {lag_in_words(lag, fps)}"
        ax.set_title(head, fontsize=9)
        ax.set_ylabel("z-score")
        ax.legend(fontsize=7, loc="upper right")
    axes[1].set_xlabel("time (s)")
    if time_map is not None:
        tm = np.asarray(time_map, dtype=float)
        ax = axes[2]
        k = np.arange(len(tm))
        ax.plot(k / fps, tm / fps, color="k", label="time map")
        ax.plot(k / fps, k / fps, color="grey", ls="--", lw=0.8, label="identity")
        ax.set_xlabel("output time (s)")
        ax.set_ylabel("source time (s)")
        ax.legend(fontsize=7, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
