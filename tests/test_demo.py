"""The README's first command: the demo, end to end, and its report in a real browser."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from dynmodel.demo import run_demo
from dynmodel.io import media, store

from .report.browser import chromium, open_in_browser


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    report = run_demo(out, n_render=2, progress=False)
    return out, report


@pytest.mark.slow
def test_demo_writes_every_dataset_and_the_stimuli(demo):
    out, report = demo
    for name, kind in [("landmarks.nc", "landmarks"), ("trajectories.nc", "trajectories"), ("aligned.nc", "aligned")]:
        store.open_dataset(out / name, kind=kind)
    aligned = store.open_dataset(out / "aligned.nc")
    assert aligned.sizes["sequence"] == 11
    manifest = pd.read_csv(out / "stimuli" / "manifest.csv")
    assert len(manifest) == 7  # 2 speakers x 3 levels + 1 timing transfer
    for _, row in manifest.iterrows():
        info = media.probe(out / "stimuli" / row["video_file"])
        assert info.n_frames == row["n_frames"] and info.has_audio
    sync = pd.read_csv(out / "tables" / "sync.csv")
    assert (sync["change in lag (frames)"].abs() <= 1).all()  # speech stays in sync with the face


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(chromium() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_demo_report_opens_in_a_browser_with_every_image(demo):
    out, report = demo
    seen = open_in_browser(report, screenshot=out / "report.png", height=3000)
    assert seen["title"] == "dynmodel demo: the timing of talking faces"
    assert seen["images"] >= 10 and seen["broken_images"] == 0
    # every linked video exists, relative to the report
    hrefs = re.findall(r'<video[^>]* src="([^"]+)"', seen["dom"])
    assert len(hrefs) == 7
    assert all((Path(report).parent / h).exists() for h in hrefs)
    assert (out / "report.png").stat().st_size > 100_000
