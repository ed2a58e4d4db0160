"""Write ``tests/data/common_time_base_reference.npz``: the common time base as the engine gave it
before the corpus-scale rewrite (issue #17), for ``test_scale.py`` to check bit for bit.

Run once, from the repository root, on the commit before the rewrite:
``PYTHONPATH=. python tests/alignment/_make_scale_reference.py``. Inputs are stored with the outputs (rounded
to float32 so the file stays small; the test aligns exactly these values), so the check does not
depend on how the inputs were made.

Two sets, both with explicit engine settings (graph DTW, automatic weights by the permutation
estimator, seed 0, squared Euclidean, symmetric1, total costs, smooth maps), so a change of the
defaults does not change what is compared:

- ``grid``: the eleven bundled GRID clips in the stand-in 3-mode motion space of
  ``test_common._standin_motion`` (one missing frame, filled);
- ``synthetic``: 300 members of ``synthetic_family(n_frames=60, n_modes=3, seed=17)``.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

SETTINGS = dict(method="gwddtw", weights="auto", weights_method="permutation", seed=0,
                metric="sqeuclidean", step_pattern="symmetric1", normalized=False, smooth=True)
OUT = Path(__file__).resolve().parents[1] / "data" / "common_time_base_reference.npz"


def inputs():
    from dynmodel.alignment.synthetic import synthetic_family
    from dynmodel.datasets import iter_sequences, trajectories_dataset
    from dynmodel.landmarks.formats import load_grid_landmarks

    from tests.alignment.test_common import _standin_motion

    grid = _standin_motion(load_grid_landmarks())
    fam = synthetic_family(n_sequences=300, n_frames=60, n_modes=3, seed=17).trajectories
    out = {}
    for key, ds in (("grid", grid), ("synthetic", fam)):
        seqs = {name: x.astype(np.float32).astype(np.float64) for name, x in iter_sequences(ds, "trajectory")}
        out[key] = trajectories_dataset(seqs, fps=float(ds.attrs.get("fps", 25.0)))
    return out


def digest(a) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def main():
    from dynmodel.alignment.common import align_to_common_time_base
    from dynmodel.datasets import iter_sequences

    store = {}
    for key, ds in inputs().items():
        t0 = time.perf_counter()
        aligned = align_to_common_time_base(ds, **SETTINGS)
        print(f"{key}: {ds.sizes['sequence']} sequences in {time.perf_counter() - t0:.1f} s, "
              f"reference {aligned.attrs['reference']}")
        seqs = dict(iter_sequences(ds, "trajectory"))
        store[f"{key}_names"] = np.array(list(seqs))
        store[f"{key}_lengths"] = np.array([len(x) for x in seqs.values()])
        store[f"{key}_inputs"] = np.concatenate(list(seqs.values())).astype(np.float32)
        store[f"{key}_reference"] = np.array(aligned.attrs["reference"])
        store[f"{key}_path"] = aligned["path"].values.astype(str)
        store[f"{key}_time_map"] = aligned["time_map"].values
        store[f"{key}_raw_time_map"] = aligned["raw_time_map"].values
        store[f"{key}_cost"] = aligned["cost"].values
        store[f"{key}_edge_cost_sha256"] = np.array(digest(aligned["edge_cost"].values))
        store[f"{key}_trajectory_sha256"] = np.array(digest(aligned["trajectory"].values))
    np.savez_compressed(OUT, **store)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
