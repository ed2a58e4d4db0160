"""Parameters back to pictures: shape + texture -> an image composited on the speaker's background.

A frame is rendered by (1) the shape of the parameters, put in the image by a pose; (2) the
texture of the parameters, in the reference frame, with a soft alpha edge (``feather``) computed
once per model; (3) one piecewise-affine warp of texture and alpha into the shape's box
(:func:`dynmodel.face.warp.warp_to_shape`); (4) alpha compositing onto the background frame. A
whole frame, of the video's size, comes back.

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import AppearanceModel, synthesis
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> aam = AppearanceModel().fit(ds)
>>> frame = synthesis.render(aam, aam.mode_parameters(1)[2])  # mode 1 at +2 SD
>>> frame.shape, frame.dtype
((288, 360, 3), dtype('uint8'))
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import xarray as xr

from .. import _dims as D
from .._validation import check_name, check_option
from . import _common as C
from ._video import iter_sequence_frames
from .appearance import AppearanceModel
from .procrustes import apply_pose
from .warp import warp_to_shape

__all__ = ["render", "render_parts", "synthesize", "render_motion", "reconstruct", "psnr", "mode_images", "render_motion_frame"]


def _check_model(model) -> AppearanceModel:
    if not isinstance(model, AppearanceModel):
        raise TypeError(f"'model' must be an AppearanceModel, got {type(model).__name__}.")
    C.check_fitted(model)
    return model


def _background(model: AppearanceModel, background) -> np.ndarray:
    if background is None:
        return model.background_
    background = np.asarray(background)
    if background.ndim != 3 or background.shape[2] != 3 or background.dtype != np.uint8:
        raise ValueError(f"Invalid value for 'background': a (height, width, 3) uint8 image, got "
                         f"{background.dtype} {background.shape}.")
    return background


def _render(model: AppearanceModel, b_s: np.ndarray, b_g: np.ndarray, pose: np.ndarray,
            background: np.ndarray) -> np.ndarray:
    tm = model.texture_model_
    frame = tm.frame_
    shape = apply_pose(model.shape_model_._shapes(b_s)[0], pose)
    rgba = np.empty((frame.n_pixels, 4), dtype=np.float32)
    rgba[:, :3] = tm._textures(b_g)[0]
    rgba[:, 3] = model._alpha_pixels
    ref = rgba[frame.fill_index].reshape(frame.height, frame.width, 4)
    height, width = background.shape[:2]
    patch, coverage, (y0, x0) = warp_to_shape(ref, shape, frame, height, width)
    out = background.copy()
    h, w = coverage.shape
    if not (h and w):
        return out
    alpha = patch[..., 3:4] * coverage[..., None]
    region = out[y0:y0 + h, x0:x0 + w].astype(np.float32)
    region += alpha * (patch[..., :3] - region)
    np.clip(region, 0, 255, out=region)
    out[y0:y0 + h, x0:x0 + w] = (region + 0.5).astype(np.uint8)
    return out


def render(model: AppearanceModel, params: np.ndarray, pose: np.ndarray | None = None,
           background: np.ndarray | None = None) -> np.ndarray:
    """One RGB frame ``(height, width, 3)`` uint8 from appearance parameters ``(mode,)``.

    Parameters
    ----------
    model : AppearanceModel
    params : ndarray (mode,)
        Appearance parameters (fewer than ``n_modes_`` leaves the rest at 0, the mean).
    pose : ndarray (4,), optional
        ``(scale, rotation, translation_x, translation_y)``; default the model's typical pose.
    background : ndarray (height, width, 3) uint8, optional
        Default the model's background frame.

    Returns
    -------
    ndarray (height, width, 3) uint8
        The frame.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> frame = render(aam, np.zeros(aam.n_modes_))  # the mean face in the typical pose
    >>> frame.shape == aam.background_.shape, frame.dtype
    (True, dtype('uint8'))
    """
    model = _check_model(model)
    params = np.asarray(params, dtype=np.float64).reshape(-1)
    if params.size > model.n_modes_ or not np.isfinite(params).all():
        raise ValueError(f"Invalid value for 'params': at most {model.n_modes_} finite appearance parameters, "
                         f"got {params.size}" + ("" if np.isfinite(params).all() else " with NaN") + ".")
    c = np.zeros(model.n_modes_)
    c[: params.size] = params
    b_s, b_g = model._split(c)
    pose = model.background_pose_ if pose is None else np.asarray(pose, dtype=np.float64)
    return _render(model, b_s, b_g, pose, _background(model, background))


def render_parts(model: AppearanceModel, shape_params: np.ndarray, texture_params: np.ndarray | None = None,
                 pose: np.ndarray | None = None, background: np.ndarray | None = None) -> np.ndarray:
    """One frame from shape parameters and texture parameters (default: the texture the shape predicts)."""
    model = _check_model(model)
    b_s = np.atleast_2d(np.asarray(shape_params, dtype=np.float64))
    if b_s.shape[1] != model.n_shape_modes_:
        raise ValueError(f"Invalid value for 'shape_params': {model.n_shape_modes_} expected, got {b_s.shape[1]}.")
    if texture_params is None:
        _, b_g = model._split(model.appearance_from_shape(b_s))
    else:
        b_g = np.atleast_2d(np.asarray(texture_params, dtype=np.float64))
    pose = model.background_pose_ if pose is None else np.asarray(pose, dtype=np.float64)
    return _render(model, b_s, b_g, pose, _background(model, background))


def _sequence_arrays(trajectories: xr.Dataset, sequence: str, n_modes: int):
    params, ok, pose = C.trajectory_arrays(trajectories, n_modes)
    names = [str(s) for s in trajectories[D.SEQUENCE].values]
    check_name("sequence", sequence, names)
    k = names.index(sequence)
    n = int(trajectories[D.N_FRAMES].values[k])
    return params[k, :n], ok[k, :n], (pose[k, :n] if pose is not None else None)


def synthesize(model: AppearanceModel, trajectories: xr.Dataset, sequence: str,
               background: np.ndarray | None = None) -> np.ndarray:
    """Every frame ``(frame, height, width, 3)`` of one sequence of appearance or shape trajectories.

    ``space="appearance"`` trajectories render directly; ``space="shape"`` trajectories (of this
    model's shape model) drive the appearance through :meth:`AppearanceModel.appearance_from_shape`.
    Poses of the trajectories are used where present, else the model's typical pose. A frame
    with NaN parameters (no face) shows the background alone.

    Parameters
    ----------
    model : AppearanceModel
        A fitted appearance model.
    trajectories : xarray.Dataset
        ``space="appearance"`` or ``"shape"`` trajectories of this model.
    sequence : str
        The sequence to render.
    background : ndarray (height, width, 3) uint8, optional
        Default the model's background frame.

    Returns
    -------
    ndarray (frame, height, width, 3) uint8
        Every frame of the sequence.

    Examples
    --------
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> frames = synthesize(aam, aam.transform(landmarks), "lbbc2a")
    >>> frames.shape[1:] == aam.background_.shape
    True
    """
    model = _check_model(model)
    space = trajectories.attrs.get("space", "appearance")
    if space not in ("appearance", "shape"):
        raise ValueError(f"Invalid value for 'trajectories': space 'appearance' or 'shape' expected, got {space!r}; "
                         "use render_motion for the motion space.")
    n_modes = model.n_modes_ if space == "appearance" else model.n_shape_modes_
    params, ok, pose = _sequence_arrays(trajectories, sequence, n_modes)
    bg = _background(model, background)
    frames = np.empty((len(params), *bg.shape), dtype=np.uint8)
    for f in range(len(params)):
        if not ok[f]:
            frames[f] = bg
            continue
        c = params[f] if space == "appearance" else model.appearance_from_shape(params[f])[0]
        b_s, b_g = model._split(c)
        p = pose[f] if pose is not None else model.background_pose_
        frames[f] = _render(model, b_s, b_g, p, bg)
    return frames


def render_motion(space, model: AppearanceModel, trajectories: xr.Dataset, sequence: str,
                  speaker: str | None = None, background: np.ndarray | None = None) -> np.ndarray:
    """Frames of one sequence of motion-space trajectories, on ``speaker``'s face (default its own).

    The motion parameters give the speaker's shape (their mean plus the shared movement), the
    speaker's own appearance model gives the texture that goes with that shape.

    Parameters
    ----------
    space : MotionSpace
        The fitted motion space of the trajectories.
    model : AppearanceModel
        The appearance model of the speaker whose face is drawn.
    trajectories : xarray.Dataset
        ``space="motion"`` trajectories.
    sequence : str
        The sequence to render.
    speaker : str, optional
        The face to draw the movement on; default the sequence's own speaker.
    background : ndarray (height, width, 3) uint8, optional
        Default the model's background frame.

    Returns
    -------
    ndarray (frame, height, width, 3) uint8
        Every frame of the sequence.

    Examples
    --------
    >>> from dynmodel.face import MotionSpace
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> motion = MotionSpace().fit(landmarks)
    >>> frames = render_motion(motion, aam, motion.transform(landmarks), "lbbc2a")
    >>> frames.shape[0], frames.dtype
    (12, dtype('uint8'))
    """
    from .motion import MotionSpace

    if not isinstance(space, MotionSpace):
        raise TypeError(f"'space' must be a MotionSpace, got {type(space).__name__}.")
    model = _check_model(model)
    params, ok, pose = _sequence_arrays(trajectories, sequence, space.n_modes_)
    names = [str(s) for s in trajectories[D.SEQUENCE].values]
    who = speaker or str(trajectories[D.SPEAKER].values[names.index(sequence)])
    bg = _background(model, background)
    frames = np.empty((len(params), *bg.shape), dtype=np.uint8)
    for f in range(len(params)):
        frames[f] = render_motion_frame(space, model, params[f], who, pose[f] if pose is not None else None, bg) \
            if ok[f] else bg
    return frames


def reconstruct(model: AppearanceModel, landmarks: xr.Dataset, videos: Mapping | None = None,
                sequence: str | None = None, frames: np.ndarray | None = None, use_own_frame: bool = False):
    """Original and model-reconstructed frames of one sequence (frame indices, originals, reconstructions).

    Each valid frame is projected to appearance parameters (shape from its landmarks, texture
    sampled inside them) and rendered back with its own pose, onto the model's background (or,
    with ``use_own_frame``, onto the original frame itself, so that only the face differs).
    """
    model = _check_model(model)
    names = [str(s) for s in landmarks[D.SEQUENCE].values]
    sequence = sequence or names[0]
    one = landmarks.sel({D.SEQUENCE: [sequence]})
    coords, ok = C.xy(one)[0], C.valid_mask(one)[0]
    if frames is None:
        _, _, frames = next(iter_sequence_frames(one, videos))
    idx = np.flatnonzero(ok)
    out = np.empty((len(idx), *frames.shape[1:]), dtype=np.uint8)
    for j, f in enumerate(idx):
        c, pose = model._project(frames[f], coords[f])
        b_s, b_g = model._split(c)
        out[j] = _render(model, b_s, b_g, pose, frames[f] if use_own_frame else model.background_)
    return idx, frames[idx], out


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None, peak: float = 255.0) -> float:
    """Peak signal-to-noise ratio in dB between two images (over ``mask`` pixels if given).

    Parameters
    ----------
    a, b : ndarray
        Images of the same shape.
    mask : ndarray of bool, optional
        The pixels compared (e.g. the face); default all.
    peak : float
        The largest possible value (255 for 8-bit images).

    Returns
    -------
    float
        ``10 log10(peak² / MSE)``; ``inf`` for identical images.

    Examples
    --------
    >>> import numpy as np
    >>> round(psnr(np.zeros((2, 2)), np.full((2, 2), 2.55)), 1)
    40.0
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"images of different shapes: {a.shape} and {b.shape}.")
    diff = (a - b) ** 2
    if mask is not None:
        diff = diff[np.asarray(mask, dtype=bool)]
    mse = float(diff.mean()) if diff.size else 0.0
    return float("inf") if mse == 0 else float(10.0 * np.log10(peak ** 2 / mse))


