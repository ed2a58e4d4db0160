"""Dynamic time warping, derivative DTW and weighted derivative DTW ("wddtw") on numpy arrays.

Weighted derivative DTW is the paper's eq. 4: the local cost of cell ``(i, j)`` is

    w0 * d(x_i, y_j) + w1 * d(x'_i, y'_j) + w2 * d(x''_i, y''_j)

with ``x'``, ``x''`` Keogh & Pazzani's derivative estimates (:mod:`dynmodel.alignment.derivatives`)
and ``d`` the squared Euclidean (default) or Euclidean distance between frames. ``weights=(1, 0,
0)`` is classic DTW, ``(0, 1, 0)`` derivative DTW. With ``metric="sqeuclidean"`` this equals
classic DTW on the stacked features ``[x, sqrt(w1) x', sqrt(w2) x'']``; with ``"euclidean"`` it
does not. (Not to be confused with "WDTW" of aeon/sktime, Jeong et al.'s logistic-weighted DTW.)

Step patterns (names and conventions of dtw-python; ``C`` accumulated, ``d`` local cost, and
``C(0, 0) = d(0, 0)`` in every pattern):

- ``"symmetric1"`` (paper eq. 3, the default everywhere in dynmodel: ``dtw``, ``pairwise_costs``,
  the graph and ``dm.align``; on real speech ``symmetric2`` places word boundaries 3-5 times
  worse, ``benchmarks/bench_word_timing.py``):
  ``C(i,j) = d(i,j) + min(C(i-1,j-1), C(i-1,j), C(i,j-1))``.
- ``"symmetric2"`` (dtw-python's default): as ``symmetric1`` but the diagonal step counts ``2 d(i,j)``, so
  the step weights of every path sum to the same ``M + N - 1`` (the cost is a weighted sum of
  local costs whose weights do not depend on the path).
- ``"symmetricP1"``: Sakoe & Chiba's slope constraint P = 1: a horizontal or vertical move must
  be followed by a diagonal one, so no frame of one sequence is matched to more than two
  consecutive frames of the other (no runs that freeze a face); moves
  ``C(i-1,j-2) + 2d(i,j-1) + d(i,j)``, ``C(i-1,j-1) + 2d(i,j)``, ``C(i-2,j-1) + 2d(i-1,j) + d(i,j)``;
  step weights also sum to ``M + N - 1``. It needs ``max(M, N) <= 2 min(M, N)`` (roughly).

``normalized_cost`` is ``cost / (M + N)`` for ``symmetric2`` and ``symmetricP1`` (dtw-python's
``normalizedDistance``; nearly a weighted mean of the local costs along the path) and NaN for
``symmetric1``, whose sum of step weights depends on the path (dtw-python also leaves it
undefined).

Windows: ``"sakoechiba"`` keeps cells with ``|i - j| <= window_size`` (a band of half-width
``window_size`` frames around the main diagonal, not rescaled for unequal lengths, as in
dtw-python); ``"itakura"`` keeps dtw-python's Itakura parallelogram (slopes between 1/2 and 2).

Examples
--------
>>> import numpy as np
>>> from dynmodel.alignment.dtw import dtw
>>> res = dtw([0.0, 1.0, 2.0, 1.0, 0.0], [0.0, 2.0, 1.0, 0.0], step_pattern="symmetric1")
>>> res.cost
1.0
>>> res.path.tolist()
[[0, 0], [1, 0], [2, 1], [3, 2], [4, 3]]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import check_option
from . import _kernels as K
from .derivatives import MIN_FRAMES, derivative
from .weights import WEIGHT_METHODS, automatic_weights

__all__ = ["dtw", "DTWResult", "STEP_PATTERNS", "WINDOWS", "METRICS"]

STEP_PATTERNS = {"symmetric1": K.SYMMETRIC1, "symmetric2": K.SYMMETRIC2, "symmetricP1": K.SYMMETRIC_P1}
WINDOWS = {None: K.NO_WINDOW, "none": K.NO_WINDOW, "sakoechiba": K.SAKOE_CHIBA, "itakura": K.ITAKURA}
METRICS = ("sqeuclidean", "euclidean")


@dataclass(frozen=True)
class DTWResult:
    """The result of one alignment.

    Parameters
    ----------
    cost : float
        Total accumulated cost ``C(M-1, N-1)`` under the step pattern (the paper's ``e = w_K``).
    normalized_cost : float
        ``cost / (M + N)`` for ``symmetric2`` and ``symmetricP1``; NaN for ``symmetric1``.
    path : ndarray of int, shape (K, 2), or None
        Index pairs ``(i, j)`` from ``(0, 0)`` to ``(M-1, N-1)``, or None if not requested.
    weights : tuple of float
        ``(w0, w1, w2)`` actually used (after ``"auto"`` and, for the Euclidean metric, its
        square roots).
    metric, step_pattern, window : str or None
        The settings used.
    window_size : int or None
        Half-width of the Sakoe-Chiba band, if any.
    shape : tuple of int
        ``(M, N)``.

    Examples
    --------
    >>> r = dtw([0.0, 1.0, 2.0], [0.0, 2.0], step_pattern="symmetric1")
    >>> r.cost, r.path.tolist(), r.shape
    (1.0, [[0, 0], [1, 0], [2, 1]], (3, 2))
    """

    cost: float
    normalized_cost: float
    path: np.ndarray | None
    weights: tuple[float, float, float]
    metric: str = "sqeuclidean"
    step_pattern: str = "symmetric1"
    window: str | None = None
    window_size: int | None = None
    shape: tuple[int, int] = field(default=(0, 0))

    @property
    def method(self) -> str:
        """``"DTW"``, ``"derivative DTW"`` or ``"weighted derivative DTW (wddtw)"``.

        Examples
        --------
        >>> dtw([0.0, 1.0, 2.0], [0.0, 2.0]).method
        'DTW'
        """
        if self.weights[1] == self.weights[2] == 0:
            return "DTW"
        if self.weights[0] == self.weights[2] == 0:
            return "derivative DTW"
        return "weighted derivative DTW (wddtw)"

    def summary(self) -> str:
        """The result in plain words, one setting per line.

        Returns
        -------
        str
            Sizes, costs, weights, settings and the path's repeated frames.

        Examples
        --------
        >>> print(dtw([0.0, 1.0, 2.0], [0.0, 2.0], step_pattern="symmetric1").summary())
        DTW of 3 and 2 frames
          total cost                 1
          normalised cost            undefined for symmetric1
          weights (w0, w1, w2)       1, 0, 0
          metric, step pattern       sqeuclidean, symmetric1
          window                     none
          path                       3 steps; repeated frames 0% and 50%
        """
        m, n = self.shape
        norm = ("undefined for symmetric1" if np.isnan(self.normalized_cost)
                else f"{self.normalized_cost:.6g} (cost / (M + N))")
        window = "none" if self.window is None else (
            f"{self.window}, half-width {self.window_size} frames" if self.window_size is not None else self.window)
        lines = [
            f"{self.method} of {m} and {n} frames",
            f"  total cost                 {self.cost:.6g}",
            f"  normalised cost            {norm}",
            f"  weights (w0, w1, w2)       {', '.join(f'{w:.4g}' for w in self.weights)}",
            f"  metric, step pattern       {self.metric}, {self.step_pattern}",
            f"  window                     {window}",
        ]
        if self.path is not None and len(self.path) > 1:
            still = np.diff(self.path, axis=0) == 0
            lines.append(f"  path                       {len(self.path)} steps; repeated frames "
                         f"{still[:, 0].mean():.0%} and {still[:, 1].mean():.0%}")
        return "\n".join(lines)


def check_sequence(a, name: str, n_features: int | None = None) -> np.ndarray:
    """A sequence as a finite float64 ``(n_frames, n_features)`` array, or a clear error."""
    try:
        a = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise TypeError(f"sequence {name!r} must be a numeric array, got {type(a).__name__}.") from err
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"sequence {name!r}: expected shape (n_frames,) or (n_frames, n_features), got {a.shape}.")
    if a.shape[0] == 0:
        raise ValueError(f"sequence {name!r} is empty (no frames).")
    if a.shape[1] == 0:
        raise ValueError(f"sequence {name!r} has no features (shape {a.shape}).")
    if n_features is not None and a.shape[1] != n_features:
        raise ValueError(
            f"sequence {name!r} has {a.shape[1]} features per frame but the other sequence has "
            f"{n_features}: both must have the same number of features."
        )
    finite = np.isfinite(a)
    if not finite.all():
        bad = np.flatnonzero(~finite.all(axis=1))
        raise ValueError(
            f"sequence {name!r} has NaN or inf values in {len(bad)} frame(s) (first at frame "
            f"{int(bad[0])}); interpolate or trim them before aligning."
        )
    return a


def check_weight_spec(weights):
    """``"auto"``, or ``weights`` as three finite non-negative floats not all zero, or a clear error.

    The one check of a ``weights`` argument (pairwise DTW, the graph, the common time base).

    Examples
    --------
    >>> check_weight_spec((1, 0.5, 0)), check_weight_spec("auto")
    ((1.0, 0.5, 0.0), 'auto')
    """
    if isinstance(weights, str):
        return check_option("weights", weights, ("auto",), "Or give three numbers (w0, w1, w2).")
    try:
        w = tuple(float(v) for v in weights)
    except (TypeError, ValueError) as err:
        raise TypeError(f"'weights' must be 'auto' or three numbers (w0, w1, w2), got {weights!r}.") from err
    if len(w) != 3 or not all(np.isfinite(w)) or min(w) < 0 or max(w) == 0:
        raise ValueError(
            f"Invalid value for 'weights': allowed are three non-negative finite numbers, not all "
            f"zero, or 'auto'; got {weights!r}."
        )
    return w


def check_weights(weights, metric, x, y, method, seed, names) -> tuple[float, float, float]:
    """Resolve ``weights`` (a triple or ``"auto"``) to three finite non-negative floats."""
    weights = check_weight_spec(weights)
    if weights == "auto":
        check_option("weights_method", method, WEIGHT_METHODS)
        return automatic_weights(x, y, method=method, seed=seed, metric=metric, names=names)
    return weights


def feature_groups(a: np.ndarray, weights, name: str):
    """Stack the signal and the derivatives of non-zero weight; return features and groups."""
    parts, start, w_used = [], [0], []
    for q, w in enumerate(weights):
        if w == 0:
            continue
        if q > 0 and a.shape[0] < MIN_FRAMES:
            raise ValueError(
                f"sequence {name!r} has {a.shape[0]} frame(s): derivative weights need at least "
                f"{MIN_FRAMES}; use weights=(1.0, 0.0, 0.0)."
            )
        parts.append(derivative(a, q, name=name) if q else a)
        start.append(start[-1] + a.shape[1])
        w_used.append(w)
    return np.concatenate(parts, axis=1), np.array(start, np.int64), np.array(w_used, np.float64)


def check_window(window, window_size, m, n, names=("x", "y")):
    """Validate a window; return ``(kind code, band)`` or raise if it leaves no path."""
    check_option("window", window, WINDOWS)
    kind = WINDOWS[window]
    band = -1
    if kind == K.SAKOE_CHIBA:
        if isinstance(window_size, bool) or not isinstance(window_size, (int, np.integer)) or window_size < 0:
            raise ValueError(
                f"Invalid value for 'window_size': window='sakoechiba' needs a non-negative integer "
                f"(band half-width in frames), got {window_size!r}."
            )
        band = int(window_size)
        if abs(m - n) > band:
            raise ValueError(
                f"window too narrow: sequences {names[0]!r} ({m} frames) and {names[1]!r} ({n} frames) "
                f"differ by {abs(m - n)} frames, more than the Sakoe-Chiba band half-width "
                f"window_size={band}, so no path joins the corners."
            )
    elif window_size is not None:
        raise ValueError(f"'window_size' is only used with window='sakoechiba', got window={window!r}.")
    elif kind == K.ITAKURA:
        lo, hi = K.window_rows(kind, m, n, 0)
        if not (lo[0] == 0 and hi[-1] == n - 1 and np.all(lo <= hi)):
            raise ValueError(
                f"window too narrow: the Itakura parallelogram (slopes 1/2 to 2) of sequences "
                f"{names[0]!r} ({m} frames) and {names[1]!r} ({n} frames) leaves no path from "
                "corner to corner; their lengths differ too much."
            )
    return kind, band


def normalization(step_pattern: str, m: int, n: int) -> float:
    """The divisor of ``normalized_cost``: ``M + N``, or NaN for ``symmetric1``."""
    return np.nan if step_pattern == "symmetric1" else float(m + n)


def dtw(
    x,
    y,
    *,
    weights=(1.0, 0.0, 0.0),
    metric: str = "sqeuclidean",
    step_pattern: str = "symmetric1",
    window: str | None = None,
    window_size: int | None = None,
    return_path: bool = True,
    weights_method: str = "permutation",
    seed=0,
    names: tuple[str, str] = ("x", "y"),
) -> DTWResult:
    """Align two sequences by (weighted derivative) dynamic time warping.

    Parameters
    ----------
    x : array_like, shape (M,) or (M, D)
        First sequence ("query", rows of the cost matrix), frames along axis 0.
    y : array_like, shape (N,) or (N, D)
        Second sequence (columns); ``N`` may differ from ``M``, ``D`` may not.
    weights : (w0, w1, w2) or "auto"
        Weights of the signal, first and second derivative costs (paper eq. 4). ``"auto"``:
        :func:`dynmodel.alignment.weights.automatic_weights` of ``x`` and ``y`` (square roots of the
        ratios for the Euclidean metric). Default: classic DTW.
    metric : {"sqeuclidean", "euclidean"}
        Distance between two frames of one group (signal, 1st or 2nd derivative).
    step_pattern : {"symmetric1", "symmetric2", "symmetricP1"}
        See the module docstring.
    window : {None, "sakoechiba", "itakura"}
        Global constraint; ``window_size`` is the half-width of the Sakoe-Chiba band in frames.
    window_size : int, optional
        Half-width in frames of the Sakoe-Chiba band (needed with ``window="sakoechiba"``).
    return_path : bool
        Compute the warping path (memory for one byte per cell); otherwise only the cost, in
        memory linear in ``min(M, N)``.
    weights_method : {"permutation", "expectation"}
        Estimator of ``weights="auto"``.
    seed : int, Generator or None
        Seed of the permutation estimator.
    names : tuple of str
        Names of ``x`` and ``y`` in error messages.

    Returns
    -------
    DTWResult

    Raises
    ------
    ValueError
        NaN/inf in a sequence, an empty sequence, different numbers of features, a window that
        leaves no path between the corners, or an invalid option.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 50)
    >>> x, y = np.sin(2 * np.pi * t), np.sin(2 * np.pi * t**1.5)
    >>> res = dtw(x, y, weights="auto")
    >>> res.path[0].tolist(), res.path[-1].tolist()
    ([0, 0], [49, 49])
    >>> bool(res.cost < dtw(x, y, weights=res.weights, window="sakoechiba", window_size=2).cost)
    True
    """
    check_option("metric", metric, METRICS)
    check_option("step_pattern", step_pattern, STEP_PATTERNS)
    x = check_sequence(x, names[0])
    y = check_sequence(y, names[1], n_features=x.shape[1])
    m, n = x.shape[0], y.shape[0]
    kind, band = check_window(window, window_size, m, n, names)
    w = check_weights(weights, metric, x, y, weights_method, seed, names)
    fx, group_start, group_weight = feature_groups(x, w, names[0])
    fy, _, _ = feature_groups(y, w, names[1])
    pattern = STEP_PATTERNS[step_pattern]
    take_sqrt = metric == "euclidean"
    path = None
    if return_path:
        lo, hi = K.window_rows(kind, m, n, band)
        dlo, dhi = K.diagonal_bounds(lo, hi, n)
        cost, path = K.distance_and_path(
            K.pad_features(fx.T), K.pad_features(fy[::-1].T),
            group_start, group_weight, take_sqrt, pattern, dlo, dhi,
        )
    else:
        lo, hi = K.window_rows(kind, m, n, band)
        if m > n:  # the shorter sequence indexes the diagonal buffers
            lo, hi = K.transpose_window(lo, hi, n)
            fx, fy, m_, n_ = fy, fx, n, m
        else:
            m_, n_ = m, n
        dlo, dhi = K.diagonal_bounds(lo, hi, n_)
        fm = K.feature_multiple(group_start, take_sqrt, pattern)
        px, py = K.pad_features(fx.T, fm), K.pad_features(fy[::-1].T, fm)
        if fm > 1:
            group_start = np.array([0, px.shape[0]], np.int64)
        cost = K.distance(px, py, group_start, group_weight, take_sqrt, pattern, dlo, dhi)
    cost = float(cost)
    if not np.isfinite(cost):
        raise ValueError(
            f"no warping path joins the corners of sequences {names[0]!r} ({m} frames) and "
            f"{names[1]!r} ({n} frames) under step_pattern={step_pattern!r} and window={window!r}; "
            "use a wider window or a less constrained step pattern."
        )
    return DTWResult(
        cost=cost,
        normalized_cost=cost / normalization(step_pattern, m, n),
        path=path,
        weights=w,
        metric=metric,
        step_pattern=step_pattern,
        window=None if kind == K.NO_WINDOW else window,
        window_size=None if band < 0 else band,
        shape=(m, n),
    )
