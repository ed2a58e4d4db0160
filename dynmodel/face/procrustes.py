"""Similarity (Procrustes) alignment of 2-D shapes and generalised Procrustes analysis.

A *pose* is the similarity that puts a shape of the model frame into the image:
``image_point = scale * R(rotation) @ model_point + (translation_x, translation_y)``; it is stored
as the four numbers ``(scale, rotation, translation_x, translation_y)`` (rotation in radians).

Examples
--------
>>> import numpy as np
>>> from dynmodel.face import procrustes
>>> rng = np.random.default_rng(0)
>>> shapes = rng.normal(size=(5, 10, 2))
>>> aligned, mean, pose = procrustes.generalized_procrustes(shapes)
>>> round(float(np.sqrt((mean ** 2).sum())), 6)  # the mean has unit size
1.0
>>> back = procrustes.apply_pose(aligned, pose)
>>> bool(np.allclose(back, shapes))
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["similarity_align", "generalized_procrustes", "apply_pose", "POSE_NAMES"]

#: names of the four pose numbers, in order (also the names of the pose variables of trajectories)
POSE_NAMES = ("scale", "rotation", "translation_x", "translation_y")


def _check_shapes(shapes: np.ndarray, what: str = "shapes") -> np.ndarray:
    shapes = np.asarray(shapes, dtype=np.float64)
    if shapes.ndim == 2:
        shapes = shapes[None]
    if shapes.ndim != 3 or shapes.shape[2] != 2:
        raise ValueError(f"Invalid value for {what!r}: expected (shape, landmark, 2) coordinates, got {shapes.shape}.")
    if shapes.shape[1] < 3:
        raise ValueError(f"Invalid value for {what!r}: at least 3 landmarks are needed, got {shapes.shape[1]}.")
    if not np.isfinite(shapes).all():
        raise ValueError(f"Invalid value for {what!r}: NaN or infinite coordinates (drop frames without a face first).")
    return shapes


def similarity_align(shapes: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Align each shape to ``reference`` by the least-squares similarity (scale, rotation, shift).

    Parameters
    ----------
    shapes : ndarray (shape, landmark, 2) or (landmark, 2)
    reference : ndarray (landmark, 2)

    Returns
    -------
    aligned : ndarray (shape, landmark, 2)
        The shapes in the reference's frame.
    pose : ndarray (shape, 4)
        ``(scale, rotation, translation_x, translation_y)`` taking each aligned shape back to
        where it was (see :func:`apply_pose`).

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> moved = 3.0 * square + 10.0  # scaled by 3 and shifted by 10
    >>> aligned, pose = similarity_align(moved, square)
    >>> bool(np.allclose(aligned, square)), np.round(pose, 6).tolist()
    (True, [[3.0, 0.0, 10.0, 10.0]])
    """
    shapes = _check_shapes(shapes)
    reference = _check_shapes(reference, "reference")[0]
    if reference.shape[0] != shapes.shape[1]:
        raise ValueError(f"landmark sets of different sizes: shapes have {shapes.shape[1]} points, "
                         f"the reference has {reference.shape[0]}.")
    ref_c = reference.mean(axis=0)
    ref0 = reference - ref_c
    centre = shapes.mean(axis=1, keepdims=True)
    x0 = shapes - centre
    norm2 = (x0 ** 2).sum(axis=(1, 2))
    if (norm2 <= 1e-300).any():
        raise ValueError("Invalid value for 'shapes': a shape with all landmarks at one point cannot be aligned.")
    a = (x0 * ref0).sum(axis=(1, 2)) / norm2
    b = (x0[..., 0] * ref0[:, 1] - x0[..., 1] * ref0[:, 0]).sum(axis=1) / norm2
    # aligned = [[a, -b], [b, a]] @ x0 + ref_c
    ax = a[:, None] * x0[..., 0] - b[:, None] * x0[..., 1]
    ay = b[:, None] * x0[..., 0] + a[:, None] * x0[..., 1]
    aligned = np.stack([ax, ay], axis=-1) + ref_c
    # inverse similarity: x = s R(theta) (aligned - ref_c) + centre, with s R = inverse of [[a,-b],[b,a]]
    s_fwd = np.hypot(a, b)
    theta = -np.arctan2(b, a)
    scale = 1.0 / s_fwd
    rot_c = np.cos(theta) * scale
    rot_s = np.sin(theta) * scale
    # translation so that x = sR @ aligned + t
    t_x = centre[:, 0, 0] - (rot_c * ref_c[0] - rot_s * ref_c[1])
    t_y = centre[:, 0, 1] - (rot_s * ref_c[0] + rot_c * ref_c[1])
    pose = np.stack([scale, theta, t_x, t_y], axis=1)
    return aligned, pose


