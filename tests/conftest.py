"""Shared test fixtures: seeded generators and the bundled real data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parent
TEST_DATA = TESTS / "data"


@pytest.fixture
def rng():
    """A seeded generator; every test that draws random numbers uses it."""
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def grid_landmarks():
    """The bundled dlib-68 landmarks of the 11 GRID clips, as a landmarks dataset."""
    from dynmodel import data, datasets

    arrays = dict(np.load(data.grid_landmarks_path()))
    return datasets.landmarks_dataset(
        arrays, fps=25.0, scheme="dlib68",
        sources={k: str(data.grid_video_path(k)) for k in arrays},
    )
