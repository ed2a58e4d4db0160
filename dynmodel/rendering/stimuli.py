"""Stimulus sets: a plan in, a folder of videos, a manifest and counterbalanced orders out.

A *plan* says which sequences to manipulate, how, and at which levels — speakers × manipulation
× levels — and how many participants will see them. It is a dict, a TOML file or a CSV file that
a researcher writes::

    name = "timing study"
    participants = 12
    seed = 1
    design = "balanced_latin"   # or "latin", "random"

    [[stimulus]]
    sequences = ["lbbc2a", "bbaf2n"]
    manipulation = "exaggerate"
    levels = [0.5, 1.0, 1.5]
    component = "timing"        # any other key is passed on as a parameter

    [[stimulus]]
    sequences = ["bbaf2n"]
    manipulation = "transfer"
    timing_from = "lbbc2a"

(a CSV plan has one row per stimulus with columns ``sequence``, ``manipulation``, ``level`` and
any parameters). :func:`make_stimulus_set` runs it: a *manipulator* you give — a function
``spec -> manipulated dataset`` (the dynamics model, or simple time maps) — makes each stimulus's
trajectories and time map, :func:`dynmodel.rendering.render_sequence` draws it, and the folder gets::

    videos/<id>.mp4, videos/<id>.wav        the stimuli (H.264 + AAC; 16-bit WAV)
    datasets/<id>.nc                        the manipulated dataset each was rendered from
    manifest.csv                            one row per stimulus, with sha256 of every file
    plan.toml                               the plan, one [[stimulus]] per stimulus (re-runnable)
    orders.csv                              participant, trial, stimulus_id (long format)
    conditions/participant_01.csv ...       one PsychoPy conditions file per participant

The conditions files have one row per trial in presentation order and columns that are valid
Python identifiers (``trial``, ``stimulus_id``, ``video_file``, ``audio_file``, ...), which is what
PsychoPy's ``data.importConditions`` requires. Every path in the manifest, the conditions files
and ``plan.json`` is relative to the set's folder (``source_file`` is the source video's file
name only; each ``datasets/<id>.nc`` holds its source video's path relative to ``datasets/`` when
the video lies in the folder holding the set, its file name otherwise, and rendering it again
resolves it from there), so a set copied to another machine still works and
holds no machine paths; an experiment saved in the set's
folder finds the videos. ``dynmodel experiment`` turns a set into an online (jsPsych) study.

A plan may also say what participants are asked (used by :mod:`dynmodel.experiment`)::

    [rating]
    question = "How natural does this face's movement look?"
    scale = [1, 7]                        # the lowest and highest answer (whole numbers)
    low = "not at all natural"            # what the ends of the scale mean
    high = "completely natural"

Examples
--------
>>> from dynmodel.rendering.stimuli import read_plan, balanced_latin_square
>>> plan = read_plan({"participants": 4, "seed": 1, "stimulus": [
...     {"sequences": ["s1"], "manipulation": "exaggerate", "levels": [0.5, 1.5]},
...     {"sequences": ["s1"], "manipulation": "transfer", "timing_from": "s2"}]})
>>> [s.stimulus_id for s in plan.stimuli]
['s1_exaggerate_0p5', 's1_exaggerate_1p5', 's1_transfer_from_s2']
>>> balanced_latin_square(4).tolist()
[[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
"""

from __future__ import annotations

import csv
import hashlib
import json
import keyword
import os
import re
import tomllib
import unicodedata
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .. import __version__
from .. import _dims as D
from .._validation import check_option
from ..io import store
from ..schema import validate
from .sequence import render_sequence

__all__ = [
    "StimulusSpec",
    "StimulusPlan",
    "StimulusSet",
    "read_plan",
    "latin_square",
    "balanced_latin_square",
    "presentation_orders",
    "make_stimulus_set",
    "sha256",
    "read_rating",
    "plan_to_toml",
]

DESIGNS = ("balanced_latin", "latin", "random")
_RESERVED = {"sequence", "sequences", "manipulation", "level", "levels", "stimulus_id"}


