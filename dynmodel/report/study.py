"""The ratings that come back from a study: read the participants' files, analyse, report.

``dynmodel ratings`` runs :func:`analyse_ratings_files` on the CSVs that the experiment of
``dynmodel experiment`` downloads (one per participant) or on one combined table in dynmodel's
ratings schema (see :mod:`dynmodel.ratings`). The model itself is
:func:`dynmodel.ratings.fit_ratings_model`.

Examples
--------
>>> import tempfile, pathlib
>>> from dynmodel import ratings
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> ratings.simulate_ratings(n_participants=6, seed=2).to_csv(folder / "ratings_SIMULATED.csv", index=False)
>>> result = analyse_ratings_files([folder / "ratings_SIMULATED.csv"], folder / "report")
>>> result.table_file.name, result.report.name
('ratings_analysed.csv', 'report.html')
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .. import __version__
from .._validation import check_range
from ..exceptions import QualityWarning, warn
from ..io.store import atomic_path

__all__ = ["read_ratings_files", "analyse_ratings_files", "StudyRatings"]


@dataclass
class StudyRatings:
    """What :func:`analyse_ratings_files` found and wrote.

    Parameters
    ----------
    table : DataFrame
        The ratings the model saw.
    by_level, per_unit : dynmodel.ratings.RatingsResult
        The model with the level as a factor and as a number.
    summary : str
        The result in one plain sentence.
    report, table_file : pathlib.Path
        The HTML report and the CSV of ``table``.
    excluded : list of str
        Participants left out for failed attention checks.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dynmodel.ratings import simulate_ratings
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> simulate_ratings(n_participants=6, repeats=1).to_csv(folder / "ratings.csv", index=False)
    >>> study = analyse_ratings_files(folder / "ratings.csv", folder / "analysis")
    >>> study.report.name, study.excluded, len(study.table)
    ('report.html', [], 72)
    """

    table: pd.DataFrame
    by_level: object
    per_unit: object
    summary: str
    report: Path
    table_file: Path
    excluded: list


def read_ratings_files(paths) -> pd.DataFrame:
    """All ratings files of a study as one table (a ``source_file`` column says where each row was).

    Parameters
    ----------
    paths : path-like or list of them
        CSV files, or folders whose ``*.csv`` files are read.

    Returns
    -------
    DataFrame

    Examples
    --------
    >>> read_ratings_files("no_such_ratings.csv")
    Traceback (most recent call last):
    ...
    FileNotFoundError: No such ratings file or folder: 'no_such_ratings.csv'.
    """
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    files = []
    for p in map(Path, paths):
        if p.is_dir():
            files += sorted(p.glob("*.csv"))
        elif p.exists():
            files.append(p)
        else:
            raise FileNotFoundError(f"No such ratings file or folder: {str(p)!r}.")
    if not files:
        raise FileNotFoundError(f"no ratings CSV files in {[str(p) for p in paths]}.")
    parts = []
    for f in files:
        part = pd.read_csv(f, comment="#", keep_default_na=False, na_values=[""], dtype={"participant": str})
        parts.append(part.assign(source_file=f.name))
    table = pd.concat(parts, ignore_index=True)
    if "trial" in table.columns:
        seen = table.groupby(["participant", "trial"])["source_file"].agg(lambda s: sorted(set(s)))
        twice = seen[seen.map(len) > 1]
        if len(twice):
            participant = twice.index[0][0]
            raise ValueError(f"participant {participant!r} has ratings in more than one file "
                             f"({twice.iloc[0]}); keep one file per participant.")
    return table


def analyse_ratings_files(paths, output, min_attention: float = 1.0) -> StudyRatings:
    """Read a study's ratings, leave out inattentive participants, fit the model, write a report.

    Parameters
    ----------
    paths : path-like or list of them
        Ratings CSVs (or folders of them) in dynmodel's ratings schema.
    output : path-like
        Folder for ``report.html`` and ``ratings_analysed.csv`` (the rows the model saw).
    min_attention : float
        Participants who passed fewer than this fraction of their attention checks are left out
        (with a :class:`~dynmodel.exceptions.QualityWarning`); 0 keeps everyone. Files without
        attention-check columns are all kept.

    Returns
    -------
    StudyRatings

    Examples
    --------
    See the module docstring: a simulated ratings file analysed into a report.
    """
    from .. import ratings
    from .figures.ratings import plot_ratings_by_level
    from .html import Report

    min_attention = check_range("min_attention", min_attention, 0.0, 1.0)
    output = Path(output)
    if output.exists() and not output.is_dir():
        raise ValueError(f"Invalid value for 'output': {str(output)!r} is a file; give a folder.")
    table = read_ratings_files(paths)
    notes, excluded = [], []
    if {"attention_checks", "attention_checks_passed"} <= set(table.columns):
        per = table.groupby("participant")[["attention_checks", "attention_checks_passed"]].first()
        fraction = (per["attention_checks_passed"] / per["attention_checks"].where(per["attention_checks"] > 0)).fillna(1.0)
        excluded = sorted(fraction.index[fraction < min_attention])
        if excluded:
            warn(QualityWarning(f"{len(excluded)} participant(s) passed fewer than {min_attention:.0%} of their "
                                f"attention checks and are left out: {excluded} (min_attention=0 keeps them)."))
            notes.append(f"Left out for failed attention checks: {', '.join(excluded)}.")
            table = table[~table["participant"].isin(excluded)]
    no_level = table["level"].isna() if "level" in table.columns else pd.Series(False, index=table.index)
    if no_level.any():
        kinds = sorted(table.loc[no_level, "manipulation"].astype(str).unique()) if "manipulation" in table else []
        notes.append(f"{int(no_level.sum())} rating(s) of stimuli without a level ({', '.join(kinds)}) are not "
                     "part of the level analysis.")
        table = table[~no_level]
    table = ratings.validate_ratings(table.reset_index(drop=True), where="ratings")
    by_level = ratings.fit_ratings_model(table, level="categorical")
    per_unit = ratings.fit_ratings_model(table, level="linear")
    slope = per_unit.to_dataframe().set_index("term").loc["per unit of level"]
    summary = (f"{table['participant'].nunique()} participants, {table['speaker'].nunique()} speakers, "
               f"{len(table)} ratings. Ratings change by {slope['estimate']:+.2f} per unit of level "
               f"(95 % CI {slope['CI 2.5 %']:.2f} to {slope['CI 97.5 %']:.2f}, p = {slope['p-value']:.3g}).")

    report = Report("Ratings by manipulation level", subtitle=f"dynmodel {__version__}")
    section = report.section("Summary").text(summary)
    for note in notes:
        section.text(note)
    report.section("Ratings").figure(plot_ratings_by_level(table), "Mean rating per manipulation level "
                                     "(±95 % CI over participants); thin lines are speakers.").table(
        by_level.cell_means(), caption="Ratings per level")
    report.section("Mixed model").text(by_level.formula).table(
        by_level.to_dataframe(), caption="Each level against the lowest level").table(
        per_unit.to_dataframe(), caption="Level as a number (change per unit of level)").table(
        by_level.variance_components(), caption="Variance components")
    files = sorted(table["source_file"].unique())
    report.section("Provenance").provenance(f"{len(files)} ratings file(s): {', '.join(files)}")
    output.mkdir(parents=True, exist_ok=True)
    table_file = output / "ratings_analysed.csv"
    with atomic_path(table_file) as tmp:
        table.to_csv(tmp, index=False)
    path = report.write(output / "report.html")
    return StudyRatings(table=table, by_level=by_level, per_unit=per_unit, summary=summary, report=path,
                        table_file=table_file, excluded=excluded)
