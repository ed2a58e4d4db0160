"""Semi-automatic landmarking by groupwise registration (the paper's section IV.A).

Landmark one image — the sequence's mean image after groupwise registration
(:mod:`dynmodel.landmarks.registration`) — and map those points to every frame through the
deformation maps: a point ``p`` of the mean image lands at ``p + u_n(p)`` in frame ``n``, with
``u_n`` sampled by bilinear interpolation. Frames where the registration is unreliable (blinks
and mouth openings are not diffeomorphic) are flagged; a person corrects them in a ``.pts`` or
CSV file (:mod:`dynmodel.landmarks.corrections`) and the corrections are merged on the next run.

Flagging rule (documented, and stored in the dataset's ``flag_rule`` attribute):

- *residual*: the RMS grey-level difference between the frame warped into mean space and the
  mean, over the face box (the mean landmarks' bounding box grown by ``margin`` of its size on
  every side). A frame is flagged when its residual exceeds ``median + k · 1.4826 · MAD`` over
  the sequence (``k = 3`` by default; 1.4826·MAD estimates the standard deviation of normal
  data, robust to the outlying frames themselves);
- *fold*: the Jacobian determinant of the deformation is ``<= 0`` somewhere in the face box
  (the map folds over itself, so it cannot be a diffeomorphism).

Examples
--------
>>> import numpy as np
>>> from dynmodel.landmarks import groupwise
>>> displacement = np.zeros((3, 20, 30, 2)); displacement[1, ..., 0] = 2.0  # frame 1 moved right
>>> groupwise.propagate_landmarks(displacement, np.array([[10.0, 5.0]]))[:, 0].tolist()
[[10.0, 5.0], [12.0, 5.0], [10.0, 5.0]]
>>> groupwise.robust_threshold(np.array([1.0, 1.1, 0.9, 1.0, 5.0]), k=3.0) < 5.0
True
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from .. import _dims as D
from .._validation import check_option
from ..datasets import landmarks_dataset
from ..io import media, store
from ..io.store import atomic_path
from . import corrections as corr
from .registration import ROW, COLUMN, jacobian_determinant, register_groupwise, _sample, _grid, _gray
from .schemes import scheme as named_scheme

__all__ = [
    "landmark_video",
    "register_video",
    "save_mean_image",
    "propagate_landmarks",
    "landmarks_to_mean_space",
    "flag_frames",
    "robust_threshold",
    "face_box",
    "track_lucas_kanade",
    "propagate_from_anchors",
    "METHODS",
]

METHODS = ("groupwise", "lucas-kanade")


def _bilinear(field: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``field`` (height, width, C) at fractional points ``xy`` (L, 2); points must be inside."""
    h, w = field.shape[:2]
    x = np.clip(xy[:, 0], 0, w - 1)
    y = np.clip(xy[:, 1], 0, h - 1)
    x0 = np.minimum(np.floor(x).astype(int), w - 2) if w > 1 else np.zeros(len(x), int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2) if h > 1 else np.zeros(len(y), int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    f = field.astype(np.float64)
    return ((1 - fy) * ((1 - fx) * f[y0, x0] + fx * f[y0, x0 + 1])
            + fy * ((1 - fx) * f[y0 + 1, x0] + fx * f[y0 + 1, x0 + 1]))


def _check_landmarks_inside(points, shape, name) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise ValueError(f"Invalid value for {name!r}: expected a (landmark, 2) array of x, y, got shape {points.shape}.")
    if not np.isfinite(points).all():
        raise ValueError(f"Invalid value for {name!r}: NaN or infinite coordinates.")
    h, w = shape
    outside = np.flatnonzero((points[:, 0] < 0) | (points[:, 0] > w - 1) | (points[:, 1] < 0) | (points[:, 1] > h - 1))
    if outside.size:
        raise ValueError(
            f"Invalid value for {name!r}: landmark(s) {outside.tolist()} lie outside the "
            f"{w}x{h} image (allowed x in [0, {w - 1}], y in [0, {h - 1}]), e.g. "
            f"{points[outside[0]].tolist()}."
        )
    return points


def _displacement_array(displacement) -> np.ndarray:
    if isinstance(displacement, xr.Dataset):
        displacement = displacement["displacement"]
    if isinstance(displacement, xr.DataArray):
        displacement = displacement.transpose(D.FRAME, ROW, COLUMN, D.AXIS).values
    displacement = np.asarray(displacement)
    if displacement.ndim != 4 or displacement.shape[-1] != 2:
        raise ValueError(
            f"Invalid value for 'displacement': expected (frame, y, x, 2), got shape {displacement.shape}."
        )
    return displacement


def propagate_landmarks(displacement, mean_landmarks: np.ndarray) -> np.ndarray:
    """Map landmarks of the mean image to every frame: ``p + u_n(p)`` (bilinear in ``u_n``).

    Parameters
    ----------
    displacement : ndarray (frame, y, x, 2), or a deformations dataset / its ``displacement``
    mean_landmarks : ndarray (landmark, 2)
        x, y in mean-image pixels; every point must lie inside the image.

    Returns
    -------
    ndarray (frame, landmark, 2)
    """
    disp = _displacement_array(displacement)
    points = _check_landmarks_inside(mean_landmarks, disp.shape[1:3], "mean_landmarks")
    return np.stack([points + _bilinear(d, points) for d in disp])


def landmarks_to_mean_space(displacement_of_frame: np.ndarray, frame_landmarks: np.ndarray,
                            n_iterations: int = 50) -> np.ndarray:
    """Inverse of :func:`propagate_landmarks` for one frame: ``p`` with ``p + u(p) = q``.

    Solved by the fixed-point iteration ``p = q - u(p)``. Used to place the mean image's
    landmarks from one annotated (or tracked) frame.
    """
    disp = np.asarray(displacement_of_frame)
    q = _check_landmarks_inside(frame_landmarks, disp.shape[:2], "frame_landmarks")
    p = q.copy()
    for _ in range(n_iterations):
        p = q - _bilinear(disp, p)
    return p


def robust_threshold(values: np.ndarray, k: float = 3.0) -> float:
    """``median + k · 1.4826 · MAD`` of the finite ``values``."""
    values = np.asarray(values, dtype=np.float64)
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise ValueError("Invalid value for 'values': no finite values.")
    med = np.median(values)
    return float(med + k * 1.4826 * np.median(np.abs(values - med)))


def face_box(points: np.ndarray, shape, margin: float = 0.15) -> np.ndarray:
    """Boolean mask of the landmarks' bounding box grown by ``margin`` of its size each side."""
    points = np.asarray(points, dtype=np.float64)
    h, w = shape
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = (hi - lo) * margin
    x0, y0 = np.floor(np.maximum(lo - pad, 0)).astype(int)
    x1, y1 = np.ceil(np.minimum(hi + pad, [w - 1, h - 1])).astype(int)
    mask = np.zeros((h, w), bool)
    mask[y0 : y1 + 1, x0 : x1 + 1] = True
    return mask


def flag_frames(registration: xr.Dataset, frames: np.ndarray, mean_landmarks: np.ndarray | None = None,
                k: float = 3.0, margin: float = 0.15) -> xr.Dataset:
    """Recompute residual and folds over the face box and flag unreliable frames.

    Parameters
    ----------
    registration : xarray.Dataset
        From :func:`dynmodel.landmarks.registration.register_groupwise`.
    frames : ndarray (frame, height, width[, 3])
        The frames that were registered.
    mean_landmarks : ndarray (landmark, 2), optional
        Defines the face box; the whole image when not given.
    k : float
        Threshold in robust standard deviations above the median residual.
    margin : float
        Growth of the landmarks' bounding box, as a fraction of its size.

    Returns
    -------
    xarray.Dataset
        A copy with ``residual``, ``min_jacobian`` (over the face box), ``fold`` and ``flagged``
        replaced, and the rule in the ``flag_rule`` and ``residual_threshold`` attributes.
    """
    disp = _displacement_array(registration)
    shape = disp.shape[1:3]
    mask = face_box(mean_landmarks, shape, margin) if mean_landmarks is not None else np.ones(shape, bool)
    gray = _gray(np.asarray(frames, dtype=np.float32))
    grid = _grid(shape)
    warped = np.stack([_sample(g, d, grid, cubic=True) for g, d in zip(gray, disp)])
    mean = warped.mean(axis=0)
    residual = np.sqrt(((warped - mean)[:, mask].astype(np.float64) ** 2).mean(axis=1))
    min_jac = np.array([jacobian_determinant(d)[mask].min() for d in disp])
    threshold = robust_threshold(residual, k)
    fold = min_jac <= 0
    out = registration.copy()
    out["residual"] = (D.FRAME, residual)
    out["min_jacobian"] = (D.FRAME, min_jac)
    out["fold"] = (D.FRAME, fold)
    out["flagged"] = (D.FRAME, (residual > threshold) | fold)
    out["residual"].attrs["units"] = "grey levels (0-255), RMS over the face box"
    out.attrs.update(
        residual_threshold=threshold,
        flag_rule=(f"residual > median + {k}*1.4826*MAD (= {threshold:.3f}) over the face box "
                   f"(landmarks' box + {margin:.0%} each side), or Jacobian determinant <= 0 there"),
    )
    return out


def track_lucas_kanade(frames: np.ndarray, first_landmarks: np.ndarray, window: int = 21,
                       levels: int = 3) -> np.ndarray:
    """Frame-to-frame tracking baseline: pyramidal Lucas-Kanade from the first frame.

    A point that LK loses (status 0) keeps its previous position.

    Returns
    -------
    ndarray (frame, landmark, 2)
    """
    frames = np.asarray(frames)
    gray = np.clip(np.rint(_gray(frames.astype(np.float32))), 0, 255).astype(np.uint8)
    pts = _check_landmarks_inside(first_landmarks, gray.shape[1:3], "first_landmarks").astype(np.float32)
    out = [pts.astype(np.float64)]
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    for prev, nxt in zip(gray[:-1], gray[1:]):
        new, status, _ = cv2.calcOpticalFlowPyrLK(prev, nxt, pts.reshape(-1, 1, 2), None,
                                                  winSize=(window, window), maxLevel=levels, criteria=criteria)
        new = new.reshape(-1, 2)
        lost = status.reshape(-1) == 0
        new[lost] = pts[lost]
        pts = new
        out.append(pts.astype(np.float64))
    return np.stack(out)


def propagate_from_anchors(frames: np.ndarray, landmarks: np.ndarray, anchors, targets, radius: int = 3,
                           flow: str = "dis") -> np.ndarray:
    """Re-landmark ``targets`` by registering them, frame to frame, from nearby corrected frames.

    A flagged frame is one where registration to the mean failed (the mouth opened, an eye
    closed); its neighbour that a person corrected shows the same face a frame or two away, a
    change small enough for a direct registration. From each anchor within ``radius`` frames,
    the anchor's landmarks are carried to the target through the dense registrations of
    consecutive frames (``q -> q + f(q)``, ``f`` from frame ``a`` to ``a ± 1``); with an anchor
    on each side, the two are blended linearly in time.

    Parameters
    ----------
    frames : ndarray (frame, height, width[, 3])
    landmarks : ndarray (frame, landmark, 2)
        Current landmarks; those of the anchors are the starting points.
    anchors, targets : sequences of int
        Corrected frames, and the frames to re-landmark (targets without an anchor within
        ``radius`` are left as they are).
    radius : int
    flow : str
        Dense registration (see :data:`dynmodel.landmarks.registration.FLOW_METHODS`).

    Returns
    -------
    ndarray (frame, landmark, 2)
        A copy of ``landmarks`` with the targets replaced.
    """
    from .registration import _flow_engine

    out = np.array(landmarks, dtype=np.float64, copy=True)
    anchors = np.array(sorted(int(a) for a in anchors), dtype=int)
    if anchors.size == 0:
        return out
    gray = np.clip(np.rint(_gray(np.asarray(frames, dtype=np.float32))), 0, 255).astype(np.uint8)
    calc = _flow_engine(flow)
    cache: dict[tuple[int, int], np.ndarray] = {}

    def carry(points, start, stop):
        step = 1 if stop > start else -1
        for a in range(start, stop, step):
            key = (a, a + step)
            if key not in cache:
                cache[key] = cv2.GaussianBlur(calc(gray[a], gray[a + step]), (0, 0), 1.0)
            f = cache[key]
            h, w = f.shape[:2]
            inside = np.clip(points, 0, [w - 1, h - 1])
            points = points + _bilinear(f, inside)
        return points

    for t in sorted(int(t) for t in targets):
        if t in anchors:
            continue
        left = anchors[(anchors < t) & (anchors >= t - radius)]
        right = anchors[(anchors > t) & (anchors <= t + radius)]
        guesses, weights = [], []
        if left.size:
            c = int(left.max())
            guesses.append(carry(out[c].copy(), c, t))
            weights.append((right.min() - t) if right.size else 1.0)
        if right.size:
            c = int(right.min())
            guesses.append(carry(out[c].copy(), c, t))
            weights.append((t - left.max()) if left.size else 1.0)
        if guesses:
            out[t] = np.average(np.stack(guesses), axis=0, weights=np.asarray(weights, float))
    return out


def _scheme_for(n_points: int, scheme: str | None):
    if scheme is None:
        scheme = {68: "dlib68", 49: "paper49", 478: "mediapipe478"}.get(n_points)
    if scheme is not None:
        try:
            names, regions = named_scheme(scheme)
        except ImportError:  # a scheme whose region table is not installed
            names, regions = None, None
        if names is not None:
            if len(names) != n_points:
                raise ValueError(
                    f"Invalid value for 'scheme': {scheme!r} has {len(names)} points, the landmarks have {n_points}."
                )
            return scheme, names, regions
    return scheme or f"custom{n_points}", [f"point_{i}" for i in range(n_points)], ["unknown"] * n_points


def _track_mean_image(mean_image: np.ndarray, tracker_model) -> np.ndarray:
    """MediaPipe Face Landmarker (issue 4's :mod:`~dynmodel.landmarks.tracker`) on the mean image."""
    import tempfile

    from . import tracker

    if tracker_model is None:
        raise ValueError(
            "Invalid value for 'mean_landmarks': None runs the automatic tracker on the mean image, "
            "which needs 'tracker_model' (the path of MediaPipe's face_landmarker.task); or landmark "
            "the mean image (register_video, then save_mean_image) and give the .pts or CSV file."
        )
    image = np.clip(np.rint(mean_image), 0, 255).astype(np.uint8)
    if image.shape[-1] == 1:
        image = np.repeat(image, 3, axis=-1)
    with tempfile.TemporaryDirectory() as folder:  # the tracker reads videos: a two-frame one
        path = media.write_video(Path(folder) / "mean.mp4", np.stack([image, image]), fps=25.0, crf=12)
        ds = tracker.track_video(path, tracker_model, max_frames=1)
    points = ds["landmarks"].values[0, 0, :, :2]
    if not np.isfinite(points).all():
        raise ValueError("the automatic tracker found no face in the mean image; give 'mean_landmarks'.")
    return points


def _mean_landmarks_from(mean_landmarks, mean_image, tracker_model):
    if mean_landmarks is None:
        return _track_mean_image(mean_image, tracker_model), "MediaPipe Face Landmarker on the mean image"
    if isinstance(mean_landmarks, str | os.PathLike):
        return corr.read_landmarks_file(mean_landmarks), str(mean_landmarks)
    return np.asarray(mean_landmarks, dtype=np.float64), "array"


def _read_video(video_path: Path, max_frames: int | None):
    """The frames of a video to register; at least two."""
    video = media.read_video(video_path, max_frames=max_frames)
    if len(video) < 2:
        raise ValueError(
            f"Invalid value for 'video_path': {str(video_path)!r} has {len(video)} frame; "
            "groupwise registration needs at least 2."
        )
    return video


def register_video(video_path: str | os.PathLike, n_iterations: int = 8, flow: str = "dis",
                   progress: bool = True, max_frames: int | None = None) -> xr.Dataset:
    """Groupwise registration of the frames of a video (step 1 of :func:`landmark_video`).

    Returns the ``deformations`` dataset of
    :func:`~dynmodel.landmarks.registration.register_groupwise`, with the video's path in the
    ``source`` attribute. Save it (``store.save_dataset(ds, path, kind="deformations")``) and
    pass it back as ``registration`` so that later runs skip the registration.
    """
    video_path = Path(video_path)
    video = _read_video(video_path, max_frames)
    ds = register_groupwise(video.frames, n_iterations=n_iterations, flow=flow, fps=video.fps, progress=progress)
    ds.attrs["source"] = str(video_path)
    return ds


def save_mean_image(registration: xr.Dataset, path: str | os.PathLike, iteration: int | None = None) -> Path:
    """Write the mean image (by default the sharpest iteration's) as a PNG to landmark by hand.

    Its pixels are the mean-space grid of the deformation maps: landmarks placed on this image
    (x to the right, y down, origin at the centre of the top-left pixel) are what
    ``mean_landmarks`` expects.
    """
    if iteration is None:
        iteration = int(np.argmax(registration["sharpness"].values))
    image = np.clip(np.rint(registration["mean_image"].values[iteration]), 0, 255).astype(np.uint8)
    image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if image.shape[-1] == 3 else image[..., 0]
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"Invalid value for 'path': the mean image is written as .png, got {str(path)!r}.")
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), image):
            raise ValueError(f"could not write {str(path)!r}")
    return path


