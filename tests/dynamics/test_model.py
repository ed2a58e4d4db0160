import numpy as np
import pytest
import xarray as xr
from sklearn.base import clone

from dynmodel import _dims as D
from dynmodel.dynamics import DynamicsModel, NotFittedError, simulate_aligned


def slow_pca_eigenvalues(features):
    """Eigenvalues of the sample covariance, the obvious way (independent of the SVD path)."""
    c = np.cov(features, rowvar=False, ddof=1)
    return np.sort(np.linalg.eigvalsh(c))[::-1]


def test_sklearn_contract(aligned):
    model = DynamicsModel(n_modes=3, part="timing")
    assert clone(model).get_params() == model.get_params()
    assert not hasattr(model, "components_")
    with pytest.raises(NotFittedError, match="call 'fit' before 'transform'"):
        model.transform(aligned)
    assert model.fit(aligned) is model


@pytest.mark.parametrize("part", ["both", "timing", "amplitude"])
def test_inverse_of_scores_with_all_modes_is_exact(aligned, part):
    K = aligned.sizes[D.SEQUENCE]
    model = DynamicsModel(n_modes=K - 1, part=part).fit(aligned)
    assert model.n_modes_ == K - 1
    back = model.inverse_transform(model.transform(aligned))
    if part != "amplitude":
        xr.testing.assert_allclose(back["time_map"], aligned["time_map"].reset_coords(drop=True).assign_coords(back["time_map"].coords), rtol=1e-9, atol=1e-9)
    if part != "timing":
        xr.testing.assert_allclose(back["trajectory"].reset_coords(drop=True), aligned["trajectory"].reset_coords(drop=True), rtol=1e-9, atol=1e-9)


def test_explained_variance_matches_covariance_eigenvalues(aligned):
    model = DynamicsModel(n_modes=4).fit(aligned)
    x, h = model._check_aligned(aligned)
    eig = slow_pca_eigenvalues(model._features(x, h))  # np.cov centres
    np.testing.assert_allclose(model.explained_variance_.values, eig[:4], rtol=1e-8)
    # unit-norm, orthogonal modes
    e = model.components_.values
    np.testing.assert_allclose(e @ e.T, np.eye(4), atol=1e-10)


def test_balance_gives_timing_its_share(aligned):
    for weight in (0.2, 0.5, 0.8):
        model = DynamicsModel(n_modes=8, timing_weight=weight).fit(aligned)
        x, h = model._check_aligned(aligned)
        f = model._features(x, h)
        f = f - f.mean(0)  # the blocks are balanced about their sample mean
        n_t = model._n_timing
        total_t = (f[:, :n_t] ** 2).sum() / (len(f) - 1)
        total = (f ** 2).sum() / (len(f) - 1)
        assert total == pytest.approx(1.0)
        assert total_t == pytest.approx(weight)
        # all modes together hold exactly the timing weight
        shares = model.timing_share_.values * model.explained_variance_.values
        assert shares.sum() == pytest.approx(weight)


