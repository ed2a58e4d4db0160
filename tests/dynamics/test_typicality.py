import numpy as np
import pandas as pd
import pytest
import scipy.stats as st

import dynmodel as dm
from dynmodel import _dims as D
from dynmodel.dynamics import DynamicsModel, fit_dynamics, loo_statistics, simulate_aligned, typicality
from dynmodel.dynamics.typicality import _in_span_stats, _residual_level, _span


def test_in_span_statistics_against_a_direct_computation():
    rng = np.random.default_rng(0)
    train = rng.normal(size=(8, 30)) * np.linspace(3, 0.1, 30)
    new = rng.normal(size=30)
    q = 3
    mu = train.mean(0)
    cov = np.cov(train, rowvar=False)
    lam, vec = np.linalg.eigh(cov)
    lam, vec = lam[::-1][:q], vec[:, ::-1][:, :q]
    z = vec.T @ (new - mu)
    d2_direct = np.sum(z ** 2 / lam)
    resid_direct = np.sum((new - mu - vec @ z) ** 2)
    m, coords, vt, _ = _span(train)
    c = vt @ (new - m)
    d2, q_in = _in_span_stats(coords[None], c[None], q)
    outside = (new - m) @ (new - m) - c @ c
    assert d2[0] == pytest.approx(d2_direct, rel=1e-8)
    assert q_in[0] + outside == pytest.approx(resid_direct, rel=1e-8)


@pytest.mark.parametrize("n, d, q", [(8, 30, 3), (12, 5, 2), (30, 60, 6)])
def test_residual_level_against_refitting_each_leave_one_out_set(n, d, q):
    """The batched Gram-matrix form equals refitting a PCA without each row (plain numpy)."""
    rng = np.random.default_rng(n)
    rows = rng.normal(size=(3, n, d)) * np.linspace(3, 0.1, d)
    direct = np.zeros(3)
    for b in range(3):
        for i in range(n):
            others = np.delete(rows[b], i, 0)
            mu = others.mean(0)
            _, _, vt = np.linalg.svd(others - mu, full_matrices=False)
            y = rows[b, i] - mu
            direct[b] += np.sum((y - vt[:q].T @ (vt[:q] @ y)) ** 2) / n
    np.testing.assert_allclose(_residual_level(rows, q), direct, rtol=1e-9)


def test_a_sequence_does_not_shape_the_model_that_judges_it():
    aligned, _ = simulate_aligned(n_sequences=8, seed=21)
    base = loo_statistics(DynamicsModel(n_modes=2), aligned, n_bootstrap=99, random_state=1)
    moved = aligned.copy(deep=True)
    moved["trajectory"][3] = moved["trajectory"][3] * 1.5 + 0.3  # change sequence s4 only
    again = loo_statistics(DynamicsModel(n_modes=2), moved, n_bootstrap=99, random_state=1)
    assert base.loc["s4", "distance (Mahalanobis)"] != again.loc["s4", "distance (Mahalanobis)"]


@pytest.mark.slow  # many leave-one-out fits (5-30 s)
def test_planted_amplitude_outlier_is_flagged():
    # the simulated null on the true time maps (the default below 20, null_scale="data+members", is more
    # cautious: benchmarks/calibrate_typicality.py measures it through dm.align)
    aligned, _ = simulate_aligned(n_sequences=11, seed=31, plant=(4, "amplitude", 6.0))
    res = typicality(DynamicsModel(), aligned, n_bootstrap=999, random_state=0, null_scale="data")
    table = res.to_dataframe()
    assert res.atypical() == ["s5"], table
    assert table["typicality p-value"].idxmin() == "s5"


@pytest.mark.slow  # many leave-one-out fits (5-30 s)
def test_planted_timing_outlier_is_flagged():
    # 4 SD: the measured power there is 80 % (benchmarks/README.md); at 3 SD this seed is missed
    aligned, _ = simulate_aligned(n_sequences=11, seed=31, plant=(4, "timing", 4.0))
    res = typicality(DynamicsModel(), aligned, n_bootstrap=999, random_state=0, null_scale="data")
    assert res.atypical() == ["s5"], res.to_dataframe()


def test_planted_timing_outlier_shows_in_the_residual():
    """Planted far (6 SD on every timing coefficient), the outlier leaves the kept joint modes:
    its distance is ordinary but its residual is by far the largest (documented limitation)."""
    aligned, _ = simulate_aligned(n_sequences=11, seed=31, plant=(4, "timing", 6.0))
    # (no rate floor: the floor clips the slow stretches of a 6 SD timing outlier, which is the
    # floor's job, not what this test is about)
    table = typicality(DynamicsModel(), aligned, n_bootstrap=199, random_state=0, rate_floor=None).to_dataframe()
    assert table["residual"].idxmax() == "s5"
    assert table["residual"]["s5"] > 5 * table["residual"].drop("s5").max()
    # a timing-only model sees it in its distance
    res = typicality(DynamicsModel(part="timing"), aligned, n_bootstrap=999, random_state=0)
    assert res.to_dataframe()["typicality p-value"].idxmin() == "s5"


@pytest.mark.slow  # many leave-one-out fits (5-30 s)
def test_homogeneous_population_is_rarely_flagged():
    flagged = 0
    pvals = []
    for seed in range(12):
        aligned, _ = simulate_aligned(n_sequences=11, seed=100 + seed)
        table = typicality(DynamicsModel(), aligned, n_bootstrap=99, random_state=seed).to_dataframe()
        flagged += int(table["atypical at 5 %"].sum())
        pvals += table["typicality p-value"].tolist()
    assert flagged <= 2  # Holm keeps the family-wise rate at 5 % (or below)
    # no pile-up of small p-values (the full calibration is benchmarks/calibrate_typicality.py)
    assert np.mean(np.array(pvals) <= 0.05) < 0.12


