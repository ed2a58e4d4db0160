"""A stimulus set as an online rating study: a self-contained jsPsych experiment in a folder.

:func:`write_experiment` turns a stimulus set (``dynmodel stimuli``, ``dynmodel demo``) into a
folder that runs a rating study in any web browser::

    index.html            open it (from the folder, offline) or upload the folder to a host
    experiment.js         the study: consent, instructions, the videos in the participant's
                          counterbalanced order with the plan's question and scale, attention checks
    config.js             this study's question, scale, stimuli and orders (written from the set)
    videos/<id>.mp4       the stimulus videos (copied from the set, checksums verified)
    manifest.csv          the set's manifest, for provenance
    vendor/               jsPsych 8.3.0 and two plugins from the npm registry, with their MIT licence
    README.txt            how to run it locally, on Pavlovia and on JATOS

Each participant's answers are saved as a CSV in dynmodel's ratings schema — one row per
rated video with ``participant``, ``speaker``, ``manipulation``, ``level`` and ``rating``
(see :func:`dynmodel.ratings.read_ratings`) plus the trial, response time, the question and the
attention checks passed — which ``dynmodel ratings`` analyses. Every path in the folder is
relative to it: it can be copied, zipped and hosted anywhere.

Examples
--------
>>> from dynmodel.experiment.online import scale_values
>>> scale_values({"scale": [1, 7]})
[1, 2, 3, 4, 5, 6, 7]
"""

from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import pandas as pd

from .. import __version__
from .._validation import check_int, check_type
from ..io import store
from ..rendering.stimuli import read_rating, sha256

__all__ = ["write_experiment", "read_stimulus_set", "scale_values", "VENDORED"]

VENDORED = ("jspsych.min.js", "jspsych.css", "plugin-html-button-response.min.js",
            "plugin-video-button-response.min.js", "LICENSE")

CONSENT = (
    "<p>In this study you will watch short videos of people speaking and answer one question "
    "about each. It takes a few minutes. Your answers are anonymous and are used for research "
    "only. You may stop at any time by closing this window.</p>"
    "<p>Please use headphones or speakers: the videos have sound.</p>"
)
INSTRUCTIONS = ("<p>Watch each video to the end; the answer buttons become active when it has "
                "finished. There are no right or wrong answers: go with your first impression.</p>")
DEBRIEF = "<p>The videos were made by changing the timing of real recordings.</p>"


def scale_values(rating: dict) -> list[int]:
    """Every answer of a rating scale, from its ``[lowest, highest]``.

    Parameters
    ----------
    rating : dict
        A plan's ``[rating]`` table (at least ``scale``).

    Returns
    -------
    list of int

    Examples
    --------
    >>> scale_values({"scale": [0, 4]})
    [0, 1, 2, 3, 4]
    """
    lo, hi = rating["scale"]
    return list(range(int(lo), int(hi) + 1))


