import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
import scipy.ndimage
from skimage.transform import PiecewiseAffineTransform, warp as sk_warp

from dynmodel.face.warp import (delaunay_triangles, piecewise_affine_warp, reference_frame, sample_texture,
                                texture_image, warp_to_shape)


def _smooth_image(rng, h, w, channels=3):
    noise = rng.normal(size=(h, w, channels))
    img = scipy.ndimage.gaussian_filter(noise, sigma=(6, 6, 0))
    img = (img - img.min()) / (img.max() - img.min()) * 255
    return img.astype(np.float32)


@pytest.fixture
def face_shape(one_clip):
    return one_clip["landmarks"].values[0, 10].astype(float)


def test_warp_to_shape_and_back_recovers_the_texture(rng, face_shape):
    frame = reference_frame(face_shape - face_shape.min(axis=0), scale=1.0)
    texture = sample_texture(_smooth_image(rng, frame.height, frame.width), frame.shape, frame)
    target = face_shape + rng.normal(scale=1.5, size=face_shape.shape)  # a deformed face in a 288x360 image
    patch, coverage, (y0, x0) = warp_to_shape(texture_image(texture, frame), target, frame, 288, 360)
    image = np.zeros((288, 360, 3), np.float32)
    image[y0:y0 + patch.shape[0], x0:x0 + patch.shape[1]] = patch
    back = sample_texture(image, target, frame)
    # away from the outline (where bilinear reads pixels outside the face) only interpolation error is left
    inside = scipy.ndimage.binary_erosion(frame.mask, iterations=3)[frame.pixel_rows, frame.pixel_cols]
    err = np.abs(back - texture)[inside]
    assert err.mean() < 0.5 and err.max() < 6.0  # grey levels of 0-255


def test_image_warp_matches_scikit_image(rng, face_shape):
    src = face_shape
    # a similarity (which keeps the Delaunay triangles, so scikit-image triangulates as we do) and jitter
    c, s = 1.15 * np.cos(0.08), 1.15 * np.sin(0.08)
    centre = src.mean(axis=0)
    dst = (src - centre) @ np.array([[c, s], [-s, c]]) + centre + [6.0, -4.0]
    dst = dst + rng.normal(scale=0.05, size=dst.shape)
    tris = delaunay_triangles(dst)
    if not np.array_equal(np.sort(np.sort(tris, 1), 0), np.sort(np.sort(delaunay_triangles(src), 1), 0)):
        pytest.skip("the perturbation changed the Delaunay triangulation")
    image = _smooth_image(rng, 288, 360, 1)[..., 0]
    ours, coverage = piecewise_affine_warp(image, src, dst, triangles=tris)
    # output -> input map, triangulated on dst (as ours)
    if hasattr(PiecewiseAffineTransform, "from_estimate"):
        tform = PiecewiseAffineTransform.from_estimate(dst, src)
    else:  # scikit-image < 0.26
        tform = PiecewiseAffineTransform()
        assert tform.estimate(dst, src)
    ref = sk_warp(image.astype(np.float64), tform, order=1, preserve_range=True, cval=np.nan)
    inner = scipy.ndimage.binary_erosion(coverage, iterations=2) & np.isfinite(ref)
    assert inner.sum() > 5000
    np.testing.assert_allclose(ours[inner], ref[inner], atol=1e-2)


def test_sampling_a_linear_image_is_exact(rng, face_shape):
    frame = reference_frame(face_shape, scale=1.0)
    yy, xx = np.mgrid[0:288, 0:360].astype(np.float32)
    image = np.stack([xx, yy, xx + 2 * yy], axis=-1) / 4
    shape = face_shape + rng.normal(scale=2.0, size=face_shape.shape)
    pos = frame.sampler @ shape
    tex = sample_texture(image, shape, frame)
    np.testing.assert_allclose(tex[:, 0], pos[:, 0] / 4, atol=2e-3)
    np.testing.assert_allclose(tex[:, 1], pos[:, 1] / 4, atol=2e-3)


def test_barycentric_sampler_reproduces_the_reference_pixels(face_shape):
    frame = reference_frame(face_shape, scale=0.8)
    pos = frame.sampler @ frame.shape
    np.testing.assert_allclose(pos[:, 0], frame.pixel_cols, atol=1e-9)
    np.testing.assert_allclose(pos[:, 1], frame.pixel_rows, atol=1e-9)
    assert frame.mask.sum() == frame.n_pixels


def test_bad_shapes(face_shape):
    frame = reference_frame(face_shape)
    img = np.zeros((50, 50, 3), np.uint8)
    with pytest.raises(ValueError, match="different sizes"):
        sample_texture(img, face_shape[:49], frame)
    nan = face_shape.copy()
    nan[3] = np.nan
    with pytest.raises(ValueError, match="no face"):
        sample_texture(img, nan, frame)
    with pytest.raises(ValueError, match="triangles"):
        reference_frame(face_shape, triangles=np.array([[0, 1, 99]]))


@settings(max_examples=15, deadline=None)
@given(st.integers(-20, 20), st.integers(-20, 20), st.integers(0, 2**32 - 1))
def test_a_whole_pixel_shift_moves_the_image(dx, dy, seed):
    rng = np.random.default_rng(seed)
    src = rng.uniform(60, 200, size=(12, 2))
    image = rng.uniform(0, 255, size=(256, 256)).astype(np.float32)
    warped, coverage = piecewise_affine_warp(image, src, src + [dx, dy])
    rows, cols = np.nonzero(coverage)
    np.testing.assert_allclose(warped[rows, cols], image[rows - dy, cols - dx], atol=1e-3)
