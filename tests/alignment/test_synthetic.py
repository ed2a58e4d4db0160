"""The ground-truth generator: seeded, valid, and its true time maps are right."""

import numpy as np
import pytest
import xarray as xr

from dynmodel import schema
from dynmodel.alignment import timemap as tm
from dynmodel.alignment.synthetic import _base, synthetic_family


def test_same_seed_same_family_other_seed_other_family():
    a = synthetic_family(n_sequences=5, seed=4)
    b = synthetic_family(n_sequences=5, seed=4)
    c = synthetic_family(n_sequences=5, seed=5)
    xr.testing.assert_identical(a.trajectories, b.trajectories)
    assert not a.trajectories.trajectory.equals(c.trajectories.trajectory)


def test_family_is_a_valid_trajectories_dataset():
    fam = synthetic_family(n_sequences=6, n_modes=2, seed=0)
    assert schema.check(fam.trajectories, "trajectories") == []
    assert fam.names == [f"s{k}" for k in range(1, 7)]
    assert fam.trajectories.attrs["seed"] == 0


def test_true_time_maps_are_increasing_pinned_and_compose():
    fam = synthetic_family(n_sequences=4, seed=2)
    n = {s: len(fam.base_time[s]) for s in fam.names}
    h12 = fam.true_time_map("s1", "s2")
    h23 = fam.true_time_map("s2", "s3")
    h13 = fam.true_time_map("s1", "s3")
    for h, m in ((h12, n["s2"]), (h13, n["s3"])):
        assert (np.diff(h) > 0).all()
        assert h[0] == pytest.approx(0, abs=1e-9) and h[-1] == pytest.approx(m - 1)
    # composing the exact maps gives the direct one (up to linear interpolation between frames)
    np.testing.assert_allclose(tm.compose(h12, h23), h13, atol=0.05)
    np.testing.assert_allclose(fam.true_time_map("s1", "s1"), np.arange(n["s1"]), atol=1e-3)


def test_noise_free_members_are_the_base_at_their_true_times():
    """Undoing gain/offset/drift gives back the base at the true base times: the truth is true."""
    fam = synthetic_family(n_sequences=3, noise=0.0, seed=7)
    x1 = fam.trajectories.trajectory.sel(sequence="s1").values[: len(fam.base_time["s1"])]
    x2 = fam.trajectories.trajectory.sel(sequence="s2").values[: len(fam.base_time["s2"])]

    def unscaled(x, name):
        v = np.linspace(0, 1, len(x))[:, None]
        return (x - fam.offset[name] - fam.drift[name] * v) / fam.gain[name]

    b1, b2 = unscaled(x1, "s1"), unscaled(x2, "s2")
    # s2 resampled at its true times for s1's frames matches s1 frame by frame
    b2_on_1 = tm.resample(b2, fam.true_time_map("s1", "s2"), method="pchip")
    assert np.abs(b2_on_1 - b1).max() < 0.05 * np.abs(b1).max()
    # and a wrong (linear) map does not
    wrong = tm.resample(b2, tm.linear_time_map(len(b1), len(b2)), method="pchip")
    assert np.abs(wrong - b1).max() > 3 * np.abs(b2_on_1 - b1).max()


@pytest.mark.parametrize("kwargs, match", [({"n_sequences": 1}, "n_sequences"), ({"noise": -1.0}, "noise"),
                                           ({"n_frames": 3}, "n_frames")])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        synthetic_family(**kwargs)


def test_unknown_sequence_name():
    with pytest.raises(ValueError, match="reference"):
        synthetic_family(n_sequences=2).true_time_map("s9", "s1")
