"""
Exaggerate one speaker's dynamics and render the stimulus
=========================================================

``mean + α·(x − mean)``: α = 1 is the speaker as recorded, α = 0 the group's mean dynamics,
α > 1 exaggerates and α < 1 reduces. Timing is modelled as log rates, so exaggerated timing is
still monotone (a clip can get faster or slower but never runs backwards). The stimulus is
rendered as an MP4 with the speech time-warped by the same time map, so sound and mouth stay
in sync.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import dynmodel as dm
from dynmodel.io.media import read_video
from dynmodel.landmarks.formats import load_grid_landmarks

landmarks = dm.interpolate_gaps(load_grid_landmarks(), max_gap=2)
models = dm.fit_face_models(landmarks, progress=False)
trajectories = dm.project(models, landmarks, space="motion")
aligned = dm.align(trajectories)
dynamics = dm.fit_dynamics(aligned)

# %%
# Exaggerate the timing of one speaker by 1.5 and render it
speaker = "lbbc2a"
faster = dm.exaggerate(dynamics.model, aligned, speaker, alpha=1.5, part="timing",
                       trajectories=trajectories)
print(faster)
folder = Path(tempfile.mkdtemp())
rendered = dm.render(faster, folder, models=models)
print(rendered)

# %%
# The source and the stimulus, frame by frame
# -------------------------------------------
# Every 10th frame of each, cropped to the mouth region of the source's landmarks. The stimulus
# is longer (slower speech); its mouth reaches the same shapes, later.
from dynmodel.data import grid_video_path

source = read_video(grid_video_path(speaker)).frames
stimulus = read_video(next(iter(rendered.values()))["video"]).frames
points = landmarks["landmarks"].sel(sequence=speaker).values
x0, y0 = np.nanmin(points[:, 48:68], axis=(0, 1)).astype(int) - 25
x1, y1 = np.nanmax(points[:, 48:68], axis=(0, 1)).astype(int) + 25
rows = {"source": source, "α = 1.5 (timing)": stimulus}
n = max(len(v) for v in rows.values()) // 10 + 1
fig, axes = plt.subplots(2, n, figsize=(1.1 * n, 2.6))
for r, (label, frames) in enumerate(rows.items()):
    for c in range(n):
        ax = axes[r, c]
        ax.axis("off")
        if 10 * c < len(frames):
            ax.imshow(frames[10 * c][y0:y1, x0:x1])
            ax.set_title(f"{10 * c}", fontsize=7)
    axes[r, 0].text(-0.1, 0.5, label, transform=axes[r, 0].transAxes, ha="right", va="center", fontsize=8)
fig.suptitle(f"{speaker}: frames 0, 10, 20, ... of the source and of the stimulus", fontsize=9)
