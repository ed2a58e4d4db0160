"""The Fig. 1 style alignment figure."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from dynmodel.report.figures.dtw import alignment_figure, projection_for_plot


def test_alignment_figure_draws_every_path(tmp_path):
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(20, 3)).cumsum(0), rng.normal(size=(25, 3)).cumsum(0)
    diag = np.stack([np.r_[np.arange(20), np.full(5, 19)], np.arange(25)], axis=1)
    other = np.stack([np.r_[np.zeros(5, int), np.arange(20)], np.arange(25)], axis=1)
    fig = alignment_figure(x, y, {"a": diag, "b": other}, names=("s1", "s2"), fps=25.0, title="t")
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 5  # original, two warped, matrix, colour bar
    matrix_ax = fig.axes[3]
    assert [line.get_label() for line in matrix_ax.get_lines()] == ["a", "b"]
    fig.savefig(tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 1000


def test_projection_is_the_first_principal_component():
    t = np.linspace(0, 1, 50)
    direction = np.array([3.0, 4.0]) / 5
    x = np.sin(6 * t)[:, None] * direction + 2.0  # a rank-one signal along `direction`
    sx, sy, what = projection_for_plot(x, x[:30])
    assert what == "first principal component"
    assert abs(np.corrcoef(sx, np.sin(6 * t))[0, 1]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(sy, sx[:30])
    assert projection_for_plot(x, x, feature=1)[0] is not None
    with pytest.raises(ValueError, match="Invalid value for 'feature'"):
        projection_for_plot(x, x, feature=2)


def test_bad_paths():
    x = np.zeros(5)
    with pytest.raises(ValueError, match="must run from \\(0, 0\\) to \\(4, 4\\)"):
        alignment_figure(x, x, np.array([[0, 0], [3, 3]]))
    with pytest.raises(ValueError, match="shape \\(K, 2\\)"):
        alignment_figure(x, x, np.zeros(3))
    with pytest.raises(ValueError, match="'paths' is empty"):
        alignment_figure(x, x, {})
