"""Alignment against a known warp: linear stretching, DTW, derivative DTW, weighted derivative
DTW (weights 1 and automatic) and graph-based DTW, on seeded synthetic families.

Run as ``python benchmarks/bench_groundtruth.py`` (``--seeds 10`` for more families,
``--sequences 10 --frames 60`` for their size, ``--quick`` for a smoke run; ``--grid DIR``
also aligns the eleven bundled GRID clips and writes the figures of
:mod:`dynmodel.report.figures.timebase` to DIR).

Data: :func:`dynmodel.alignment.synthetic.synthetic_family` — every member is one multivariate
movement (3 modes, 5 bumps each) played through its own random smooth warp and length, with
its own per-mode gain (on a continuum across the family), offset, linear drift and noise. The
true time map between any two members is known. Three scenarios:

- ``warp only``: no amplitude differences, no noise (plain DTW's home ground);
- ``amplitude``: the generator's defaults (gain spread 0.6 on a log scale, offsets 0.3, drift
  0.3, noise 0.02);
- ``strong amplitude``: gain spread 1.0, offsets 0.5, drift 0.6, noise 0.05.

Every sequence is put on the time base of ``s1`` (an arbitrary member: the same reference for
every method) with :func:`dynmodel.alignment.common.align_to_common_time_base`, monotone-spline time
maps (``smooth=True``), the squared Euclidean metric and the ``symmetric1`` step pattern (the
paper's eq. 3, the default of the common time base) unless the row says otherwise; "graph
derivative DTW" is the graph with weights ``(0, 1, 0)``. The error of a sequence is the mean absolute difference, in the source's
frames, between its time map and the true one over all reference frames; the table gives the
mean over sequences and families (and the 90th percentile of the per-sequence errors), the
frozen-frame fraction of the raw DTW correspondence (what frame-by-frame playback of the path
would freeze; 0 for linear stretching; the time maps themselves never freeze), and the ratio of
the error to linear stretching's.

Peers measured in the same run: dtw-python (classic DTW, ``symmetric1``) and tslearn's
``dtw_path`` (classic DTW, symmetric1 recursion, Euclidean local cost), their paths turned into
time maps by the same function as ours. Their rows check that our DTW finds paths of the same
quality; the seconds column gives the whole alignment of one family (time maps, resampling and,
for graph rows, all pairs), noisy on a shared machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dynmodel.alignment import timemap as tm
from dynmodel.alignment.common import align_to_common_time_base
from dynmodel.alignment.synthetic import synthetic_family

SCENARIOS = {
    "warp only": dict(gain_spread=0.0, offset_spread=0.0, drift=0.0, noise=0.0),
    "amplitude": dict(),
    "strong amplitude": dict(gain_spread=1.0, offset_spread=0.5, drift=0.6, noise=0.05),
}

METHODS = [
    # (row label, method, weights, extra dtw keywords); step pattern symmetric1 unless named
    ("linear stretching", "linear", None, {}),
    ("DTW", "dtw", None, {}),
    ("DTW, symmetric2", "dtw", None, {"step_pattern": "symmetric2"}),
    ("derivative DTW", "ddtw", None, {}),
    ("weighted derivative DTW, w = 1", "wddtw", (1.0, 1.0, 1.0), {}),
    ("weighted derivative DTW, auto w", "wddtw", "auto", {}),
    ("graph wddtw, w = 1", "gwddtw", (1.0, 1.0, 1.0), {}),
    ("graph wddtw, auto w", "gwddtw", "auto", {}),
    ("graph wddtw, auto w, symmetric2", "gwddtw", "auto", {"step_pattern": "symmetric2"}),
    ("graph wddtw, auto w, P1", "gwddtw", "auto", {"step_pattern": "symmetricP1"}),
    ("graph derivative DTW", "gwddtw", (0.0, 1.0, 0.0), {}),
    ("graph wddtw, auto w, consensus routes", "gwddtw", "auto", {"consensus": True}),
    ("graph derivative DTW, consensus routes", "gwddtw", (0.0, 1.0, 0.0), {"consensus": True}),
]


def _peer_maps(fam, reference, peer):
    seqs = {n: fam.trajectories.trajectory.sel(sequence=n).values[: len(fam.base_time[n])] for n in fam.names}
    y = seqs[reference]
    out = {}
    for name in fam.names:
        if name == reference:
            continue
        x = seqs[name]
        if peer == "dtw-python":
            import dtw as dtwpy

            a = dtwpy.dtw(x, y, step_pattern=dtwpy.symmetric1, dist_method="sqeuclidean")
            path = np.c_[a.index1, a.index2]
        else:
            from tslearn.metrics import dtw_path

            path = np.array(dtw_path(x, y)[0])
        h = tm.time_map_from_path(path, reference_axis=1)
        out[name] = (h, tm.frozen_fraction(tm.raw_time_map(path, reference_axis=1)))
    return out


def evaluate(seeds, n_sequences, n_frames, scenario):
    rows = {label: {"err": [], "frozen": [], "seconds": [], "paths": 0, "hops": []} for label, *_ in METHODS}
    rows.update({f"peer: {p}": {"err": [], "frozen": [], "seconds": [], "paths": 0, "hops": []}
                 for p in ("dtw-python", "tslearn")})
    for seed in seeds:
        fam = synthetic_family(n_sequences=n_sequences, n_frames=n_frames, seed=seed, **SCENARIOS[scenario])
        ref = "s1"
        others = fam.names[1:]
        truth = {s: fam.true_time_map(ref, s) for s in others}
        for label, method, weights, extra in METHODS:
            t0 = time.perf_counter()
            ds = align_to_common_time_base(fam.trajectories, reference=ref, method=method, weights=weights, **extra)
            rows[label]["seconds"].append(time.perf_counter() - t0)
            for s in others:
                h = ds.time_map.sel(sequence=s).values
                rows[label]["err"].append(float(np.abs(h - truth[s]).mean()))
                rows[label]["frozen"].append(float(ds.frozen_fraction.sel(sequence=s)))
                rows[label]["hops"].append(ds.path.sel(sequence=s).item().count("→"))
        for peer in ("dtw-python", "tslearn"):
            t0 = time.perf_counter()
            maps = _peer_maps(fam, ref, peer)
            rows[f"peer: {peer}"]["seconds"].append(time.perf_counter() - t0)
            for s in others:
                rows[f"peer: {peer}"]["err"].append(float(np.abs(maps[s][0] - truth[s]).mean()))
                rows[f"peer: {peer}"]["frozen"].append(maps[s][1])
                rows[f"peer: {peer}"]["hops"].append(1)
    return rows


def print_table(scenario, rows):
    base = np.mean(rows["linear stretching"]["err"])
    print(f"\n### {scenario}\n")
    print("| method | error (frames) | 90th pct | vs linear | frozen fraction | paths via others | s / family |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, r in rows.items():
        err = np.asarray(r["err"])
        via = np.mean(np.asarray(r["hops"]) > 1)
        print(f"| {label} | {err.mean():.2f} | {np.percentile(err, 90):.2f} | {err.mean() / base:.2f} | "
              f"{np.mean(r['frozen']):.3f} | {via:.0%} | {np.mean(r['seconds']):.3f} |")


REGIONS_USED = ("mouth", "jaw", "brows")


def standin_trajectories(landmarks, n_modes=4):
    """A stand-in motion space: per-sequence centred, scale-normalised landmarks, pooled PCA.

    Mouth, jaw and brow points; each frame centred on its centroid; each sequence divided by
    the RMS size of its mean shape and its mean shape removed (so identity is gone and what is
    left is movement); PCA (scikit-learn) of all frames pooled; the first ``n_modes`` modes.
    Missing frames stay NaN.
    """
    from sklearn.decomposition import PCA

    from dynmodel.datasets import iter_sequences, trajectories_dataset

    keep = np.isin(landmarks["region"].values, REGIONS_USED)
    moves = {}
    for name, x in iter_sequences(landmarks, "landmarks"):
        x = x[:, keep, :]
        ok = np.isfinite(x).all(axis=(1, 2))
        x = x - x.mean(axis=1, keepdims=True)  # NaN frames stay NaN
        mean = np.nanmean(x[ok], axis=0)
        size = np.sqrt((mean**2).sum(axis=1).mean())
        moves[name] = ((x - mean) / size).reshape(len(x), -1)
    pooled = np.concatenate([m[np.isfinite(m).all(axis=1)] for m in moves.values()])
    pca = PCA(n_components=n_modes, svd_solver="full").fit(pooled)
    traj = {}
    for name, m in moves.items():
        out = np.full((len(m), n_modes), np.nan)
        ok = np.isfinite(m).all(axis=1)
        out[ok] = pca.transform(m[ok])
        traj[name] = out
    speakers = {str(n): str(s) for n, s in zip(landmarks["sequence"].values, landmarks["speaker"].values)}
    sources = [str(v) for v in landmarks["source"].values]
    ds = trajectories_dataset(traj, fps=float(landmarks.attrs["fps"]), space="stand-in motion (pooled PCA)",
                              speakers=speakers, sources=sources,
                              attrs={"explained_variance_ratio": ", ".join(f"{v:.3f}" for v in pca.explained_variance_ratio_)})
    return ds


def _spread(aligned, mode=1):
    """Mean over reference frames of the standard deviation across sequences of one mode."""
    return float(aligned["trajectory"].sel(mode=mode).std("sequence").mean())


def grid_run(figdir, space):
    from dynmodel.io.store import atomic_path
    from dynmodel.landmarks.formats import load_grid_landmarks
    from dynmodel.report.figures import timebase as F

    landmarks = load_grid_landmarks()
    if space == "motion":
        from dynmodel.face.motion import MotionSpace

        trajectories = MotionSpace(n_modes=4).fit(landmarks).transform(landmarks)
        what = "dynmodel.face.motion.MotionSpace(n_modes=4)"
    else:
        trajectories = standin_trajectories(landmarks)
        what = ("stand-in: per-sequence centred, scale-normalised mouth+jaw+brow landmarks, pooled PCA, "
                f"4 modes (explained variance {trajectories.attrs['explained_variance_ratio']})")
    print(f"\n### GRID: {trajectories.sizes['sequence']} clips, {what}\n")
    print("| method | reference | spread of mode 1 after | frozen fraction | paths via others | seconds |")
    print("|---|---|---:|---:|---:|---:|")
    results = {}
    reference = None  # the medoid of the first (graph) row's graph, then the same for every row
    for label, method, weights, extra in (("graph wddtw, auto w", "gwddtw", "auto", {}),
                                          ("graph wddtw, auto w, symmetric2", "gwddtw", "auto", {"step_pattern": "symmetric2"}),
                                          ("graph wddtw, auto w, P1", "gwddtw", "auto", {"step_pattern": "symmetricP1"}),
                                          ("graph derivative DTW", "gwddtw", (0.0, 1.0, 0.0), {}),
                                          ("linear stretching", "linear", None, {}), ("DTW", "dtw", None, {}),
                                          ("derivative DTW", "ddtw", None, {}),
                                          ("weighted derivative DTW, auto w", "wddtw", "auto", {})):
        t0 = time.perf_counter()
        ds = align_to_common_time_base(trajectories, method=method, weights=weights, reference=reference, **extra)
        reference = ds.attrs["reference"]
        results[label] = ds
        seconds = time.perf_counter() - t0
        others = ds.path.values[ds.sequence.values != ds.attrs["reference"]]
        via = np.mean([p.count("→") > 1 for p in others])
        print(f"| {label} | {ds.attrs['reference']} | {_spread(ds):.4f} | "
              f"{float(ds.frozen_fraction.mean()):.3f} | {via:.0%} | {seconds:.2f} |")
    graph = results["graph wddtw, auto w"]
    print("\npaths chosen (graph wddtw, auto weights, symmetric1, reference = medoid):")
    for p, c, f in zip(graph.path.values, graph.cost.values, graph.frozen_fraction.values):
        print(f"  {p:40s} cost {c:9.4g}  frozen {f:.0%}")
    # transfers between every ordered pair (k's content on m's timing) through the same graph
    from dynmodel.alignment.graph import AlignmentGraph, shortest_path_tree

    names = [str(n) for n in graph.sequence.values]
    g = AlignmentGraph(names, [int(n) for n in graph.n_frames.values], graph.edge_cost.values, {})
    trees = {m: shortest_path_tree(g, m) for m in names}
    hops = [len(p) - 1 for m in names for k, (p, _) in trees[m].items() if k != m]
    print(f"\nshortest paths between all {len(hops)} ordered pairs: {np.mean(np.array(hops) > 1):.0%} go through "
          f"another sequence (number of edges: count = {dict((int(a), int(b)) for a, b in zip(*np.unique(hops, return_counts=True)))})")
    # the reference whose time base takes the most paths through other sequences
    busiest = max(names, key=lambda m: sum(len(p) > 2 for p, _ in trees[m].values()))
    other = align_to_common_time_base(trajectories, reference=busiest)
    print(f"on the time base of {busiest} instead (graph DTW, auto weights): spread of mode 1 {_spread(other):.4g}, "
          f"frozen fraction {float(other.frozen_fraction.mean()):.3f}; paths through others:")
    for p, c in zip(other.path.values, other.cost.values):
        if p.count("→") > 1:
            direct = float(other.edge_cost.sel(sequence=p.split(" → ")[0], peer=busiest))
            print(f"  {p:40s} cost {c:9.4g}  (direct edge {direct:.4g})")
    if figdir:
        from pathlib import Path

        figdir = Path(figdir)
        for name, fig in (("graph_paths", F.graph_paths_figure(graph)),
                          (f"graph_paths_{busiest}", F.graph_paths_figure(other)),
                          ("time_maps", F.time_maps_figure(graph)),
                          ("mode1_before_after", F.mode_before_after_figure(trajectories, graph, mode=1))):
            with atomic_path(figdir / f"grid_{name}.png") as tmp:
                fig.savefig(tmp, dpi=110, format="png")
            print(f"wrote {figdir / f'grid_{name}.png'}")
    return trajectories, results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=6, help="number of families per scenario")
    parser.add_argument("--sequences", type=int, default=10)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--quick", action="store_true", help="two small families per scenario")
    parser.add_argument("--grid", metavar="DIR", nargs="?", const="", default=None,
                        help="also align the 11 GRID clips (figures to DIR if given)")
    parser.add_argument("--space", choices=("standin", "motion"), default="motion",
                        help="trajectories of the GRID clips: the stand-in pooled PCA or dynmodel.face's MotionSpace")
    parser.add_argument("--no-synthetic", action="store_true", help="skip the synthetic tables")
    args = parser.parse_args(argv)
    seeds = range(2) if args.quick else range(args.seeds)
    n_seq = 5 if args.quick else args.sequences
    # warm the numba kernels so that the first row's seconds are not compile time
    warm = synthetic_family(n_sequences=3, seed=99)
    for pattern in ("symmetric1", "symmetric2", "symmetricP1"):
        align_to_common_time_base(warm.trajectories, method="gwddtw", step_pattern=pattern)
    for peer in ("dtw-python", "tslearn"):
        _peer_maps(warm, "s1", peer)
    print(f"{len(seeds)} families x {n_seq} sequences x ~{args.frames} frames per scenario; "
          "errors in source frames against the true warp, reference s1")
    if not args.no_synthetic:
        for scenario in SCENARIOS:
            print_table(scenario, evaluate(seeds, n_seq, args.frames, scenario))
    if args.grid is not None:
        grid_run(args.grid, args.space)


if __name__ == "__main__":
    main()
