"""Amplitude changes drawn on the speaker's own frames: warp the real frame, add the texture *change*.

A stimulus of a perceptual study must differ from its controls only in the dynamics, so every
condition is rendered by one path, from the real frames:

1. the real frame at the output frame's source time (``time_map``, retimed with optical flow,
   :mod:`dynmodel.rendering.retime`);
2. its tracked shape (the source parameters at that time, placed by that frame's head pose) and
   the manipulated shape (the manipulated parameters, placed by the same pose);
3. a piecewise-affine warp of the real frame from the tracked to the manipulated shape, over the
   Delaunay triangles of the shape plus a ring of fixed anchor points around the face, so that the
   warp fades to nothing at the ring (no seam at the jaw line, nothing outside the ring moves);
4. the appearance model's texture *change* (model texture at the manipulated parameters minus at
   the source's), warped to the manipulated shape and added to the real texture with the model's
   soft face edge — the mouth interior darkens as it opens wider, while identity, gaze, blinks,
   teeth and skin detail stay the speaker's own.

The warp is computed in image pixels. The pose-normalised frame and the image differ by one
similarity transform per frame, and a similarity composed with a triangle's affine map is again
that triangle's affine map, so warping in the pose-normalised frame and mapping back gives the
same pixels as this single remap — with one resampling instead of three (less blur).

At ``α = 1`` the manipulated and tracked shapes coincide and the texture change is zero: the
frame goes through the same warp with a zero displacement (the "processed original" control).

Examples
--------
>>> import numpy as np
>>> from dynmodel.rendering.realframe import warp_frame
>>> frame = np.zeros((60, 60, 3), np.uint8); frame[20:40, 20:40] = 200
>>> shape = np.array([[20.0, 20], [40, 20], [40, 40], [20, 40], [30, 30]])
>>> same = warp_frame(frame, shape, shape)                  # no displacement: the frame itself
>>> int(np.abs(same.astype(int) - frame).max())
0
>>> wider = shape.copy(); wider[4] = [30, 34]               # the centre point moves 4 px down
>>> moved = warp_frame(frame, shape, wider)
>>> bool((moved[:10] == frame[:10]).all())                 # far from the face, nothing changes
True
"""

from __future__ import annotations

import cv2
import numpy as np

from .._validation import check_option
from ..face.warp import _warp_maps, delaunay_triangles, remap, texture_image, warp_to_shape

__all__ = ["FaceWarp", "warp_frame", "anchor_ring", "INTERPOLATIONS"]

