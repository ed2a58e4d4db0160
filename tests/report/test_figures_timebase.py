"""Figures of the common time base draw from an aligned dataset alone."""

import numpy as np
import pytest

from dynmodel.alignment.common import align_to_common_time_base
from dynmodel.alignment.synthetic import synthetic_family
from dynmodel.report.figures import timebase as F


@pytest.fixture(scope="module")
def data():
    fam = synthetic_family(n_sequences=4, n_frames=30, seed=1)
    return fam.trajectories, align_to_common_time_base(fam.trajectories, reference="s1")


def test_graph_paths_figure_draws_every_tree_edge(data):
    _, aligned = data
    fig = F.graph_paths_figure(aligned)
    ax = fig.axes[0]
    n_arrows = sum(p.count("→") for p in aligned.path.values)
    assert len([c for c in ax.get_children() if c.__class__.__name__ == "Annotation" and c.arrow_patch]) == n_arrows
    assert "s1" in ax.get_title()


def test_time_maps_figure_has_a_panel_per_sequence(data):
    _, aligned = data
    fig = F.time_maps_figure(aligned, columns=2)
    drawn = [ax for ax in fig.axes if ax.lines]
    assert len(drawn) == aligned.sizes["sequence"]
    # the blue line of each panel is the time map
    np.testing.assert_allclose(drawn[1].lines[-1].get_ydata(), aligned.time_map.isel(sequence=1).values)


def test_mode_before_after_figure(data, tmp_path):
    trajectories, aligned = data
    fig = F.mode_before_after_figure(trajectories, aligned, mode=1)
    before, after = fig.axes[:2]
    assert len(before.lines) == aligned.sizes["sequence"] and len(after.lines) == aligned.sizes["sequence"] + 1
    fig.savefig(tmp_path / "m.png")
    with pytest.raises(ValueError, match="'mode'"):
        F.mode_before_after_figure(trajectories, aligned, mode=9)


def test_linear_alignment_has_no_graph_to_draw(data):
    trajectories, _ = data
    with pytest.raises(ValueError, match="edge_cost"):
        F.graph_paths_figure(align_to_common_time_base(trajectories, method="linear"))
