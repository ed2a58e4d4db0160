"""Landmark files a person writes: the mean image's landmarks and corrections of flagged frames.

Two formats, both in pixels of the video, origin at the centre of the top-left pixel (OpenCV's
convention; ``x`` to the right, ``y`` down):

**.pts (iBUG / 300-W)** — one file per image::

    version: 1
    n_points: 68
    {
    123.5 200.25
    ...
    }

The 300-W annotations themselves count from 1 (Matlab); pass ``one_based=True`` to read or
write them in that convention. For corrections, a ``.pts`` file's name ends in the frame number
(``lbbc2a_0012.pts`` is frame 12, counting from 0); a folder of such files is read as a whole.

**CSV** — one row per point, with a header. For the mean image ``landmark,x,y``; for corrections
``frame,landmark,x,y``. ``frame`` counts from 0, ``landmark`` is the point's index (from 0) in the
scheme (``dlib68``: 0-16 jaw, 17-26 brows, 27-35 nose, 36-47 eyes, 48-67 mouth). A correction
file may list only the points that were wrong; the others keep their propagated positions.

Corrections are merged exactly: a corrected point comes back as the very number written in the
file (parsed as a 64-bit float). :func:`write_corrections_template` writes the propagated
landmarks of the flagged frames in either format, ready to be edited.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from dynmodel.landmarks import corrections
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> points = np.array([[10.5, 20.0], [30.25, 40.0]])
>>> path = corrections.write_pts(folder / "mean.pts", points)
>>> np.array_equal(corrections.read_pts(path), points)
True
>>> _ = (folder / "fix.csv").write_text("frame,landmark,x,y\\n3,1,31.5,41.0\\n")
>>> fixes = corrections.read_corrections(folder / "fix.csv", n_landmarks=2)
>>> fixes[3].tolist()
[[nan, nan], [31.5, 41.0]]
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from ..io.store import atomic_path

__all__ = [
    "read_pts",
    "write_pts",
    "read_landmarks_file",
    "read_corrections",
    "write_corrections_template",
    "merge_corrections",
]


def _fmt(value: float) -> str:
    return repr(float(value))  # shortest text that reads back as the same double


def read_pts(path: str | os.PathLike, one_based: bool = False) -> np.ndarray:
    """Read an iBUG ``.pts`` file as a ``(landmark, 2)`` float array (x, y)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such landmark file: {str(path)!r}.")
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    try:
        n_line = next(ln for ln in lines if ln.lower().startswith("n_points"))
        n = int(n_line.split(":", 1)[1])
        start, end = lines.index("{"), lines.index("}")
    except (StopIteration, ValueError, IndexError) as err:
        raise ValueError(
            f"{str(path)!r} is not an iBUG .pts file (expected 'n_points: N' and the points "
            f"between '{{' and '}}'): {err}"
        ) from None
    rows = lines[start + 1 : end]
    try:
        points = np.array([[float(v) for v in row.split()] for row in rows], dtype=np.float64)
    except ValueError as err:
        raise ValueError(f"{str(path)!r}: a point is not two numbers: {err}") from None
    if points.shape != (n, 2):
        raise ValueError(
            f"{str(path)!r} says n_points: {n} but holds {len(rows)} rows of "
            f"{points.shape[1] if points.ndim == 2 else '?'} numbers; expected {n} rows of 'x y'."
        )
    if not np.isfinite(points).all():
        raise ValueError(f"{str(path)!r} has NaN or infinite coordinates.")
    return points - 1.0 if one_based else points


def write_pts(path: str | os.PathLike, points: np.ndarray, one_based: bool = False) -> Path:
    """Write ``(landmark, 2)`` points as an iBUG ``.pts`` file (atomically); returns the path."""
    points = _check_points(points, "points")
    if one_based:
        points = points + 1.0
    text = f"version: 1\nn_points: {len(points)}\n{{\n"
    text += "".join(f"{_fmt(x)} {_fmt(y)}\n" for x, y in points) + "}\n"
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def _check_points(points, name) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise ValueError(f"Invalid value for {name!r}: expected a (landmark, 2) array, got shape {points.shape}.")
    if not np.isfinite(points).all():
        raise ValueError(f"Invalid value for {name!r}: NaN or infinite coordinates.")
    return points