def _null_p_values(n_populations=40, n_bootstrap=99):
    p = []
    for seed in range(n_populations):
        aligned, _ = simulate_aligned(n_sequences=11, seed=1000 + seed)
        table = loo_statistics(DynamicsModel(), aligned, n_bootstrap=n_bootstrap, random_state=seed,
                               null_scale="data")  # the simulated null alone
        p += table["typicality p-value"].tolist()
    return np.array(p)


@pytest.mark.slow  # many leave-one-out fits (5-30 s)
def test_typicality_p_values_are_uniform_on_a_homogeneous_population():
    """Calibration in the whole range, not just the tail (seeded; the full measurement with
    3,300 p-values is benchmarks/calibrate_typicality.py). The previous null (residual not
    studentized, fixed null parameters) fails the upper-decile check: 74 of 440 at or above 0.9
    (binomial p = 2e-4; 56 now)."""
    p = _null_p_values()
    n = len(p)
    assert st.kstest(p, "uniform").pvalue > 0.001
    # Monte Carlo p-values (1 + #)/(B + 1) with B = 99: P(p <= 0.05) is exactly 0.05 under the null
    lo, hi = st.binom.ppf([0.025, 0.975], n, 0.05)
    assert lo <= (p <= 0.05).sum() <= hi
    # no pile-up near 1 (a conservative bulk: what the old null did). p is on the grid
    # k/(B+1), k = 1..B+1, uniform under the null, so P(p >= 0.9) = 11/100 exactly
    assert st.binomtest(int((p >= 0.9 - 1e-9).sum()), n, 0.11).pvalue > 0.001
    assert st.binomtest(int((p <= 0.5).sum()), n, 0.5).pvalue > 0.001


def test_results_in_plain_words():
    aligned, _ = simulate_aligned(n_sequences=7, seed=41)
    result = fit_dynamics(aligned, n_modes=2, n_bootstrap=99, level=0.1, correction="fdr_bh")
    text = result.summary().as_text()
    assert "typicality p-value" in text and "atypical at 10 %" in text and "Balance" in text
    html = result.summary().as_html()
    assert html.startswith("<h3>") and "<table" in html and "typicality p-value" in html
    df = result.to_dataframe()
    assert list(df.index) == [str(s) for s in aligned.sequence.values]
    assert {"score on mode 1", "typicality p-value", "corrected p-value", "atypical at 10 %"} <= set(df.columns)
    ds = result.to_dataset()
    assert "typicality_p_value" in ds and ds["typicality_p_value"].attrs["long_name"] == "typicality p-value"
    assert ds.attrs["model_class"] == "dynmodel.dynamics.model.DynamicsModel"


def _holm(p):
    """Holm's step-down adjusted p-values, written out (Holm 1979): the i-th smallest p times
    (m - i + 1), made non-decreasing in that order, capped at 1."""
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(len(p))
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        adjusted[i] = running
    return adjusted


