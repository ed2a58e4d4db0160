"""Groupwise non-rigid registration of the frames of one sequence (the paper's section IV.A).

In the spirit of Sidorov et al. (2009): start from the plain average of the frames; register
every frame to the current mean with a dense deformation; re-centre the deformations so that
they average to zero (the mean is then the group's own average face, not any one frame's);
warp every frame into mean space and average again; repeat while the mean gets sharper.

Conventions
-----------
A *displacement* ``u_n`` is defined on the pixel grid of the mean image and points into frame
``n``: the mean-space pixel ``(x, y)`` corresponds to the frame position
``(x + u_n[y, x, 0], y + u_n[y, x, 1])``. So a frame is brought into mean space by sampling it at
``grid + u_n`` (``cv2.remap``), and a landmark ``p`` placed on the mean image lands at
``p + u_n(p)`` in frame ``n`` (bilinear interpolation of ``u_n``). Pixel coordinates have their
origin at the centre of the top-left pixel (OpenCV's convention).

Dense registration uses OpenCV's DIS optical flow (Kroeger et al., 2016) by default, at full
resolution (finest scale 0, 8x8 patches every 3 px, 10 variational refinement iterations), each
field smoothed by a Gaussian of 2 px (of 1, 2 and 4 px, 2 gave the smallest lip error on four
GRID clips). Why DIS: a groupwise run registers every frame two to four times, and on GRID
frames (360x288) one DIS registration took 40-75 ms against 6x longer for DeepFlow and 16-26x
for TV-L1 (``benchmarks/bench_groupwise.py``, shared 2-core machine); DIS recovers smooth known
deformations of a real GRID frame to a median of 0.04 px (``tests/landmarks/test_groupwise.py``).
DeepFlow (``flow="deepflow"``) is offered for clips where accuracy matters more than time: on two
GRID clips (swiz3n, lbbc2a) its lip error against dlib was 1.65 px against DIS's 1.94, at 2.6x
the time of the whole groupwise loop. TV-L1 and Farneback are offered for comparison.

Sharpness is the variance of the Laplacian of Gaussian (standard deviation 1 px, then the 3x3
Laplacian) of the grey mean image: registration that aligns edges makes them add up rather than
blur, and the variance rises. The Gaussian keeps pixel noise and the slight blur that any
bilinear resampling adds from outweighing the alignment of the face's edges (with the bare 3x3
Laplacian, warping a static textured background by a fraction of a pixel lowered the score more
than aligning the face raised it). The first rounds match blurred copies of mean and frame
(Gaussians of 2, 1 and 0.5 px in rounds 1-3), since the early means are blurred: coarse to fine.

Examples
--------
>>> import numpy as np
>>> from dynmodel.landmarks import registration
>>> rng = np.random.default_rng(0)
>>> base = (rng.random((48, 64)) * 255).astype(np.uint8)
>>> ds = registration.register_groupwise(np.stack([base] * 3), n_iterations=2, fps=25.0, progress=False)
>>> dict(ds["displacement"].sizes)
{'frame': 3, 'y': 48, 'x': 64, 'axis': 2}
>>> float(abs(ds["displacement"]).max()) < 1e-3  # identical frames: nothing to move
True
"""

from __future__ import annotations

import cv2
import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from .. import __version__
from .. import _dims as D
from .._validation import check_option, check_range

__all__ = [
    "register_groupwise",
    "sharpness",
    "jacobian_determinant",
    "warp_to_mean",
    "invert_displacement",
    "FLOW_METHODS",
    "ROW",
    "COLUMN",
    "ITERATION",
    "CHANNEL",
]

# Dimension names of the deformations dataset (image grids); candidates for dynmodel/_dims.py.
ROW = "y"  #: image row (mean-space pixel grid)
COLUMN = "x"  #: image column
ITERATION = "iteration"  #: groupwise iteration; 0 is the plain average
CHANNEL = "channel"  #: colour channel of an image (R, G, B)

FLOW_METHODS = ("dis", "deepflow", "tvl1", "farneback")


def _flow_engine(method: str):
    """Return ``calc(mean_u8, frame_u8) -> (H, W, 2) float32`` with ``mean(x) ~ frame(x + flow(x))``."""
    check_option("flow", method, FLOW_METHODS)
    if method == "dis":
        dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
        dis.setFinestScale(0)  # full resolution: lips move by a few pixels only
        dis.setPatchSize(8)
        dis.setPatchStride(3)
        dis.setGradientDescentIterations(25)
        dis.setVariationalRefinementIterations(10)
        return lambda a, b: dis.calc(a, b, None)
    if method == "deepflow":
        engine = cv2.optflow.createOptFlow_DeepFlow()
        return lambda a, b: engine.calc(a, b, None)
    if method == "tvl1":
        engine = cv2.optflow.DualTVL1OpticalFlow_create()
        return lambda a, b: engine.calc(a, b, None)
    return lambda a, b: cv2.calcOpticalFlowFarneback(a, b, None, 0.5, 4, 21, 5, 7, 1.5, 0)


