"""How well the appearance models reconstruct frames they have not seen (held-out PSNR).

Examples
--------
>>> from dynmodel.landmarks.formats import load_grid_landmarks
>>> from dynmodel.face.evaluation import heldout_reconstruction
>>> table = heldout_reconstruction(load_grid_landmarks(["lbbc2a"]), every=5)
>>> int(table.loc["lbbc2a", "frames held out"]), bool(table.loc["lbbc2a", "texture PSNR held out (dB)"] > 25)
(15, True)
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np
import pandas as pd
import xarray as xr

from .. import _dims as D
from . import _common as C
from ._video import iter_sequence_frames
from .appearance import AppearanceModel
from .models import hold_out
from .procrustes import apply_pose
from .synthesis import _render, psnr

__all__ = ["heldout_reconstruction"]


def _face_mask(shape: np.ndarray, height: int, width: int) -> np.ndarray:
    mask = np.zeros((height, width), np.uint8)
    hull = cv2.convexHull(np.round(shape).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)


def heldout_reconstruction(landmarks: xr.Dataset, videos: Mapping | None = None, every: int = 5,
                           joint: bool = False, **model_params) -> pd.DataFrame:
    """Fit one appearance model per speaker without every ``every``-th frame; score every frame.

    Each frame is projected into its speaker's model (shape from its landmarks, texture sampled
    inside them) and rebuilt from the retained modes. Scores, averaged over the held-out frames
    and, for comparison, over the training frames:

    - ``texture PSNR``: the rebuilt texture against the sampled one, in the model's reference
      frame (the AAM's own error);
    - ``face PSNR``: the rendered face composited on the original frame, against that frame,
      inside the convex hull of the true landmarks (the error a viewer sees in the face);
    - ``frame PSNR``: the whole rendered frame on the model's background frame, against the
      original frame (what :func:`dynmodel.face.synthesis.render` gives back; the head, hair
      and shoulders are the background's);
    - ``shape RMSE``: landmarks rebuilt from the retained shape modes, in pixels.

    Parameters
    ----------
    landmarks : xarray.Dataset
    videos : mapping, optional
        As for :class:`AppearanceModel` (default each sequence's ``source``).
    every : int
        Hold out frames ``0, every, 2*every, ...`` of every sequence.
    joint : bool
        Also fit one appearance model of every speaker together (row ``"all speakers (joint)"``;
        its background is the median over all speakers, so its frame PSNR means little).
    **model_params
        Passed to :class:`AppearanceModel`.
    """
    C.check_landmarks_ds(landmarks)
    speakers = [str(s) for s in landmarks[D.SPEAKER].values]
    groups = {spk: [k for k, s in enumerate(speakers) if s == spk] for spk in sorted(set(speakers))}
    if joint:
        groups["all speakers (joint)"] = list(range(len(speakers)))
    rows = []
    for spk, members in groups.items():
        sel = landmarks.isel({D.SEQUENCE: members})
        train, held = hold_out(sel, every)
        aam = AppearanceModel(**model_params).fit(train, videos)
        coords, ok = C.xy(sel), C.valid_mask(sel)
        scores = {True: [], False: []}
        for k, _, frames in iter_sequence_frames(sel, videos):
            h, w = frames.shape[1:3]
            for f in np.flatnonzero(ok[k]):
                frame, shape = frames[f], coords[k, f]
                c, pose = aam._project(frame, shape)
                b_s, b_g = aam._split(c)
                tex = aam.texture_model_.sample(frame, shape)
                rebuilt = aam.texture_model_._textures(b_g)[0]
                on_own = _render(aam, b_s, b_g, pose, frame)
                on_bg = _render(aam, b_s, b_g, pose, aam.background_)
                rebuilt_shape = apply_pose(aam.shape_model_._shapes(b_s)[0], pose)
                scores[bool(held[k, f])].append((
                    psnr(np.clip(rebuilt, 0, 255), tex),
                    psnr(on_own, frame, mask=_face_mask(shape, h, w)),
                    psnr(on_bg, frame),
                    float(np.sqrt(((rebuilt_shape - shape) ** 2).sum(axis=1).mean())),
                ))
        row = {"speaker": spk, "frames fitted": aam.n_samples_, "frames held out": len(scores[True]),
               "appearance modes": aam.n_modes_}
        for held_flag, label in ((True, "held out"), (False, "training")):
            values = np.array(scores[held_flag]) if scores[held_flag] else np.full((1, 4), np.nan)
            means = values.mean(axis=0)
            row[f"texture PSNR {label} (dB)"] = means[0]
            row[f"face PSNR {label} (dB)"] = means[1]
            row[f"frame PSNR {label} (dB)"] = means[2]
            row[f"shape RMSE {label} (px)"] = means[3]
        rows.append(row)
    return pd.DataFrame(rows).set_index("speaker")
