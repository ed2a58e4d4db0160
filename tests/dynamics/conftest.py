"""Seeded synthetic aligned datasets (true time maps) for the dynamics tests."""

import numpy as np
import pytest
import xarray as xr

from dynmodel import _dims as D
from dynmodel import schema
from dynmodel.dynamics import simulate_aligned


@pytest.fixture(scope="session")
def population():
    aligned, trajectories = simulate_aligned(n_sequences=9, n_frames=40, seed=11)
    schema.validate(aligned, "aligned")
    schema.validate(trajectories, "trajectories")
    return aligned, trajectories


@pytest.fixture(scope="session")
def aligned(population):
    return population[0]


@pytest.fixture(scope="session")
def trajectories(population):
    return population[1]


def offset_aligned(n_sequences=5, n_ref=30, seed=0):
    """An aligned dataset whose time maps do not start at 0 nor end at the last frame (leads)."""
    rng = np.random.default_rng(seed)
    names = [f"q{k}" for k in range(n_sequences)]
    tm, n = [], []
    for k in range(n_sequences):
        step = np.exp(0.3 * rng.normal(size=n_ref - 1))
        h = 2.0 + k % 3 + np.r_[0.0, np.cumsum(step)]
        tm.append(h)
        n.append(int(np.floor(h[-1])) + 1 + 3)
    tm = np.array(tm)
    traj = rng.normal(size=(n_sequences, n_ref, 2))
    source = rng.normal(size=(n_sequences, max(n), 2))  # each sequence's own frames (as dm.align stores them)
    for k in range(n_sequences):
        source[k, n[k]:] = np.nan
    return xr.Dataset(
        {"trajectory": ((D.SEQUENCE, D.REF_FRAME, D.MODE), traj), "time_map": ((D.SEQUENCE, D.REF_FRAME), tm),
         "path": ((D.SEQUENCE,), np.array(names)), "cost": ((D.SEQUENCE,), np.zeros(n_sequences)),
         "frozen_fraction": ((D.SEQUENCE,), np.zeros(n_sequences)), D.N_FRAMES: ((D.SEQUENCE,), np.array(n)),
         "source_trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), source)},
        coords={D.SEQUENCE: names, D.SPEAKER: (D.SEQUENCE, names), D.UTTERANCE: (D.SEQUENCE, names),
                D.SOURCE: (D.SEQUENCE, names), D.TIME: (D.REF_FRAME, np.arange(n_ref) / 25.0),
                D.MODE: [1, 2]},
        attrs={"fps": 25.0, "reference": names[0], "method": "test", "dynmodel_version": "test"},
    )
