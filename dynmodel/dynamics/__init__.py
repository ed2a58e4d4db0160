"""dynmodel.dynamics: the statistical model of dynamics, typicality and manipulation."""

from .model import PARTS, DynamicsModel, NotFittedError
from .storage import load_model, model_from_dataset, model_to_dataset, save_model

__all__ = ["DynamicsModel", "NotFittedError", "PARTS", "save_model", "load_model",
           "model_to_dataset", "model_from_dataset"]
from .manipulate import exaggerate, manipulated_dynamics, mean_dynamics, transfer_timing

__all__ += ["exaggerate", "mean_dynamics", "transfer_timing", "manipulated_dynamics"]
from .results import DynamicsResults, Summary, TypicalityResults, explain_typicality, fit_dynamics
from .simulate import simulate_aligned
from .typicality import loo_statistics, typicality

__all__ += ["fit_dynamics", "DynamicsResults", "TypicalityResults", "Summary", "typicality",
            "loo_statistics", "simulate_aligned", "explain_typicality"]
