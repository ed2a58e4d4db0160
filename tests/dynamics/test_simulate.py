import numpy as np
import pytest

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
