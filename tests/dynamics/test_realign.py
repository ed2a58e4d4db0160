import numpy as np
import pytest
import scipy.stats as st
import xarray as xr

import dynmodel as dm
from dynmodel import _dims as D
from dynmodel.alignment.common import PIPELINE_DEFAULTS, align_to_common_time_base
from dynmodel.dynamics import DynamicsModel, simulate_aligned, typicality
from dynmodel.dynamics.realign import can_realign, leave_one_out_alignments
from dynmodel.dynamics.typicality import _isotropic_rows


@pytest.fixture(scope="module")
def aligned():
    _, trajectories = simulate_aligned(n_sequences=7, seed=12)
    return dm.align(trajectories, features="face", smoothing=0)


def test_leave_one_out_alignment_is_dm_align_without_the_sequence(aligned):
    """The shared-warp construction equals aligning the others from scratch with dm.align."""
    cases = leave_one_out_alignments(aligned)
    names = [str(s) for s in aligned.sequence.values]
    for left_out in (aligned.attrs["reference"], names[-1]):
        others = aligned.source_trajectory.sel(sequence=[n for n in names if n != left_out])
        traj = others.to_dataset(name="trajectory").assign(n_frames=aligned.n_frames.sel(sequence=others.sequence))
        direct = align_to_common_time_base(traj.assign_attrs(fps=aligned.attrs["fps"]),
                                           consensus=PIPELINE_DEFAULTS["consensus"])
        case = cases[left_out]
        assert case.others.attrs["reference"] == direct.attrs["reference"]
        np.testing.assert_allclose(case.others.time_map.values, direct.time_map.values, atol=1e-9)
        np.testing.assert_allclose(case.others.trajectory.values, direct.trajectory.values, atol=1e-9)
        # the left-out sequence on the others' time base, along its own cheapest path
        assert len(case.time_map) == direct.sizes[D.REF_FRAME] and (np.diff(case.time_map) > 0).all()
    # the reference is judged as a newcomer: aligned to another reference, with its own errors
    ref_case = cases[aligned.attrs["reference"]]
    assert ref_case.others.attrs["reference"] != aligned.attrs["reference"] and "→" in ref_case.path


def test_typicality_judges_on_shortest_paths_even_after_consensus_alignment(aligned):
    """dm.align averages routes by default; typicality's re-alignment takes the shortest paths
    (the consensus pulls every map towards the group's and the null no longer matches)."""
    assert aligned.attrs["consensus"]  # the default of dm.align
    names = [str(s) for s in aligned.sequence.values]
    left_out = names[2]
    cases = leave_one_out_alignments(aligned, consensus=False)
    others = aligned.source_trajectory.sel(sequence=[n for n in names if n != left_out])
    traj = others.to_dataset(name="trajectory").assign(n_frames=aligned.n_frames.sel(sequence=others.sequence))
    direct = align_to_common_time_base(traj.assign_attrs(fps=aligned.attrs["fps"]), consensus=False)
    np.testing.assert_allclose(cases[left_out].others.time_map.values, direct.time_map.values, atol=1e-9)
    averaged = leave_one_out_alignments(aligned)[left_out]  # as dm.align did: consensus routes
    assert not np.allclose(averaged.others.time_map.values, direct.time_map.values, atol=1e-3)
    table = typicality(DynamicsModel(), aligned, n_bootstrap=99, realign_step_pattern=None).to_dataframe()
    np.testing.assert_allclose(table["frozen frames"].values, [cases[n].frozen_fraction for n in names])
    assert table.attrs["realign_step_pattern"] == "symmetric1"
    # by default (Gaussian nulls) the re-alignment uses symmetricP1; with tails= dm.align's
    judged = leave_one_out_alignments(aligned, consensus=False, step_pattern="symmetricP1")
    table = typicality(DynamicsModel(), aligned, n_bootstrap=99).to_dataframe()
    np.testing.assert_allclose(table["frozen frames"].values, [judged[n].frozen_fraction for n in names])
    assert table.attrs["realign_step_pattern"] == "symmetricP1"
    table = typicality(DynamicsModel(), aligned, n_bootstrap=99, tails=3).to_dataframe()
    np.testing.assert_allclose(table["frozen frames"].values, [cases[n].frozen_fraction for n in names])
    assert table.attrs["realign_step_pattern"] == "symmetric1"
    with pytest.raises(ValueError, match="realign_step_pattern"):
        typicality(DynamicsModel(), aligned, n_bootstrap=99, realign_step_pattern="P1")
    with pytest.raises(ValueError, match="consensus"):
        leave_one_out_alignments(aligned, consensus="yes")


