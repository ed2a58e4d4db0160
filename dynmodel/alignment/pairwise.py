"""All-pairs (weighted derivative) DTW of a set of sequences, in parallel across cores.

:func:`pairwise_costs` runs the pairs' distance-only kernel (memory linear in the sequence
length) in chunks of pairs on a thread pool, the kernel releasing the GIL; :func:`pairwise_alignments` also returns the
warping paths (for the alignment graph), the pairs running in a thread pool over a kernel that
releases the GIL. Both give exactly what :func:`dynmodel.alignment.dtw.dtw` gives on each pair
(``dtw(sequences[i], sequences[j], **kw)`` with ``i < j``), including ``weights="auto"``, which
estimates the weights for every pair from the two sequences with the same seed.

Examples
--------
>>> import numpy as np
>>> from dynmodel.alignment.pairwise import pairwise_costs, pairwise_alignments
>>> rng = np.random.default_rng(0)
>>> seqs = [rng.normal(size=(n, 2)) for n in (20, 25, 30)]
>>> c = pairwise_costs(seqs)
>>> c.shape, bool(np.all(c == c.T)), float(c[0, 0])
((3, 3), True, 0.0)
>>> res = pairwise_alignments(seqs)
>>> sorted(res), bool(np.isclose(res[0, 2].cost, c[0, 2]))
([(0, 1), (0, 2), (1, 2)], True)
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import _kernels as K
from . import _row_kernels as R
from .._validation import check_option
from .dtw import (
    METRICS,
    STEP_PATTERNS,
    DTWResult,
    check_sequence,
    check_weights,
    check_window,
    dtw,
    feature_groups,
)
from .weights import WEIGHT_METHODS
from .weights import pair_weights as automatic_pair_weights

__all__ = ["pairwise_costs", "pairwise_alignments"]


def _as_list(sequences, names):
    if isinstance(sequences, Mapping):
        names = list(sequences) if names is None else list(names)
        arrays = list(sequences.values())
    else:
        arrays = list(sequences)
        names = [f"sequence {k}" for k in range(len(arrays))] if names is None else list(names)
    if len(arrays) == 0:
        raise ValueError("'sequences' is empty: give at least one sequence.")
    if len(names) != len(arrays):
        raise ValueError(f"'names' has {len(names)} entries for {len(arrays)} sequences.")
    names = [str(n) for n in names]
    first = check_sequence(arrays[0], names[0])
    checked = [first] + [check_sequence(a, nm, n_features=first.shape[1]) for a, nm in zip(arrays[1:], names[1:])]
    return checked, names


def _check_pairs(pairs, n):
    if pairs is None:
        return np.array([(i, j) for i in range(n) for j in range(i + 1, n)], np.int64).reshape(-1, 2)
    out = np.asarray([tuple(p) for p in pairs], dtype=np.int64).reshape(-1, 2)
    if out.size and (out.min() < 0 or out.max() >= n):
        raise ValueError(f"Invalid value for 'pairs': indices must be in [0, {n - 1}], got {pairs!r}.")
    return out


def _run_in_threads(run, work, n_jobs):
    """``run(indices)`` over chunks of pairs in a thread pool (largest first); results in order."""
    n = len(work)
    out = np.empty(n)
    workers = min(n_jobs or os.cpu_count() or 1, max(n, 1))
    if workers <= 1 or n < 2:
        out[:] = run(np.arange(n))
        return out
    order = np.argsort(-np.asarray(work), kind="stable")
    chunks = [order[k::4 * workers] for k in range(4 * workers)]  # balanced, many more than workers
    chunks = [np.sort(c) for c in chunks if len(c)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for c, res in zip(chunks, pool.map(run, chunks)):
            out[c] = res
    return out


def pairwise_costs(sequences, *, names=None, pairs=None, weights=(1.0, 0.0, 0.0), metric="sqeuclidean",
                   step_pattern="symmetric1", window=None, window_size=None,
                   weights_method="permutation", seed=0, normalized=False, n_jobs=None) -> np.ndarray:
    """The ``(n, n)`` matrix of DTW costs between all pairs of ``n`` sequences.

    Parameters
    ----------
    sequences : list of array_like (n_frames, n_features), or mapping name -> array
        The sequences (lengths may differ, features may not).
    names : list of str, optional
        Names used in error messages (default: the mapping's keys or "sequence k").
    pairs : iterable of (int, int), optional
        Compute only these pairs (default all ``i < j``); the entries of the other pairs are
        NaN (the diagonal stays 0). :mod:`dynmodel.alignment.distributed` runs blocks of pairs so.
    weights, metric, step_pattern, window, window_size, weights_method, seed
        As in :func:`dynmodel.alignment.dtw.dtw`; ``weights="auto"`` estimates them per pair.
    normalized : bool
        Return ``normalized_cost`` (``cost / (M + N)``) instead of the total cost.
    n_jobs : int, optional
        Threads (default: the number of CPUs); the kernel releases the GIL.

    Returns
    -------
    ndarray, shape (n, n)
        Symmetric, zero on the diagonal; entry ``(i, j)`` is ``dtw(s_i, s_j, ...).cost`` for
        ``i < j`` (for a given pair ``(i, j)``, both entries hold ``dtw(s_i, s_j, ...).cost``).

    Raises
    ------
    ValueError
        As :func:`dynmodel.alignment.dtw.dtw`, naming the sequence or pair at fault.

    Examples
    --------
    >>> import numpy as np
    >>> pairwise_costs([np.zeros(4), np.ones(5)], step_pattern="symmetric1")
    array([[0., 5.],
           [5., 0.]])
    >>> pairwise_costs([np.zeros(4), np.ones(5), np.ones(3)], pairs=[(0, 2)], step_pattern="symmetric1")
    array([[ 0., nan,  4.],
           [nan,  0., nan],
           [ 4., nan,  0.]])
    """
    check_option("metric", metric, METRICS)
    check_option("step_pattern", step_pattern, STEP_PATTERNS)
    arrays, names = _as_list(sequences, names)
    n = len(arrays)
    index = _check_pairs(pairs, n)
    costs = pair_costs(arrays, names, index, weights=weights, metric=metric, step_pattern=step_pattern,
                       window=window, window_size=window_size, weights_method=weights_method, seed=seed,
                       normalized=normalized, n_jobs=n_jobs)
    out = np.zeros((n, n)) if pairs is None else np.where(np.eye(n, dtype=bool), 0.0, np.nan)
    out[index[:, 0], index[:, 1]] = costs
    out[index[:, 1], index[:, 0]] = costs
    return out


def pair_costs(arrays, names, pairs, *, weights=(1.0, 0.0, 0.0), metric="sqeuclidean",
               step_pattern="symmetric1", window=None, window_size=None, weights_method="permutation",
               seed=0, normalized=False, n_jobs=None, no_path="raise") -> np.ndarray:
    """The costs of the index ``pairs`` (an ``(n_pairs, 2)`` int64 array) of checked sequences.

    The one way to the distance kernel: :func:`pairwise_costs` and the blocks of
    :mod:`dynmodel.alignment.distributed` both call it. ``arrays`` are as returned by
    :func:`~dynmodel.alignment.dtw.check_sequence`. A window too narrow for a pair raises; a pair
    the step pattern leaves without a warping path raises (``no_path="raise"``) or gets ``inf``
    (``no_path="inf"``).
    """
    check_option("metric", metric, METRICS)
    check_option("step_pattern", step_pattern, STEP_PATTERNS)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    lengths = [len(a) for a in arrays]
    kind, band = _check_windows(window, window_size, lengths, names, pairs)
    auto = isinstance(weights, str)
    if auto:
        if weights != "auto":
            check_weights(weights, metric, None, None, weights_method, seed, None)  # raises, naming it
        check_option("weights_method", weights_method, WEIGHT_METHODS)
        # each sequence's share of the estimate once, not once per pair (bitwise the same)
        pair_weights = automatic_pair_weights(arrays, pairs, weights_method, seed, metric, names)
        w_for_groups = (1.0, 1.0, 1.0)
    else:
        w_for_groups = check_weights(weights, metric, None, None, weights_method, seed, None)
        pair_weights = np.tile(np.array(w_for_groups), (len(pairs), 1))
    feats = []
    for a, nm in zip(arrays, names):
        f, group_start, group_weight = feature_groups(a, w_for_groups, nm)
        feats.append(f.T)
    used = np.array([q for q, w in enumerate(w_for_groups) if w != 0])
    pair_weights = np.ascontiguousarray(pair_weights[:, used])
    take_sqrt = metric == "euclidean"
    fm = K.feature_multiple(group_start, take_sqrt, STEP_PATTERNS[step_pattern])
    padded = [K.pad_features(f, fm) for f in feats]
    n_features = padded[0].shape[0]
    if fm > 1:
        group_start = np.array([0, n_features], np.int64)
    lengths = np.array([f.shape[1] for f in feats], np.int64)
    starts = np.concatenate([[0], np.cumsum((lengths + K._PADCOLS) * n_features)[:-1]]).astype(np.int64)
    flat = np.concatenate([p.ravel() for p in padded])
    pattern = STEP_PATTERNS[step_pattern]
    if pattern != K.SYMMETRIC_P1 and (len(group_start) > 2 or take_sqrt):
        # weighted groups (derivative DTW) or the Euclidean metric: the row kernel, 1.8x faster
        # there, bitwise equal; one plain group keeps the diagonal kernel's fused pass (as fast)
        def run(sel):
            return R.pairwise_distances(flat, starts, lengths, n_features, pairs[sel], group_start,
                                        pair_weights[sel], take_sqrt, pattern, kind, band)
    else:
        flat_reversed = np.concatenate([K.pad_features(f[:, ::-1], fm).ravel() for f in feats])

        def run(sel):
            return K.pairwise_distances(flat, flat_reversed, starts, lengths, n_features, pairs[sel],
                                        group_start, pair_weights[sel], take_sqrt, pattern, kind, band)
    costs = _run_in_threads(run, lengths[pairs[:, 0]] * lengths[pairs[:, 1]], n_jobs)
    unreachable = ~np.isfinite(costs)
    if unreachable.any() and no_path != "inf":
        a, b = pairs[int(np.flatnonzero(unreachable)[0])].tolist()
        raise ValueError(
            f"no warping path joins the corners of sequences {names[a]!r} ({lengths[a]} frames) and "
            f"{names[b]!r} ({lengths[b]} frames) under step_pattern={step_pattern!r} and "
            f"window={window!r}; use a wider window or a less constrained step pattern."
        )
    costs[unreachable] = np.inf
    if normalized:  # as ``c / normalization(step_pattern, M, N)``, pair by pair
        divisor = (lengths[pairs[:, 0]] + lengths[pairs[:, 1]]).astype(np.float64)
        costs = costs / (np.full(len(pairs), np.nan) if step_pattern == "symmetric1" else divisor)
    return costs


def _length_pairs(lengths, pairs):
    """The distinct ``(M, N)`` of the pairs, in the order of their first pair, and that pair."""
    lengths = np.asarray(lengths, np.int64)
    if not len(pairs):
        return [], np.zeros(0, np.int64), np.zeros(0, np.int64)
    m, n = lengths[pairs[:, 0]], lengths[pairs[:, 1]]
    code = m * (int(lengths.max()) + 1) + n
    distinct, first, inverse = np.unique(code, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    return [(int(m[first[k]]), int(n[first[k]]), int(first[k])) for k in order], order, inverse


def _check_windows(window, window_size, lengths, names, pairs):
    """``check_window`` of every pair, once per distinct pair of lengths (in pair order, so the
    first pair at fault is the one named)."""
    kind, band = K.NO_WINDOW, -1
    for m, n, p in _length_pairs(lengths, pairs)[0]:
        a, b = pairs[p].tolist()
        kind, band = check_window(window, window_size, m, n, (names[a], names[b]))
    return kind, band


def edge_costs(arrays, names, pairs, **kwargs) -> np.ndarray:
    """:func:`pair_costs` of the ``pairs`` of an alignment graph: ``inf`` (no edge) for a pair that
    the window or step pattern leaves without a warping path, instead of an error.

    The one way to the graph's edges: :func:`dynmodel.alignment.graph.alignment_graph` and the
    blocks of :mod:`dynmodel.alignment.distributed` both call it.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    window, window_size = kwargs.get("window"), kwargs.get("window_size")
    distinct, order, inverse = _length_pairs([len(a) for a in arrays], pairs)
    narrow = np.zeros(len(distinct), bool)
    for k, (m, n, _) in enumerate(distinct):
        try:
            check_window(window, window_size, m, n)
        except ValueError as err:
            if "window too narrow" not in str(err):
                raise
            narrow[k] = True
    ok = np.ones(len(pairs), bool)
    if len(pairs):
        rank = np.empty(len(order), np.int64)
        rank[order] = np.arange(len(order))
        ok = ~narrow[rank[inverse.ravel()]]
    costs = np.full(len(pairs), np.inf)
    costs[ok] = pair_costs(arrays, names, pairs[ok], **{**kwargs, "no_path": "inf"})
    return costs


def pairwise_alignments(sequences, pairs=None, *, names=None, return_path=True, n_jobs=None,
                        **dtw_kwargs) -> dict[tuple[int, int], DTWResult]:
    """Align the given pairs of sequences (all ``i < j`` by default), with their warping paths.

    Parameters
    ----------
    sequences : list of array_like (n_frames, n_features), or mapping name -> array
        The sequences; results are keyed by their positions.
    pairs : iterable of (int, int), optional
        Index pairs to align; default all ``(i, j)`` with ``i < j``.
    names : list of str, optional
        Names used in error messages.
    return_path : bool
        Compute the warping paths (default).
    n_jobs : int, optional
        Threads (default: the number of CPUs).
    **dtw_kwargs
        Passed to :func:`dynmodel.alignment.dtw.dtw` (``weights``, ``metric``, ``step_pattern``,
        ``window``, ``window_size``, ``weights_method``, ``seed``).

    Returns
    -------
    dict of (int, int) to DTWResult
        ``result[i, j]`` aligns ``sequences[i]`` (rows, ``path[:, 0]``) with ``sequences[j]``.

    Examples
    --------
    >>> import numpy as np
    >>> res = pairwise_alignments([np.arange(5.0), np.arange(7.0), np.arange(6.0)], pairs=[(2, 0)])
    >>> list(res), res[2, 0].shape
    ([(2, 0)], (6, 5))
    """
    arrays, names = _as_list(sequences, names)
    index_pairs = [tuple(int(v) for v in p) for p in _check_pairs(pairs, len(arrays))]
    if "names" in dtw_kwargs:
        raise TypeError("pass 'names' as the names of all sequences, not of a pair.")

    def one(pair):
        a, b = pair
        return dtw(arrays[a], arrays[b], return_path=return_path, names=(names[a], names[b]), **dtw_kwargs)

    workers = n_jobs or os.cpu_count() or 1
    if workers == 1 or len(index_pairs) < 2:
        results = [one(p) for p in index_pairs]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(one, index_pairs))
    return dict(zip(index_pairs, results))
