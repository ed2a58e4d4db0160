"""Measurable checks of a rendered stimulus against its source frames: sharpness, PSNR, a second face.

A perceptual study must not let raters judge blur or artefacts instead of dynamics. Three numbers,
each inside the face (the convex hull of its landmarks, grown by a margin):

- :func:`sharpness`: variance of the Laplacian (Pech-Pacheco et al. 2000), the usual focus measure;
  a rendered frame should be within 10 % of its source frame's;
- :func:`psnr` in dB (the α = 1 "processed original" should be ≥ 40 dB against the source);
- :func:`excess_edges`: the edge energy of the rendered face that the source has nowhere near
  (gradient magnitude above the source's, after the source's is spread over ``radius`` pixels),
  as a fraction of the source's edge energy. A face drawn at the wrong pose on a moving real
  frame (a "double face": two sets of eyes, lips or jaw lines) raises it several-fold; a warp of a
  few pixels does not.

Examples
--------
>>> import numpy as np
>>> from dynmodel.rendering.quality import excess_edges, face_mask, sharpness
>>> img = np.zeros((40, 40, 3), np.uint8); img[10:30, 10:20] = 255
>>> mask = face_mask(np.array([[5.0, 5], [35, 5], [35, 35], [5, 35]]), img.shape[:2], margin=0)
>>> sharpness(img, mask) > 0, excess_edges(img, img, mask)
(True, 0.0)
>>> double = img.copy(); double[10:30, 24:30] = 255               # a second copy of the edge
>>> excess_edges(double, img, mask) > 0.3
True
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["face_mask", "sharpness", "psnr", "excess_edges"]


def face_mask(shape: np.ndarray, size: tuple[int, int], margin: float = 0.1) -> np.ndarray:
    """Pixels inside the convex hull of a face's landmarks, grown by ``margin`` of its size: (height, width) bool."""
    shape = np.asarray(shape, dtype=np.float64)
    centre = shape.mean(axis=0)
    grown = centre + (shape - centre) * (1.0 + float(margin))
    hull = cv2.convexHull(np.round(grown).astype(np.int32))
    mask = np.zeros(tuple(int(v) for v in size[:2]), np.uint8)
    cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)


def _gray(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    return image.astype(np.float64)


def sharpness(image: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Variance of the Laplacian of the grey image (over ``mask`` if given)."""
    lap = cv2.Laplacian(_gray(image), cv2.CV_64F)
    return float(lap[mask].var() if mask is not None else lap.var())


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio (dB, peak 255) of two images, over ``mask`` pixels if given."""
    d = (np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)) ** 2
    if mask is not None:
        d = d[np.asarray(mask, dtype=bool)]
    mse = float(d.mean())
    return float("inf") if mse == 0 else float(10.0 * np.log10(255.0 ** 2 / mse))


def excess_edges(image: np.ndarray, source: np.ndarray, mask: np.ndarray, radius: int = 3) -> float:
    """Edge energy of ``image`` inside ``mask`` that ``source`` has nowhere within ``radius`` pixels.

    Returns ``Σ max(0, |∇image| − dilate(|∇source|, radius)) / Σ |∇source|`` over the mask: 0 when
    every edge of the image has a source edge at least as strong nearby.
    """
    def grad(img):
        g = cv2.GaussianBlur(_gray(img), (0, 0), 1.0)
        return np.hypot(cv2.Sobel(g, cv2.CV_64F, 1, 0, ksize=3), cv2.Sobel(g, cv2.CV_64F, 0, 1, ksize=3))

    mask = np.asarray(mask, dtype=bool)
    gi, gs = grad(image), grad(source)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    near = cv2.dilate(gs, kernel)
    total = float(gs[mask].sum())
    return float(np.maximum(gi - near, 0.0)[mask].sum() / total) if total > 0 else 0.0
