"""A demo-like stimulus set (two speakers × three levels + a timing transfer), made fast."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.io import media
from dynmodel.rendering import manipulated_dataset
from dynmodel.rendering.stimuli import StimulusSpec, make_stimulus_set

from ..rendering.conftest import FPS, RATE, textured_frames, tone

# the demo's plan, on two short synthetic clips in place of the GRID speakers
PLAN = {
    "name": "demo-like study", "participants": 6, "seed": 1, "design": "balanced_latin",
    "rating": {"question": "How natural does this face's movement look?", "scale": [1, 7],
               "low": "not at all natural", "high": "completely natural"},
    "stimulus": [
        {"sequences": ["s1", "s2"], "manipulation": "exaggerate", "levels": [0.5, 1.0, 1.5]},
        {"sequences": ["s1"], "manipulation": "transfer", "timing_from": "s2"},
    ],
}


def _manipulator(sources):
    def manipulate(spec: StimulusSpec):
        rate = 1.0 / spec.level if spec.level else 1.3
        tm = np.arange(0, 19.0 / rate + 1e-9) * rate
        return manipulated_dataset({spec.sequence: np.zeros((len(tm), 2))}, {spec.sequence: tm}, FPS,
                                   sources={spec.sequence: str(sources[spec.sequence])},
                                   speakers={spec.sequence: f"speaker_{spec.sequence}"},
                                   manipulation=f"{spec.manipulation} timing {spec.parameters}")

    return manipulate


@pytest.fixture(scope="session")
def stimulus_set(tmp_path_factory):
    """(folder of a written stimulus set, its manifest)."""
    root = tmp_path_factory.mktemp("study")
    sources = {}
    for k, name in enumerate(["s1", "s2"]):
        frames = textured_frames(np.random.default_rng(10 + k), n=20, shape=(96, 128))
        sources[name] = root / f"{name}.mp4"
        media.write_video(sources[name], frames, FPS, audio=media.Audio(tone(20 / FPS, 180.0 + 60 * k), RATE),
                          crf=18)
    result = make_stimulus_set(PLAN, _manipulator(sources), root / "set", progress=False)
    return result.folder, result.manifest