@dataclass(frozen=True)
class StimulusSpec:
    """One stimulus to make: a sequence, a manipulation and its parameters.

    Parameters
    ----------
    stimulus_id : str
        The stimulus's unique name (its file stem).
    sequence : str
        The sequence it is made from.
    manipulation : str
        What is done to it (e.g. ``"exaggerate"``, ``"mean"``, ``"transfer"``).
    parameters : dict
        The manipulation's parameters (e.g. ``level``, ``part``, ``timing_from``).

    Examples
    --------
    >>> spec = StimulusSpec("s1_x1.5", "s1", "exaggerate", {"level": 1.5, "part": "timing"})
    >>> spec.level, spec.parameters["part"]
    (1.5, 'timing')
    """

    stimulus_id: str
    sequence: str
    manipulation: str
    parameters: dict = field(default_factory=dict)

    @property
    def level(self):
        """The manipulation level (e.g. α of an exaggeration), or None.

        Examples
        --------
        >>> StimulusSpec("a", "s1", "mean").level is None
        True
        """
        return self.parameters.get("level")


@dataclass
class StimulusPlan:
    """The stimuli to make and how many participants see them, in which design.

    Parameters
    ----------
    stimuli : list of StimulusSpec
        The stimuli.
    participants : int
        Number of presentation orders to make.
    seed : int
        Seed of the orders' randomisation.
    design : {"balanced_latin", "latin", "random"}
        How orders are counterbalanced (see :func:`presentation_orders`).
    name : str
        The set's name.
    mode : {"auto", "retime", "synthesis"}
        How every stimulus is rendered.
    rating : dict
        The rating question and scale the experiment shows.

    Examples
    --------
    >>> plan = read_plan({"participants": 4, "stimulus": [
    ...     {"sequence": "s1", "manipulation": "exaggerate", "level": 1.5},
    ...     {"sequence": "s2", "manipulation": "mean"}]})
    >>> plan.participants, [s.manipulation for s in plan.stimuli]
    (4, ['exaggerate', 'mean'])
    """

    stimuli: list[StimulusSpec]
    participants: int = 1
    seed: int = 0
    design: str = "balanced_latin"
    name: str = "stimuli"
    mode: str = "auto"
    rating: dict = field(default_factory=dict)

    def to_dataframe(self) -> pd.DataFrame:
        """One row per stimulus: id, sequence, manipulation, parameters (as JSON).

        Returns
        -------
        pandas.DataFrame
            Columns ``stimulus_id``, ``sequence``, ``manipulation``, ``parameters``.

        Examples
        --------
        >>> plan = read_plan({"participants": 4, "stimulus": [
        ...     {"sequence": "s1", "manipulation": "exaggerate", "level": 1.5},
        ...     {"sequence": "s2", "manipulation": "mean"}]})
        >>> plan.to_dataframe().columns.tolist()
        ['stimulus_id', 'sequence', 'manipulation', 'parameters']
        """
        return pd.DataFrame(
            [{"stimulus_id": s.stimulus_id, "sequence": s.sequence, "manipulation": s.manipulation,
              "parameters": json.dumps(s.parameters, sort_keys=True)} for s in self.stimuli]
        )


def _id_part(value) -> str:
    if isinstance(value, float) and value.is_integer():
        value = f"{value:.1f}"
    text = unicodedata.normalize("NFC", str(value)).replace(".", "p").replace("-", "m")
    return re.sub(r"[^\w]+", "_", text).strip("_")  # letters of any script are kept: Zoë and Zoé differ


def _stimulus_id(sequence: str, manipulation: str, params: dict) -> str:
    parts = [sequence, manipulation]
    if params.get("level") is not None:
        parts.append(_id_part(params["level"]))
    if params.get("timing_from"):
        parts += ["from", params["timing_from"]]
    return "_".join(_id_part(p) for p in parts)


def _expand(entry: Mapping) -> list[StimulusSpec]:
    if "manipulation" not in entry:
        raise ValueError(f"plan entry {dict(entry)} has no 'manipulation'.")
    seqs = entry.get("sequences", entry.get("sequence"))
    if seqs is None:
        raise ValueError(f"plan entry {dict(entry)} names no 'sequences'.")
    seqs = [seqs] if isinstance(seqs, str) else list(seqs)
    levels = entry.get("levels", entry.get("level"))
    levels = [None] if levels is None or (isinstance(levels, float) and np.isnan(levels)) else (
        list(levels) if isinstance(levels, list | tuple) else [levels])
    extra = {k: v for k, v in entry.items() if k not in _RESERVED and not _is_missing(v)}
    out = []
    for seq in seqs:
        for level in levels:
            params = dict(extra)
            if level is not None:
                try:
                    params["level"] = float(level)
                except (TypeError, ValueError):
                    raise ValueError(f"plan entry for sequence {seq!r}: 'level' must be a number (e.g. 1.5 for "
                                     f"an exaggeration by 1.5), got {level!r}; write the number.") from None
            manip = str(entry["manipulation"])
            sid = entry.get("stimulus_id") or _stimulus_id(str(seq), manip, params)
            out.append(StimulusSpec(str(sid), str(seq), manip, params))
    return out


