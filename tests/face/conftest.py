"""Fixtures of the face tests: the bundled GRID landmarks and a few fitted models (fitted once)."""

import numpy as np
import pytest

from dynmodel.face import AppearanceModel
from dynmodel.landmarks.formats import load_grid_landmarks


@pytest.fixture(scope="session")
def grid():
    """dlib-68 landmarks of all eleven bundled GRID clips (bbaf2n's frame 0 is NaN)."""
    return load_grid_landmarks()


@pytest.fixture(scope="session")
def one_clip():
    return load_grid_landmarks(["lbbc2a"])


@pytest.fixture(scope="session")
def aam(one_clip):
    return AppearanceModel().fit(one_clip)


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
