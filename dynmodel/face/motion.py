"""A shared motion space for several speakers: each speaker's mean shape removed, then pooled PCA.

In a shape model fitted on several people, the first modes mostly tell the people apart (face
proportions), and a per-speaker model's mode k need not mean the same movement for two speakers.
Here every frame of every speaker is aligned to one common mean (generalised Procrustes), each
speaker's own mean shape is subtracted, and PCA of the pooled deviations gives modes of *movement*
that are the same for everyone: mode 1 is the same mouth opening whoever speaks, so trajectories of
different speakers can be compared, aligned and transferred. Rendering still uses each speaker's
own appearance model (:func:`dynmodel.face.synthesis.render_motion`).

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face.motion import MotionSpace
>>> ds = load_grid_landmarks(["lbbc2a", "swiz3n", "pwij3p"])
>>> space = MotionSpace(variance=0.9).fit(ds)
>>> space.speakers_
['lbbc2a', 'pwij3p', 'swiz3n']
>>> traj = space.transform(ds)
>>> traj.attrs["space"], bool(abs(float(traj["trajectory"].mean())) < 1e-12)
('motion', True)
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from sklearn.base import BaseEstimator

from .. import _dims as D
from . import _common as C
from .procrustes import apply_pose, generalized_procrustes, similarity_align

__all__ = ["MotionSpace"]


class MotionSpace(BaseEstimator):
    """Pooled PCA of every speaker's deviations from their own mean shape.

    Parameters
    ----------
    variance : float
        Fraction of the pooled motion variance to keep.
    n_modes : int, optional
        Keep exactly this many modes instead.

    Attributes
    ----------
    mean_ : xarray.DataArray (landmark, axis)
        Common (unit-size) mean shape every frame is aligned to.
    speaker_means_ : xarray.DataArray (speaker, landmark, axis)
        Each speaker's mean shape in the common frame.
    components_ : xarray.DataArray (mode, landmark, axis)
    explained_variance_, explained_variance_ratio_ : xarray.DataArray (mode,)
    n_modes_ : int
    speakers_ : list of str
    mean_scale_ : float
    landmark_names_, regions_ : list of str

    Examples
    --------
    >>> from dynmodel.face import MotionSpace
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"])
    >>> motion = MotionSpace(variance=0.95).fit(landmarks)
    >>> motion.speaker_means_.dims
    ('speaker', 'landmark', 'axis')
    """

    def __init__(self, variance: float = 0.95, n_modes: int | None = None):
        self.variance = variance
        self.n_modes = n_modes

    def fit(self, landmarks: xr.Dataset, y=None) -> "MotionSpace":
        """Fit on every valid frame; speakers come from the ``speaker`` coordinate.

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset of one or more speakers.
        y : None
            Ignored (scikit-learn's contract).

        Returns
        -------
        MotionSpace
            ``self``, fitted.

        Examples
        --------
        >>> from dynmodel.face import MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"])
        >>> motion = MotionSpace(variance=0.95).fit(landmarks)
        >>> motion.n_samples_ == int(landmarks.valid.sum()), bool(motion.explained_variance_ratio_.sum() >= 0.95)
        (True, True)
        """
        C.check_mode_params(self)
        C.check_landmarks_ds(landmarks)
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        speakers = np.asarray([str(s) for s in landmarks[D.SPEAKER].values])
        shapes = C.valid_shapes(landmarks)
        frame_speaker = np.broadcast_to(speakers[:, None], ok.shape)[ok]
        _, mean, pose = generalized_procrustes(shapes)
        aligned, _ = similarity_align(shapes, mean)
        names = sorted({str(s) for s in frame_speaker})
        means = np.stack([aligned[frame_speaker == s].mean(axis=0) for s in names])
        residuals = aligned - means[np.searchsorted(names, frame_speaker)]
        n, p, _ = residuals.shape
        comps, var = C.pca(residuals.reshape(n, -1))
        total = float((residuals ** 2).sum() / max(n - 1, 1))
        k = C.pick_modes(var, self.variance, self.n_modes)
        modes = np.arange(1, k + 1)
        self.mean_ = xr.DataArray(mean, dims=(D.LANDMARK, D.AXIS), coords={D.AXIS: ["x", "y"]})
        self.speaker_means_ = xr.DataArray(means, dims=(D.SPEAKER, D.LANDMARK, D.AXIS),
                                           coords={D.SPEAKER: names, D.AXIS: ["x", "y"]})
        self.components_ = xr.DataArray(comps[:k].reshape(k, p, 2), dims=(D.MODE, D.LANDMARK, D.AXIS),
                                        coords={D.MODE: modes, D.AXIS: ["x", "y"]})
        self.explained_variance_ = xr.DataArray(var[:k], dims=D.MODE, coords={D.MODE: modes})
        self.explained_variance_ratio_ = xr.DataArray(var[:k] / total, dims=D.MODE, coords={D.MODE: modes})
        self.total_variance_ = total
        self.n_modes_ = int(k)
        self.n_samples_ = int(n)
        self.speakers_ = list(names)
        self.mean_scale_ = float(pose[:, 0].mean())
        self.landmark_names_ = [str(v) for v in landmarks[D.LANDMARK_NAME].values]
        self.regions_ = [str(v) for v in landmarks[D.REGION].values]
        self.scheme_ = str(landmarks.attrs.get("scheme", ""))
        return self

    def _speaker_index(self, speakers) -> np.ndarray:
        unknown = sorted(set(speakers) - set(self.speakers_))
        if unknown:
            raise ValueError(f"speakers {unknown} were not seen in fit (the motion space knows {self.speakers_}); "
                             "refit with their recordings included.")
        return np.searchsorted(self.speakers_, speakers)

    def _project(self, shapes: np.ndarray, speaker: str) -> tuple[np.ndarray, np.ndarray]:
        aligned, pose = similarity_align(shapes, self.mean_.values)
        dev = aligned - self.speaker_means_.values[self._speaker_index([speaker])[0]]
        P = self.components_.values.reshape(self.n_modes_, -1)
        return dev.reshape(len(dev), -1) @ P.T, pose

    def shapes_for(self, params: np.ndarray, speaker: str) -> np.ndarray:
        """Common-frame shapes of motion parameters on one speaker's face.

        Parameters
        ----------
        params : numpy.ndarray
            ``(n, mode)`` motion parameters.
        speaker : str
            A speaker the space was fitted on (their mean shape carries the movement).

        Returns
        -------
        numpy.ndarray
            ``(n, landmark, 2)`` shapes in the common (unit-size) frame.

        Examples
        --------
        >>> import numpy as np
        >>> from dynmodel.face import MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"])
        >>> motion = MotionSpace(variance=0.95).fit(landmarks)
        >>> shapes = motion.shapes_for(np.zeros((1, motion.n_modes_)), "bbaf2n")
        >>> bool(np.allclose(shapes[0], motion.speaker_means_.sel(speaker="bbaf2n").values))
        True
        """
        C.check_fitted(self)
        base = self.speaker_means_.values[self._speaker_index([speaker])[0]]
        P = self.components_.values.reshape(self.n_modes_, -1)
        return (base.reshape(-1) + np.atleast_2d(params) @ P).reshape(-1, *base.shape)

    def transform(self, landmarks: xr.Dataset) -> xr.Dataset:
        """Motion parameters of every frame (``space="motion"``), with poses; speakers must be known.

        Parameters
        ----------
        landmarks : xarray.Dataset
            A landmarks dataset of speakers the space was fitted on.

        Returns
        -------
        xarray.Dataset
            A trajectories dataset (``trajectory (sequence, frame, mode)``) with the pose variables.

        Examples
        --------
        >>> from dynmodel.face import MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"])
        >>> motion = MotionSpace(variance=0.95).fit(landmarks)
        >>> trajectories = motion.transform(landmarks)
        >>> trajectories.attrs["space"], trajectories.sizes["sequence"]
        ('motion', 2)
        """
        C.check_fitted(self)
        C.check_landmarks_ds(landmarks)
        C.check_landmark_names(self.landmark_names_, landmarks)
        coords, ok = C.xy(landmarks), C.valid_mask(landmarks)
        speakers = [str(s) for s in landmarks[D.SPEAKER].values]
        self._speaker_index(speakers)
        params = np.full((*ok.shape, self.n_modes_), np.nan)
        pose = np.full((*ok.shape, 4), np.nan)
        for k, spk in enumerate(speakers):
            if ok[k].any():
                params[k, ok[k]], pose[k, ok[k]] = self._project(coords[k, ok[k]], spk)
        return C.to_trajectories(landmarks, params, ok, "motion", pose, C.provenance(self))

    def inverse_transform(self, trajectories: xr.Dataset, speaker: str | None = None) -> xr.Dataset:
        """Landmarks of motion parameters on each sequence's speaker (or on ``speaker`` for all).

        ``speaker`` puts every sequence's movement on one person's face (timing/motion transfer).
        The trajectories' poses place the shapes in the image; without poses they are at the
        origin with the mean training scale.

        Parameters
        ----------
        trajectories : xarray.Dataset
            A trajectories dataset in this motion space.
        speaker : str, optional
            Show every sequence on this speaker's face; default each sequence's own speaker.

        Returns
        -------
        xarray.Dataset
            A landmarks dataset.

        Examples
        --------
        >>> from dynmodel.face import MotionSpace
        >>> from dynmodel.landmarks.formats import load_grid_landmarks
        >>> landmarks = load_grid_landmarks(["lbbc2a", "bbaf2n"])
        >>> motion = MotionSpace(variance=0.95).fit(landmarks)
        >>> on_one_face = motion.inverse_transform(motion.transform(landmarks), speaker="lbbc2a")
        >>> on_one_face.landmarks.dims
        ('sequence', 'frame', 'landmark', 'axis')
        """
        C.check_fitted(self)
        params, ok, pose = C.trajectory_arrays(trajectories, self.n_modes_)
        speakers = [str(s) for s in trajectories[D.SPEAKER].values] if speaker is None else \
            [str(speaker)] * trajectories.sizes[D.SEQUENCE]
        self._speaker_index(speakers)
        if pose is None:
            pose = np.zeros((*ok.shape, 4))
            pose[..., 0] = self.mean_scale_
        shapes = np.full((*ok.shape, *self.mean_.shape), np.nan)
        for k, spk in enumerate(speakers):
            if ok[k].any():
                shapes[k, ok[k]] = apply_pose(self.shapes_for(params[k, ok[k]], spk), pose[k, ok[k]])
        return C.to_landmarks(trajectories, shapes, ok, self.landmark_names_, self.regions_,
                              self.scheme_ or "custom", C.provenance(self))
