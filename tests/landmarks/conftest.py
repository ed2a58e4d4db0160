"""Fixtures of the landmarks tests."""

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="session")
def grid68():
    from dynmodel.landmarks.formats import load_grid_landmarks

    return load_grid_landmarks()


@pytest.fixture
def rng():
    return np.random.default_rng(4)
