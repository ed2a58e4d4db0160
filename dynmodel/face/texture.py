"""Colour texture model: every frame warped into the mean shape, then PCA (paper eq. 12).

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import TextureModel
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> model = TextureModel(variance=0.99).fit(ds)
>>> model.components_.dims, bool(model.explained_variance_ratio_.sum() >= 0.99)
(('mode', 'pixel', 'channel'), True)
"""

from __future__ import annotations

from collections.abc import Mapping

import numba
import numpy as np
import xarray as xr
from sklearn.base import BaseEstimator

from .. import _dims as D
from . import _common as C
from ._video import iter_sequence_frames
from .procrustes import generalized_procrustes
from .warp import ReferenceFrame, frame_from_points, reference_frame, sample_texture

__all__ = ["TextureModel", "PIXEL", "CHANNEL"]

PIXEL = "pixel"  #: a texture pixel of the reference frame (dimension of texture models only)
CHANNEL = "channel"  #: a colour channel, r g b (dimension of texture models only)


# Single-threaded kernels: a texture is a few tens of thousands of values and a few tens of modes,
# where a threaded BLAS call on a busy machine costs ten times more than one core's loop.
@numba.njit(cache=True, fastmath=True)
def _texture_kernel(mean, P, b, out):
    out[:] = mean
    for k in range(P.shape[0]):
        bk = b[k]
        for d in range(P.shape[1]):
            out[d] += bk * P[k, d]


@numba.njit(cache=True, fastmath=True)
def _project_kernel(mean, P, t, out):
    for k in range(P.shape[0]):
        acc = 0.0
        for d in range(P.shape[1]):
            acc += P[k, d] * (t[d] - mean[d])
        out[k] = acc


