"""Word timing on real speech: how well each alignment carries word boundaries between clips.

The 11 bundled GRID clips all say one six-word sentence of the same grammar. Their word
boundaries (``dynmodel/data/grid/annotations/word_boundaries.csv``, forced alignment of each
clip's own audio: ``benchmarks/word_boundaries.py``) are corresponding moments. For every ordered
pair (a, b) the seven boundaries of a are carried through the common time base into b and
compared with b's own; the error is in video frames (40 ms).

Protocol
--------
- Every configuration (space × smoothing × method × metric × step pattern) aligns all 11 clips
  (alignment uses no word timing) and gets a matrix of pair errors.
- **In-sample**: the mean over all 110 ordered pairs.
- **Held-out (leave-one-clip-out)**: for each clip c, the configuration with the lowest mean
  error over the pairs of the *other ten* clips is chosen, and scored on the 20 pairs that
  involve c. The held-out error is the mean of these over c; it is the error to expect from
  choosing a configuration by this procedure, not that of any one configuration.
- **Clip bootstrap**: clips resampled with replacement (2000 draws, seed 0); the per-clip
  errors (mean over the pairs that involve the clip) of a method and of linear stretching are
  paired, and the 95 % percentile interval of the mean difference is reported.

Eleven clips overfit easily: the held-out error of the selection is the honest figure, and the
default is the simplest configuration near the top (see ``benchmarks/README.md``).

Run::

    python benchmarks/bench_word_timing.py            # the full table (about 2 minutes)
    python benchmarks/bench_word_timing.py --quick    # the default and its peers only
"""

from __future__ import annotations

import argparse
import itertools
import time
import warnings

import numpy as np
import pandas as pd

import dynmodel as dm
from dynmodel.alignment import features as F
from dynmodel.alignment.audio import audio_trajectories
from dynmodel.alignment.word_timing import boundary_errors
from dynmodel.face import MotionSpace
from dynmodel.landmarks.formats import load_grid_landmarks


def feature_sets(quick: bool = False) -> dict:
    """The spaces tried: face spaces from the README pipeline, audio MFCCs, and both."""
    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    models = dm.fit_face_models(landmarks, progress=False)
    shape = dm.project(models, landmarks, space="shape")
    motion = dm.project(models, landmarks, space="motion")
    audio = audio_trajectories(landmarks)
    sets = {"shape": shape, "motion": motion, "audio": audio}
    if not quick:
        sets["shape, 5 modes"] = F.select_modes(shape, 5)
        sets["motion, 10 modes"] = F.select_modes(motion, 10)
        # region weighting: a motion space of the mouth, jaw and nose points only (weight 0 on brows and eyes)
        sub = landmarks.isel(landmark=np.isin(landmarks["region"].values, ("mouth", "jaw", "nose")))
        sets["motion, mouth+jaw+nose"] = MotionSpace().fit(sub).transform(sub)
        sets["motion, mouth+jaw+nose+audio 0.75"] = F.combine(sets["motion, mouth+jaw+nose"], audio, balance=0.75)
        sets["audio with deltas"] = with_deltas(audio)
        sets["motion+audio with deltas 0.75"] = F.combine(motion, sets["audio with deltas"], balance=0.75)
        for b in (0.25, 0.5, 0.75):
            sets[f"shape+audio {b:g}"] = F.combine(shape, audio, balance=b)
        sets["motion+audio 0.5"] = F.combine(motion, audio, balance=0.5)
    for b in (0.25, 0.75):
        sets[f"motion+audio {b:g}"] = F.combine(motion, audio, balance=b)
    return sets


def with_deltas(audio):
    """MFCCs and their deltas (regression over +-2 frames), each block standardised, equal shares."""
    x = audio["trajectory"].values
    pad = np.pad(x, ((0, 0), (2, 2), (0, 0)), mode="edge")
    n = x.shape[1]
    d = sum(j * (pad[:, 2 + j:2 + j + n] - pad[:, 2 - j:2 - j + n]) for j in (1, 2)) / 10.0
    delta = audio.copy(deep=True)
    delta["trajectory"].values[:] = d
    delta.attrs["space"] = "deltas"
    both = F.combine(audio, delta, balance=0.5)
    both.attrs["space"] = "audio"
    return both


def configurations(sets: dict, quick: bool = False):
    yield ("linear", "shape", 0, "linear", "-", "-")
    yield ("default: dm.align(motion trajectories)", "motion", 0, "default", "-", "-")
    smooth = (0, 5, 9) if not quick else (0, 5)
    methods = ("dtw", "ddtw", "wddtw", "gwddtw", "gwddtw consensus")
    metrics = ("sqeuclidean", "euclidean")
    steps = ("symmetric1", "symmetricP1", "symmetric2") if not quick else ("symmetric1",)
    for space, w, method, metric, step in itertools.product(sets, smooth, methods, metrics, steps):
        if step == "symmetric2" and (w or not method.startswith("gwddtw")):
            continue  # symmetric2 is far behind everywhere: one row per space and metric shows it
        name = f"{space} | sg{w} | {method} | {metric} | {step}"
        yield (name, space, w, method, metric, step)


