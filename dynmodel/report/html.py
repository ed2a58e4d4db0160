"""Self-contained HTML reports: figures embedded as PNG, tables readable by non-programmers.

A :class:`Report` collects sections of text, matplotlib figures, tables (pandas DataFrames) and
links to stimulus videos, and writes one HTML file that opens in any browser without a network
or a server. Videos are linked by relative path (so the report and its stimuli folder travel
together); every figure is embedded.

Examples
--------
>>> import tempfile, pathlib
>>> import matplotlib.pyplot as plt, pandas as pd
>>> from dynmodel.report.html import Report
>>> report = Report("Example", subtitle="two sections")
>>> fig, ax = plt.subplots(figsize=(2, 2)); _ = ax.plot([0, 1], [1, 0])
>>> report.section("A figure").figure(fig, "a line").text("It falls.")
<dynmodel.report.html.Section object at ...>
>>> report.section("A table").table(pd.DataFrame({"speaker": ["s1"], "p-value": [0.5]}))
<dynmodel.report.html.Section object at ...>
>>> out = report.write(pathlib.Path(tempfile.mkdtemp()) / "report.html")
>>> "data:image/png;base64," in out.read_text()
True
"""

from __future__ import annotations

import base64
import io
import os
import re
from importlib import resources
from pathlib import Path

import jinja2

from .. import __version__
from ..io.store import atomic_path

__all__ = ["Report", "Section", "figure_to_base64"]


def format_number(value: float) -> str:
    """A number as a table shows it: ``12``, ``0.0731``, ``1.23e-05``, ``98.5``.

    Examples
    --------
    >>> [format_number(v) for v in (9547.0, 0.07312, 1.234e-5, 98.47, 2.0e7)]
    ['9547', '0.0731', '1.23e-05', '98.5', '2e+07']
    """
    if value != value:  # NaN
        return "–"
    if float(value).is_integer() and abs(value) < 1e7:
        return str(int(value))
    if 1e-3 <= abs(value) < 1e5:
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return f"{value:.3g}"


def figure_to_base64(fig, dpi: int = 110) -> str:
    """Render a matplotlib figure to base64-encoded PNG and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    str
        The PNG, base64-encoded (ASCII), for a ``data:image/png;base64,`` URL.

    Examples
    --------
    >>> import base64
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots(figsize=(2, 2))
    >>> _ = ax.plot([0, 1], [0, 1])
    >>> base64.b64decode(figure_to_base64(fig))[1:4]  # the PNG signature
    b'PNG'
    """
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


