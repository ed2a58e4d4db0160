"""Leave-one-out re-alignment: each sequence put on a common time base made without it.

Judging a sequence against a time base it made itself favours it: the reference of an
alignment has an exact (identity) time map while every other sequence carries the DTW's errors,
and the others' amplitude is warped to look like it -- so the reference is never atypical
(an audit found p ≈ 0.999 for it in 87-100 % of homogeneous populations). Here the alignment
is *redone without the judged sequence*: the others are aligned among themselves exactly as
``dm.align`` did (same method, weights and DTW options, read from ``attrs["align_arguments"]``;
reference: the medoid of their graph), and the judged sequence is then aligned to that reference
along its own cheapest path through the others. Every sequence, the original reference included,
is judged as a newcomer with its alignment errors, like the others were when the model was made.

Where ``dm.align`` compared audio or smoothed features, the same features are recomputed (the
MFCCs from each sequence's own media file); they are standardised once over all sequences, so
the judged sequence contributes to one scale factor per feature block (face, audio) of the
others' alignment, and to nothing else.

The pairwise DTW alignments are computed once (one graph of all sequences); each leave-one-out
alignment reuses them (only the shortest paths and warps are recomputed), so this costs about one
``dm.align``.

Examples
--------
>>> import dynmodel as dm
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> _, trajectories = simulate_aligned(n_sequences=6, seed=2)
>>> aligned = dm.align(trajectories, features="face", smoothing=0)
>>> cases = leave_one_out_alignments(aligned)
>>> case = cases[aligned.attrs["reference"]]
>>> case.others.attrs["reference"] != aligned.attrs["reference"]
True
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .. import _dims as D
from ..alignment import timemap as tm
from ..alignment.common import PIPELINE_DEFAULTS, _check_method, alignment_features
from .._validation import check_int, check_option
from ..alignment.consensus import consensus_warp
from ..alignment.dtw import STEP_PATTERNS
from ..datasets import frame_rate
from ..alignment.graph import (AlignmentGraph, WarpAlongPath, alignment_graph, medoid, path_text, shortest_path,
                               shortest_path_tree)
from .manipulate import source_trajectories

__all__ = ["LeaveOneOut", "leave_one_out_alignments", "realignments", "can_realign"]


@dataclass
class LeaveOneOut:
    """One sequence on the common time base of the others (:func:`leave_one_out_alignments`).

    Attributes
    ----------
    others : xarray.Dataset
        The other sequences aligned among themselves (an ``aligned`` dataset).
    trajectory : ndarray (ref_frame, mode)
        The judged sequence resampled on the others' time base.
    time_map : ndarray (ref_frame,)
        Its time map to the others' reference.
    path : str
        The path it was aligned along ("s7 → s4 → s3").
    cost : float
        Its alignment cost along that path.
    frozen_fraction : float
        Fraction of reference frames its raw (many-to-one) path freezes.

    Examples
    --------
    >>> import dynmodel as dm
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> case = leave_one_out_alignments(dm.align(simulate_aligned(n_sequences=5, seed=3)[1], features="face", smoothing=0))["s1"]
    >>> case.trajectory.shape[0] == case.others.sizes["ref_frame"]
    True
    """

    others: xr.Dataset
    trajectory: np.ndarray
    time_map: np.ndarray
    path: str
    cost: float
    frozen_fraction: float


def can_realign(aligned) -> bool:
    """Whether ``aligned`` carries what re-alignment needs (source trajectories, the call's arguments).

    Examples
    --------
    >>> import xarray as xr
    >>> can_realign(xr.Dataset())
    False
    """
    args = aligned.attrs.get("align_arguments")
    if not args or "source_trajectory" not in aligned:
        return False
    args = json.loads(args)
    if args.get("method") == "linear":
        return False
    # audio features are recomputed from each sequence's own media file, so those must be named
    uses_audio = args.get("features", "face") in ("audio", "audio+face", "auto")
    return not uses_audio or (D.SOURCE in aligned.coords
                              and all(str(s) for s in aligned[D.SOURCE].values))


def _subgraph(graph, keep):
    index = {old: new for new, old in enumerate(keep)}
    results = {}
    for (i, j), res in graph.results.items():
        if i in index and j in index:
            a, b = index[i], index[j]
            # the DTW result is (seq_i, seq_j) with i < j; keep() is increasing, so the order holds
            results[(a, b)] = res
    return AlignmentGraph([graph.names[i] for i in keep], [graph.lengths[i] for i in keep],
                          graph.dense_cost()[np.ix_(keep, keep)], results, graph.normalized, graph.parameters)


def leave_one_out_alignments(aligned, consensus=None, step_pattern=None, smoothing=None) -> dict:
    """Every sequence on a common time base made without it (see the module docstring).

    Parameters
    ----------
    aligned : xarray.Dataset
        An ``aligned`` dataset made by ``dm.align`` (it carries ``source_trajectory`` and
        ``attrs["align_arguments"]``), with at least 3 sequences.
    consensus : bool or None
        Average each time map over the graph's routes (:mod:`dynmodel.alignment.consensus`), or
        take the shortest path (the direct edge for ``method="wddtw"``). None: as ``dm.align``
        did. Typicality passes False (see :func:`~dynmodel.dynamics.typicality.loo_statistics`).
    step_pattern : {None, "symmetric1", "symmetric2", "symmetricP1"}
        The DTW step pattern of the re-alignment. None: as ``dm.align`` did. Typicality passes
        ``"symmetricP1"`` (its ``realign_step_pattern``) unless its null is heavy-tailed. Where
        that step pattern leaves a pair of sequences without a warping path (one more than about
        twice as long as the other), the re-alignment takes ``dm.align``'s instead, warns
        (:class:`~dynmodel.QualityWarning`) and records it in ``attrs["dynmodel_warnings"]``.
    smoothing : int or None
        Savitzky-Golay window (frames) of the features the re-alignment's DTW compares (0: none).
        None: as ``dm.align`` did. The time maps it finds warp the stored (unsmoothed)
        trajectories, so only the alignment sees the smoothing. Typicality passes its
        ``realign_smoothing`` (default None), and 9 for its second, confirming re-alignment from
        20 to 49 sequences (``confirm_smoothing``).

    Returns
    -------
    dict of str to LeaveOneOut
        One entry per sequence, in the dataset's order.

    Examples
    --------
    >>> import dynmodel as dm
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned = dm.align(simulate_aligned(n_sequences=5, seed=3)[1], features="face", smoothing=0)
    >>> list(leave_one_out_alignments(aligned)) == [str(s) for s in aligned.sequence.values]
    True
    """
    return realignments(aligned, consensus, step_pattern, smoothing)[1]


def realignments(aligned, consensus=None, step_pattern=None, smoothing=None):
    """All sequences re-aligned among themselves, and each one on a time base made without it.

    The same graph and warps serve both, so the first (what a model "fitted on all sequences"
    sees) is made exactly as every leave-one-out set is: typicality takes its number of modes
    from it (:func:`~dynmodel.dynamics.typicality.loo_statistics`), so that it matches the time
    maps the members are judged on, whatever ``dm.align`` averaged.

    Parameters
    ----------
    aligned : xarray.Dataset
        As for :func:`leave_one_out_alignments`.
    consensus : bool or None
        As for :func:`leave_one_out_alignments`.
    step_pattern : str or None
        As for :func:`leave_one_out_alignments`.
    smoothing : int or None
        As for :func:`leave_one_out_alignments`.

    Returns
    -------
    everyone : xarray.Dataset
        All sequences aligned among themselves (reference: the medoid of the whole graph), an
        ``aligned`` dataset; with ``consensus=None``, ``step_pattern=None`` and a dataset from
        ``dm.align`` it has the time maps ``dm.align`` gave. ``attrs["step_pattern"]`` is the
        step pattern used (``attrs["dynmodel_warnings"]`` says why, when it is not the one
        asked for); ``attrs["smoothing"]`` the feature smoothing the DTW compared (frames).
    cases : dict of str to LeaveOneOut
        As :func:`leave_one_out_alignments` returns.

    Examples
    --------
    >>> import dynmodel as dm
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned = dm.align(simulate_aligned(n_sequences=5, seed=3)[1], features="face", smoothing=0)
    >>> everyone, cases = realignments(aligned, consensus=False)
    >>> everyone.attrs["reference"] == aligned.attrs["reference"], len(cases)
    (True, 5)
    """
    if not can_realign(aligned):
        raise ValueError("'aligned' cannot be re-aligned: it carries no source trajectories or no "
                         "'align_arguments' (made by an older dynmodel, by hand, or with method='linear'), "
                         "or it was aligned on audio features but names no source media files to "
                         "recompute them from; align again with dm.align, or pass realign=False.")
    args = json.loads(aligned.attrs["align_arguments"])
    method = args.pop("method")
    weights = args.pop("weights")
    weights = tuple(weights) if isinstance(weights, list) else weights
    smooth, normalized = bool(args.pop("smooth")), bool(args.pop("normalized"))
    features = str(args.pop("features", "face"))
    as_smoothed = int(args.pop("smoothing", 0))
    smoothing = as_smoothed if smoothing is None else check_int("smoothing", smoothing, low=0)
    audio_balance = float(args.pop("audio_balance", PIPELINE_DEFAULTS["audio_balance"]))
    consensus_used = bool(args.pop("consensus", False))
    consensus = consensus_used if consensus is None else bool(check_option("consensus", consensus, (True, False)))
    trajectories = source_trajectories(aligned)
    names = [str(s) for s in aligned[D.SEQUENCE].values]
    if len(names) < 3:
        raise ValueError(f"leave-one-out re-alignment needs at least 3 sequences, got {len(names)}.")
    lengths = aligned[D.N_FRAMES].values.astype(int)
    source = trajectories["trajectory"].transpose(D.SEQUENCE, D.FRAME, D.MODE).values
    seqs = {n: _filled(source[i, : lengths[i]]) for i, n in enumerate(names)}
    # the DTW compares what dm.align compared (face, audio MFCCs, smoothing): the same features,
    # recomputed from the stored face trajectories and the sequences' own media files
    compared = seqs
    if features != "face" or smoothing:
        with_sources = trajectories.assign_coords(
            {c: aligned[c] for c in (D.SOURCE, D.SPEAKER, D.UTTERANCE) if c in aligned.coords})
        with_sources.attrs["fps"] = frame_rate(aligned)
        feats = alignment_features(with_sources, features, audio_balance, smoothing)
        fvals = feats["trajectory"].transpose(D.SEQUENCE, D.FRAME, D.MODE).values
        compared = {n: _filled(fvals[i, : lengths[i]]) for i, n in enumerate(names)}
    w = _check_method(method, weights if method in ("wddtw", "gwddtw") else "auto")
    as_aligned = str(args.pop("step_pattern", PIPELINE_DEFAULTS["step_pattern"]))
    used = as_aligned if step_pattern is None else check_option("step_pattern", step_pattern, tuple(STEP_PATTERNS))
    graph = alignment_graph(compared, weights=w, normalized=normalized, step_pattern=used, **args)
    recorded = {}
    unaligned = graph.parameters.get("unaligned_pairs") or []
    if used != as_aligned and unaligned:
        from ..exceptions import ATTR, QualityWarning, warn

        a, b = unaligned[0]
        fallback = QualityWarning(
            f"step_pattern={used!r} leaves {len(unaligned)} pair(s) without a warping path (e.g. {a!r} and "
            f"{b!r}: one more than about twice as long as the other), so the re-alignment used dm.align's "
            f"step_pattern={as_aligned!r}; its typicality calibration is that of {as_aligned!r} "
            f"(benchmarks/README.md). Trim the clips to similar lengths to re-align with {used!r}.")
        recorded = {ATTR: warn(fallback, xr.Dataset(), stacklevel=3).attrs[ATTR]}
        used = as_aligned
        graph = alignment_graph(compared, weights=w, normalized=normalized, step_pattern=used, **args)
    warps = _Warps(graph, smooth)
    modes = aligned[D.MODE].values
    fps = frame_rate(aligned)

    def among_themselves(keep):
        # what dm.align does on these sequences (align_to_common_time_base with this graph), with
        # the warps shared between the sets (tests check the two agree)
        sub = graph if len(keep) == len(names) else _subgraph(graph, keep)
        reference = medoid(sub)
        if consensus:
            rows = [consensus_warp(sub, n, reference, smooth=smooth, warp=warps) for n in sub.names]
        else:
            if method == "gwddtw":
                tree = {n: p for n, (p, _) in shortest_path_tree(sub, reference).items()}
            else:
                tree = {n: ([reference] if n == reference else [n, reference]) for n in sub.names}
            rows = [warps(tree[n]) for n in sub.names]
        return xr.Dataset(
            {"trajectory": ((D.SEQUENCE, D.REF_FRAME, D.MODE), np.stack([tm.resample(seqs[n], r.time_map) for n, r in zip(sub.names, rows)])),
             "time_map": ((D.SEQUENCE, D.REF_FRAME), np.stack([r.time_map for r in rows])),
             "cost": ((D.SEQUENCE,), np.array([r.cost for r in rows])),
             "frozen_fraction": ((D.SEQUENCE,), np.array([r.frozen_fraction for r in rows])),
             "path": ((D.SEQUENCE,), [path_text(r.path) for r in rows])},
            coords={D.SEQUENCE: sub.names, D.MODE: modes},
            attrs={"reference": reference, "fps": fps, "step_pattern": used, "smoothing": smoothing, **recorded},
        )

    everyone = among_themselves(list(range(len(names))))
    out = {}
    for k, name in enumerate(names):
        others = among_themselves([i for i in range(len(names)) if i != k])
        reference = others.attrs["reference"]
        if consensus:  # the routes through the others (the judged sequence is no pivot of theirs)
            warp = consensus_warp(graph, name, reference, smooth=smooth, warp=warps)
            path = warp.path
        else:
            path = shortest_path(graph, name, reference) if method == "gwddtw" else [name, reference]
            warp = warps(path)
        out[name] = LeaveOneOut(others=others, trajectory=tm.resample(seqs[name], warp.time_map),
                                time_map=np.asarray(warp.time_map, dtype=float), path=path_text(path),
                                cost=float(warp.cost), frozen_fraction=float(warp.frozen_fraction))
    return everyone, out


class _Warps:
    """:func:`~dynmodel.alignment.graph.warp_along_path`, remembering edges and paths already composed."""

    def __init__(self, graph, smooth):
        self.graph, self.smooth, self.edges, self.paths = graph, smooth, {}, {}

    def edge(self, reference, source):
        key = (reference, source)
        if key not in self.edges:
            self.edges[key] = self.graph.edge(reference, source, smooth=self.smooth)
        return self.edges[key]

    def __call__(self, path):
        path = tuple(path)
        if path not in self.paths:
            g = self.graph
            h = np.arange(g.lengths[g.index(path[-1])], dtype=float)
            raw, cost = h.copy(), 0.0
            for reference, source in zip(path[::-1][:-1], path[::-1][1:]):
                edge, edge_raw = self.edge(reference, source)
                h, raw = tm.compose(h, edge), tm.compose(raw, edge_raw)
                cost += g.cost_between(g.index(reference), g.index(source))
            self.paths[path] = WarpAlongPath(list(path), h, raw, cost, tm.frozen_fraction(raw))
        return self.paths[path]


def _filled(x):
    bad = ~np.isfinite(x).all(1)
    if bad.any() and not bad.all():
        f = np.arange(len(x))
        x = x.copy()
        x[bad] = np.stack([np.interp(f[bad], f[~bad], x[~bad, m]) for m in range(x.shape[1])], 1)
    return x