def _read_csv_rows(path: Path, required: list[str]) -> list[dict]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip().lower() for h in (reader.fieldnames or [])]
        missing = [c for c in required if c not in header]
        if missing:
            raise ValueError(
                f"{str(path)!r}: the CSV header must have the columns {required}, "
                f"got {reader.fieldnames}; missing {missing}."
            )
        rows = []
        for line, row in enumerate(reader, start=2):
            row = {k.strip().lower(): (v or "").strip() for k, v in row.items() if k is not None}
            try:
                rows.append({"frame": int(row["frame"]) if "frame" in required else None,
                             "landmark": int(row["landmark"]),
                             "x": float(row["x"]), "y": float(row["y"])})
            except ValueError as err:
                raise ValueError(f"{str(path)!r}, line {line}: {err}") from None
            if not (np.isfinite(rows[-1]["x"]) and np.isfinite(rows[-1]["y"])):
                raise ValueError(f"{str(path)!r}, line {line}: NaN or infinite coordinate.")
    if not rows:
        raise ValueError(f"{str(path)!r} has a header but no points.")
    return rows


def read_landmarks_file(path: str | os.PathLike, one_based: bool = False) -> np.ndarray:
    """Read the mean image's landmarks from ``.pts`` or CSV (``landmark,x,y``) as ``(landmark, 2)``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such landmark file: {str(path)!r}.")
    if path.suffix.lower() == ".pts":
        return read_pts(path, one_based=one_based)
    if path.suffix.lower() != ".csv":
        raise ValueError(f"Invalid value for 'path': allowed are .pts or .csv files, got {str(path)!r}.")
    rows = _read_csv_rows(path, ["landmark", "x", "y"])
    index = [r["landmark"] for r in rows]
    if sorted(index) != list(range(len(rows))):
        raise ValueError(
            f"{str(path)!r}: the 'landmark' column must number every point once, 0..{len(rows) - 1}."
        )
    points = np.empty((len(rows), 2))
    for r in rows:
        points[r["landmark"]] = (r["x"], r["y"])
    return points - 1.0 if one_based else points


_FRAME_IN_NAME = re.compile(r"(\d+)$")


def _frame_of(path: Path) -> int:
    match = _FRAME_IN_NAME.search(path.stem)
    if not match:
        raise ValueError(
            f"{str(path)!r}: a correction .pts file's name must end in its frame number "
            "(e.g. 'clip_0012.pts' for frame 12)."
        )
    return int(match.group(1))


def read_corrections(
    path: str | os.PathLike, n_landmarks: int | None = None, one_based: bool = False
) -> dict[int, np.ndarray]:
    """Read corrections: ``{frame: (landmark, 2) array}``, NaN for the points not corrected.

    Parameters
    ----------
    path : path-like
        A CSV file (``frame,landmark,x,y``), a ``.pts`` file whose name ends in the frame number,
        or a folder of such ``.pts`` files.
    n_landmarks : int, optional
        Number of points of the scheme; required for CSV unless every frame lists all points,
        and checked against every ``.pts`` file.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such corrections file or folder: {str(path)!r}.")
    if path.is_dir() or path.suffix.lower() == ".pts":
        files = sorted(path.glob("*.pts")) if path.is_dir() else [path]
        if not files:
            raise ValueError(f"{str(path)!r} holds no .pts files.")
        out = {}
        for f in files:
            frame = _frame_of(f)
            if frame in out:
                raise ValueError(f"{str(f)!r}: frame {frame} is corrected by two files.")
            points = read_pts(f, one_based=one_based)
            if n_landmarks is not None and len(points) != n_landmarks:
                raise ValueError(f"{str(f)!r} has {len(points)} points, expected {n_landmarks}.")
            out[frame] = points
        return out
    if path.suffix.lower() != ".csv":
        raise ValueError(
            f"Invalid value for 'path': allowed are a .csv file, a .pts file or a folder of .pts "
            f"files, got {str(path)!r}."
        )
    rows = _read_csv_rows(path, ["frame", "landmark", "x", "y"])
    n = n_landmarks if n_landmarks is not None else max(r["landmark"] for r in rows) + 1
    out: dict[int, np.ndarray] = {}
    for r in rows:
        if r["frame"] < 0:
            raise ValueError(f"{str(path)!r}: frame numbers count from 0, got {r['frame']}.")
        if not 0 <= r["landmark"] < n:
            raise ValueError(f"{str(path)!r}: landmark {r['landmark']} is outside 0..{n - 1}.")
        points = out.setdefault(r["frame"], np.full((n, 2), np.nan))
        if np.isfinite(points[r["landmark"]]).all():
            raise ValueError(f"{str(path)!r}: frame {r['frame']}, landmark {r['landmark']} is given twice.")
        points[r["landmark"]] = (r["x"], r["y"])
    if one_based:
        out = {k: v - 1.0 for k, v in out.items()}
    return out