class Section:
    """One section of a report; its methods return the section so calls chain.

    Parameters
    ----------
    title : str
        The section's heading (its anchor is made from it).

    Examples
    --------
    >>> section = Section("Typicality of 11 speakers").text("None is atypical.")
    >>> section.anchor, section.items[0]["kind"]
    ('typicality-of-11-speakers', 'text')
    """

    def __init__(self, title: str):
        self.title = title
        self.anchor = re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"
        self.items: list[dict] = []

    def text(self, text: str, link: tuple[str, str] | None = None) -> Section:
        """A paragraph; ``link=(label, href)`` ends it with a link (href relative to the report).

        Parameters
        ----------
        text : str
            Plain text (escaped).
        link : (str, str), optional
            Label and relative href of a link after the text.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> Section("S").text("The plan:", link=("plan.toml", "stimuli/plan.toml")).items[0]["href"]
        'stimuli/plan.toml'
        """
        item = {"kind": "text", "text": text}
        if link is not None:
            item["label"], item["href"] = link
        self.items.append(item)
        return self

    def figure(self, fig, caption: str = "", dpi: int = 110) -> Section:
        """Embed a matplotlib figure (it is closed afterwards).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            The figure, embedded as a base64 PNG.
        caption : str
            Text under the figure.
        dpi : int
            Resolution of the PNG.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> import matplotlib.pyplot as plt
        >>> fig, ax = plt.subplots(figsize=(2, 2))
        >>> _ = ax.plot([0, 1], [0, 1])
        >>> Section("S").figure(fig, caption="A line.").items[0]["caption"]
        'A line.'
        """
        self.items.append({"kind": "figure", "data": figure_to_base64(fig, dpi), "caption": caption})
        return self

    def image(self, png_path: str | os.PathLike, caption: str = "") -> Section:
        """Embed a PNG file.

        Parameters
        ----------
        png_path : path-like
            The PNG to embed (base64, so the report stays one file).
        caption : str
            Text under the image.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> import matplotlib.pyplot as plt
        >>> fig, ax = plt.subplots(figsize=(2, 2))
        >>> _ = ax.plot([0, 1], [0, 1])
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "line.png"
        >>> fig.savefig(path)
        >>> Section("S").image(path).items[0]["kind"]
        'figure'
        """
        data = base64.b64encode(Path(png_path).read_bytes()).decode("ascii")
        self.items.append({"kind": "figure", "data": data, "caption": caption})
        return self

    def table(self, df, caption: str = "", flag_column: str | None = None) -> Section:
        """Add a table; rows where ``flag_column`` is true are highlighted.

        Numbers are shown as a reader expects: whole numbers without decimals, others with three
        significant digits, true/false as yes/no.

        Parameters
        ----------
        df : pandas.DataFrame
            The table.
        caption : str
            Text above the table.
        flag_column : str, optional
            A boolean column; its true rows are highlighted.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> import pandas as pd
        >>> table = pd.DataFrame({"sequence": ["s1", "s2"], "p": [0.5, 0.001], "atypical": [False, True]})
        >>> html = Section("S").table(table, flag_column="atypical").items[0]["html"]
        >>> '<tr class="flagged">' in html, "<td>yes</td>" in html
        (True, True)
        """
        shown = df.copy()
        styled_rows = None
        if flag_column is not None and flag_column in shown:
            styled_rows = shown[flag_column].astype(bool).tolist()
        for column in shown.columns:
            if shown[column].dtype == bool:
                shown[column] = shown[column].map({True: "yes", False: "no"})
        html = shown.to_html(index=False, border=0, float_format=format_number, na_rep="–", escape=True)
        if styled_rows is not None:
            head, body = html.split("<tbody>", 1)
            rows = iter(styled_rows)
            body = re.sub(r"<tr>", lambda m: '<tr class="flagged">' if next(rows) else "<tr>", body)
            html = head + "<tbody>" + body
        self.items.append({"kind": "table", "html": html, "caption": caption})
        return self

    def videos(self, entries) -> Section:
        """Link videos, each with an optional poster frame.

        Parameters
        ----------
        entries : iterable of tuple
            ``(label, href)`` or ``(label, href, poster)``: href relative to the report, poster a
            base64 JPEG shown before the video plays.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> Section("Stimuli").videos([("original", "stimuli/s1.mp4")]).items[0]["videos"][0]["href"]
        'stimuli/s1.mp4'
        """
        videos = []
        for entry in entries:
            label, href, *rest = entry
            videos.append({"label": label, "href": href, "poster": rest[0] if rest else None})
        self.items.append({"kind": "videos", "videos": videos})
        return self

    def provenance(self, text: str) -> Section:
        """A note of how the section's results were made (versions, settings), shown in small print.

        Parameters
        ----------
        text : str
            The provenance, plain text.

        Returns
        -------
        Section
            ``self``.

        Examples
        --------
        >>> Section("S").provenance("dynmodel 0.1.0, gwddtw").items[0]["kind"]
        'provenance'
        """
        self.items.append({"kind": "provenance", "text": text})
        return self


class Report:
    """A self-contained HTML report (see the module docstring).

    Parameters
    ----------
    title : str
        The report's title.
    subtitle : str
        A line under the title.

    Examples
    --------
    >>> report = Report("A run", subtitle="two speakers")
    >>> section = report.section("Alignment")
    >>> _ = section.text("Every sequence on one time base.")
    >>> "Every sequence on one time base." in report.render()
    True
    """

    def __init__(self, title: str, subtitle: str = ""):
        self.title = title
        self.subtitle = subtitle
        self.sections: list[Section] = []

    def section(self, title: str) -> Section:
        """Start a new section and return it.

        Parameters
        ----------
        title : str
            The section's heading; a repeated title gets a distinct anchor.

        Returns
        -------
        Section
            The new section.

        Examples
        --------
        >>> report = Report("A run", subtitle="two speakers")
        >>> section = report.section("Alignment")
        >>> report.section("Alignment").anchor
        'alignment-2'
        """
        section = Section(title)
        taken = {s.anchor for s in self.sections}
        while section.anchor in taken:
            section.anchor += "-2"
        self.sections.append(section)
        return section

    def render(self) -> str:
        """The whole report as one HTML page (figures embedded, no external files but the videos).

        Returns
        -------
        str
            The HTML.

        Examples
        --------
        >>> report = Report("A run", subtitle="two speakers")
        >>> section = report.section("Alignment")
        >>> report.render().lstrip().lower().startswith("<!doctype html>")
        True
        """
        env = jinja2.Environment(autoescape=jinja2.select_autoescape(["html", "j2"]))
        text = (resources.files("dynmodel.report") / "templates" / "report.html.j2").read_text()
        template = env.from_string(text)
        return template.render(title=self.title, subtitle=self.subtitle, sections=self.sections,
                               version=__version__)

    def write(self, path: str | os.PathLike) -> Path:
        """Write the report atomically and return its path.

        Parameters
        ----------
        path : path-like
            The ``.html`` file.

        Returns
        -------
        pathlib.Path
            The file written.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> report = Report("A run", subtitle="two speakers")
        >>> section = report.section("Alignment")
        >>> path = report.write(pathlib.Path(tempfile.mkdtemp()) / "report.html")
        >>> "A run" in path.read_text()
        True
        """
        path = Path(path)
        html = self.render()
        with atomic_path(path) as tmp:
            tmp.write_text(html, encoding="utf-8")
        return path
