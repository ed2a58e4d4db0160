"""The common time base and transfer of timing."""

import numpy as np
import pytest
import xarray as xr

from dynmodel import schema
from dynmodel.alignment import graph as G
from dynmodel.alignment import timemap as tm
from dynmodel.alignment.common import METHODS, align_to_common_time_base, transfer_timing
from dynmodel.alignment.synthetic import synthetic_family
from dynmodel.datasets import trajectories_dataset
from dynmodel.io import store


@pytest.fixture(scope="module")
def family():
    return synthetic_family(n_sequences=5, n_frames=40, seed=2)


@pytest.fixture(scope="module")
def aligned(family):
    return align_to_common_time_base(family.trajectories, reference="s2", method="gwddtw", weights="auto")


def test_aligned_dataset_is_valid_and_round_trips(aligned, tmp_path):
    assert schema.check(aligned, "aligned") == []
    path = store.save_dataset(aligned, tmp_path / "aligned.nc", kind="aligned")
    back = store.open_dataset(path)
    xr.testing.assert_identical(back, aligned)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_gives_increasing_pinned_maps(family, method):
    ds = align_to_common_time_base(family.trajectories, reference="s2", method=method)
    assert schema.check(ds, "aligned") == []
    n_ref = int(family.trajectories.n_frames.sel(sequence="s2"))
    assert ds.sizes["ref_frame"] == n_ref and ds.attrs["reference"] == "s2"
    for name in family.names:
        h = ds.time_map.sel(sequence=name).values
        n = int(ds.n_frames.sel(sequence=name))
        assert (np.diff(h) > 0).all() and h[0] == 0 and h[-1] == pytest.approx(n - 1)
        # the trajectory on the common time base is the original resampled at the time map
        x = family.trajectories.trajectory.sel(sequence=name).values[:n]
        np.testing.assert_allclose(ds.trajectory.sel(sequence=name).values, tm.resample(x, h))
    # the reference is itself, unchanged
    np.testing.assert_array_equal(ds.time_map.sel(sequence="s2").values, np.arange(n_ref))
    assert ds.path.sel(sequence="s2").item() == "s2" and ds.cost.sel(sequence="s2").item() == 0
    assert ds.attrs["alignment"] == method


def test_paths_follow_the_shortest_path_tree(family, aligned):
    g = G.alignment_graph(family.trajectories, weights="auto")
    tree = G.shortest_path_tree(g, "s2")
    for name in family.names:
        assert aligned.path.sel(sequence=name).item() == G.path_text(tree[name][0])
        assert aligned.cost.sel(sequence=name).item() == pytest.approx(tree[name][1])
    np.testing.assert_allclose(aligned.edge_cost.values, g.cost)
    # the same graph passed in gives the same dataset
    again = align_to_common_time_base(family.trajectories, reference="s2", graph=g)
    xr.testing.assert_identical(again, aligned)


def test_reference_defaults_to_the_medoid(family):
    g = G.alignment_graph(family.trajectories, weights="auto")
    ds = align_to_common_time_base(family.trajectories, graph=g)
    assert ds.attrs["reference"] == G.medoid(g)


def test_alignment_beats_linear_stretching_on_exact_warps():
    fam = synthetic_family(n_sequences=4, n_frames=50, gain_spread=0.0, offset_spread=0.0, drift=0.0,
                           noise=0.0, seed=5)
    err = {}
    for method in ("linear", "dtw", "gwddtw"):
        ds = align_to_common_time_base(fam.trajectories, reference="s1", method=method,
                                       **({} if method == "linear" else {"step_pattern": "symmetric2"}))
        err[method] = np.mean([np.abs(ds.time_map.sel(sequence=s).values - fam.true_time_map("s1", s)).mean()
                               for s in fam.names[1:]])
    assert err["dtw"] < 0.5 < 1.0 < err["linear"]
    # the derivative terms do not help on pure warps (the derivatives' amplitudes change with the
    # rate of the warp), but the result is still far better than stretching
    assert err["gwddtw"] < err["linear"] / 2


def test_transfer_timing_has_the_timing_length(family, aligned):
    n_timing = int(family.trajectories.n_frames.sel(sequence="s4"))
    truth = family.true_time_map("s4", "s1")  # s1's frame at each frame of s4
    direct = transfer_timing(family.trajectories, content="s1", timing="s4")
    through = transfer_timing(aligned, content="s1", timing="s4")
    for out in (direct, through):
        assert schema.check(out, "manipulated") == []
        assert out.sizes["frame"] == n_timing and int(out.n_frames[0]) == n_timing
        assert out.sequence.values.tolist() == ["s1"]
        h = out.time_map.values[0]
        assert (np.diff(h) > 0).all()
        assert np.abs(h - truth).mean() < 2.0
    assert direct.attrs["path"].startswith("s1") and direct.attrs["path"].endswith("s4")
    assert through.attrs["path"].startswith("s1") and through.attrs["path"].endswith("s4")
    # content from the original trajectory, resampled at the time map
    x = family.trajectories.trajectory.sel(sequence="s1").values[: int(family.trajectories.n_frames[0])]
    np.testing.assert_allclose(direct.trajectory.values[0], tm.resample(x, direct.time_map.values[0]))
    # a sequence on its own timing is itself
    n3 = int(family.trajectories.n_frames[2])
    x3 = family.trajectories.trajectory.sel(sequence="s3").values[:n3]
    same = transfer_timing(family.trajectories, content="s3", timing="s3")
    np.testing.assert_allclose(same.time_map.values[0], np.arange(n3))
    np.testing.assert_allclose(same.trajectory.values[0], x3)
    # through an aligned dataset: the content comes back from the common time base
    same = transfer_timing(aligned, content="s3", timing="s3")
    np.testing.assert_allclose(same.time_map.values[0], np.arange(n3))
    back = tm.invert(aligned.time_map.sel(sequence="s3").values, n3)
    np.testing.assert_allclose(same.trajectory.values[0], tm.resample(aligned.trajectory.sel(sequence="s3").values, back))


