import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf

from dynmodel import ratings


def test_recovers_the_simulated_effect():
    table = ratings.simulate_ratings(n_participants=30, effect_per_level=0.6, seed=11)
    result = ratings.fit_ratings_model(table, level="linear")
    row = result.to_dataframe().set_index("term").loc["per unit of level"]
    assert row["CI 2.5 %"] < 0.6 < row["CI 97.5 %"]
    assert row["p-value"] < 0.05  # with four speakers the test has 3 df (containment): no longer 1e-6
    vc = result.variance_components().set_index("grouping")["variance"]
    assert 0.2 < vc["participant"] < 1.0  # simulated SD 0.7 -> variance 0.49


def test_balanced_design_matches_fixed_effects_ols():
    """In a balanced design the mixed model's level effects equal OLS with participant and
    speaker dummies: an independent check of the model statsmodels was asked to fit."""
    table = ratings.simulate_ratings(n_participants=10, seed=5)
    mixed = ratings.fit_ratings_model(table).fe_params
    ols = smf.ols("rating ~ C(level) + C(participant) + C(speaker)", table).fit().params
    for term in ("C(level)[T.1.0]", "C(level)[T.1.5]"):
        assert mixed[term] == pytest.approx(ols[term], abs=1e-6)


def test_no_effect_gives_no_effect():
    table = ratings.simulate_ratings(n_participants=20, effect_per_level=0.0, seed=2)
    row = ratings.fit_ratings_model(table, level="linear").to_dataframe().set_index("term").loc["per unit of level"]
    assert row["CI 2.5 %"] < 0 < row["CI 97.5 %"]


def test_summary_text_and_html():
    result = ratings.fit_ratings_model(ratings.simulate_ratings(n_participants=8, seed=0))
    assert "level 1.5 vs reference" in result.summary().as_text()
    assert "<table" in result.summary().as_html()
    assert result.cell_means()["ratings"].sum() == len(result.table)


def test_bad_tables_list_every_problem(tmp_path):
    table = pd.DataFrame({"participant": ["a", "a"], "level": [1, 1], "rating": ["x", 3]})
    with pytest.raises(ValueError) as err:
        ratings.validate_ratings(table)
    assert "missing column(s) ['speaker']" in str(err.value)
    table["speaker"] = "s"
    with pytest.raises(ValueError) as err:
        ratings.validate_ratings(table)
    text = str(err.value)
    assert "'rating' is not a number in row(s) [2]" in text
    assert "two participants" in text and "two manipulation levels" in text
    with pytest.raises(FileNotFoundError):
        ratings.read_ratings(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="allowed are 'categorical', 'linear'"):
        ratings.fit_ratings_model(ratings.simulate_ratings(n_participants=3), level="log")


def test_read_csv_with_comment_header(tmp_path):
    path = tmp_path / "r.csv"
    table = ratings.simulate_ratings(n_participants=3, seed=1)
    path.write_text("# SIMULATED ratings\n" + table.to_csv(index=False))
    back = ratings.read_ratings(path)
    np.testing.assert_allclose(back["rating"], table["rating"])


def _statsmodels_fit(table, slopes):
    data = table.assign(_all=1, _slope=table["level"] - table["level"].unique().mean())
    vc = {"participant": "0 + C(participant)", "speaker": "0 + C(speaker)"}
    if slopes:
        vc.update({"participant slope of level": "0 + C(participant):_slope", "speaker slope of level": "0 + C(speaker):_slope"})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return smf.mixedlm("rating ~ I(level - 1)", data, groups="_all", re_formula="0", vc_formula=vc).fit(reml=True)


def test_crossed_reml_matches_statsmodels_mixedlm():
    """The REML fit (lme4's formulation) against statsmodels' MixedLM on the same crossed model."""
    table = ratings.simulate_ratings(n_participants=10, speakers=["a", "b", "c", "d", "e"], seed=4, round_to_scale=False)
    ours = ratings.fit_ratings_model(table, level="linear", random_effects="intercepts")
    theirs = _statsmodels_fit(table, slopes=False)
    np.testing.assert_allclose(ours.fe_params.values, theirs.fe_params.values, atol=1e-4)
    np.testing.assert_allclose(ours.bse_fe.values, theirs.bse_fe.values, rtol=1e-3)
    vc = ours.variance_components().set_index("grouping")["variance"]
    np.testing.assert_allclose([vc["participant"], vc["speaker"]], theirs.vcomp, rtol=1e-2)
    assert vc["residual"] == pytest.approx(theirs.scale, rel=1e-3)


def test_maximal_model_criterion_is_statsmodels_reml_and_at_least_as_good():
    """With random slopes: our REML criterion at statsmodels' estimates is statsmodels' own -2 log
    likelihood (the criterion is the same function), and our optimum is no worse than theirs."""
    from dynmodel import mixed_model

    table = ratings.simulate_ratings(n_participants=8, speakers=["a", "b", "c", "d"], seed=7,
                                     participant_slope_sd=0.4, speaker_slope_sd=0.4, round_to_scale=False)
    ours = ratings.fit_ratings_model(table, level="linear")
    assert ours.formula == "rating ~ I(level - 1) + (1 + level || participant) + (1 + level || speaker)"
    theirs = _statsmodels_fit(table, slopes=True)
    data = table.assign(_slope=table["level"] - table["level"].unique().mean())
    comps = {"participant": (data.participant.values, np.ones(len(data))), "speaker": (data.speaker.values, np.ones(len(data))),
             "participant slope of level": (data.participant.values, data._slope.values),
             "speaker slope of level": (data.speaker.values, data._slope.values)}
    Z, owner = mixed_model._design(comps, len(data))
    X = np.column_stack([np.ones(len(data)), data.level.values - 1.0])
    y = data.rating.values
    products = (Z.T @ Z, Z.T @ X, Z.T @ y, X.T @ X, X.T @ y, float(y @ y), len(y))
    sm_var = dict(zip(theirs.model.exog_vc.names, theirs.vcomp))
    theta = np.sqrt(np.array([sm_var[name] for name in comps]) / theirs.scale)
    assert mixed_model._profiled(theta, products, owner) == pytest.approx(-2 * theirs.llf, abs=1e-3)
    assert ours.fit.criterion <= -2 * theirs.llf + 1e-6


def test_maximal_model_that_does_not_converge_is_simplified_with_a_warning():
    from dynmodel.exceptions import ModelSimplifiedWarning

    table = ratings.simulate_ratings(n_participants=8, speakers=["a", "b", "c"], seed=2)
    with pytest.warns(ModelSimplifiedWarning, match="dropped the random slope of level by speaker"):
        result = ratings.fit_ratings_model(table, _maxiter=1)
    assert result.simplified[0] == "the random slope of level by speaker"
    assert "dropped" in result.summary().as_text()