def write_corrections_template(
    path: str | os.PathLike, landmarks: np.ndarray, frames, one_based: bool = False
) -> Path:
    """Write the landmarks of ``frames`` (e.g. the flagged ones) for a person to correct.

    ``path`` ending in ``.csv`` gives one CSV (``frame,landmark,x,y``); any other path is a folder
    that receives one ``frame_NNNN.pts`` per frame. Delete the rows that are right, fix the
    others, and pass the file as ``corrections`` on the next run.
    """
    landmarks = np.asarray(landmarks, dtype=np.float64)
    frames = [int(f) for f in frames]
    if landmarks.ndim != 3 or landmarks.shape[2] != 2:
        raise ValueError(f"Invalid value for 'landmarks': expected (frame, landmark, 2), got {landmarks.shape}.")
    bad = [f for f in frames if not 0 <= f < len(landmarks)]
    if bad:
        raise ValueError(f"Invalid value for 'frames': {bad} outside 0..{len(landmarks) - 1}.")
    path = Path(path)
    shift = 1.0 if one_based else 0.0
    if path.suffix.lower() == ".csv":
        buf = io.StringIO()
        buf.write("frame,landmark,x,y\n")
        for f in frames:
            for k, (x, y) in enumerate(landmarks[f]):
                buf.write(f"{f},{k},{_fmt(x + shift)},{_fmt(y + shift)}\n")
        with atomic_path(path) as tmp:
            tmp.write_text(buf.getvalue())
        return path
    path.mkdir(parents=True, exist_ok=True)
    for f in frames:
        write_pts(path / f"frame_{f:04d}.pts", landmarks[f], one_based=one_based)
    return path


def merge_corrections(
    landmarks: np.ndarray, corrections: dict[int, np.ndarray], anchor_radius: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Put corrected points in place, exactly; optionally carry their error to nearby frames.

    Parameters
    ----------
    landmarks : ndarray (frame, landmark, 2)
        Propagated landmarks.
    corrections : dict of int to ndarray (landmark, 2)
        As from :func:`read_corrections`; NaN marks a point not corrected.
    anchor_radius : int
        Corrected frames act as anchors: at an uncorrected frame within ``anchor_radius`` frames
        of a correction, each point is moved by the correction's error (written minus
        propagated), linearly interpolated between the corrected frames on either side and
        tapered to zero at ``anchor_radius`` frames from the nearest one (``1 - d / radius``).
        Registration errors of blinks and mouth openings last several frames, so neighbours of
        a corrected frame usually share part of its error. 0 (default) changes only the
        corrected points.

    Returns
    -------
    merged : ndarray (frame, landmark, 2)
    corrected : ndarray of bool (frame, landmark)
        True where a point was written by the user.

    Examples
    --------
    >>> import numpy as np
    >>> lm = np.zeros((5, 1, 2))
    >>> merged, corrected = merge_corrections(lm, {2: np.array([[4.0, 0.0]])}, anchor_radius=2)
    >>> merged[:, 0, 0].tolist(), corrected[:, 0].tolist()
    ([0.0, 2.0, 4.0, 2.0, 0.0], [False, False, True, False, False])
    """
    merged = np.array(landmarks, dtype=np.float64, copy=True)
    if merged.ndim != 3 or merged.shape[2] != 2:
        raise ValueError(f"Invalid value for 'landmarks': expected (frame, landmark, 2), got {merged.shape}.")
    n_frames, n_landmarks = merged.shape[:2]
    corrected = np.zeros((n_frames, n_landmarks), bool)
    error = np.full_like(merged, np.nan)
    for frame, points in corrections.items():
        points = np.asarray(points, dtype=np.float64)
        if not 0 <= int(frame) < n_frames:
            raise ValueError(f"Invalid value for 'corrections': frame {frame} is outside 0..{n_frames - 1}.")
        if points.shape != (n_landmarks, 2):
            raise ValueError(
                f"Invalid value for 'corrections': frame {frame} has {points.shape[0]} points, "
                f"but the landmarks have {n_landmarks}."
            )
        given = np.isfinite(points).all(axis=1)
        error[frame, given] = points[given] - merged[frame, given]
        merged[frame, given] = points[given]
        corrected[frame, given] = True
    if anchor_radius > 0 and corrected.any():
        frames = np.arange(n_frames)
        for k in range(n_landmarks):
            known = np.flatnonzero(corrected[:, k])
            if known.size == 0:
                continue
            distance = np.abs(frames[:, None] - known[None, :]).min(axis=1)
            taper = np.clip(1.0 - distance / float(anchor_radius), 0.0, 1.0)
            taper[corrected[:, k]] = 0.0
            for axis in range(2):
                shift = np.interp(frames, known, error[known, k, axis])
                merged[:, k, axis] += taper * shift
    return merged, corrected