def evaluate(sets: dict, quick: bool = False) -> tuple[pd.DataFrame, dict]:
    rows, errors = [], {}
    for name, space, w, method, metric, step in configurations(sets, quick):
        ds = F.smooth_trajectories(sets[space], window=w) if w else sets[space]
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "default":  # the README pipeline: no tuning flags
                aligned = dm.align(ds)
            else:
                kwargs = {} if method == "linear" else {"metric": metric, "step_pattern": step}
                consensus = method == "gwddtw consensus"
                aligned = dm.align(ds, method=method.split()[0], features="face", smoothing=0, consensus=consensus,
                                   **kwargs)
        seconds = time.perf_counter() - t0
        e = boundary_errors(aligned).values
        errors[name] = e
        rows.append({"configuration": name, "space": space, "smoothing": w, "method": method, "metric": metric,
                     "step pattern": step, "mean error": np.nanmean(e), "median error": np.nanmedian(e),
                     "frozen (raw path)": float(aligned["frozen_fraction"].mean()),
                     "frozen (single routes)": float(aligned.attrs.get("frozen_fraction_raw_routes",
                                                                       aligned["frozen_fraction"].mean())),
                     "reference": aligned.attrs.get("reference", ""),
                     "frozen (time map)": float(aligned["map_frozen_fraction"].mean())
                     if "map_frozen_fraction" in aligned else np.nan,
                     "via another clip": float(np.mean([p.count("→") > 1 for p in aligned["path"].values])),
                     "seconds": seconds})
    return pd.DataFrame(rows).set_index("configuration"), errors


def per_clip(e: np.ndarray) -> np.ndarray:
    """Mean error over the pairs (both directions) that involve each clip."""
    n = len(e)
    return np.array([np.nanmean(np.r_[e[c, np.arange(n) != c], e[np.arange(n) != c, c]]) for c in range(n)])


def leave_one_clip_out(errors: dict, candidates: list[str]) -> tuple[np.ndarray, list[str]]:
    """Per-clip held-out error of choosing the best candidate on the other clips."""
    n = len(next(iter(errors.values())))
    held, chosen = np.empty(n), []
    for c in range(n):
        keep = np.arange(n) != c
        train = {k: np.nanmean(errors[k][np.ix_(keep, keep)]) for k in candidates}
        best = min(candidates, key=lambda k: (train[k], k))
        chosen.append(best)
        held[c] = per_clip(errors[best])[c]
    return held, chosen


