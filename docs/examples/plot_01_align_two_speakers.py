"""
Align two speakers and look at their time map
=============================================

Two GRID speakers say sentences of the same six-word grammar at their own pace. We project
their landmarks into the shared motion space, align them with weighted derivative DTW (the
paper's eq. 4 with the automatic weights of eqs. 5–10) and turn the warping path into a strictly
increasing *time map*: for every frame of one clip, the (fractional) time in the other clip that
corresponds to it.
"""

# %%
# Landmarks to face space
# -----------------------
# The bundled dlib landmarks of the eleven clips; one missed detection is filled by linear
# interpolation (the fill is recorded in the dataset's attrs).
import matplotlib.pyplot as plt
import numpy as np

import dynmodel as dm
from dynmodel import alignment
from dynmodel.landmarks.formats import load_grid_landmarks

landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
models = dm.fit_face_models(landmarks, progress=False)
trajectories = dm.project(models, landmarks, space="motion")
print(trajectories)

# %%
# One pair, by hand
# -----------------
# :func:`dynmodel.alignment.dtw` takes two plain arrays (frames × features). With
# ``weights="auto"`` it estimates how much the first and second derivatives count.
a, b = "lbbc2a", "swiz3n"
x = trajectories["trajectory"].sel(sequence=a).dropna("frame", how="all").values
y = trajectories["trajectory"].sel(sequence=b).dropna("frame", how="all").values
result = alignment.dtw(x, y, weights="auto", step_pattern="symmetric1", names=(a, b))
print(result)

# %%
# The warping path and the time map
# ---------------------------------
# The path is many-to-one (flat runs would freeze a face); the time map is the monotone
# spline through it: for every frame of ``b`` (the reference, the path's second column), the
# fractional frame of ``a`` that corresponds to it.
from dynmodel.alignment import timemap

raw = timemap.raw_time_map(result.path, reference_axis=1)
time_map = timemap.time_map_from_path(result.path, reference_axis=1)
fig, ax = plt.subplots(figsize=(5, 4))
ax.plot(result.path[:, 1], result.path[:, 0], ".", ms=3, color="0.6", label="warping path")
ax.plot(np.arange(len(time_map)), time_map, color="C3", label="time map (monotone spline)")
ax.plot([0, len(y) - 1], [0, len(x) - 1], ":", color="k", label="linear stretching")
ax.set(xlabel=f"frame of {b} (reference)", ylabel=f"frame of {a}", title=f"{a} against {b}")
ax.legend(frameon=False)
print(f"frames the raw path freezes: {timemap.frozen_fraction(raw):.0%}; "
      f"the time map: {timemap.frozen_fraction(time_map):.0%}")
