"""Automatic landmarks: MediaPipe's Face Landmarker run on every frame of a video (optional extra).

Needs the ``mediapipe`` package (``pip install dynmodel[mediapipe]``) and the Face Landmarker model
file (``face_landmarker.task``, from MediaPipe's model page), given by path: nothing is
downloaded. The 478 points (468 mesh points and 10 iris points) come back in pixels of the video,
with ``z`` in the same units as ``x`` (MediaPipe's ``z`` times the frame width); a frame where no
face is found is NaN and invalid.

Examples
--------
>>> from dynmodel.landmarks import tracker
>>> tracker.mediapipe_available() in (True, False)
True
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr

from ..datasets import landmarks_dataset
from ..io import media

__all__ = ["track_video", "mediapipe_available"]


def mediapipe_available() -> bool:
    """True if the optional ``mediapipe`` package can be imported.

    Returns
    -------
    bool
        Whether :func:`track_video` can run.

    Examples
    --------
    >>> isinstance(mediapipe_available(), bool)
    True
    """
    try:
        import mediapipe  # noqa: F401
        from mediapipe.tasks.python import vision  # noqa: F401
    except Exception:  # ImportError, or a broken install raising something else
        return False
    return True


def track_video(
    video: str | os.PathLike,
    model_path: str | os.PathLike,
    name: str | None = None,
    speaker: str | None = None,
    min_detection_confidence: float = 0.5,
    min_tracking_confidence: float = 0.5,
    max_frames: int | None = None,
) -> xr.Dataset:
    """Track 478 MediaPipe landmarks through a video: a ``mediapipe478`` landmarks dataset.

    Parameters
    ----------
    video : path-like
        Any video PyAV reads.
    model_path : path-like
        The Face Landmarker model bundle (``face_landmarker.task``).
    name, speaker : str, optional
        Sequence name (default the file's stem) and speaker (default the name).
    min_detection_confidence, min_tracking_confidence : float
        MediaPipe's thresholds (0-1).
    max_frames : int, optional
        Track only the first frames.

    Returns
    -------
    xarray.Dataset
        A ``mediapipe478`` landmarks dataset of one sequence, in pixels; frames without a face are
        NaN and invalid.

    Raises
    ------
    ImportError
        If ``mediapipe`` is not installed (the message says how to install it).
    FileNotFoundError
        If the video or the model file does not exist.

    Examples
    --------
    Without ``mediapipe`` the error says how to install it; with it, a missing file is named:

    >>> try:
    ...     track_video("no_such.mp4", model_path="no_such_model.task")
    ... except (ImportError, FileNotFoundError) as error:
    ...     print("mediapipe" in str(error) or "no_such" in str(error))
    True

    With the model bundle downloaded from MediaPipe::

        landmarks = track_video("speaker.mp4", model_path="face_landmarker.task")
    """
    if not mediapipe_available():
        raise ImportError("track_video needs the optional 'mediapipe' package: pip install 'dynmodel[mediapipe]' "
                          "(or pip install mediapipe).")
    import mediapipe as mp
    from mediapipe.tasks import python as mp_python
    from mediapipe.tasks.python import vision

    video, model_path = Path(video), Path(model_path)
    if not model_path.exists():
        raise FileNotFoundError(f"No such Face Landmarker model: {str(model_path)!r} (download face_landmarker.task "
                                "from MediaPipe's model page and pass its path).")
    for what, value in (("min_detection_confidence", min_detection_confidence),
                        ("min_tracking_confidence", min_tracking_confidence)):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"Invalid value for {what!r}: a probability in [0, 1], got {value!r}.")
    info = media.probe(video)
    fps = info.fps or 25.0
    options = vision.FaceLandmarkerOptions(
        base_options=mp_python.BaseOptions(model_asset_path=str(model_path)),
        running_mode=vision.RunningMode.VIDEO,
        num_faces=1,
        min_face_detection_confidence=min_detection_confidence,
        min_tracking_confidence=min_tracking_confidence,
    )
    points = []
    with vision.FaceLandmarker.create_from_options(options) as landmarker:
        for index, (_, frame) in enumerate(media.iter_frames(video)):
            if max_frames is not None and index >= max_frames:
                break
            h, w = frame.shape[:2]
            image = mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(frame))
            result = landmarker.detect_for_video(image, int(round(index * 1000.0 / fps)))
            if result.face_landmarks:
                face = result.face_landmarks[0]
                points.append(np.array([[p.x * w, p.y * h, p.z * w] for p in face], dtype=np.float64))
            else:
                points.append(np.full((478, 3), np.nan))
    if not points:
        raise media.MediaError(f"{str(video)!r} has no decodable frames.")
    arr = np.stack(points)
    if arr.shape[1] != 478:  # pragma: no cover - a model without the iris points
        raise ValueError(f"the Face Landmarker model gave {arr.shape[1]} points, expected 478 (a model with irises).")
    name = name or video.stem
    return landmarks_dataset({name: arr}, fps=fps, scheme="mediapipe478", speakers=[speaker or name],
                             sources=[str(video)],
                             attrs={"tracker": f"MediaPipe Face Landmarker (mediapipe {mp.__version__})",
                                    "tracker_model": model_path.name})
