"""A self-contained HTML contact sheet of the frames whose landmarks need checking.

Every flagged frame of a groupwise landmarking run (``registration["flagged"]``) is shown with
its landmarks drawn and numbered, beside the mean image with the landmarks that were propagated;
the page explains how to write corrections (CSV or iBUG ``.pts``) and offers a CSV of the
flagged frames' current landmarks to edit. Images are embedded as base64 PNG, so the single
HTML file can be mailed or archived. Nothing here imports a pipeline stage.

Examples
--------
>>> import numpy as np, xarray as xr, tempfile, pathlib
>>> from dynmodel.report.contact_sheet import contact_sheet_html
>>> frames = np.zeros((3, 40, 50, 3), np.uint8)
>>> lms = np.full((3, 2, 2), 20.0)
>>> reg = xr.Dataset({"flagged": ("frame", [False, True, False]),
...                   "residual": ("frame", [1.0, 4.0, 1.1])}, attrs={"fps": 25.0})
>>> html = contact_sheet_html(frames, lms, reg, title="demo")
>>> html.count("<figure"), "frame,landmark,x,y" in html
(1, True)
"""

from __future__ import annotations

import base64
import html as html_lib
import os
from pathlib import Path

import cv2
import jinja2
import numpy as np
import xarray as xr

from ..io.store import atomic_path
from .figures.groupwise import landmark_array

__all__ = ["contact_sheet_html", "write_contact_sheet"]

_REGION_COLOURS = {  # RGB
    "jaw": (180, 180, 180), "brows": (255, 170, 0), "nose": (0, 200, 255),
    "eyes": (0, 255, 0), "mouth": (255, 60, 60),
}

_TEMPLATE = jinja2.Template("""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{{ title }} — frames to check</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; max-width: 1200px; }
.grid { display: flex; flex-wrap: wrap; gap: 12px; }
figure { margin: 0; border: 1px solid #ccc; padding: 6px; background: #fafafa; }
figure.mean { border-color: #36c; }
figcaption { font-size: 0.85em; margin-top: 4px; }
pre, code { background: #f3f3f3; padding: 2px 4px; }
pre { padding: 8px; overflow-x: auto; }
.flag { color: #c00; font-weight: bold; }
</style></head><body>
<h1>{{ title }}: {{ n_flagged }} of {{ n_frames }} frames to check</h1>
<p>Groupwise registration mapped the landmarks of the mean image to every frame. These frames
were flagged as unreliable ({{ rule }}). Check each one; correct those whose landmarks are wrong.</p>
{% if mean_png %}<figure class="mean"><img src="data:image/png;base64,{{ mean_png }}" alt="mean image">
<figcaption>mean image with the landmarks that were propagated</figcaption></figure>{% endif %}
<div class="grid">
{% for item in items %}<figure id="frame-{{ item.frame }}"><img src="data:image/png;base64,{{ item.png }}" alt="frame {{ item.frame }}">
<figcaption><span class="flag">frame {{ item.frame }}</span> (t = {{ "%.2f"|format(item.time) }} s) —
residual {{ "%.2f"|format(item.residual) }}{% if item.fold %}, fold{% endif %}</figcaption></figure>
{% endfor %}</div>
<h2>How to correct</h2>
<ol>
<li>Download <a download="{{ csv_name }}" href="data:text/csv;base64,{{ csv_b64 }}">{{ csv_name }}</a>:
the current landmarks of every flagged frame, one row per point.</li>
<li>Delete the rows that are right; change <code>x</code> and <code>y</code> of the points that are
wrong. Pixels of the video, origin at the centre of the top-left pixel, x to the right, y down.
Frames count from 0; <code>landmark</code> is the point's number as drawn on the images (from 0).</li>
<li>Run again with the file: <code>{{ command }}</code>. A corrected point comes back exactly as
written; its error is also carried, tapering off, to the neighbouring frames.</li>
</ol>
<p>CSV format (header required):</p>
<pre>frame,landmark,x,y
12,57,181.5,243.0
12,58,176.25,241.0</pre>
<p>Or one iBUG <code>.pts</code> file per frame, all points, named after its frame
(<code>frame_0012.pts</code>), in a folder passed as the corrections:</p>
<pre>version: 1
n_points: {{ n_landmarks }}
{
x0 y0
x1 y1
...
}</pre>
</body></html>
""")


