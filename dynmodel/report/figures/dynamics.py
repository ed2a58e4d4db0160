"""Figures of the dynamics model: mean dynamics, first timing and amplitude modes, typicality.

Functions take datasets and tables (``DynamicsModel.mode_curves`` output, a typicality
``DataFrame``) and return a :class:`matplotlib.figure.Figure`; they never import a pipeline stage.

Examples
--------
>>> import numpy as np, xarray as xr, pandas as pd
>>> r = np.arange(20)
>>> tm = xr.DataArray(np.stack([r * 0.9, r * 1.0, r * 1.1])[None], dims=("dynamics_mode", "sd", "ref_frame"),
...                   coords={"dynamics_mode": [1], "sd": [-2.0, 0.0, 2.0]})
>>> tr = xr.DataArray(np.sin(r / 3.0)[None, None, :, None] * np.array([0.5, 1, 1.5])[None, :, None, None],
...                   dims=("dynamics_mode", "sd", "ref_frame", "mode"),
...                   coords={"dynamics_mode": [1], "sd": [-2.0, 0.0, 2.0], "mode": [1]})
>>> table = pd.DataFrame({"distance (Mahalanobis)": [1.0, 3.0], "typicality p-value": [0.5, 0.01],
...                       "corrected p-value": [0.5, 0.02], "atypical at 5 %": [False, True]}, index=["a", "b"])
>>> fig = dynamics_figure(xr.Dataset({"time_map": tm}), xr.Dataset({"trajectory": tr}), table)
>>> len(fig.axes)
3
"""

from __future__ import annotations

import numpy as np

__all__ = ["dynamics_figure"]


def dynamics_figure(timing_curves, amplitude_curves, typicality=None, face_mode=1, fps=25.0, title="",
                    aligned_time_maps=None, equalise_durations=True):
    """Mean dynamics with the first timing and amplitude modes at ±k SD, and the typicality table.

    Parameters
    ----------
    timing_curves : xarray.Dataset
        ``mode_curves`` of a timing model: ``time_map (dynamics_mode, sd, ref_frame)``.
    amplitude_curves : xarray.Dataset
        ``mode_curves`` of an amplitude model: ``trajectory (dynamics_mode, sd, ref_frame, mode)``.
    typicality : pandas.DataFrame, optional
        Typicality table (index: sequences; columns "distance (Mahalanobis)",
        "typicality p-value", "corrected p-value" and an "atypical at ..." column).
    face_mode : int
        Face-space mode whose amplitude is drawn.
    fps : float
    aligned_time_maps : xarray.DataArray (sequence, ref_frame), optional
        Every sequence's time map, drawn faintly behind the timing mode.
    equalise_durations : bool
        Draw every time map stretched to the reference's duration, so that the panel shows
        *when* things happen (a log-rate mode also changes the overall duration, which would
        otherwise dominate the picture); the title says so.
    title : str
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels (timing, amplitude), three with the typicality table.

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> timing = DynamicsModel(part="timing").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
    >>> amplitude = DynamicsModel(part="amplitude").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
    >>> len(dynamics_figure(timing, amplitude, aligned_time_maps=aligned.time_map).axes)
    2
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    n_panels = 3 if typicality is not None else 2
    fig = Figure(figsize=(4.6 * n_panels, 3.9))  # no pyplot: the user's backend is left alone
    axes = fig.subplots(1, n_panels)
    tm = timing_curves["time_map"].isel(dynamics_mode=0)
    sds = tm["sd"].values
    r = np.arange(tm.sizes["ref_frame"])
    cmap = colormaps["coolwarm"]
    span = max(abs(sds).max(), 1e-9)
    ax = axes[0]

    def ahead(h):
        h = np.asarray(h, dtype=float) - h[0]
        if equalise_durations:
            h = h * r[-1] / h[-1]
        return (h - r) / fps

    if aligned_time_maps is not None:
        for row in np.asarray(aligned_time_maps.values):
            ax.plot(r / fps, ahead(row), color="0.8", lw=0.7, zorder=0)
    for i, s in enumerate(sds):
        h = tm.values[i]
        ax.plot(r / fps, ahead(h), color="k" if s == 0 else cmap(0.5 + 0.5 * s / span),
                lw=2.2 if s == 0 else 1.3, label="mean" if s == 0 else f"{s:+g} SD")
    ax.axhline(0, color="0.5", lw=0.6, ls=":")
    ax.set(xlabel="reference time (s)", ylabel="time ahead of the reference (s)",
           title=f"Mean timing and timing mode {int(timing_curves['dynamics_mode'][0])}"
                 + (" (durations equalised)" if equalise_durations else ""))
    ax.title.set_fontsize(10)
    ax.legend(fontsize=7, loc="best")
    tr = amplitude_curves["trajectory"].isel(dynamics_mode=0).sel(mode=face_mode)
    ax = axes[1]
    for i, s in enumerate(tr["sd"].values):
        ax.plot(r[: tr.sizes["ref_frame"]] / fps, tr.values[i], color="k" if s == 0 else cmap(0.5 + 0.5 * s / span),
                lw=2.2 if s == 0 else 1.3, label="mean" if s == 0 else f"{s:+g} SD")
    ax.set(xlabel="reference time (s)", ylabel=f"face-space mode {face_mode}",
           title=f"Mean amplitude and amplitude mode {int(amplitude_curves['dynamics_mode'][0])}")
    ax.legend(fontsize=7, loc="best")
    if typicality is not None:
        ax = axes[2]
        flag_col = next(c for c in typicality.columns if str(c).startswith("atypical at"))
        names = [str(s) for s in typicality.index]
        d = typicality["distance (Mahalanobis)"].values
        flagged = typicality[flag_col].values.astype(bool)
        y = np.arange(len(names))
        ax.barh(y, d, color=np.where(flagged, "tab:red", "0.6"))
        for yi, di, p, pc in zip(y, d, typicality["typicality p-value"].values, typicality["corrected p-value"].values):
            ax.text(di, yi, f"  p={p:.3f} ({pc:.2f})", va="center", fontsize=7)
        ax.set_yticks(y, names, fontsize=8)
        ax.invert_yaxis()
        ax.set_xlim(0, d.max() * 1.6)
        ax.set(xlabel="leave-one-out Mahalanobis distance",
               title=f"Typicality (red: {flag_col}; corrected p in brackets)")
        ax.title.set_fontsize(9)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