class TextureModel(BaseEstimator):
    """PCA of shape-free colour textures: ``texture = mean + components · b``.

    Each frame's texture is sampled inside its landmarks and warped into a reference frame, the
    mean shape in pixels (piecewise-affine over the mean shape's Delaunay triangles). Values are
    0-255 RGB; no photometric normalisation (the clips of one speaker share their lighting).

    Parameters
    ----------
    variance : float
        Fraction of the texture variance to keep (0 < variance <= 1).
    n_modes : int, optional
        Keep exactly this many modes instead.
    scale : float, optional
        Size of the reference frame: pixels per unit of the (unit-size) mean shape. Default: the
        mean size of the training faces, so textures keep the video's resolution.

    Attributes
    ----------
    frame_ : dynmodel.face.warp.ReferenceFrame
    mean_ : xarray.DataArray (pixel, channel)
    components_ : xarray.DataArray (mode, pixel, channel)
    explained_variance_, explained_variance_ratio_ : xarray.DataArray (mode,)
    n_modes_ : int
    landmark_names_ : list of str

    Examples
    --------
    >>> from dynmodel.face import TextureModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> model = TextureModel(variance=0.99).fit(landmarks)
    >>> model.components_.dims
    ('mode', 'pixel', 'channel')
    """

    def __init__(self, variance: float = 0.99, n_modes: int | None = None, scale: float | None = None):
        self.variance = variance
        self.n_modes = n_modes
        self.scale = scale

    def fit(self, landmarks: xr.Dataset, videos: Mapping | None = None, mean_shape: np.ndarray | None = None,
            mean_scale: float | None = None) -> "TextureModel":
        """Fit on every valid frame.

        Parameters
        ----------
        landmarks : xarray.Dataset
            Landmarks dataset.
        videos : mapping, optional
            Sequence name -> video path, ``media.Video`` or frames; default the ``source`` coordinate.
        mean_shape : ndarray (landmark, 2), optional
            The unit-size mean shape defining the reference frame (a shape model's ``mean_``);
            default the generalised Procrustes mean of the landmarks.
        mean_scale : float, optional
            The training faces' mean size in pixels (a shape model's ``mean_scale_``).

        Returns
        -------
        TextureModel
            ``self``, fitted.

        Examples
        --------
        >>> from dynmodel.face import TextureModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> model = TextureModel(variance=0.99).fit(landmarks)
        >>> model.n_modes_ <= 11, model.mean_.shape[1]  # at most n - 1 modes; RGB
        (True, 3)
        """
        C.check_mode_params(self)
        C.check_landmarks_ds(landmarks)
        self._setup_frame(landmarks, mean_shape, mean_scale)
        textures, _ = self._sample_all(landmarks, videos)
        return self._fit_textures(textures, landmarks)

    def _setup_frame(self, landmarks, mean_shape, mean_scale) -> None:
        if mean_shape is None or mean_scale is None:
            _, gpa_mean, pose = generalized_procrustes(C.valid_shapes(landmarks))
            mean_shape = gpa_mean if mean_shape is None else mean_shape
            mean_scale = float(pose[:, 0].mean()) if mean_scale is None else mean_scale
        scale = self.scale if self.scale is not None else mean_scale
        self.frame_ = reference_frame(np.asarray(mean_shape), scale=float(scale))

    def _fit_textures(self, textures: np.ndarray, landmarks: xr.Dataset) -> "TextureModel":
        if len(textures) < 2:
            raise ValueError("Invalid value for 'landmarks': at least 2 valid frames are needed to fit a texture model.")
        flat = textures.reshape(len(textures), -1).astype(np.float64)
        mean = flat.mean(axis=0)
        comps, var = C.pca(flat - mean)
        total = float(((flat - mean) ** 2).sum() / max(len(flat) - 1, 1))
        k = C.pick_modes(var, self.variance, self.n_modes)
        modes = np.arange(1, k + 1)
        n_pix, n_ch = textures.shape[1:]
        self.mean_ = xr.DataArray(mean.reshape(n_pix, n_ch).astype(np.float32), dims=(PIXEL, CHANNEL),
                                  coords={CHANNEL: ["r", "g", "b"][:n_ch]})
        self.components_ = xr.DataArray(comps[:k].reshape(k, n_pix, n_ch).astype(np.float32), dims=(D.MODE, PIXEL, CHANNEL),
                                        coords={D.MODE: modes, CHANNEL: ["r", "g", "b"][:n_ch]})
        self.explained_variance_ = xr.DataArray(var[:k], dims=D.MODE, coords={D.MODE: modes})
        self.explained_variance_ratio_ = xr.DataArray(var[:k] / total, dims=D.MODE, coords={D.MODE: modes})
        self.total_variance_ = total
        self.n_modes_ = int(k)
        self.n_samples_ = int(len(flat))
        self.landmark_names_ = [str(n) for n in landmarks[D.LANDMARK_NAME].values]
        self._cache()
        return self

    # how the reference frame is saved (dynmodel.io.models): its points, triangles and padding
    _array_dims = {"frame_shape_": (D.LANDMARK, D.AXIS), "frame_triangles_": ("triangle", "vertex")}
    _fitted_codecs = {"frame_": (
        lambda frame: {"frame_shape_": frame.shape, "frame_triangles_": frame.triangles.astype(np.int32),
                       "frame_pad_": int(frame.pad)},
        lambda state: {"frame_": frame_from_points(state.pop("frame_shape_"), state.pop("frame_triangles_"),
                                                   int(state.pop("frame_pad_")))},
    )}

    def _restore_cache(self) -> None:
        self._cache()

    def _cache(self) -> None:
        self._P = np.ascontiguousarray(self.components_.values.reshape(self.n_modes_, -1), dtype=np.float32)
        self._mean = np.ascontiguousarray(self.mean_.values.reshape(-1), dtype=np.float32)

    def _sample_all(self, landmarks: xr.Dataset, videos) -> tuple[np.ndarray, np.ndarray]:
        """Textures ``(n_valid, pixel, channel)`` of every valid frame and the ``(sequence, frame)`` mask."""
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        out = []
        for k, _, frames in iter_sequence_frames(landmarks, videos):
            for f in np.flatnonzero(ok[k]):
                out.append(sample_texture(frames[f], coords[k, f], self.frame_))
        if not out:
            return np.zeros((0, self.frame_.n_pixels, 3), np.float32), ok
        return np.stack(out), ok

    # -- numpy kernels -----------------------------------------------------------------------
    def sample(self, image: np.ndarray, shape: np.ndarray) -> np.ndarray:
        """Texture of one image inside one shape, warped into the reference frame.

        Parameters
        ----------
        image : numpy.ndarray
            ``(height, width, 3)`` frame.
        shape : numpy.ndarray
            ``(landmark, 2)`` landmarks of the face in that frame (pixels).

        Returns
        -------
        numpy.ndarray
            ``(pixel, channel)`` float32 texture, one row per pixel of the reference frame.

        Examples
        --------
        >>> from dynmodel.io.media import read_video
        >>> from dynmodel.face import TextureModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> model = TextureModel(variance=0.99).fit(landmarks)
        >>> frame = read_video(str(landmarks.source.values[0]), max_frames=1).frames[0]
        >>> texture = model.sample(frame, landmarks.landmarks.values[0, 0])
        >>> texture.shape == (model.reference_frame_.n_pixels, 3)
        True
        """
        C.check_fitted(self)
        return sample_texture(image, shape, self.frame_)

    def _project(self, textures: np.ndarray) -> np.ndarray:
        flat = np.ascontiguousarray(np.asarray(textures, dtype=np.float32).reshape(len(textures), -1))
        out = np.empty((len(flat), self.n_modes_), dtype=np.float64)
        for i in range(len(flat)):
            _project_kernel(self._mean, self._P, flat[i], out[i])
        return out

    def _textures(self, params: np.ndarray) -> np.ndarray:
        """Textures ``(n, pixel, channel)`` float32 of parameters ``(n, mode)``."""
        params = np.atleast_2d(np.asarray(params, dtype=np.float32))
        out = np.empty((len(params), self._mean.size), dtype=np.float32)
        for i in range(len(params)):
            _texture_kernel(self._mean, self._P, np.ascontiguousarray(params[i]), out[i])
        return out.reshape(len(params), *self.mean_.shape)

    # -- labelled API ------------------------------------------------------------------------
    def transform(self, landmarks: xr.Dataset, videos: Mapping | None = None) -> xr.Dataset:
        """Texture parameters of every frame: a trajectories dataset (``space="texture"``).

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset with the model's landmarks.
        videos : mapping, optional
            Sequence name -> video path, ``media.Video`` or frames; default the ``source`` coordinate.

        Returns
        -------
        xarray.Dataset
            A trajectories dataset (``trajectory (sequence, frame, mode)``), without poses.

        Examples
        --------
        >>> from dynmodel.face import TextureModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> model = TextureModel(variance=0.99).fit(landmarks)
        >>> trajectories = model.transform(landmarks)
        >>> trajectories.attrs["space"], trajectories.sizes["mode"] == model.n_modes_
        ('texture', True)
        """
        C.check_fitted(self)
        C.check_landmarks_ds(landmarks)
        C.check_landmark_names(self.landmark_names_, landmarks)
        textures, ok = self._sample_all(landmarks, videos)
        params = np.full((*ok.shape, self.n_modes_), np.nan)
        if ok.any():
            params[ok] = self._project(textures)
        return C.to_trajectories(landmarks, params, ok, "texture", None, C.provenance(self))

    @property
    def reference_frame_(self) -> ReferenceFrame:
        """The reference frame textures are sampled into (the mean shape in pixels, its triangles, its mask).

        Examples
        --------
        >>> from dynmodel.face import TextureModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
        >>> model = TextureModel(variance=0.99).fit(landmarks)
        >>> model.reference_frame_.n_pixels == model.mean_.shape[0]
        True
        """
        C.check_fitted(self)
        return self.frame_
