"""The report of a run folder: what the pipeline wrote, as one self-contained HTML page.

A run (``dynmodel demo``, or an analysis script) records what belongs in its report in the run
folder as it goes, through a :class:`RunRecord`: figures saved as PNG in ``figures/``, tables as
CSV in ``tables/``, and an index ``report.json`` that keeps their order, sections and captions.
:func:`report_from_folder` turns the folder into ``report.html`` at any later time, and draws the
alignment figures straight from the datasets it finds there (``trajectories.nc``,
``aligned.nc``). Nothing here imports a pipeline stage: a report needs only the files.

Examples
--------
>>> import tempfile, pathlib
>>> import matplotlib.pyplot as plt, pandas as pd
>>> from dynmodel.report.run import RunRecord, report_from_folder
>>> run = pathlib.Path(tempfile.mkdtemp())
>>> record = RunRecord(run, title="A run")
>>> fig, ax = plt.subplots(figsize=(2, 2)); _ = ax.plot([1, 2])
>>> record.figure("Results", fig, "a line", name="line").name
'line.png'
>>> record.table("Results", pd.DataFrame({"a": [1]}), "one number", name="numbers").name
'numbers.csv'
>>> html = report_from_folder(run)
>>> html.name, (run / "figures" / "line.png").exists()
('report.html', True)
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pandas as pd

from ..io.store import atomic_path, open_dataset
from .html import Report

__all__ = ["RunRecord", "report_from_folder"]

INDEX = "report.json"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "item"


class RunRecord:
    """Records figures, tables, text and stimulus links for a run folder's report.

    Every call saves the folder's index at once, so an interrupted run still has a report of
    what it did; :func:`report_from_folder` turns the folder into HTML.

    Parameters
    ----------
    folder : path-like
        The run folder (created if missing).
    title, subtitle : str
        The report's title and the line under it.

    Examples
    --------
    >>> import tempfile
    >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
    >>> record.text("Summary", "Eleven speakers aligned.")
    >>> report_from_folder(record.folder).name
    'report.html'
    """

    def __init__(self, folder: str | os.PathLike, title: str = "dynmodel report", subtitle: str = ""):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.index = {"title": title, "subtitle": subtitle, "items": []}
        self._save()

    def _save(self) -> None:
        with atomic_path(self.folder / INDEX) as tmp:
            tmp.write_text(json.dumps(self.index, indent=1, ensure_ascii=False))

    def _add(self, item: dict) -> None:
        self.index["items"].append(item)
        self._save()

    def text(self, section: str, text: str, link: tuple[str, str | os.PathLike] | None = None) -> None:
        """A paragraph; ``link=(label, path)`` ends it with a link to a file of the run.

        Parameters
        ----------
        section : str
            The section it goes in (sections appear in the order first used).
        text : str
            Plain text.
        link : (str, path-like), optional
            Label and path of a file to link (stored relative to the run folder).

        Examples
        --------
        >>> import tempfile
        >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
        >>> record.text("Stimuli", "The plan:", link=("plan.toml", record.folder / "plan.toml"))
        >>> record.index["items"][-1]["link"]
        ['plan.toml', 'plan.toml']
        """
        item = {"section": section, "kind": "text", "text": text}
        if link is not None:
            item["link"] = [link[0], os.path.relpath(Path(link[1]).resolve(), self.folder.resolve())]
        self._add(item)

    def figure(self, section: str, fig, caption: str, name: str | None = None, dpi: int = 110) -> Path:
        """Save a matplotlib figure as ``figures/<name>.png`` (then close it) and record it.

        Parameters
        ----------
        section : str
            The section it goes in.
        fig : matplotlib.figure.Figure
            The figure.
        caption : str
            Text under the figure.
        name : str, optional
            File stem; default ``figure_<n>``.
        dpi : int
            Resolution of the PNG.

        Returns
        -------
        pathlib.Path
            The PNG written.

        Examples
        --------
        >>> import tempfile
        >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
        >>> import matplotlib.pyplot as plt
        >>> fig, ax = plt.subplots(figsize=(2, 2))
        >>> _ = ax.plot([0, 1], [0, 1])
        >>> record.figure("Alignment", fig, "A line.", name="line").name
        'line.png'
        """
        import matplotlib.pyplot as plt

        name = _slug(name or f"figure_{len(self.index['items']) + 1}")
        path = self.folder / "figures" / f"{name}.png"
        path.parent.mkdir(exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        self._add({"section": section, "kind": "figure", "file": str(path.relative_to(self.folder)),
                   "caption": caption})
        return path

    def table(self, section: str, table: pd.DataFrame, caption: str, name: str | None = None,
              flag_column: str | None = None) -> Path:
        """Save a table as ``tables/<name>.csv`` and record it.

        Parameters
        ----------
        section : str
            The section it goes in.
        table : pandas.DataFrame
            The table.
        caption : str
            Text above the table.
        name : str, optional
            File stem; default ``table_<n>``.
        flag_column : str, optional
            A boolean column whose true rows the report highlights.

        Returns
        -------
        pathlib.Path
            The CSV written.

        Examples
        --------
        >>> import pandas as pd
        >>> import tempfile
        >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
        >>> record.table("Typicality", pd.DataFrame({"p": [0.5]}), "p-values", name="typicality").name
        'typicality.csv'
        """
        name = _slug(name or f"table_{len(self.index['items']) + 1}")
        path = self.folder / "tables" / f"{name}.csv"
        path.parent.mkdir(exist_ok=True)
        with atomic_path(path) as tmp:
            table.to_csv(tmp, index=False)
        self._add({"section": section, "kind": "table", "file": str(path.relative_to(self.folder)),
                   "caption": caption, "flag_column": flag_column})
        return path

    def videos(self, section: str, entries) -> None:
        """Link videos ``(label, path)`` or ``(label, path, poster)``.

        Parameters
        ----------
        section : str
            The section they go in.
        entries : iterable of tuple
            ``(label, path)`` or ``(label, path, poster)``, poster an RGB frame shown before the video
            plays; paths are stored relative to the run folder.

        Examples
        --------
        >>> import numpy as np
        >>> import tempfile
        >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
        >>> poster = np.zeros((8, 8, 3), np.uint8)
        >>> record.videos("Stimuli", [("original", record.folder / "stimuli" / "s1.mp4", poster)])
        >>> record.index["items"][-1]["videos"][0][1]
        'stimuli/s1.mp4'
        """
        import base64

        import cv2

        rel = []
        for label, p, *rest in entries:
            poster = None
            if rest and rest[0] is not None:
                ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(rest[0], cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85])
                poster = base64.b64encode(jpg.tobytes()).decode("ascii") if ok else None
            rel.append((label, os.path.relpath(Path(p).resolve(), self.folder.resolve()), poster))
        self._add({"section": section, "kind": "videos", "videos": rel})

    def provenance(self, section: str, text: str) -> None:
        """Record how a section's results were made (versions, settings).

        Parameters
        ----------
        section : str
            The section it goes in.
        text : str
            The provenance, plain text.

        Examples
        --------
        >>> import tempfile
        >>> record = RunRecord(tempfile.mkdtemp(), title="A run")
        >>> record.provenance("Alignment", "gwddtw, weights auto")
        >>> record.index["items"][-1]["kind"]
        'provenance'
        """
        self._add({"section": section, "kind": "provenance", "text": text})


def _alignment_items(folder: Path) -> list[dict]:
    """Alignment figures drawn from the run's datasets, if it has them and its index does not."""
    from .figures import timebase

    aligned_path, traj_path = folder / "aligned.nc", folder / "trajectories.nc"
    if not aligned_path.exists():
        return []
    aligned = open_dataset(aligned_path, kind="aligned")
    items = [("figure", timebase.graph_paths_figure(aligned),
              "The alignment graph: every sequence is a node, edges are pairwise alignment costs; "
              "thick edges are the paths each sequence takes to the reference"
              + ("; each time map is the mean over that path and the paths through one other sequence "
                 "(consensus)." if str(aligned.attrs.get("consensus", "")).startswith("time maps averaged") else "."))]
    if traj_path.exists():
        traj = open_dataset(traj_path, kind="trajectories")
        items.append(("figure", timebase.mode_before_after_figure(traj, aligned, mode=1),
                      "First motion mode of every sequence before (top) and after (bottom) alignment."))
    items.append(("figure", timebase.time_maps_figure(aligned),
                  "Time maps: the source frame shown at each frame of the common time base; flat "
                  "stretches of the raw path are frozen frames."))
    table = pd.DataFrame({
        "sequence": aligned["sequence"].values.astype(str),
        "speaker": aligned["speaker"].values.astype(str),
        "frames": aligned["n_frames"].values,
        "path to the reference": aligned["path"].values.astype(str),
        "alignment cost": aligned["cost"].values,
        "frozen frames (%)": 100 * aligned["frozen_fraction"].values,
        **({"frozen frames, time map (%)": 100 * aligned["map_frozen_fraction"].values}
           if "map_frozen_fraction" in aligned else {}),
    })
    items.append(("table", table, f"Every sequence on the time base of {aligned.attrs.get('reference')} "
                                  f"({aligned.attrs.get('method')})."))
    return items


