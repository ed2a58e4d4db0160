"""Fixtures of the alignment-engine tests: real mouth trajectories from the bundled GRID clips."""

from __future__ import annotations

import numpy as np
import pytest

MOUTH = slice(48, 68)  # dlib-68 outer and inner lip points


@pytest.fixture(scope="session")
def mouth_trajectories():
    """Mouth shape (20 lip points minus their per-frame centroid, 40 numbers) of four clips."""
    from dynmodel import data

    lm = np.load(data.grid_landmarks_path())
    out = {}
    for name in ("lbbc2a", "lbax4n", "sbia1a", "pwij3p"):
        mouth = lm[name][:, MOUTH].astype(np.float64)
        out[name] = (mouth - mouth.mean(axis=1, keepdims=True)).reshape(len(mouth), -1)
    return out


@pytest.fixture(scope="session")
def mouth_opening(mouth_trajectories):
    """Distance between the inner lip midpoints (dlib 62 and 66) of each clip: a 1-d signal."""
    from dynmodel import data

    lm = np.load(data.grid_landmarks_path())
    return {k: np.linalg.norm(lm[k][:, 62].astype(float) - lm[k][:, 66].astype(float), axis=1)
            for k in mouth_trajectories}
