"""Benchmark: the common time base at corpus scale (issue #17).

Problem: ``n`` members of ``synthetic_family(n_frames=75, n_modes=10, length_spread=0.1,
seed=1)`` (10-mode sequences of about 60-95 frames), graph DTW with automatic weights
(``weights="auto"``, permutation estimator, seed 0, ``symmetric1``: the engine's settings).

Runs, each in a fresh process (so that peak memory is the run's own):

- ``complete n``: :func:`~dynmodel.alignment.graph.alignment_graph` (all pairs, distance-only
  kernel on a thread pool), then :func:`~dynmodel.alignment.common.align_to_common_time_base`
  with that graph (medoid reference, shortest-path tree, the tree's warping paths, warps,
  output dataset);
- ``sparse n``: :func:`~dynmodel.alignment.sparse.sparse_alignment_graph` (10 proxy-nearest
  neighbours and 20 hubs, exact DTW on those edges; a CSR cost, no ``n x n`` matrix), then the
  common time base; for ``n <= 1000`` compared with the complete graph's (same reference? share
  of sequences whose tree path differs; time map differences in frames; error of the time maps
  against the true warps, mean absolute frames, for both graphs);
- ``cluster n``: the sparse graph with its DTW on a 2-worker ``LocalCluster`` (processes, one
  thread each, loopback), checked bitwise equal (edge costs, aligned dataset) to the local run.

Each step reports wall time, CPU use (user + system time of the process over wall time: 200 %
is both cores; the cluster's worker processes are not counted) and peak resident memory (sampled
every 10 ms), with the resident memory at the step's start (the input family itself: about
650 MB for 10,000 sequences, most of it the generator's ground truth). The growth laws are fitted on the complete-graph runs (log-log slope of time
against ``n``). The machine is shared: figures vary with the load; CPU seconds vary less than
wall time.

Run: ``python benchmarks/bench_scale.py`` (``--quick``: n = 100, 300 and a 1,000 sparse run;
``--sizes``, ``--sparse``, ``--cluster`` to choose: ``--sizes 1000 --sparse --cluster`` is the
complete graph of 1,000, ``--sizes --sparse 10000 --cluster 10000`` the sparse runs of 10,000;
``--sweep 1000``: neighbours and hubs against the complete graph).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

SETTINGS = dict(weights="auto", weights_method="permutation", seed=0, step_pattern="symmetric1")


def family(n, ground_truth=False):
    from dynmodel.alignment.synthetic import synthetic_family

    fam = synthetic_family(n_sequences=n, n_frames=75, n_modes=10, length_spread=0.1, seed=1)
    return fam if ground_truth else fam.trajectories


def warp_error(fam, aligned) -> float:
    """Mean |time map - true warp| in frames, over sequences and reference frames."""
    ref = aligned.attrs["reference"]
    return float(np.mean([np.abs(aligned["time_map"].sel(sequence=name).values - fam.true_time_map(ref, name)).mean()
                          for name in fam.names if name != ref]))


class Step:
    """Wall time, CPU use and peak RSS of a block of code."""

    def __init__(self, name, out):
        self.name, self.out = name, out

    def _rss(self):
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    def _sample(self):
        while not self._stop.wait(0.01):
            self.peak = max(self.peak, self._rss())

    def __enter__(self):
        self.start = self._rss()
        self.peak, self._stop = self.start, threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        self.t0, self.c0 = time.perf_counter(), os.times()
        return self

    def __exit__(self, *exc):
        wall = time.perf_counter() - self.t0
        c1 = os.times()
        self._stop.set()
        self._thread.join()
        cpu = (c1.user - self.c0.user) + (c1.system - self.c0.system)
        self.out[self.name] = {"wall": wall, "cpu_s": cpu, "cpu_pct": 100 * cpu / wall, "peak_mb": self.peak / 1e6,
                              "start_mb": self.start / 1e6}


def compare(a, b) -> dict:
    """How the common time base of ``a`` differs from ``b``'s (the complete graph's)."""
    same_ref = a.attrs["reference"] == b.attrs["reference"]
    paths = a["path"].values != b["path"].values
    out = {"same_reference": bool(same_ref), "paths_differ": float(paths.mean())}
    if same_ref:
        d = np.abs(a["time_map"].values - b["time_map"].values)
        out.update(time_map_max_diff=float(d.max()), time_map_mean_diff=float(d.mean()),
                   sequences_with_diff_over_1_frame=float((d.max(axis=1) > 1).mean()))
    return out


def run_one(kind, n):
    from dynmodel.alignment.common import align_to_common_time_base
    from dynmodel.alignment.graph import alignment_graph
    from dynmodel.alignment.sparse import sparse_alignment_graph

    fam = family(n, ground_truth=True)
    ds = fam.trajectories
    align_to_common_time_base(ds.isel(sequence=slice(0, 4)), **SETTINGS)  # numba caches loaded
    out = {"kind": kind, "n": n, "frames": [int(ds.n_frames.min()), int(ds.n_frames.max())]}
    kw = {k: v for k, v in SETTINGS.items() if k != "step_pattern"}
    if kind == "complete":
        with Step("costs (graph)", out):
            g = alignment_graph(ds, **SETTINGS)
        with Step("time base (medoid, tree, paths, warps, output)", out):
            aligned = align_to_common_time_base(ds, graph=g, **SETTINGS)
        out["paths_computed"] = len(g.results)
    elif kind == "sparse":
        with Step("candidates + exact DTW on them (graph)", out):
            g = sparse_alignment_graph(ds, n_neighbors=10, n_hubs=20, **SETTINGS)
        with Step("time base (medoid, tree, paths, warps, output)", out):
            aligned = align_to_common_time_base(ds, graph=g, **SETTINGS)
        out["edges"] = len(g.parameters["sparse"]["pairs"])
        out["cost_is_sparse"] = bool(g.is_sparse)
        if n <= 1000:
            full = align_to_common_time_base(ds, **SETTINGS)
            out["against_complete"] = compare(aligned, full)
            # the tree on the complete graph's reference: how often the sparse graph changes a path
            on_ref = align_to_common_time_base(ds, graph=g, reference=full.attrs["reference"], **SETTINGS)
            out["against_complete_same_reference"] = compare(on_ref, full)
            out["error_against_true_warps"] = {"complete": warp_error(fam, full), "sparse": warp_error(fam, aligned)}
    else:
        import xarray as xr
        from distributed import Client, LocalCluster

        with Step("cluster start", out):
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None)
            client = Client(cluster)
            client.run(lambda: __import__("dynmodel.alignment.pairwise"))
        with Step("graph on the cluster", out):
            g = sparse_alignment_graph(ds, n_neighbors=10, n_hubs=20, client=client, **SETTINGS)
        with Step("time base (client)", out):
            aligned = align_to_common_time_base(ds, graph=g, **SETTINGS)
        client.close()
        cluster.close()
        local = sparse_alignment_graph(ds, n_neighbors=10, n_hubs=20, **SETTINGS)
        out["costs_equal_local"] = bool(np.array_equal(g.cost.indptr, local.cost.indptr)
                                        and np.array_equal(g.cost.indices, local.cost.indices)
                                        and np.array_equal(g.cost.data, local.cost.data))
        try:
            xr.testing.assert_identical(aligned, align_to_common_time_base(ds, graph=local, **SETTINGS))
            out["aligned_identical_local"] = True
        except AssertionError:
            out["aligned_identical_local"] = False
    out["reference"] = aligned.attrs["reference"]
    out["max_rss_mb"] = __import__("resource").getrusage(__import__("resource").RUSAGE_SELF).ru_maxrss / 1e3
    print(json.dumps(out))


def sweep(n, settings=((10, 0), (20, 0), (40, 0), (10, 5), (10, 10), (10, 20), (5, 20), (10, 40))):
    """How the sparse graph's common time base approaches the complete graph's, by neighbours and hubs."""
    from dynmodel.alignment.common import align_to_common_time_base
    from dynmodel.alignment.graph import alignment_graph
    from dynmodel.alignment.sparse import sparse_alignment_graph

    fam = family(n, ground_truth=True)
    ds = fam.trajectories
    full_graph = alignment_graph(ds, **SETTINGS)
    full = align_to_common_time_base(ds, graph=full_graph, **SETTINGS)
    hops = np.mean([len(p.split(" → ")) - 1 for p in full["path"].values])
    print(f"n = {n}: sparse graphs against the complete graph ({n * (n - 1) // 2} edges; its tree paths have "
          f"{hops:.2f} hops on average); complete graph's error against the true warps "
          f"{warp_error(fam, full):.3f} frames")
    for k, hubs in settings:
        g = sparse_alignment_graph(ds, n_neighbors=k, n_hubs=hubs, **SETTINGS)
        own = align_to_common_time_base(ds, graph=g, **SETTINGS)
        on_ref = align_to_common_time_base(ds, graph=g, reference=full.attrs["reference"], **SETTINGS)
        c = compare(on_ref, full)
        print(f"  k = {k:3d}, hubs = {hubs:3d}: {len(g.parameters['sparse']['pairs']):6d} edges; own medoid "
              f"{'same' if own.attrs['reference'] == full.attrs['reference'] else 'different'}; on the complete graph's "
              f"reference: paths differ {c['paths_differ']:.0%}, time maps differ by {c['time_map_mean_diff']:.2f} frames "
              f"on average (max {c['time_map_max_diff']:.1f}), {c['sequences_with_diff_over_1_frame']:.0%} of "
              f"sequences by more than 1 frame somewhere; error against the true warps {warp_error(fam, on_ref):.3f} "
              f"frames (own medoid {warp_error(fam, own):.3f})", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--sizes", type=int, nargs="*", default=None, help="complete-graph sizes")
    parser.add_argument("--sparse", type=int, nargs="*", default=None, help="sparse-graph sizes")
    parser.add_argument("--cluster", type=int, nargs="*", default=None, help="sparse sizes on a LocalCluster")
    parser.add_argument("--sweep", type=int, default=None, help="only: sparse k sweep against the complete graph at this n")
    parser.add_argument("--one", nargs=2, metavar=("KIND", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        return run_one(args.one[0], int(args.one[1]))
    if args.sweep:
        return sweep(args.sweep)
    sizes = args.sizes if args.sizes is not None else ([100, 300] if args.quick else [100, 300, 1000])
    sparse = args.sparse if args.sparse is not None else ([1000] if args.quick else [1000, 10000])
    cluster = args.cluster if args.cluster is not None else ([] if args.quick else [10000])
    print(f"{os.cpu_count()} CPU(s); load average {os.getloadavg()[0]:.1f} at the start", flush=True)
    results = []
    for kind, ns in (("complete", sizes), ("sparse", sparse), ("cluster", cluster)):
        for n in ns:
            proc = subprocess.run([sys.executable, __file__, "--one", kind, str(n)], capture_output=True, text=True)
            if proc.returncode:
                print(proc.stderr[-3000:])
                raise SystemExit(f"{kind} {n} failed")
            res = json.loads(proc.stdout.strip().splitlines()[-1])
            results.append(res)
            print(f"\n{kind} graph, n = {n} (frames {res['frames'][0]}-{res['frames'][1]}), reference {res['reference']}, "
                  f"peak RSS {res['max_rss_mb']:.0f} MB, load {os.getloadavg()[0]:.1f}")
            for step, v in res.items():
                if isinstance(v, dict) and "wall" in v:
                    print(f"  {step:<50s} {v['wall']:7.1f} s wall  {v['cpu_s']:7.1f} s CPU ({v['cpu_pct']:3.0f} %)  "
                          f"peak {v['peak_mb']:6.0f} MB (at start {v['start_mb']:5.0f})")
            for key in ("paths_computed", "edges", "cost_is_sparse", "against_complete", "against_complete_same_reference",
                        "error_against_true_warps", "costs_equal_local", "aligned_identical_local"):
                if key in res:
                    print(f"  {key}: {res[key]}")
    complete = [r for r in results if r["kind"] == "complete"]
    if len(complete) >= 2:
        n = np.log([r["n"] for r in complete])
        print("\ngrowth laws (log-log slope of time against n, complete graph):")
        for step in [k for k, v in complete[0].items() if isinstance(v, dict) and "wall" in v]:
            for what in ("wall", "cpu_s"):
                t = np.log([max(r[step][what], 1e-3) for r in complete])
                print(f"  {step:<50s} {what:<6s} ∝ n^{np.polyfit(n, t, 1)[0]:.2f}")


if __name__ == "__main__":
    main()
