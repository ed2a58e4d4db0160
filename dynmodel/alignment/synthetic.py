"""Families of synthetic trajectories with known time warps: ground truth for alignment.

Every member of a family is the same underlying movement (a smooth multivariate "base"
signal, a few bumps per mode, like the opening and closing of a mouth) played at its own pace
and with its own amplitude:

``x_k(t) = gain_k · base(φ_k(t / (N_k - 1))) + offset_k + drift_k · t / (N_k - 1) + noise``

where ``φ_k`` is a random smooth strictly increasing map of ``[0, 1]`` onto itself (the true
warp), ``N_k`` the member's length, and ``gain_k``, ``offset_k``, ``drift_k`` per-mode amplitude
differences. The base is evaluated in closed form at every member's warped times, so the true
time map between any two members is known exactly (up to the fine grid used to invert ``φ``,
1e-4 frames). The gains of a family lie on a continuum (members sorted by gain differ little
from their neighbours and much from the far end), the case the paper's graph-based DTW is for.

Examples
--------
>>> fam = synthetic_family(n_sequences=4, n_frames=40, seed=1)
>>> dict(fam.trajectories.sizes)
{'sequence': 4, 'frame': 38, 'mode': 3}
>>> h = fam.true_time_map("s1", "s2")     # s2's source time at every frame of s1
>>> len(h) == int(fam.trajectories.n_frames.sel(sequence="s1"))
True
>>> bool(np.all(np.diff(h) > 0))
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .. import _dims as D
from .._validation import check_name
from ..datasets import trajectories_dataset

__all__ = ["SyntheticFamily", "synthetic_family"]

_FINE = 4001  # grid on [0, 1] on which the warps are tabulated and inverted


@dataclass
class SyntheticFamily:
    """A synthetic family of trajectories and its ground truth.

    Attributes
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset (``data_schema/trajectories.toml``), sequences ``s1``..``sn``.
    base_time : dict of str to ndarray
        For each sequence, the base time in ``[0, 1]`` of each of its frames (the true warp).
    gain, offset, drift : dict of str to ndarray (mode,)
        Each sequence's amplitude parameters.
    seed : int
    """

    trajectories: xr.Dataset
    base_time: dict
    gain: dict
    offset: dict
    drift: dict
    seed: int
    _grid: np.ndarray = field(repr=False, default=None)
    _warps: dict = field(repr=False, default=None)

    @property
    def names(self) -> list[str]:
        return [str(n) for n in self.trajectories[D.SEQUENCE].values]

    def true_time_map(self, reference: str, source: str) -> np.ndarray:
        """Source time (fractional frame of ``source``) at every frame of ``reference``.

        Both sequences show the base movement at base time ``u``: the reference at its frame
        ``j`` with ``u = φ_ref(j / (N_ref - 1))``, the source at the frame ``t`` where
        ``φ_src(t / (N_src - 1)) = u``.
        """
        for what, name in (("reference", reference), ("source", source)):
            check_name(what, name, self.names)
        u = self.base_time[reference]
        v = np.interp(u, self._warps[source], self._grid)
        return v * (len(self.base_time[source]) - 1)


def _random_warp(rng: np.random.Generator, strength: float, grid: np.ndarray) -> np.ndarray:
    """A smooth strictly increasing map of [0, 1] onto itself, tabulated on ``grid``."""
    log_rate = np.zeros_like(grid)
    for k in range(1, 4):
        log_rate += strength / k * rng.normal() * np.sin(np.pi * k * grid + rng.uniform(0, 2 * np.pi))
    rate = np.exp(log_rate)
    cum = np.concatenate([[0.0], np.cumsum((rate[1:] + rate[:-1]) / 2 * np.diff(grid))])
    return cum / cum[-1]


def _base_parameters(rng: np.random.Generator, n_modes: int, n_bumps: int) -> tuple:
    centres = np.sort(rng.uniform(0.08, 0.92, size=(n_modes, n_bumps)), axis=1)
    widths = rng.uniform(0.03, 0.07, size=(n_modes, n_bumps))
    heights = rng.uniform(0.5, 1.5, size=(n_modes, n_bumps)) * rng.choice([-1.0, 1.0], size=(n_modes, n_bumps))
    return centres, widths, heights


def _base(u: np.ndarray, centres, widths, heights) -> np.ndarray:
    z = (u[:, None, None] - centres[None]) / widths[None]
    return (heights[None] * np.exp(-0.5 * z**2)).sum(axis=2)  # (frame, mode)


def synthetic_family(
    n_sequences: int = 8,
    n_frames: int = 60,
    n_modes: int = 3,
    n_bumps: int = 5,
    length_spread: float = 0.2,
    warp_strength: float = 0.6,
    gain_spread: float = 0.6,
    offset_spread: float = 0.3,
    drift: float = 0.3,
    noise: float = 0.02,
    fps: float = 25.0,
    seed: int = 0,
) -> SyntheticFamily:
    """Generate a seeded family of warped, rescaled copies of one multivariate movement.

    Parameters
    ----------
    n_sequences : int
        Number of members (at least 2).
    n_frames : int
        Typical length; member ``k`` has ``round(n_frames · exp(length_spread · z_k))`` frames,
        ``z_k`` standard normal (at least 8).
    n_modes, n_bumps : int
        Dimensions of the trajectory and number of bumps per dimension of the base movement.
    length_spread, warp_strength : float
        Spread of the lengths (log scale) and of the local rate of the warp (log scale).
    gain_spread : float
        Gains are ``exp(gain_spread · c)`` with ``c`` evenly spaced on ``[-1, 1]`` over the
        members (shuffled), times a per-mode factor ``exp(0.1 · normal)``.
    offset_spread, drift, noise : float
        Standard deviations of the per-mode offsets, the per-mode linear drifts over the
        sequence, and white noise (relative to a base of amplitude about 1).
    fps : float
    seed : int
        Seed of :func:`numpy.random.default_rng`; equal seeds give identical families.

    Returns
    -------
    SyntheticFamily
    """
    for name, value, least in (("n_sequences", n_sequences, 2), ("n_frames", n_frames, 8),
                               ("n_modes", n_modes, 1), ("n_bumps", n_bumps, 1)):
        if not isinstance(value, int | np.integer) or value < least:
            raise ValueError(f"'{name}' must be an integer of at least {least}, got {value!r}.")
    for name, value in (("length_spread", length_spread), ("warp_strength", warp_strength),
                        ("gain_spread", gain_spread), ("offset_spread", offset_spread),
                        ("drift", drift), ("noise", noise)):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"'{name}' must be a non-negative number, got {value!r}.")
    rng = np.random.default_rng(seed)
    centres, widths, heights = _base_parameters(rng, n_modes, n_bumps)
    grid = np.linspace(0.0, 1.0, _FINE)
    levels = rng.permutation(np.linspace(-1.0, 1.0, n_sequences))
    names = [f"s{k + 1}" for k in range(n_sequences)]
    sequences, base_time, warps, gains, offsets, drifts = {}, {}, {}, {}, {}, {}
    for k, name in enumerate(names):
        n_k = max(8, int(round(n_frames * np.exp(length_spread * rng.normal()))))
        warp = _random_warp(rng, warp_strength, grid)
        v = np.linspace(0.0, 1.0, n_k)
        u = np.interp(v, grid, warp)
        gain = np.exp(gain_spread * levels[k] + 0.1 * rng.normal(size=n_modes))
        offset = offset_spread * rng.normal(size=n_modes)
        slope = drift * rng.normal(size=n_modes)
        x = gain * _base(u, centres, widths, heights) + offset + slope * v[:, None]
        x = x + noise * rng.normal(size=x.shape)
        sequences[name], base_time[name], warps[name] = x, u, warp
        gains[name], offsets[name], drifts[name] = gain, offset, slope
    ds = trajectories_dataset(
        sequences, fps=fps, space="synthetic",
        attrs={"generator": "dynmodel.alignment.synthetic.synthetic_family", "seed": int(seed),
               "parameters": (f"n_sequences={n_sequences}, n_frames={n_frames}, n_modes={n_modes}, "
                              f"n_bumps={n_bumps}, length_spread={length_spread}, "
                              f"warp_strength={warp_strength}, gain_spread={gain_spread}, "
                              f"offset_spread={offset_spread}, drift={drift}, noise={noise}")},
    )
    return SyntheticFamily(ds, base_time, gains, offsets, drifts, int(seed), grid, warps)
