"""Figures of the face models: modes at ±2 SD, original beside reconstructed frames, PSNR, variance.

Every function takes plain arrays or a table and returns a matplotlib ``Figure``; nothing here
imports a pipeline stage (the images come from :func:`dynmodel.face.synthesis.mode_images`,
:func:`dynmodel.face.synthesis.reconstruct` and
:func:`dynmodel.face.evaluation.heldout_reconstruction`).

Examples
--------
>>> import numpy as np, pandas as pd
>>> from dynmodel.report.figures import face as F
>>> imgs = {1: np.zeros((3, 20, 16, 3), np.uint8), 2: np.zeros((3, 20, 16, 3), np.uint8)}
>>> len(F.modes_figure(imgs, "shape").axes)
6
>>> len(F.reconstruction_figure(np.zeros((2, 20, 16, 3), np.uint8), np.zeros((2, 20, 16, 3), np.uint8)).axes)
4
>>> table = pd.DataFrame({"texture PSNR held out (dB)": [39.0], "texture PSNR training (dB)": [48.0]}, index=["s1"])
>>> len(F.psnr_figure(table).axes)
1
>>> len(F.explained_variance_figure({"shape": [0.5, 0.3, 0.1]}).axes)
1
>>> rng = np.random.default_rng(0)
>>> len(F.shape_modes_figure(mean=rng.normal(size=(68, 2)), components=rng.normal(size=(3, 68, 2)),
...                          variances=[0.3, 0.2, 0.1]).axes)
3
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["modes_figure", "appearance_modes_figure", "shape_modes_figure", "reconstruction_figure",
           "psnr_figure", "explained_variance_figure"]

# dlib-68 outlines drawn between consecutive points: (first, last, closed)
_DLIB68_LINES = [(0, 16, False), (17, 21, False), (22, 26, False), (27, 30, False), (31, 35, False),
                 (36, 41, True), (42, 47, True), (48, 59, True), (60, 67, True)]


def _check_images(images, what: str) -> np.ndarray:
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3:
        raise ValueError(f"Invalid value for {what!r}: expected (image, height, width, 3) RGB, got {images.shape}.")
    return images


def modes_figure(images: Mapping[int, np.ndarray], kind: str = "appearance", sd: float = 2.0,
                 title: str | None = None) -> Figure:
    """One row per mode: the face at ``-sd``, the mean and ``+sd`` standard deviations.

    Parameters
    ----------
    images : mapping of int to ndarray (3, height, width, 3)
        ``{mode: frames}`` as :func:`dynmodel.face.synthesis.mode_images` returns.
    kind : str
        ``"shape"`` or ``"appearance"`` (for the labels).
    sd : float
        The standard deviations shown (for the labels).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        A grid of one row per mode and three columns.

    Examples
    --------
    >>> import numpy as np
    >>> images = {1: np.zeros((3, 16, 16, 3), np.uint8), 2: np.full((3, 16, 16, 3), 200, np.uint8)}
    >>> len(modes_figure(images, kind="shape").axes)
    6
    """
    if not images:
        raise ValueError("Invalid value for 'images': no modes to show.")
    modes = list(images)
    rows = [_check_images(images[m], "images") for m in modes]
    h, w = rows[0].shape[1:3]
    fig = Figure(figsize=(3 * 1.9 * w / h + 0.6, 1.9 * len(modes) + 0.6), layout="constrained")
    axes = fig.subplots(len(modes), 3, squeeze=False)
    labels = [f"−{sd:g} SD", "mean", f"+{sd:g} SD"]
    for r, (mode, frames) in enumerate(zip(modes, rows)):
        for c in range(3):
            ax = axes[r, c]
            ax.imshow(frames[c])
            ax.set_xticks([]), ax.set_yticks([])
            if r == 0:
                ax.set_title(labels[c], fontsize=10)
            if c == 0:
                ax.set_ylabel(f"{kind} mode {mode}", fontsize=10)
    fig.suptitle(title or f"First {kind} modes", fontsize=11)
    return fig


def appearance_modes_figure(model, modes=(1, 2, 3), sd: float = 2.0, kind: str = "appearance",
                            title: str | None = None) -> Figure:
    """:func:`modes_figure` of a fitted appearance model (anything with a ``mode_images`` method).

    The frames are made by the model itself (``model.mode_images``), so this module still
    imports no pipeline stage.

    Parameters
    ----------
    model : dynmodel.face.AppearanceModel
        A fitted model (anything with ``mode_images``).
    modes : sequence of int
        The modes to show.
    sd : float
        Standard deviations either side of the mean.
    kind : {"appearance", "shape"}
        Which modes.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        As :func:`modes_figure`.

    Examples
    --------
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> aam = AppearanceModel().fit(load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12)))
    >>> len(appearance_modes_figure(aam, modes=(1, 2)).axes)
    6
    """
    if not hasattr(model, "mode_images"):
        raise TypeError(f"'model' must have a 'mode_images' method (a fitted AppearanceModel), got {type(model).__name__}.")
    return modes_figure(model.mode_images(kind=kind, modes=modes, sd=sd), kind, sd, title)


def shape_modes_figure(model=None, modes=(1, 2, 3), sd: float = 2.0, mean=None, components=None,
                       variances=None, title: str | None = None) -> Figure:
    """The first shape modes at ``-sd`` (blue), the mean (grey) and ``+sd`` (red), drawn as landmarks.

    Give a fitted shape model or motion space (anything with ``mean_``, ``components_`` and
    ``explained_variance_``), or the arrays: ``mean`` (landmark, 2), ``components``
    (mode, landmark, 2), ``variances`` (mode,). For a motion space the movement is drawn on the
    common mean shape. Image axes: y points down.

    Parameters
    ----------
    model : ShapeModel or MotionSpace, optional
        A fitted model; or give ``mean``, ``components`` and ``variances``.
    modes : sequence of int
        The modes to draw (1-based).
    sd : float
        Standard deviations either side of the mean.
    mean, components, variances : numpy.ndarray, optional
        ``(landmark, 2)``, ``(mode, landmark, 2)`` and ``(mode,)``, without a model.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per mode.

    Examples
    --------
    >>> from dynmodel.face import ShapeModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> model = ShapeModel().fit(load_grid_landmarks(["lbbc2a"]))
    >>> len(shape_modes_figure(model, modes=(1, 2, 3)).axes)
    3
    """
    if model is not None:
        mean, components, variances = (np.asarray(getattr(model, a).values) for a in
                                        ("mean_", "components_", "explained_variance_"))
    if mean is None or components is None or variances is None:
        raise ValueError("Invalid value for 'model': give a fitted model, or 'mean', 'components' and 'variances'.")
    mean, components, variances = np.asarray(mean, float), np.asarray(components, float), np.asarray(variances, float)
    modes = [m for m in modes if 1 <= m <= len(components)]
    if not modes:
        raise ValueError(f"Invalid value for 'modes': the model has {len(components)} modes.")
    fig = Figure(figsize=(3.0 * len(modes), 3.4), layout="constrained")
    axes = fig.subplots(1, len(modes), squeeze=False)[0]
    lines = _DLIB68_LINES if len(mean) == 68 else []
    for ax, mode in zip(axes, modes):
        step = sd * np.sqrt(variances[mode - 1]) * components[mode - 1]
        for shape, colour, label in ((mean - step, "tab:blue", f"−{sd:g} SD"), (mean, "0.6", "mean"),
                                     (mean + step, "tab:red", f"+{sd:g} SD")):
            ax.scatter(shape[:, 0], shape[:, 1], s=4, color=colour, label=label)
            for a, b, closed in lines:
                idx = list(range(a, b + 1)) + ([a] if closed else [])
                ax.plot(shape[idx, 0], shape[idx, 1], color=colour, lw=0.8)
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_xticks([]), ax.set_yticks([])
        ax.set_title(f"mode {mode}", fontsize=10)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(title or "First shape modes", fontsize=11)
    return fig


def reconstruction_figure(originals: np.ndarray, reconstructions: np.ndarray,
                          labels: Sequence[str] | None = None, title: str | None = None,
                          max_frames: int = 6) -> Figure:
    """Original frames (top row) above their model reconstructions (bottom row).

    With more than ``max_frames`` frames, ``max_frames`` evenly spaced ones are shown.

    Parameters
    ----------
    originals, reconstructions : numpy.ndarray
        ``(frame, height, width, 3)`` uint8 frames, the same number of each.
    labels : sequence of str, optional
        A title per frame (e.g. its PSNR).
    title : str, optional
        The figure's title.
    max_frames : int
        Most frames shown.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows of frames.

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.zeros((10, 16, 16, 3), np.uint8)
    >>> len(reconstruction_figure(frames, frames, max_frames=4).axes)
    8
    """
    originals = _check_images(originals, "originals")
    reconstructions = _check_images(reconstructions, "reconstructions")
    if originals.shape != reconstructions.shape:
        raise ValueError(f"'originals' {originals.shape} and 'reconstructions' {reconstructions.shape} differ in shape.")
    if len(originals) > max_frames:
        keep = np.linspace(0, len(originals) - 1, max_frames).round().astype(int)
        originals, reconstructions = originals[keep], reconstructions[keep]
        labels = [f"frame {labels[k]}" if labels is not None else f"frame {k}" for k in keep]
    n, h, w = originals.shape[:3]
    fig = Figure(figsize=(n * 2.0 * w / h + 0.4, 4.4), layout="constrained")
    axes = fig.subplots(2, n, squeeze=False)
    for k in range(n):
        for r, (images, name) in enumerate(((originals, "original"), (reconstructions, "reconstructed"))):
            ax = axes[r, k]
            ax.imshow(images[k])
            ax.set_xticks([]), ax.set_yticks([])
            if k == 0:
                ax.set_ylabel(name, fontsize=10)
        if labels is not None:
            axes[0, k].set_title(str(labels[k]), fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def psnr_figure(table, measure: str = "texture", title: str | None = None) -> Figure:
    """Bars of PSNR per speaker on held-out and training frames (a table of ``heldout_reconstruction``).

    Parameters
    ----------
    table : pandas.DataFrame
        Indexed by speaker, with ``"<measure> PSNR held out (dB)"`` and
        ``"<measure> PSNR training (dB)"`` columns (see
        :func:`dynmodel.face.evaluation.heldout_reconstruction`).
    measure : str
        Which PSNR (e.g. ``"texture"``).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One pair of bars per speaker.

    Examples
    --------
    >>> import pandas as pd
    >>> table = pd.DataFrame({"texture PSNR held out (dB)": [30.1], "texture PSNR training (dB)": [33.0]},
    ...                      index=["lbbc2a"])
    >>> type(psnr_figure(table)).__name__
    'Figure'
    """
    held, train = f"{measure} PSNR held out (dB)", f"{measure} PSNR training (dB)"
    for col in (held, train):
        if col not in table.columns:
            raise ValueError(f"Invalid value for 'table': no column {col!r} (has {list(table.columns)}).")
    names = [str(i) for i in table.index]
    x = np.arange(len(names))
    fig = Figure(figsize=(max(4.0, 0.6 * len(names) + 1.5), 3.4), layout="constrained")
    ax = fig.subplots()
    ax.bar(x - 0.2, table[held].to_numpy(float), width=0.4, label="held-out frames")
    ax.bar(x + 0.2, table[train].to_numpy(float), width=0.4, label="training frames", alpha=0.6)
    ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel(f"{measure} PSNR (dB)")
    top = np.nanmax(np.concatenate([table[held].to_numpy(float), table[train].to_numpy(float)]))
    ax.set_ylim(0, top * 1.18 if np.isfinite(top) else 1)
    ax.legend(fontsize=8, loc="upper right", ncol=2)
    ax.set_title(title or f"Reconstruction quality ({measure})", fontsize=10)
    return fig


def explained_variance_figure(ratios: Mapping[str, Sequence[float]], title: str | None = None) -> Figure:
    """Cumulative fraction of variance against the number of modes, one line per model.

    Parameters
    ----------
    ratios : mapping of str to sequence of float
        Model name -> explained variance ratio of each mode.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One line per model.

    Examples
    --------
    >>> fig = explained_variance_figure({"shape": [0.6, 0.2, 0.1], "texture": [0.5, 0.3]})
    >>> len(fig.axes[0].lines) >= 2
    True
    """
    fig = Figure(figsize=(4.6, 3.2), layout="constrained")
    ax = fig.subplots()
    for name, r in ratios.items():
        r = np.asarray(r, dtype=float)
        ax.plot(np.arange(1, r.size + 1), np.cumsum(r), marker=".", label=f"{name} ({r.size} modes)")
    ax.set_xlabel("modes kept")
    ax.set_ylabel("fraction of variance")
    ax.set_ylim(0, 1.01)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "Variance explained", fontsize=10)
    return fig
