"""The statistical model of dynamics: mean timing and amplitude and their principal modes.

On an ``aligned`` dataset (every sequence on the reference's frames, see
``data_schema/aligned.toml``) sequence ``k`` has

- **timing**: its time map ``h_k`` (source time at each reference frame), stored as its
  *log rate* ``l_k = log Δh_k`` (one value per reference interval) plus its start ``h_k(0)``.
  Any linear combination of log rates exponentiates to a positive rate, so every time map the
  model produces -- mean, mode curve, exaggeration -- is strictly increasing;
- **amplitude**: its trajectory ``x_k`` on the common time base.

**Re-centring (the reference is not privileged).** The mean timing is the mean log rate
``l̄`` (the reference counts as one sequence among K, with log rate 0), whose time map
``h̄ = h̄(0) + Σ exp l̄`` runs on the group's *mean* time base, of mean duration. Deviations
``l_k - l̄`` are exactly the log rates of ``h_k ∘ h̄⁻¹`` (each sequence relative to the mean time
map). Distances are measured in mean time: every reference frame is weighted by the length it
has on the mean time base (``exp l̄``, normalised to mean 1), so a stretch where the reference
happened to be slow gets no more weight than on the mean time base. Changing the reference
changes neither the deviations nor the weights (up to resampling), hence neither the modes nor
the scores (a test checks this).

**Mean speed.** The mean log rate is a geometric mean: a sequence that nearly freezes for a
few frames (a many-to-one stretch of a DTW path, kept strictly increasing with tiny steps) pulls
it down by a lot, and the mean timing would last much less than any sequence. The model's mean
timing is therefore the mean log rate *shape* played at the group's mean speed: a constant is
added so that the mean time map lasts the mean duration of the sequences (the principal modes
are unaffected: they are computed about the sample mean of the features). ``min_rate`` (a rate
in source frames per reference frame) additionally floors the rates the model sees, so that
near-frozen stretches do not dominate the timing modes; rates below it are kept as they are
when a sequence is manipulated, and ``inverse_transform`` is exact only for time maps whose
rates are all at or above it.

**Balance.** Timing and amplitude are in different units. Each block is scaled to unit total
variance and the joint PCA gives the timing block the share ``timing_weight`` of the total
(0.5: equal). The share each mode takes from timing is reported (``timing_share_``).

Examples
--------
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> aligned, _ = simulate_aligned(n_sequences=8, seed=2)
>>> model = DynamicsModel(n_modes=3).fit(aligned)
>>> model.n_modes_, model.transform(aligned).dims
(3, ('sequence', 'dynamics_mode'))
>>> full = DynamicsModel(n_modes=7).fit(aligned)
>>> back = full.inverse_transform(full.transform(aligned))
>>> bool(abs(back["time_map"] - aligned["time_map"]).max() < 1e-9)
True
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from .. import _dims as D
from .._validation import check_int, check_option, check_range, check_type
from ..datasets import frame_rate
from ..exceptions import NotFittedError
from ..io.models import provenance

__all__ = ["DynamicsModel", "NotFittedError", "PARTS"]


PARTS = ("both", "timing", "amplitude")

#: the coordinates of the ``feature`` dimension of ``components_``: which block, reference
#: frame and face mode each feature is
FEATURE_PART, FEATURE_REF_FRAME, FEATURE_MODE = "feature_part", "feature_ref_frame", "feature_mode"


def _check_part(part, name="part"):
    return check_option(name, part, PARTS)


def _log_rate(time_map: np.ndarray) -> np.ndarray:
    step = np.diff(time_map, axis=-1)
    if not (step > 0).all():
        raise ValueError("'time_map' must be strictly increasing along 'ref_frame' for every sequence.")
    return np.log(step)


def _frame_weights(interval_weights: np.ndarray) -> np.ndarray:
    """Trapezoid weights of the frames from the weights of the intervals, mean 1."""
    w = np.zeros(len(interval_weights) + 1)
    w[:-1] += 0.5 * interval_weights
    w[1:] += 0.5 * interval_weights
    return w / w.mean()


class DynamicsModel(BaseEstimator):
    """PCA of the timing and amplitude of sequences on a common time base.

    Parameters
    ----------
    n_modes : int, optional
        Number of modes to keep. By default as many as explain ``variance``.
    variance : float
        Fraction of the variance the kept modes must explain when ``n_modes`` is None.
    part : {"both", "timing", "amplitude"}
        What the modes describe: timing and amplitude jointly, or one of them.
    timing_weight : float
        In the joint model (``part="both"``), the share of the total variance given to timing
        (each block is first scaled to unit total variance); 0.5 weighs the two equally.
    min_rate : float, optional
        Floor on the rates (source frames per reference frame) the model sees; None: no floor.

    Attributes
    ----------
    mean_amplitude_ : xarray.DataArray (ref_frame, mode)
        Mean trajectory on the common time base.
    mean_log_rate_ : xarray.DataArray (ref_frame,)
        Mean log rate of the time maps (one per reference interval; the last is NaN).
    mean_time_map_ : xarray.DataArray (ref_frame,)
        The mean time map ``h̄``: time on the group's mean time base at each reference frame
        (it lasts the group's mean duration).
    mean_speed_change_ : float
        Log-rate constant added to the geometric mean log rate to give it the mean duration.
    components_ : xarray.DataArray (dynamics_mode, feature)
        Unit-norm modes in the model's feature space, timing block first. The ``feature``
        dimension is labelled: ``feature_part`` (``"log_rate"`` of the reference interval that
        starts at a frame, the ``"start"`` of the time map, or ``"amplitude"``),
        ``feature_ref_frame`` (the reference frame) and ``feature_mode`` (the face mode of an
        amplitude feature; 0 for timing features).
    feature_mean_ : xarray.DataArray (feature,)
        Sample mean of the features, about which the modes are computed.
    interval_weight_ : xarray.DataArray (ref_frame,)
        Weight of each reference interval (its length in mean time, mean 1; the last is NaN).
    frame_weight_ : xarray.DataArray (ref_frame,)
        Trapezoid weight of each reference frame in mean time (mean 1).
    mean_start_ : float
        Mean start of the time maps (source frame at reference frame 0).
    explained_variance_, explained_variance_ratio_ : xarray.DataArray (dynamics_mode,)
    timing_share_ : xarray.DataArray (dynamics_mode,)
        Fraction of each mode's (squared) loading that lies in timing.
    n_modes_, n_sequences_ : int
    block_scale_ : dict
        The factor that scales each block to unit total variance, times the balance.
    total_variance_ : dict
        Total variance of each block before scaling.
    fps_ : float
    reference_ : str
    sequences_ : list of str
        Frame rate, reference and sequences of the data the model was fitted on.

    References
    ----------
    Cootes, Edwards & Taylor (2001), Active appearance models (PCA of stacked, scaled blocks).

    Examples
    --------
    >>> from dynmodel.dynamics import DynamicsModel
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> model = DynamicsModel(variance=0.95).fit(aligned)
    >>> model.components_.dims[0], bool(model.explained_variance_ratio_.sum() >= 0.95)
    ('dynamics_mode', True)
    """

    def __init__(self, n_modes=None, variance=0.95, part="both", timing_weight=0.5, min_rate=None):
        self.n_modes = n_modes
        self.variance = variance
        self.part = part
        self.timing_weight = timing_weight
        self.min_rate = min_rate

    # -- scikit-learn contract (BaseEstimator gives get_params, set_params, repr, clone) -----
    def _check_fitted(self, what):
        check_is_fitted(self, msg=f"This DynamicsModel is not fitted yet: call 'fit' before '{what}'.")

    # -- validation ------------------------------------------------------------------------
    def _check_params(self, n_sequences):
        _check_part(self.part)
        if self.n_modes is not None:
            check_int("n_modes", self.n_modes, low=1)
        else:
            check_range("variance", self.variance, low=0, high=1, low_inclusive=False)
        check_range("timing_weight", self.timing_weight, low=0, high=1, low_inclusive=False, high_inclusive=False)
        if self.min_rate is not None:
            check_range("min_rate", self.min_rate, low=0, high=1, low_inclusive=False, high_inclusive=False)
        if n_sequences < 3:
            raise ValueError(f"'aligned' must have at least 3 sequences to model their variation, got {n_sequences}.")

    @staticmethod
    def _check_aligned(aligned, what="aligned"):
        check_type(what, aligned, xr.Dataset, "an xarray.Dataset ('aligned' kind)")
        for name in ("trajectory", "time_map"):
            if name not in aligned:
                raise ValueError(f"'{what}' has no variable '{name}'; expected an 'aligned' dataset (data_schema/aligned.toml).")
        x = aligned["trajectory"].transpose(D.SEQUENCE, D.REF_FRAME, D.MODE)
        h = aligned["time_map"].transpose(D.SEQUENCE, D.REF_FRAME)
        if x.sizes[D.REF_FRAME] < 3:
            raise ValueError(f"'{what}' must have at least 3 reference frames, got {x.sizes[D.REF_FRAME]}.")
        if not (np.isfinite(x.values).all() and np.isfinite(h.values).all()):
            raise ValueError(f"'{what}' has NaN or infinite values in 'trajectory' or 'time_map'.")
        return x.values.astype(float), h.values.astype(float)

    # -- features --------------------------------------------------------------------------
    def _seen_log_rate(self, h):
        """Log rates as the model sees them (floored at ``log(min_rate)`` when set)."""
        l = _log_rate(h)
        return l if self.min_rate is None else np.maximum(l, np.log(self.min_rate))

    def _blocks(self, x, h):
        """Weighted (not yet scaled) timing and amplitude deviations from the model's means."""
        l = self._seen_log_rate(h)
        timing = np.concatenate([(l - self._mean_log_rate) * self._sqrt_wi, (h[:, :1] - self._mean_start)], axis=1)
        amplitude = ((x - self._mean_amplitude) * self._sqrt_wf[None, :, None]).reshape(len(x), -1)
        return timing, amplitude

    def _features(self, x, h):
        timing, amplitude = self._blocks(x, h)
        parts = []
        if self.part in ("both", "timing"):
            parts.append(timing * self.block_scale_["timing"])
        if self.part in ("both", "amplitude"):
            parts.append(amplitude * self.block_scale_["amplitude"])
        return np.concatenate(parts, axis=1)

    def _split(self, features):
        """Feature rows -> (timing block or None, amplitude block or None), unscaled."""
        n_t = self._n_timing if self.part in ("both", "timing") else 0
        timing = amplitude = None
        if n_t:
            timing = features[:, :n_t] / self.block_scale_["timing"]
        if self.part in ("both", "amplitude"):
            amplitude = features[:, n_t:] / self.block_scale_["amplitude"]
        return timing, amplitude

    def _physical(self, features):
        """Feature rows -> (time maps (n, R), trajectories (n, R, M)) with the means added."""
        timing, amplitude = self._split(features)
        n = len(features)
        R, M = self._mean_amplitude.shape
        h = x = None
        if timing is not None:
            l = timing[:, :-1] / self._sqrt_wi + self._mean_log_rate
            start = timing[:, -1:] + self._mean_start
            h = np.concatenate([start, start + np.cumsum(np.exp(l), axis=1)], axis=1)
        if amplitude is not None:
            x = amplitude.reshape(n, R, M) / self._sqrt_wf[None, :, None] + self._mean_amplitude
        return h, x

    # -- fit / transform -------------------------------------------------------------------
    def fit(self, aligned, y=None):
        """Learn the mean dynamics and the modes from an ``aligned`` dataset.

        Parameters
        ----------
        aligned : xarray.Dataset
            An ``aligned`` dataset (time maps and trajectories on a common time base).
        y : None
            Ignored (scikit-learn's contract).

        Returns
        -------
        DynamicsModel
            ``self``, fitted.

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> model = DynamicsModel(variance=0.95).fit(aligned)
        >>> model.n_sequences_, model.n_modes_ >= 1
        (6, True)
        """
        x, h = self._check_aligned(aligned)
        self._check_params(len(x))
        l = self._seen_log_rate(h)
        geometric = l.mean(0)
        durations = h[:, -1] - h[:, 0]
        self.mean_speed_change_ = float(np.log(durations.mean() / np.exp(geometric).sum()))
        self._mean_log_rate = geometric + self.mean_speed_change_
        self.mean_start_ = self._mean_start = float(h[:, 0].mean())
        wi = np.exp(geometric)
        wi = wi / wi.mean()
        self._sqrt_wi = np.sqrt(wi)
        self._sqrt_wf = np.sqrt(_frame_weights(wi))
        self._mean_amplitude = x.mean(0)
        self.block_scale_ = {"timing": 1.0, "amplitude": 1.0}
        timing, amplitude = self._blocks(x, h)
        self._n_timing = timing.shape[1]
        timing, amplitude = timing - timing.mean(0), amplitude - amplitude.mean(0)
        total = {"timing": float((timing ** 2).sum() / (len(x) - 1)),
                 "amplitude": float((amplitude ** 2).sum() / (len(x) - 1))}
        share = {"both": {"timing": self.timing_weight, "amplitude": 1 - self.timing_weight},
                 "timing": {"timing": 1.0, "amplitude": 0.0},
                 "amplitude": {"timing": 0.0, "amplitude": 1.0}}[self.part]
        for block in ("timing", "amplitude"):
            if share[block] > 0 and total[block] <= 1e-24:
                raise ValueError(
                    f"the {block} of the sequences does not vary (all sequences are the same), so it "
                    f"has no modes; fit part={'amplitude' if block == 'timing' else 'timing'!r} instead."
                )
            self.block_scale_[block] = float(np.sqrt(share[block] / total[block])) if share[block] > 0 else 0.0
        self.total_variance_ = total
        features = self._features(x, h)
        self._feature_mean = features.mean(0)
        _, s, vt = np.linalg.svd(features - self._feature_mean, full_matrices=False)
        ev = s ** 2 / (len(x) - 1)
        rank = int((ev > ev[0] * 1e-20).sum()) if ev[0] > 0 else 0
        ev, vt = ev[:rank], vt[:rank]
        # a sign convention: the largest loading of each mode is positive (reproducible signs)
        signs = np.sign(vt[np.arange(rank), np.abs(vt).argmax(1)])
        vt = vt * signs[:, None]
        ratio = ev / ev.sum()
        if self.n_modes is not None:
            q = min(int(self.n_modes), rank)
        else:
            q = int(np.searchsorted(np.cumsum(ratio), self.variance - 1e-12) + 1)
            q = min(q, rank)
        modes = np.arange(1, q + 1)
        self.n_modes_ = q
        self.n_sequences_ = len(x)
        feature = self._feature_coords(x.shape[1], aligned[D.MODE].values)
        self.components_ = xr.DataArray(vt[:q], dims=(D.DYNAMICS_MODE, "feature"),
                                        coords={D.DYNAMICS_MODE: modes, **feature})
        self.feature_mean_ = xr.DataArray(self._feature_mean, dims="feature", coords=feature)
        self.explained_variance_ = xr.DataArray(ev[:q], dims=D.DYNAMICS_MODE, coords={D.DYNAMICS_MODE: modes})
        self.explained_variance_ratio_ = xr.DataArray(ratio[:q], dims=D.DYNAMICS_MODE, coords={D.DYNAMICS_MODE: modes})
        n_t = self._n_timing if self.part in ("both", "timing") else 0
        self.timing_share_ = xr.DataArray(np.clip((vt[:q, :n_t] ** 2).sum(1), 0.0, 1.0), dims=D.DYNAMICS_MODE,
                                          coords={D.DYNAMICS_MODE: modes})
        coords = {D.MODE: aligned[D.MODE].values}
        if D.TIME in aligned.coords:
            coords[D.TIME] = (D.REF_FRAME, aligned[D.TIME].values)
        self._coords = coords
        self._n_ref, self._n_face_modes = x.shape[1], x.shape[2]
        self.mean_amplitude_ = xr.DataArray(self._mean_amplitude, dims=(D.REF_FRAME, D.MODE), coords=coords)
        self.mean_log_rate_ = xr.DataArray(np.append(self._mean_log_rate, np.nan), dims=D.REF_FRAME,
                                           coords={k: v for k, v in coords.items() if k != D.MODE})
        h_mean = self._mean_start + np.concatenate([[0.0], np.cumsum(np.exp(self._mean_log_rate))])
        self.mean_time_map_ = self.mean_log_rate_.copy(data=h_mean)
        self.interval_weight_ = self.mean_log_rate_.copy(data=np.append(wi, np.nan))
        self.frame_weight_ = self.mean_log_rate_.copy(data=_frame_weights(wi))
        self.fps_ = frame_rate(aligned)
        self.reference_ = str(aligned.attrs.get("reference", ""))
        self.sequences_ = [str(s) for s in aligned[D.SEQUENCE].values]
        self._restore_cache()
        return self

    def _feature_coords(self, n_ref, face_modes):
        """Coordinates of the ``feature`` dimension: block, reference frame and face mode of each."""
        part, ref, mode = [], [], []
        if self.part in ("both", "timing"):
            part += ["log_rate"] * (n_ref - 1) + ["start"]
            ref += list(range(n_ref - 1)) + [0]
            mode += [0] * n_ref
        if self.part in ("both", "amplitude"):
            part += ["amplitude"] * (n_ref * len(face_modes))
            ref += list(np.repeat(np.arange(n_ref), len(face_modes)))
            mode += list(np.tile(np.asarray(face_modes, dtype=np.int64), n_ref))
        return {FEATURE_PART: ("feature", np.array(part, dtype=str)),
                FEATURE_REF_FRAME: ("feature", np.array(ref, dtype=np.int64)),
                FEATURE_MODE: ("feature", np.array(mode, dtype=np.int64))}

    def _restore_cache(self):
        """The private arrays the kernels use, derived from the fitted attributes (after fit or load)."""
        self._mean_amplitude = np.asarray(self.mean_amplitude_.values, dtype=float)
        self._mean_log_rate = np.asarray(self.mean_log_rate_.values[:-1], dtype=float)
        self._mean_start = float(self.mean_start_)
        self._sqrt_wi = np.sqrt(np.asarray(self.interval_weight_.values[:-1], dtype=float))
        self._sqrt_wf = np.sqrt(np.asarray(self.frame_weight_.values, dtype=float))
        self._feature_mean = np.asarray(self.feature_mean_.values, dtype=float)
        self._n_ref, self._n_face_modes = self._mean_amplitude.shape
        self._n_timing = self._n_ref
        coords = {D.MODE: self.mean_amplitude_[D.MODE].values}
        if D.TIME in self.mean_amplitude_.coords:
            coords[D.TIME] = (D.REF_FRAME, self.mean_amplitude_[D.TIME].values)
        self._coords = coords

    def _check_same_base(self, aligned):
        x, h = self._check_aligned(aligned)
        if x.shape[1:] != (self._n_ref, self._n_face_modes) or not np.array_equal(aligned[D.MODE].values, self._coords[D.MODE]):
            raise ValueError(
                f"feature coordinates differ from those seen in fit: the model was fitted on "
                f"{self._n_ref} reference frames and modes {self._coords[D.MODE].tolist()}, got "
                f"{x.shape[1]} reference frames and modes {aligned[D.MODE].values.tolist()}."
            )
        return x, h

    def transform(self, aligned):
        """Scores of every sequence on the kept modes, ``(sequence, dynamics_mode)``.

        Parameters
        ----------
        aligned : xarray.Dataset
            An ``aligned`` dataset on the model's common time base.

        Returns
        -------
        xarray.DataArray
            ``score`` over ``(sequence, dynamics_mode)``.

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> model = DynamicsModel(variance=0.95).fit(aligned)
        >>> model.transform(aligned).dims
        ('sequence', 'dynamics_mode')
        """
        self._check_fitted("transform")
        x, h = self._check_same_base(aligned)
        scores = (self._features(x, h) - self._feature_mean) @ self.components_.values.T
        return xr.DataArray(scores, dims=(D.SEQUENCE, D.DYNAMICS_MODE), name="score",
                            coords={D.SEQUENCE: aligned[D.SEQUENCE].values,
                                    D.DYNAMICS_MODE: self.components_[D.DYNAMICS_MODE].values},
                            attrs={"description": "score of each sequence on each mode of dynamics",
                                   **provenance(self)})

    def fit_transform(self, aligned, y=None):
        """Fit the model and return the scores of the sequences it was fitted on.

        Parameters
        ----------
        aligned : xarray.Dataset
            An ``aligned`` dataset.
        y : None
            Ignored (scikit-learn's contract).

        Returns
        -------
        xarray.DataArray
            ``score`` over ``(sequence, dynamics_mode)``.

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> scores = DynamicsModel(n_modes=2).fit_transform(aligned)
        >>> dict(scores.sizes)
        {'sequence': 6, 'dynamics_mode': 2}
        """
        return self.fit(aligned).transform(aligned)

    def residual(self, aligned):
        """Squared norm of what the kept modes do not explain, per sequence (model units).

        Parameters
        ----------
        aligned : xarray.Dataset
            An ``aligned`` dataset on the model's common time base.

        Returns
        -------
        xarray.DataArray
            ``residual`` over ``sequence`` (0 when the modes explain a sequence fully).

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> model = DynamicsModel(variance=0.95).fit(aligned)
        >>> bool((model.residual(aligned) >= 0).all())
        True
        """
        self._check_fitted("residual")
        x, h = self._check_same_base(aligned)
        f = self._features(x, h) - self._feature_mean
        z = f @ self.components_.values.T
        r = f - z @ self.components_.values
        return xr.DataArray((r ** 2).sum(1), dims=D.SEQUENCE, coords={D.SEQUENCE: aligned[D.SEQUENCE].values},
                            name="residual", attrs={"description": "squared norm of what the kept modes do not explain",
                                                    **provenance(self)})

    def inverse_transform(self, scores):
        """Time maps and/or trajectories on the common time base from scores.

        Parameters
        ----------
        scores : xarray.DataArray (..., dynamics_mode)
            Any leading dims (e.g. ``sequence``) are kept.

        Returns
        -------
        xarray.Dataset
            ``time_map (..., ref_frame)`` when the model describes timing and
            ``trajectory (..., ref_frame, mode)`` when it describes amplitude.

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> model = DynamicsModel(variance=0.95).fit(aligned)
        >>> back = model.inverse_transform(model.transform(aligned))
        >>> sorted(back.data_vars)
        ['time_map', 'trajectory']
        """
        self._check_fitted("inverse_transform")
        if not isinstance(scores, xr.DataArray) or D.DYNAMICS_MODE not in scores.dims:
            raise TypeError(f"'scores' must be an xarray.DataArray with a '{D.DYNAMICS_MODE}' dimension.")
        if scores.sizes[D.DYNAMICS_MODE] != self.n_modes_:
            raise ValueError(f"'scores' has {scores.sizes[D.DYNAMICS_MODE]} modes, the model keeps {self.n_modes_}.")
        scores = scores.transpose(..., D.DYNAMICS_MODE)
        lead = scores.dims[:-1]
        z = scores.values.reshape(-1, self.n_modes_)
        h, x = self._physical(z @ self.components_.values + self._feature_mean)
        shape = tuple(scores.sizes[d] for d in lead)
        coords = {k: v for k, v in scores.coords.items() if D.DYNAMICS_MODE not in v.dims}
        coords.update(self._coords)
        out = xr.Dataset(coords=coords, attrs=provenance(self))
        if h is not None:
            out["time_map"] = ((*lead, D.REF_FRAME), h.reshape(*shape, -1))
        if x is not None:
            out["trajectory"] = ((*lead, D.REF_FRAME, D.MODE), x.reshape(*shape, *x.shape[1:]))
        return out

    def mode_curves(self, sd=(-2.0, 2.0), modes=None):
        """Dynamics at ``sd`` standard deviations along each mode (the mean dynamics at 0).

        The curves are drawn about the model's mean dynamics (at the group's mean speed, see
        the module notes), so at 0 SD they are ``mean_time_map_`` and ``mean_amplitude_``.

        Parameters
        ----------
        sd : float or sequence of float
            Positions along each mode, in standard deviations of its scores.
        modes : int or sequence of int, optional
            The modes to draw (numbered from 1); by default every kept mode.

        Returns
        -------
        xarray.Dataset
            Dims ``(dynamics_mode, sd, ref_frame[, mode])`` holding ``time_map`` and/or
            ``trajectory`` (as the model describes timing, amplitude or both), for display.

        Examples
        --------
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> model = DynamicsModel(n_modes=2).fit(simulate_aligned(n_sequences=6, seed=1)[0])
        >>> dict(model.mode_curves(sd=[-2, 0, 2], modes=1)["time_map"].sizes)
        {'dynamics_mode': 1, 'sd': 3, 'ref_frame': 49}
        """
        self._check_fitted("mode_curves")
        sd = np.atleast_1d(np.asarray(sd, dtype=float))
        modes = self.components_[D.DYNAMICS_MODE].values if modes is None else np.atleast_1d(modes)
        for m in np.asarray(modes).tolist():
            check_option("modes", m, self.components_[D.DYNAMICS_MODE].values.tolist())
        z = np.zeros((len(modes), len(sd), self.n_modes_))
        for i, m in enumerate(modes):
            z[i, :, m - 1] = sd * np.sqrt(float(self.explained_variance_.sel({D.DYNAMICS_MODE: m})))
        h, x = self._physical(z.reshape(-1, self.n_modes_) @ self.components_.values)
        out = xr.Dataset(coords={D.DYNAMICS_MODE: modes, "sd": sd, **self._coords}, attrs=provenance(self))
        if h is not None:
            out["time_map"] = ((D.DYNAMICS_MODE, "sd", D.REF_FRAME), h.reshape(len(modes), len(sd), -1))
        if x is not None:
            out["trajectory"] = ((D.DYNAMICS_MODE, "sd", D.REF_FRAME, D.MODE), x.reshape(len(modes), len(sd), *x.shape[1:]))
        return out

    # -- summary ---------------------------------------------------------------------------
    def modes_table(self):
        """One row per kept mode: variance explained, cumulative, timing share (plain words).

        Returns
        -------
        pandas.DataFrame
            Indexed by mode; columns in percent.

        Examples
        --------
        >>> from dynmodel.dynamics import DynamicsModel
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> model = DynamicsModel(variance=0.95).fit(aligned)
        >>> list(model.modes_table().columns)
        ['variance explained (%)', 'cumulative (%)', 'share from timing (%)']
        """
        import pandas as pd

        self._check_fitted("modes_table")
        ratio = self.explained_variance_ratio_.values
        return pd.DataFrame({"mode": self.components_[D.DYNAMICS_MODE].values,
                             "variance explained (%)": 100 * ratio,
                             "cumulative (%)": 100 * np.cumsum(ratio),
                             "share from timing (%)": 100 * self.timing_share_.values}).set_index("mode")

    def provenance(self):
        """Attributes naming this model, its hyperparameters and the dynmodel version.

        Returns
        -------
        dict
            As :func:`dynmodel.io.models.provenance`; every output of the model carries them.

        Examples
        --------
        >>> DynamicsModel(n_modes=2).provenance()["model"]
        "DynamicsModel(min_rate=None, n_modes=2, part='both', timing_weight=0.5, variance=0.95)"
        """
        return provenance(self)
