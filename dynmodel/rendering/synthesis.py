"""AAM synthesis of a whole sequence: every output frame drawn from its model parameters.

Needed when the amplitude of the movement changes (no real frame shows a mouth opened 1.5 times
as wide). The per-frame synthesis — parameters to shape and texture to an image composited on
the speaker's background — belongs to the face models (:mod:`dynmodel.face`); this module runs
it over a sequence. It accepts any *synthesiser*: a callable ``f(params) -> image`` or
``f(params, background) -> image``, or an object with a ``synthesise`` (or ``synthesize``)
method of either form, so that the face models, a stand-in in the tests, or a user's own
renderer all plug in the same way. The background of output frame ``k`` is the source frame at
``time_map[k]`` (retimed, see :mod:`dynmodel.rendering.retime`), so that whatever the model does
not cover (hair, shoulders, blinks outside the modelled region) keeps the output's timing.

Examples
--------
>>> import numpy as np
>>> from dynmodel.rendering.synthesis import synthesise_frames
>>> def grey(params):                       # a stand-in synthesiser: brightness = parameter 1
...     return np.full((4, 4, 3), params[0], np.uint8)
>>> out = synthesise_frames(np.array([[10.0], [200.0]]), grey)
>>> out.shape, out[:, 0, 0, 0].tolist()
((2, 4, 4, 3), [10, 200])
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np

from .._validation import check_name, check_option
from .realframe import FaceWarp

__all__ = ["as_synthesiser", "aam_synthesiser", "motion_synthesiser", "synthesise_frames"]

POSE_NAMES = ("scale", "rotation", "translation_x", "translation_y")  #: as in dynmodel.face


def aam_synthesiser(model, space: str = "appearance"):
    """A synthesiser ``f(params, background, pose=None)`` over a fitted :class:`dynmodel.face.AppearanceModel`.

    Parameters
    ----------
    model : dynmodel.face.AppearanceModel
        The speaker's fitted appearance model.
    space : {'appearance', 'shape'}
        What the parameters are: appearance parameters, or shape parameters of the model's shape
        model (the texture then follows from the shape, as in :func:`dynmodel.face.synthesis.synthesize`).
        Motion-space trajectories must be taken to a speaker's own space first
        (:func:`dynmodel.face.synthesis.render_motion` does both).

    Returns
    -------
    callable
        ``f(params, background=None, pose=None) -> uint8 (height, width, 3)``; without a pose the
        model's typical pose, without a background the model's. Its ``face_warp`` attribute is
        the model's :class:`~dynmodel.rendering.realframe.FaceWarp` (the real-frame path).

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> synthesise = aam_synthesiser(aam, space="appearance")
    >>> synthesise(np.zeros(aam.n_modes_)).shape == aam.background_.shape
    True
    """
    from ..face import AppearanceModel
    from ..face import synthesis as face_synthesis

    if not isinstance(model, AppearanceModel):
        raise TypeError(f"'model' must be a fitted dynmodel.face.AppearanceModel, got {type(model).__name__}.")
    check_option("space", space, ("appearance", "shape"),
                 "Render motion-space trajectories with dynmodel.face.synthesis.render_motion.")

    def synthesise(params, background=None, pose=None):
        params = np.asarray(params, dtype=float)
        c = params if space == "appearance" else model.appearance_from_shape(params)[0]
        return face_synthesis.render(model, c, pose=pose, background=background)

    synthesise.takes_pose = True
    synthesise.face_warp = FaceWarp(model, space=space)
    return synthesise


def motion_synthesiser(space, model, speaker: str):
    """A synthesiser ``f(params, background, pose=None)`` for motion-space parameters on one face.

    The shared-motion parameters give ``speaker``'s shape (their mean shape plus the movement),
    placed by the pose; the speaker's own appearance model gives the texture of that shape — the
    per-frame form of :func:`dynmodel.face.synthesis.render_motion`
    (:func:`dynmodel.face.synthesis.render_motion_frame`).

    Parameters
    ----------
    space : dynmodel.face.motion.MotionSpace
        The fitted shared motion space the trajectories are in.
    model : dynmodel.face.AppearanceModel
        The speaker's fitted appearance model.
    speaker : str
        Whose face (one of ``space.speakers_``).

    Returns
    -------
    callable
        ``f(params, background=None, pose=None) -> uint8 (height, width, 3)``.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.face import MotionSpace
    >>> from dynmodel.face import AppearanceModel
    >>> from dynmodel.landmarks.formats import load_grid_landmarks
    >>> landmarks = load_grid_landmarks(["lbbc2a"]).isel(frame=slice(0, 12))  # 12 frames: quick
    >>> aam = AppearanceModel().fit(landmarks)
    >>> motion = MotionSpace().fit(landmarks)
    >>> synthesise = motion_synthesiser(motion, aam, "lbbc2a")
    >>> synthesise(np.zeros(motion.n_modes_)).dtype
    dtype('uint8')
    """
    from ..face import AppearanceModel
    from ..face import synthesis as face_synthesis
    from ..face.motion import MotionSpace

    if not isinstance(space, MotionSpace):
        raise TypeError(f"'space' must be a fitted dynmodel.face.motion.MotionSpace, got {type(space).__name__}.")
    if not isinstance(model, AppearanceModel):
        raise TypeError(f"'model' must be a fitted dynmodel.face.AppearanceModel, got {type(model).__name__}.")
    check_name("speaker", speaker, space.speakers_, what="speaker")

    def synthesise(params, background=None, pose=None):
        return face_synthesis.render_motion_frame(space, model, np.asarray(params, dtype=float), speaker,
                                                  pose=pose, background=background)

    synthesise.takes_pose = True
    synthesise.face_warp = FaceWarp(model, space="motion", motion=space, speaker=speaker)
    return synthesise


def as_synthesiser(model) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
    """Turn a face model or a callable into ``f(params, background) -> uint8 (H, W, 3)``.

    Parameters
    ----------
    model : callable or object
        A callable taking the parameters (and optionally a background frame), or an object with
        a ``synthesise``/``synthesize`` method of that form (e.g. a fitted appearance model of
        :mod:`dynmodel.face`).

    Returns
    -------
    callable
        Always called as ``f(params, background)``; the background is dropped for synthesisers
        that do not take one.

    Examples
    --------
    >>> import numpy as np
    >>> def grey(params, background=None):  # any callable of the parameters is a synthesiser
    ...     return np.full((8, 8, 3), int(100 + 50 * params[0]), np.uint8)
    >>> f = as_synthesiser(grey)
    >>> int(f(np.array([1.0]), None)[0, 0, 0])
    150
    """
    fn = model
    if not callable(model) or inspect.isclass(model):
        for name in ("synthesise", "synthesize"):
            if callable(getattr(model, name, None)):
                fn = getattr(model, name)
                break
        else:
            raise TypeError(
                "'synthesiser' must be a callable f(params[, background]) -> image or an object with "
                f"a 'synthesise' method, got {type(model).__name__}."
            )
    takes_background = _accepts_two(fn)

    takes_pose = bool(getattr(fn, "takes_pose", False))

    def synthesise(params, background=None, pose=None):
        if pose is not None and takes_pose:
            return fn(params, background, pose=pose)
        return fn(params, background) if takes_background else fn(params)

    return synthesise


def _accepts_two(fn) -> bool:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return False
    params = [p for p in sig.parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)]
    return len(params) >= 2 or any(p.kind == p.VAR_POSITIONAL for p in params)


def synthesise_frames(trajectory, synthesiser, backgrounds=None, poses=None) -> np.ndarray:
    """Synthesise every frame of a sequence from its parameters.

    Parameters
    ----------
    trajectory : array (frame, mode)
        Model parameters of each output frame (NaN padding rows at the end are dropped).
    synthesiser : callable or face model
        See :func:`as_synthesiser`.
    backgrounds : ndarray uint8 (frame, height, width, 3) or callable, optional
        Background of each output frame, or ``k -> background``; ``None`` gives none.
    poses : array (frame, 4), optional
        Head pose (scale, rotation, translation x, y) of each frame, for synthesisers that take
        one (:func:`aam_synthesiser`); others ignore it.

    Returns
    -------
    ndarray, uint8, (frame, height, width, 3)

    Examples
    --------
    >>> import numpy as np
    >>> def grey(params, background=None):  # any callable of the parameters is a synthesiser
    ...     return np.full((8, 8, 3), int(100 + 50 * params[0]), np.uint8)
    >>> frames = synthesise_frames(np.array([[0.0], [1.0], [np.nan]]), grey)  # NaN padding dropped
    >>> frames.shape, frames[:, 0, 0, 0].tolist()
    ((2, 8, 8, 3), [100, 150])
    """
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 2:
        raise ValueError(f"Invalid value for 'trajectory': expected (frame, mode), got shape {traj.shape}.")
    finite = np.isfinite(traj).all(axis=1)
    n = int(np.flatnonzero(finite)[-1]) + 1 if finite.any() else 0
    if n == 0:
        raise ValueError("Invalid value for 'trajectory': no frame has finite parameters.")
    if not finite[:n].all():
        bad = np.flatnonzero(~finite[:n]).tolist()
        raise ValueError(f"Invalid value for 'trajectory': frames {bad} have NaN parameters "
                         "(NaN is allowed only as padding at the end).")
    synth = as_synthesiser(synthesiser)
    out = None
    for k in range(n):
        if backgrounds is None:
            bg = None
        elif callable(backgrounds):
            bg = backgrounds(k)
        else:
            bg = backgrounds[k]
        pose = None if poses is None else np.asarray(poses[k], dtype=float)
        img = np.asarray(synth(traj[k], bg, pose))
        if img.ndim != 3 or img.shape[-1] != 3:
            raise ValueError(f"the synthesiser returned shape {img.shape} for frame {k}; expected "
                             "(height, width, 3).")
        if out is None:
            out = np.empty((n, *img.shape), dtype=np.uint8)
        elif img.shape != out.shape[1:]:
            raise ValueError(f"the synthesiser returned shape {img.shape} for frame {k}, but "
                             f"{out.shape[1:]} for frame 0.")
        out[k] = np.clip(np.round(img), 0, 255) if img.dtype != np.uint8 else img
    return out