def landmark_video(
    video_path: str | os.PathLike,
    mean_landmarks=None,
    corrections=None,
    method: str = "groupwise",
    n_iterations: int = 8,
    progress: bool = True,
    *,
    flow: str = "dis",
    registration: xr.Dataset | str | os.PathLike | None = None,
    scheme: str | None = None,
    k: float = 3.0,
    anchor_radius: int = 3,
    max_frames: int | None = None,
    tracker_model: str | os.PathLike | None = None,
) -> tuple[xr.Dataset, xr.Dataset]:
    """Landmark every frame of a video from landmarks placed once, on its groupwise mean image.

    This is what ``dynmodel landmarks VIDEO --method groupwise [--mean-landmarks FILE]
    [--corrections FILE]`` runs. The usual workflow:

    1. :func:`register_video` gives the mean image; :func:`save_mean_image` writes it as PNG.
       (With ``mean_landmarks=None`` the automatic tracker landmarks it, when installed.)
    2. Place the landmarks on the mean image and save them as ``.pts`` or CSV
       (:mod:`dynmodel.landmarks.corrections` documents both).
    3. Run with ``mean_landmarks=FILE``: every frame gets landmarks; unreliable frames are
       flagged (``registration["flagged"]``) and shown, with their landmarks, on the HTML contact
       sheet (:func:`dynmodel.report.contact_sheet.write_contact_sheet`).
    4. Correct the flagged frames in a CSV or ``.pts`` file
       (:func:`~dynmodel.landmarks.corrections.write_corrections_template` writes one to edit)
       and run again with ``corrections=FILE``: corrected points come back exactly as written,
       and the corrected frames serve as anchors for their neighbours (``anchor_radius``).

    Parameters
    ----------
    video_path : path-like
        Any video PyAV reads.
    mean_landmarks : None, path-like or ndarray (landmark, 2)
        Landmarks of the mean image (x, y pixels): a ``.pts`` or CSV file, or an array. None runs
        MediaPipe Face Landmarker (:mod:`dynmodel.landmarks.tracker`, the optional ``mediapipe``
        package) on the mean image, with the model file ``tracker_model``: 478 points.
    corrections : None or path-like
        Corrected landmarks of some frames: CSV ``frame,landmark,x,y``, a ``.pts`` file named
        after its frame, or a folder of them.
    method : {"groupwise", "lucas-kanade"}
        ``"lucas-kanade"`` is the frame-to-frame tracking baseline: ``mean_landmarks`` are then
        the landmarks of the first frame, and the registration dataset is still returned.
    n_iterations : int
        Most groupwise iterations (the loop stops when the mean stops getting sharper).
    progress : bool
        tqdm progress bars.
    flow : str
        Dense registration of :func:`~dynmodel.landmarks.registration.register_groupwise`.
    registration : xarray.Dataset or path-like, optional
        A deformations dataset of this video from an earlier run (skips the registration).
    scheme : str, optional
        Landmark scheme; by default from the number of points (68 dlib68, 49 paper49).
    k : float
        Flagging threshold in robust standard deviations (see the module notes).
    anchor_radius : int
        Corrected frames are anchors for the frames within ``anchor_radius`` of them: flagged
        ones are re-landmarked by registration from the anchor (:func:`propagate_from_anchors`),
        the others receive the anchor's error, tapered
        (:func:`~dynmodel.landmarks.corrections.merge_corrections`). 0 turns anchors off.
    max_frames : int, optional
        Only the first frames (for quick looks).
    tracker_model : path-like, optional
        MediaPipe's ``face_landmarker.task``, for ``mean_landmarks=None``.

    Returns
    -------
    landmarks_ds : xarray.Dataset
        A ``landmarks`` dataset with one sequence (named after the file); attrs ``method``,
        ``flagged_frames`` and ``corrected_frames`` (comma-separated frame numbers).
    registration_ds : xarray.Dataset
        The ``deformations`` dataset (``data_schema/deformations.toml``) with ``flagged``,
        ``fold``, ``corrected`` and ``mean_landmarks``; save it with
        ``dynmodel.io.store.save_dataset(ds, path, kind="deformations")``.
    """
    check_option("method", method, METHODS)
    video_path = Path(video_path)
    video = _read_video(video_path, max_frames)
    frames = video.frames
    points = origin = None
    if mean_landmarks is not None:  # read and check before the (long) registration
        points, origin = _mean_landmarks_from(mean_landmarks, None, None)
        points = _check_landmarks_inside(points, frames.shape[1:3], "mean_landmarks")
    if registration is None:
        registration = register_groupwise(frames, n_iterations=n_iterations, flow=flow,
                                          fps=video.fps, progress=progress)
    elif not isinstance(registration, xr.Dataset):
        registration = store.open_dataset(registration, kind="deformations")
    if registration.sizes[D.FRAME] != len(frames) or registration.sizes[ROW] != frames.shape[1] \
            or registration.sizes[COLUMN] != frames.shape[2]:
        raise ValueError(
            f"Invalid value for 'registration': it has {registration.sizes[D.FRAME]} frames of "
            f"{registration.sizes[COLUMN]}x{registration.sizes[ROW]}, the video "
            f"{len(frames)} of {frames.shape[2]}x{frames.shape[1]}."
        )
    if points is None:
        best = int(np.argmax(registration["sharpness"].values))
        points, origin = _mean_landmarks_from(None, registration["mean_image"].values[best], tracker_model)
    if method == "groupwise":
        lms = propagate_landmarks(registration, points)
    else:
        lms = track_lucas_kanade(frames, points)
    registration = flag_frames(registration, frames, lms.mean(axis=0) if method != "groupwise" else points, k=k)
    scheme_name, names, regions = _scheme_for(len(points), scheme)
    corrected_frames: list[int] = []
    corrected = np.zeros(len(frames), bool)
    if corrections is not None:
        fixes = corr.read_corrections(corrections, n_landmarks=len(points))
        lms, corrected_points = corr.merge_corrections(lms, fixes, anchor_radius=anchor_radius)
        corrected = corrected_points.any(axis=1)
        corrected_frames = np.flatnonzero(corrected).tolist()
        if anchor_radius > 0:
            targets = np.flatnonzero(registration["flagged"].values & ~corrected)
            lms = propagate_from_anchors(frames, lms, corrected_frames, targets, radius=anchor_radius, flow=flow)
    registration["corrected"] = (D.FRAME, corrected)
    registration["mean_landmarks"] = ((D.LANDMARK, D.AXIS), points)
    registration.attrs.update(source=str(video_path), mean_landmarks_from=origin)
    flagged = np.flatnonzero(registration["flagged"].values & ~corrected).tolist()
    name = video_path.stem
    ds = landmarks_dataset(
        {name: lms}, fps=video.fps, scheme=scheme_name, landmark_names=names, regions=regions,
        sources=[str(video_path)],
        attrs={
            "method": (f"groupwise propagation from the mean image ({origin}); "
                       f"{registration.attrs['method']}") if method == "groupwise"
                      else "pyramidal Lucas-Kanade from the first frame",
            "flagged_frames": ",".join(map(str, flagged)),
            "corrected_frames": ",".join(map(str, corrected_frames)),
        },
    )
    return ds, registration
