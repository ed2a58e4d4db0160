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
    import warnings

    from dynmodel.exceptions import DynmodelWarning

    out = tmp_path_factory.mktemp("demo")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DynmodelWarning)
        report = run_demo(out, n_render=2, progress=False)
    out.joinpath("warnings.txt").write_text("\n".join(f"{w.category.__name__}: {w.message}" for w in caught
                                                       if issubclass(w.category, DynmodelWarning)))
    return out, report


@pytest.mark.slow
def test_demo_does_not_warn_on_its_own_data(demo):
    """No ExtrapolationWarning: the 1.5 level of the least typical speakers is clamped at the face
    model's range, and the manifest and report say so."""
    out, report = demo
    assert "ExtrapolationWarning" not in out.joinpath("warnings.txt").read_text()
    manifest = pd.read_csv(out / "stimuli" / "manifest.csv", keep_default_na=False)
    clamped = manifest[manifest["clamped"] != ""]
    assert len(clamped) and (clamped["level"].astype(str) == "1.5").all()
    assert (manifest["largest_sd_from_mean"].astype(float) < 5.0).all()
    assert "were clamped there" in Path(report).read_text()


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
    # the rendered speech sits where the time map puts it: measured <= 0.06 frame (2.4 ms)
    assert (sync["speech displacement (frames)"].abs() <= 0.25).all()
    # typicality: the numbers in one table, the plain words in their own (one sentence per speaker)
    numbers = pd.read_csv(out / "tables" / "typicality.csv")
    words = pd.read_csv(out / "tables" / "typicality_in_plain_words.csv")
    assert "in plain words" not in numbers and len(numbers) == len(words) == 11
    assert words["in plain words"].str.match("(not )?flagged").all()
    # under symmetricP1 every clip holds ~20 % of frames: none is told to check it for that alone
    assert words["in plain words"].str.contains("check it").sum() <= 2
    report = (out / "report.html").read_text()  # and the report says how they were judged
    assert "DTW step pattern symmetricP1" in report and "so a flag needs both nulls" in report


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


@pytest.mark.slow
def test_demo_every_condition_is_as_sharp_as_its_source(demo):
    """Every stimulus of the demo's set (decoded from its MP4) against the source frame each of its
    frames shows: sharpness (variance of the Laplacian in the face) within 10 %, no second face;
    the α = 1 control is marked a processed original, the changes are in the manifest."""
    import numpy as np

    from dynmodel.rendering.quality import excess_edges, face_mask, sharpness

    out, _ = demo
    manifest = pd.read_csv(out / "stimuli" / "manifest.csv")
    landmarks = store.open_dataset(out / "landmarks.nc", kind="landmarks")
    assert set(manifest["render_mode"]) == {"warp"}
    ones = manifest[manifest["level"] == 1.0]
    assert (ones["control"] == "processed original").all() and (ones["largest_mouth_change_px"] == 0).all()
    changed = manifest[manifest["level"].isin([0.5, 1.5])]
    assert (changed["largest_mouth_change_px"] > 0.5).all() and (changed["largest_timing_change_ms"] > 0).all()
    for _, row in manifest.iterrows():
        seq = row["source_sequence"]
        source = media.read_video(str(landmarks["source"].sel(sequence=seq).values)).frames
        frames = media.read_video(out / "stimuli" / row["video_file"]).frames
        tm = store.open_dataset(out / "stimuli" / row["dataset_file"], kind="manipulated")["time_map"].values[0]
        lm = landmarks["landmarks"].sel(sequence=seq).values
        ratios, edges = [], []
        for k in range(0, len(frames), 4):
            j = int(np.floor(tm[k] + 0.5))  # the source frame moved there (the nearer one)
            if not np.isfinite(lm[j]).all():
                continue
            mask = face_mask(lm[j], source.shape[1:3])
            ratios.append(sharpness(frames[k], mask) / sharpness(source[j], mask))
            edges.append(excess_edges(frames[k], source[j], mask))
        # every frame (decoded from H.264) at least 0.9 of its source frame's, the stimulus within 10 % on
        # average; a single frame may be sharper (a mouth opened wider shows more teeth: 1.2, not blur)
        assert min(ratios) >= 0.9 and 0.9 <= np.mean(ratios) <= 1.1, (row["stimulus_id"], np.round(ratios, 3))
        assert max(edges) < 0.1, (row["stimulus_id"], max(edges))