def test_default_holm_correction_matches_statsmodels_and_a_direct_computation():
    from statsmodels.stats.multitest import multipletests

    # seed 57: three p-values below 0.1 (0.01, 0.02, 0.09), where Holm and Bonferroni differ
    aligned, _ = simulate_aligned(n_sequences=9, seed=57, plant=(0, "amplitude", 4.0))
    res = typicality(DynamicsModel(n_modes=3), aligned, n_bootstrap=99, level=0.05, null_scale="data")  # Holm: the default
    table = res.to_dataframe()
    p = table["typicality p-value"].values
    assert len(set(np.round(p, 12))) > 3  # distinct p-values, so that the step-down order matters
    expected = _holm(p)
    np.testing.assert_allclose(table["corrected p-value"].values, expected, rtol=0, atol=1e-12)
    reject, by_statsmodels, _, _ = multipletests(p, alpha=0.05, method="holm")
    np.testing.assert_allclose(by_statsmodels, expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(table["atypical at 5 %"].values, reject)
    assert not np.allclose(expected, np.minimum(p * len(p), 1.0))  # Holm is not Bonferroni here


def test_multiple_testing_matches_statsmodels():
    from statsmodels.stats.multitest import multipletests

    aligned, _ = simulate_aligned(n_sequences=9, seed=51, plant=(0, "amplitude", 4.0))
    res = typicality(DynamicsModel(n_modes=3), aligned, n_bootstrap=99, correction="bonferroni").to_dataframe()
    expected = np.minimum(res["typicality p-value"].values * len(res), 1.0)
    np.testing.assert_allclose(res["corrected p-value"].values, expected)
    assert multipletests(res["typicality p-value"].values, method="bonferroni")[1] == pytest.approx(expected)


def test_errors():
    aligned, _ = simulate_aligned(n_sequences=4, seed=1)
    with pytest.raises(ValueError, match="at least 5 sequences"):
        typicality(DynamicsModel(), aligned)
    aligned, _ = simulate_aligned(n_sequences=6, seed=1)
    with pytest.raises(ValueError, match="'correction'"):
        typicality(DynamicsModel(), aligned, correction="sidak!")
    with pytest.raises(ValueError, match="'level'"):
        typicality(DynamicsModel(), aligned, level=5)
    with pytest.raises(ValueError, match="'n_bootstrap'"):
        typicality(DynamicsModel(), aligned, n_bootstrap=3)


def test_the_distance_uses_at_most_seven_modes_by_default():
    """At 30 sequences the model keeps more modes than the distance is measured in (MAX_MODES)."""
    from dynmodel.dynamics.typicality import MAX_MODES

    aligned, _ = simulate_aligned(n_sequences=30, seed=4, n_modes=6, amplitude_modes=10, timing_modes=10,
                                  amplitude_sd=0.6, noise=0.05)
    assert DynamicsModel().fit(aligned).n_modes_ > MAX_MODES
    table = loo_statistics(DynamicsModel(), aligned, n_bootstrap=49, realign=False)
    assert (table["modes used"] == MAX_MODES).all()
    assert (loo_statistics(DynamicsModel(), aligned, n_bootstrap=49, realign=False, modes=9)["modes used"] == 9).all()


def test_min_p_combination_against_a_direct_count():
    """The typicality p-value: the smaller of the two p-values, judged against the smaller of each
    null draw's own two (a slow obvious loop; ties in the draws included)."""
    from dynmodel.dynamics.typicality import _min_p

    rng = np.random.default_rng(3)
    d2_b, ratio_b = rng.chisquare(3, 199), np.round(rng.chisquare(5, 199), 1)  # ties in the second
    p_d, p_r = rng.uniform(0.001, 1, 40), rng.uniform(0.001, 1, 40)
    B = len(d2_b)
    own = [min(sum(d2_b >= d2_b[b]) / B, sum(ratio_b >= ratio_b[b]) / B) for b in range(B)]
    expected = [(1 + sum(o <= min(a, c) for o in own)) / (B + 1) for a, c in zip(p_d, p_r)]
    np.testing.assert_allclose(_min_p(p_d, p_r, d2_b, ratio_b), expected)
    # independent parts: P(min(U, V) <= 0.5) = 0.75 (199 draws: binomial SD 0.03)
    observed = _min_p(np.array([0.5]), np.array([1.0]), d2_b, ratio_b)[0]
    assert abs(observed - 0.75) < 0.09


def test_leave_one_out_moments_against_a_loop():
    from dynmodel.dynamics.typicality import _leave_one_out_moments

    x = np.random.default_rng(0).normal(size=13)
    m, s, n = _leave_one_out_moments(x)
    assert n == 12
    np.testing.assert_allclose(m, [np.delete(x, k).mean() for k in range(13)])
    np.testing.assert_allclose(s, [np.delete(x, k).std(ddof=1) for k in range(13)])


def test_members_null_against_a_direct_computation():
    """Each part: the t prediction of a normal sample, computed the slow way with scipy; the
    combination: min-P of two correlated uniforms, against a Monte Carlo of the same copula."""
    from dynmodel.dynamics.typicality import _members_p_values

    rng = np.random.default_rng(1)
    n = 25
    z = rng.multivariate_normal([0, 0], [[1, 0.6], [0.6, 1]], size=n)
    d2, ratio = np.exp(1 + 0.5 * z[:, 0]), np.exp(0.3 * z[:, 1])
    d2[3] *= 20.0  # one far member
    p_d, p_r, p = _members_p_values(d2, ratio)
    for values, parts in ((d2, p_d), (ratio, p_r)):
        x = np.log(values)
        for k in range(n):
            others = np.delete(x, k)
            t = (x[k] - others.mean()) / (others.std(ddof=1) * np.sqrt(1 + 1 / (n - 1)))
            assert parts[k] == pytest.approx(st.t.sf(t, n - 2), rel=1e-9)
    assert p_d[3] < 1e-3 and p[3] < 2 * p_d[3]
    k = 7
    others = np.delete(np.column_stack([np.log(d2), np.log(ratio)]), k, 0)
    rho = np.corrcoef(others.T)[0, 1]
    draws = st.norm.sf(rng.multivariate_normal([0, 0], [[1, rho], [rho, 1]], size=400_000))
    expected = (draws.min(1) <= min(p_d[k], p_r[k])).mean()
    assert p[k] == pytest.approx(expected, abs=0.005)
    assert min(p_d[k], p_r[k]) <= p[k] <= 2 * min(p_d[k], p_r[k])
    # negatively correlated parts: the combination is nearer the Bonferroni bound
    p_d, p_r, p = _members_p_values(d2, 1 / ratio)
    rho = -rho
    draws = st.norm.sf(rng.multivariate_normal([0, 0], [[1, rho], [rho, 1]], size=400_000))
    assert p[k] == pytest.approx((draws.min(1) <= min(p_d[k], p_r[k])).mean(), abs=0.005)


def test_members_null_is_exact_for_normal_log_statistics():
    """Under exchangeable normal log statistics every member's part p-value is uniform, also in
    the far tail that Holm over 30 uses (the point of the members' null)."""
    from dynmodel.dynamics.typicality import _members_p_values

    rng = np.random.default_rng(2)
    p_first = np.array([_members_p_values(np.exp(rng.normal(size=30)), np.exp(rng.normal(size=30)))[0][0]
                        for _ in range(4000)])
    assert st.kstest(p_first, "uniform").pvalue > 1e-3
    assert abs((p_first <= 0.05).mean() - 0.05) < 0.012
    # constant statistics: no evidence either way, not a division by zero
    p_d, p_r, p = _members_p_values(np.ones(12), np.full(12, 2.0))
    assert np.all(np.isfinite(p)) and np.all(p >= 0.5)


def test_auto_null_uses_the_members_from_twenty_sequences():
    from dynmodel.dynamics.typicality import MEMBERS_NULL_FROM

    assert MEMBERS_NULL_FROM == 20
    kw = dict(n_bootstrap=199, random_state=1, realign=False)
    aligned, _ = simulate_aligned(n_sequences=20, seed=4, plant=(1, "amplitude", 6.0))
    auto = loo_statistics(DynamicsModel(n_modes=2), aligned, **kw)
    members = loo_statistics(DynamicsModel(n_modes=2), aligned, null_scale="members", **kw)
    assert auto.attrs["null_scale"] == "members"
    np.testing.assert_array_equal(auto["typicality p-value"].values, members["typicality p-value"].values)
    assert auto["typicality p-value"].idxmin() == "s2"
    assert auto["typicality p-value (model null)"].isna().all()  # nothing simulated
    result = typicality(DynamicsModel(n_modes=2), aligned, **kw)
    assert "same statistics of the other sequences" in str(result.summary())
    assert result.provenance()["null"] == "members"
    # through dm.align (re-aligned): the re-alignment uses symmetricP1
    _, trajectories = simulate_aligned(n_sequences=20, seed=4)
    realigned = typicality(DynamicsModel(n_modes=2), dm.align(trajectories, features="face", smoothing=0),
                           n_bootstrap=199)
    assert realigned.table.attrs["realign_step_pattern"] == "symmetricP1"
    assert realigned.provenance()["realign_step_pattern"] == "symmetricP1"
    assert "DTW step pattern symmetricP1" in str(realigned.summary())
    small, _ = simulate_aligned(n_sequences=8, seed=4)
    table = loo_statistics(DynamicsModel(n_modes=2), small, **kw)
    confirmed = loo_statistics(DynamicsModel(n_modes=2), small, null_scale="data+members", **kw)
    assert table.attrs["null_scale"] == "data+members" and table.attrs["confirmed below"] == 0.05 / 8
    np.testing.assert_array_equal(table["typicality p-value"].values, confirmed["typicality p-value"].values)
    heavy = loo_statistics(DynamicsModel(n_modes=2), small, tails=3, **kw)
    assert heavy.attrs["null_scale"] == "data"


def test_auto_null_confirms_with_the_simulated_null_where_its_draws_can():
    """From 20 sequences "auto" is "members+data" when 1/(n_bootstrap + 1) lies below the first
    Holm threshold level/K (999 draws: up to 49 sequences at 5 %), else the members' alone."""
    from dynmodel.dynamics.typicality import _auto_null

    assert _auto_null(19, "gaussian", 999, 0.05) == "data+members"
    assert _auto_null(20, "gaussian", 999, 0.05) == "members+data"
    assert _auto_null(49, "gaussian", 999, 0.05) == "members+data"
    assert _auto_null(50, "gaussian", 999, 0.05) == "members"  # 1/1000 is not below 0.05/50
    assert _auto_null(30, "gaussian", 199, 0.05) == "members"
    assert _auto_null(30, "gaussian", 9999, 0.01) == "members+data"
    # tails=ν: the heavy-tailed simulated null confirms from 20 (item 20), alone below 20 or where
    # its draws cannot resolve level/K
    assert _auto_null(19, 3.0, 999, 0.05) == "data" and _auto_null(30, 3.0, 999, 0.05) == "members+data"
    assert _auto_null(50, 3.0, 999, 0.05) == "data"
    aligned, _ = simulate_aligned(n_sequences=20, seed=4, plant=(1, "amplitude", 6.0))
    kw = dict(n_bootstrap=999, random_state=1, realign=False)
    auto = loo_statistics(DynamicsModel(n_modes=2), aligned, **kw)
    assert auto.attrs["null_scale"] == "members+data" and auto.attrs["confirmed below"] == 0.05 / 20
    result = typicality(DynamicsModel(n_modes=2), aligned, **kw)
    assert result.atypical() == ["s2"]
    assert "stands only where a simulated null (999 draws" in str(result.summary())
    assert result.provenance()["null"] == "members+data"
    assert result.provenance()["null_confirmed_below"] == "0.0025"
    # the level moves the threshold with it
    strict = loo_statistics(DynamicsModel(n_modes=2), aligned, level=0.01, **kw)
    assert strict.attrs["null_scale"] == "members"  # 1/1000 is not below 0.01/20


@pytest.mark.parametrize("n_sequences, body, second", [(11, "data", "members"), (20, "members", "data")])
def test_confirmed_null_is_the_first_above_the_holm_threshold_and_the_larger_below(n_sequences, body, second):
    """null_scale="A+B": A's p-values; below level/K (the first Holm threshold, the only one a
    homogeneous population's first flag can pass) the larger of A's and B's, computed on their own."""
    kw = dict(n_bootstrap=999, random_state=3, realign=False)
    aligned, _ = simulate_aligned(n_sequences=n_sequences, seed=6, plant=(2, "amplitude", 6.0))
    tables = {n: loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale=n, **kw)
              for n in (f"{body}+{second}", body, second)}
    gate = 0.05 / n_sequences
    combined = tables[f"{body}+{second}"]
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        a, b = tables[body][key].values, tables[second][key].values
        np.testing.assert_array_equal(combined[key].values, np.where(a >= gate, a, np.maximum(a, b)))
    p, a = combined["typicality p-value"].values, tables[body]["typicality p-value"].values
    assert (p[a >= gate] == a[a >= gate]).all() and (p >= a).all()
    assert (a < gate).any()  # the planted member: the case the rule is for is exercised
    # with tails=3 the simulated null is the heavy-tailed one; the members' null has no tails
    heavy = loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale=f"{body}+{second}", tails=3, **kw)
    parts = {"data": loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale="data", tails=3, **kw),
             "members": tables["members"]}
    a, b = parts[body]["typicality p-value"].values, parts[second]["typicality p-value"].values
    np.testing.assert_array_equal(heavy["typicality p-value"].values, np.where(a >= gate, a, np.maximum(a, b)))
    assert not np.array_equal(parts["data"]["typicality p-value"].values, tables["data"]["typicality p-value"].values)


