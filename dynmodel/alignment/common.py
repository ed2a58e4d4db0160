"""The common time base: every sequence on the frames of one reference, and transfer of timing.

:func:`align_to_common_time_base` maps every sequence of a ``trajectories`` dataset onto one
reference sequence (given by name, or the medoid of the alignment graph) and returns the
``aligned`` dataset of ``data_schema/aligned.toml``: each trajectory resampled on the
reference's frames (``ref_frame``), the time maps that did it, the graph path taken, its cost
and the fraction of frozen frames the raw warping path would have shown.

Methods (``method=``):

- ``"gwddtw"`` graph-based weighted derivative DTW (the paper's GWDTW, default): the pairwise
  alignments of all sequences form a graph; each sequence goes to the reference along its
  shortest path (the shortest-path tree from the reference) and the warps are composed;
- ``"wddtw"`` weighted derivative DTW straight to the reference (``weights`` as given);
- ``"ddtw"`` derivative DTW (Keogh & Pazzani: first derivative only, weights ``(0, 1, 0)``);
- ``"dtw"`` plain DTW on the signal (weights ``(1, 0, 0)``);
- ``"linear"`` linear stretching of every sequence to the reference's length.

:func:`transfer_timing` puts sequence k's content on sequence m's time base (the paper's "s7
warped to s2": the result has m's length).

Features (``features=``): the trajectories themselves (``"face"``), MFCCs of each clip's own
audio track at the video frame rate (``"audio"``, :mod:`dynmodel.alignment.audio`), or both with an
explicit balance (``"audio+face"``, :func:`dynmodel.alignment.features.combine`); optionally
Savitzky-Golay smoothed first (``smoothing=`` window in frames). The time maps found on the
features resample the trajectories given.

Defaults: automatic weights, the squared Euclidean metric, the paper's ``symmetric1`` step
pattern (eq. 3) and total (not length-normalised) costs as graph edges, monotone-spline time
maps. :data:`PIPELINE_DEFAULTS` are those of :func:`dynmodel.align`, the CLI and the demo,
chosen by leave-one-clip-out selection on real speech (``benchmarks/bench_word_timing.py``):
audio and face features with balance 0.75 on the audio, smoothed over 9 frames, and consensus
time maps (each the mean over the graph's direct route and its routes through one other
sequence, :mod:`dynmodel.alignment.consensus`). On the seeded ground-truth benchmark (``benchmarks/bench_groundtruth.py``) plain DTW is
the most accurate when sequences differ only in timing, and the graph with derivative or
automatic weights when their amplitudes differ too; ``symmetric1`` beat ``symmetric2`` in every
scenario.

Examples
--------
>>> from dynmodel.alignment.synthetic import synthetic_family
>>> fam = synthetic_family(n_sequences=4, n_frames=30, seed=0)
>>> aligned = align_to_common_time_base(fam.trajectories, reference="s1", method="linear")
>>> dict(aligned.sizes)  # 'frame': the sequences' own frames (source_trajectory)
{'sequence': 4, 'ref_frame': 23, 'mode': 3, 'frame': 38}
>>> aligned["path"].values.tolist()
['s1', 's2 → s1', 's3 → s1', 's4 → s1']
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_int, check_name, check_option, check_range
from ..datasets import frame_rate
from ..exceptions import AudioUnavailableWarning, warn
from ..io.store import KIND_ATTR
from . import features as F
from .consensus import N_PIVOTS, consensus_warp
from .dtw import check_weight_spec
from . import timemap as tm
from .graph import (ARROW, PEER, AlignmentGraph, alignment_graph, medoid, path_text,
                    sequences_from_dataset, shortest_path, shortest_path_tree, warp_along_path, warp_along_tree)

__all__ = ["align_to_common_time_base", "alignment_features", "transfer_timing", "METHODS", "FEATURES",
           "PIPELINE_DEFAULTS"]

METHODS = ("gwddtw", "wddtw", "ddtw", "dtw", "linear")
FEATURES = ("face", "audio", "audio+face", "auto")
#: The defaults of ``dm.align``, ``dynmodel align`` and the demo: the configuration chosen by
#: leave-one-clip-out selection on the word-timing benchmark (``benchmarks/bench_word_timing.py``,
#: table in ``benchmarks/README.md``). ``"auto"`` features: audio+face when every sequence's
#: source has an audio track, the face alone (with an :class:`AudioUnavailableWarning`) otherwise.
PIPELINE_DEFAULTS = {"method": "gwddtw", "weights": "auto", "metric": "sqeuclidean", "step_pattern": "symmetric1",
                     "features": "auto", "audio_balance": 0.75, "smoothing": 9, "consensus": True}
_DTW_DEFAULTS = {"metric": "sqeuclidean", "window": None, "window_size": None, "weights_method": "permutation",
                 "seed": 0}  # dtw()'s defaults: a graph that records none of these used them
_EXECUTION_ONLY = {"n_jobs", "return_path", "names"}  # how the pairs are computed, not what
_FIXED_WEIGHTS = {"dtw": (1.0, 0.0, 0.0), "ddtw": (0.0, 1.0, 0.0)}


def _check_method(method, weights):
    check_option("method", method, METHODS)
    if method in _FIXED_WEIGHTS or method == "linear":
        if weights is not None and not (isinstance(weights, str) and weights == "auto"):
            raise ValueError(
                f"'weights' applies to the methods 'wddtw' and 'gwddtw'; method {method!r} does not "
                f"take weights (got {weights!r})."
            )
        return _FIXED_WEIGHTS.get(method)
    if weights is None:
        return "auto"
    return check_weight_spec(weights)


def _method_text(method, weights, smooth, normalized, dtw_kwargs, consensus=False) -> str:
    if method == "linear":
        return "linear"
    parts = [f"weights={weights if isinstance(weights, str) else tuple(weights)}"]
    parts += [f"{k}={v!r}" for k, v in sorted(dtw_kwargs.items())]
    parts += [f"cost={'normalized' if normalized else 'total'}", f"smooth={bool(smooth)}"]
    parts += ["consensus=True"] if consensus else []
    return f"{method}({', '.join(parts)})"


def alignment_features(trajectories: xr.Dataset, features: str = "face", audio_balance: float = 0.75,
                       smoothing: int = 0, audio: xr.Dataset | None = None) -> xr.Dataset:
    """The features an alignment compares: face trajectories, audio MFCCs or both, smoothed.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset (its ``source`` coordinate names each clip's media file when
        audio is used).
    features : {"face", "audio", "audio+face", "auto"}
        ``"auto"``: ``"audio+face"`` when every source has an audio track, else ``"face"`` with an
        :class:`~dynmodel.exceptions.AudioUnavailableWarning` (recorded in the result's attrs).
    audio_balance : float
        Share of the audio in the local cost for ``"audio+face"`` (0: face only, 1: audio only).
    smoothing : int
        Savitzky-Golay window in frames (0: none), applied to the features.
    audio : xarray.Dataset, optional
        Audio features already computed (:func:`dynmodel.alignment.audio.audio_trajectories`).

    Returns
    -------
    xarray.Dataset
        A ``trajectories`` dataset of the features; ``attrs["features"]`` says what they are.

    Examples
    --------
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> fam = synthetic_family(n_sequences=2, n_frames=30, seed=0)
    >>> alignment_features(fam.trajectories, "face", smoothing=5).attrs["features"]
    'face; Savitzky-Golay smoothing (5 frames, order 2)'
    """
    check_option("features", features, FEATURES)
    audio_balance = check_range("audio_balance", audio_balance, low=0.0, high=1.0)
    smoothing = check_int("smoothing", smoothing, low=0)
    fallback = None
    if features in ("audio", "audio+face", "auto") and audio is None:
        from ..io.media import MediaError
        from .audio import audio_trajectories

        try:
            audio = audio_trajectories(trajectories)
        except (MediaError, ValueError, OSError) as err:
            if features != "auto":
                raise ValueError(f"features={features!r} needs each sequence's audio track: {err}") from err
            fallback = f"no audio for the alignment ({err}); aligned on the face alone"
    if features == "auto":
        features = "face" if audio is None else "audio+face"
    if features == "face":
        ds = trajectories.copy()
        ds.attrs["features"] = "face"
    elif features == "audio":
        ds = audio.copy()
        ds.attrs["features"] = f"audio: {audio.attrs.get('features', 'MFCC')}"
    else:
        face = trajectories.copy()
        face.attrs["features"] = f"face ({trajectories.attrs.get('space', '?')} space)"
        ds = F.combine(face, audio, balance=audio_balance)
    ds = F.smooth_trajectories(ds, window=smoothing) if smoothing > 1 else ds
    ds.attrs["features_kind"] = features
    if fallback is not None:
        ds = warn(AudioUnavailableWarning(fallback), ds)
    return ds


def _check_graph(graph: AlignmentGraph, names, weights, normalized, dtw_kwargs, features_text) -> None:
    """Refuse a graph built with other settings than those asked for (the attrs must not lie)."""
    if list(graph.names) != names:
        raise ValueError(f"'graph' has sequences {graph.names}, the dataset has {names}.")
    asked = {"weights": weights if isinstance(weights, str) else tuple(float(v) for v in weights),
             "normalized": bool(normalized), "features": features_text,
             **{k: dtw_kwargs.get(k, _DTW_DEFAULTS.get(k)) for k in sorted(set(dtw_kwargs) | set(_DTW_DEFAULTS))
                if k not in _EXECUTION_ONLY}}
    built = {"normalized": bool(graph.normalized),
             **{k: graph.parameters.get(k, _DTW_DEFAULTS.get(k)) for k in asked if k != "normalized"}}
    if built.get("features") is None:
        built["features"] = "face"  # a graph built outside align() compared the trajectories as given
    differ = {k: (built[k], asked[k]) for k in asked if built[k] != asked[k]}
    if differ:
        text = "; ".join(f"{k}: graph {b!r}, asked {a!r}" for k, (b, a) in differ.items())
        raise ValueError(f"'graph' was built with other settings than this alignment ({text}); build it "
                         f"with the same settings or leave 'graph' out.")


def _linear_cost(ref: np.ndarray, x: np.ndarray, h: np.ndarray) -> float:
    return float(((tm.resample(x, h) - ref) ** 2).sum())


def align_to_common_time_base(
    trajectories: xr.Dataset,
    reference: str | None = None,
    method: str = "gwddtw",
    weights="auto",
    smooth: bool = True,
    normalized: bool = False,
    graph: AlignmentGraph | None = None,
    step_pattern: str = "symmetric1",
    features: str = "face",
    audio_balance: float = 0.75,
    smoothing: int = 0,
    audio: xr.Dataset | None = None,
    consensus: bool = False,
    **dtw_kwargs,
) -> xr.Dataset:
    """Put every sequence of a trajectories dataset on the time base of one reference.

    Parameters
    ----------
    trajectories : xarray.Dataset
        A ``trajectories`` dataset (``data_schema/trajectories.toml``). Missing frames inside a
        sequence are filled by linear interpolation over time before aligning (the number filled
        is recorded in ``attrs["filled_frames"]``).
    reference : str, optional
        Name of the reference sequence. By default the medoid of the alignment graph (for
        ``"linear"``, which builds no graph: the sequence of median length).
    method : {"gwddtw", "wddtw", "ddtw", "dtw", "linear"}
        See the module docstring.
    weights : "auto" or (w0, w1, w2)
        For ``"wddtw"`` and ``"gwddtw"``: ``"auto"`` (default) estimates them for every pair
        (paper eqs. 5-10). The other methods have fixed weights and refuse explicit ones.
    smooth : bool
        Monotone-spline time maps (default) or piecewise-linear ones.
    normalized : bool
        Graph edges (and reported costs) are length-normalised costs instead of total costs.
    graph : AlignmentGraph, optional
        A graph already computed with the same weights, DTW parameters and features (saves the
        pairwise alignments; its sequences must be those of ``trajectories``). A graph built with
        other settings is refused.
    step_pattern : {"symmetric1", "symmetric2", "symmetricP1"}
        DTW step pattern. Default ``"symmetric1"``, the paper's eq. 3: on the ground-truth
        benchmark (``benchmarks/bench_groundtruth.py``) it erred less and froze fewer frames
        than ``"symmetric2"`` whenever the sequences' amplitudes differed.
    features : {"face", "audio", "audio+face", "auto"}
        What is compared (see :func:`alignment_features`); the time maps found on the features
        resample ``trajectories``. Default ``"face"`` here; :data:`PIPELINE_DEFAULTS` for
        :func:`dynmodel.align`.
    audio_balance : float
        Share of the audio in the cost for ``"audio+face"``.
    smoothing : int
        Savitzky-Golay window (frames) applied to the features; 0: none.
    audio : xarray.Dataset, optional
        Audio features already computed.
    consensus : bool
        For ``"gwddtw"``: each sequence's time map is the mean over the direct route to the
        reference and the routes through each of up to 10 other sequences
        (:func:`dynmodel.alignment.consensus.consensus_warp`) instead of the shortest path's
        (default ``False`` here; ``True`` in :data:`PIPELINE_DEFAULTS`).
    **dtw_kwargs
        Passed to :func:`dynmodel.alignment.dtw.dtw` (``metric``, ``window``, ``window_size``,
        ``weights_method``, ``seed``).

    Returns
    -------
    xarray.Dataset
        Of kind ``aligned``: ``trajectory(sequence, ref_frame, mode)``,
        ``time_map(sequence, ref_frame)`` (source frame at each reference frame),
        ``raw_time_map`` (the composed many-to-one correspondences), ``path`` (text),
        ``cost``, ``frozen_fraction`` (of the raw path) and ``map_frozen_fraction`` (of the
        smoothed time map), ``n_frames``, ``source_trajectory(sequence, frame, mode)`` (the sequences as aligned,
        NaN-padded: manipulations and typicality's re-alignment read them), and ``edge_cost(sequence, peer)`` for the DTW methods
        (NaN for pairs not aligned); provenance in ``attrs`` (features, metric, step pattern,
        weights and smoothing as used).
    """
    w = _check_method(method, weights)
    if consensus and method != "gwddtw":
        raise ValueError(f"'consensus' averages routes of the alignment graph: it needs method='gwddtw', got "
                         f"method={method!r}; pass consensus=False or method='gwddtw'.")
    if method != "linear":
        dtw_kwargs["step_pattern"] = step_pattern
        feats = alignment_features(trajectories, features, audio_balance, smoothing, audio)
        features_text = F.describe(feats)
    else:
        feats, features_text = trajectories, "none (linear stretching)"
    values, filled = sequences_from_dataset(trajectories)
    seqs, _ = sequences_from_dataset(feats)
    names = list(seqs)
    if len(names) < 1:
        raise ValueError("'trajectories' has no sequence.")
    if reference is not None:
        check_name("reference", str(reference), names)

    if method == "linear":
        if reference is None:
            order = np.argsort([len(seqs[n]) for n in names], kind="stable")
            reference = names[int(order[(len(order) - 1) // 2])]
        reference = str(reference)
        n_ref = len(seqs[reference])
        results = {}
        for name in names:
            h = tm.linear_time_map(n_ref, len(seqs[name]))
            path = [reference] if name == reference else [name, reference]
            results[name] = (path, h, h, _linear_cost(values[reference], values[name], h))
        edge_cost = None
    else:
        if graph is None:
            if method == "gwddtw" or reference is None:
                pairs = None
            else:
                pairs = [(name, str(reference)) for name in names if name != reference]
            graph = (alignment_graph(seqs, weights=w, normalized=normalized, pairs=pairs, **dtw_kwargs)
                     if len(names) > 1 else None)
            if graph is not None:
                graph.parameters["features"] = features_text
        else:
            _check_graph(graph, names, w, normalized, dtw_kwargs, features_text)
        if reference is None:
            reference = medoid(graph) if graph is not None else names[0]
        reference = str(reference)
        n_ref = len(seqs[reference])
        if method == "gwddtw" and graph is not None:
            tree = {name: p for name, (p, _) in shortest_path_tree(graph, reference).items()}
        else:
            tree = {name: ([reference] if name == reference else [name, reference]) for name in names}
        results = {}
        if consensus and graph is not None:
            warps = {n: consensus_warp(graph, n, reference, smooth=smooth) for n in names if n != reference}
            route_frozen = [warps[n].route_frozen_fraction for n in warps]
        else:
            warps = warp_along_tree(graph, {n: tree[n] for n in names if n != reference}, smooth=smooth)
        for name in names:
            if name == reference:
                ident = np.arange(n_ref, dtype=float)
                results[name] = ([reference], ident, ident, 0.0)
                continue
            warp = warps[name]
            results[name] = (warp.path, warp.time_map, warp.raw_time_map, warp.cost)
        edge_cost = graph.to_dataarray() if graph is not None else None

    traj = np.stack([tm.resample(values[n], results[n][1]) for n in names])
    maps = np.stack([results[n][1] for n in names])
    raw = np.stack([results[n][2] for n in names])
    src = trajectories
    coords = {
        D.SEQUENCE: (D.SEQUENCE, names),
        D.SPEAKER: (D.SEQUENCE, [str(v) for v in src[D.SPEAKER].values]) if D.SPEAKER in src.coords else (D.SEQUENCE, names),
        D.UTTERANCE: (D.SEQUENCE, [str(v) for v in src[D.UTTERANCE].values]) if D.UTTERANCE in src.coords else (D.SEQUENCE, names),
        D.SOURCE: (D.SEQUENCE, [str(v) for v in src[D.SOURCE].values]) if D.SOURCE in src.coords else (D.SEQUENCE, [""] * len(names)),
        D.TIME: (D.REF_FRAME, np.arange(n_ref) / frame_rate(src)),
        D.MODE: (D.MODE, src[D.MODE].values if D.MODE in src.coords else np.arange(1, traj.shape[2] + 1)),
    }
    data = {
        "trajectory": ((D.SEQUENCE, D.REF_FRAME, D.MODE), traj),
        "time_map": ((D.SEQUENCE, D.REF_FRAME), maps),
        "raw_time_map": ((D.SEQUENCE, D.REF_FRAME), raw),
        "path": ((D.SEQUENCE,), [path_text(results[n][0]) for n in names]),
        "cost": ((D.SEQUENCE,), np.array([results[n][3] for n in names], dtype=float)),
        "frozen_fraction": ((D.SEQUENCE,), np.array([tm.frozen_fraction(results[n][2]) for n in names])),
        "map_frozen_fraction": ((D.SEQUENCE,), np.array([tm.frozen_fraction(results[n][1]) for n in names])),
        D.N_FRAMES: ((D.SEQUENCE,), np.array([len(seqs[n]) for n in names], dtype=np.int64)),
    }
    # the source trajectories travel with the alignment (gaps filled as aligned): a manipulation
    # or a leave-one-out re-alignment never needs the trajectories dataset passed again
    source = np.full((len(names), max(len(values[n]) for n in names), traj.shape[2]), np.nan)
    for i, n in enumerate(names):
        source[i, : len(values[n])] = values[n]
    data["source_trajectory"] = ((D.SEQUENCE, D.FRAME, D.MODE), source)
    ds = xr.Dataset(data, coords=coords)
    if edge_cost is not None:
        if PEER in edge_cost.dims:
            ds["edge_cost"] = edge_cost.assign_coords({PEER: names})
        else:  # a sparse graph: its edges as a list, not an n x n matrix
            ds["sparse_edge_cost"] = edge_cost
    ds.attrs = {
        "fps": frame_rate(src),
        "reference": reference,
        "method": _method_text(method, w, smooth, normalized, dtw_kwargs, consensus),
        "alignment": method,
        "smooth": int(bool(smooth)),
        "normalized_cost": int(bool(normalized)),
        "features": features_text,
        "frozen_fraction_raw_path": float(np.mean([tm.frozen_fraction(results[n][2]) for n in names])),
        "frozen_fraction_time_map": float(np.mean([tm.frozen_fraction(results[n][1]) for n in names])),
        "filled_frames": int(filled),
        # the call's arguments, so that an analysis can redo it (typicality's leave-one-out re-alignment)
        "align_arguments": json.dumps({"method": method, "weights": w if isinstance(w, str) or w is None else list(w),
                                       "smooth": bool(smooth), "normalized": bool(normalized),
                                       "features": str(features), "smoothing": int(smoothing),
                                       "audio_balance": float(audio_balance), "consensus": bool(consensus),
                                       **({} if method == "linear" else dtw_kwargs)}, default=str),
        "space": str(src.attrs.get("space", "")),
        "trajectories_version": str(src.attrs.get("dynmodel_version", "")),
        "dynmodel_version": __version__,
        KIND_ATTR: "aligned",
    }
    if method != "linear":
        used = graph.parameters if graph is not None else {}
        ds.attrs["metric"] = str(used.get("metric", dtw_kwargs.get("metric", "sqeuclidean")))
        ds.attrs["step_pattern"] = str(used.get("step_pattern", step_pattern))
        ds.attrs["weights"] = str(used.get("weights", w))
        ds.attrs["audio_balance"] = float(audio_balance) if "audio" in feats.attrs.get("features_kind", "") else -1.0
        ds.attrs["smoothing"] = int(smoothing)
        ds.attrs["consensus"] = (f"time maps averaged over the direct route and the routes through up to "
                                 f"{N_PIVOTS} other sequences" if consensus else "none (one route per sequence)")
        if consensus and graph is not None:  # the single routes, for comparison with the averaged correspondence
            ds.attrs["frozen_fraction_raw_routes"] = float(np.mean(route_frozen)) if route_frozen else 0.0
        for line in str(feats.attrs.get("dynmodel_warnings", "")).split("\n"):
            if line:
                prev = ds.attrs.get("dynmodel_warnings", "")
                ds.attrs["dynmodel_warnings"] = f"{prev}\n{line}" if prev else line
    ds["time_map"].attrs["units"] = "source frames"
    ds["frozen_fraction"].attrs["description"] = "frozen frames of the raw (many-to-one) warping path"
    ds["map_frozen_fraction"].attrs["description"] = "frozen frames of the smoothed time map"
    ds["cost"].attrs["description"] = "sum of the edge costs along the path"
    return ds


def _manipulated(name, source, speaker, utterance, traj, h, fps, modes, text, attrs) -> xr.Dataset:
    n = len(h)
    return xr.Dataset(
        {
            "trajectory": ((D.SEQUENCE, D.FRAME, D.MODE), traj[None]),
            "time_map": ((D.SEQUENCE, D.FRAME), h[None]),
            D.N_FRAMES: ((D.SEQUENCE,), np.array([n], dtype=np.int64)),
            "manipulation": ((D.SEQUENCE,), [text]),
        },
        coords={
            D.SEQUENCE: (D.SEQUENCE, [name]),
            D.SPEAKER: (D.SEQUENCE, [speaker]),
            D.UTTERANCE: (D.SEQUENCE, [utterance]),
            D.SOURCE: (D.SEQUENCE, [source]),
            D.TIME: (D.FRAME, np.arange(n) / fps),
            D.MODE: (D.MODE, modes),
        },
        attrs={"fps": fps, "dynmodel_version": __version__, KIND_ATTR: "manipulated", **attrs},
    )


def _label(ds, coord, name):
    if coord in ds.coords:
        return str(ds[coord].sel({D.SEQUENCE: name}).values)
    return name if coord != D.SOURCE else ""


def transfer_timing(ds: xr.Dataset, content: str, timing: str, method: str = "gwddtw", weights="auto",
                    smooth: bool = True, graph: AlignmentGraph | None = None, step_pattern: str = "symmetric1",
                    **dtw_kwargs) -> xr.Dataset:
    """Sequence ``content``'s movement on sequence ``timing``'s time base.

    The paper's "s7 warped to s2" is ``transfer_timing(ds, content="s7", timing="s2")``: the
    result has s2's length and, at each of s2's frames, shows s7 at the moment that corresponds.

    Parameters
    ----------
    ds : xarray.Dataset
        A ``trajectories`` dataset (the sequences are aligned here: the warp from ``content`` to
        ``timing`` follows the shortest graph path between them for ``"gwddtw"``, the direct
        alignment otherwise) or an ``aligned`` dataset (the warp goes through the common time
        base: ``h_content ∘ h_timing⁻¹``, and the content is resampled from its trajectory on the
        common time base, so it is interpolated twice).
    content, timing : str
        Sequence names.
    method, weights, smooth, graph, step_pattern, **dtw_kwargs
        As for :func:`align_to_common_time_base` (ignored for an aligned dataset).

    Returns
    -------
    xarray.Dataset
        Of kind ``manipulated`` (``data_schema/manipulated.toml``), one sequence named after
        ``content`` (its speaker and source video), ``n_frames`` = ``timing``'s length:
        ``time_map(sequence, frame)`` is ``content``'s source frame at each output frame,
        ``trajectory`` its movement there; ``attrs["path"]`` is the path taken.
    """
    names = [str(n) for n in ds[D.SEQUENCE].values]
    for what, name in (("content", content), ("timing", timing)):
        check_name(what, str(name), names)
    content, timing = str(content), str(timing)
    fps = frame_rate(ds)
    modes = ds[D.MODE].values
    if D.REF_FRAME in ds.dims and content == timing:
        n = int(ds[D.N_FRAMES].sel({D.SEQUENCE: content}))
        h = np.arange(n, dtype=float)
        h_content = np.asarray(ds["time_map"].sel({D.SEQUENCE: content}).values, dtype=float)
        traj = tm.resample(np.asarray(ds["trajectory"].sel({D.SEQUENCE: content}).values),
                           tm.invert(h_content, n))
        path = [content]
        how = "identity"
    elif D.REF_FRAME in ds.dims:  # an aligned dataset
        h_content = np.asarray(ds["time_map"].sel({D.SEQUENCE: content}).values, dtype=float)
        h_timing = np.asarray(ds["time_map"].sel({D.SEQUENCE: timing}).values, dtype=float)
        n_timing = int(ds[D.N_FRAMES].sel({D.SEQUENCE: timing}))
        ref_times = tm.invert(h_timing, n_timing)  # reference frame at each frame of `timing`
        h = tm.compose(ref_times, h_content)
        traj = tm.resample(np.asarray(ds["trajectory"].sel({D.SEQUENCE: content}).values), ref_times)
        p_content = str(ds["path"].sel({D.SEQUENCE: content}).values).split(ARROW)
        p_timing = str(ds["path"].sel({D.SEQUENCE: timing}).values).split(ARROW)
        path = p_content + p_timing[::-1][1:]
        how = f"through the common time base of {ds.attrs.get('reference', '?')} ({ds.attrs.get('method', '?')})"
    else:
        w = _check_method(method, weights)
        if method != "linear":
            dtw_kwargs["step_pattern"] = step_pattern
        seqs, _ = sequences_from_dataset(ds)
        if method == "linear" or content == timing:
            h = tm.linear_time_map(len(seqs[timing]), len(seqs[content]))
            path = [content] if content == timing else [content, timing]
        else:
            if graph is None:
                pairs = None if method == "gwddtw" else [(content, timing)]
                graph = alignment_graph(seqs, weights=w, pairs=pairs, **dtw_kwargs)
            path = shortest_path(graph, content, timing) if method == "gwddtw" else [content, timing]
            h = warp_along_path(graph, path, smooth=smooth).time_map
        traj = tm.resample(seqs[content], h)
        how = _method_text(method, w, smooth, False, dtw_kwargs)
    text = f"timing of {timing} transferred onto {content} along {path_text(path)}"
    return _manipulated(content, _label(ds, D.SOURCE, content), _label(ds, D.SPEAKER, content),
                        _label(ds, D.UTTERANCE, content), traj, h, fps, modes, text,
                        {"space": str(ds.attrs.get("space", "")), "content": content, "timing": timing,
                         "path": path_text(path), "method": how})