def test_missing_frames_are_filled_and_counted():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 30)[:, None]
    x = np.sin(6 * t) + [0.0, 1.0]
    y = np.sin(6 * t**1.4) + [0.0, 1.0] + 0.01 * rng.normal(size=(30, 2))
    y[7] = np.nan
    ds = trajectories_dataset({"x": x, "y": y[:-3]}, fps=25.0)
    out = align_to_common_time_base(ds, reference="x", method="wddtw")
    assert out.attrs["filled_frames"] == 1
    assert np.isfinite(out.trajectory.values).all()
    assert schema.check(out, "aligned") == []


def test_bad_arguments(family):
    ds = family.trajectories
    with pytest.raises(ValueError, match="'method'.*'gdtw'"):
        align_to_common_time_base(ds, method="gdtw")
    with pytest.raises(ValueError, match="does not take weights"):
        align_to_common_time_base(ds, method="dtw", weights=(1, 1, 0))
    with pytest.raises(ValueError, match="'reference'"):
        align_to_common_time_base(ds, reference="nobody")
    with pytest.raises(ValueError, match="three non-negative"):
        align_to_common_time_base(ds, method="wddtw", weights=(1, -1, 0))
    with pytest.raises(ValueError, match="'content'"):
        transfer_timing(ds, content="nobody", timing="s1")
    with pytest.raises(TypeError, match="trajectories dataset"):
        align_to_common_time_base(xr.Dataset())
    with pytest.raises(ValueError, match="'graph' has sequences"):
        g = G.alignment_graph({"a": np.arange(5.0), "b": np.arange(6.0)}, weights=(1, 0, 0))
        align_to_common_time_base(ds, graph=g)


def _standin_motion(landmarks, n_modes=3):
    """Stand-in face space for the real clips (no dependency on dynmodel.face): per-sequence
    centred, scale-normalised mouth+jaw+brow landmarks, identity (mean shape) removed, pooled PCA."""
    from sklearn.decomposition import PCA

    from dynmodel.datasets import iter_sequences

    keep = np.isin(landmarks["region"].values, ("mouth", "jaw", "brows"))
    moves = {}
    for name, x in iter_sequences(landmarks, "landmarks"):
        x = x[:, keep]
        x = x - x.mean(axis=1, keepdims=True)  # NaN frames stay NaN
        mean = np.nanmean(x, axis=0)
        moves[name] = ((x - mean) / np.sqrt((mean**2).sum(axis=1).mean())).reshape(len(x), -1)
    pooled = np.concatenate([m[np.isfinite(m).all(axis=1)] for m in moves.values()])
    pca = PCA(n_components=n_modes, svd_solver="full").fit(pooled)
    out = {}
    for name, m in moves.items():
        t = np.full((len(m), n_modes), np.nan)
        ok = np.isfinite(m).all(axis=1)
        t[ok] = pca.transform(m[ok])
        out[name] = t
    return trajectories_dataset(out, fps=float(landmarks.attrs["fps"]), space="stand-in motion")


def test_the_eleven_grid_clips_on_one_time_base(tmp_path):
    from dynmodel.landmarks.formats import load_grid_landmarks

    trajectories = _standin_motion(load_grid_landmarks())
    aligned = align_to_common_time_base(trajectories)  # graph DTW, automatic weights, medoid
    ref = aligned.attrs["reference"]
    assert aligned.sizes["sequence"] == 11 and aligned.sizes["ref_frame"] == 75
    assert aligned.attrs["filled_frames"] == 1  # the one frame dlib missed
    assert all(p.endswith(ref) for p in aligned.path.values)
    assert (np.diff(aligned.time_map.values, axis=1) > 0).all()
    # after alignment the first mode agrees across speakers better than under linear stretching
    linear = align_to_common_time_base(trajectories, reference=ref, method="linear")
    def spread(ds):
        return float(ds.trajectory.sel(mode=1).std("sequence").mean())
    assert spread(aligned) < 0.9 * spread(linear)
    store.save_dataset(aligned, tmp_path / "grid.nc", kind="aligned")
    xr.testing.assert_identical(store.open_dataset(tmp_path / "grid.nc"), aligned)