def apply_pose(shapes: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Put model-frame shapes into the image with their poses.

    Parameters
    ----------
    shapes : numpy.ndarray
        ``(shape, landmark, 2)`` (or ``(landmark, 2)``) shapes in the model frame.
    pose : numpy.ndarray
        ``(shape, 4)`` (or ``(4,)``) poses ``(scale, rotation, translation_x, translation_y)``,
        rotation in radians.

    Returns
    -------
    numpy.ndarray
        The shapes scaled, rotated and then shifted, same shape as ``shapes``.

    Examples
    --------
    >>> import numpy as np
    >>> point = np.array([[[1.0, 0.0]]])
    >>> np.round(apply_pose(point, np.array([[2.0, np.pi / 2, 5.0, 0.0]])), 6).tolist()
    [[[5.0, 2.0]]]
    """
    shapes = np.asarray(shapes, dtype=np.float64)
    pose = np.asarray(pose, dtype=np.float64)
    single = shapes.ndim == 2
    if single:
        shapes, pose = shapes[None], pose.reshape(1, 4)
    scale, theta, tx, ty = (pose[:, k][:, None] for k in range(4))
    c, s = scale * np.cos(theta), scale * np.sin(theta)
    x = c * shapes[..., 0] - s * shapes[..., 1] + tx
    y = s * shapes[..., 0] + c * shapes[..., 1] + ty
    out = np.stack([x, y], axis=-1)
    return out[0] if single else out


def _normalise(shape: np.ndarray) -> np.ndarray:
    shape = shape - shape.mean(axis=0)
    return shape / np.sqrt((shape ** 2).sum())


def generalized_procrustes(shapes: np.ndarray, tol: float = 1e-10, max_iter: int = 100):
    """Generalised Procrustes analysis: align every shape to their common mean.

    The mean is centred at the origin and scaled to unit size (root of the sum of squared
    coordinates); its orientation is that of the first shape. Iterates until the mean moves by
    less than ``tol``.

    Parameters
    ----------
    shapes : numpy.ndarray
        ``(shape, landmark, 2)`` shapes to align.
    tol : float
        Stop when the mean moves by less than this (root of the sum of squared differences).
    max_iter : int
        At most this many iterations.

    Returns
    -------
    aligned : ndarray (shape, landmark, 2)
        Every shape aligned (scale, rotation, translation) to ``mean``.
    mean : ndarray (landmark, 2)
    pose : ndarray (shape, 4)
        Each shape's pose (see :func:`apply_pose`): ``apply_pose(aligned, pose)`` gives the input.

    References
    ----------
    Gower, J. C. (1975). Generalized Procrustes analysis. Psychometrika 40, 33-51.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> shapes = rng.normal(size=(5, 10, 2))
    >>> aligned, mean, pose = generalized_procrustes(shapes)
    >>> round(float(np.sqrt((mean ** 2).sum())), 6), bool(np.allclose(apply_pose(aligned, pose), shapes))
    (1.0, True)
    """
    shapes = _check_shapes(shapes)
    mean = _normalise(shapes[0])
    for _ in range(max_iter):
        aligned, _ = similarity_align(shapes, mean)
        new = _normalise(aligned.mean(axis=0))
        new, _ = similarity_align(new, mean)  # keep the orientation fixed
        new = _normalise(new[0])
        change = np.sqrt(((new - mean) ** 2).sum())
        mean = new
        if change < tol:
            break
    aligned, pose = similarity_align(shapes, mean)
    return aligned, mean, pose