def test_confirming_realignment_is_the_first_above_the_holm_threshold_and_the_larger_below():
    """From 20 sequences a second re-alignment, on features smoothed over 9 frames, must agree
    below level/K: each p-value is the first re-alignment's, and below the threshold the larger
    of the two, each computed on its own (the same generator, consumed in the same order)."""
    from dynmodel.dynamics.typicality import CONFIRM_SMOOTHING

    assert CONFIRM_SMOOTHING == 9
    _, trajectories = simulate_aligned(n_sequences=20, seed=400003, plant=(0, "timing", 5.0))
    aligned = dm_align(trajectories)
    combined = loo_statistics(DynamicsModel(), aligned, random_state=np.random.default_rng(7))
    rng = np.random.default_rng(7)
    first = loo_statistics(DynamicsModel(), aligned, random_state=rng, confirm_smoothing=None)
    second = loo_statistics(DynamicsModel(), aligned, random_state=rng, realign_smoothing=9, confirm_smoothing=None)
    assert combined.attrs["confirmed by smoothing"] == 9 and combined.attrs["realign_smoothing"] == 0
    assert first.attrs["confirmed by smoothing"] == -1 and second.attrs["realign_smoothing"] == 9
    gate = 0.05 / 20
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        a, b = first[key].values, second[key].values
        np.testing.assert_array_equal(combined[key].values, np.where(a >= gate, a, np.maximum(a, b)))
    np.testing.assert_array_equal(combined["typicality p-value (confirming re-alignment)"].values,
                                  second["typicality p-value"].values)
    np.testing.assert_array_equal(combined["frozen frames (confirming re-alignment)"].values,
                                  second["frozen frames"].values)
    assert not np.allclose(first["typicality p-value"], second["typicality p-value"])  # smoothing changes the paths
    assert (first["typicality p-value"].values < gate).any()  # the planted member: the branch is exercised
    result = typicality(DynamicsModel(), aligned)
    assert result.atypical() == ["s1"]
    assert "also redone on features smoothed over 9 frames" in result.method()
    assert result.provenance()["realign_confirm_smoothing"] == "9"