def read_stimulus_set(folder) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """Read and check a stimulus set folder: its manifest, orders and plan.

    Parameters
    ----------
    folder : path-like
        A folder written by :func:`dynmodel.rendering.make_stimulus_set`.

    Returns
    -------
    manifest, orders : DataFrame
    plan : dict
        The set's ``plan.json``.

    Raises
    ------
    FileNotFoundError
        When the folder or one of its files is missing.
    ValueError
        When a video does not match its checksum in the manifest.

    Examples
    --------
    >>> read_stimulus_set(".")
    Traceback (most recent call last):
    ...
    FileNotFoundError: '.' is not a stimulus set: it has no ['manifest.csv', 'orders.csv', 'plan.json'] (make one with 'dynmodel stimuli' or 'dynmodel demo').
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"No such stimulus set folder: {str(folder)!r}.")
    need = [folder / n for n in ("manifest.csv", "orders.csv", "plan.json")]
    missing = [p.name for p in need if not p.exists()]
    if missing:
        raise FileNotFoundError(f"{str(folder)!r} is not a stimulus set: it has no {missing} (make one "
                                "with 'dynmodel stimuli' or 'dynmodel demo').")
    manifest = pd.read_csv(folder / "manifest.csv", keep_default_na=False, dtype={"level": str})
    orders = pd.read_csv(folder / "orders.csv", keep_default_na=False)
    plan = json.loads((folder / "plan.json").read_text())
    problems = []
    for _, row in manifest.iterrows():
        video = folder / row["video_file"]
        if not video.exists():
            problems.append(f"{row['stimulus_id']}: no video {row['video_file']!r}")
        elif sha256(video) != row["video_sha256"]:
            problems.append(f"{row['stimulus_id']}: {row['video_file']!r} differs from the manifest's checksum")
    unknown = sorted(set(orders["stimulus_id"]) - set(manifest["stimulus_id"]))
    if unknown:
        problems.append(f"orders.csv names stimuli the manifest lacks: {unknown}")
    if problems:
        raise ValueError(f"stimulus set {str(folder)!r} is not intact:\n" + "\n".join(f"  - {p}" for p in problems))
    return manifest, orders, plan


def _experiment_options(plan: dict, title, consent, instructions, debrief, attention_checks) -> dict:
    def given(name, value, default):
        return check_type(name, default if value is None else value, str)

    return {
        "title": given("title", title, plan.get("name") or "Rating study"),
        "consent_html": given("consent", consent, CONSENT),
        "instructions_html": given("instructions", instructions, INSTRUCTIONS),
        "debrief_html": given("debrief", debrief, DEBRIEF),
        "attention_checks": check_int("attention_checks", 2 if attention_checks is None else attention_checks,
                                      low=0, high=10),
    }


def _level(text: str):
    return float(text) if text not in ("", None) else None


def write_experiment(stimulus_set, output, question: str | None = None, scale=None, low: str | None = None,
                     high: str | None = None, title: str | None = None, attention_checks: int | None = None,
                     consent: str | None = None, instructions: str | None = None, debrief: str | None = None,
                     must_watch: bool = True) -> Path:
    """Write a self-contained jsPsych rating study of a stimulus set.

    Parameters
    ----------
    stimulus_set : path-like
        The stimulus set's folder (it has ``manifest.csv``, ``orders.csv`` and ``plan.json``).
    output : path-like
        The experiment's folder: new, empty, or an earlier experiment (replaced whole). It appears
        only when complete.
    question, scale, low, high : optional
        What participants are asked, overriding the plan's ``[rating]`` table: the question, the
        scale as ``(lowest, highest)`` whole numbers, and what its two ends mean. Without a
        ``[rating]`` table in the plan, all four are needed.
    title : str, optional
        Shown on the consent page (default: the plan's ``name``).
    attention_checks : int, optional
        How many attention checks ("please press 3") are spread through the trials (default 2).
    consent, instructions, debrief : str, optional
        HTML for the consent page (your ethics committee's information sheet), the instructions
        before the first video and the page at the end; the defaults are short generic texts.
    must_watch : bool
        The answer buttons wait until the video has played to the end (default True).

    Returns
    -------
    pathlib.Path
        The experiment's ``index.html``.

    Examples
    --------
    >>> write_experiment("no/such/set", "exp")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such stimulus set folder: 'no/such/set'.
    """
    manifest, orders, plan = read_stimulus_set(stimulus_set)
    rating = dict(plan.get("rating") or {})
    rating.update({k: v for k, v in {"question": question, "low": low, "high": high}.items() if v is not None})
    if scale is not None:
        rating["scale"] = list(scale)
    if not rating:
        raise ValueError("the stimulus set's plan says nothing about what participants are asked: add a "
                         "[rating] table (question, scale, low, high) to the plan, or give question=, "
                         "scale=, low= and high= (--question, --scale, --low, --high).")
    rating = read_rating(rating)
    options = _experiment_options(plan, title, consent, instructions, debrief, attention_checks)
    output = Path(output)
    source = Path(stimulus_set).resolve()
    if output.resolve() == source or source in output.resolve().parents:
        raise ValueError(f"Invalid value for 'output': {str(output)!r} is inside the stimulus set; "
                         "write the experiment to a folder of its own.")
    if output.exists() and (not output.is_dir() or (any(output.iterdir()) and not (output / "config.js").exists())):
        raise ValueError(f"Invalid value for 'output': {str(output)!r} exists and is not an earlier "
                         "experiment; choose a new folder.")
    stimuli = {}
    for _, row in manifest.iterrows():
        stimuli[row["stimulus_id"]] = {
            "video_file": f"videos/{row['stimulus_id']}.mp4",
            "speaker": row.get("speaker") or row["source_sequence"],
            "source_sequence": row["source_sequence"],
            "manipulation": row["manipulation"],
            "level": _level(row["level"]),
        }
    order_lists = [list(g.sort_values("trial")["stimulus_id"]) for _, g in orders.groupby("participant")]
    config = {
        "title": options["title"], "question": rating["question"],
        "scale": {"values": scale_values(rating), "low": rating["low"], "high": rating["high"]},
        "consent_html": options["consent_html"], "instructions_html": options["instructions_html"],
        "debrief_html": options["debrief_html"], "attention_checks": options["attention_checks"],
        "response_allowed_while_playing": not bool(must_watch), "n_trials": len(manifest),
        "stimuli": stimuli, "orders": order_lists, "dynmodel_version": __version__,
    }
    static = resources.files("dynmodel.experiment") / "static"
    vendor = resources.files("dynmodel.experiment") / "vendor"
    with store.atomic_path(output, directory=True) as tmp:
        (tmp / "vendor").mkdir()
        for name in VENDORED:
            (tmp / "vendor" / name).write_bytes((vendor / name).read_bytes())
        (tmp / "experiment.js").write_bytes((static / "experiment.js").read_bytes())
        page = (static / "index.html").read_text().replace("{{TITLE}}", _html_text(options["title"]))
        (tmp / "index.html").write_text(page)
        (tmp / "config.js").write_text(
            "// written by dynmodel " + __version__ + " from a stimulus set; see README.txt\n"
            "window.DYNMODEL_EXPERIMENT = " + json.dumps(config, indent=1) + ";\n")
        (tmp / "videos").mkdir()
        for _, row in manifest.iterrows():
            shutil.copyfile(Path(stimulus_set) / row["video_file"], tmp / "videos" / f"{row['stimulus_id']}.mp4")
        manifest.to_csv(tmp / "manifest.csv", index=False)
        (tmp / "README.txt").write_text(_readme(options["title"], len(manifest), len(order_lists)))
    return output / "index.html"


def _html_text(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _readme(title: str, n: int, n_orders: int) -> str:
    return f"""{title}: a rating study written by dynmodel {__version__}

{n} videos; {n_orders} counterbalanced presentation order(s). Everything is in this folder and every
path is relative to it.

Run it on this computer: open index.html in a browser (Chrome, Firefox, Edge, Safari), or serve the
folder (python -m http.server) and open http://localhost:8000/?participant=1 . The participant number
chooses the order: participant N sees order ((N - 1) mod {n_orders}) + 1. Without ?participant= the
study asks for the number. At the end the ratings are downloaded as ratings_<participant>_<time>.csv.

Online: upload the folder as it is (Pavlovia: as an HTML/jsPsych project; JATOS: as a study's
assets, with index.html as the component's file; there the ratings go to the JATOS server).
Give each participant a link with ?participant=N.

Analyse:  dynmodel ratings ratings_*.csv -o ratings_report/

jsPsych (MIT licence) is in vendor/, with its licence.
"""
