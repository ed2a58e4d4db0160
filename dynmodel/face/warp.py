"""Piecewise-affine warps over a Delaunay triangulation, applied with OpenCV ``remap``.

A :class:`ReferenceFrame` is a shape (normally a model's mean shape, in pixels) with its
triangulation and, computed once, the triangle and barycentric coordinates of every pixel inside
it. Then

- :func:`sample_texture` reads an image's texture inside any shape: the sampling positions are a
  fixed sparse (barycentric) combination of the shape's points, so one sparse product and one
  ``cv2.remap`` per frame;
- :func:`warp_to_shape` draws a reference-frame image into an image at any shape: a numba kernel
  rasterises the shape's triangles and writes, for each covered pixel, where it comes from in the
  reference frame (the triangle's affine map), then one ``cv2.remap``;
- :func:`piecewise_affine_warp` is the general image-to-image warp (``src`` shape onto ``dst``).

Pixel ``(row, col)`` has its centre at ``(x=col, y=row)``, as in OpenCV.

Examples
--------
>>> import numpy as np
>>> from dynmodel.face import warp
>>> square = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0], [10.0, 10.0]])
>>> frame = warp.reference_frame(square)
>>> frame.triangles.shape, frame.n_pixels
((4, 3), 441)
>>> image = np.tile(np.arange(40, dtype=np.float32), (40, 1))[..., None]  # value = x
>>> frame.shape[0]  # the frame puts the square 2 pixels in (pad)
array([2., 2.])
>>> texture = warp.sample_texture(image, square + 5.0, frame)  # the same square at x + 5
>>> bool(np.allclose(texture[:, 0], frame.pixel_cols + 3.0, atol=1e-3))
True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numba
import numpy as np
import scipy.ndimage
import scipy.sparse
from scipy.spatial import Delaunay

__all__ = [
    "ReferenceFrame",
    "delaunay_triangles",
    "reference_frame",
    "sample_texture",
    "texture_image",
    "warp_to_shape",
    "piecewise_affine_warp",
    "frame_from_points",
    "remap",
]

_EPS = 1e-9
#: OpenCV's ``remap`` asserts that maps have fewer than SHRT_MAX (32767) columns and rows; maps are cut
#: into tiles of at most this many pixels per side, so that no face or texture size is too large.
REMAP_TILE = 16384


def remap(image: np.ndarray, map_x: np.ndarray, map_y: np.ndarray, interpolation: int = cv2.INTER_LINEAR,
          tile: int = REMAP_TILE) -> np.ndarray:
    """``cv2.remap`` (border: replicate) for maps of any size, applied in tiles of at most ``tile`` pixels a side.

    Parameters
    ----------
    image : ndarray (height, width[, channel]) uint8 or float32
    map_x, map_y : ndarray float32, one shape
        Where each output pixel comes from in ``image`` (x = column, y = row).
    interpolation : int
        An OpenCV interpolation flag (``cv2.INTER_LINEAR``, ``cv2.INTER_CUBIC``, ...).
    tile : int
        Largest tile side (below OpenCV's 32767 limit).

    Returns
    -------
    ndarray
        Of the maps' shape (plus the image's channels), the image's dtype.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.arange(12, dtype=np.float32).reshape(3, 4)
    >>> xs = np.tile(np.float32([3, 2, 1, 0]), (1, 10))          # a 1 x 40 map, mirrored columns
    >>> out = remap(img, xs, np.zeros_like(xs), tile=16)          # three tiles
    >>> out.shape, out[0, :4].tolist()
    ((1, 40), [3.0, 2.0, 1.0, 0.0])
    """
    map_x = np.asarray(map_x, dtype=np.float32)
    map_y = np.asarray(map_y, dtype=np.float32)
    if map_x.shape != map_y.shape or map_x.ndim != 2:
        raise ValueError(f"Invalid value for 'map_x', 'map_y': two 2-D maps of one shape, got {map_x.shape} and "
                         f"{map_y.shape}.")
    if not 0 < int(tile) < 32767:
        raise ValueError(f"Invalid value for 'tile': between 1 and 32766, got {tile!r}.")
    h, w = map_x.shape
    if h <= tile and w <= tile:
        return cv2.remap(image, map_x, map_y, interpolation, borderMode=cv2.BORDER_REPLICATE)
    out = np.empty((h, w, *image.shape[2:]), dtype=image.dtype)
    for y in range(0, h, tile):
        for x in range(0, w, tile):
            part = cv2.remap(image, np.ascontiguousarray(map_x[y:y + tile, x:x + tile]),
                             np.ascontiguousarray(map_y[y:y + tile, x:x + tile]), interpolation,
                             borderMode=cv2.BORDER_REPLICATE)
            out[y:y + tile, x:x + tile] = part.reshape(out[y:y + tile, x:x + tile].shape)
    return out[..., 0] if out.ndim == 3 and out.shape[2] == 1 else out


def delaunay_triangles(shape: np.ndarray) -> np.ndarray:
    """Delaunay triangles ``(triangle, 3)`` of a ``(landmark, 2)`` shape, degenerate ones dropped."""
    shape = np.asarray(shape, dtype=np.float64)
    if shape.ndim != 2 or shape.shape[1] != 2 or shape.shape[0] < 3 or not np.isfinite(shape).all():
        raise ValueError(f"Invalid value for 'shape': finite (landmark, 2) coordinates of at least 3 points, "
                         f"got {shape.shape}.")
    tris = Delaunay(shape).simplices.astype(np.int32)
    a, b, c = shape[tris[:, 0]], shape[tris[:, 1]], shape[tris[:, 2]]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    return tris[area > 1e-9 * max(float(np.ptp(shape)) ** 2, 1e-300)]


@numba.njit(cache=True)
def _rasterize(shape, tris, h, w, tri_index, bary):
    for t in range(tris.shape[0]):
        i, j, k = tris[t, 0], tris[t, 1], tris[t, 2]
        ax, ay, bx, by, cx, cy = shape[i, 0], shape[i, 1], shape[j, 0], shape[j, 1], shape[k, 0], shape[k, 1]
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        if abs(det) < 1e-12:
            continue
        xmin = max(int(np.floor(min(ax, bx, cx))), 0)
        xmax = min(int(np.ceil(max(ax, bx, cx))), w - 1)
        ymin = max(int(np.floor(min(ay, by, cy))), 0)
        ymax = min(int(np.ceil(max(ay, by, cy))), h - 1)
        for y in range(ymin, ymax + 1):
            for x in range(xmin, xmax + 1):
                l0 = ((by - cy) * (x - cx) + (cx - bx) * (y - cy)) / det
                l1 = ((cy - ay) * (x - cx) + (ax - cx) * (y - cy)) / det
                l2 = 1.0 - l0 - l1
                if l0 >= -1e-9 and l1 >= -1e-9 and l2 >= -1e-9:
                    tri_index[y, x] = t
                    bary[y, x, 0] = l0
                    bary[y, x, 1] = l1
                    bary[y, x, 2] = l2


@numba.njit(cache=True)
def _affine_maps(dst, src, tris, y0, x0, mapx, mapy):
    """For each pixel of the box at (y0, x0) inside a ``dst`` triangle: its point in ``src``."""
    h, w = mapx.shape
    for t in range(tris.shape[0]):
        i, j, k = tris[t, 0], tris[t, 1], tris[t, 2]
        ax, ay, bx, by, cx, cy = dst[i, 0], dst[i, 1], dst[j, 0], dst[j, 1], dst[k, 0], dst[k, 1]
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        if abs(det) < 1e-12:
            continue
        # the six affine parameters of this triangle: src = A @ (x, y) + c
        u0, u1, u2 = src[i, 0], src[j, 0], src[k, 0]
        v0, v1, v2 = src[i, 1], src[j, 1], src[k, 1]
        dl0x, dl0y = (by - cy) / det, (cx - bx) / det
        dl1x, dl1y = (cy - ay) / det, (ax - cx) / det
        a11 = dl0x * u0 + dl1x * u1 - (dl0x + dl1x) * u2
        a12 = dl0y * u0 + dl1y * u1 - (dl0y + dl1y) * u2
        a21 = dl0x * v0 + dl1x * v1 - (dl0x + dl1x) * v2
        a22 = dl0y * v0 + dl1y * v1 - (dl0y + dl1y) * v2
        c1 = u2 - a11 * cx - a12 * cy
        c2 = v2 - a21 * cx - a22 * cy
        xmin = max(int(np.floor(min(ax, bx, cx))) - x0, 0)
        xmax = min(int(np.ceil(max(ax, bx, cx))) - x0, w - 1)
        ymin = max(int(np.floor(min(ay, by, cy))) - y0, 0)
        ymax = min(int(np.ceil(max(ay, by, cy))) - y0, h - 1)
        for yy in range(ymin, ymax + 1):
            py = yy + y0
            for xx in range(xmin, xmax + 1):
                px = xx + x0
                l0 = dl0x * (px - cx) + dl0y * (py - cy)
                l1 = dl1x * (px - cx) + dl1y * (py - cy)
                if l0 >= -1e-9 and l1 >= -1e-9 and l0 + l1 <= 1.0 + 1e-9:
                    mapx[yy, xx] = a11 * px + a12 * py + c1
                    mapy[yy, xx] = a21 * px + a22 * py + c2


@dataclass(frozen=True, eq=False)
class ReferenceFrame:
    """A shape in pixels with its triangles and the per-pixel barycentric maps, computed once.

    Attributes
    ----------
    shape : ndarray (landmark, 2)
        Landmark positions in the reference frame (x, y pixels).
    triangles : ndarray (triangle, 3)
    height, width : int
        Size of the reference-frame image.
    mask : ndarray (height, width) bool
        Pixels inside the shape (the texture's pixels).
    pixel_rows, pixel_cols : ndarray (pixel,)
        Row and column of each texture pixel, in texture order.
    """

    shape: np.ndarray
    triangles: np.ndarray
    height: int
    width: int
    mask: np.ndarray = field(repr=False)
    pixel_rows: np.ndarray = field(repr=False)
    pixel_cols: np.ndarray = field(repr=False)
    sampler: scipy.sparse.csr_matrix = field(repr=False)
    fill_index: np.ndarray = field(repr=False)
    pad: int = 2

    @property
    def n_pixels(self) -> int:
        """Number of texture pixels."""
        return int(self.pixel_rows.size)


def reference_frame(shape: np.ndarray, triangles: np.ndarray | None = None, scale: float = 1.0,
                    pad: int = 2) -> ReferenceFrame:
    """Build the reference frame of ``shape`` (scaled by ``scale``, shifted to start at ``pad`` pixels).

    Parameters
    ----------
    shape : ndarray (landmark, 2)
        x, y coordinates in any units; ``scale`` converts them to pixels.
    triangles : ndarray (triangle, 3), optional
        Default: the Delaunay triangles of ``shape``.
    scale : float
        Pixels per unit of ``shape`` (e.g. a model's mean training size for a unit-size mean shape).
    pad : int
        Empty pixels around the shape.
    """
    shape = np.asarray(shape, dtype=np.float64)
    if triangles is None:
        triangles = delaunay_triangles(shape)
    triangles = np.ascontiguousarray(triangles, dtype=np.int32)
    if triangles.ndim != 2 or triangles.shape[1] != 3 or triangles.min() < 0 or triangles.max() >= len(shape):
        raise ValueError(f"Invalid value for 'triangles': (triangle, 3) indices into {len(shape)} points, "
                         f"got shape {triangles.shape}.")
    if not scale > 0:
        raise ValueError(f"Invalid value for 'scale': must be positive, got {scale!r}.")
    pts = shape * float(scale)
    return frame_from_points(pts - pts.min(axis=0) + pad, triangles, pad)


def frame_from_points(points: np.ndarray, triangles: np.ndarray, pad: int = 2) -> ReferenceFrame:
    """The reference frame of points already in reference-frame pixels (as stored by a saved model)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    triangles = np.ascontiguousarray(triangles, dtype=np.int32)
    width = int(np.ceil(pts[:, 0].max())) + pad + 1
    height = int(np.ceil(pts[:, 1].max())) + pad + 1
    tri_index = np.full((height, width), -1, dtype=np.int32)
    bary = np.zeros((height, width, 3))
    _rasterize(pts, triangles, height, width, tri_index, bary)
    mask = tri_index >= 0
    rows, cols = np.nonzero(mask)
    n = rows.size
    vertices = triangles[tri_index[rows, cols]]  # (pixel, 3)
    sampler = scipy.sparse.csr_matrix(
        (bary[rows, cols].ravel(), (np.repeat(np.arange(n), 3), vertices.ravel())), shape=(n, len(pts)))
    # every reference-frame pixel -> the texture pixel nearest to it (to pad the texture image)
    order = np.full((height, width), -1, dtype=np.int64)
    order[rows, cols] = np.arange(n)
    _, (ir, ic) = scipy.ndimage.distance_transform_edt(~mask, return_indices=True)
    fill_index = order[ir, ic].ravel()
    return ReferenceFrame(shape=pts, triangles=triangles, height=height, width=width, mask=mask,
                          pixel_rows=rows, pixel_cols=cols, sampler=sampler, fill_index=fill_index, pad=int(pad))


def _check_image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim == 2:
        image = image[..., None]
    if image.ndim != 3:
        raise ValueError(f"Invalid value for 'image': expected (height, width[, channel]), got {image.shape}.")
    return image


def _check_shape(shape, frame: ReferenceFrame, why: str) -> np.ndarray:
    """``shape`` as float64, with as many points as the reference frame and no NaN."""
    shape = np.asarray(shape, dtype=np.float64)
    if shape.shape != frame.shape.shape:
        raise ValueError(f"landmark sets of different sizes: the reference frame has {len(frame.shape)} points, "
                         f"the shape has {shape.shape}.")
    if not np.isfinite(shape).all():
        raise ValueError(f"Invalid value for 'shape': NaN coordinates ({why}).")
    return shape


def sample_texture(image: np.ndarray, shape: np.ndarray, frame: ReferenceFrame) -> np.ndarray:
    """The texture of ``image`` inside ``shape``, sampled at the frame's pixels: ``(pixel, channel)`` float32.

    Bilinear interpolation; positions outside the image take the nearest edge pixel.
    """
    image = _check_image(image)
    shape = _check_shape(shape, frame, "a frame with no face has no texture")
    pos = (frame.sampler @ shape).astype(np.float32)
    src = image if image.dtype in (np.uint8, np.float32) else image.astype(np.float32)
    out = remap(src, pos[None, :, 0], pos[None, :, 1], cv2.INTER_LINEAR)
    return out.reshape(frame.n_pixels, image.shape[2]).astype(np.float32, copy=False)


def texture_image(texture: np.ndarray, frame: ReferenceFrame) -> np.ndarray:
    """A ``(pixel, channel)`` texture as a reference-frame image, padded outside the shape by its nearest pixel."""
    texture = np.asarray(texture)
    if texture.ndim == 1:
        texture = texture[:, None]
    if texture.shape[0] != frame.n_pixels:
        raise ValueError(f"Invalid value for 'texture': {frame.n_pixels} pixels expected, got {texture.shape[0]}.")
    return texture[frame.fill_index].reshape(frame.height, frame.width, texture.shape[1])


def _box(shape: np.ndarray, height: int, width: int) -> tuple[int, int, int, int]:
    x0 = max(int(np.floor(shape[:, 0].min())), 0)
    y0 = max(int(np.floor(shape[:, 1].min())), 0)
    x1 = min(int(np.ceil(shape[:, 0].max())) + 1, width)
    y1 = min(int(np.ceil(shape[:, 1].max())) + 1, height)
    return y0, x0, max(y1 - y0, 0), max(x1 - x0, 0)


def _warp_maps(src_shape, dst_shape, triangles, height, width):
    dst = np.ascontiguousarray(dst_shape, dtype=np.float64)
    y0, x0, h, w = _box(dst, height, width)
    mapx = np.full((h, w), -1.0, dtype=np.float32)
    mapy = np.full((h, w), -1.0, dtype=np.float32)
    if h and w:
        _affine_maps(dst, np.ascontiguousarray(src_shape, dtype=np.float64),
                     np.ascontiguousarray(triangles, dtype=np.int32), y0, x0, mapx, mapy)
    return mapx, mapy, y0, x0


def warp_to_shape(ref_image: np.ndarray, shape: np.ndarray, frame: ReferenceFrame, height: int, width: int):
    """Draw a reference-frame image into an image of ``height x width`` at ``shape`` (image pixels).

    Returns
    -------
    patch : ndarray (h, w, channel)
        The warped texture in the box of the shape (clipped to the image).
    coverage : ndarray (h, w) bool
        Pixels of the box inside the shape.
    origin : (int, int)
        Row and column of the box's top-left pixel in the image.
    """
    ref_image = _check_image(ref_image)
    shape = _check_shape(shape, frame, "a frame with no face cannot be drawn")
    mapx, mapy, y0, x0 = _warp_maps(frame.shape, shape, frame.triangles, height, width)
    coverage = mapx >= 0
    if not coverage.size:
        return np.zeros((*coverage.shape, ref_image.shape[2]), ref_image.dtype), coverage, (y0, x0)
    patch = remap(ref_image, mapx, mapy, cv2.INTER_LINEAR)
    return patch.reshape(*coverage.shape, ref_image.shape[2]), coverage, (y0, x0)


def piecewise_affine_warp(image: np.ndarray, src_shape: np.ndarray, dst_shape: np.ndarray,
                          triangles: np.ndarray | None = None, output_shape: tuple[int, int] | None = None,
                          fill: float = 0.0):
    """Warp ``image`` so that the points ``src_shape`` move to ``dst_shape`` (piecewise affine).

    Parameters
    ----------
    image : ndarray (height, width[, channel])
    src_shape, dst_shape : ndarray (landmark, 2)
        Corresponding x, y points in the input and the output image.
    triangles : ndarray (triangle, 3), optional
        Default: the Delaunay triangles of ``dst_shape``.
    output_shape : (int, int), optional
        Output height and width; default the input's.
    fill : float
        Value of output pixels outside ``dst_shape``'s triangles.

    Returns
    -------
    warped : ndarray, like ``image`` (with ``output_shape``)
    coverage : ndarray (height, width) bool
        True inside the triangles.
    """
    image = np.asarray(image)
    src_shape = np.asarray(src_shape, dtype=np.float64)
    dst_shape = np.asarray(dst_shape, dtype=np.float64)
    if src_shape.shape != dst_shape.shape:
        raise ValueError(f"landmark sets of different sizes: 'src_shape' {src_shape.shape}, 'dst_shape' {dst_shape.shape}.")
    if triangles is None:
        triangles = delaunay_triangles(dst_shape)
    height, width = output_shape or image.shape[:2]
    mapx, mapy, y0, x0 = _warp_maps(src_shape, dst_shape, triangles, height, width)
    full_x = np.full((height, width), -1.0, np.float32)
    full_y = np.full((height, width), -1.0, np.float32)
    full_x[y0:y0 + mapx.shape[0], x0:x0 + mapx.shape[1]] = mapx
    full_y[y0:y0 + mapy.shape[0], x0:x0 + mapy.shape[1]] = mapy
    coverage = full_x >= 0
    src = image if image.dtype in (np.uint8, np.float32) else image.astype(np.float32)
    warped = remap(src, full_x, full_y, cv2.INTER_LINEAR)
    warped = warped.reshape(height, width, *image.shape[2:])
    warped[~coverage] = fill
    return warped.astype(image.dtype, copy=False), coverage
