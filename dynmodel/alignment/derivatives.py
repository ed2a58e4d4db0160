"""Derivative estimates of sequences for derivative DTW (Keogh & Pazzani, 2001).

Examples
--------
>>> import numpy as np
>>> from dynmodel.alignment.derivatives import derivative
>>> derivative(np.array([0.0, 1.0, 4.0, 9.0, 16.0]))
array([1.5, 1.5, 3.5, 5.5, 5.5])
"""

from __future__ import annotations

import numpy as np

__all__ = ["derivative", "MIN_FRAMES"]

MIN_FRAMES = 3
"""The fewest frames a derivative can be estimated from (one interior point)."""


def _keogh_pazzani(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    out[1:-1] = ((x[1:-1] - x[:-2]) + (x[2:] - x[:-2]) / 2.0) / 2.0
    out[0] = out[1]
    out[-1] = out[-2]
    return out


def derivative(x, order: int = 1, name: str = "x") -> np.ndarray:
    """Keogh & Pazzani's derivative estimate along axis 0 (frames), per dimension.

    For interior frames ``d_i = ((x_i - x_{i-1}) + (x_{i+1} - x_{i-1}) / 2) / 2``, the mean of
    the backward difference and the central difference; the first and last frames copy their
    neighbours' estimate. ``order=2`` applies the same estimate to the first derivative.

    Parameters
    ----------
    x : array_like, shape (n_frames,) or (n_frames, n_features)
        The sequence, frames along axis 0.
    order : {0, 1, 2}
        Which derivative; 0 returns a float copy of ``x``.
    name : str
        Name of the sequence used in error messages.

    Returns
    -------
    ndarray
        Same shape as ``x``, float64.

    Raises
    ------
    ValueError
        If ``x`` has fewer than 3 frames (no interior point) or ``order`` is not 0, 1 or 2.

    References
    ----------
    Keogh, E. J. & Pazzani, M. J. (2001). Derivative dynamic time warping. SIAM International
    Conference on Data Mining.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(7.0)
    >>> x = np.stack([t, t**2], axis=1)
    >>> derivative(x)[:, 0]
    array([1., 1., 1., 1., 1., 1., 1.])
    >>> derivative(x, order=2)[2:-2, 1]  # away from the copied end points
    array([2., 2., 2.])
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in (0, 1, 2):
        raise ValueError(f"Invalid value for 'order': allowed are 0, 1, 2, got {order!r}.")
    out = np.array(x, dtype=np.float64, copy=True)
    if out.ndim not in (1, 2):
        raise ValueError(f"sequence {name!r}: expected shape (n_frames,) or (n_frames, n_features), got {out.shape}.")
    if order > 0 and out.shape[0] < MIN_FRAMES:
        raise ValueError(
            f"sequence {name!r} has {out.shape[0]} frame(s): a derivative needs at least {MIN_FRAMES}."
        )
    for _ in range(order):
        out = _keogh_pazzani(out)
    return out
