"""The HTML contact sheet of flagged frames and the groupwise figures."""

import base64
import re

import numpy as np
import xarray as xr

from dynmodel.report.contact_sheet import contact_sheet_html, write_contact_sheet
from dynmodel.report.figures import groupwise as F


def _registration(flagged, corrected=None):
    n = len(flagged)
    reg = xr.Dataset(
        {
            "flagged": ("frame", np.asarray(flagged)),
            "residual": ("frame", np.linspace(1, 2, n)),
            "fold": ("frame", np.zeros(n, bool)),
            "mean_image": (("iteration", "y", "x", "channel"), np.full((2, 40, 50, 3), 128.0)),
            "sharpness": ("iteration", [1.0, 2.0]),
            "mean_landmarks": (("landmark", "axis"), np.array([[20.0, 20.0], [30.0, 25.0]])),
        },
        coords={"time": ("frame", np.arange(n) / 25.0)},
        attrs={"flag_rule": "residual > median + 3*1.4826*MAD", "residual_threshold": 1.8},
    )
    if corrected is not None:
        reg["corrected"] = ("frame", np.asarray(corrected))
    return reg


def test_every_flagged_frame_is_shown_with_a_csv_to_edit(tmp_path):
    frames = np.random.default_rng(0).integers(0, 255, (5, 40, 50, 3), dtype=np.uint8)
    lms = np.stack([np.array([[20.0 + f, 20.0], [30.0, 25.5]]) for f in range(5)])
    reg = _registration([False, True, False, True, True], corrected=[False, False, False, False, True])
    path = write_contact_sheet(tmp_path / "sheet.html", frames, lms, reg, title="clip a")
    html = path.read_text()
    # frames 1 and 3 are flagged and not yet corrected; frame 4 was corrected
    assert re.findall(r'id="frame-(\d+)"', html) == ["1", "3"]
    assert html.count("data:image/png;base64,") == 3  # two frames and the mean image
    csv = base64.b64decode(re.search(r'href="data:text/csv;base64,([^"]+)"', html).group(1)).decode()
    assert csv.splitlines() == ["frame,landmark,x,y", "1,0,21.00,20.00", "1,1,30.00,25.50",
                                "3,0,23.00,20.00", "3,1,30.00,25.50"]
    assert "clip_a_corrections.csv" in html and "<script" not in html


def test_no_flagged_frames_gives_an_empty_sheet():
    html = contact_sheet_html(np.zeros((3, 40, 50, 3), np.uint8), np.full((3, 2, 2), 10.0), _registration([False] * 3))
    assert "0 of 3 frames to check" in html


def test_figures_draw(tmp_path):
    reg = _registration([False, True, False])
    frames = np.zeros((3, 40, 50, 3), np.uint8)
    lms = np.full((3, 2, 2), 20.0)
    for fig in (F.mean_images_figure(reg), F.residual_figure(reg),
                F.landmarks_on_frames_figure(frames, lms, reg, reference=lms + 1)):
        fig.savefig(tmp_path / "f.png")
    assert len(F.landmarks_on_frames_figure(frames, lms, reg, show=[0, 2]).axes) == 2