def test_smoothed_realignment_warps_the_unsmoothed_trajectories_and_confirm_options():
    """realign_smoothing: only the DTW sees the smoothing; the judged trajectory is the stored one
    warped. confirm_smoothing "auto": 9 from 20 to 49 sequences with the Gaussian nulls (0 if the
    first re-alignment compared 9), none below 20, from 50, with tails= or without a re-alignment."""
    from dynmodel.alignment import timemap as tm
    from dynmodel.dynamics.manipulate import source_trajectories
    from dynmodel.dynamics.realign import leave_one_out_alignments
    from dynmodel.dynamics.typicality import _confirming_smoothing

    _, trajectories = simulate_aligned(n_sequences=6, seed=3)
    aligned = dm_align(trajectories)
    case = leave_one_out_alignments(aligned, consensus=False, step_pattern="symmetricP1", smoothing=9)["s1"]
    plain = leave_one_out_alignments(aligned, consensus=False, step_pattern="symmetricP1")["s1"]
    source = source_trajectories(aligned)["trajectory"].sel(sequence="s1").transpose("frame", "mode").values
    n = int(aligned["n_frames"].sel(sequence="s1"))
    np.testing.assert_allclose(case.trajectory, tm.resample(source[:n], case.time_map))
    assert not np.allclose(case.time_map, plain.time_map)
    assert _confirming_smoothing("auto", True, "gaussian", 20, 0) == 9
    assert _confirming_smoothing("auto", True, "gaussian", 30, 9) == 0
    assert _confirming_smoothing("auto", True, "gaussian", 19, 0) is None
    assert _confirming_smoothing("auto", True, "gaussian", 49, 0) == 9
    assert _confirming_smoothing("auto", True, "gaussian", 50, 0) is None  # CONFIRM_BELOW
    assert _confirming_smoothing("auto", True, 3.0, 30, 0) is None
    assert _confirming_smoothing("auto", False, "gaussian", 30, -1) is None
    assert _confirming_smoothing(5, True, "gaussian", 11, 0) == 5
    with pytest.raises(ValueError, match="not re-aligned"):
        _confirming_smoothing(9, False, "gaussian", 30, -1)
    with pytest.raises(ValueError, match="already re-aligned on"):
        _confirming_smoothing(9, True, "gaussian", 30, 9)
    eleven = loo_statistics(DynamicsModel(), aligned, n_bootstrap=199)
    assert eleven.attrs["confirmed by smoothing"] == -1 and "typicality p-value (confirming re-alignment)" not in eleven
    with pytest.raises(ValueError, match="realign_smoothing"):
        loo_statistics(DynamicsModel(), aligned, realign_smoothing=-1, n_bootstrap=199)
    with pytest.raises(TypeError, match="confirm_smoothing"):
        loo_statistics(DynamicsModel(), aligned, confirm_smoothing=2.5, n_bootstrap=199)
    assert loo_statistics(DynamicsModel(), aligned, realign=False, n_bootstrap=199).attrs["realign_smoothing"] == -1


