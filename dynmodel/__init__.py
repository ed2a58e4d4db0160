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