def test_realignment_with_another_step_pattern_is_dm_align_with_it(aligned):
    """Typicality re-aligns with symmetricP1 (typicality module, item 14) whatever dm.align used:
    the others' time base is then exactly what dm.align(step_pattern="symmetricP1") makes of them."""
    assert aligned.attrs["step_pattern"] == "symmetric1"
    names = [str(s) for s in aligned.sequence.values]
    left_out = names[4]
    cases = leave_one_out_alignments(aligned, consensus=False, step_pattern="symmetricP1")
    others = aligned.source_trajectory.sel(sequence=[n for n in names if n != left_out])
    traj = others.to_dataset(name="trajectory").assign(n_frames=aligned.n_frames.sel(sequence=others.sequence))
    direct = align_to_common_time_base(traj.assign_attrs(fps=aligned.attrs["fps"]), consensus=False,
                                       step_pattern="symmetricP1")
    np.testing.assert_allclose(cases[left_out].others.time_map.values, direct.time_map.values, atol=1e-9)
    as_aligned = leave_one_out_alignments(aligned, consensus=False)[left_out]
    assert not np.allclose(as_aligned.others.time_map.values, direct.time_map.values, atol=1e-3)
    with pytest.raises(ValueError, match="step_pattern"):
        leave_one_out_alignments(aligned, step_pattern="symmetric3")


def test_realignment_falls_back_to_dm_aligns_step_pattern_and_says_so():
    """symmetricP1 cannot align a clip more than about twice as long as another: the
    re-alignment then takes dm.align's step pattern, warns, and the table records it."""
    from dynmodel.exceptions import QualityWarning

    from dynmodel.datasets import sequence_array, trajectories_dataset

    _, trajectories = simulate_aligned(n_sequences=6, seed=4, n_frames=40)
    arrays = {str(n): sequence_array(trajectories, str(n), "trajectory") for n in trajectories.sequence.values}
    first = arrays["s1"]  # the first clip again, stretched to 2.5 times its length
    f = np.linspace(0, len(first) - 1, int(2.5 * len(first)))
    arrays["long"] = np.stack([np.interp(f, np.arange(len(first)), first[:, m]) for m in range(first.shape[1])], 1)
    both = trajectories_dataset(arrays, fps=25.0, space=trajectories.attrs.get("space", "shape"))
    aligned = dm.align(both, features="face", smoothing=0)
    with pytest.warns(QualityWarning, match="without a warping path.*'long'"):
        table = typicality(DynamicsModel(), aligned, n_bootstrap=99).to_dataframe()
    assert table.attrs["realign_step_pattern"] == "symmetric1"
    assert "twice as long" in table.attrs["dynmodel_warnings"]  # recorded, as every fallback


def test_typicality_realigns_when_it_can(aligned):
    assert can_realign(aligned)
    result = typicality(DynamicsModel(), aligned, n_bootstrap=99)
    assert result.realigned and "made without it" in result.summary().as_text()
    table = result.to_dataframe()
    assert (table["alignment path"].str.contains("→")).all()  # nobody is judged on its own frames
    assert table["in plain words"].str.match("(not )?flagged").all()
    # without the stored source trajectories it cannot, and says so
    with pytest.raises(ValueError, match="cannot be re-aligned"):
        typicality(DynamicsModel(), aligned.drop_vars("source_trajectory"), n_bootstrap=99, realign=True)
    # by default it falls back to the given time base, warns, and records it
    from dynmodel.exceptions import QualityWarning

    with pytest.warns(QualityWarning, match="given time base"):
        given = typicality(DynamicsModel(), aligned.drop_vars("source_trajectory"), n_bootstrap=99)
    assert not given.realigned and "QualityWarning: typicality judged" in given.table.attrs["dynmodel_warnings"]


