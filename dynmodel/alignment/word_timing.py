"""Word timing of real speech: where the words of each clip start and end, and how well an
alignment carries them from one clip to another.

The bundled GRID clips (Cooke et al. 2006) all say one six-word sentence of the same grammar
(command, colour, preposition, letter, digit, adverb), so the boundaries of their six words are
corresponding moments in every clip: a good common time base maps the seven boundaries of one
clip (the start of each word and the end of the last) onto those of every other clip.
``data/grid/annotations/word_boundaries.csv`` holds the boundaries, found by forced alignment of
the known sentence on each clip's own audio track (``benchmarks/word_boundaries.py``; checked
against GRID's own alignment of ``id2_vcd_swwp2s``).

:func:`boundary_errors` scores an aligned dataset: for each ordered pair (a, b), the boundaries
of a are mapped onto the common time base (the inverse of a's time map) and from there into b
(b's time map); the error is the mean absolute difference from b's own boundaries, in frames.

Examples
--------
>>> bounds = word_boundaries()
>>> sorted(bounds)[:2]
['bbaf2n', 'brbk7n']
>>> bounds["lbbc2a"].round(2).tolist()
[12.25, 17.25, 23.5, 27.75, 35.0, 38.0, 50.75]
>>> grid_sentence("lbbc2a")
['lay', 'blue', 'by', 'c', 'two', 'again']
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd
import xarray as xr

from .. import _dims as D
from .._validation import check_option
from .graph import PEER

__all__ = ["GRID_WORDS", "grid_sentence", "word_table", "word_boundaries", "map_boundaries",
           "boundary_errors"]

#: the six slots of a GRID sentence, in order
GRID_WORDS = ("command", "colour", "preposition", "letter", "digit", "adverb")
_CODES = (
    {"b": "bin", "l": "lay", "p": "place", "s": "set"},
    {"b": "blue", "g": "green", "r": "red", "w": "white"},
    {"a": "at", "b": "by", "i": "in", "w": "with"},
    None,  # the letter itself
    {"z": "zero", "1": "one", "2": "two", "3": "three", "4": "four", "5": "five", "6": "six",
     "7": "seven", "8": "eight", "9": "nine"},
    {"a": "again", "n": "now", "p": "please", "s": "soon"},
)


def grid_sentence(name: str) -> list[str]:
    """The six words a GRID clip says, from its file name (``"lbbc2a"`` or ``"id2_vcd_swwp2s"``).

    Parameters
    ----------
    name : str
        The clip's file stem; its last six characters (after any ``_``) are the sentence code.

    Returns
    -------
    list of str

    Examples
    --------
    >>> grid_sentence("id2_vcd_swwp2s")
    ['set', 'white', 'with', 'p', 'two', 'soon']
    """
    code = str(name).split("_")[-1]
    if len(code) != 6:
        raise ValueError(f"Invalid value for 'name': a GRID sentence code has 6 characters, got {code!r}.")
    words = []
    for slot, (char, table) in enumerate(zip(code.lower(), _CODES)):
        if table is None:
            words.append(char)
        else:
            words.append(table[check_option(f"name (the {GRID_WORDS[slot]} of {code!r})", char, list(table))])
    return words


def word_table() -> pd.DataFrame:
    """The committed word boundaries of the bundled clips, one row per word.

    Returns
    -------
    pandas.DataFrame
        Columns ``clip``, ``position`` (1-6), ``slot``, ``word``, ``start_s``, ``end_s``,
        ``start_frame``, ``end_frame`` (video frames at 25 fps: frame k starts at k / 25 s).

    Examples
    --------
    >>> word_table().shape
    (66, 8)
    """
    path = resources.files("dynmodel") / "data" / "grid" / "annotations" / "word_boundaries.csv"
    with resources.as_file(path) as p:
        return pd.read_csv(p)


def word_boundaries(table: pd.DataFrame | None = None) -> dict[str, np.ndarray]:
    """The seven boundaries of each clip (start of each word, end of the last), in video frames.

    Parameters
    ----------
    table : pandas.DataFrame, optional
        As :func:`word_table` returns (default: the committed one).

    Returns
    -------
    dict of str to ndarray (7,)

    Examples
    --------
    >>> word_boundaries()["id2_vcd_swwp2s"].shape
    (7,)
    """
    table = word_table() if table is None else table
    out = {}
    for clip, rows in table.sort_values(["clip", "position"]).groupby("clip", sort=True):
        out[str(clip)] = np.r_[rows["start_frame"].to_numpy(float), rows["end_frame"].to_numpy(float)[-1]]
    return out


def map_boundaries(aligned: xr.Dataset, source: str, target: str, frames) -> np.ndarray:
    """Frames of ``source`` carried into ``target`` through the common time base.

    Parameters
    ----------
    aligned : xarray.Dataset
        An ``aligned`` dataset (``time_map`` gives each sequence's source frame at every
        reference frame).
    source, target : str
        Sequence names.
    frames : array-like
        Fractional frames of ``source``.

    Returns
    -------
    ndarray
        The corresponding fractional frames of ``target`` (clamped to the ends of the maps).

    Examples
    --------
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> from dynmodel.alignment.common import align_to_common_time_base
    >>> fam = synthetic_family(n_sequences=3, n_frames=30, seed=0)
    >>> al = align_to_common_time_base(fam.trajectories, reference="s1", method="linear")
    >>> map_boundaries(al, "s1", "s1", [3.0, 10.5]).tolist()
    [3.0, 10.5]
    """
    names = [str(n) for n in aligned[D.SEQUENCE].values]
    for what, name in (("source", source), ("target", target)):
        check_option(what, str(name), names)
    h_a = np.asarray(aligned["time_map"].sel({D.SEQUENCE: source}).values, dtype=float)
    h_b = np.asarray(aligned["time_map"].sel({D.SEQUENCE: target}).values, dtype=float)
    ok = np.isfinite(h_a) & np.isfinite(h_b)
    ref = np.arange(len(h_a), dtype=float)[ok]
    on_reference = np.interp(np.asarray(frames, dtype=float), h_a[ok], ref)
    return np.interp(on_reference, ref, h_b[ok])


def boundary_errors(aligned: xr.Dataset, boundaries: dict[str, np.ndarray] | None = None) -> xr.DataArray:
    """Mean absolute word-boundary error of every ordered pair of sequences, in frames.

    Parameters
    ----------
    aligned : xarray.Dataset
        An ``aligned`` dataset whose sequence names are clips of ``boundaries``.
    boundaries : dict, optional
        Boundaries per clip in frames (default: :func:`word_boundaries`).

    Returns
    -------
    xarray.DataArray
        ``(sequence, peer)``: entry (a, b) is the mean over the seven boundaries of
        ``|map(a's boundaries into b) - b's boundaries|``; NaN on the diagonal.

    Examples
    --------
    >>> import numpy as np
    >>> from dynmodel.alignment.synthetic import synthetic_family
    >>> from dynmodel.alignment.common import align_to_common_time_base
    >>> fam = synthetic_family(n_sequences=2, n_frames=30, seed=0)
    >>> al = align_to_common_time_base(fam.trajectories, reference="s1", method="linear")
    >>> n1, n2 = al["n_frames"].values
    >>> b = {"s1": np.array([0.0, n1 - 1.0]), "s2": np.array([0.0, n2 - 1.0])}
    >>> float(boundary_errors(al, b).sel(sequence="s1", peer="s2"))
    0.0
    """
    boundaries = word_boundaries() if boundaries is None else boundaries
    names = [str(n) for n in aligned[D.SEQUENCE].values]
    missing = [n for n in names if n not in boundaries]
    if missing:
        raise ValueError(f"'boundaries' has no word boundaries for the sequences {missing}.")
    err = np.full((len(names), len(names)), np.nan)
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                err[i, j] = np.abs(map_boundaries(aligned, a, b, boundaries[a]) - boundaries[b]).mean()
    return xr.DataArray(err, dims=(D.SEQUENCE, PEER), coords={D.SEQUENCE: names, PEER: names},
                        name="boundary_error", attrs={"units": "frames"})
