"""MediaPipe Face Landmarker on a GRID clip, compared with the shipped MediaPipe landmarks of that clip.

Skipped when the optional ``mediapipe`` package is not installed.
"""

import numpy as np
import pytest

from dynmodel import data, schema
from dynmodel.landmarks import tracker
from tests.landmarks.conftest import DATA

MODEL = DATA / "models" / "face_landmarker.task"


def test_missing_model_file_is_a_clear_error(tmp_path):
    if not tracker.mediapipe_available():
        with pytest.raises(ImportError, match="pip install"):
            tracker.track_video(data.grid_video_path("lbbc2a"), MODEL)
        return
    with pytest.raises(FileNotFoundError, match="face_landmarker.task"):
        tracker.track_video(data.grid_video_path("lbbc2a"), tmp_path / "none.task")


@pytest.mark.skipif(not tracker.mediapipe_available(), reason="the optional mediapipe package is not installed")
def test_tracking_a_grid_clip():
    ds = tracker.track_video(data.grid_video_path("lbbc2a"), MODEL, max_frames=25)
    assert schema.check(ds, "landmarks") == []
    assert ds.attrs["scheme"] == "mediapipe478" and dict(ds.sizes) == {
        "sequence": 1, "frame": 25, "landmark": 478, "axis": 3}
    assert bool(ds["valid"].all())
    # the MediaPipe 0.10.21 face-mesh landmarks of this clip (shared data), first frames, x and y
    shipped = np.load(DATA / "grid_mediapipe478_lbbc2a_25frames.npy")
    err = np.linalg.norm(ds["landmarks"].values[0, :, :, :2] - shipped[..., :2], axis=-1)
    assert np.median(err) < 2.0 and np.percentile(err, 95) < 5.0  # pixels