def _grid_template(name):
    """A bundled GRID clip's face-space trajectory (the README's path), its valid frames."""
    from dynmodel.landmarks.formats import load_grid_landmarks

    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    trajectories = dm.project(dm.fit_face_models(landmarks), landmarks, space="motion")
    clip = trajectories.sel(sequence=name)
    return clip["trajectory"].values[clip["valid"].values]


@pytest.mark.slow  # a population of 30, re-aligned twice without every sequence
def test_confirming_realignment_removes_a_false_flag_on_grid_content():
    """A homogeneous population of 30 that says GRID swiz3n (round seven's seed 6035): re-aligned
    once, on the unsmoothed features, s6 is flagged (p = 0.001); the re-alignment on features
    smoothed over 9 frames does not confirm it (p = 0.07), so the default flags no one."""
    _, trajectories = simulate_aligned(n_sequences=30, seed=6035, template=_grid_template("swiz3n"), n_frames=75)
    aligned = dm_align(trajectories)
    once = typicality(DynamicsModel(), aligned, random_state=6035, confirm_smoothing=None)
    default = typicality(DynamicsModel(), aligned, random_state=6035)
    assert once.atypical() == ["s6"]
    assert default.atypical() == [], default.to_dataframe()
    assert default.to_dataframe().loc["s6", "typicality p-value (confirming re-alignment)"] > 0.05 / 30


def test_both_nulls_keep_the_larger_p_value_of_each():
    """null_scale="both": every p-value is the larger of the simulated
    null's (widened by the data) and the members' own, computed on their own."""
    kw = dict(n_bootstrap=199, random_state=3, realign=False)
    aligned, _ = simulate_aligned(n_sequences=11, seed=6, plant=(2, "timing", 5.0))
    tables = {n: loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale=n, **kw)
              for n in ("both", "data", "members")}
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        expected = np.maximum(tables["data"][key].values, tables["members"][key].values)
        np.testing.assert_array_equal(tables["both"][key].values, expected)
    # the larger p-value: never flags where either null alone would not
    assert (tables["both"]["typicality p-value"] >= tables["data"]["typicality p-value"]).all()
    assert (tables["both"]["typicality p-value"] > tables["data"]["typicality p-value"]).any()
    np.testing.assert_array_equal(tables["both"]["null widened by"].values, tables["data"]["null widened by"].values)
    result = typicality(DynamicsModel(n_modes=3), aligned, null_scale="both", **kw)
    assert "flagged only where both agree" in str(result.summary())
    heavy = {n: loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale=n, tails=3, **kw) for n in ("both", "data")}
    np.testing.assert_array_equal(heavy["both"]["typicality p-value"].values, np.maximum(
        heavy["data"]["typicality p-value"].values, tables["members"]["typicality p-value"].values))


def test_heavy_tailed_null_draws_student_t_per_coordinate():
    """tails=ν: a normal draw times the tail scale is Student's t with ν degrees of freedom
    scaled to unit variance, independently per coordinate (not one scale per speaker)."""
    from dynmodel.dynamics.typicality import _tail_scales

    rng = np.random.default_rng(5)
    nu = 3.0
    scales = _tail_scales(nu, (4000, 3), rng)
    x = rng.standard_normal((4000, 3)) * scales
    assert st.kstest(x[:, 0] / np.sqrt((nu - 2) / nu), st.t(nu).cdf).pvalue > 1e-3
    assert abs(st.spearmanr(scales[:, 0], scales[:, 1]).statistic) < 0.06  # per coordinate
    assert np.all(_tail_scales("gaussian", (3, 2), rng) == 1.0)


def test_heavy_tailed_option_is_more_cautious_and_refuses_the_members_null():
    truth, trajectories = simulate_aligned(n_sequences=11, seed=203, tails=3.0)
    aligned = dm_align(trajectories)
    kw = dict(n_bootstrap=199, random_state=0)
    gaussian = loo_statistics(DynamicsModel(), aligned, **kw)
    heavy = loo_statistics(DynamicsModel(), aligned, tails=3, **kw)
    far = int(np.argmax(truth.attrs["coefficient_norm"]))
    assert heavy["typicality p-value"].iloc[far] > gaussian["typicality p-value"].iloc[far]
    assert heavy.attrs["tails"] == "3" and heavy.attrs["null_scale"] == "data"
    with pytest.raises(ValueError, match="null_scale='members' judges each sequence against the other members' "
                                         "own statistics alone"):
        loo_statistics(DynamicsModel(), aligned, tails=3, null_scale="members", **kw)


def dm_align(trajectories):
    import dynmodel as dm

    return dm.align(trajectories, features="face", smoothing=0)


@pytest.mark.slow  # many leave-one-out fits and re-alignments
@pytest.mark.parametrize("part, size", [("amplitude", 6.0), ("timing", 5.0)])
def test_default_below_twenty_finds_a_planted_outlier_through_dm_align(part, size):
    """The default below 20 sequences (null_scale="data+members", re-aligned with symmetricP1) on
    the public path: the planted sequence is the only one flagged (the seed of the tests above)."""
    _, trajectories = simulate_aligned(n_sequences=11, seed=31, plant=(4, part, size))
    res = typicality(DynamicsModel(), dm_align(trajectories), n_bootstrap=999, random_state=0)
    assert res.table.attrs["null_scale"] == "data+members"
    assert res.table.attrs["realign_step_pattern"] == "symmetricP1"
    assert res.atypical() == ["s5"], res.to_dataframe()


