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
    assert row["p-value"] < 1e-6
    vc = result.variance_components().set_index("grouping")["variance"]
    assert 0.2 < vc["participant"] < 1.0  # simulated SD 0.7 -> variance 0.49


def test_balanced_design_matches_fixed_effects_ols():
    """In a balanced design the mixed model's level effects equal OLS with participant and
    speaker dummies: an independent check of the model statsmodels was asked to fit."""
    table = ratings.simulate_ratings(n_participants=10, seed=5)
    mixed = ratings.fit_ratings_model(table).fit.fe_params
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
