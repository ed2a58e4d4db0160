"""Automatic weights of weighted derivative DTW (the paper's eqs. 5-10).

For a signal ``s`` (frames x dimensions) and its ``q``-th derivative ``s^(q)``,

    w_q = sum_r sum_t (s_r[P(t)] - s_r[t])^2 / sum_r sum_t (s^(q)_r[P(t)] - s^(q)_r[t])^2

with ``P`` a random permutation of the frames (the same for the signal and its derivatives),
summed over all dimensions ``r`` (eq. 10); ``w0 = 1`` and the weights of the two signals are
averaged (eqs. 7-9). For a uniformly random permutation the expectation of each sum is
``2 T var`` (population variance, per dimension), so the closed-form counterpart of the
estimator (``method="expectation"``) is ``sum_r var(s_r) / sum_r var(s^(q)_r)``: the ratio of the
expected sums, to which the permutation estimator converges as the signal (or the number of
permutations) grows.

The weights are ratios of sums of *squared* differences: they put the squared-Euclidean costs of
the derivatives on the scale of the signal's. They are meant for ``metric="sqeuclidean"``; for
``metric="euclidean"`` their square roots do the same job, and that is what
``automatic_weights(..., metric="euclidean")`` (and :func:`dynmodel.alignment.dtw.dtw` with
``weights="auto"``) returns. Scaling a signal's derivative by ``c`` scales its weight by ``1/c^2``
(``1/c`` for the Euclidean metric).

Examples
--------
>>> import numpy as np
>>> from dynmodel.alignment.weights import automatic_weights
>>> t = np.linspace(0, 2 * np.pi, 60)
>>> w = automatic_weights(np.sin(t), np.sin(1.3 * t), method="expectation")
>>> w[0], round(w[1], 1), round(w[2], 1)
(1.0, 70.2, 5332.1)
"""

from __future__ import annotations

import numpy as np

from .._validation import check_option
from .derivatives import derivative

__all__ = ["automatic_weights", "signal_weights", "pair_weights", "WEIGHT_METHODS"]

WEIGHT_METHODS = ("permutation", "expectation")
_MAX_REDRAWS = 100
_NAMES = {1: "first", 2: "second"}


def _as_signal(s, name: str) -> np.ndarray:
    s = np.asarray(s, dtype=np.float64)
    if s.ndim == 1:
        s = s[:, None]
    if s.ndim != 2:
        raise ValueError(f"sequence {name!r}: expected shape (n_frames,) or (n_frames, n_features), got {s.shape}.")
    if s.shape[0] == 0 or s.shape[1] == 0:
        raise ValueError(f"sequence {name!r} is empty (shape {s.shape}).")
    if not np.isfinite(s).all():
        bad = int(np.flatnonzero(~np.isfinite(s).all(axis=1))[0])
        raise ValueError(f"sequence {name!r} has NaN or inf values (first at frame {bad}).")
    return s


def _check_not_constant(s, derivatives, name: str) -> None:
    scale = float(np.max(np.abs(s)))
    tol = 1e3 * np.finfo(np.float64).eps * max(scale, np.finfo(np.float64).tiny)
    if np.sqrt(s.var(axis=0).sum()) <= tol:
        raise ValueError(
            f"sequence {name!r} is constant: its automatic weights are undefined (0/0). "
            "Pass explicit weights, e.g. weights=(1.0, 0.0, 0.0)."
        )
    for q, dq in derivatives.items():
        if np.sqrt(dq.var(axis=0).sum()) <= tol:
            raise ValueError(
                f"sequence {name!r} has a constant {_NAMES[q]} derivative (e.g. a straight line "
                f"for the first): its weight w{q} would be infinite. Pass explicit weights, "
                "e.g. weights=(1.0, 0.0, 0.0)."
            )


