"""dynmodel.face: face space.

Landmarks in; shape, texture and appearance models (Cootes et al.) and the shared motion space of
several speakers out; trajectories of every frame (:func:`project`); frames synthesised back from
parameters (:mod:`dynmodel.face.synthesis`). Models save to netCDF (:mod:`dynmodel.face.io`).

The calls a script needs::

    models = fit_face_models(landmarks, videos)          # FaceModels
    trajectories = project(models, landmarks, space="motion")
    frames = synthesis.synthesize(models.appearance[speaker], appearance_trajectories, sequence)
    models.save(folder); models = load_face_models(folder)
"""

from . import synthesis
from .appearance import AppearanceModel
from .io import load_model, save_model
from .models import FaceModels, fit_face_models, hold_out, load_face_models, project
from .motion import MotionSpace
from .procrustes import apply_pose, generalized_procrustes, similarity_align
from .shape import ShapeModel
from .synthesis import psnr, render, render_motion, synthesize
from .texture import TextureModel

__all__ = [
    "ShapeModel",
    "TextureModel",
    "AppearanceModel",
    "MotionSpace",
    "FaceModels",
    "fit_face_models",
    "project",
    "hold_out",
    "load_face_models",
    "save_model",
    "load_model",
    "render",
    "synthesize",
    "render_motion",
    "psnr",
    "synthesis",
    "generalized_procrustes",
    "similarity_align",
    "apply_pose",
]
