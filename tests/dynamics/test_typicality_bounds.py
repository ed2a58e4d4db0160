"""The bounds of benchmarks/typicality_bounds.py against independent references."""
import importlib.util
from pathlib import Path

import numpy as np
import scipy.stats as st

from dynmodel.dynamics.simulate import simulate_aligned

_path = Path(__file__).parents[2] / "benchmarks" / "typicality_bounds.py"
_spec = importlib.util.spec_from_file_location("typicality_bounds", _path)
bounds = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bounds)


def test_exactly_one_is_the_share_of_simulated_populations_with_one_contaminated_speaker():
    """The bound's P(exactly one) is what simulate_aligned(contamination=...) draws."""
    n, draws = 11, 600
    one = sum(simulate_aligned(n_sequences=n, n_frames=10, seed=s, contamination=(1 / n, "timing", 5.0))[0]
              .attrs["contaminated"].count("s") == 1 for s in range(draws))
    lo, hi = st.binomtest(one, draws).proportion_ci(0.999)
    assert lo <= bounds.exactly_one(n) <= hi
    assert bounds.exactly_one(n) > np.exp(-1) and bounds.exactly_one(30) > np.exp(-1)


def test_contamination_bound_forces_the_family_wise_rate_the_note_quotes():
    table = bounds.contamination_bounds().set_index("sequences")
    np.testing.assert_allclose(table.loc[11, "family-wise forced by 70 % timing power (%)"],
                               70 * (10 / 11) ** 10, rtol=1e-12)
    assert (table["most power with family-wise 7 % (%)"] < 19).all()


def test_norm_oracle_thresholds_match_the_exact_gaussian_one_and_the_t_tail():
    """Gaussian populations: the largest of n chi_7 norms has the exact quantile
    sqrt(chi2_7.ppf(0.93 ** (1/n))); t3 populations need a threshold far beyond it, and at
    n = 30 it lies beyond most 5 SD plants (which at n = 11 it does not)."""
    table = bounds.t_bounds(populations=40_000, seed=3).set_index("sequences")
    for n in (11, 30):
        exact = np.sqrt(st.chi2.ppf(0.93 ** (1 / n), 7))
        assert abs(table.loc[n, "Gaussian populations' threshold (SD)"] - exact) < 0.05
    # the published 7.94 and 10.9 SD (200,000 populations); seeds 3-8 at 40,000 gave 7.88-7.99
    # and 10.90-11.05, and 11-16 % of plants beyond at n = 30 (published 15.6 %)
    assert 7.6 < table.loc[11, "threshold for 7 % family-wise (SD)"] < 8.3
    assert 10.5 < table.loc[30, "threshold for 7 % family-wise (SD)"] < 11.5
    assert table.loc[11, "5 SD timing plant beyond it (%)"] > 99
    assert 8 < table.loc[30, "5 SD timing plant beyond it (%)"] < 22


def test_a_rule_that_reads_the_others_tails_has_both_with_29_others_not_with_10():
    """Part 3's adaptive rule on the true coefficients: with 29 others (203 coefficients) the
    others' kurtosis tells a t3 population from a Gaussian one well enough for the t3 rate and
    the power at once; with 10 others it flags far more t3 populations (the README's claim)."""
    table = bounds.adaptive_tests(null_populations=8_000, populations=800, seed=4, levels=(0.1,))
    table = table.set_index("sequences")
    # published (20,000 / 2,000): 5.0 %, 4.9 %, 91 % at n = 30, 25.5 % at n = 11; seeds 4-8 at
    # this size gave 4.5-6.2 %, 3.6-5.2 %, 88-93 % and 24-27 %
    assert table.loc[30, "family-wise, t3 populations (%)"] < 8
    assert table.loc[30, "family-wise, Gaussian populations (%)"] < 8
    assert table.loc[30, "5 SD timing plant flagged (%)"] > 85
    assert table.loc[11, "family-wise, t3 populations (%)"] > 20