def test_bartlett_rows_have_the_inner_products_of_isotropic_rows():
    rng = np.random.default_rng(0)
    a = _isotropic_rows(rng, 4000, 5, 40)
    b = rng.standard_normal((4000, 5, 40))
    ga, gb = a @ a.transpose(0, 2, 1), b @ b.transpose(0, 2, 1)
    for i, j in ((0, 0), (4, 4), (0, 3), (2, 4)):
        assert st.ks_2samp(ga[:, i, j], gb[:, i, j]).pvalue > 1e-3


@pytest.mark.slow
def test_realignment_with_the_default_audio_and_smoothed_features_is_dm_align_without_the_sequence():
    """dm.align's defaults compare MFCCs of each clip's own audio with smoothed face features; the
    leave-one-out re-alignment recomputes the same features (standardised once, over all
    sequences) and aligns the others among themselves on them exactly as dm.align does."""
    from dynmodel.alignment.common import PIPELINE_DEFAULTS, alignment_features

    import dynmodel as dm
    from dynmodel.landmarks.formats import load_grid_landmarks

    landmarks = dm.interpolate_gaps(load_grid_landmarks(["lbbc2a", "swiz3n", "brbk7n", "pwij3p", "sbia1a"]))
    models = dm.fit_face_models(landmarks, progress=False)
    trajectories = dm.project(models, landmarks, space="motion")
    aligned = dm.align(trajectories)  # the defaults: audio+face, Savitzky-Golay 9
    assert "audio" in aligned.attrs["features"] and can_realign(aligned)
    cases = leave_one_out_alignments(aligned)
    left_out = aligned.attrs["reference"]
    feats = alignment_features(trajectories, PIPELINE_DEFAULTS["features"], PIPELINE_DEFAULTS["audio_balance"],
                               PIPELINE_DEFAULTS["smoothing"])
    others = [s for s in trajectories.sequence.values if s != left_out]
    direct = align_to_common_time_base(feats.sel(sequence=others), consensus=PIPELINE_DEFAULTS["consensus"])
    case = cases[left_out]
    assert case.others.attrs["reference"] == direct.attrs["reference"]
    np.testing.assert_allclose(case.others.time_map.values, direct.time_map.values, atol=1e-9)
    result = typicality(DynamicsModel(), aligned, n_bootstrap=99)
    assert result.realigned


def test_typicality_takes_its_number_of_modes_from_the_shortest_path_time_maps():
    """The consensus maps of dm.align vary less than the shortest-path maps every member is judged
    on, so a model fitted on them keeps fewer modes (here 5 against 6); the number of modes of the
    distance comes from all sequences re-aligned on shortest paths (typicality module, item 10)."""
    from dynmodel.dynamics.realign import realignments

    _, trajectories = simulate_aligned(n_sequences=11, seed=1)
    aligned = dm.align(trajectories, features="face", smoothing=0)
    everyone, cases = realignments(aligned, consensus=False)
    direct = align_to_common_time_base(trajectories, consensus=False)
    assert everyone.attrs["reference"] == direct.attrs["reference"] == aligned.attrs["reference"]
    np.testing.assert_allclose(everyone.time_map.values, direct.time_map.values, atol=1e-9)
    assert list(cases) == [str(s) for s in aligned.sequence.values]
    on_consensus = DynamicsModel(min_rate=0.45).fit(aligned).n_modes_
    on_shortest_paths = DynamicsModel(min_rate=0.45).fit(everyone).n_modes_
    assert on_consensus < on_shortest_paths <= 7
    table = typicality(DynamicsModel(), aligned, n_bootstrap=99, realign_step_pattern=None).to_dataframe()
    assert (table["modes used"] == on_shortest_paths).all() and table.attrs["realign_step_pattern"] == "symmetric1"
    # re-aligned with symmetricP1 (the default), all sequences and each set without one
    everyone_p1, _ = realignments(aligned, consensus=False, step_pattern="symmetricP1")
    table = typicality(DynamicsModel(), aligned, n_bootstrap=99).to_dataframe()
    assert (table["modes used"] == min(DynamicsModel(min_rate=0.45).fit(everyone_p1).n_modes_, 7)).all()
