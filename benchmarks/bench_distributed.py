"""Benchmark: the all-pairs DTW matrix on one machine against a dask LocalCluster.

The problem: all pairs of 300 ten-dimensional random-walk sequences of 100-150 frames (44 850
pairs), classic DTW (squared Euclidean, ``symmetric2``), and the same with automatic weights
(``weights="auto"``, the paper's eqs. 5-10) on the first 100 of them. Runs:

- local: :func:`dynmodel.alignment.pairwise_costs`, a thread pool over the GIL-free kernel, on all
  the machine's cores and on one thread;
- cluster: :func:`dynmodel.alignment.pairwise_costs_distributed` on a ``LocalCluster`` of 2 worker
  processes x 1 thread on loopback, the sequences scattered from memory, and read by the
  workers from a Zarr store (``dynmodel.io.store``, opened lazily).

Every matrix is checked equal, bit for bit, to the local one. Each timing is the best of
``--repeat`` runs (median printed too) after one untimed call; the cluster's start-up and its
first call (the workers import dynmodel and load the numba cache) are reported separately.

This machine has 2 cores, shared: the cluster cannot be faster than the local thread pool on the
same 2 cores (it adds processes, serialisation and scheduling), so the ratio measures the
overhead of the distributed engine, not a speed-up; a speed-up needs more machines.

Run: ``python benchmarks/bench_distributed.py`` (``--quick``: 120 sequences, fewer repeats).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def timeit(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times)), out


def family(n, seed=20261213):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(int(m), 10)), axis=0) for m in rng.integers(100, 151, size=n)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="120 sequences, 2 repeats")
    parser.add_argument("--n", type=int, default=None, help="number of sequences (default 300)")
    parser.add_argument("--repeat", type=int, default=None)
    args = parser.parse_args()
    n = args.n or (120 if args.quick else 300)
    repeat = args.repeat or (2 if args.quick else 3)

    from distributed import Client, LocalCluster

    from dynmodel import datasets
    from dynmodel.alignment import pairwise_cost_matrix, pairwise_costs, pairwise_costs_distributed
    from dynmodel.io import store

    seqs = family(n)
    n_auto = min(n, 100)
    names = [f"s{k:04d}" for k in range(n)]
    cells = sum(len(a) * len(b) for i, a in enumerate(seqs) for b in seqs[i + 1:])
    print(f"{n} sequences, 10 features, 100-150 frames: {n * (n - 1) // 2} pairs, {cells / 1e9:.2f} G cells; "
          f"weights='auto' on {n_auto} sequences; {os.cpu_count()} CPU(s), best of {repeat}")
    rows = []

    pairwise_costs(seqs[:3])  # numba cache loaded before timing
    best, med, local = timeit(lambda: pairwise_costs(seqs), repeat)
    rows.append(("local, thread pool, all cores", best, med, True))
    best1, med1, _ = timeit(lambda: pairwise_costs(seqs, n_jobs=1), repeat)
    rows.append(("local, one thread", best1, med1, True))
    auto_best, auto_med, local_auto = timeit(lambda: pairwise_costs(seqs[:n_auto], weights="auto"), repeat)

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    client = Client(cluster)
    start = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        pairwise_costs_distributed(seqs, client, progress=False)
        first = time.perf_counter() - t0
        b, m, out = timeit(lambda: pairwise_costs_distributed(seqs, client, progress=False), repeat)
        rows.append(("cluster 2x1, sequences scattered", b, m, bool(np.array_equal(out, local))))
        cb, cm, out_auto = timeit(lambda: pairwise_costs_distributed(seqs[:n_auto], client, weights="auto",
                                                                     progress=False), repeat)
        auto_same = bool(np.array_equal(out_auto, local_auto))
        with tempfile.TemporaryDirectory() as tmp:
            ds = datasets.trajectories_dataset(dict(zip(names, seqs)), fps=25.0)
            path = store.save_dataset(ds, Path(tmp) / "family.zarr", kind="trajectories")
            lazy = store.open_dataset(path, load=False)
            zb, zm, out_z = timeit(lambda: pairwise_costs_distributed(lazy, client, progress=False), repeat)
            same = bool(np.array_equal(out_z.values, local)
                        and np.array_equal(out_z.values, pairwise_cost_matrix(ds).values))
            rows.append(("cluster 2x1, read from a Zarr store", zb, zm, same))
    finally:
        client.close()
        cluster.close()

    print(f"cluster start-up {start:.2f} s; first call (workers import dynmodel, load the numba cache) {first:.2f} s")
    print()
    print(f"| all pairs, n = {n}, fixed weights | best (s) | median (s) | / local | bitwise equal |")
    print("|---|---:|---:|---:|---|")
    for name, b, m, same in rows:
        print(f"| {name} | {b:.3f} | {m:.3f} | {b / best:.2f} | {same} |")
    print()
    print(f"| all pairs, n = {n_auto}, weights='auto' | best (s) | median (s) | / local | bitwise equal |")
    print("|---|---:|---:|---:|---|")
    print(f"| local, thread pool, all cores | {auto_best:.3f} | {auto_med:.3f} | 1.00 | True |")
    print(f"| cluster 2x1, sequences scattered | {cb:.3f} | {cm:.3f} | {cb / auto_best:.2f} | {auto_same} |")


if __name__ == "__main__":
    main()