def _png_b64(rgb: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("could not encode an image as PNG")
    return base64.b64encode(buf.tobytes()).decode("ascii")


def _draw(image: np.ndarray, points: np.ndarray, regions, box, zoom: int) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if img.ndim == 2 or img.shape[-1] == 1:
        img = cv2.cvtColor(img.reshape(img.shape[:2]), cv2.COLOR_GRAY2RGB)
    x0, x1, y0, y1 = box
    crop = cv2.resize(img[y0:y1, x0:x1], None, fx=zoom, fy=zoom, interpolation=cv2.INTER_CUBIC)
    for k, (x, y) in enumerate(points):
        if not np.isfinite([x, y]).all():
            continue
        c = (int(round((x - x0) * zoom)), int(round((y - y0) * zoom)))
        colour = _REGION_COLOURS.get(regions[k] if regions is not None else "", (255, 255, 0))
        cv2.circle(crop, c, 2, colour, -1, lineType=cv2.LINE_AA)
        cv2.putText(crop, str(k), (c[0] + 3, c[1] - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1, cv2.LINE_AA)
    return crop


def contact_sheet_html(frames: np.ndarray, landmarks, registration: xr.Dataset, title: str = "video",
                       regions=None, command: str | None = None, zoom: int = 3, margin: float = 0.25) -> str:
    """The contact sheet as an HTML string (see :func:`write_contact_sheet`)."""
    frames = np.asarray(frames)
    lms = landmark_array(landmarks)
    if len(frames) != len(lms):
        raise ValueError(f"'frames' has {len(frames)} frames but 'landmarks' has {len(lms)}.")
    if regions is None and isinstance(landmarks, xr.Dataset) and "region" in landmarks.coords:
        regions = [str(r) for r in landmarks["region"].values]
    flagged = np.asarray(registration["flagged"].values, dtype=bool)
    if "corrected" in registration:
        flagged &= ~np.asarray(registration["corrected"].values, dtype=bool)
    residual = np.asarray(registration["residual"].values, dtype=float)
    fold = np.asarray(registration["fold"].values, bool) if "fold" in registration else np.zeros(len(flagged), bool)
    if "time" not in registration.coords and "fps" not in registration.attrs:
        raise ValueError("the registration dataset has neither a 'time' coordinate nor attrs['fps']: "
                         "pass the dataset dynmodel's groupwise registration wrote, which has both.")
    times = (registration["time"].values if "time" in registration.coords
             else np.arange(len(flagged)) / float(registration.attrs["fps"]))
    h, w = frames.shape[1:3]
    pts = lms[np.isfinite(lms).all(axis=(1, 2))].reshape(-1, 2)
    if pts.size:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = np.maximum((hi - lo) * margin, 10.0)
        box = (max(0, int(lo[0] - pad[0])), min(w, int(np.ceil(hi[0] + pad[0]))),
               max(0, int(lo[1] - pad[1])), min(h, int(np.ceil(hi[1] + pad[1]))))
    else:
        box = (0, w, 0, h)
    items = [
        {"frame": int(f), "time": float(times[f]), "residual": float(residual[f]), "fold": bool(fold[f]),
         "png": _png_b64(_draw(frames[f], lms[f], regions, box, zoom))}
        for f in np.flatnonzero(flagged)
    ]
    mean_png = None
    if "mean_image" in registration and "mean_landmarks" in registration:
        best = int(np.argmax(registration["sharpness"].values)) if "sharpness" in registration else -1
        mean_png = _png_b64(_draw(registration["mean_image"].values[best], registration["mean_landmarks"].values,
                                  regions, box, zoom))
    rows = ["frame,landmark,x,y"]
    for f in np.flatnonzero(flagged):
        rows += [f"{f},{k},{x:.2f},{y:.2f}" for k, (x, y) in enumerate(lms[f])]  # to 1/100 px: easy to edit
    csv_text = "\n".join(rows) + "\n"
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in title)
    return _TEMPLATE.render(
        title=html_lib.escape(title), n_flagged=len(items), n_frames=len(flagged), items=items,
        rule=html_lib.escape(str(registration.attrs.get("flag_rule", "residual above a robust threshold or a fold"))),
        mean_png=mean_png, csv_b64=base64.b64encode(csv_text.encode()).decode("ascii"),
        csv_name=f"{safe}_corrections.csv", n_landmarks=lms.shape[1],
        command=html_lib.escape(command or f"dynmodel landmarks VIDEO --method groupwise --mean-landmarks FILE "
                                           f"--corrections {safe}_corrections.csv"),
    )


def write_contact_sheet(path: str | os.PathLike, frames: np.ndarray, landmarks, registration: xr.Dataset,
                        title: str = "video", **kwargs) -> Path:
    """Write the HTML contact sheet of every flagged frame with its landmarks drawn (atomically).

    Parameters
    ----------
    path : path-like
        The ``.html`` file to write.
    frames : ndarray (frame, height, width[, 3])
        The video's frames (RGB uint8).
    landmarks : ndarray (frame, landmark, 2) or a landmarks dataset (first sequence)
    registration : xarray.Dataset
        The deformations dataset of :func:`dynmodel.landmarks.groupwise.landmark_video`
        (``flagged``, ``residual``; ``fold``, ``corrected``, ``mean_image`` and ``mean_landmarks``
        are used when present).
    title : str
        Shown on the page and used for the corrections file's name.
    **kwargs
        ``regions`` (colours), ``command`` (the re-run command shown), ``zoom``, ``margin``.

    Returns
    -------
    pathlib.Path
    """
    text = contact_sheet_html(frames, landmarks, registration, title=title, **kwargs)
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
