"""Statistical shape model: generalised Procrustes alignment, then PCA (paper eq. 11).

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face import ShapeModel
>>> ds = load_grid_landmarks(["lbbc2a"])
>>> model = ShapeModel(variance=0.95).fit(ds)
>>> bool(model.explained_variance_ratio_.sum() >= 0.95), model.components_.dims
(True, ('mode', 'landmark', 'axis'))
>>> traj = model.transform(ds)
>>> traj.attrs["space"], dict(traj["trajectory"].sizes) == {"sequence": 1, "frame": 75, "mode": model.n_modes_}
('shape', True)
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from sklearn.base import BaseEstimator

from .. import _dims as D
from . import _common as C
from .procrustes import apply_pose, generalized_procrustes, similarity_align

__all__ = ["ShapeModel"]


class ShapeModel(BaseEstimator):
    """Point distribution model of 2-D landmarks: ``shape = mean + components · b`` (model frame).

    Every frame is aligned to the mean by a similarity (its *pose*); the pose is kept beside the
    shape parameters so that :meth:`inverse_transform` puts shapes back into the image. A z axis,
    if any, is ignored.

    Parameters
    ----------
    variance : float
        Fraction of the shape variance to keep (0 < variance <= 1; ``1.0`` keeps every mode).
    n_modes : int, optional
        Keep exactly this many modes instead.

    Attributes
    ----------
    reference_ : xarray.DataArray (landmark, axis)
        The generalised Procrustes mean, centred and of unit size (root sum of squares): every
        shape is aligned to it.
    mean_ : xarray.DataArray (landmark, axis)
        Mean of the aligned training shapes (centre of the PCA; very close to ``reference_``).
    components_ : xarray.DataArray (mode, landmark, axis)
        Orthonormal modes of variation.
    explained_variance_ : xarray.DataArray (mode,)
    explained_variance_ratio_ : xarray.DataArray (mode,)
        Fraction of the total variance each retained mode explains.
    n_modes_ : int
    mean_scale_ : float
        Mean size of the training shapes in pixels (the scale of their poses).
    landmark_names_, regions_ : list of str
    scheme_ : str
    n_samples_ : int
        Number of frames the model was fitted on.

    References
    ----------
    Cootes, T. F., Taylor, C. J., Cooper, D. H. & Graham, J. (1995). Active shape models - their
    training and application. Computer Vision and Image Understanding 61(1), 38-59.

    Examples
    --------
    >>> from dynmodel.face import ShapeModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"])
    >>> model = ShapeModel(variance=0.95).fit(landmarks)
    >>> model.components_.dims, model.n_modes_ == model.components_.sizes["mode"]
    (('mode', 'landmark', 'axis'), True)
    """

    def __init__(self, variance: float = 0.95, n_modes: int | None = None):
        self.variance = variance
        self.n_modes = n_modes

    # -- fitting -----------------------------------------------------------------------------
    def fit(self, landmarks: xr.Dataset, y=None) -> "ShapeModel":
        """Fit on every valid frame of every sequence of a landmarks dataset.

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset (frames without a face are skipped).
        y : None
            Ignored (scikit-learn's contract).

        Returns
        -------
        ShapeModel
            ``self``, fitted.

        Examples
        --------
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> model.n_samples_, bool(model.explained_variance_ratio_.sum() >= 0.95)
        (75, True)
        """
        C.check_mode_params(self)
        C.check_landmarks_ds(landmarks)
        shapes = C.valid_shapes(landmarks)
        _, reference, pose = generalized_procrustes(shapes)
        aligned, _ = similarity_align(shapes, reference)
        mean = aligned.mean(axis=0)
        self.reference_ = xr.DataArray(reference, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
        self._fit_aligned(aligned - mean, mean)
        self.mean_scale_ = float(np.mean(pose[:, 0]))
        self.landmark_names_ = [str(n) for n in landmarks[D.LANDMARK_NAME].values]
        self.regions_ = [str(r) for r in landmarks[D.REGION].values]
        self.scheme_ = str(landmarks.attrs.get("scheme", ""))
        return self

    def _fit_aligned(self, residuals: np.ndarray, mean: np.ndarray) -> None:
        n, p, _ = residuals.shape
        comps, var = C.pca(residuals.reshape(n, -1))
        total = float((residuals ** 2).sum() / max(n - 1, 1))
        k = C.pick_modes(var, self.variance, self.n_modes)
        modes = np.arange(1, k + 1)
        self.n_samples_ = int(n)
        self.total_variance_ = total
        self.mean_ = xr.DataArray(mean, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
        self.components_ = xr.DataArray(comps[:k].reshape(k, p, 2), dims=(D.MODE, D.LANDMARK, D.AXIS),
                                        coords={D.MODE: modes, D.AXIS: ["x", "y"]})
        self.explained_variance_ = xr.DataArray(var[:k], dims=D.MODE, coords={D.MODE: modes})
        self.explained_variance_ratio_ = xr.DataArray(var[:k] / total, dims=D.MODE, coords={D.MODE: modes})
        self.n_modes_ = int(k)

    # -- per-frame numpy API (for renderers that work one frame at a time) --------------------
    def project_shapes(self, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shape parameters and poses of shapes in image pixels.

        Parameters
        ----------
        shapes : numpy.ndarray
            ``(n, landmark, 2)`` or ``(landmark, 2)`` landmarks in image pixels.

        Returns
        -------
        params : numpy.ndarray
            ``(n, mode)`` shape parameters.
        pose : numpy.ndarray
            ``(n, 4)`` poses ``(scale, rotation, translation_x, translation_y)``.

        Examples
        --------
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> params, pose = model.project_shapes(landmarks.landmarks.values[0, 5])
        >>> params.shape == (1, model.n_modes_), pose.shape
        (True, (1, 4))
        """
        C.check_fitted(self)
        shapes = np.asarray(shapes, dtype=np.float64)
        if shapes.shape[-2:] != self.mean_.shape:
            raise ValueError(f"landmark sets of different sizes: the model has {self.mean_.shape[0]} points, "
                             f"got shapes of shape {shapes.shape}.")
        return self._project(shapes.reshape(-1, *self.mean_.shape))

    def shapes_from_parameters(self, params: np.ndarray, pose: np.ndarray | None = None) -> np.ndarray:
        """Shapes of shape parameters: in the image with poses, else in the model frame.

        Parameters
        ----------
        params : numpy.ndarray
            ``(n, mode)`` shape parameters.
        pose : numpy.ndarray, optional
            ``(n, 4)`` poses; without them the shapes are in the (unit-size) model frame.

        Returns
        -------
        numpy.ndarray
            ``(n, landmark, 2)`` shapes.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> frame = landmarks.landmarks.values[0, 5]
        >>> params, pose = model.project_shapes(frame)
        >>> back = model.shapes_from_parameters(params, pose)
        >>> bool(np.abs(back[0] - frame).max() < 3.0)  # pixels: what the kept modes miss
        True
        """
        C.check_fitted(self)
        shapes = self._shapes(np.atleast_2d(np.asarray(params, dtype=np.float64)))
        return shapes if pose is None else apply_pose(shapes, np.broadcast_to(pose, (len(shapes), 4)))

    # -- numpy kernels (used by the texture, appearance and synthesis code) ------------------
    def _project(self, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(params (n, mode), pose (n, 4))`` of image shapes ``(n, landmark, 2)``."""
        aligned, pose = similarity_align(shapes, self.reference_.values)
        P = self.components_.values.reshape(self.n_modes_, -1)
        return (aligned - self.mean_.values).reshape(len(aligned), -1) @ P.T, pose

    def _shapes(self, params: np.ndarray) -> np.ndarray:
        """Model-frame shapes ``(n, landmark, 2)`` of parameters ``(n, mode)``."""
        P = self.components_.values.reshape(self.n_modes_, -1)
        return (self.mean_.values.reshape(-1) + np.atleast_2d(params) @ P).reshape(-1, *self.mean_.shape)

    # -- labelled API ------------------------------------------------------------------------
    def transform(self, landmarks: xr.Dataset) -> xr.Dataset:
        """Shape parameters of every frame: a trajectories dataset (``space="shape"``) with poses.

        Frames without a face (NaN) are NaN and ``valid`` False.

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset with the model's landmarks.

        Returns
        -------
        xarray.Dataset
            A trajectories dataset: ``trajectory (sequence, frame, mode)``, ``valid`` and the pose
            variables ``scale``, ``rotation``, ``translation_x``, ``translation_y``.

        Examples
        --------
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> trajectories = model.transform(landmarks)
        >>> trajectories.attrs["space"], "scale" in trajectories
        ('shape', True)
        """
        C.check_fitted(self)
        C.check_landmarks_ds(landmarks)
        C.check_landmark_names(self.landmark_names_, landmarks)
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        params = np.full((*ok.shape, self.n_modes_), np.nan)
        pose = np.full((*ok.shape, 4), np.nan)
        if ok.any():
            params[ok], pose[ok] = self._project(coords[ok])
        return C.to_trajectories(landmarks, params, ok, "shape", pose, C.provenance(self))

    def inverse_transform(self, trajectories: xr.Dataset) -> xr.Dataset:
        """Landmarks of shape parameters; in image pixels when the trajectories carry poses.

        Without pose variables (e.g. manipulated trajectories) the shapes are placed with the
        mean training scale at the origin (attribute ``frame = "model"``).

        Parameters
        ----------
        trajectories : xarray.Dataset
            A trajectories dataset in this model's shape space.

        Returns
        -------
        xarray.Dataset
            A landmarks dataset.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> back = model.inverse_transform(model.transform(landmarks))
        >>> error = np.abs(back.landmarks - landmarks.landmarks).max()
        >>> bool(error < 3.0)  # pixels
        True
        """
        C.check_fitted(self)
        params, ok, pose = C.trajectory_arrays(trajectories, self.n_modes_)
        shapes = np.full((*ok.shape, *self.mean_.shape), np.nan)
        frame = "image"
        if pose is None:
            pose = np.zeros((*ok.shape, 4))
            pose[..., 0] = self.mean_scale_
            frame = "model"
        if ok.any():
            shapes[ok] = apply_pose(self._shapes(params[ok]), pose[ok])
        return C.to_landmarks(trajectories, shapes, ok, self.landmark_names_, self.regions_,
                              self.scheme_ or "custom", {"frame": frame, **C.provenance(self)})

    def fit_transform(self, landmarks: xr.Dataset, y=None) -> xr.Dataset:
        """Fit on ``landmarks`` and return their shape parameters.

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset.
        y : None
            Ignored (scikit-learn's contract).

        Returns
        -------
        xarray.Dataset
            A trajectories dataset (``space="shape"``), as :meth:`transform`.

        Examples
        --------
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> trajectories = ShapeModel(n_modes=3).fit_transform(load_grid_landmarks(["lbbc2a"]))
        >>> trajectories.sizes["mode"]
        3
        """
        return self.fit(landmarks).transform(landmarks)

    def mode_shapes(self, mode: int = 1, sd: float = 2.0, steps: int = 3) -> np.ndarray:
        """Model-frame shapes along one mode from -sd to +sd standard deviations.

        Parameters
        ----------
        mode : int
            The mode (1-based).
        sd : float
            How many standard deviations to go either side of the mean.
        steps : int
            Number of shapes from ``-sd`` to ``+sd`` (the middle one is the mean when odd).

        Returns
        -------
        numpy.ndarray
            ``(steps, landmark, 2)`` shapes in the model frame.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import ShapeModel
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a"])
        >>> model = ShapeModel(variance=0.95).fit(landmarks)
        >>> shapes = model.mode_shapes(mode=1, sd=2.0, steps=3)
        >>> shapes.shape, bool(np.allclose(shapes[1], model.mean_.values))
        ((3, 68, 2), True)
        """
        C.check_fitted(self)
        if not 1 <= mode <= self.n_modes_:
            raise ValueError(f"Invalid value for 'mode': 1..{self.n_modes_}, got {mode!r}.")
        b = np.zeros((steps, self.n_modes_))
        b[:, mode - 1] = np.linspace(-sd, sd, steps) * np.sqrt(float(self.explained_variance_[mode - 1]))
        return self._shapes(b)
