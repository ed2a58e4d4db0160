"""Figures of groupwise landmarking: mean images (the paper's Fig. 3), residuals, landmarks.

Every function takes a ``deformations`` dataset (``data_schema/deformations.toml``) and plain
arrays, and returns a matplotlib ``Figure``; nothing here imports a pipeline stage.

Examples
--------
>>> import numpy as np, xarray as xr
>>> from dynmodel.report.figures import groupwise as F
>>> reg = xr.Dataset({
...     "mean_image": (("iteration", "y", "x", "channel"), np.zeros((3, 8, 10, 1))),
...     "sharpness": (("iteration",), [1.0, 2.0, 2.1]),
...     "residual": (("frame",), [1.0, 1.2, 5.0]),
...     "flagged": (("frame",), [False, False, True]),
... }, attrs={"residual_threshold": 3.0})
>>> len(F.mean_images_figure(reg).axes), len(F.residual_figure(reg).axes)
(3, 1)
"""

from __future__ import annotations

import textwrap

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

__all__ = ["mean_images_figure", "residual_figure", "landmarks_on_frames_figure", "landmark_array"]


def _image(mean: np.ndarray) -> np.ndarray:
    img = np.clip(np.asarray(mean, dtype=np.float64) / 255.0, 0, 1)
    return img[..., 0] if img.shape[-1] == 1 else img


def landmark_array(landmarks) -> np.ndarray:
    """``(frame, landmark, 2)`` from an array or the first sequence of a landmarks dataset.

    Parameters
    ----------
    landmarks : numpy.ndarray or xarray.Dataset
        ``(frame, landmark, 2 or 3)`` positions, or a landmarks dataset.

    Returns
    -------
    numpy.ndarray
        ``(frame, landmark, 2)`` float64 (x, y); for a dataset, its first sequence's valid length.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmark_array(load_grid_landmarks(["lbbc2a"])).shape
    (75, 68, 2)
    """
    if isinstance(landmarks, xr.Dataset):
        one = landmarks["landmarks"].isel(sequence=0)
        n = int(landmarks["n_frames"].values[0])
        return np.asarray(one.values[:n, :, :2], dtype=np.float64)
    landmarks = np.asarray(landmarks, dtype=np.float64)
    if landmarks.ndim != 3 or landmarks.shape[2] < 2:
        raise ValueError(f"Invalid value for 'landmarks': expected (frame, landmark, 2), got {landmarks.shape}.")
    return landmarks[..., :2]


def mean_images_figure(registration: xr.Dataset, crop=None) -> Figure:
    """The first (plain average) and sharpest iteration's mean image, and sharpness per iteration.

    Parameters
    ----------
    registration : xarray.Dataset
        A deformations dataset.
    crop : (x0, x1, y0, y1), optional
        Region to show; by default the mean landmarks' box grown by 40 % when the dataset has
        ``mean_landmarks``, else the whole image.

    Returns
    -------
    matplotlib.figure.Figure
        The two mean images and the sharpness curve.

    Examples
    --------
    >>> import numpy as np
    >>> import xarray as xr
    >>> rng = np.random.default_rng(0)
    >>> registration = xr.Dataset({  # the variables a groupwise registration holds
    ...     "mean_image": (("iteration", "y", "x"), rng.uniform(0, 255, (3, 24, 32))),
    ...     "sharpness": ("iteration", [1.0, 1.4, 1.3]),
    ...     "residual": ("frame", rng.uniform(5, 10, 20)),
    ...     "flagged": ("frame", np.arange(20) == 7)}, attrs={"residual_threshold": 9.5})
    >>> len(mean_images_figure(registration).axes)
    3
    """
    means = registration["mean_image"].values
    sharp = registration["sharpness"].values
    best = int(np.argmax(sharp))
    if crop is None and "mean_landmarks" in registration:
        pts = registration["mean_landmarks"].values
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = (hi - lo) * 0.4
        h, w = means.shape[1:3]
        crop = (max(0, int(lo[0] - pad[0])), min(w, int(hi[0] + pad[0])),
                max(0, int(lo[1] - pad[1])), min(h, int(hi[1] + pad[1])))
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 0.9]})
    for ax, it, label in ((axes[0], 0, "first iteration (plain average)"), (axes[1], best, f"iteration {best} (sharpest)")):
        img = _image(means[it])
        if crop is not None:
            x0, x1, y0, y1 = crop
            img = img[y0:y1, x0:x1]
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None, vmin=0, vmax=1)
        ax.set_title(f"{label}\nsharpness {sharp[it]:.1f}", fontsize=10)
        ax.axis("off")
    axes[2].plot(np.arange(len(sharp)), sharp, "o-", color="tab:blue")
    axes[2].plot([best], [sharp[best]], "o", color="tab:red", label="kept")
    axes[2].set_xlabel("groupwise iteration (0 = plain average)")
    axes[2].set_ylabel("sharpness of the mean image")
    axes[2].set_xticks(np.arange(len(sharp)))
    axes[2].set_title(textwrap.fill(str(registration.attrs.get("sharpness_measure", "sharpness")), 45), fontsize=8)
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    return fig