def _is_missing(v) -> bool:
    return v is None or (isinstance(v, float) and np.isnan(v)) or v == ""


def read_plan(plan) -> StimulusPlan:
    """Read a stimulus plan from a dict, a TOML file or a CSV file (see the module docstring).

    Parameters
    ----------
    plan : dict, str or path-like, or StimulusPlan
        A dict with a ``stimulus`` list (and optionally ``participants``, ``seed``, ``design``,
        ``name``, ``mode``); a ``.toml`` file of the same; or a ``.csv`` file with one row per
        stimulus (``sequence``, ``manipulation``, optional ``level`` and parameter columns).

    Returns
    -------
    StimulusPlan

    Examples
    --------
    >>> plan = read_plan({"participants": 4, "stimulus": [
    ...     {"sequence": "s1", "manipulation": "exaggerate", "level": 1.5},
    ...     {"sequence": "s2", "manipulation": "mean"}]})
    >>> plan.design, len(plan.stimuli)
    ('balanced_latin', 2)
    """
    if isinstance(plan, StimulusPlan):
        return plan
    if isinstance(plan, str | os.PathLike):
        path = Path(plan)
        if not path.exists():
            raise FileNotFoundError(f"No such plan file: {str(path)!r}.")
        if path.suffix == ".toml":
            plan = tomllib.loads(path.read_text())
        elif path.suffix == ".csv":
            rows = pd.read_csv(path).to_dict("records")
            plan = {"stimulus": rows}
        else:
            raise ValueError(f"Invalid value for 'plan': a plan file must end in '.toml' or '.csv', "
                             f"got {str(path)!r}.")
    if not isinstance(plan, Mapping):
        raise TypeError(f"'plan' must be a dict, a path or a StimulusPlan, got {type(plan).__name__}.")
    entries = plan.get("stimulus", plan.get("stimuli"))
    if not entries:
        raise ValueError("the plan has no stimuli: give a 'stimulus' list of entries.")
    specs = [s for entry in entries for s in _expand(entry)]
    ids = [s.stimulus_id for s in specs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ValueError(f"the plan makes the same stimulus id more than once: {dup}.")
    design = check_option("design", plan.get("design", "balanced_latin"), DESIGNS)
    participants = int(plan.get("participants", 1))
    if participants < 1:
        raise ValueError(f"Invalid value for 'participants': must be at least 1, got {participants}.")
    return StimulusPlan(stimuli=specs, participants=participants, seed=int(plan.get("seed", 0)),
                        design=design, name=str(plan.get("name", "stimuli")),
                        mode=str(plan.get("mode", "auto")), rating=read_rating(plan.get("rating", {})))


RATING_KEYS = ("question", "scale", "low", "high")


def read_rating(rating) -> dict:
    """Check a plan's ``[rating]`` table: the question participants answer and its scale.

    Parameters
    ----------
    rating : dict
        ``question`` (text), ``scale`` (``[lowest, highest]`` whole numbers, 2 to 11 points),
        ``low`` and ``high`` (what the ends mean). An empty dict means the plan asks nothing.

    Returns
    -------
    dict
        The same keys, checked, with ``scale`` a list of two integers.

    Examples
    --------
    >>> read_rating({"question": "How natural?", "scale": [1, 7], "low": "not at all", "high": "very"})
    {'question': 'How natural?', 'scale': [1, 7], 'low': 'not at all', 'high': 'very'}
    """
    from .._validation import check_int, check_option, check_type

    check_type("rating", rating, Mapping, "a table (question, scale, low, high)")
    if not rating:
        return {}
    for key in rating:
        check_option("rating key", key, RATING_KEYS)
    missing = [k for k in RATING_KEYS if k not in rating]
    if missing:
        raise ValueError(f"the plan's [rating] table lacks {missing}: give question, scale = [lowest, "
                         f"highest], low and high.")
    out = {k: check_type(f"rating.{k}", rating[k], str) for k in ("question", "low", "high")}
    scale = check_type("rating.scale", rating["scale"], list | tuple, "a list [lowest, highest]")
    if len(scale) != 2:
        raise ValueError(f"Invalid value for 'rating.scale': give [lowest, highest], got {list(scale)!r}.")
    lo = check_int("rating.scale[0]", scale[0])
    hi = check_int("rating.scale[1]", scale[1], low=lo + 1, high=lo + 10)
    return {"question": out["question"], "scale": [lo, hi], "low": out["low"], "high": out["high"]}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return json.dumps(str(value))  # a TOML basic string is a JSON string


def plan_to_toml(plan) -> str:
    """A plan as TOML text that :func:`read_plan` reads back (one ``[[stimulus]]`` per stimulus).

    Parameters
    ----------
    plan : dict, path or StimulusPlan

    Returns
    -------
    str

    Examples
    --------
    >>> plan = read_plan({"participants": 2, "stimulus": [
    ...     {"sequences": ["s1"], "manipulation": "exaggerate", "levels": [0.5, 1.5]}]})
    >>> again = read_plan(tomllib.loads(plan_to_toml(plan)))
    >>> [s.stimulus_id for s in again.stimuli] == [s.stimulus_id for s in plan.stimuli]
    True
    """
    plan = read_plan(plan)
    lines = [f"# a stimulus plan (dynmodel {__version__}); see dynmodel.rendering.stimuli.read_plan",
             f"name = {_toml_value(plan.name)}", f"participants = {plan.participants}",
             f"seed = {plan.seed}", f"design = {_toml_value(plan.design)}", f"mode = {_toml_value(plan.mode)}"]
    if plan.rating:
        lines += ["", "[rating]"] + [f"{k} = {_toml_value(v)}" for k, v in plan.rating.items()]
    for spec in plan.stimuli:
        lines += ["", "[[stimulus]]", f"stimulus_id = {_toml_value(spec.stimulus_id)}",
                  f"sequences = [{_toml_value(spec.sequence)}]", f"manipulation = {_toml_value(spec.manipulation)}"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in sorted(spec.parameters.items())]
    return "\n".join(lines) + "\n"


def latin_square(n: int) -> np.ndarray:
    """The cyclic Latin square of order ``n``: row ``r`` is ``r, r+1, ..., r-1`` (mod n).

    Parameters
    ----------
    n : int
        Number of conditions (at least 1).

    Returns
    -------
    numpy.ndarray
        ``(n, n)`` integers; each condition once in every row and every column.

    Examples
    --------
    >>> latin_square(3).tolist()
    [[0, 1, 2], [1, 2, 0], [2, 0, 1]]
    """
    if n < 1:
        raise ValueError(f"Invalid value for 'n': must be at least 1, got {n}.")
    return (np.arange(n)[:, None] + np.arange(n)[None, :]) % n


def balanced_latin_square(n: int) -> np.ndarray:
    """A Williams design: each condition once per position and after every other equally often.

    For even ``n`` the ``n`` rows balance first-order carry-over (each ordered pair of
    neighbours exactly once); for odd ``n`` that needs ``2n`` rows, the square and its mirror.

    Parameters
    ----------
    n : int
        Number of conditions (at least 1).

    Returns
    -------
    numpy.ndarray
        ``(n, n)`` for even ``n``, ``(2n, n)`` for odd ``n``; rows are presentation orders.

    References
    ----------
    Williams, E. J. (1949). Experimental designs balanced for the estimation of residual effects
    of treatments. Australian Journal of Scientific Research A 2(2), 149-168.

    Examples
    --------
    >>> balanced_latin_square(4).tolist()
    [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    >>> balanced_latin_square(3).shape
    (6, 3)
    """
    if n < 1:
        raise ValueError(f"Invalid value for 'n': must be at least 1, got {n}.")
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    square = (np.asarray(first)[None, :] + np.arange(n)[:, None]) % n
    return square if n % 2 == 0 else np.vstack([square, square[:, ::-1]])


def presentation_orders(n_stimuli: int, participants: int, design: str = "balanced_latin",
                        seed: int = 0) -> np.ndarray:
    """Order of the stimuli for every participant, ``(participant, trial)`` of stimulus indices.

    The rows of a (balanced) Latin square go to participants in turn, so every complete block of
    participants is counterbalanced; which stimulus plays which symbol of the square is drawn
    with ``numpy.random.default_rng(seed)``. ``"random"`` gives each participant an independent
    random order.

    Parameters
    ----------
    n_stimuli : int
        Number of stimuli.
    participants : int
        Number of participants (one order each).
    design : {"balanced_latin", "latin", "random"}
        The counterbalancing design.
    seed : int
        Seed of the random labelling (or of the random orders).

    Returns
    -------
    numpy.ndarray
        ``(participant, trial)`` stimulus indices.

    Examples
    --------
    >>> orders = presentation_orders(4, participants=8, seed=0)
    >>> orders.shape, sorted(orders[0].tolist())
    ((8, 4), [0, 1, 2, 3])
    >>> bool((orders[:4] == orders[4:]).all())  # the square repeats for the second block of four
    True
    """
    check_option("design", design, DESIGNS)
    if n_stimuli < 1 or participants < 1:
        raise ValueError(f"'n_stimuli' and 'participants' must be at least 1, got {n_stimuli} and "
                         f"{participants}.")
    rng = np.random.default_rng(seed)
    if design == "random":
        return np.stack([rng.permutation(n_stimuli) for _ in range(participants)])
    square = balanced_latin_square(n_stimuli) if design == "balanced_latin" else latin_square(n_stimuli)
    labels = rng.permutation(n_stimuli)
    return labels[square[np.arange(participants) % len(square)]]


def sha256(path) -> str:
    """SHA-256 hex digest of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class StimulusSet:
    """A written stimulus set: its folder, manifest and presentation orders.

    Parameters
    ----------
    folder : pathlib.Path
        The set's folder.
    manifest : pandas.DataFrame
        One row per stimulus (file, checksum, sequence, manipulation, parameters).
    orders : pandas.DataFrame
        One row per participant and trial.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import pandas as pd
    >>> s = StimulusSet(pathlib.Path(tempfile.mkdtemp()), pd.DataFrame(), pd.DataFrame())
    >>> s.conditions_files  # nothing written in this empty folder
    []
    """

    folder: Path
    manifest: pd.DataFrame
    orders: pd.DataFrame

    @property
    def conditions_files(self) -> list[Path]:
        """The per-participant PsychoPy conditions files (``conditions/participant_*.csv``).

        Examples
        --------
        >>> import pathlib, tempfile
        >>> import pandas as pd
        >>> folder = pathlib.Path(tempfile.mkdtemp())
        >>> (folder / "conditions").mkdir()
        >>> _ = (folder / "conditions" / "participant_01.csv").write_text("file")
        >>> [p.name for p in StimulusSet(folder, pd.DataFrame(), pd.DataFrame()).conditions_files]
        ['participant_01.csv']
        """
        return sorted((self.folder / "conditions").glob("participant_*.csv"))


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    bad = [c for c in df.columns if not str(c).isidentifier() or keyword.iskeyword(str(c))]
    if bad:  # PsychoPy's importConditions refuses such columns
        raise ValueError(f"column names {bad} are not valid Python identifiers.")
    with store.atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, quoting=csv.QUOTE_MINIMAL)


def _one_sequence(ds: xr.Dataset, spec: StimulusSpec) -> str:
    names = [str(n) for n in ds[D.SEQUENCE].values]
    if len(names) == 1:
        return names[0]
    if spec.sequence in names:
        return spec.sequence
    raise ValueError(f"the manipulator returned sequences {names} for stimulus {spec.stimulus_id!r}; "
                     f"expected one, or one named {spec.sequence!r}.")


#: how far above ``datasets/`` an archived source may lie and keep a relative path: the set's
#: folder and the folder holding it, the study's (``../../videos/x.mp4``)
_UP_LEVELS = 2


def _relative_source(ds: xr.Dataset, folder: Path) -> xr.Dataset:
    """The dataset with its source video's path relative to ``folder`` (where it is archived).

    A set holds no machine paths. A source within ``_UP_LEVELS`` folders above ``folder`` (the
    study's folder, holding both the videos and the set) keeps its path relative to ``folder``: moved or
    shared with the videos in the same relative place, rendering the archived dataset finds them
    (relative sources are resolved against the dataset file's folder,
    :func:`dynmodel.rendering.sequence.source_path`). A source further away keeps its file name
    only (the video put beside the dataset file is found).
    """
    def rel(path):
        if not path or not os.path.isabs(path):
            return path
        try:
            relative = Path(os.path.relpath(path, os.path.abspath(folder)))
        except ValueError:  # another drive (Windows): no relative path exists
            return Path(path).name
        if relative.parts[:_UP_LEVELS + 1].count("..") > _UP_LEVELS:
            return Path(path).name
        return relative.as_posix()

    sources = [rel(str(v)) for v in np.atleast_1d(ds[D.SOURCE].values)]
    out = ds.copy()
    out[D.SOURCE] = (ds[D.SOURCE].dims, np.array(sources, dtype=object).reshape(ds[D.SOURCE].shape))
    out[D.SOURCE].attrs = {**ds[D.SOURCE].attrs, "relative_to": "the folder of this file"}
    return out


def make_stimulus_set(plan, manipulator: Callable[[StimulusSpec], xr.Dataset], folder,
                      synthesiser=None, mode: str | None = None, flow: str = "dis",
                      progress: bool = True, max_sd: float = 4.0, clamp: bool = False) -> StimulusSet:
    """Make every stimulus of a plan, with its manifest and counterbalanced orders.

    Parameters
    ----------
    plan : dict, path or StimulusPlan
        See :func:`read_plan`.
    manipulator : callable
        ``manipulator(spec) -> xarray.Dataset``: a ``manipulated`` dataset holding the stimulus's
        sequence (one sequence, or one named ``spec.sequence``). This is where the dynamics model
        (or a hand-made time map) comes in.
    folder : path-like
        Where the set is written. It must be new, empty, or an earlier stimulus set (which is
        replaced whole); the set appears there only when complete.
    synthesiser : optional
        Face model(s) for stimuli that need synthesis (see :func:`~dynmodel.rendering.render_sequence`).
    mode : {'auto', 'retime', 'synthesis'}, optional
        Overrides the plan's ``mode``.
    flow : str
        Optical flow method for retiming.
    progress : bool
        Show a progress bar over the stimuli.
    max_sd : float
        How far, in standard deviations of each face-model parameter, a stimulus's face may go
        from the model's mean (and beyond its source's own frames) before an
        :class:`~dynmodel.exceptions.ExtrapolationWarning` (see
        :func:`~dynmodel.rendering.render_sequence`). Each stimulus's largest distance is in the
        manifest's ``largest_sd_from_mean`` column.
    clamp : bool
        Clip the parameters at that limit instead of drawing an extrapolated face; what was
        clipped is in the manifest's ``clamped`` column (empty where nothing was).

    Returns
    -------
    StimulusSet

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from dynmodel import data
    >>> from dynmodel.rendering import manipulated_dataset
    >>> source = str(data.grid_video_path("lbbc2a"))
    >>> def slow_down(spec):  # a hand-made time map: the first 8 frames at half speed
    ...     return manipulated_dataset({spec.sequence: np.zeros((8, 2))},
    ...                                {spec.sequence: np.linspace(0.0, 3.5, 8)}, fps=25.0,
    ...                                sources={spec.sequence: source}, manipulation="timing slowed x2")
    >>> plan = {"participants": 2, "stimulus": [{"sequence": "lbbc2a", "manipulation": "slow"}]}
    >>> stimuli = make_stimulus_set(plan, slow_down, tempfile.mkdtemp(), progress=False)
    >>> len(stimuli.manifest), len(stimuli.conditions_files)
    (1, 2)
    """
    from tqdm.auto import tqdm

    from .._validation import check_range, check_type

    plan = read_plan(plan)
    max_sd = check_range("max_sd", max_sd, 0.0, None, low_inclusive=False)
    check_type("clamp", clamp, (bool, np.bool_))
    if not callable(manipulator):
        raise TypeError(f"'manipulator' must be callable spec -> dataset, got {type(manipulator).__name__}.")
    folder = Path(folder)
    if folder.exists() and any(folder.iterdir()) and not (folder / "manifest.csv").exists():
        raise ValueError(f"Invalid value for 'folder': {str(folder)!r} is not empty and is not a "
                         "stimulus set; choose a new folder.")
    mode = mode or plan.mode
    rows = []
    with store.atomic_path(folder, directory=True) as tmp:
        for spec in tqdm(plan.stimuli, desc="stimuli", unit="stimulus", disable=not progress, leave=False):
            ds = manipulator(spec)
            if not isinstance(ds, xr.Dataset):
                raise TypeError(f"the manipulator returned {type(ds).__name__} for "
                                f"{spec.stimulus_id!r}; expected a manipulated xarray.Dataset.")
            validate(ds, "manipulated", where=f"stimulus {spec.stimulus_id!r}")
            name = _one_sequence(ds, spec)
            one = ds.sel({D.SEQUENCE: [name]})
            store.save_dataset(_relative_source(one, Path(folder) / "datasets"),
                               tmp / "datasets" / f"{spec.stimulus_id}.nc", kind="manipulated")
            out = render_sequence(one, name, mode=mode, synthesiser=synthesiser, flow=flow, max_sd=max_sd,
                                  clamp=bool(clamp))
            paths = out.write(tmp / "videos", spec.stimulus_id)
            rel_video = f"videos/{spec.stimulus_id}.mp4"
            rel_audio = f"videos/{spec.stimulus_id}.wav" if paths["audio"] else ""
            rows.append({
                "stimulus_id": spec.stimulus_id,
                "source_sequence": spec.sequence,
                "speaker": out.attrs.get("speaker", ""),
                "source_file": Path(out.source).name if out.source else "",  # no machine paths
                "manipulation": spec.manipulation,
                "level": spec.level if spec.level is not None else "",
                "parameters": json.dumps(spec.parameters, sort_keys=True),
                "manipulation_detail": out.manipulation,
                "render_mode": out.mode,
                "control": out.attrs.get("control", ""),
                "largest_mouth_change_px": round(out.attrs["largest_mouth_change_px"], 3)
                if "largest_mouth_change_px" in out.attrs else "",
                "largest_timing_change_ms": round(out.attrs["largest_timing_change_ms"], 3),
                "largest_sd_from_mean": round(out.attrs["largest_sd_from_mean"], 3)
                if "largest_sd_from_mean" in out.attrs else "",
                "clamped": out.attrs.get("clamped", ""),
                "n_frames": out.n_frames,
                "fps": out.fps,
                "duration_s": round(out.duration, 6),
                "video_file": rel_video,
                "video_sha256": sha256(paths["video"]),
                "audio_file": rel_audio,
                "audio_sha256": sha256(paths["audio"]) if paths["audio"] else "",
                "dataset_file": f"datasets/{spec.stimulus_id}.nc",
                "dataset_sha256": sha256(tmp / "datasets" / f"{spec.stimulus_id}.nc"),
            })
        manifest = pd.DataFrame(rows)
        _write_csv(manifest, tmp / "manifest.csv")
        order = presentation_orders(len(rows), plan.participants, plan.design, plan.seed)
        long = []
        width = len(str(plan.participants))
        for p, row in enumerate(order, start=1):
            trials = manifest.iloc[row].reset_index(drop=True)
            cond = pd.DataFrame({
                "trial": np.arange(1, len(row) + 1),
                "stimulus_id": trials["stimulus_id"],
                "video_file": trials["video_file"],
                "audio_file": trials["audio_file"],
                "source_sequence": trials["source_sequence"],
                "manipulation": trials["manipulation"],
                "level": trials["level"],
                "duration_s": trials["duration_s"],
            })
            _write_csv(cond, tmp / "conditions" / f"participant_{p:0{max(2, width)}d}.csv")
            long.append(cond.assign(participant=p)[["participant", "trial", "stimulus_id"]])
        orders = pd.concat(long, ignore_index=True)
        _write_csv(orders, tmp / "orders.csv")
        info = {"name": plan.name, "participants": plan.participants, "seed": plan.seed,
                "design": plan.design, "rating": plan.rating, "dynmodel_version": __version__,
                "plan": plan.to_dataframe().to_dict("records")}
        with store.atomic_path(tmp / "plan.json") as p:
            p.write_text(json.dumps(info, indent=2))
        (tmp / "plan.toml").write_text(plan_to_toml(plan))
    return StimulusSet(folder=folder, manifest=manifest, orders=orders)