def mode_images(model: AppearanceModel, kind: str = "appearance", modes=(1, 2, 3), sd: float = 2.0,
                crop: bool = True) -> dict[int, np.ndarray]:
    """Frames of each mode at ``-sd``, 0 and ``+sd`` standard deviations: ``{mode: (3, h, w, 3) uint8}``.

    ``kind="appearance"`` varies one combined mode (shape and texture together);
    ``kind="shape"`` varies one shape mode with the mean texture, so that only the shape moves.
    With ``crop`` the frames are cut to the box of the face (every step shares one box).
    """
    model = _check_model(model)
    check_option("kind", kind, ("appearance", "shape"))
    limit = model.n_modes_ if kind == "appearance" else model.n_shape_modes_
    out, boxes = {}, []
    for mode in modes:
        if not 1 <= mode <= limit:
            raise ValueError(f"Invalid value for 'modes': 1..{limit} for this model's {kind} modes, got {mode!r}.")
        frames = []
        for step in (-sd, 0.0, sd):
            if kind == "appearance":
                c = np.zeros(model.n_modes_)
                c[mode - 1] = step * np.sqrt(float(model.explained_variance_[mode - 1]))
                b_s, b_g = model._split(c)
            else:
                b_s = np.zeros((1, model.n_shape_modes_))
                b_s[0, mode - 1] = step * np.sqrt(float(model.shape_model_.explained_variance_[mode - 1]))
                b_g = np.zeros((1, model.texture_model_.n_modes_))
            frames.append(_render(model, b_s, b_g, model.background_pose_, model.background_))
            boxes.append(model.image_shape(b_s[0]))
        out[mode] = np.stack(frames)
    if crop:
        pts = np.concatenate(boxes)
        h, w = model.background_.shape[:2]
        x0, y0 = (max(int(v) - 12, 0) for v in pts.min(axis=0))
        x1, y1 = int(min(pts[:, 0].max() + 12, w)), int(min(pts[:, 1].max() + 12, h))
        out = {m: f[:, y0:y1, x0:x1] for m, f in out.items()}
    return out


def render_motion_frame(space, model: AppearanceModel, params: np.ndarray, speaker: str,
                        pose: np.ndarray | None = None, background: np.ndarray | None = None) -> np.ndarray:
    """One frame of motion-space parameters on ``speaker``'s face (the per-frame :func:`render_motion`).

    ``pose`` places the common-frame shape in the image (as the motion trajectories' pose
    variables do); without it the shape takes the model's typical pose.
    """
    model = _check_model(model)
    common = space.shapes_for(np.asarray(params, dtype=np.float64), speaker)[0]
    placed = apply_pose(common, np.asarray(pose, dtype=np.float64)) if pose is not None else common * space.mean_scale_
    b_s, own_pose = model.shape_model_._project(placed[None])
    if pose is None:
        own_pose = model.background_pose_[None]
    _, b_g = model._split(model.appearance_from_shape(b_s))
    return _render(model, b_s, b_g, own_pose[0], _background(model, background))