def test_plain_words_call_out_a_clip_that_froze_more_than_the_others():
    """A clip is called out when its alignment froze more than a fifth of frames *and* half
    again as many as the median clip (under symmetricP1 every clip's path holds ~20 %)."""
    from dynmodel.dynamics.results import explain_typicality

    names = [f"s{i}" for i in range(1, 7)]
    t = pd.DataFrame({"typicality p-value": [0.5] * 6, "corrected p-value": [1.0] * 6,
                      "atypical at 5 %": [False] * 6,
                      "frozen frames": [0.22, 0.24, 0.23, 0.25, 0.21, 0.45]}, index=names)
    text = explain_typicality(t)
    assert "check it" in text["s6"] and "froze 45 % of frames (median 24 %)" in text["s6"]
    assert not text.drop("s6").str.contains("check it").any()


def test_too_few_simulated_draws_to_flag_anyone_warns_and_is_recorded():
    """With 199 draws the smallest p-value is 1/200 = 0.005, above Holm's first threshold for 11
    sequences (0.05/11): nothing can be flagged, and the user is told how many draws are needed."""
    from dynmodel.exceptions import QualityWarning

    aligned, _ = simulate_aligned(n_sequences=11, seed=6, plant=(2, "amplitude", 6.0))
    with pytest.warns(QualityWarning, match=r"no sequence can be flagged.*n_bootstrap >= 440"):
        few = typicality(DynamicsModel(n_modes=3), aligned, n_bootstrap=199, realign=False)
    assert few.atypical() == [] and "n_bootstrap >= 440" in few.table.attrs["dynmodel_warnings"]
    enough = typicality(DynamicsModel(n_modes=3), aligned, n_bootstrap=999, realign=False)
    assert "dynmodel_warnings" not in enough.table.attrs and enough.atypical() == ["s3"]


@pytest.mark.parametrize("n_rows, dims", [(10, 2), (29, 2), (29, 3)])
def test_mardia_reference_has_the_exact_mean_and_the_test_finds_heavy_tails(n_rows, dims):
    """The Gaussian reference of Mardia's b2 has the exact mean p(p+2)(n-1)/(n+1) (Mardia, 1970);
    the test is invariant to the scale of each principal component, near uniform on Gaussian
    sets and small on Student-t (df 3) ones."""
    from dynmodel.dynamics.typicality import _mardia, _mardia_null, _tail_test

    null = _mardia_null(n_rows, dims)
    exact = dims * (dims + 2) * (n_rows - 1) / (n_rows + 1)
    assert abs(null.mean() - exact) < 0.01 * exact
    rng = np.random.default_rng(11)

    def scores(x):  # centred rows in the eigenbasis, largest first, as _span gives them
        x = x - x.mean(0)
        u, s, _ = np.linalg.svd(x, full_matrices=False)
        return u * s

    gaussian = [_tail_test(scores(rng.standard_normal((n_rows, 5)) * [5, 3, 2, 1, 0.5]), dims) for _ in range(400)]
    assert st.kstest(gaussian, "uniform").pvalue > 1e-3
    heavy = [_tail_test(scores(rng.standard_t(3, (n_rows, 5)) * [5, 3, 2, 1, 0.5]), dims) for _ in range(400)]
    assert np.median(heavy) < (0.2 if n_rows < 20 else 0.02)  # measured: 0.13 (10 rows), 0.004 (29)
    x = scores(rng.standard_normal((n_rows, 3)))
    assert _mardia(x[:, :dims] * [7.0, 0.1, 3.0][:dims]) == pytest.approx(_mardia(x[:, :dims]))


@pytest.mark.slow  # a t3 population of 11, judged with both nulls through dm.align
def test_adaptive_tails_confirm_a_flag_by_the_heavy_tailed_null_where_the_others_look_heavy():
    """tails="auto": the Gaussian default's p-values; where a sequence's leave-one-out set is
    heavy-tailed (Mardia test p < 0.3), below level/K the larger of the default's and the t3
    null's (each computed on its own, the same generator in the same order). On a t3 population
    of 11 (seed 10096) the default flags its far-out s6 (true norm 5.7 SD); tails='auto' does not."""
    from dynmodel.dynamics.typicality import TAIL_TEST_LEVEL

    truth, trajectories = simulate_aligned(n_sequences=11, seed=10096, tails=3.0)
    aligned = dm_align(trajectories)
    combined = loo_statistics(DynamicsModel(), aligned, random_state=np.random.default_rng(4), tails="auto")
    rng = np.random.default_rng(4)
    gaussian = loo_statistics(DynamicsModel(), aligned, random_state=rng)
    heavy = loo_statistics(DynamicsModel(), aligned, random_state=rng, tails=3.0)
    gate = 0.05 / 11
    use = gaussian["heavy-tail test p-value"].values < TAIL_TEST_LEVEL
    assert use.any() and combined.attrs["heavy-tailed sets"] == use.sum()
    for key in ("distance p-value", "residual p-value", "typicality p-value"):
        a, b = gaussian[key].values, heavy[key].values
        np.testing.assert_array_equal(combined[key].values, np.where(use & (a < gate), np.maximum(a, b), a))
    np.testing.assert_array_equal(combined["typicality p-value (Gaussian null)"].values,
                                  gaussian["typicality p-value"].values)
    np.testing.assert_array_equal(combined["typicality p-value (heavy-tailed null)"].values,
                                  heavy["typicality p-value"].values)
    assert combined.attrs["tails"] == "auto" and combined.attrs["heavy-tailed null"] == 3.0
    default = typicality(DynamicsModel(), aligned, random_state=0)
    auto = typicality(DynamicsModel(), aligned, random_state=0, tails="auto")
    assert default.atypical() == ["s6"] and int(np.argmax(truth.attrs["coefficient_norm"])) == 5
    assert auto.atypical() == [], auto.to_dataframe()
    assert "The Gaussian null alone gives p = 0.001, but the other speakers look heavy-tailed" in \
        auto.explanations()["s6"]
    assert "heavy-tailed" not in auto.explanations()["s1"]
    assert "tails='auto' asks a heavy-tailed null to agree" in default.explanations()["s6"]
    assert "a heavy-tailed null (Student t, 3 degrees of freedom) agrees too" in auto.method()
    assert auto.provenance()["tails"] == "auto"