def _grid(shape) -> tuple[np.ndarray, np.ndarray]:
    h, w = shape
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    return gx, gy


def _sample(image: np.ndarray, disp: np.ndarray, grid=None, cubic: bool = False) -> np.ndarray:
    """``image`` sampled at ``grid + disp`` (bilinear, or bicubic; edges replicated).

    Images are warped bicubically: bilinear resampling at sub-pixel offsets blurs fine texture
    (hair, skin) enough that on a clip with little head motion (GRID ``id2_vcd_swwp2s``) the
    registered mean came out *less* sharp than the plain average and the loop kept no
    registration at all. Displacement fields are sampled bilinearly.
    """
    gx, gy = grid if grid is not None else _grid(disp.shape[:2])
    return cv2.remap(
        image, gx + disp[..., 0], gy + disp[..., 1], cv2.INTER_CUBIC if cubic else cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )


def warp_to_mean(frame: np.ndarray, displacement: np.ndarray) -> np.ndarray:
    """Bring one frame into mean space: ``frame`` sampled (bicubic) at ``grid + displacement``.

    Parameters
    ----------
    frame : ndarray (height, width) or (height, width, channel)
    displacement : ndarray (height, width, 2), float
        Mean → frame displacement in pixels, ``[..., 0]`` along x and ``[..., 1]`` along y.

    Examples
    --------
    >>> import numpy as np
    >>> frame = np.arange(20, dtype=np.float32).reshape(4, 5)
    >>> shift = np.zeros((4, 5, 2), np.float32); shift[..., 0] = 1  # frame is the mean moved left
    >>> warp_to_mean(frame, shift)[0].tolist()
    [1.0, 2.0, 3.0, 4.0, 4.0]
    """
    displacement = np.asarray(displacement, dtype=np.float32)
    if displacement.ndim != 3 or displacement.shape[2] != 2 or displacement.shape[:2] != frame.shape[:2]:
        raise ValueError(
            f"Invalid value for 'displacement': expected shape {frame.shape[:2] + (2,)}, "
            f"got {displacement.shape}."
        )
    return _sample(frame, displacement, cubic=True)


def invert_displacement(displacement: np.ndarray, n_iterations: int = 30) -> np.ndarray:
    """Inverse of the map ``x -> x + u(x)``: ``v`` with ``y -> y + v(y)`` undoing it.

    Solved by the fixed-point iteration ``v(y) = -u(y + v(y))``, which converges when the map is
    a smooth diffeomorphism (``|grad u| < 1``).

    Examples
    --------
    >>> import numpy as np
    >>> u = np.zeros((8, 9, 2), np.float32); u[..., 1] = 0.5
    >>> float(invert_displacement(u)[4, 4, 1])
    -0.5
    """
    u = np.asarray(displacement, dtype=np.float32)
    grid = _grid(u.shape[:2])
    v = -u.copy()
    for _ in range(n_iterations):
        v = -_sample(u, v, grid)
    return v


def _recentre(disps: np.ndarray, grid) -> np.ndarray:
    """Compose the displacements with the inverse of their mean, so that they average to zero.

    The new mean space is ``y = x + ubar(x)``; with ``x = y + v(y)`` (``v`` the inverse of
    ``ubar``), the map from the new mean space to frame ``n`` is ``u'_n(y) = v(y) + u_n(y + v(y))``,
    whose average over ``n`` is ``v(y) + ubar(y + v(y)) = 0``.
    """
    v = invert_displacement(disps.mean(axis=0))
    out = np.empty_like(disps)
    for n, u in enumerate(disps):
        out[n] = v + _sample(u, v, grid)
    return out


def sharpness(image: np.ndarray, mask: np.ndarray | None = None, scale: float = 1.0) -> float:
    """Variance of the Laplacian of Gaussian of a grey image, over ``mask`` if given.

    The image is smoothed by a Gaussian of standard deviation ``scale`` pixels (0: none) before
    the 3x3 Laplacian, so that pixel noise and the slight blur of bilinear resampling (which
    any warp adds) do not outweigh the alignment of the face's edges.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> img = rng.random((32, 32)) * 255
    >>> import cv2
    >>> sharpness(img) > sharpness(cv2.GaussianBlur(img, (0, 0), 2.0))
    True
    """
    image = np.asarray(image, dtype=np.float64)
    if image.ndim == 3:
        image = _gray(image)
    if scale > 0:
        image = cv2.GaussianBlur(image, (0, 0), scale)
    lap = cv2.Laplacian(image, cv2.CV_64F, ksize=3)
    return float(lap[mask].var() if mask is not None else lap.var())


