"""How much of one speaker's timing does ``dm.transfer_timing`` carry onto another?

``dm.transfer_timing(aligned, content=a, timing=b)`` plays a's movement on b's time base: output
frame ``f`` shows a at source frame ``τ(f) = h_a(h_b⁻¹(f))``. It is exactly as good as the
alignment behind it, so it is measured here where the correct timing is known:

- **Real speech** (the 11 bundled GRID clips, every ordered pair): a's word boundaries should
  fall on b's, so the error is ``|τ⁻¹(a's boundary) - b's boundary|`` in frames, averaged over
  the seven boundaries. *Doing nothing* is linear stretching of a to b's length.
- **Synthetic families** (``synthetic_family``, true warps known): the error is
  ``mean_f |τ(f) - τ_true(f)|`` over b's frames, against the same for linear stretching.

The *share of the timing difference transferred* is ``1 - error / error of linear stretching``
(1: the true timing; 0: no better than stretching), given as the ratio of the means and as the
median over pairs, with the share of pairs that end worse than stretching.

Run::

    python benchmarks/bench_transfer.py            # GRID (motion space, the README's) and 4 families
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import dynmodel as dm
from dynmodel.alignment import timemap as tm
from dynmodel.alignment.synthetic import synthetic_family
from dynmodel.alignment.word_timing import word_boundaries
from dynmodel.landmarks.formats import load_grid_landmarks


def output_map(aligned, a, b):
    """The public path's τ: a's source frame at each of b's frames."""
    out = dm.transfer_timing(aligned, content=a, timing=b)
    n = int(out["n_frames"].values[0])
    return out["time_map"].values[0, :n]


def grid_errors(aligned, boundaries):
    """(transfer, linear) mean boundary error of every ordered pair, in frames."""
    names = [str(s) for s in aligned.sequence.values]
    n_frames = {s: int(aligned.n_frames.sel(sequence=s)) for s in names}
    got, lin = [], []
    for a in names:
        for b in names:
            if a == b:
                continue
            tau = output_map(aligned, a, b)
            moved = np.interp(boundaries[a], tau, np.arange(tau.size))  # τ is non-decreasing
            got.append(np.abs(moved - boundaries[b]).mean())
            stretch = boundaries[a] * (n_frames[b] - 1) / (n_frames[a] - 1)
            lin.append(np.abs(stretch - boundaries[b]).mean())
    return np.array(got), np.array(lin)


def family_errors(seed, consensus):
    """(transfer, linear) mean |τ - τ_true| of every ordered pair of one synthetic family."""
    fam = synthetic_family(n_sequences=10, n_frames=60, seed=seed)
    aligned = dm.align(fam.trajectories, consensus=consensus)
    got, lin = [], []
    for a in fam.names:
        for b in fam.names:
            if a == b:
                continue
            true = fam.true_time_map(b, a)  # a's source frame at each frame of b
            tau = output_map(aligned, a, b)
            got.append(np.abs(tau - true).mean())
            lin.append(np.abs(tm.linear_time_map(true.size, len(fam.base_time[a])) - true).mean())
    return np.array(got), np.array(lin)


def summary(label, got, lin):
    share = 1 - got / lin
    print(f"  {label:34s} error {got.mean():5.2f} (linear {lin.mean():5.2f}) frames; "
          f"transferred {1 - got.mean() / lin.mean():4.0%} (median pair {np.median(share):4.0%}); "
          f"pairs worse than linear {np.mean(got > lin):4.0%} of {got.size}")
    far = lin > 3.0  # pairs whose timing differs by more than the alignment's own error
    if far.any() and not far.all():
        print(f"  {'':34s} of the {far.sum()} pairs > 3 frames apart: transferred {1 - got[far].mean() / lin[far].mean():4.0%}, "
              f"worse than linear {np.mean(got[far] > lin[far]):4.0%}; of the {(~far).sum()} closer: worse "
              f"{np.mean(got[~far] > lin[~far]):4.0%} (error {got[~far].mean():.2f} against {lin[~far].mean():.2f})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--families", type=int, default=4, help="synthetic families (10 sequences each)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
    models = dm.fit_face_models(landmarks, progress=False)
    boundaries = word_boundaries()
    print("GRID word boundaries, 110 ordered pairs, dm.transfer_timing on dm.align(...):")
    for space in ("motion", "shape"):
        traj = dm.project(models, landmarks, space=space)
        for consensus in (True, False):
            got, lin = grid_errors(dm.align(traj, consensus=consensus), boundaries)
            summary(f"{space}, {'consensus (default)' if consensus else 'shortest paths'}", got, lin)
    print(f"\nsynthetic families (synthetic_family, 10 sequences x ~60 frames, seeds 0-{args.families - 1}), "
          f"{args.families * 90} ordered pairs:")
    for consensus in (True, False):
        parts = [family_errors(seed, consensus) for seed in range(args.families)]
        got, lin = (np.concatenate(p) for p in zip(*parts))
        summary("consensus (default)" if consensus else "shortest paths", got, lin)


if __name__ == "__main__":
    main()
