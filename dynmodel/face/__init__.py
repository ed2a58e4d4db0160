"""dynmodel.face: face space.

Landmarks in; shape, texture and appearance models (Cootes et al.) and the shared motion space of
several speakers out; trajectories of every frame (``project``); frames synthesised back from
parameters (:mod:`dynmodel.face.synthesis`). Models save to netCDF (:mod:`dynmodel.face.io`).
"""

from .appearance import AppearanceModel
from .procrustes import apply_pose, generalized_procrustes, similarity_align
from .shape import ShapeModel
from .texture import TextureModel

__all__ = [
    "ShapeModel",
    "TextureModel",
    "AppearanceModel",
    "generalized_procrustes",
    "similarity_align",
    "apply_pose",
]
