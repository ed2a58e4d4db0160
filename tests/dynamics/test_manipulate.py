import numpy as np
import pytest
from hypothesis import given, settings, strategies as hs

from dynmodel import _dims as D
from dynmodel import schema
from dynmodel.alignment.timemap import resample
from dynmodel.dynamics import (DynamicsModel, exaggerate, manipulated_dynamics, mean_dynamics,
                               transfer_timing)

from .conftest import offset_aligned


@pytest.fixture(scope="module")
def model(aligned):
    return DynamicsModel(n_modes=4).fit(aligned)


def valid_part(ds, i=0):
    n = int(ds[D.N_FRAMES][i])
    return ds["time_map"].values[i, :n], ds["trajectory"].values[i, :n]


@pytest.mark.parametrize("part", ["both", "timing", "amplitude"])
def test_alpha_one_gives_back_the_source_exactly(model, aligned, trajectories, part):
    for name in ("s1", "s4"):
        out = exaggerate(model, aligned, name, 1.0, part=part, trajectories=trajectories)
        schema.validate(out, "manipulated")
        tau, x = valid_part(out)
        n = int(aligned[D.N_FRAMES].sel(sequence=name))
        assert len(tau) == n
        np.testing.assert_array_equal(tau, np.arange(n, dtype=float))
        src = trajectories["trajectory"].sel(sequence=name).values[:n]
        np.testing.assert_array_equal(x, src)
        assert not bool(out["amplitude_changed"][0])


def test_alpha_one_identity_with_leads():
    aligned = offset_aligned()
    model = DynamicsModel(n_modes=2).fit(aligned)
    out = exaggerate(model, aligned, "q2", 1.0)
    tau, _ = valid_part(out)
    n = int(aligned[D.N_FRAMES].sel(sequence="q2"))
    np.testing.assert_array_equal(tau, np.arange(n, dtype=float))
    # and a manipulated one keeps the leads at natural speed and stays inside the source
    out = exaggerate(model, aligned, "q2", 2.5, part="timing")
    tau, _ = valid_part(out)
    h = aligned["time_map"].sel(sequence="q2").values
    assert tau[0] == 0.0 and tau[-1] <= n - 1 + 1e-9 and (np.diff(tau) > 0).all()
    np.testing.assert_allclose(np.diff(tau[tau < h[0]]), 1.0)


def test_alpha_zero_gives_the_mean(model, aligned):
    new_l, new_x, _, _ = manipulated_dynamics(model, aligned, "s3", 0.0)
    np.testing.assert_allclose(new_l, model._mean_log_rate, atol=1e-12)
    np.testing.assert_allclose(new_x, model.mean_amplitude_.values, atol=1e-12)
    out = exaggerate(model, aligned, "s3", 0.0)
    tau, x = valid_part(out)
    # output duration is the mean duration; the trajectory is the mean amplitude at the
    # reference positions the output frames stand for
    h_mean = model.mean_time_map_.values - model.mean_time_map_.values[0]
    assert len(tau) == int(np.floor(h_mean[-1] + 1e-9)) + 1
    ref = np.interp(np.arange(len(tau)), h_mean, np.arange(len(h_mean)))
    expected = np.stack([np.interp(ref, np.arange(len(h_mean)), model.mean_amplitude_.values[:, m]) for m in range(x.shape[1])], 1)
    # the source time shown at each output frame is s3's time of the same content
    h3 = aligned["time_map"].sel(sequence="s3").values
    np.testing.assert_allclose(tau, np.interp(ref, np.arange(len(h3)), h3), atol=1e-10)
    # the trajectory is the mean amplitude plus s3's own detail between reference frames (its
    # source frames, which the aligned dataset carries, minus their resampling on the time base)
    own = aligned["source_trajectory"].sel(sequence="s3").values[: int(aligned.n_frames.sel(sequence="s3"))]
    on_base = aligned["trajectory"].sel(sequence="s3").values
    detail = np.stack([np.interp(tau, np.arange(len(own)), own[:, m]) - np.interp(ref, np.arange(len(h3)), on_base[:, m])
                       for m in range(x.shape[1])], 1)
    np.testing.assert_allclose(x, expected + detail, atol=1e-10)


def test_alpha_zero_with_trajectories_is_the_mean_too(model, aligned, trajectories):
    """With the source trajectories the output keeps the source's detail between reference frames
    (mean + (source - its own resampled copy)): the mean up to interpolation detail, and exact
    at the output frames that fall on reference frames."""
    a = valid_part(exaggerate(model, aligned, "s5", 0.0))[1]
    b = valid_part(exaggerate(model, aligned, "s5", 0.0, trajectories=trajectories))[1]
    spread = np.ptp(model.mean_amplitude_.values, axis=0)
    assert (np.abs(a - b).max(0) < 0.1 * spread).all()
    np.testing.assert_allclose(a[0], b[0], atol=1e-12)


def test_alpha_minus_one_is_the_mirror(model, aligned):
    l, x = np.log(np.diff(aligned["time_map"].sel(sequence="s2").values)), aligned["trajectory"].sel(sequence="s2").values
    new_l, new_x, _, _ = manipulated_dynamics(model, aligned, "s2", -1.0)
    np.testing.assert_allclose(new_l - model._mean_log_rate, -(l - model._mean_log_rate), atol=1e-12)
    np.testing.assert_allclose(new_x - model.mean_amplitude_.values, -(x - model.mean_amplitude_.values), atol=1e-12)
    # in the model's scores too: the mirror's scores are minus the sequence's
    full = DynamicsModel(n_modes=8).fit(aligned)
    tl, tx, _, _ = manipulated_dynamics(full, aligned, "s2", -1.0)
    z = full.transform(aligned.sel(sequence=["s2"]))
    mirror = aligned.sel(sequence=["s2"]).copy(deep=True)
    mirror["trajectory"][0] = tx
    mirror["time_map"][0] = aligned["time_map"].sel(sequence="s2").values[0] + np.r_[0, np.cumsum(np.exp(tl))]
    centre = full._feature_mean @ full.components_.values.T  # the mean dynamics' place in score space is -centre
    np.testing.assert_allclose(full.transform(mirror).values, -z.values - 2 * centre, atol=1e-9)


