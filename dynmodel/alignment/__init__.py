"""dynmodel.alignment: bring sequences onto a common time base (the engine behind ``dm.align``).

The engine: classic DTW, derivative DTW and weighted derivative DTW ("wddtw", the paper's eq. 4,
with the automatic weights of eqs. 5-10) over numba kernels, on numpy arrays
(:func:`dtw`, :func:`pairwise_costs`, :func:`pairwise_alignments`) and on labelled trajectories
datasets (:func:`align_trajectories`, :func:`pairwise_cost_matrix`); all pairs on a dask
cluster, with the same results (:func:`pairwise_costs_distributed`,
:func:`alignment_graph_distributed`, :mod:`.distributed`; dask is imported only when called). The graph-based alignment,
time maps and the common time base (:mod:`.graph`, :mod:`.timemap`, :mod:`.common`, the
alignment features and audio MFCCs (:mod:`.features`, :mod:`.audio`), word timing of real speech
(:mod:`.word_timing`),
:mod:`.synthetic`) are reachable from here too, imported when first used.

Examples
--------
>>> import numpy as np
>>> from dynmodel import alignment
>>> res = alignment.dtw(np.sin(np.linspace(0, 6, 40)), np.sin(np.linspace(0, 6, 50) ** 1.1), weights="auto")
>>> res.path.shape[1], res.weights[0]
(2, 1.0)
"""

from importlib import import_module

from .derivatives import derivative
from .distributed import alignment_graph_distributed, pairwise_costs_distributed
from .dtw import DTWResult, dtw
from .labelled import align_trajectories, alignment_dataset, pairwise_cost_matrix
from .pairwise import pairwise_alignments, pairwise_costs
from .weights import automatic_weights

_ENGINE = [
    "dtw",
    "DTWResult",
    "derivative",
    "automatic_weights",
    "pairwise_costs",
    "pairwise_alignments",
    "align_trajectories",
    "pairwise_cost_matrix",
    "alignment_dataset",
    "pairwise_costs_distributed",
    "alignment_graph_distributed",
]
_LAZY_MODULES = ("common", "graph", "consensus", "sparse", "blockwise", "timemap", "synthetic", "features", "audio",
                 "word_timing")


def _lazy_names() -> dict[str, str]:
    names = {}
    for module in _LAZY_MODULES:
        try:
            public = import_module(f"{__name__}.{module}").__all__
        except (ImportError, AttributeError):  # pragma: no cover - a module not there yet
            continue
        names.update({name: module for name in public})
    return names


def __getattr__(name: str):
    # the public names of the later alignment modules, imported on first use (no import cost
    # and no import-time coupling for users of the engine alone)
    module = _lazy_names().get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)


def __dir__():
    return sorted(set(globals()) | set(_lazy_names()))


__all__ = _ENGINE
