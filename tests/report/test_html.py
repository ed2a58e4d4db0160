import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from dynmodel.report.html import Report  # noqa: E402

from .browser import chromium, open_in_browser  # noqa: E402


def _report():
    report = Report("Test <report>", subtitle="made by a test")
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [2, 0, 1])
    table = pd.DataFrame({"speaker": ["s1", "s2", "<b>s3</b>"], "atypical at 5 %": [False, True, False]})
    report.section("Figures").figure(fig, "a zigzag").text("Some text & more.")
    report.section("Figures").table(table, caption="flags", flag_column="atypical at 5 %")
    return report


def test_flagged_rows_escaping_and_anchors(tmp_path):
    html = _report().write(tmp_path / "r.html").read_text()
    body = html.split("<tbody>")[1]
    rows = body.split("</tr>")
    assert 'class="flagged"' not in rows[0] and 'class="flagged"' in rows[1] and 'class="flagged"' not in rows[2]
    assert "&lt;b&gt;s3&lt;/b&gt;" in html and "<b>s3</b>" not in html
    assert "Test &lt;report&gt;" in html
    assert 'id="figures"' in html and 'id="figures-2"' in html  # repeated titles stay distinct


@pytest.mark.browser
@pytest.mark.skipif(chromium() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_report_renders_in_headless_chromium(tmp_path):
    path = _report().write(tmp_path / "r.html")
    seen = open_in_browser(path, screenshot=tmp_path / "shot.png", height=800)
    assert seen["title"] == "Test &lt;report&gt;"
    assert seen["images"] == 1 and seen["broken_images"] == 0
    assert (tmp_path / "shot.png").stat().st_size > 10_000


@pytest.mark.browser
@pytest.mark.skipif(chromium() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_a_wide_table_does_not_widen_the_page_at_1024_px(tmp_path):
    import re
    import subprocess

    from .browser import FLAGS

    wide = pd.DataFrame({f"a long column name {k}": [123456.789, 0.5] for k in range(18)})
    wide["video"] = ["stimuli/videos/a_very_long_stimulus_file_name_without_spaces_0p5.mp4"] * 2
    report = Report("Wide")
    report.section("Typicality").table(wide, caption="many columns")
    path = report.write(tmp_path / "wide.html")
    dom = subprocess.run([chromium(), *FLAGS, "--window-size=1024,768", f"--user-data-dir={tmp_path / 'profile'}",
                          "--dump-dom", path.resolve().as_uri()], capture_output=True, text=True, timeout=120).stdout
    overflow = re.search(r'data-page-overflow="(\d+)"', dom)
    assert overflow is not None and int(overflow.group(1)) == 0
    assert 'class="table-scroll"' in dom  # the table scrolls inside its section instead


def test_a_run_record_links_a_file_relative_to_the_report(tmp_path):
    from dynmodel.report.run import RunRecord, report_from_folder

    run = tmp_path / "run"
    (run / "stimuli").mkdir(parents=True)
    (run / "stimuli" / "plan.toml").write_text("name = 'x'\n")
    RunRecord(run).text("Stimuli", "The plan:", link=("open plan.toml", run / "stimuli" / "plan.toml"))
    html = report_from_folder(run, tmp_path / "elsewhere" / "report.html").read_text()
    assert '<a href="../run/stimuli/plan.toml">open plan.toml</a>' in html
    assert str(tmp_path) not in html
