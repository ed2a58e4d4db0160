"""
Flag atypical speakers
======================

The statistical model of dynamics (:func:`dynmodel.fit_dynamics`) holds the timing of every
sequence (the log rate of its time map) and its amplitude on the common time base. Each
speaker's *typicality* is judged leave-one-out: a model fitted without that speaker predicts
how far a typical speaker lies from the mean, and the p-value says how unusual this one is.
p-values are corrected for testing every speaker (Holm).
"""

import dynmodel as dm
from dynmodel.landmarks.formats import load_grid_landmarks

landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
models = dm.fit_face_models(landmarks, progress=False)
trajectories = dm.project(models, landmarks, space="motion")
aligned = dm.align(trajectories)
dynamics = dm.fit_dynamics(aligned)
print(dynamics.typicality.summary())

# %%
# The table behind the summary, for your own analysis
table = dynamics.typicality.to_dataframe()
table.head()

# %%
# The mean dynamics (black) and the first modes of timing and amplitude at ±2 SD, with every
# speaker's typicality. Timing and amplitude are modelled separately here, to show each part.
from dynmodel.dynamics import DynamicsModel
from dynmodel.report.figures.dynamics import dynamics_figure

timing = DynamicsModel(part="timing").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
amplitude = DynamicsModel(part="amplitude").fit(aligned).mode_curves(sd=(-2.0, 0.0, 2.0))
fig = dynamics_figure(timing, amplitude, table, fps=float(aligned.attrs["fps"]),
                aligned_time_maps=aligned["time_map"])
