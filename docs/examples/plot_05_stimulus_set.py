"""
Build a stimulus set for a perceptual study
===========================================

A *plan* says which sequences to manipulate, how, and at which levels; :func:`dynmodel.make_stimuli`
renders every stimulus, writes a manifest (with the checksum of every file) and one
counterbalanced presentation order per participant (PsychoPy conditions files). The same plan
can be written as a TOML file and given to ``dynmodel stimuli plan.toml``.
"""

import tempfile
from pathlib import Path

import dynmodel as dm
from dynmodel.landmarks.formats import load_grid_landmarks

landmarks = dm.interpolate_gaps(load_grid_landmarks(names=["lbbc2a", "swiz3n", "brbk7n", "pwij3p", "sbia1a", "lrwp9a"]),
                                max_gap=2)
models = dm.fit_face_models(landmarks, progress=False)
trajectories = dm.project(models, landmarks, space="motion")
aligned = dm.align(trajectories)
dynamics = dm.fit_dynamics(aligned)

plan = {
    "name": "timing study", "participants": 4, "seed": 1, "design": "balanced_latin",
    "stimulus": [
        {"sequences": ["lbbc2a"], "manipulation": "exaggerate", "levels": [0.5, 1.0, 1.5],
         "part": "timing"},
        {"sequences": ["lbbc2a"], "manipulation": "transfer", "timing_from": "swiz3n"},
    ],
}
manipulator = dm.stimulus_manipulator(aligned, model=dynamics.model, trajectories=trajectories)
folder = Path(tempfile.mkdtemp()) / "set"
stimulus_set = dm.make_stimuli(plan, manipulator, folder, models=models, progress=False)

# %%
# The manifest: one row per stimulus
stimulus_set.manifest.drop(columns=[c for c in stimulus_set.manifest.columns if "sha256" in c])

# %%
# What the set folder holds
for path in sorted(folder.rglob("*")):
    if path.is_file():
        print(path.relative_to(folder))