def bootstrap_difference(a: np.ndarray, b: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Mean of a - b over clips, and its 95 % clip-bootstrap interval."""
    rng = np.random.default_rng(seed)
    d = np.asarray(a) - np.asarray(b)
    draws = rng.integers(0, len(d), size=(n_boot, len(d)))
    means = d[draws].mean(axis=1)
    return float(d.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def write_markdown(path, table, errors, linear, candidates, declared) -> None:
    """One row per space x method x metric: best in-sample and held-out over smoothing x step pattern."""
    lines = ["| space | method | metric | in-sample best (smoothing, steps) | frozen | frozen, single routes "
             "| held-out | vs linear [95 % CI] |",
             "|---|---|---|---|---:|---:|---:|---|"]
    lin = np.nanmean(errors["linear"])
    lines.append(f"| (any) | linear | - | {lin:.2f} | 0.000 | 0.000 | {linear.mean():.2f} | 0 |")
    d = table.loc["default: dm.align(motion trajectories)"]
    held, _ = leave_one_clip_out(errors, declared)
    dd = bootstrap_difference(held, linear)
    lines.append(f"| **motion (README pipeline)** | **dm.align defaults** | sqeuclidean | **{d['mean error']:.2f}** "
                 f"(9, symmetric1) | {d['frozen (raw path)']:.3f} | {d['frozen (single routes)']:.3f} | "
                 f"**{held.mean():.2f}** (declared grid) | {dd[0]:+.2f} [{dd[1]:+.2f}, {dd[2]:+.2f}] |")
    cand = table.loc[candidates]
    for (space, method, metric), rows in cand.groupby(["space", "method", "metric"], sort=False):
        best = rows["mean error"].idxmin()
        held, _ = leave_one_clip_out(errors, list(rows.index))
        diff = bootstrap_difference(held, linear)
        lines.append(f"| {space} | {method} | {metric} | {rows.loc[best, 'mean error']:.2f} "
                     f"({rows.loc[best, 'smoothing']}, {rows.loc[best, 'step pattern']}) | "
                     f"{rows.loc[best, 'frozen (raw path)']:.3f} | {rows.loc[best, 'frozen (single routes)']:.3f} | "
                     f"{held.mean():.2f} | "
                     f"{diff[0]:+.2f} [{diff[1]:+.2f}, {diff[2]:+.2f}] |")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


#: The grid the default is selected from, declared from the method's design and not from results:
#: the two knobs of the audio-visual alignment over their whole range at the benchmark's coarse
#: spacing (audio balance 0 = the README pipeline's motion space alone ... 1 = audio alone;
#: Savitzky-Golay window 0, 5, 9 frames), the engine's method, metric and step pattern fixed.
DECLARED = "declared grid: balance 0-1 x SG 0/5/9, consensus, sqeuclidean, symmetric1"
DECLARED_SPACES = ("motion", "motion+audio 0.25", "motion+audio 0.5", "motion+audio 0.75", "audio")


def declared_grid(table, candidates, method):
    return [k for k in candidates if table.loc[k, "space"] in DECLARED_SPACES and table.loc[k, "method"] == method
            and table.loc[k, "metric"] == "sqeuclidean" and table.loc[k, "step pattern"] == "symmetric1"]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer configurations")
    parser.add_argument("--csv", help="write the full table here")
    parser.add_argument("--markdown", help="write the space x method x metric table (markdown) here")
    args = parser.parse_args(argv)
    sets = feature_sets(args.quick)
    table, errors = evaluate(sets, args.quick)
    linear = per_clip(errors["linear"])
    diffs = [bootstrap_difference(per_clip(errors[k]), linear) for k in table.index]
    table["vs linear"] = [d[0] for d in diffs]
    table["CI low"] = [d[1] for d in diffs]
    table["CI high"] = [d[2] for d in diffs]
    pd.set_option("display.width", 200)
    pd.set_option("display.max_rows", 500)
    shown = table.sort_values("mean error")
    print(shown[["mean error", "median error", "frozen (raw path)", "frozen (single routes)", "via another clip",
                 "reference", "vs linear", "CI low", "CI high"]].round(3).to_string())
    if args.csv:
        table.to_csv(args.csv)
    candidates = [k for k in table.index if k not in ("linear", "default: dm.align(motion trajectories)")]
    groups = {"every configuration": candidates}
    for space in sets:
        groups[f"space {space}"] = [k for k in candidates if table.loc[k, "space"] == space]
    for label, keep in (("graph, shortest paths (gwddtw)", "gwddtw"), ("graph, consensus routes", "gwddtw consensus"),
                        ("direct to the medoid (wddtw)", "wddtw")):
        groups[label] = [k for k in candidates if table.loc[k, "method"] == keep]
    for label, method in ((DECLARED, "gwddtw consensus"), ("the same grid, shortest paths", "gwddtw")):
        groups[label] = declared_grid(table, candidates, method)
    if args.markdown:
        write_markdown(args.markdown, table, errors, linear, candidates, groups[DECLARED])
    print("\nheld-out (leave-one-clip-out selection), per group of candidates:")
    for label, cands in groups.items():
        held, chosen = leave_one_clip_out(errors, cands)
        d, lo, hi = bootstrap_difference(held, linear)
        top = pd.Series(chosen).value_counts()
        print(f"  {label:28s} ({len(cands)} candidates) held-out {held.mean():.2f} frames (linear {linear.mean():.2f}); "
              f"difference {d:+.2f} [{lo:+.2f}, {hi:+.2f}]; chosen: "
              + ", ".join(f"{k} ×{v}" for k, v in top.items()))

    print(f"\nthe declared grid, in-sample mean error (consensus / shortest paths; linear {linear.mean():.2f}):")
    for space in DECLARED_SPACES:
        cells = []
        for w in sorted(set(table["smoothing"])):
            keys = [f"{space} | sg{w} | {m} | sqeuclidean | symmetric1" for m in ("gwddtw consensus", "gwddtw")]
            if all(k in table.index for k in keys):
                cells.append(f"SG {w}: {table.loc[keys[0], 'mean error']:.2f} / {table.loc[keys[1], 'mean error']:.2f}")
        print(f"  {space:20s} " + "; ".join(cells))
    print("\nthe graph: consensus routes against shortest paths, same space, smoothing, metric and steps:")
    diffs = []
    for k in table.index[table["method"] == "gwddtw"]:
        c = k.replace("| gwddtw |", "| gwddtw consensus |")
        if c in table.index:
            diffs.append((table.loc[c, "mean error"] - table.loc[k, "mean error"], k))
    diffs = np.array([d for d, _ in diffs])
    print(f"  {len(diffs)} settings: consensus lower in {int((diffs < 0).sum())}, higher in {int((diffs > 0).sum())}; "
          f"median difference {np.median(diffs):+.2f} frames (range {diffs.min():+.2f} to {diffs.max():+.2f})")
    routed = table[table["method"] == "gwddtw"]
    print(f"  shortest paths through a third clip: {int((routed['via another clip'] > 0).sum())} of {len(routed)} "
          f"settings route any clip (all of them symmetric2: "
          f"{bool((routed.loc[routed['via another clip'] > 0, 'step pattern'] == 'symmetric2').all())})")


if __name__ == "__main__":
    main()