def residual_figure(registration: xr.Dataset) -> Figure:
    """Per-frame registration residual, the flagging threshold, and the flagged frames.

    Parameters
    ----------
    registration : xarray.Dataset
        A registration dataset with ``residual`` and ``flagged`` over ``frame`` (and optionally
        ``fold`` and the ``residual_threshold`` attribute).

    Returns
    -------
    matplotlib.figure.Figure
        One panel.

    Examples
    --------
    >>> import numpy as np
    >>> import xarray as xr
    >>> rng = np.random.default_rng(0)
    >>> registration = xr.Dataset({  # the variables a groupwise registration holds
    ...     "mean_image": (("iteration", "y", "x"), rng.uniform(0, 255, (3, 24, 32))),
    ...     "sharpness": ("iteration", [1.0, 1.4, 1.3]),
    ...     "residual": ("frame", rng.uniform(5, 10, 20)),
    ...     "flagged": ("frame", np.arange(20) == 7)}, attrs={"residual_threshold": 9.5})
    >>> fig = residual_figure(registration)
    >>> fig.axes[0].get_title()
    'Registration residual per frame'
    """
    residual = registration["residual"].values
    flagged = registration["flagged"].values.astype(bool)
    frames = np.arange(len(residual))
    fig = Figure(figsize=(9, 3.2))
    ax = fig.subplots()
    ax.plot(frames, residual, "-", color="0.5", lw=1)
    ax.plot(frames[~flagged], residual[~flagged], "o", ms=3, color="tab:blue", label="reliable")
    ax.plot(frames[flagged], residual[flagged], "o", ms=6, color="tab:red", label=f"flagged ({flagged.sum()})")
    if "fold" in registration:
        fold = registration["fold"].values.astype(bool)
        if fold.any():
            ax.plot(frames[fold], residual[fold], "x", ms=9, color="k", label="fold (Jacobian <= 0)")
    if "residual_threshold" in registration.attrs:
        ax.axhline(float(registration.attrs["residual_threshold"]), ls="--", color="tab:red", lw=1,
                   label="median + k·1.4826·MAD")
    ax.set_xlabel("frame")
    ax.set_ylabel("residual (RMS grey level)")
    ax.set_title("Registration residual per frame", fontsize=10)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def landmarks_on_frames_figure(frames: np.ndarray, landmarks, registration: xr.Dataset | None = None,
                               show=None, reference=None, n_show: int = 6) -> Figure:
    """Frames with their landmarks drawn (flagged frames first), optionally with reference points.

    Parameters
    ----------
    frames : ndarray (frame, height, width[, 3])
    landmarks : ndarray (frame, landmark, 2) or a landmarks dataset
    registration : xarray.Dataset, optional
        For the flags (shown in red in the titles) and the face box to zoom on.
    show : sequence of int, optional
        The frames to draw; by default the flagged ones, then evenly spaced ones, ``n_show`` in all.
    reference : ndarray (frame, landmark, 2), optional
        Other landmarks (e.g. a tracker's) drawn as crosses.
    n_show : int
        Number of frames drawn.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per frame shown.

    Examples
    --------
    >>> import numpy as np
    >>> frames = np.zeros((10, 32, 32), np.uint8)
    >>> landmarks = np.tile([[8.0, 8.0], [24.0, 24.0]], (10, 1, 1))
    >>> fig = landmarks_on_frames_figure(frames, landmarks, n_show=3)
    >>> len([ax for ax in fig.axes if ax.get_visible()]) >= 3
    True
    """
    lms = landmark_array(landmarks)
    frames = np.asarray(frames)
    flagged = registration["flagged"].values.astype(bool) if registration is not None else np.zeros(len(frames), bool)
    if show is None:
        show = list(np.flatnonzero(flagged)[:n_show])
        for f in np.linspace(0, len(frames) - 1, n_show).astype(int):
            if len(show) >= n_show:
                break
            if f not in show:
                show.append(int(f))
        show = sorted(show)
    pts = lms[np.isfinite(lms).all(axis=(1, 2))].reshape(-1, 2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum((hi - lo) * 0.25, 10.0)
    cols = min(3, len(show))
    rows = int(np.ceil(len(show) / cols))
    fig = Figure(figsize=(3.6 * cols, 3.8 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, f in zip(axes.ravel(), show):
        ax.imshow(frames[f], cmap="gray" if frames.ndim == 3 else None)
        if reference is not None:
            ax.plot(reference[f, :, 0], reference[f, :, 1], "x", ms=3, color="cyan", label="reference")
        ax.plot(lms[f, :, 0], lms[f, :, 1], ".", ms=3, color="yellow", label="landmarks")
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        ax.set_ylim(hi[1] + pad[1], lo[1] - pad[1])
        ax.set_title(f"frame {f}" + (" — flagged" if flagged[f] else ""), fontsize=9,
                     color="tab:red" if flagged[f] else "k")
    if reference is not None:
        axes.ravel()[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig
