"""Sequence-level synthesis over any per-frame synthesiser (a stand-in for the face models here)."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.rendering.synthesis import as_synthesiser, synthesise_frames


class MouthModel:
    """A stand-in face model: a dark mouth whose height is parameter 1, on the background."""

    def synthesise(self, params, background=None):
        img = np.full((24, 32, 3), 200, np.uint8) if background is None else background.copy()
        half = int(round(max(params[0], 0)))
        img[12 - half : 12 + half + 1, 10:22] = 20
        return img


def test_every_frame_is_drawn_from_its_parameters():
    traj = np.array([[0.0, 1.0], [2.0, 0.0], [4.0, 0.0], [np.nan, np.nan]])
    out = synthesise_frames(traj, MouthModel())
    assert out.shape == (3, 24, 32, 3) and out.dtype == np.uint8
    heights = (out[:, :, 15, 0] == 20).sum(axis=1)
    np.testing.assert_array_equal(heights, [1, 5, 9])


def test_backgrounds_are_passed_per_frame():
    bgs = np.stack([np.full((24, 32, 3), v, np.uint8) for v in (50, 60)])
    out = synthesise_frames(np.zeros((2, 1)), MouthModel(), backgrounds=bgs)
    assert out[0, 0, 0, 0] == 50 and out[1, 0, 0, 0] == 60
    out = synthesise_frames(np.zeros((2, 1)), MouthModel(), backgrounds=lambda k: bgs[1 - k])
    assert out[0, 0, 0, 0] == 60


def test_synthesisers_with_and_without_a_background_argument():
    one = as_synthesiser(lambda p: np.full((2, 2, 3), p[0], np.uint8))
    two = as_synthesiser(lambda p, bg: bg + np.uint8(p[0]))
    assert one([7.0], np.zeros((2, 2, 3), np.uint8))[0, 0, 0] == 7
    assert two([7.0], np.ones((2, 2, 3), np.uint8))[0, 0, 0] == 8
    float_out = synthesise_frames(np.array([[300.0], [-5.0]]), lambda p: np.full((2, 2, 3), p[0]))
    assert float_out[:, 0, 0, 0].tolist() == [255, 0]  # float images are rounded and clipped


def test_bad_input_is_refused():
    with pytest.raises(TypeError, match="'synthesiser'"):
        as_synthesiser(object())
    with pytest.raises(ValueError, match="padding"):
        synthesise_frames(np.array([[0.0], [np.nan], [1.0]]), MouthModel())
    with pytest.raises(ValueError, match="\\(frame, mode\\)"):
        synthesise_frames(np.zeros(3), MouthModel())
    with pytest.raises(ValueError, match="expected \\(height, width, 3\\)"):
        synthesise_frames(np.zeros((1, 1)), lambda p: np.zeros((4, 4)))
