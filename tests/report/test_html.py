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