def jacobian_determinant(displacement: np.ndarray) -> np.ndarray:
    """Determinant of the Jacobian of ``x -> x + u(x)`` at every pixel; ``<= 0`` is a fold.

    Examples
    --------
    >>> import numpy as np
    >>> u = np.zeros((5, 6, 2)); u[..., 0] = np.arange(6) * 0.5  # stretch x by 1.5
    >>> float(jacobian_determinant(u)[2, 3])
    1.5
    """
    u = np.asarray(displacement, dtype=np.float64)
    dux_dy, dux_dx = np.gradient(u[..., 0])
    duy_dy, duy_dx = np.gradient(u[..., 1])
    return (1 + dux_dx) * (1 + duy_dy) - dux_dy * duy_dx


def _gray(frames: np.ndarray) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.shape[-1] == 3:
        return frames[..., 0] * 0.299 + frames[..., 1] * 0.587 + frames[..., 2] * 0.114
    return frames


def _check_frames(frames) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.ndim not in (3, 4) or (frames.ndim == 4 and frames.shape[-1] != 3):
        raise ValueError(
            "Invalid value for 'frames': expected (frame, height, width) grey or "
            f"(frame, height, width, 3) RGB images, got shape {frames.shape}."
        )
    if len(frames) < 2:
        raise ValueError(
            f"Invalid value for 'frames': groupwise registration needs at least 2 frames, got {len(frames)}."
        )
    if min(frames.shape[1:3]) < 16:
        raise ValueError(f"Invalid value for 'frames': images must be at least 16x16, got {frames.shape[1:3]}.")
    if frames.dtype.kind == "f" and not np.isfinite(frames).all():
        raise ValueError("Invalid value for 'frames': the images contain NaN or infinite values.")
    return frames


def _iterate(gray, colour, flow, smoothing, n_iterations, tol, mask, progress, coarse_blur=2.0):
    """The groupwise loop on float32 grey frames; returns maps, means, sharpness, residual."""
    n, h, w = gray.shape
    grid = _grid((h, w))
    calc = _flow_engine(flow)
    disps = np.zeros((n, h, w, 2), np.float32)
    mean = gray.mean(axis=0)
    means = [colour.mean(axis=0)]
    scores = [sharpness(mean, mask)]
    best = (disps.copy(), mean)
    bar = tqdm(range(1, n_iterations + 1), desc="groupwise iterations", disable=not progress)
    for it in bar:
        # coarse to fine: early means are blurred, so blur the frames alike before matching
        blur = coarse_blur / 2 ** (it - 1)
        prep = (lambda im: cv2.GaussianBlur(im, (0, 0), blur)) if blur >= 0.5 else (lambda im: im)
        mean_u8 = np.clip(np.rint(prep(mean)), 0, 255).astype(np.uint8)
        for k in tqdm(range(n), desc="registering frames", leave=False, disable=not progress):
            d = calc(mean_u8, np.clip(np.rint(prep(gray[k])), 0, 255).astype(np.uint8))
            if smoothing > 0:
                d = cv2.GaussianBlur(d, (0, 0), smoothing)
            disps[k] = d
        disps = _recentre(disps, grid)
        warped = np.stack([_sample(gray[k], disps[k], grid, cubic=True) for k in range(n)])
        mean = warped.mean(axis=0)
        score = sharpness(mean, mask)
        means.append(np.mean([_sample(colour[k], disps[k], grid, cubic=True).reshape(colour.shape[1:])
                                   for k in range(n)], axis=0))
        scores.append(score)
        bar.set_postfix(sharpness=f"{score:.1f}")
        if score > max(scores[:-1]):
            best = (disps.copy(), mean)
        if score < max(scores[:-1]) * (1 + tol):
            break  # sharpness stopped improving
    disps, mean = best
    warped = np.stack([_sample(gray[k], disps[k], grid, cubic=True) for k in range(n)])
    diff = (warped - mean)[:, mask] if mask is not None else (warped - mean).reshape(n, -1)
    residual = np.sqrt((diff.astype(np.float64) ** 2).mean(axis=1))
    return disps, np.stack(means), np.array(scores), residual