#: remap interpolation of the warp. Measured on GRID frames warped to 0.5x and 1.5x mouth movement
#: (variance of the Laplacian inside the face, warped / source, mean over frames): Lanczos 0.98 and
#: 1.05, bicubic 0.93 and 1.00, bilinear 0.69 and 0.76 (a half-pixel bilinear shift is a low-pass filter).
INTERPOLATIONS = {"linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC, "lanczos": cv2.INTER_LANCZOS4}


def anchor_ring(shape: np.ndarray, expand: float = 1.6, n_points: int = 16) -> np.ndarray:
    """Fixed points on an ellipse around a face shape: where the warp fades to zero.

    Parameters
    ----------
    shape : ndarray (landmark, 2)
        The face's landmarks in image pixels.
    expand : float
        The ellipse's half-axes as a multiple of the shape's half-extent (> 1: outside the face).
    n_points : int
        Points on the ellipse.

    Returns
    -------
    ndarray (n_points, 2)

    Examples
    --------
    >>> import numpy as np
    >>> ring = anchor_ring(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0], [0.0, 20.0]]), expand=2.0, n_points=4)
    >>> ring.round(6).tolist()
    [[15.0, 10.0], [5.0, 30.0], [-5.0, 10.0], [5.0, -10.0]]
    """
    shape = np.asarray(shape, dtype=np.float64)
    centre = (shape.min(axis=0) + shape.max(axis=0)) / 2.0
    half = np.maximum((shape.max(axis=0) - shape.min(axis=0)) / 2.0, 1.0) * float(expand)
    angle = np.linspace(0.0, 2.0 * np.pi, int(n_points), endpoint=False)
    return centre + half * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def warp_frame(frame: np.ndarray, source_shape: np.ndarray, target_shape: np.ndarray,
               texture_change: np.ndarray | None = None, interpolation: str = "lanczos",
               expand: float = 1.6, sampling=None) -> np.ndarray:
    """Move a real frame's face from its tracked shape to a target shape, adding a texture change.

    Parameters
    ----------
    frame : ndarray uint8 (height, width, 3)
        The real (retimed) frame.
    source_shape, target_shape : ndarray (landmark, 2)
        The frame's tracked landmarks and where they should be, in image pixels.
    texture_change : ndarray float32 (height, width, 3), optional
        Added to the warped frame (already in the target shape's image position, weighted by the
        face's soft edge); see :meth:`FaceWarp.texture_change`.
    interpolation : {'lanczos', 'cubic', 'linear'}
        Remap interpolation.
    expand : float
        Size of the ring of fixed anchor points around the face (see :func:`anchor_ring`).
    sampling : (ndarray, ndarray, ndarray), optional
        ``(source, map_x, map_y)``: ``frame`` is itself ``source`` remapped by these maps (a frame
        retimed by optical flow, :meth:`~dynmodel.rendering.retime.FrameInterpolator.sampling_at`).
        The face is then drawn from ``source`` through the two maps composed — one resampling of
        the real frame instead of two (each Lanczos resampling at a fractional offset softens a
        little: on the moving 1080p head, a frame between two source frames warped in two steps
        kept 0.87 of the source's sharpness, in one 0.9 or more).

    Returns
    -------
    ndarray uint8 (height, width, 3)

    Examples
    --------
    >>> import numpy as np
    >>> frame = np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
    >>> shape = np.array([[20.0, 20.0], [44.0, 20.0], [44.0, 44.0], [20.0, 44.0], [32.0, 32.0]])
    >>> moved = warp_frame(frame, shape, shape + [0.0, 2.0])  # the face two pixels lower
    >>> moved.shape, moved.dtype
    ((64, 64, 3), dtype('uint8'))
    """
    from .._validation import check_option

    check_option("interpolation", interpolation, tuple(INTERPOLATIONS))
    frame = np.asarray(frame)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"Invalid value for 'frame': a (height, width, 3) uint8 image, got {frame.dtype} {frame.shape}.")
    src = np.asarray(source_shape, dtype=np.float64)
    dst = np.asarray(target_shape, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 2:
        raise ValueError(f"landmark sets of different sizes: 'source_shape' {src.shape}, 'target_shape' {dst.shape}.")
    if not (np.isfinite(src).all() and np.isfinite(dst).all()):
        raise ValueError("Invalid value for 'source_shape'/'target_shape': NaN coordinates (a frame with no face).")
    height, width = frame.shape[:2]
    ring = anchor_ring(src, expand)
    ext_src, ext_dst = np.vstack([src, ring]), np.vstack([dst, ring])
    triangles = delaunay_triangles(ext_src)
    mapx, mapy, y0, x0 = _warp_maps(ext_src, ext_dst, triangles, height, width)
    out = frame.copy()
    h, w = mapx.shape
    if h and w:
        covered = mapx >= 0
        if sampling is None:
            patch = remap(frame, mapx, mapy, INTERPOLATIONS[interpolation]).reshape(h, w, 3)
        else:  # compose: where the retimed frame's pixel (mapx, mapy) came from in the source frame
            source, base_x, base_y = sampling
            cx = remap(np.asarray(base_x, np.float32), mapx, mapy, cv2.INTER_LINEAR)
            cy = remap(np.asarray(base_y, np.float32), mapx, mapy, cv2.INTER_LINEAR)
            patch = remap(np.asarray(source), cx, cy, INTERPOLATIONS[interpolation]).reshape(h, w, 3)
        box = out[y0:y0 + h, x0:x0 + w]
        box[covered] = patch[covered]
    if texture_change is not None:
        change = np.asarray(texture_change, dtype=np.float32)
        if change.shape != frame.shape:
            raise ValueError(f"Invalid value for 'texture_change': shape {frame.shape} expected, got {change.shape}.")
        out = np.clip(out.astype(np.float32) + change + 0.5, 0, 255).astype(np.uint8)
    return out


class FaceWarp:
    """One speaker's face geometry and texture from parameters: what :func:`warp_frame` needs.

    Parameters
    ----------
    model : dynmodel.face.AppearanceModel
        The speaker's appearance model (texture changes and, for ``space='appearance'``, shapes).
    space : {'motion', 'appearance', 'shape'}
        What the parameters are: shared motion-space parameters (with ``motion`` and ``speaker``),
        the speaker's appearance parameters, or the speaker's own shape-model parameters.
    motion : dynmodel.face.motion.MotionSpace, optional
        Needed for ``space='motion'``.
    speaker : str, optional
        Whose face in the motion space.
    interpolation : str
        See :func:`warp_frame`.
    texture : bool
        Add the appearance model's texture change (False: geometry only).
    texture_region : {'mouth', 'face'}
        Where the texture change is added: around the mouth (default; the convex hull of the
        ``region == "mouth"`` landmarks grown by a third, fading out over ``texture_feather``
        reference-frame pixels) or over the whole face. The model predicts texture from shape,
        so it also carries whatever went with the shape in the training frames (a fade-in, a
        lighting change); what opening and closing the mouth really changes — the teeth, the
        dark of the mouth — is at the mouth. In both cases the change's mean colour over the face
        is removed (a change of shape does not change the lighting).
    texture_feather : float
        Width of the fade of the mouth region, in reference-frame pixels.

    Examples
    --------
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.rendering.realframe import FaceWarp
    >>> ds = load_grid_landmarks(["lbbc2a"])
    >>> aam = AppearanceModel().fit(ds)
    >>> fw = FaceWarp(aam, space="shape")
    >>> b = np.zeros(aam.n_shape_modes_)
    >>> fw.image_shape(b, aam.background_pose_).shape
    (68, 2)
    >>> out = fw.warp(aam.background_, b, b, aam.background_pose_)   # no change: the frame back
    >>> bool(np.abs(out.astype(int) - aam.background_).max() <= 1)
    True
    """

    def __init__(self, model, space: str = "motion", motion=None, speaker: str | None = None,
                 interpolation: str = "lanczos", texture: bool = True, texture_region: str = "mouth",
                 texture_feather: float = 6.0):
        from .._validation import check_option
        from ..face import AppearanceModel
        from ..face.motion import MotionSpace

        check_option("space", space, ("motion", "appearance", "shape"))
        check_option("interpolation", interpolation, tuple(INTERPOLATIONS))
        check_option("texture_region", texture_region, ("mouth", "face"))
        if not isinstance(model, AppearanceModel):
            raise TypeError(f"'model' must be a fitted dynmodel.face.AppearanceModel, got {type(model).__name__}.")
        if space == "motion":
            if not isinstance(motion, MotionSpace):
                raise TypeError("'motion' must be the fitted dynmodel.face.motion.MotionSpace of the trajectories "
                                f"for space='motion', got {type(motion).__name__}.")
            check_option("speaker", speaker, motion.speakers_)
        self.model, self.space, self.motion, self.speaker = model, space, motion, speaker
        self.interpolation, self.texture = interpolation, bool(texture)
        self.texture_region = texture_region
        self._weight = model._alpha_pixels
        regions = np.asarray(getattr(model.shape_model_, "regions_", []))
        if texture_region == "mouth" and (regions == "mouth").sum() >= 3:
            frame = model.texture_model_.frame_
            pts = frame.shape[regions == "mouth"]
            centre = pts.mean(axis=0)
            hull = cv2.convexHull(np.round(centre + (pts - centre) * 1.33).astype(np.int32))
            inside = np.zeros((frame.height, frame.width), np.uint8)
            cv2.fillConvexPoly(inside, hull, 1)
            dist = cv2.distanceTransform((1 - inside).astype(np.uint8), cv2.DIST_L2, 5)
            fade = np.clip(1.0 - dist / max(float(texture_feather), 1e-6), 0.0, 1.0)
            fade = fade * fade * (3 - 2 * fade)
            self._weight = (self._weight * fade[frame.pixel_rows, frame.pixel_cols]).astype(np.float32)

    def parameter_sd(self) -> np.ndarray:
        """Standard deviation of each parameter over the training frames ``(mode,)`` (their mean is 0).

        Returns
        -------
        numpy.ndarray
            One standard deviation per parameter, in the parameters' units.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> face = FaceWarp(aam, space="appearance")
        >>> c = np.zeros(aam.n_modes_)
        >>> face.parameter_sd().shape == (aam.n_modes_,)
        True
        """
        if self.space == "motion":
            return np.sqrt(np.asarray(self.motion.explained_variance_.values, dtype=float))
        if self.space == "appearance":
            return np.sqrt(np.asarray(self.model.explained_variance_.values, dtype=float))
        return np.sqrt(np.asarray(self.model.shape_model_.explained_variance_.values, dtype=float))

    def image_shape(self, params: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Landmarks ``(landmark, 2)`` in image pixels of parameters placed by a head pose.

        Parameters
        ----------
        params : numpy.ndarray
            ``(mode,)`` parameters of this face's space.
        pose : numpy.ndarray
            ``(4,)`` head pose (scale, rotation, translation x, y).

        Returns
        -------
        numpy.ndarray
            ``(landmark, 2)`` landmarks in pixels.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> face = FaceWarp(aam, space="appearance")
        >>> c = np.zeros(aam.n_modes_)
        >>> face.image_shape(c, aam.background_pose_).shape
        (68, 2)
        """
        from ..face.procrustes import apply_pose

        params = np.asarray(params, dtype=np.float64)
        pose = np.asarray(pose, dtype=np.float64)
        if self.space == "motion":
            return apply_pose(self.motion.shapes_for(params, self.speaker)[0], pose)
        sm = self.model.shape_model_
        b_s = self.model._split(params)[0] if self.space == "appearance" else params
        return apply_pose(sm._shapes(b_s)[0], pose)

    def _texture(self, params: np.ndarray, shape: np.ndarray) -> np.ndarray:
        m = self.model
        if self.space == "appearance":
            _, b_g = m._split(params)
        else:
            b_s, _ = m.shape_model_._project(shape[None])
            _, b_g = m._split(m.appearance_from_shape(b_s))
        return m.texture_model_._textures(b_g)[0]

    def texture_change(self, source_params, params, source_shape, target_shape, height: int,
                       width: int, real_frame: np.ndarray | None = None, boxed: bool = False):
        """Model texture at ``params`` minus at ``source_params``, drawn at ``target_shape``: (height, width, 3) float32.

        With ``real_frame`` (the frame being warped) the change is scaled, per colour channel, by
        the real face's mean brightness over the model's at ``source_params`` (a change learnt
        on brightly lit frames is made proportionally smaller on a dim one). With ``boxed`` only
        the box of the target shape comes back, as ``(patch (h, w, 3), (row, column) of its corner)``.

        Parameters
        ----------
        source_params, params : numpy.ndarray
            The frame's own parameters and the manipulated ones, ``(mode,)``.
        source_shape, target_shape : numpy.ndarray
            ``(landmark, 2)`` landmarks of the frame and of the manipulated face, in pixels.
        height, width : int
            Size of the frame.
        real_frame : numpy.ndarray, optional
            The frame being warped, to scale the change to its brightness.
        boxed : bool
            Return only the target shape's box and its corner.

        Returns
        -------
        numpy.ndarray or tuple
            ``(height, width, 3)`` float32 change; with ``boxed``, ``(patch, (row, column))``.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> face = FaceWarp(aam, space="appearance")
        >>> c = np.zeros(aam.n_modes_)
        >>> shape = face.image_shape(c, aam.background_pose_)
        >>> h, w = aam.background_.shape[:2]
        >>> change = face.texture_change(c, c, shape, shape, h, w)  # no change of parameters
        >>> change.shape == (h, w, 3), float(np.abs(change).max())
        (True, 0.0)
        """
        from ..face.warp import sample_texture

        m = self.model
        frame = m.texture_model_.frame_
        before = self._texture(source_params, source_shape)
        delta = self._texture(params, target_shape) - before
        delta -= np.average(delta, axis=0, weights=m._alpha_pixels)  # no overall lighting change
        if real_frame is not None:
            real = sample_texture(real_frame, source_shape, frame)
            gain = np.average(real, axis=0, weights=m._alpha_pixels) / np.maximum(
                np.average(before, axis=0, weights=m._alpha_pixels), 1.0)
            delta *= np.clip(gain, 0.0, 1.5)
        rgba = np.empty((frame.n_pixels, 4), dtype=np.float32)
        rgba[:, :3] = delta * self._weight[:, None]
        rgba[:, 3] = 0.0
        patch, covered, origin = warp_to_shape(texture_image(rgba, frame), target_shape, frame, height, width)
        patch = patch[..., :3] * covered[..., None]
        if boxed:
            return patch, origin
        out = np.zeros((height, width, 3), np.float32)
        h, w = covered.shape
        if h and w:
            out[origin[0]:origin[0] + h, origin[1]:origin[1] + w] = patch
        return out

    def warp(self, frame: np.ndarray, source_params, params, pose, sampling=None) -> np.ndarray:
        """The real ``frame`` (tracked at ``source_params``) moved to ``params``, same ``pose``.

        Parameters
        ----------
        frame : ndarray uint8 (height, width, 3)
        source_params, params : ndarray (mode,)
            The frame's own (tracked) parameters and the manipulated ones.
        pose : ndarray (4,)
            The frame's head pose (scale, rotation, translation x, y).
        sampling : tuple, optional
            ``(source frame, map_x, map_y)`` that ``frame`` was retimed from, to resample once
            (see :func:`warp_frame`).

        Returns
        -------
        ndarray uint8 (height, width, 3)

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> face = FaceWarp(aam, space="appearance")
        >>> c = np.zeros(aam.n_modes_)
        >>> frame = aam.background_.copy()
        >>> face.warp(frame, c, c, aam.background_pose_).shape == frame.shape
        True
        """
        src = self.image_shape(source_params, pose)
        dst = self.image_shape(params, pose)
        out = warp_frame(frame, src, dst, interpolation=self.interpolation, sampling=sampling)
        if self.texture:
            patch, (y0, x0) = self.texture_change(source_params, params, src, dst, *np.asarray(frame).shape[:2],
                                                  real_frame=frame, boxed=True)
            h, w = patch.shape[:2]
            if h and w:
                box = out[y0:y0 + h, x0:x0 + w]
                box[:] = np.clip(box.astype(np.float32) + patch + 0.5, 0, 255).astype(np.uint8)
        return out
