"""Figures of word timing: word boundaries over the waveform, before and after alignment.

Each function takes plain arrays (audio samples, boundaries in video frames, words) and, for the
after-alignment view, an ``aligned`` dataset; none imports a pipeline stage.

Examples
--------
>>> import numpy as np, xarray as xr
>>> rate = 8000
>>> wave = {"a": np.sin(np.arange(3 * rate) / 5.0), "b": np.sin(np.arange(3 * rate) / 7.0)}
>>> bounds = {"a": np.array([10.0, 30.0, 50.0]), "b": np.array([20.0, 35.0, 60.0])}
>>> words = {"a": ["one", "two"], "b": ["one", "two"]}
>>> ds = xr.Dataset({"time_map": (("sequence", "ref_frame"), [np.arange(75.0), np.linspace(0, 74, 75) ** 1.1 / 74 ** 0.1])},
...                 coords={"sequence": ["a", "b"]}, attrs={"reference": "a", "fps": 25.0})
>>> fig = word_timing_figure(wave, rate, bounds, words, ds, ("a", "b"))
>>> len(fig.axes)
4
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from ... import _dims as D
from ...datasets import frame_rate

__all__ = ["word_timing_figure", "waveforms_figure"]

_WORD_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")


def _waveform(ax, samples, rate, fps, bounds, words, title):
    t = np.arange(len(samples)) / rate * fps
    ax.plot(t, samples, color="0.55", lw=0.4)
    for k in range(len(bounds) - 1):
        ax.axvspan(bounds[k], bounds[k + 1], color=_WORD_COLOURS[k % len(_WORD_COLOURS)], alpha=0.18, lw=0)
        if k < len(words):
            ax.text((bounds[k] + bounds[k + 1]) / 2, 0.92, words[k], transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=8)
    for b in bounds:
        ax.axvline(b, color="k", lw=0.7)
    ax.set_title(title, fontsize=9, loc="left")
    ax.set_yticks([])
    ax.set_xlim(0, t[-1] if len(t) else 1)


def _on_reference(time_map: np.ndarray, frames: np.ndarray) -> np.ndarray:
    ok = np.isfinite(time_map)
    return np.interp(frames, time_map[ok], np.arange(len(time_map), dtype=float)[ok])


def _connectors(ax, top, bottom, labels, title, error):
    for k, (a, b) in enumerate(zip(top, bottom)):
        c = _WORD_COLOURS[k % len(_WORD_COLOURS)] if k < len(_WORD_COLOURS) else "k"
        ax.plot([a, b], [1, 0], color="k", lw=0.8)
        ax.plot([a], [1], "v", color=c, ms=6)
        ax.plot([b], [0], "^", color=c, ms=6)
    ax.set_yticks([0, 1], labels[::-1])
    ax.set_ylim(-0.3, 1.3)
    ax.set_title(f"{title}: mean boundary error {error:.2f} frames", fontsize=9, loc="left")
    ax.set_xlabel("frame")


def word_timing_figure(waveforms: dict, rate: int, boundaries: dict, words: dict, aligned: xr.Dataset,
                       clips: tuple[str, str]) -> Figure:
    """Two clips' word boundaries over their waveforms, and how they line up before and after.

    Parameters
    ----------
    waveforms : dict of str to ndarray
        Mono audio of each clip.
    rate : int
        Its sampling rate, Hz.
    boundaries : dict of str to ndarray
        Word boundaries of each clip in video frames (start of each word and end of the last).
    words : dict of str to list of str
        The words of each clip.
    aligned : xarray.Dataset
        An aligned dataset holding both clips (``time_map``, ``attrs["fps"]``).
    clips : (str, str)
        The two clips.

    Returns
    -------
    matplotlib.figure.Figure
        Top two rows: each waveform with its words; bottom: the boundaries of the two clips joined
        boundary by boundary, on their own frames (before: what linear stretching of equal-length
        clips does) and on the common time base (after alignment).
    """
    a, b = clips
    fps = frame_rate(aligned)
    fig = Figure(figsize=(10, 6.2), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    ax_a, ax_b = fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, :])
    _waveform(ax_a, waveforms[a], rate, fps, boundaries[a], words[a], f"{a}: \"{' '.join(words[a])}\"")
    _waveform(ax_b, waveforms[b], rate, fps, boundaries[b], words[b], f"{b}: \"{' '.join(words[b])}\"")
    ax_b.sharex(ax_a)
    before, after = fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[2, 1])
    _connectors(before, boundaries[a], boundaries[b], [a, b], "before (own frames)",
                float(np.abs(boundaries[a] - boundaries[b]).mean()))
    h = {n: np.asarray(aligned["time_map"].sel({D.SEQUENCE: n}).values, dtype=float) for n in clips}
    ra, rb = _on_reference(h[a], boundaries[a]), _on_reference(h[b], boundaries[b])
    mapped = np.interp(ra, np.arange(len(h[b]), dtype=float), h[b])  # a's boundaries carried into b
    _connectors(after, ra, rb, [a, b], f"after (time base of {aligned.attrs.get('reference', '?')})",
                float(np.abs(mapped - boundaries[b]).mean()))
    before.sharex(after)
    return fig


def waveforms_figure(waveforms: dict, rate: int, boundaries: dict, words: dict, fps: float) -> Figure:
    """Every clip's waveform with its word boundaries, one row each (to check a forced alignment).

    Parameters
    ----------
    waveforms, rate, boundaries, words
        As for :func:`word_timing_figure`.
    fps : float
        Video frame rate of the clips (the x axis is in their frames; the boundaries are in frames).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> fig = waveforms_figure({"a": np.zeros(800)}, 800, {"a": np.array([5.0, 10.0])}, {"a": ["x"]}, fps=25.0)
    >>> len(fig.axes)
    1
    """
    names = sorted(waveforms)
    fig = Figure(figsize=(10, 1.1 * len(names) + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(names), 1, sharex=True))
    for ax, n in zip(axes, names):
        _waveform(ax, waveforms[n], rate, fps, boundaries[n], words[n], n)
    axes[-1].set_xlabel("video frame (25 fps)")
    return fig