def register_groupwise(
    frames: np.ndarray,
    n_iterations: int = 8,
    flow: str = "dis",
    smoothing: float = 2.0,
    tol: float = 0.005,
    mask: np.ndarray | None = None,
    fps: float | None = None,
    progress: bool = True,
) -> xr.Dataset:
    """Register every frame of one sequence to the group's mean image.

    Parameters
    ----------
    frames : ndarray (frame, height, width[, 3])
        Grey or RGB images (uint8 or float in 0-255), as from :func:`dynmodel.io.media.read_video`.
    n_iterations : int
        Most registration rounds after the plain average (iteration 0). The loop stops earlier
        when the mean's sharpness improves by less than ``tol`` (relative) in a round, and the
        sharpest mean's maps are returned.
    flow : {"dis", "deepflow", "tvl1", "farneback"}
        Dense registration (OpenCV optical flow, mean → frame); see the module notes.
    smoothing : float
        Standard deviation in pixels of the Gaussian that regularises each displacement field
        (0 for none).
    tol : float
        Relative sharpness gain below which the iterations stop.
    mask : ndarray of bool (height, width), optional
        Pixels over which sharpness and residual are measured (default: all).
    fps : float
        Frame rate of ``frames``, for the ``time`` coordinate (required: plain frames carry none;
        :func:`dynmodel.io.media.read_video` gives it as ``video.fps``).
    progress : bool
        Show tqdm progress bars.

    Returns
    -------
    xarray.Dataset
        A ``deformations`` dataset (``data_schema/deformations.toml``): ``displacement(frame, y,
        x, axis)`` mean → frame, ``residual(frame)`` (RMS grey-level difference between each
        frame warped into mean space and the mean), ``min_jacobian(frame)``, ``mean_image
        (iteration, y, x, channel)`` and ``sharpness(iteration)``. ``flagged(frame)`` is all
        False here; :func:`dynmodel.landmarks.groupwise.flag_frames` fills it.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> frames = (rng.random((4, 32, 40)) * 255).astype(np.uint8)
    >>> ds = register_groupwise(frames, n_iterations=1, fps=25.0, progress=False)
    >>> ds["sharpness"].sizes["iteration"] >= 1, ds["residual"].shape
    (True, (4,))
    """
    frames = _check_frames(frames)
    if fps is None:
        raise ValueError("register_groupwise needs 'fps', the frame rate of the frames (plain frames carry "
                         "none; read_video(path).fps gives it): it is never guessed.")
    fps = check_range("fps", fps, low=0.0, low_inclusive=False)
    if not (isinstance(n_iterations, int | np.integer) and n_iterations >= 1):
        raise ValueError(f"Invalid value for 'n_iterations': must be an integer >= 1, got {n_iterations!r}.")
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != frames.shape[1:3] or not mask.any():
            raise ValueError(
                f"Invalid value for 'mask': expected a non-empty boolean array of shape "
                f"{frames.shape[1:3]}, got shape {mask.shape}."
            )
    colour = frames.astype(np.float32)
    if colour.ndim == 3:
        colour = colour[..., None]
    gray = _gray(colour[..., 0] if colour.shape[-1] == 1 else colour).astype(np.float32)
    disps, means, scores, residual = _iterate(gray, colour, flow, float(smoothing), int(n_iterations),
                                              float(tol), mask, progress)
    min_jac = np.array([jacobian_determinant(d)[mask].min() if mask is not None
                        else jacobian_determinant(d).min() for d in disps])
    n, h, w = gray.shape
    ds = xr.Dataset(
        {
            "displacement": ((D.FRAME, ROW, COLUMN, D.AXIS), disps),
            "residual": ((D.FRAME,), residual),
            "min_jacobian": ((D.FRAME,), min_jac),
            "flagged": ((D.FRAME,), np.zeros(n, bool)),
            "mean_image": ((ITERATION, ROW, COLUMN, CHANNEL), np.clip(means, 0, 255).astype(np.float32)),
            "sharpness": ((ITERATION,), scores),
        },
        coords={
            D.FRAME: np.arange(n),
            D.TIME: (D.FRAME, np.arange(n) / float(fps)),
            ROW: np.arange(h),
            COLUMN: np.arange(w),
            D.AXIS: ["x", "y"],
            ITERATION: np.arange(len(scores)),
            CHANNEL: ["R", "G", "B"] if means.shape[-1] == 3 else ["grey"],
        },
        attrs={
            "fps": float(fps),
            "method": f"groupwise registration, flow={flow}, smoothing={smoothing} px, "
                      f"n_iterations<={n_iterations}, tol={tol}",
            "sharpness_measure": "variance of the Laplacian of Gaussian (1 px) of the grey mean image",
            "best_iteration": int(np.argmax(scores)),
            "dynmodel_version": __version__,
        },
    )
    ds["displacement"].attrs.update(units="pixels", description="mean-space pixel + displacement = frame position")
    ds["residual"].attrs["units"] = "grey levels (0-255), RMS"
    # on disk: displacements to 1/100 pixel in int16 (range +-327 px), mean images to 1/100 grey
    # level; both compressed. A saved and re-read dataset differs from this one by <= 0.005.
    for name in ("displacement", "mean_image"):
        ds[name].encoding.update(dtype="int16" if name == "displacement" else "uint16", scale_factor=0.01,
                                 _FillValue=np.iinfo(np.int16).min if name == "displacement" else 65535,
                                 compression="gzip", compression_opts=4)
    return ds
