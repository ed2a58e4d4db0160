"""dynmodel: measure, model and manipulate the timing of facial movement.

The package follows the pipeline of ``DESIGN.md``, one sub-package per stage:

- :mod:`dynmodel.io` -- datasets on disk (netCDF / Zarr, atomic writes) and media (PyAV);
- :mod:`dynmodel.landmarks` -- landmarks from trackers, imported files or groupwise propagation;
- :mod:`dynmodel.face` -- Procrustes, shape / texture / appearance models, motion space;
- :mod:`dynmodel.align` -- derivative-weighted DTW, graph-based DTW, time maps, common time base;
- :mod:`dynmodel.dynamics` -- the statistical model of dynamics, typicality, manipulation;
- :mod:`dynmodel.render` -- synthesis, retiming, audio warping, stimulus sets;
- :mod:`dynmodel.report` -- figures and HTML reports.
"""

__version__ = "0.1.0"


#: the names of dynmodel.api, importable as dynmodel.<name> (kept here so that a submodule
#: import such as ``from . import _dims`` never triggers the import of the whole pipeline)
_API_NAMES = frozenset({
    "load", "save", "read_landmarks", "track_landmarks", "landmark_groupwise", "interpolate_gaps",
    "fit_face_models", "load_face_models", "project", "align", "transfer_timing", "fit_dynamics",
    "load_dynamics", "save_dynamics", "typicality", "exaggerate", "mean_dynamics", "render",
    "synthesiser", "stimulus_manipulator", "make_stimuli",
})


def __getattr__(name):
    """``dynmodel.align(...)`` etc.: the functions of :mod:`dynmodel.api`, imported on first use
    so that ``import dynmodel`` stays fast."""
    import importlib

    if name.startswith("_") or name not in _API_NAMES:
        raise AttributeError(name)
    api = importlib.import_module("dynmodel.api")
    if name in api.__all__:
        return getattr(api, name)
    raise AttributeError(f"module 'dynmodel' has no attribute {name!r}")
