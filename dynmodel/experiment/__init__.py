"""Experiments: a stimulus set as a study that participants take (a jsPsych folder for the web).

See :func:`dynmodel.experiment.write_experiment` and ``dynmodel experiment --help``.
"""

from .online import read_stimulus_set, write_experiment

__all__ = ["write_experiment", "read_stimulus_set"]
