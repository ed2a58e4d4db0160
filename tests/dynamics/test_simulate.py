import numpy as np
import pytest
from scipy.stats import binom

from dynmodel.dynamics.simulate import simulate_aligned


def test_a_real_trajectory_as_the_content():
    """template=: every sequence says the template's movement (at its own pace and amplitude);
    with no timing or amplitude variation and no noise, each is the template resampled."""
    t = np.linspace(0, 1, 60)
    template = np.column_stack([np.sin(6 * t), np.cos(9 * t) ** 3, t ** 2, np.ones(60)])
    aligned, trajectories = simulate_aligned(n_sequences=4, n_frames=60, seed=3, template=template, noise=0.0,
                                             timing_sd=0.0, speed_sd=0.0, amplitude_sd=0.0)
    for name in aligned.sequence.values:
        said = trajectories["trajectory"].sel(sequence=name).values[:60]
        for m in range(3):  # the template's mode m, centred and scaled (on the continuous curve)
            assert np.corrcoef(said[:, m], template[:, m])[0, 1] > 0.99999
        assert np.abs(said.mean(0)).max() < 0.05 and np.allclose(np.sqrt((said ** 2).mean(0)), 1.0, atol=0.05)
    assert aligned.attrs["content"] == "template"
    # the same seed without a template: the same timing and amplitude coefficients, other content
    other, _ = simulate_aligned(n_sequences=4, n_frames=60, seed=3, noise=0.0, timing_sd=0.0, speed_sd=0.0,
                                amplitude_sd=0.0)
    assert other.attrs["content"] == "synthetic"
    assert not np.allclose(other["trajectory"].values, aligned["trajectory"].values)
    np.testing.assert_allclose(other.attrs["coefficient_norm"], aligned.attrs["coefficient_norm"])


@pytest.mark.parametrize("template, match", [
    (np.zeros((10,)), "must be a \\(frame, mode\\) array"),
    (np.zeros((10, 2)), "at least 4 frames and n_modes = 3"),
    (np.full((10, 3), np.nan), "NaN or infinite frames"),
    (np.ones((10, 3)), "constant mode"),
])
def test_bad_templates_are_refused_with_a_reason(template, match):
    with pytest.raises(ValueError, match=match):
        simulate_aligned(n_sequences=3, template=template)


def test_contamination_shifts_each_sequence_independently_with_its_rate():
    """contamination=(rate, part, size): the contaminated sequences are those named in attrs, each
    carries the planted shift (every timing coefficient at least `size` SD out, so its norm is at
    least size * sqrt(3)), and the share contaminated over many sequences is the rate."""
    aligned, _ = simulate_aligned(n_sequences=400, n_frames=12, seed=5, contamination=(0.25, "timing", 5.0))
    names = list(aligned.sequence.values)
    hit = np.isin(names, aligned.attrs["contaminated"].split(","))
    norms = aligned.attrs["coefficient_norm"]
    assert norms[hit].min() >= 5.0 * np.sqrt(3)
    assert np.quantile(norms[~hit], 0.99) < 5.0  # a 7-coefficient Gaussian norm: 99 % below 4.3
    # 400 independent draws at rate 0.25: a 99.9 % binomial interval holds the count
    lo, hi = binom.ppf([0.0005, 0.9995], 400, 0.25)
    assert lo <= hit.sum() <= hi
    assert "contaminated (rate 0.25, timing +5 SD)" in aligned.attrs["population"]


def test_contamination_with_one_hit_is_a_plant_at_that_index():
    """With rate 1 every sequence gets the plant's shift; with rate 0 none (the population is
    Gaussian: no norm as far as a planted one's)."""
    every, _ = simulate_aligned(n_sequences=6, seed=2, contamination=(1.0, "amplitude", 4.0))
    assert every.attrs["contaminated"] == "s1,s2,s3,s4,s5,s6"
    assert every.attrs["coefficient_norm"].min() >= 4.0 * np.sqrt(3)
    none, _ = simulate_aligned(n_sequences=6, seed=2, contamination=(0.0, "amplitude", 4.0))
    assert none.attrs["contaminated"] == "" and none.attrs["coefficient_norm"].max() < 4.0 * np.sqrt(3)


@pytest.mark.parametrize("kwargs, match", [
    ({"contamination": (1.5, "timing", 5.0)}, "rate in \\[0, 1\\]"),
    ({"contamination": (0.1, "timing")}, "must be \\(rate, part, size\\)"),
    ({"contamination": (0.1, "speed", 5.0)}, "contamination\\[1\\]"),
    ({"contamination": (0.1, "timing", 5.0), "plant": (0, "timing", 5.0)}, "not both"),
])
def test_bad_contamination_is_refused_with_a_reason(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_aligned(n_sequences=3, **kwargs)
