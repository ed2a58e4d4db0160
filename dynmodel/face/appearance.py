"""Combined appearance model (AAM): PCA of weighted shape and texture parameters (Cootes et al.).

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import AppearanceModel
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> aam = AppearanceModel().fit(ds)
>>> traj = aam.transform(ds)
>>> traj.attrs["space"], traj.sizes["mode"] == aam.n_modes_, aam.background_.shape
('appearance', True, (288, 360, 3))
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.ndimage
import xarray as xr
from sklearn.base import BaseEstimator

from .. import _dims as D
from . import _common as C
from ._video import iter_sequence_frames
from .procrustes import apply_pose
from .shape import ShapeModel
from .texture import TextureModel
from .warp import sample_texture

__all__ = ["AppearanceModel", "SHAPE_MODE", "TEXTURE_MODE"]

SHAPE_MODE = "shape_mode"  #: a shape parameter, inside an appearance model
TEXTURE_MODE = "texture_mode"  #: a texture parameter, inside an appearance model


class AppearanceModel(BaseEstimator):
    """Active appearance model of one speaker: shape, texture and their combined PCA.

    With ``b_s`` the shape and ``b_g`` the texture parameters of a frame, the appearance
    parameters ``c`` satisfy ``[w·b_s, b_g] = c · components`` where ``w`` (``weight_``) makes
    the shape parameters commensurate with the texture's: ``w² = Σλ_texture / Σλ_shape``
    (Cootes et al. 2001, section 3). The model also keeps a background frame (the per-pixel
    median of the training frames) and a typical pose, so that parameters render as whole frames
    (:mod:`dynmodel.face.synthesis`).

    Parameters
    ----------
    variance : float
        Fraction of the combined variance to keep.
    n_modes : int, optional
        Keep exactly this many combined modes instead.
    shape_variance, texture_variance : float
        Variance fractions of the shape and texture models.
    texture_scale : float, optional
        Resolution of the texture relative to the faces in the video: texture pixels per image
        pixel of the mean face (default 1, the video's own resolution). Below 1 for speed and
        memory on large faces (0.5: a quarter of the pixels); the warp path of
        :mod:`dynmodel.rendering` keeps the real frame's resolution whatever this is, only the
        texture *change* it adds is at this resolution. Kept with the model's parameters.
    feather : float
        Width in reference-frame pixels of the soft edge of the face when it is composited.

    Attributes
    ----------
    shape_model_ : ShapeModel
    texture_model_ : TextureModel
    weight_ : float
    components_ : xarray.DataArray (mode, shape_mode + texture_mode)
        Split as ``shape_components_`` (mode, shape_mode) and ``texture_components_`` (mode, texture_mode).
    explained_variance_, explained_variance_ratio_ : xarray.DataArray (mode,)
    n_modes_ : int
    background_ : ndarray (height, width, 3) uint8
    background_pose_ : ndarray (4,)
        The median training pose (used when parameters come without a pose).

    References
    ----------
    Cootes, T. F., Edwards, G. J. & Taylor, C. J. (2001). Active appearance models. IEEE
    Transactions on Pattern Analysis and Machine Intelligence 23(6), 681-685.

    Examples
    --------
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> aam.components_.dims[0], aam.background_.ndim
    ('mode', 3)
    """

    def __init__(self, variance: float = 0.98, n_modes: int | None = None, shape_variance: float = 0.95,
                 texture_variance: float = 0.99, texture_scale: float | None = None, feather: float = 4.0):
        self.variance = variance
        self.n_modes = n_modes
        self.shape_variance = shape_variance
        self.texture_variance = texture_variance
        self.texture_scale = texture_scale
        self.feather = feather

    def fit(self, landmarks: xr.Dataset, videos: Mapping | None = None) -> "AppearanceModel":
        """Fit shape, texture and combined models on every valid frame.

        Parameters
        ----------
        landmarks : xarray.Dataset
            Landmarks of one speaker's sequences.
        videos : mapping, optional
            Sequence name -> video path, ``media.Video`` or frames (as in :class:`TextureModel`);
            default the ``source`` coordinate.

        Returns
        -------
        AppearanceModel
            ``self``, fitted.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> aam.n_samples_, aam.shape_model_.n_modes_ >= 1
        (12, True)
        """
        C.check_mode_params(self)
        C.check_landmarks_ds(landmarks)
        shape_model = ShapeModel(variance=self.shape_variance).fit(landmarks)
        texture_scale = None
        if self.texture_scale is not None:
            from .._validation import check_range

            texture_scale = check_range("texture_scale", self.texture_scale, 0.0, 4.0, low_inclusive=False)
            texture_scale *= shape_model.mean_scale_
        texture_model = TextureModel(variance=self.texture_variance, scale=texture_scale)
        texture_model._setup_frame(landmarks, shape_model.mean_.values, shape_model.mean_scale_)
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        b_s, pose = shape_model._project(coords[ok])
        textures, frames_for_background = [], []
        for k, _, frames in iter_sequence_frames(landmarks, videos):
            idx = np.flatnonzero(ok[k])
            textures += [sample_texture(frames[f], coords[k, f], texture_model.frame_) for f in idx]
            if idx.size:
                frames_for_background.append(frames[idx[:: max(1, len(idx) // 25)]])
        textures = np.stack(textures)
        texture_model._fit_textures(textures, landmarks)
        b_g = texture_model._project(textures)
        del textures
        self._fit_combined(shape_model, texture_model, b_s, b_g)
        sizes = {f.shape[1:] for f in frames_for_background}
        if len(sizes) > 1:
            raise ValueError(f"the videos of one appearance model must share one frame size, got {sorted(sizes)}; "
                             "fit one model per camera set-up.")
        stack = np.concatenate(frames_for_background)
        self.background_ = np.median(stack, axis=0).astype(np.uint8)
        self.background_pose_ = np.median(pose, axis=0)
        self.frame_size_ = tuple(int(v) for v in self.background_.shape[:2])
        self._cache()
        return self

    def _fit_combined(self, shape_model, texture_model, b_s, b_g) -> None:
        self.shape_model_ = shape_model
        self.texture_model_ = texture_model
        w = float(np.sqrt(texture_model.explained_variance_.sum() / shape_model.explained_variance_.sum()))
        X = np.concatenate([w * b_s, b_g], axis=1)
        comps, var = C.pca(X)
        total = float((X ** 2).sum() / max(len(X) - 1, 1))
        k = C.pick_modes(var, self.variance, self.n_modes)
        modes = np.arange(1, k + 1)
        ks = shape_model.n_modes_
        self.weight_ = w
        self.components_ = xr.DataArray(comps[:k], dims=(D.MODE, "parameter"), coords={D.MODE: modes})
        self.explained_variance_ = xr.DataArray(var[:k], dims=D.MODE, coords={D.MODE: modes})
        self.explained_variance_ratio_ = xr.DataArray(var[:k] / total, dims=D.MODE, coords={D.MODE: modes})
        self.total_variance_ = total
        self.n_modes_ = int(k)
        self.n_samples_ = int(len(X))
        self.n_shape_modes_ = int(ks)

    _array_dims = {"background_": ("row", "col", "rgb"), "background_pose_": ("pose_parameter",)}

    def _restore_cache(self) -> None:
        self._cache()

    def _cache(self) -> None:
        Q = self.components_.values
        ks = self.n_shape_modes_
        self._Qs, self._Qg = Q[:, :ks], Q[:, ks:]
        self._Qs_pinv = np.linalg.pinv(self._Qs.T)
        frame = self.texture_model_.frame_
        inside = scipy.ndimage.distance_transform_edt(frame.mask)
        alpha = np.clip((inside - 0.5) / max(float(self.feather), 1e-6), 0.0, 1.0)
        alpha = (alpha * alpha * (3 - 2 * alpha)).astype(np.float32)  # smooth step
        self._alpha_pixels = np.ascontiguousarray(alpha[frame.pixel_rows, frame.pixel_cols])

    @property
    def shape_components_(self) -> xr.DataArray:
        """The shape block of the combined components, ``(mode, shape_mode)``.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> aam.shape_components_.dims
        ('mode', 'shape_mode')
        """
        return xr.DataArray(self._Qs, dims=(D.MODE, SHAPE_MODE), coords={D.MODE: self.components_[D.MODE].values})

    @property
    def texture_components_(self) -> xr.DataArray:
        """The texture block of the combined components, ``(mode, texture_mode)``.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> aam.texture_components_.dims
        ('mode', 'texture_mode')
        """
        return xr.DataArray(self._Qg, dims=(D.MODE, TEXTURE_MODE), coords={D.MODE: self.components_[D.MODE].values})

    # -- numpy kernels -----------------------------------------------------------------------
    def _combine(self, b_s: np.ndarray, b_g: np.ndarray) -> np.ndarray:
        X = np.concatenate([self.weight_ * np.atleast_2d(b_s), np.atleast_2d(b_g)], axis=1)
        return X @ self.components_.values.T

    def _split(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shape and texture parameters ``(n, shape_mode), (n, texture_mode)`` of appearance parameters."""
        c = np.atleast_2d(np.asarray(c, dtype=np.float64))
        return (c @ self._Qs) / self.weight_, c @ self._Qg

    def appearance_from_shape(self, b_s: np.ndarray) -> np.ndarray:
        """Appearance parameters that best give shape parameters ``b_s`` (least squares).

        This is how a shape trajectory alone (e.g. from the shared motion space, or retimed)
        drives the whole appearance: the texture follows the shape as the model learnt it.

        Parameters
        ----------
        b_s : numpy.ndarray
            ``(n, shape_mode)`` (or ``(shape_mode,)``) shape parameters of this model's shape model.

        Returns
        -------
        numpy.ndarray
            ``(n, mode)`` appearance parameters.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> c = aam.appearance_from_shape(np.zeros(aam.n_shape_modes_))
        >>> c.shape == (1, aam.n_modes_), bool(np.allclose(c, 0))  # the mean shape gives the mean face
        (True, True)
        """
        C.check_fitted(self)
        b_s = np.atleast_2d(np.asarray(b_s, dtype=np.float64))
        return (self.weight_ * b_s) @ self._Qs_pinv.T

    def _project(self, image: np.ndarray, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Appearance parameters ``(mode,)`` and pose ``(4,)`` of one image with its landmarks."""
        b_s, pose = self.shape_model_._project(shape[None])
        b_g = self.texture_model_._project(self.texture_model_.sample(image, shape)[None])
        return self._combine(b_s, b_g)[0], pose[0]

    def image_shape(self, b_s: np.ndarray, pose: np.ndarray | None = None) -> np.ndarray:
        """Landmarks in image pixels of shape parameters and a pose.

        Parameters
        ----------
        b_s : numpy.ndarray
            ``(shape_mode,)`` shape parameters.
        pose : numpy.ndarray, optional
            ``(4,)`` pose ``(scale, rotation, translation_x, translation_y)``; default the typical one.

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
        >>> aam.image_shape(np.zeros(aam.n_shape_modes_)).shape
        (68, 2)
        """
        pose = self.background_pose_ if pose is None else np.asarray(pose, dtype=np.float64)
        return apply_pose(self.shape_model_._shapes(b_s)[0], pose)

    # -- labelled API ------------------------------------------------------------------------
    def transform(self, landmarks: xr.Dataset, videos: Mapping | None = None) -> xr.Dataset:
        """Appearance parameters of every frame: trajectories (``space="appearance"``) with poses.

        Parameters
        ----------
        landmarks : xarray.Dataset
            Landmarks of this speaker's sequences.
        videos : mapping, optional
            Sequence name -> video path, ``media.Video`` or frames; default the ``source`` coordinate.

        Returns
        -------
        xarray.Dataset
            A trajectories dataset (``trajectory (sequence, frame, mode)``) with the pose variables.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> trajectories = aam.transform(landmarks)
        >>> trajectories.attrs["space"], trajectories.sizes["mode"] == aam.n_modes_
        ('appearance', True)
        """
        C.check_fitted(self)
        C.check_landmarks_ds(landmarks)
        C.check_landmark_names(self.shape_model_.landmark_names_, landmarks)
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        params = np.full((*ok.shape, self.n_modes_), np.nan)
        pose = np.full((*ok.shape, 4), np.nan)
        for k, _, frames in iter_sequence_frames(landmarks, videos):
            for f in np.flatnonzero(ok[k]):
                params[k, f], pose[k, f] = self._project(frames[f], coords[k, f])
        return C.to_trajectories(landmarks, params, ok, "appearance", pose, C.provenance(self))

    def inverse_transform(self, trajectories: xr.Dataset) -> xr.Dataset:
        """Landmarks (image pixels) of appearance parameters; the pose of the trajectories, else the typical one.

        Parameters
        ----------
        trajectories : xarray.Dataset
            A trajectories dataset in this model's appearance space.

        Returns
        -------
        xarray.Dataset
            A landmarks dataset.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> back = aam.inverse_transform(aam.transform(landmarks))
        >>> bool(np.abs(back.landmarks - landmarks.landmarks).max() < 5.0)  # pixels
        True
        """
        C.check_fitted(self)
        params, ok, pose = C.trajectory_arrays(trajectories, self.n_modes_)
        sm = self.shape_model_
        shapes = np.full((*ok.shape, *sm.mean_.shape), np.nan)
        if pose is None:
            pose = np.broadcast_to(self.background_pose_, (*ok.shape, 4))
        if ok.any():
            b_s, _ = self._split(params[ok])
            shapes[ok] = apply_pose(sm._shapes(b_s), pose[ok])
        return C.to_landmarks(trajectories, shapes, ok, sm.landmark_names_, sm.regions_, sm.scheme_ or "custom",
                              C.provenance(self))

    def mode_images(self, kind: str = "appearance", modes=(1, 2, 3), sd: float = 2.0, crop: bool = True):
        """Frames of each mode at -sd, 0, +sd (see :func:`dynmodel.face.synthesis.mode_images`).

        Parameters
        ----------
        kind : {"appearance", "shape"}
            ``"appearance"`` varies one combined mode; ``"shape"`` one shape mode with the mean texture.
        modes : sequence of int
            The modes (1-based).
        sd : float
            Standard deviations either side of the mean.
        crop : bool
            Crop the frames to the face.

        Returns
        -------
        dict of int to numpy.ndarray
            ``{mode: (3, height, width, 3) uint8}``: the frames at ``-sd``, 0 and ``+sd``.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> images = aam.mode_images(modes=(1,), sd=2.0)
        >>> list(images), images[1].shape[0], images[1].dtype
        ([1], 3, dtype('uint8'))
        """
        from .synthesis import mode_images

        return mode_images(self, kind=kind, modes=modes, sd=sd, crop=crop)

    def mode_parameters(self, mode: int = 1, sd: float = 2.0, steps: int = 3) -> np.ndarray:
        """Appearance parameters along one mode from -sd to +sd standard deviations.

        Parameters
        ----------
        mode : int
            The mode (1-based).
        sd : float
            Standard deviations either side of the mean.
        steps : int
            Number of parameter vectors from ``-sd`` to ``+sd``.

        Returns
        -------
        numpy.ndarray
            ``(steps, mode)`` parameters, zero except in column ``mode - 1``.

        Examples
        --------
        >>> from dynmodel.face import AppearanceModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> aam = AppearanceModel().fit(landmarks)
        >>> c = aam.mode_parameters(mode=2, steps=3)
        >>> c.shape == (3, aam.n_modes_), float(c[1, 1])
        (True, 0.0)
        """
        C.check_fitted(self)
        if not 1 <= mode <= self.n_modes_:
            raise ValueError(f"Invalid value for 'mode': 1..{self.n_modes_}, got {mode!r}.")
        c = np.zeros((steps, self.n_modes_))
        c[:, mode - 1] = np.linspace(-sd, sd, steps) * np.sqrt(float(self.explained_variance_[mode - 1]))
        return c
