"""
Eleven speakers on one common time base
=======================================

:func:`dynmodel.align` aligns every pair of sequences, builds the graph whose edges are the
pairwise costs and takes shortest paths from a reference (the graph's medoid by default) to
every sequence: the paper's graph-based DTW. Each sequence gets a time map onto the reference's
frames, and the path it took through the graph is stored ("lrwp9a → brbk7n").
"""

import dynmodel as dm
from dynmodel.landmarks.formats import load_grid_landmarks
from dynmodel.report.figures.timebase import graph_paths_figure, mode_before_after_figure, time_maps_figure

landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
models = dm.fit_face_models(landmarks, progress=False)
trajectories = dm.project(models, landmarks, space="motion")
aligned = dm.align(trajectories)
print("reference:", aligned.attrs["reference"])
print("\n".join(str(p) for p in aligned["path"].values[:4]))

# %%
# The graph and the paths taken
fig_graph = graph_paths_figure(aligned)

# %%
# Every time map: frames of each clip against the reference's frames
fig_maps = time_maps_figure(aligned)

# %%
# The first motion mode before and after alignment: after it, the speakers' movements line up
fig_mode = mode_before_after_figure(trajectories, aligned, mode=1)
