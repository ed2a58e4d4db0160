"""Benchmark of dynmodel's DTW kernels against dtaidistance, tslearn, aeon and dtw-python.

One run, the same data for every library, and the same problem: classic DTW with the squared
Euclidean local cost and the ``symmetric1`` step pattern (the paper's eq. 3; dtaidistance and
tslearn return the square root of that cost, which is checked). Cases:

1. one univariate pair of length 1000: distance; distance + warping path;
2. one 10-dimensional pair of length 1000: distance + warping path;
3. all pairs of 50 ten-dimensional sequences of length 100-150 (1225 pairs), in parallel
   where the library can (dynmodel: a thread pool over a numba kernel that releases the GIL;
   dtaidistance: OpenMP; tslearn, aeon:
   ``n_jobs``; dtw-python: a Python loop, serial), and the same on one thread (per-core speed,
   which a shared machine measures more reliably than the parallel speed-up).

Timing is fair on a shared machine: after one untimed call of each (its JIT compilation or
cache load, reported separately), the libraries of a case are timed **interleaved**, round by
round -- every round calls each library once, in an order that rotates from round to round -- and
**every library gets the same number of rounds**. A burst of load from other processes then
falls on all of them alike, rather than on whichever library happened to be timed at that moment.
The best and the median of the rounds are printed, and the ratios of both (peer time / dynmodel
time): the median ratio is the one to quote on a busy machine. dynmodel's cold compilation time
(empty numba cache) is measured in a subprocess.

Run: ``python benchmarks/bench_dtw.py`` (``--quick`` for fewer repeats, ``--json FILE`` to
save the numbers).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

THREADS = os.cpu_count() or 1


def time_interleaved(fns: dict, rounds: int) -> dict:
    """``{name: (best s, median s)}`` of ``rounds`` interleaved rounds, each calling every function
    once in an order rotated by one each round (equal repeats for all, no position favoured)."""
    names = list(fns)
    times = {name: [] for name in names}
    for r in range(rounds):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            t0 = time.perf_counter()
            fns[name]()
            times[name].append(time.perf_counter() - t0)
    return {name: (min(t), float(np.median(t))) for name, t in times.items()}


def first_call(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def data(seed=20261213):
    rng = np.random.default_rng(seed)
    walk = lambda *shape: np.cumsum(rng.normal(size=shape), axis=0)  # noqa: E731
    x1, y1 = walk(1000), walk(1000)
    x10, y10 = walk(1000, 10), walk(1000, 10)
    family = [walk(int(n), 10) for n in rng.integers(100, 151, size=50)]
    return x1, y1, x10, y10, family


def cases(x1, y1, x10, y10, family):
    """{case: ({library: function returning the cost C (squared-distance scale)}, rounds)}."""
    import dtw as dtw_python
    from aeon.distances import dtw_alignment_path, dtw_distance, dtw_pairwise_distance
    from dtaidistance import dtw as dtai
    from dtaidistance import dtw_ndim as dtai_ndim
    from tslearn.metrics import cdist_dtw, dtw_path
    from tslearn.metrics import dtw as tslearn_dtw

    from dynmodel.alignment import dtw, pairwise_costs

    iu = np.triu_indices(len(family), 1)
    fam_t = [np.ascontiguousarray(s.T) for s in family]  # aeon: (channels, time)

    def dtw_python_all():
        out = np.zeros((len(family), len(family)))
        for i, j in zip(*iu):
            out[i, j] = dtw_python.dtw(family[i], family[j], dist_method="sqeuclidean",
                                       step_pattern="symmetric1", distance_only=True).distance
        return out[iu]

    def tslearn_all(n_jobs=THREADS):
        from tslearn.utils import to_time_series_dataset

        return cdist_dtw(to_time_series_dataset(family), n_jobs=n_jobs)[iu] ** 2

    def tslearn_1():
        return tslearn_all(1)


    sym1 = {"step_pattern": "symmetric1"}
    libraries = {
        "univariate 1000 x 1000: distance": {
            "dynmodel": lambda: dtw(x1, y1, return_path=False, **sym1).cost,
            "dtaidistance": lambda: dtai.distance_fast(x1, y1) ** 2,
            "tslearn": lambda: tslearn_dtw(x1, y1) ** 2,
            "aeon": lambda: dtw_distance(x1, y1),
            "dtw-python": lambda: dtw_python.dtw(x1, y1, dist_method="sqeuclidean", step_pattern="symmetric1",
                                                  distance_only=True).distance,
        },
        "univariate 1000 x 1000: distance + path": {
            "dynmodel": lambda: dtw(x1, y1, **sym1).cost,
            "dtaidistance": lambda: dtai.warping_path_fast(x1, y1, include_distance=True)[1] ** 2,
            "tslearn": lambda: dtw_path(x1, y1)[1] ** 2,
            "aeon": lambda: dtw_alignment_path(x1, y1)[1],
            "dtw-python": lambda: dtw_python.dtw(x1, y1, dist_method="sqeuclidean",
                                                  step_pattern="symmetric1").distance,
        },
        "10-d 1000 x 1000: distance + path": {
            "dynmodel": lambda: dtw(x10, y10, **sym1).cost,
            "dtaidistance": lambda: dtai.warping_path_fast(x10, y10, include_distance=True)[1] ** 2,
            "tslearn": lambda: dtw_path(x10, y10)[1] ** 2,
            "aeon": lambda: dtw_alignment_path(np.ascontiguousarray(x10.T), np.ascontiguousarray(y10.T))[1],
            "dtw-python": lambda: dtw_python.dtw(x10, y10, dist_method="sqeuclidean",
                                                  step_pattern="symmetric1").distance,
        },
        "all pairs of 50 10-d sequences (100-150 frames), 1 thread": {
            "dynmodel": lambda: pairwise_costs(family, n_jobs=1, **sym1)[iu],
            "dtaidistance": lambda: dtai_ndim.distance_matrix_fast(family, parallel=False)[iu] ** 2,
            "tslearn": lambda: tslearn_1(),
            "aeon": lambda: dtw_pairwise_distance(fam_t, n_jobs=1)[iu],
        },
        f"all pairs of 50 10-d sequences (100-150 frames), {THREADS} threads": {
            "dynmodel": lambda: pairwise_costs(family, n_jobs=THREADS, **sym1)[iu],
            "dtaidistance": lambda: dtai_ndim.distance_matrix_fast(family, parallel=True)[iu] ** 2,
            "tslearn": tslearn_all,
            "aeon": lambda: dtw_pairwise_distance(fam_t, n_jobs=THREADS)[iu],
        },
    }
    rounds = dict(zip(libraries, (15, 10, 6, 3, 3)))
    out = {case: (libs, rounds[case]) for case, libs in libraries.items()}
    # dtw-python's all pairs is a serial Python loop (tens of seconds): timed once, on its own
    slow = {"all pairs of 50 10-d sequences (100-150 frames), dtw-python, 1 run (not interleaved)":
            ({"dynmodel": libraries[f"all pairs of 50 10-d sequences (100-150 frames), {THREADS} threads"]["dynmodel"],
              "dtw-python": dtw_python_all}, 1)}
    return out, slow


def cold_compile_seconds():
    """dynmodel's first calls with an empty numba cache, in a fresh interpreter."""
    code = (
        "import time, numpy as np; t0 = time.perf_counter()\n"
        "from dynmodel.alignment import dtw, pairwise_costs\n"
        "x = np.random.default_rng(0).normal(size=(50, 2)); t1 = time.perf_counter()\n"
        "dtw(x[:, 0], x[:40, 0], return_path=False, step_pattern='symmetric1'); dtw(x[:, 0], x[:40, 0], step_pattern='symmetric1')\n"
        "dtw(x, x[:40], step_pattern='symmetric1'); pairwise_costs([x, x[:40], x[:30]], step_pattern='symmetric1')\n"
        "print(t1 - t0, time.perf_counter() - t1)\n"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        import_s, compile_s = map(float, out.stdout.split())
        return compile_s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a third of the rounds")
    ap.add_argument("--json", help="write the results to this file")
    args = ap.parse_args(argv)
    import warnings

    warnings.filterwarnings("ignore", category=Warning, module="aeon")  # a peer's numba cast warning
    warnings.filterwarnings("ignore", message=".*unsafe cast.*")

    x1, y1, x10, y10, family = data()
    cells = {
        "univariate 1000 x 1000: distance": 1000 * 1000,
        "univariate 1000 x 1000: distance + path": 1000 * 1000,
        "10-d 1000 x 1000: distance + path": 1000 * 1000,
    }
    lengths = np.array([len(s) for s in family])
    pair_cells = int(sum(lengths[i] * lengths[j] for i in range(50) for j in range(i + 1, 50)))

    import dtaidistance
    import dtw as dtw_python
    import aeon
    import numba
    import tslearn

    import dynmodel

    print(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{platform.processor() or platform.machine()}, {THREADS} CPUs, load average "
          f"{os.getloadavg()[0]:.1f} (peers timed interleaved, equal rounds)")
    print(f"dynmodel {dynmodel.__version__}, dtaidistance {dtaidistance.__version__}, tslearn "
          f"{tslearn.__version__}, aeon {aeon.__version__}, dtw-python {dtw_python.__version__}")
    print("problem: classic DTW, squared Euclidean local cost, symmetric1 (sum of local costs)\n")

    results = {"cold_compile_s": cold_compile_seconds(), "cases": {}}
    first_calls = {}
    timed, slow = cases(x1, y1, x10, y10, family)
    for case, (libs, rounds) in {**timed, **slow}.items():
        n_cells = cells.get(case, pair_cells)
        if args.quick:
            rounds = max(1, rounds // 3)
        rows, values = {}, {}
        for lib, fn in libs.items():  # one untimed call each: compilation / cache load, and the value
            t_first, values[lib] = first_call(fn)
            first_calls.setdefault(lib, t_first)
            rows[lib] = {"first_call_s": t_first}
        reference = np.asarray(values["dynmodel"], dtype=float)
        for lib, (best, median) in time_interleaved(libs, rounds).items():
            value = np.asarray(values[lib], dtype=float)
            agree = float(np.max(np.abs(value - reference) / np.maximum(np.abs(reference), 1e-300)))
            rows[lib].update({"best_ms": best * 1e3, "median_ms": median * 1e3, "ns_per_cell": best * 1e9 / n_cells,
                              "rounds": rounds, "max_rel_diff_vs_dynmodel": agree})
        ours = rows["dynmodel"]
        print(f"{case}  ({n_cells:,} DP cells, " + (f"{rounds} interleaved rounds)" if rounds > 1 else "1 run)"))
        print(f"  {'library':<13}{'best ms':>10}{'median ms':>11}{'ns/cell':>9}{'ratio best':>12}{'ratio median':>14}  agrees")
        for lib, r in rows.items():
            r["ratio_peer_over_dynmodel"] = r["best_ms"] / ours["best_ms"]
            r["median_ratio_peer_over_dynmodel"] = r["median_ms"] / ours["median_ms"]
            ratio = "" if lib == "dynmodel" else f"{r['ratio_peer_over_dynmodel']:.2f}x"
            mratio = "" if lib == "dynmodel" else f"{r['median_ratio_peer_over_dynmodel']:.2f}x"
            ok = "yes" if r["max_rel_diff_vs_dynmodel"] < 1e-9 else f"rel diff {r['max_rel_diff_vs_dynmodel']:.1e}"
            print(f"  {lib:<13}{r['best_ms']:>10.2f}{r['median_ms']:>11.2f}{r['ns_per_cell']:>9.2f}{ratio:>12}{mratio:>14}  {ok}")
        print()
        results["cases"][case] = rows

    print("first call of each library in this process (JIT compilation or cache load, then one run):")
    print("  " + ", ".join(f"{lib} {t * 1e3:.0f} ms" for lib, t in first_calls.items()))
    print(f"dynmodel cold compilation (empty numba cache, all kernels used above): "
          f"{results['cold_compile_s']:.1f} s; later processes load the cache (cache=True)\n")

    targets = {"univariate 1000 x 1000: distance": 5.0, "univariate 1000 x 1000: distance + path": 4.0,
               "10-d 1000 x 1000: distance + path": 1.5}
    print("targets (dtaidistance time / dynmodel time; median of interleaved rounds, best in brackets):")
    for case, rows in results["cases"].items():
        if "dtaidistance" not in rows:
            continue
        target = targets.get(case, 1.8)
        got, best = rows["dtaidistance"]["median_ratio_peer_over_dynmodel"], rows["dtaidistance"]["ratio_peer_over_dynmodel"]
        if "1 thread" in case:
            print(f"  {case}: {got:.2f}x ({best:.2f}x) (no target)")
            continue
        print(f"  {case}: {got:.2f}x ({best:.2f}x) (target {target}x) {'met' if got >= target else 'MISSED'}")
    if args.json:
        from dynmodel.io.store import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
