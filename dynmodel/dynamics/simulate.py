"""Seeded populations of aligned sequences with known timing and amplitude: ground truth.

Every sequence says the same content (a smooth multivariate movement of "content time"
``u`` in ``[0, 1]``) at its own pace and with its own amplitude:

- timing: the log rate of sequence ``k`` is ``λ_k(u) = speed_k + Σ_j b_kj σ_j cos(π j u)``;
  its source time is ``w_k(u) ∝ ∫ exp λ_k`` scaled to end at its last frame;
- amplitude: ``x_k(u) = base(u) + Σ_j a_kj τ_j ψ_j(u)`` with fixed smooth patterns ``ψ_j``;
- frames: ``trajectory_k(f) = x_k(w_k⁻¹(f)) + noise``.

The sequences are put on the time base of one of them (the reference) with the true time maps
``h_k = w_k ∘ w_ref⁻¹`` and resampled there, which gives an ``aligned`` dataset exactly as
:mod:`dynmodel.alignment` would, plus the original ``trajectories``. The coefficients ``b`` and
``a`` are standard normal, so the population is homogeneous; ``plant`` makes one sequence
atypical by adding ``size`` standard deviations to each of its timing or amplitude
coefficients. ``contamination`` does the same to each sequence independently with a given
probability: the sequences are then still independent draws from one distribution (a
homogeneous, heavy-tailed population, a mixture), and with exactly one contaminated sequence
the population is distributed as with ``plant`` at a random index. That is why no typicality
test can both find a planted outlier and keep its family-wise rate under every heavy-tailed
population (:mod:`dynmodel.dynamics.typicality`, item 19).

Examples
--------
>>> from dynmodel import schema
>>> aligned, trajectories = simulate_aligned(n_sequences=5, seed=1)
>>> _ = schema.validate(aligned, "aligned")
>>> dict(aligned.sizes)
{'sequence': 5, 'ref_frame': 49, 'mode': 3, 'frame': 57}
>>> aligned.attrs["reference"]
's1'
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_option
from ..datasets import trajectories_dataset

__all__ = ["simulate_aligned"]

_FINE = 4001


def _patterns(rng, n_modes, n_patterns, grid):
    """Fixed smooth amplitude patterns (pattern, u, mode): a few bumps each."""
    out = np.zeros((n_patterns, len(grid), n_modes))
    for j in range(n_patterns):
        for m in range(n_modes):
            c = rng.uniform(0.1, 0.9, 2)
            w = rng.uniform(0.06, 0.15, 2)
            h = rng.normal(size=2)
            out[j, :, m] = (h[:, None] * np.exp(-0.5 * ((grid[None] - c[:, None]) / w[:, None]) ** 2)).sum(0)
        out[j] /= np.sqrt((out[j] ** 2).mean()) + 1e-12
    return out


def _template_content(template, n_modes, grid):
    """A real trajectory as the shared content (u, mode): resampled on ``grid``, unit RMS."""
    t = np.asarray(template, dtype=float)
    if t.ndim != 2 or t.shape[0] < 4 or t.shape[1] < n_modes:
        raise ValueError(f"'template' must be a (frame, mode) array with at least 4 frames and n_modes = "
                         f"{n_modes} modes, got shape {t.shape}.")
    t = t[:, :n_modes]
    if not np.isfinite(t).all():
        raise ValueError("'template' has NaN or infinite frames: fill them first (dm.interpolate_gaps on the "
                         "landmarks, or drop the frames).")
    u = np.linspace(0.0, 1.0, len(t))
    out = np.stack([np.interp(grid, u, t[:, m]) for m in range(n_modes)], axis=1)
    out -= out.mean(0)
    rms = np.sqrt((out ** 2).mean(0))
    if np.any(rms <= 1e-12):
        raise ValueError("'template' has a constant mode: it carries no movement to time.")
    return out / rms


def _distance_sums(points):
    return np.sqrt(((points[:, None] - points[None]) ** 2).sum(-1)).sum(1)


def simulate_aligned(n_sequences: int = 11, n_frames: int = 50, n_modes: int = 3,
                     timing_modes: int = 3, amplitude_modes: int = 3, timing_sd: float = 0.25,
                     speed_sd: float = 0.1, amplitude_sd: float = 0.3, noise: float = 0.02,
                     reference: int = 0, plant: tuple | None = None, fps: float = 25.0,
                     seed: int = 0, tails: float | None = None,
                     template: np.ndarray | None = None,
                     contamination: tuple | None = None) -> tuple[xr.Dataset, xr.Dataset]:
    """Simulate a homogeneous population (optionally one planted outlier) on a common time base.

    Parameters
    ----------
    n_sequences, n_frames, n_modes : int
        Number of sequences, typical length in frames, face-space modes of the trajectories.
    timing_modes, amplitude_modes : int
        Number of random timing (cosine) and amplitude (pattern) coefficients per sequence.
    timing_sd, speed_sd, amplitude_sd, noise : float
        Standard deviation of the first timing coefficient's log-rate effect (the ``j``-th has
        ``timing_sd / j``), of the overall log speed, of the first amplitude pattern
        (the ``j``-th has ``amplitude_sd / j``) and of white noise on every frame.
    reference : int
        Index of the sequence whose frames are the common time base.
    plant : (int, {"timing", "amplitude"}, float), optional
        Make sequence ``index`` atypical: add ``size`` standard deviations to each of its
        coefficients of that part.
    fps : float
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    tails : float, optional
        Draw the speakers' timing, speed and amplitude coefficients from Student's t with this
        many degrees of freedom (> 2), scaled to unit variance: a heavy-tailed population (real
        speakers are not Gaussian). Default: standard normal.
    template : ndarray (frame, mode), optional
        A real trajectory to say instead of the synthetic content: its first ``n_modes``
        columns, resampled on content time, each centred and scaled to unit RMS (as the
        synthetic content is), are the content every sequence shares (e.g. a GRID clip in face
        space). The amplitude patterns stay synthetic. Default: synthetic bumps.
    contamination : (float, {"timing", "amplitude"}, float), optional
        ``(rate, part, size)``: each sequence independently, with probability ``rate``, gets
        what ``plant=(k, part, size)`` gives sequence ``k``. The population stays homogeneous
        (independent draws from one mixture distribution); ``attrs["contaminated"]`` names the
        sequences that were contaminated. Cannot be combined with ``plant``.

    Returns
    -------
    aligned : xarray.Dataset
        An ``aligned`` dataset (true time maps, trajectories resampled on the reference's frames).
        ``attrs["coefficient_norm"]``: each sequence's true distance from the population centre,
        the norm of its timing, speed and amplitude coefficients in SD units (the ground truth a
        typicality test tries to recover); ``attrs["true_medoid"]``: the sequence whose
        coefficients have the smallest sum of distances to the others' (the medoid an alignment
        would pick if it saw the truth).
    trajectories : xarray.Dataset
        The original ``trajectories`` dataset of the same sequences.

    Examples
    --------
    >>> aligned, trajectories = simulate_aligned(n_sequences=5, n_frames=20, seed=1)
    >>> aligned.sizes["sequence"], aligned.attrs["reference"], trajectories.attrs["space"]
    (5, 's1', 'synthetic')

    Each of 30 sequences contaminated with probability 1/30 by a 5 SD timing shift:

    >>> aligned, _ = simulate_aligned(n_sequences=30, n_frames=20, seed=0, contamination=(1 / 30, "timing", 5.0))
    >>> aligned.attrs["contaminated"]
    's21'
    """
    if not isinstance(n_sequences, int | np.integer) or n_sequences < 2:
        raise ValueError(f"'n_sequences' must be an integer of at least 2, got {n_sequences!r}.")
    if not 0 <= reference < n_sequences:
        raise ValueError(f"'reference' must be in [0, {n_sequences - 1}], got {reference!r}.")
    rng = np.random.default_rng(seed)
    grid = np.linspace(0.0, 1.0, _FINE)
    patterns = _patterns(rng, n_modes, amplitude_modes, grid)
    base = _patterns(rng, n_modes, 1, grid)[0]
    if template is not None:
        base = _template_content(template, n_modes, grid)
    cosines = np.array([np.cos(np.pi * (j + 1) * grid) for j in range(timing_modes)])
    t_sd = timing_sd / np.arange(1, timing_modes + 1)
    a_sd = amplitude_sd / np.arange(1, amplitude_modes + 1)
    names = [f"s{k + 1}" for k in range(n_sequences)]
    warps, contents, frames, norms, coefficients_all = [], [], {}, [], []
    if tails is not None and not (isinstance(tails, int | float) and tails > 2):
        raise ValueError(f"Invalid value for 'tails': allowed are None or a number > 2, got {tails!r}.")
    contaminated = np.zeros(n_sequences, dtype=bool)
    if contamination is not None:
        if plant is not None:
            raise ValueError("Give 'plant' (one atypical sequence) or 'contamination' (each sequence atypical "
                             "with a probability), not both.")
        if not (isinstance(contamination, tuple | list) and len(contamination) == 3
                and isinstance(contamination[0], int | float) and 0 <= contamination[0] <= 1):
            raise ValueError("'contamination' must be (rate, part, size) with rate in [0, 1], e.g. "
                             f"(1 / n_sequences, 'timing', 5.0); got {contamination!r}.")
        check_option("contamination[1]", contamination[1], ("timing", "amplitude"))
        contaminated = rng.random(n_sequences) < contamination[0]

    def coefficients(size):
        if tails is None:
            return rng.normal(size=size)
        return rng.standard_t(tails, size=size) * np.sqrt((tails - 2) / tails)

    for k in range(n_sequences):
        b = coefficients(timing_modes)
        a = coefficients(amplitude_modes)
        z_speed = float(coefficients(1)[0])
        speed = speed_sd * z_speed
        shift = plant if plant is not None and plant[0] == k else None
        if contaminated[k]:
            shift = (k, contamination[1], float(contamination[2]))
        if shift is not None:
            if shift[1] == "timing":
                b = b + shift[2] * np.sign(b + 1e-12)
            elif shift[1] == "amplitude":
                a = a + shift[2] * np.sign(a + 1e-12)
            else:
                check_option("plant[1]", shift[1], ("timing", "amplitude"))
        norms.append(float(np.sqrt(b @ b + a @ a + z_speed ** 2)))
        coefficients_all.append(np.concatenate([b, [z_speed], a]))
        log_rate = (b * t_sd) @ cosines
        n_k = max(8, int(round(n_frames * np.exp(speed))))
        w = np.concatenate([[0.0], np.cumsum(0.5 * (np.exp(log_rate[1:]) + np.exp(log_rate[:-1])))])
        w *= (n_k - 1) / w[-1]
        x = base + np.tensordot(a * a_sd, patterns, axes=1)
        u_of_frame = np.interp(np.arange(n_k, dtype=float), w, grid)
        traj = np.stack([np.interp(u_of_frame, grid, x[:, m]) for m in range(n_modes)], axis=1)
        frames[names[k]] = traj + noise * rng.normal(size=traj.shape)
        warps.append(w)
        contents.append(x)
    trajectories = trajectories_dataset(frames, fps=fps, space="synthetic",
                                        attrs={"generator": "dynmodel.dynamics.simulate", "seed": int(seed)})
    w_ref = warps[reference]
    n_ref = int(trajectories[D.N_FRAMES].values[reference])
    u_ref = np.interp(np.arange(n_ref, dtype=float), w_ref, grid)
    time_map = np.stack([np.interp(u_ref, grid, w) for w in warps])
    time_map[reference] = np.arange(n_ref, dtype=float)
    aligned_traj = np.empty((n_sequences, n_ref, n_modes))
    for k, name in enumerate(names):
        f = frames[name]
        aligned_traj[k] = np.stack([np.interp(time_map[k], np.arange(len(f)), f[:, m]) for m in range(n_modes)], 1)
    aligned = xr.Dataset(
        {
            "trajectory": ((D.SEQUENCE, D.REF_FRAME, D.MODE), aligned_traj),
            "time_map": ((D.SEQUENCE, D.REF_FRAME), time_map),
            "path": ((D.SEQUENCE,), np.array([f"{n} → {names[reference]}" if n != names[reference] else n for n in names])),
            "cost": ((D.SEQUENCE,), np.zeros(n_sequences)),
            "frozen_fraction": ((D.SEQUENCE,), np.zeros(n_sequences)),
            D.N_FRAMES: ((D.SEQUENCE,), trajectories[D.N_FRAMES].values.astype(np.int64)),
            "source_trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), trajectories["trajectory"].values),
        },
        coords={
            D.SEQUENCE: (D.SEQUENCE, np.array(names)),
            D.SPEAKER: (D.SEQUENCE, np.array(names)),
            D.UTTERANCE: (D.SEQUENCE, np.array(["same content"] * n_sequences)),
            D.SOURCE: (D.SEQUENCE, np.array([f"{n}.mpg" for n in names])),
            D.TIME: (D.REF_FRAME, np.arange(n_ref) / float(fps)),
            D.MODE: (D.MODE, np.arange(1, n_modes + 1)),
        },
        attrs={"fps": float(fps), "reference": names[reference], "space": "synthetic",
               "method": "true time maps (dynmodel.dynamics.simulate)", "seed": int(seed),
               "planted": "" if plant is None else f"{names[plant[0]]} {plant[1]} +{plant[2]:g} SD",
               "population": ("gaussian" if tails is None else f"t (df={tails:g})") + (
                   "" if contamination is None else
                   f", contaminated (rate {contamination[0]:g}, {contamination[1]} +{contamination[2]:g} SD)"),
               "contaminated": ",".join(np.array(names)[contaminated]),
               "content": "synthetic" if template is None else "template",
               "coefficient_norm": np.array(norms),
               "true_medoid": names[int(np.argmin(_distance_sums(np.array(coefficients_all))))],
               "dynmodel_version": __version__},
    )
    return aligned, trajectories
