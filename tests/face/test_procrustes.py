import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from dynmodel.face.procrustes import apply_pose, generalized_procrustes, similarity_align


def _similarity(shapes, scale, theta, tx, ty):
    return apply_pose(shapes, np.broadcast_to([scale, theta, tx, ty], (len(shapes), 4)))


similarities = st.tuples(st.floats(0.05, 50.0), st.floats(-np.pi, np.pi), st.floats(-500, 500), st.floats(-500, 500))


@settings(max_examples=40, deadline=None)
@given(similarities, st.integers(0, 2**32 - 1))
def test_alignment_is_invariant_to_similarity_transforms(sim, seed):
    rng = np.random.default_rng(seed)
    ref = rng.normal(size=(12, 2))
    shapes = ref + 0.2 * rng.normal(size=(4, 12, 2))
    aligned, _ = similarity_align(shapes, ref)
    moved, _ = similarity_align(_similarity(shapes, *sim), ref)
    np.testing.assert_allclose(moved, aligned, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(st.lists(similarities, min_size=5, max_size=5), st.integers(0, 2**32 - 1))
def test_generalized_procrustes_mean_is_invariant_to_each_shapes_pose(sims, seed):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(10, 2))
    shapes = base + 0.1 * rng.normal(size=(5, 10, 2))
    _, mean, _ = generalized_procrustes(shapes)
    posed = np.stack([_similarity(s[None], *sim)[0] for s, sim in zip(shapes, sims)])
    aligned2, mean2, pose2 = generalized_procrustes(posed)
    # the mean is the same shape (up to the orientation GPA picks): align one to the other
    back, _ = similarity_align(mean2, mean)
    np.testing.assert_allclose(back[0], mean, atol=1e-7)
    np.testing.assert_allclose(apply_pose(aligned2, pose2), posed, atol=1e-8)


def test_alignment_matches_scipy_procrustes(rng):
    ref = rng.normal(size=(20, 2))
    shape = _similarity((ref + 0.05 * rng.normal(size=ref.shape))[None], 3.0, 0.7, 10.0, -4.0)[0]
    mtx1, mtx2, _ = scipy.spatial.procrustes(ref, shape)  # both standardised, mtx2 fitted to mtx1
    ours, _ = similarity_align(shape, mtx1)
    np.testing.assert_allclose(ours[0], mtx2, atol=1e-10)


def test_pose_puts_the_aligned_shape_back(rng):
    shapes = rng.normal(size=(6, 15, 2)) * 40 + 100
    aligned, pose = similarity_align(shapes, rng.normal(size=(15, 2)))
    np.testing.assert_allclose(apply_pose(aligned, pose), shapes, atol=1e-9)


def test_bad_shapes_are_refused(rng):
    with pytest.raises(ValueError, match="NaN"):
        similarity_align(np.full((1, 5, 2), np.nan), rng.normal(size=(5, 2)))
    with pytest.raises(ValueError, match="different sizes"):
        similarity_align(rng.normal(size=(2, 5, 2)), rng.normal(size=(6, 2)))
    with pytest.raises(ValueError, match="one point"):
        similarity_align(np.ones((1, 5, 2)), rng.normal(size=(5, 2)))
