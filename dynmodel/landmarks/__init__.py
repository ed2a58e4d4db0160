"""dynmodel.landmarks: facial landmarks in, as a ``landmarks`` dataset.

- :mod:`~dynmodel.landmarks.formats`: dlib/MediaPipe arrays (``.npz``/``.npy``), OpenFace 2.x CSV,
  the bundled GRID landmarks, the paper's 68-to-49 mapping, explicit gap interpolation.
- :mod:`~dynmodel.landmarks.tracker`: MediaPipe Face Landmarker on a video (optional extra).
- :mod:`~dynmodel.landmarks.schemes`, :mod:`~dynmodel.landmarks.mediapipe_regions`: point names
  and facial regions of each scheme.
"""

from .formats import (interpolate_gaps, load_grid_landmarks, read_landmark_arrays, read_openface_csv,
                      scheme_for_points, to_paper49)
from .schemes import DLIB68_TO_PAPER49, known_schemes, scheme
from .tracker import mediapipe_available, track_video

__all__ = [
    "read_landmark_arrays",
    "read_openface_csv",
    "load_grid_landmarks",
    "to_paper49",
    "interpolate_gaps",
    "scheme_for_points",
    "track_video",
    "mediapipe_available",
    "scheme",
    "known_schemes",
    "DLIB68_TO_PAPER49",
]