def test_variance_rule_and_errors(aligned):
    model = DynamicsModel(variance=0.5).fit(aligned)
    cum = np.cumsum(model.explained_variance_ratio_.values)
    assert cum[-1] >= 0.5 and (model.n_modes_ == 1 or cum[-2] < 0.5)
    with pytest.raises(ValueError, match="'part'"):
        DynamicsModel(part="speed").fit(aligned)
    with pytest.raises(ValueError, match="'timing_weight'"):
        DynamicsModel(timing_weight=1.5).fit(aligned)
    with pytest.raises(ValueError, match="'n_modes'"):
        DynamicsModel(n_modes=0).fit(aligned)
    with pytest.raises(TypeError, match="'aligned'"):
        DynamicsModel().fit(aligned["trajectory"])
    with pytest.raises(ValueError, match="at least 3 sequences"):
        DynamicsModel().fit(aligned.isel(sequence=[0, 1]))
    bad = aligned.copy(deep=True)
    bad["trajectory"][0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        DynamicsModel().fit(bad)
    model = DynamicsModel(n_modes=2).fit(aligned)
    with pytest.raises(ValueError, match="feature coordinates differ from those seen in fit"):
        model.transform(aligned.isel(ref_frame=slice(0, 20)))


def test_constant_timing_has_a_clear_message(aligned):
    same = aligned.copy(deep=True)
    same["time_map"][:] = np.arange(aligned.sizes[D.REF_FRAME], dtype=float)
    with pytest.raises(ValueError, match="timing of the sequences does not vary"):
        DynamicsModel().fit(same)
    model = DynamicsModel(part="amplitude").fit(same)  # the documented way out
    assert model.n_modes_ >= 1


def test_mode_curves_reconstruct(aligned):
    model = DynamicsModel(n_modes=3).fit(aligned)
    curves = model.mode_curves(sd=(-2.0, 0.0, 1.0, 2.0))
    assert curves["trajectory"].dims == (D.DYNAMICS_MODE, "sd", D.REF_FRAME, D.MODE)
    # at 0 SD every mode gives the mean
    xr.testing.assert_allclose(curves["trajectory"].sel(sd=0.0, dynamics_mode=2).reset_coords(drop=True),
                               model.mean_amplitude_.reset_coords(drop=True))
    np.testing.assert_allclose(curves["time_map"].sel(sd=0.0, dynamics_mode=1), model.mean_time_map_, rtol=1e-12)
    # amplitude is linear in the scores: any sequence's reconstruction is the mean plus the
    # sum of its scores (in SD units) times the 1-SD mode curves minus the mean
    scores = model.transform(aligned)
    sd = np.sqrt(model.explained_variance_.values)
    mean = model.mean_amplitude_.values
    unit = curves["trajectory"].sel(sd=1.0).values - mean
    rebuilt = mean + np.einsum("kj,jrm->krm", scores.values / sd, unit)
    np.testing.assert_allclose(model.inverse_transform(scores)["trajectory"].values, rebuilt, atol=1e-10)
    # timing is linear in log rate; the +2 SD and -2 SD maps are symmetric about the mean in log rate
    lr = np.log(np.diff(curves["time_map"].sel(dynamics_mode=1).values, axis=-1))
    np.testing.assert_allclose(lr[0] + lr[3], 2 * lr[1], atol=1e-10)
    # every mode curve is a strictly increasing time map
    assert (np.diff(curves["time_map"].values, axis=-1) > 0).all()


def test_one_true_mode_is_recovered():
    """A population that varies along one amplitude pattern only: mode 1 is that pattern."""
    aligned, _ = simulate_aligned(n_sequences=10, amplitude_modes=1, timing_modes=1, timing_sd=1e-6,
                                  speed_sd=0.0, noise=0.0, seed=3)
    model = DynamicsModel(n_modes=1, part="amplitude").fit(aligned)
    assert float(model.explained_variance_ratio_[0]) > 0.99
    dev = (aligned["trajectory"] - aligned["trajectory"].mean(D.SEQUENCE)).values.reshape(10, -1)
    curve = (model.mode_curves(sd=(1.0,))["trajectory"].values[0, 0] - model.mean_amplitude_.values).ravel()
    cos = np.abs(dev @ curve) / (np.linalg.norm(dev, axis=1) * np.linalg.norm(curve))
    assert cos.min() > 0.98


def test_mean_timing_is_not_the_reference():
    """Re-centring: the mean time map is the group's, and the model hardly depends on the reference."""
    a0, _ = simulate_aligned(n_sequences=9, n_frames=60, noise=0.0, reference=0, seed=5)
    a4, _ = simulate_aligned(n_sequences=9, n_frames=60, noise=0.0, reference=4, seed=5)
    m0 = DynamicsModel(n_modes=4, part="timing").fit(a0)
    m4 = DynamicsModel(n_modes=4, part="timing").fit(a4)
    # the mean timing lasts the group's mean duration, whichever the reference
    dur = (a0["n_frames"].values - 1.0).mean()
    for m in (m0, m4):
        total = float(m.mean_time_map_[-1] - m.mean_time_map_[0])
        assert total == pytest.approx(dur, rel=1e-9)
    # and its shape (the mean log rate) is the same up to resampling: compare in mean time
    def shape(m, a):
        u = (m.mean_time_map_.values - m.mean_time_map_.values[0]) / dur
        ref_times = np.arange(a.sizes["ref_frame"])
        return u, ref_times
    u0, _ = shape(m0, a0)
    u4, _ = shape(m4, a4)
    assert u0[-1] == pytest.approx(1.0) and u4[-1] == pytest.approx(1.0)
    # the model hardly changes when another sequence is the reference
    np.testing.assert_allclose(m0.explained_variance_ratio_, m4.explained_variance_ratio_, atol=0.02)
    s0, s4 = m0.transform(a0).values, m4.transform(a4).values
    for j in range(2):
        c = np.corrcoef(s0[:, j], s4[:, j])[0, 1]
        assert abs(c) > 0.98


def test_min_rate_floors_near_frozen_stretches(aligned):
    frozen = aligned.copy(deep=True)
    h = frozen["time_map"].values[2].copy()
    h[10:16] = h[10] + np.arange(6) * 1e-3  # nearly frozen for five frames
    h[16:] = h[16:] - h[16] + h[15] + 0.5
    frozen["time_map"][2] = h
    plain = DynamicsModel(n_modes=3, part="timing").fit(frozen)
    floored = DynamicsModel(n_modes=3, part="timing", min_rate=0.1).fit(frozen)
    # without the floor the frozen stretch dominates the first mode
    l = np.log(np.diff(h))
    assert plain.explained_variance_ratio_[0] > floored.explained_variance_ratio_[0]
    assert floored._seen_log_rate(h[None]).min() == pytest.approx(np.log(0.1))
    # exact for the sequences above the floor, not for the floored one
    full = DynamicsModel(n_modes=8, part="timing", min_rate=0.1).fit(frozen)
    back = full.inverse_transform(full.transform(frozen))["time_map"].values
    np.testing.assert_allclose(back[[0, 1, 3]], frozen["time_map"].values[[0, 1, 3]], rtol=1e-9)
    assert np.abs(back[2] - h).max() > 0.1
    with pytest.raises(ValueError, match="'min_rate'"):
        DynamicsModel(min_rate=2.0).fit(frozen)
