"""Optical-flow retiming: exact at integer times, close to the truth in between, flows cached."""

from __future__ import annotations

import numpy as np
import pytest

from dynmodel.rendering.retime import FrameInterpolator, retime_frames

from .conftest import textured_frames, texture, translated


def test_integer_times_give_the_source_frames_unchanged(rng):
    frames = textured_frames(rng, n=6)
    out = retime_frames(frames, [0.0, 1.0, 2.0, 5.0, 5.0 + 1e-9])
    np.testing.assert_array_equal(out, frames[[0, 1, 2, 5, 5]])


@pytest.mark.parametrize("method", ["dis", "farneback"])
@pytest.mark.parametrize("a", [0.25, 0.5, 0.75])
def test_in_between_frames_match_the_true_motion_better_than_a_cross_fade(rng, method, a):
    step = 3.0
    big = texture(rng)
    frames = translated(big, step * np.arange(4))
    truth = translated(big, [step * (1 + a)])[0].astype(float)  # the true picture at 1 + a
    got = retime_frames(frames, [1.0 + a], method=method)[0].astype(float)
    fade = ((1 - a) * frames[1] + a * frames[2]).astype(float)
    inner = (slice(6, -6), slice(10, -10))  # away from borders the flow cannot see past
    err = np.abs(got - truth)[inner].mean()
    err_fade = np.abs(fade - truth)[inner].mean()
    assert err < 0.4 * err_fade, (err, err_fade)
    assert err < 4.0  # grey levels out of 255


def test_between_two_frames_one_real_frame_is_moved_not_two_blended(rng):
    """The default shows the nearer frame warped along the flow (checked against an independent remap);
    the linear blend of two warped neighbours (the peer) is softer. Real video: test_realframe.py."""
    import cv2

    from dynmodel.rendering.quality import sharpness

    big = texture(rng)
    frames = translated(big, [0.0, 3.0, 6.0])
    grain = rng.normal(0.0, 8.0, frames.shape)  # each frame's own fine detail (sensor grain, pores)
    frames = np.clip(frames + grain, 0, 255).astype(np.uint8)  # that no flow can register
    interp = FrameInterpolator(frames)
    fwd, bwd = interp.flows(1)
    h, w = frames.shape[1:3]
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    for a, src, flow, s in ((0.3, 1, fwd, 0.3), (0.5, 2, bwd, 0.5), (0.8, 2, bwd, 0.2)):
        expected = cv2.remap(frames[src], gx - s * flow[..., 0], gy - s * flow[..., 1], cv2.INTER_LANCZOS4,
                             borderMode=cv2.BORDER_REPLICATE)
        np.testing.assert_array_equal(interp.frame_at(1 + a), expected)
    inner = np.zeros((h, w), bool)
    inner[8:-8, 12:-12] = True
    near = sharpness(interp.frame_at(1.5), inner) / sharpness(frames[2], inner)
    linear = FrameInterpolator(frames, blend="linear")
    soft = sharpness(linear.frame_at(1.5), inner) / sharpness(frames[2], inner)
    # white grain loses some to any half-pixel resampling (0.77 here); averaging two grains loses half
    assert soft < 0.8 * near, (near, soft)
    with pytest.raises(ValueError, match="'blend'"):
        FrameInterpolator(frames, blend="cubic")


def test_flow_of_a_frame_pair_is_computed_once(rng):
    frames = textured_frames(rng, n=5)
    interp = FrameInterpolator(frames)
    retime_frames(frames, np.linspace(1, 2, 9), interpolator=interp)
    retime_frames(frames, np.linspace(1.05, 1.95, 7), interpolator=interp)
    assert interp.n_flows_ == 1
    retime_frames(frames, [0.5, 3.5], interpolator=interp)
    assert interp.n_flows_ == 3


def test_times_outside_the_video_are_clipped_and_padding_dropped(rng):
    frames = textured_frames(rng, n=3)
    out = retime_frames(frames, [-1.0, 9.0, np.nan])
    np.testing.assert_array_equal(out, frames[[0, 2]])


def test_bad_input_is_refused(rng):
    frames = textured_frames(rng, n=3)
    with pytest.raises(ValueError, match="'frames'"):
        FrameInterpolator(frames.astype(float))
    with pytest.raises(ValueError, match="'method'"):
        FrameInterpolator(frames, method="raft")
    with pytest.raises(ValueError, match="padding"):
        retime_frames(frames, [0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="no finite"):
        retime_frames(frames, [np.nan])
