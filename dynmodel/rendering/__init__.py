"""Stimuli: manipulated sequences rendered as video with the speech warped in sync.

- :mod:`~dynmodel.rendering.retime`: the real frames at fractional source times (optical flow).
- :mod:`~dynmodel.rendering.realframe`: amplitude changes on the real frames (warp from the
  tracked to the manipulated shape, plus the appearance model's texture change): the default path.
- :mod:`~dynmodel.rendering.synthesis`: every frame from its model parameters (face models).
- :mod:`~dynmodel.rendering.quality`: sharpness, PSNR and second-face checks against the source.
- :mod:`~dynmodel.rendering.audio`: the speech time-scaled by the same time map, pitch kept (WSOLA).
- :mod:`~dynmodel.rendering.pitch`: a quick f0 estimate (YIN) that sets the audio warp to the voice.
- :mod:`~dynmodel.rendering.sequence`: one sequence of a ``manipulated`` dataset to MP4 + WAV.
- :mod:`~dynmodel.rendering.stimuli`: a plan to a folder of stimuli, a manifest and
  counterbalanced presentation orders (PsychoPy conditions files).
- :mod:`~dynmodel.rendering.sync`: the measurements that show sync (clicks, mouth vs speech lag).
"""

from .audio import sample_time_map, voice_parameters, warp_audio
from .pitch import estimate_f0, lowest_f0
from .retime import FrameInterpolator, retime_frames
from .sequence import RenderedSequence, choose_mode, manipulated_dataset, render_dataset, render_sequence
from .stimuli import (
    StimulusPlan,
    StimulusSet,
    StimulusSpec,
    balanced_latin_square,
    latin_square,
    make_stimulus_set,
    presentation_orders,
    read_plan,
)
from .realframe import FaceWarp, warp_frame
from .synthesis import aam_synthesiser, as_synthesiser, motion_synthesiser, synthesise_frames
from .sync import detect_clicks, envelope_lag, mouth_opening, speech_envelope

__all__ = [
    "FaceWarp",
    "FrameInterpolator",
    "RenderedSequence",
    "StimulusPlan",
    "StimulusSet",
    "StimulusSpec",
    "balanced_latin_square",
    "latin_square",
    "make_stimulus_set",
    "presentation_orders",
    "read_plan",
    "aam_synthesiser",
    "as_synthesiser",
    "choose_mode",
    "detect_clicks",
    "envelope_lag",
    "estimate_f0",
    "lowest_f0",
    "manipulated_dataset",
    "motion_synthesiser",
    "mouth_opening",
    "render_dataset",
    "render_sequence",
    "retime_frames",
    "sample_time_map",
    "speech_envelope",
    "synthesise_frames",
    "voice_parameters",
    "warp_audio",
    "warp_frame",
]
