"""Datasets on disk (:mod:`~dynmodel.io.store`) and video / audio (:mod:`~dynmodel.io.media`)."""

from .store import atomic_path, open_dataset, save_dataset

__all__ = ["atomic_path", "open_dataset", "save_dataset"]
