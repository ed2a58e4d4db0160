"""Datasets on disk (:mod:`~dynmodel.io.store`), fitted models on disk (:mod:`~dynmodel.io.models`)
and video / audio (:mod:`~dynmodel.io.media`)."""

from .models import load_model, save_model
from .store import atomic_path, open_dataset, save_dataset

__all__ = ["atomic_path", "open_dataset", "save_dataset", "save_model", "load_model"]