def signal_weights(s, method: str = "permutation", rng=None, n_permutations: int = 1, name: str = "x"):
    """The weights ``(1.0, w1, w2)`` of one signal (eqs. 5, 6 and 10), before averaging.

    Parameters
    ----------
    s : array_like, shape (n_frames,) or (n_frames, n_features)
        The signal; at least 3 frames, finite.
    method : {"permutation", "expectation"}
        The paper's permutation estimator, or its closed-form expectation (see the module).
    rng : numpy.random.Generator or int or None
        Random generator (or seed) of the permutations; ignored by ``"expectation"``.
    n_permutations : int
        Number of permutations whose numerators and denominators are summed (the paper uses
        one). A permutation that leaves the signal or a derivative unchanged (possible for very
        short signals) is redrawn.
    name : str
        Name of the signal in error messages.

    Returns
    -------
    tuple of float
        ``(1.0, w1, w2)``.

    Raises
    ------
    ValueError
        If the signal is constant, or its first or second derivative is constant (zero
        variance up to rounding), which would make a weight 0/0 or infinite.

    Examples
    --------
    >>> import numpy as np
    >>> s = np.cos(np.linspace(0, 3, 40))
    >>> signal_weights(s, rng=1) == signal_weights(s, rng=1)
    True
    """
    check_option("method", method, WEIGHT_METHODS)
    if isinstance(n_permutations, bool) or not isinstance(n_permutations, (int, np.integer)) or n_permutations < 1:
        raise ValueError(f"Invalid value for 'n_permutations': a positive integer is allowed, got {n_permutations!r}.")
    s = _as_signal(s, name)
    ders = {q: derivative(s, q, name=name) for q in (1, 2)}
    _check_not_constant(s, ders, name)
    if method == "expectation":
        num = s.var(axis=0).sum()
        return (1.0,) + tuple(float(num / ders[q].var(axis=0).sum()) for q in (1, 2))
    return (1.0,) + _permuted_ratios(s, ders, np.random.default_rng(rng), n_permutations, name)


def _permuted_ratios(s, ders, rng, n_permutations, name):
    """``(w1, w2)`` of the permutation estimator: the one computation behind every caller."""
    sums = np.zeros(3)
    for _ in range(n_permutations):
        for _attempt in range(_MAX_REDRAWS):
            p = rng.permutation(s.shape[0])
            drawn = np.array([np.sum((a[p] - a) ** 2) for a in (s, ders[1], ders[2])])
            if np.all(drawn > 0):
                break
        else:  # pragma: no cover - only for signals of a handful of frames
            raise ValueError(
                f"sequence {name!r}: {_MAX_REDRAWS} random permutations left the signal or a "
                "derivative unchanged; it is too short for the permutation estimator. "
                "Use method='expectation' or explicit weights."
            )
        sums += drawn
    return (float(sums[0] / sums[1]), float(sums[0] / sums[2]))


def automatic_weights(
    x,
    y=None,
    method: str = "permutation",
    seed=0,
    metric: str = "sqeuclidean",
    n_permutations: int = 1,
    names=("x", "y"),
) -> tuple[float, float, float]:
    """Weights ``(w0, w1, w2)`` of the signal and its derivatives for weighted derivative DTW.

    ``w0 = 1``; ``w1`` and ``w2`` are the means over the two signals of each signal's ratio of
    permuted sums of squares (paper eqs. 5-10, see the module docstring).

    Parameters
    ----------
    x, y : array_like, shape (n_frames,) or (n_frames, n_features)
        The two signals to be aligned (``y`` optional: then the weights of ``x`` alone).
    method : {"permutation", "expectation"}
        ``"permutation"``: the paper's estimator with a random permutation per signal, seeded,
        reproducible. ``"expectation"``: its closed form, ``sum var(s) / sum var(s^(q))``.
    seed : int, numpy.random.Generator or None
        Seed of the permutations (the permutation of ``x`` is drawn first, then that of ``y``).
    metric : {"sqeuclidean", "euclidean"}
        The metric the weights are for: the ratios as they are for ``"sqeuclidean"``, their
        square roots for ``"euclidean"``.
    n_permutations : int
        Permutations per signal whose sums are pooled (1 in the paper).
    names : tuple of str
        Names of the two signals in error messages.

    Returns
    -------
    tuple of float
        ``(1.0, w1, w2)``.

    Raises
    ------
    ValueError
        If a signal is constant or has a constant derivative (the weight would be 0/0 or
        infinite: pass explicit weights instead), is shorter than 3 frames, or holds NaN/inf.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = np.cumsum(rng.normal(size=(80, 2)), axis=0)
    >>> y = np.cumsum(rng.normal(size=(60, 2)), axis=0)
    >>> automatic_weights(x, y, seed=3) == automatic_weights(x, y, seed=3)
    True
    >>> w = automatic_weights(x, y, method="expectation")
    >>> w_e = automatic_weights(x, y, method="expectation", metric="euclidean")
    >>> bool(np.allclose(np.sqrt(w), w_e))
    True
    """
    check_option("metric", metric, ("sqeuclidean", "euclidean"))
    check_option("method", method, WEIGHT_METHODS)
    rng = np.random.default_rng(seed)
    signals = [(x, names[0])] + ([] if y is None else [(y, names[1])])
    per_signal = np.array([signal_weights(s, method, rng, n_permutations, name) for s, name in signals])
    w = per_signal.mean(axis=0)
    if metric == "euclidean":
        w = np.sqrt(w)
    return (1.0, float(w[1]), float(w[2]))


