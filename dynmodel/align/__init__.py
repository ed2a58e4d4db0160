"""dynmodel.align: bring sequences onto a common time base.

The engine: classic DTW, derivative DTW and weighted derivative DTW ("wddtw", the paper's eq. 4,
with the automatic weights of eqs. 5-10) over numba kernels, on numpy arrays
(:func:`dtw`, :func:`pairwise_costs`, :func:`pairwise_alignments`) and on labelled trajectories
datasets (:func:`align_trajectories`, :func:`pairwise_cost_matrix`).
"""

from .derivatives import derivative
from .dtw import DTWResult, dtw
from .labelled import align_trajectories, alignment_dataset, pairwise_cost_matrix
from .pairwise import pairwise_alignments, pairwise_costs
from .weights import automatic_weights

__all__ = [
    "dtw",
    "DTWResult",
    "derivative",
    "automatic_weights",
    "pairwise_costs",
    "pairwise_alignments",
    "align_trajectories",
    "pairwise_cost_matrix",
    "alignment_dataset",
]
