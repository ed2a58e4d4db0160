"""dynmodel: measure, model and manipulate the timing of facial movement.

The package follows the pipeline of ``DESIGN.md``, one sub-package per stage:

- :mod:`dynmodel.io` -- datasets on disk (netCDF / Zarr, atomic writes) and media (PyAV);
- :mod:`dynmodel.landmarks` -- landmarks from trackers, imported files or groupwise propagation;
- :mod:`dynmodel.face` -- Procrustes, shape / texture / appearance models, motion space;
- :mod:`dynmodel.alignment` -- weighted derivative DTW, graph-based DTW, time maps, common time base;
- :mod:`dynmodel.dynamics` -- the statistical model of dynamics, typicality, manipulation;
- :mod:`dynmodel.rendering` -- synthesis, retiming, audio warping, stimulus sets;
- :mod:`dynmodel.report` -- figures and HTML reports.
"""

__version__ = "0.1.0"


#: the names of :mod:`dynmodel.api`, importable as ``dynmodel.<name>``. They are listed here (and
#: checked against ``dynmodel.api.__all__`` by a test) so that ``import dynmodel`` stays fast and a
#: submodule import such as ``from . import _dims`` never imports the whole pipeline. The
#: sub-packages are named for what they hold (``alignment``, ``rendering``), the functions for what
#: they do (``align``, ``render``), so no name is both.
_API_NAMES = (
    "load", "save", "save_model", "load_model", "read_landmarks", "track_landmarks", "landmark_groupwise", "interpolate_gaps",
    "fit_face_models", "load_face_models", "project", "align", "transfer_timing", "fit_dynamics",
    "load_dynamics", "save_dynamics", "typicality", "exaggerate", "mean_dynamics", "render",
    "synthesiser", "stimulus_manipulator", "make_stimuli",
)
_SUBPACKAGES = ("io", "landmarks", "face", "alignment", "dynamics", "rendering", "report")

__all__ = [*_API_NAMES, "__version__"]


def __getattr__(name):
    """``dynmodel.align(...)`` etc.: the functions of :mod:`dynmodel.api`, imported on first use."""
    import importlib

    if name in _API_NAMES:
        return getattr(importlib.import_module("dynmodel.api"), name)
    if name in _SUBPACKAGES:
        return importlib.import_module(f"dynmodel.{name}")
    raise AttributeError(f"module 'dynmodel' has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *_API_NAMES, *_SUBPACKAGES})