@pytest.mark.slow  # many leave-one-out fits and re-alignments
def test_adaptive_tails_still_find_a_planted_outlier_of_a_gaussian_population():
    """The planted member's own leave-one-out set is Gaussian, so tails='auto' keeps the
    default's flag (the seed of the default's test above)."""
    _, trajectories = simulate_aligned(n_sequences=11, seed=31, plant=(4, "timing", 5.0))
    res = typicality(DynamicsModel(), dm_align(trajectories), random_state=0, tails="auto")
    assert res.to_dataframe().loc["s5", "heavy-tail test p-value"] >= 0.3
    assert res.atypical() == ["s5"], res.to_dataframe()


def test_tails_option_errors():
    aligned, _ = simulate_aligned(n_sequences=6, seed=1)
    for bad in ("heavy", True, 2.0):
        with pytest.raises(ValueError, match="tails"):
            loo_statistics(DynamicsModel(n_modes=1), aligned, n_bootstrap=19, tails=bad)
    # a NumPy number is a number
    assert loo_statistics(DynamicsModel(n_modes=1), aligned, n_bootstrap=19, tails=np.int64(3)).attrs["tails"] == "3"


def test_the_heavy_tailed_null_measures_variances_as_a_heavy_tailed_population_has_them():
    """tails=ν: the honest variances divide the median square by a unit-variance t's median square
    (0.195 at ν = 3, against the normal's 0.455), so on Student t rows they are unbiased; the
    Gaussian constant would make them 0.43 times too small, and the simulated null would give
    the shared directions too little of the population's variation (t3 populations of 11 were
    flagged in 11 % instead of 6 %, benchmarks/README.md, round nine)."""
    from dynmodel.dynamics.typicality import _honest_variances, _median_square, _predictive_scales

    # the constant against scipy's quantile: median of T² = t.ppf(0.75)², scaled to unit variance
    assert _median_square() == pytest.approx(st.chi2.ppf(0.5, 1))
    for nu in (3, 5.5):
        assert _median_square(nu) == pytest.approx(st.t.ppf(0.75, nu) ** 2 * (nu - 2) / nu, rel=1e-10)
    rng = np.random.default_rng(3)
    # a t per coordinate along well separated axes (the null's model: the eigendirections are the
    # axes; a direction that mixes them is a sum of t's, nearer a normal)
    sd = np.array([4.0, 2.0, 1.0])
    rows = rng.standard_t(3, size=(1500, 3)) / np.sqrt(3) * sd
    np.testing.assert_allclose(_honest_variances(rows, tails=3)[:3], sd ** 2, rtol=0.2)
    assert np.all(_honest_variances(rows)[:3] < 0.6 * sd ** 2)  # the normal constant on t rows
    # and on Gaussian rows the normal constant is the right one
    np.testing.assert_allclose(_honest_variances(rng.normal(size=(1500, 3)) * sd)[:3], sd ** 2, rtol=0.2)
    # the fiducial factor W: median of n squared unit-variance t's over their median, centred on 1
    _, shared = _predictive_scales(0.0, 1.0, np.ones(2), 10, 4000, rng, tails=3)
    assert np.median(1.0 / shared[:, 0, 0]) == pytest.approx(1.0, abs=0.08)
    _, gauss = _predictive_scales(0.0, 1.0, np.ones(2), 10, 4000, rng)
    # a t's median square varies more than a normal's: the heavy-tailed null is less sure of its scale
    assert np.std(np.log(shared[:, 0, 0])) > np.std(np.log(gauss[:, 0, 0]))


def test_heavy_tailed_null_from_20_sequences_keeps_the_members_body_and_confirms_flags():
    """tails=ν from 20 sequences (item 20): the members' own null gives the p-values, and below
    level/K the heavy-tailed simulated null must agree, so the body is the members' (4-6 % at
    0.05) while every flag is the heavy-tailed null's; below 20 the simulated null alone."""
    aligned, _ = simulate_aligned(n_sequences=20, seed=11, tails=3.0, plant=(4, "amplitude", 8.0))
    kw = dict(n_bootstrap=999, random_state=2, realign=False)
    auto = loo_statistics(DynamicsModel(n_modes=3), aligned, tails=3, **kw)
    assert auto.attrs["null_scale"] == "members+data" and auto.attrs["confirmed below"] == pytest.approx(0.05 / 20)
    members = loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale="members", **kw)
    heavy = loo_statistics(DynamicsModel(n_modes=3), aligned, null_scale="data", tails=3, **kw)
    a, b = members["typicality p-value"].values, heavy["typicality p-value"].values
    np.testing.assert_array_equal(auto["typicality p-value"].values, np.where(a >= 0.05 / 20, a, np.maximum(a, b)))
    assert (a < 0.05 / 20).any()  # the planted member: the confirmation is exercised
    small = simulate_aligned(n_sequences=11, seed=11, tails=3.0)[0]
    assert loo_statistics(DynamicsModel(n_modes=3), small, tails=3, **kw).attrs["null_scale"] == "data"