def recorded_warnings_of(folder: str | os.PathLike) -> list[tuple[str, list[str]]]:
    """The dynmodel warnings recorded in each dataset of a run folder: ``[(file, [warning, ...])]``.

    Parameters
    ----------
    folder : path-like
        A run folder (its ``*.nc`` datasets are read, attributes only).

    Returns
    -------
    list of (str, list of str)

    Examples
    --------
    >>> import tempfile, pathlib
    >>> recorded_warnings_of(pathlib.Path(tempfile.mkdtemp()))
    []
    """
    import xarray as xr

    from ..exceptions import ATTR

    out = []
    for path in sorted(Path(folder).glob("*.nc")):
        try:
            with xr.open_dataset(path, engine="h5netcdf") as ds:
                text = str(ds.attrs.get(ATTR, ""))
        except Exception:  # an unreadable file is the business of whoever reads it; not of the listing
            continue
        lines = [x for x in text.split("\n") if x]
        if lines:
            out.append((path.name, lines))
    return out


def report_from_folder(folder: str | os.PathLike, output: str | os.PathLike | None = None) -> Path:
    """Write the HTML report of a run folder (default ``<folder>/report.html``).

    Parameters
    ----------
    folder : path-like
        A run folder (with the index a :class:`RunRecord` wrote, and/or ``aligned.nc``).
    output : path-like, optional
        Where to write the report.

    Returns
    -------
    pathlib.Path
        The report written.

    Examples
    --------
    >>> report_from_folder("no_such_run")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such run folder: 'no_such_run'.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"No such run folder: {str(folder)!r}.")
    index_path = folder / INDEX
    index = json.loads(index_path.read_text()) if index_path.exists() else {"title": "dynmodel report", "items": []}
    output = Path(output) if output is not None else folder / "report.html"
    report = Report(index.get("title", "dynmodel report"), subtitle=index.get("subtitle", ""))
    sections: dict[str, object] = {}

    def section(name):
        if name not in sections:
            sections[name] = report.section(name)
        return sections[name]

    if any(i.get("section") == "Summary" for i in index["items"]):
        section("Summary")  # the plain-words verdicts come first, whenever they were recorded
    has_alignment = any(i.get("section") == "Alignment" for i in index["items"])
    items = list(index["items"])
    if not has_alignment:
        # put the alignment figures where the pipeline order puts them: after face space
        at = next((k for k, i in enumerate(items) if i["section"] in ("Dynamics", "Stimuli", "Sync")), len(items))
        drawn = [{"section": "Alignment", "kind": f"_{kind}", "object": obj, "caption": cap}
                 for kind, obj, cap in _alignment_items(folder)]
        items[at:at] = drawn
    for item in items:
        s = section(item["section"])
        kind = item["kind"]
        if kind == "text":
            link = item.get("link")
            if link:
                link = (link[0], os.path.relpath((folder / link[1]).resolve(), output.parent.resolve()))
            s.text(item["text"], link=link)
        elif kind == "provenance":
            s.provenance(item["text"])
        elif kind == "figure":
            s.image(folder / item["file"], item.get("caption", ""))
        elif kind == "table":
            s.table(pd.read_csv(folder / item["file"]), item.get("caption", ""), flag_column=item.get("flag_column"))
        elif kind == "videos":
            base = output.parent.resolve()
            s.videos([(label, os.path.relpath((folder / p).resolve(), base), *poster)
                      for label, p, *poster in item["videos"]])
        elif kind == "_figure":
            s.figure(item["object"], item["caption"])
        elif kind == "_table":
            s.table(item["object"], item["caption"])
    warned = recorded_warnings_of(folder)
    if warned:  # every fallback taken while making the run's datasets, in the provenance
        s = section("Provenance: warnings")
        for name, lines in warned:
            s.provenance(f"{name}: " + "; ".join(lines))
    return report.write(output)