def _state_key(rng) -> tuple:
    """A hashable copy of a generator's state (two generators with equal keys draw alike)."""
    state = rng.bit_generator.state
    inner = state["state"]
    return (state["bit_generator"], *(inner[k] for k in sorted(inner)), state.get("has_uint32"),
            state.get("uinteger"))


def pair_weights(signals, pairs, method: str = "permutation", seed=0, metric: str = "sqeuclidean",
                 names=None) -> np.ndarray:
    """``automatic_weights(signals[a], signals[b], ...)`` of many pairs, each signal's work done once.

    The weights of a pair are the mean of two per-signal estimates (eqs. 7-9). The closed form
    (``"expectation"``) depends on the signal alone: it is computed once per signal, ``n`` in
    all. The permutation estimator draws the first signal's permutation from a fresh generator
    seeded with ``seed``, then the second's from the same generator: the first signal's estimate
    is fixed (once per signal), the second's depends on the generator state the first left, which
    depends only on the first signal's length (and, for signals of a handful of frames, on
    redraws). It is computed once per signal and distinct state: ``n × L`` estimates in all, ``L``
    the number of distinct lengths (30 for sequences of 60-90 frames), not one per pair. A seed
    that is not an integer (a ``Generator``, whose state runs on from pair to pair, or ``None``)
    leaves nothing to share: every pair is estimated in turn, as ``automatic_weights`` does.

    Parameters
    ----------
    signals : list of array_like (n_frames, n_features)
        The signals.
    pairs : array_like of int, shape (n_pairs, 2)
        Index pairs ``(a, b)``: ``signals[a]`` is the first signal of the pair.
    method, seed, metric
        As in :func:`automatic_weights`.
    names : list of str, optional
        Names of the signals in error messages.

    Returns
    -------
    ndarray, shape (n_pairs, 3)
        Row ``p`` equals ``automatic_weights(signals[a], signals[b], method, seed, metric)``, bit
        for bit.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> s = [np.cumsum(rng.normal(size=(n, 2)), axis=0) for n in (30, 40, 30)]
    >>> w = pair_weights(s, [(0, 1), (0, 2), (1, 2)], seed=5)
    >>> bool(np.all(w[2] == automatic_weights(s[1], s[2], seed=5)))
    True
    """
    check_option("metric", metric, ("sqeuclidean", "euclidean"))
    check_option("method", method, WEIGHT_METHODS)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    names = [f"sequence {k}" for k in range(len(signals))] if names is None else list(names)
    shared = method == "expectation" or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool))
    if not shared:
        return np.array([automatic_weights(signals[a], signals[b], method, seed, metric, names=(names[a], names[b]))
                         for a, b in pairs.tolist()]).reshape(-1, 3)
    used = np.unique(pairs)
    checked = {}
    for k in used.tolist():  # in index order: the first bad signal is the one named
        s = _as_signal(signals[k], names[k])
        ders = {q: derivative(s, q, name=names[k]) for q in (1, 2)}
        _check_not_constant(s, ders, names[k])
        checked[k] = (s, ders)
    n = len(signals)
    first = np.zeros((n, 3))
    if method == "expectation":
        for k, (s, ders) in checked.items():
            num = s.var(axis=0).sum()
            first[k] = (1.0,) + tuple(float(num / ders[q].var(axis=0).sum()) for q in (1, 2))
        second, which = first, pairs[:, 1]
    else:
        # the state the first signal's draw leaves, as a small integer per signal
        state_class = np.zeros(n, np.int64)
        states, keys = [], {}
        for k in np.unique(pairs[:, 0]).tolist():
            rng = np.random.default_rng(seed)
            s, ders = checked[k]
            first[k] = (1.0,) + _permuted_ratios(s, ders, rng, 1, names[k])
            key = _state_key(rng)
            if key not in keys:
                keys[key] = len(states)
                states.append(rng.bit_generator.state)
            state_class[k] = keys[key]
        code = pairs[:, 1] * len(states) + state_class[pairs[:, 0]]
        distinct, which = np.unique(code, return_inverse=True)
        second = np.empty((len(distinct), 3))
        for m, c in enumerate(distinct.tolist()):
            b, cls = divmod(c, len(states))
            rng = np.random.default_rng(seed)
            rng.bit_generator.state = states[cls]
            s, ders = checked[b]
            second[m] = (1.0,) + _permuted_ratios(s, ders, rng, 1, names[b])
    # the mean of the two estimates, as ``np.array([w_a, w_b]).mean(axis=0)`` computes it
    out = (first[pairs[:, 0]] + second[which]) / 2.0
    if metric == "euclidean":
        out = np.sqrt(out)
    out[:, 0] = 1.0
    return out