def test_chosen_modes_only_change_those_scores(aligned):
    full = DynamicsModel(n_modes=8).fit(aligned)
    l, x, _, _ = manipulated_dynamics(full, aligned, "s6", 3.0, modes=[2])
    ds = aligned.sel(sequence=["s6"]).copy(deep=True)
    ds["trajectory"][0] = x
    ds["time_map"][0] = ds["time_map"].values[0, 0] + np.r_[0, np.cumsum(np.exp(l))]
    before = full.transform(aligned.sel(sequence=["s6"])).values[0]
    after = full.transform(ds).values[0]
    expected = before.copy()
    expected[1] *= 3.0
    np.testing.assert_allclose(after, expected, atol=1e-9)
    with pytest.raises(ValueError, match="'modes'"):
        manipulated_dynamics(full, aligned, "s6", 2.0, modes=[99])


def test_timing_only_leaves_amplitude_alone(model, aligned, trajectories):
    out = exaggerate(model, aligned, "s7", 1.8, part="timing", trajectories=trajectories)
    tau, x = valid_part(out)
    src = trajectories["trajectory"].sel(sequence="s7").values[: int(aligned.n_frames.sel(sequence="s7"))]
    np.testing.assert_allclose(x, resample(src, tau), atol=1e-12)
    assert not bool(out["amplitude_changed"][0])
    assert bool(exaggerate(model, aligned, "s7", 1.8, part="amplitude")["amplitude_changed"][0])


@settings(max_examples=25, deadline=None)
@given(alpha=hs.floats(-3, 4, allow_nan=False), k=hs.integers(0, 8), part=hs.sampled_from(["both", "timing", "amplitude"]))
def test_manipulated_time_maps_increase(model, aligned, alpha, k, part):
    name = str(aligned[D.SEQUENCE].values[k])
    out = exaggerate(model, aligned, name, alpha, part=part)
    tau, x = valid_part(out)
    n_src = int(aligned[D.N_FRAMES].values[k])
    assert len(tau) >= 1 and (np.diff(tau) > 0).all()
    assert tau[0] >= -1e-9 and tau[-1] <= n_src - 1 + 1e-9
    assert np.isfinite(x).all()


def test_several_sequences_and_mean_dynamics(model, aligned):
    out = exaggerate(model, aligned, None, 1.5)
    assert out.sizes[D.SEQUENCE] == aligned.sizes[D.SEQUENCE]
    assert out["manipulation"].values[0] == "exaggerate timing+amplitude alpha=1.5 (all modes)"
    mean = mean_dynamics(model, aligned)
    schema.validate(mean, "manipulated")
    assert str(mean["source_sequence"].values[0]) == aligned.attrs["reference"]
    np.testing.assert_allclose(mean["trajectory"].values, exaggerate(model, aligned, "s1", 0.0)["trajectory"].values)


def test_transfer_timing(aligned, trajectories):
    out = transfer_timing(aligned, content="s2", timing="s5", trajectories=trajectories)
    schema.validate(out, "manipulated")
    tau, x = valid_part(out)
    assert len(tau) == int(aligned.n_frames.sel(sequence="s5"))
    h2, h5 = aligned["time_map"].sel(sequence="s2").values, aligned["time_map"].sel(sequence="s5").values
    ref = np.interp(np.arange(len(tau)), h5, np.arange(len(h5)))
    np.testing.assert_allclose(tau, np.interp(ref, np.arange(len(h2)), h2), atol=1e-10)
    assert (np.diff(tau) > 0).all()
    # its own timing onto itself is the identity
    same = transfer_timing(aligned, content="s2", timing="s2")
    np.testing.assert_allclose(valid_part(same)[0], np.arange(int(aligned.n_frames.sel(sequence="s2"))), atol=1e-9)
    with pytest.raises(ValueError, match="'timing'"):
        transfer_timing(aligned, content="s2", timing="nobody")


def test_errors(model, aligned):
    with pytest.raises(ValueError, match="'alpha'"):
        exaggerate(model, aligned, "s1", float("nan"))
    with pytest.raises(ValueError, match="'sequence'"):
        exaggerate(model, aligned, "s99", 2.0)
    with pytest.raises(TypeError, match="'model'"):
        exaggerate("model", aligned, "s1", 2.0)
    timing_only = DynamicsModel(n_modes=2, part="timing").fit(aligned)
    with pytest.raises(ValueError, match="'part'"):
        exaggerate(timing_only, aligned, "s1", 2.0, part="amplitude", modes=[1])


def test_keep_duration(model, aligned, trajectories):
    for alpha in (0.0, 2.5, -1.0):
        out = exaggerate(model, aligned, "s8", alpha, part="timing", keep_duration=True, trajectories=trajectories)
        tau, _ = valid_part(out)
        n = int(aligned.n_frames.sel(sequence="s8"))
        assert len(tau) == n and tau[0] == 0.0 and tau[-1] == pytest.approx(n - 1)
        assert (np.diff(tau) > 0).all()
        assert out["manipulation"].values[0].endswith("duration kept")
    same = exaggerate(model, aligned, "s8", 1.0, keep_duration=True, trajectories=trajectories)
    np.testing.assert_array_equal(valid_part(same)[0], np.arange(int(aligned.n_frames.sel(sequence="s8")), dtype=float))
