"""Analysis of the ratings that come back from a perceptual study (e.g. of trustworthiness).

A ratings table has one row per trial: who rated (``participant``), whose face it was
(``speaker``), what was done to it (``manipulation``, ``level``) and the ``rating``. The model is
a linear mixed model with crossed random intercepts for participants and speakers (the design
of nearly every face-perception study), fitted with statsmodels' ``MixedLM``::

    rating ~ C(level)  +  (1 | participant)  +  (1 | speaker)

which is what ``lme4::lmer(rating ~ factor(level) + (1|participant) + (1|speaker))`` fits in R.

Examples
--------
>>> from dynmodel import ratings
>>> table = ratings.simulate_ratings(n_participants=12, speakers=["s1", "s2", "s3"], seed=1)
>>> result = ratings.fit_ratings_model(table)
>>> result.to_dataframe().columns.tolist()
['term', 'estimate', 'std. error', 'z', 'p-value', 'CI 2.5 %', 'CI 97.5 %']
>>> print(result.summary().as_text().splitlines()[0])
Ratings by manipulation level: linear mixed model
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["REQUIRED_COLUMNS", "read_ratings", "validate_ratings", "simulate_ratings",
           "fit_ratings_model", "RatingsResult"]

REQUIRED_COLUMNS = ("participant", "speaker", "level", "rating")


def validate_ratings(table: pd.DataFrame, where: str = "ratings", scale: tuple | None = None,
                     lines=None) -> pd.DataFrame:
    """Check a ratings table; raise ``ValueError`` listing every problem at once.

    Parameters
    ----------
    table : DataFrame
        Columns ``participant``, ``speaker``, ``level``, ``rating``.
    where : str
        The input, for the message (e.g. the file's path).
    scale : (low, high), optional
        The rating scale (e.g. ``(1, 7)``); ratings outside it are errors.
    lines : sequence of int, optional
        The file line number of each row (as :func:`read_ratings` counts them, comment lines
        included); by default row ``k`` is line ``k + 2`` (one header line).

    Returns
    -------
    DataFrame
        The table with numeric ratings.

    Examples
    --------
    >>> t = pd.DataFrame({"participant": ["a", "b"], "speaker": ["s", "s"], "level": [1, 2],
    ...                   "rating": [3, 70]})
    >>> validate_ratings(t, scale=(1, 7))
    Traceback (most recent call last):
    ValueError: ratings: not a valid ratings table:
      - 'rating' outside the scale 1..7 at line(s) [3] (values [70.0]); correct them or give the right scale
    """
    problems = []
    line_of = (np.asarray(lines, dtype=int) if lines is not None else np.arange(len(table)) + 2)
    if len(line_of) != len(table):
        raise ValueError(f"Invalid value for 'lines': {len(line_of)} line numbers for {len(table)} rows.")
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        problems.append(f"missing column(s) {missing}; the columns are {list(table.columns)}")
    else:
        rating = pd.to_numeric(table["rating"], errors="coerce")
        bad = (rating.isna() & table["rating"].notna()).to_numpy()
        if bad.any():
            problems.append(f"'rating' is not a number in row(s) {line_of[bad][:5].tolist()} (file line numbers)")
        infinite = np.isinf(rating.to_numpy(float))
        if infinite.any():
            problems.append(f"'rating' is infinite at line(s) {line_of[infinite][:5].tolist()}")
        if scale is not None:
            low, high = (float(v) for v in scale)
            values = rating.to_numpy(float)
            out = np.isfinite(values) & ((values < low) | (values > high))
            if out.any():
                problems.append(f"'rating' outside the scale {low:g}..{high:g} at line(s) "
                                f"{line_of[out][:5].tolist()} (values {values[out][:5].tolist()}); correct them "
                                "or give the right scale")
        empty = table[list(REQUIRED_COLUMNS)].isna()
        if empty.any().any():
            counts = empty.sum()
            rows = line_of[empty.any(axis=1).to_numpy()][:5].tolist()
            problems.append(f"empty cells: {counts[counts > 0].to_dict()} at line(s) {rows}")
        if table["participant"].nunique() < 2:
            problems.append("at least two participants are needed for a participant random effect")
        if table["level"].nunique() < 2:
            problems.append("at least two manipulation levels are needed to compare them")
    if problems:
        raise ValueError(f"{where}: not a valid ratings table:\n" + "\n".join(f"  - {p}" for p in problems))
    out = table.copy()
    out["rating"] = pd.to_numeric(out["rating"])
    return out


def _data_lines(path: Path) -> list[int]:
    """File line numbers (1-based) of the data rows of a CSV whose ``#`` lines are comments."""
    numbers, header = [], False
    with open(path, encoding="utf-8-sig", newline="") as f:
        for k, line in enumerate(f, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            if not header:
                header = True
                continue
            numbers.append(k)
    return numbers


def read_ratings(path: str | os.PathLike, scale: tuple | None = None) -> pd.DataFrame:
    """Read and validate a ratings CSV (lines starting with ``#`` are comments).

    Parameters
    ----------
    path : path-like
        The CSV.
    scale : (low, high), optional
        The rating scale, e.g. ``(1, 7)``: ratings outside it are refused.

    Returns
    -------
    DataFrame
        The validated table; errors name the file's own line numbers (comment lines counted).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> _ = p.write_text("# study 1\\nparticipant,speaker,level,rating\\na,s,1,3\\nb,s,2,9\\n")
    >>> read_ratings(p, scale=(1, 7))
    Traceback (most recent call last):
    ValueError: ...: not a valid ratings table:
      - 'rating' outside the scale 1..7 at line(s) [4] (values [9.0]); correct them or give the right scale
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"No such ratings file: {str(path)!r}.")
    try:
        table = pd.read_csv(path, comment="#")
    except Exception as err:
        raise ValueError(f"{str(path)!r} is not a readable CSV file ({err}); check the file.") from err
    lines = _data_lines(path)
    return validate_ratings(table, where=str(path), scale=scale,
                            lines=lines if len(lines) == len(table) else None)


def simulate_ratings(
    n_participants: int = 24,
    speakers=("s1", "s2", "s3", "s4"),
    levels=(0.5, 1.0, 1.5),
    effect_per_level: float = 0.6,
    participant_sd: float = 0.7,
    speaker_sd: float = 0.5,
    noise_sd: float = 1.0,
    repeats: int = 2,
    seed: int = 0,
) -> pd.DataFrame:
    """Simulate a ratings table (1-7 scale) with a known effect of the exaggeration level.

    The rating rises by ``effect_per_level`` per unit of level; it is SIMULATED data, for
    trying the analysis before real ratings exist.

    Parameters
    ----------
    n_participants : int
        Number of simulated participants.
    speakers : sequence of str
        The speakers rated.
    levels : sequence of float
        The manipulation levels (1 is the original).
    effect_per_level : float
        True rise of the rating per unit of level.
    participant_sd, speaker_sd, noise_sd : float
        Standard deviations of the participant and speaker random effects and of the noise.
    repeats : int
        Ratings of each participant, speaker and level.
    seed : int
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    pandas.DataFrame
        One row per rating: ``participant``, ``speaker``, ``manipulation``, ``level``, ``rating``
        (whole numbers 1-7).

    Examples
    --------
    >>> table = simulate_ratings(n_participants=4, repeats=1, seed=1)
    >>> len(table), bool(table.rating.between(1, 7).all())
    (48, True)
    """
    rng = np.random.default_rng(seed)
    participants = [f"p{k + 1:02d}" for k in range(n_participants)]
    p_eff = dict(zip(participants, rng.normal(0, participant_sd, n_participants)))
    s_eff = dict(zip(speakers, rng.normal(0, speaker_sd, len(speakers))))
    rows = []
    for p in participants:
        for s in speakers:
            for level in levels:
                for _ in range(repeats):
                    mean = 4.0 + effect_per_level * (level - 1.0) + p_eff[p] + s_eff[s]
                    rating = float(np.clip(np.round(mean + rng.normal(0, noise_sd)), 1, 7))
                    rows.append({"participant": p, "speaker": s, "manipulation": "exaggerate",
                                 "level": level, "rating": rating})
    return pd.DataFrame(rows)


@dataclass
class RatingsResult:
    """The fitted ratings model, in plain words.

    Parameters
    ----------
    fit : statsmodels.regression.mixed_linear_model.MixedLMResults
        The fitted mixed model.
    table : pandas.DataFrame
        The ratings it was fitted on.
    formula : str
        The model in R's notation.

    Examples
    --------
    >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
    >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
    >>> result = fit_ratings_model(table, level="linear")
    >>> result.to_dataframe().term.tolist()
    ['level 1 (original), intercept', 'per unit of level']
    """

    fit: object
    table: pd.DataFrame
    formula: str

    def to_dataframe(self) -> pd.DataFrame:
        """Fixed effects: estimate, standard error, z, p-value and 95 % interval.

        Returns
        -------
        pandas.DataFrame
            One row per fixed effect, its term in plain words.

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
        >>> result = fit_ratings_model(table, level="linear")
        >>> result.to_dataframe().columns.tolist()
        ['term', 'estimate', 'std. error', 'z', 'p-value', 'CI 2.5 %', 'CI 97.5 %']
        """
        fe = self.fit.fe_params
        ci = self.fit.conf_int().loc[fe.index]
        return pd.DataFrame({
            "term": [_plain_term(t, self.formula) for t in fe.index],
            "estimate": fe.values,
            "std. error": self.fit.bse_fe.values,
            "z": fe.values / self.fit.bse_fe.values,
            "p-value": self.fit.pvalues.loc[fe.index].values,
            "CI 2.5 %": ci[0].values,
            "CI 97.5 %": ci[1].values,
        })

    def variance_components(self) -> pd.DataFrame:
        """Variance of the participant and speaker random effects and of the residual.

        Returns
        -------
        pandas.DataFrame
            Columns ``grouping`` and ``variance``.

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
        >>> result = fit_ratings_model(table, level="linear")
        >>> result.variance_components().grouping.tolist()
        ['participant', 'speaker', 'residual']
        """
        names = list(self.fit.model.exog_vc.names)
        rows = [{"grouping": n, "variance": float(v)} for n, v in zip(names, self.fit.vcomp)]
        rows.append({"grouping": "residual", "variance": float(self.fit.scale)})
        return pd.DataFrame(rows)

    def cell_means(self) -> pd.DataFrame:
        """Mean, SD and number of ratings at each manipulation level.

        Returns
        -------
        pandas.DataFrame
            Columns ``level``, ``mean rating``, ``SD``, ``ratings``.

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
        >>> result = fit_ratings_model(table, level="linear")
        >>> result.cell_means().ratings.tolist()
        [24, 24, 24]
        """
        return (self.table.groupby("level")["rating"].agg(["mean", "std", "count"])
                .reset_index().rename(columns={"mean": "mean rating", "std": "SD", "count": "ratings"}))

    def summary(self):
        """A statsmodels ``Summary`` (``as_text()``, ``as_html()``).

        Returns
        -------
        statsmodels.iolib.summary2.Summary
            The model, counts, fixed effects and variance components.

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
        >>> result = fit_ratings_model(table, level="linear")
        >>> print(result.summary().as_text())  # doctest: +ELLIPSIS
                    Ratings by manipulation level: linear mixed model
        ...
        """
        from statsmodels.iolib.summary2 import Summary

        s = Summary()
        s.add_title("Ratings by manipulation level: linear mixed model")
        s.add_dict({
            "Model": self.formula,
            "Ratings": str(len(self.table)),
            "Participants": str(self.table["participant"].nunique()),
            "Speakers": str(self.table["speaker"].nunique()),
            "Converged": str(bool(self.fit.converged)),
        })
        s.add_df(self.to_dataframe().set_index("term"), float_format="%.3f")
        s.add_df(self.variance_components().set_index("grouping"), float_format="%.3f")
        return s


def _plain_term(term: str, formula: str) -> str:
    if term == "Intercept" and "I(level - 1)" in formula:
        return "level 1 (original), intercept"
    if term.startswith("C(level)[T."):
        return f"level {term[len('C(level)[T.'):-1]} vs reference"
    return {"Intercept": "reference level (intercept)", "I(level - 1)": "per unit of level"}.get(term, term)


def fit_ratings_model(table: pd.DataFrame, level: str = "categorical") -> RatingsResult:
    """Fit ``rating ~ level + (1|participant) + (1|speaker)`` with statsmodels MixedLM.

    Parameters
    ----------
    table : DataFrame
        Columns ``participant``, ``speaker``, ``level``, ``rating`` (see :func:`validate_ratings`).
    level : {"categorical", "linear"}
        Treat the manipulation level as a factor (each level against the lowest) or as a number
        (one slope per unit of level).

    Returns
    -------
    RatingsResult
        The fit, the table and the formula.

    Examples
    --------
    >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
    >>> table = simulate_ratings(n_participants=8, speakers=("s1", "s2", "s3"), repeats=1, seed=0)
    >>> result = fit_ratings_model(table, level="linear")
    >>> result.formula
    'rating ~ I(level - 1) + (1 | participant) + (1 | speaker)'
    """
    import statsmodels.formula.api as smf

    if level not in ("categorical", "linear"):
        raise ValueError(f"Invalid value for 'level': allowed are 'categorical', 'linear', got {level!r}.")
    table = validate_ratings(table)
    # as a number, the level is centred on 1 (the original) so that the intercept is the
    # original stimulus's mean rating
    term = "C(level)" if level == "categorical" else "I(level - 1)"
    formula = f"rating ~ {term} + (1 | participant) + (1 | speaker)"
    data = table.assign(_all=1)
    model = smf.mixedlm(
        f"rating ~ {term}", data, groups="_all", re_formula="0",
        vc_formula={"participant": "0 + C(participant)", "speaker": "0 + C(speaker)"},
    )
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # statsmodels warns about boundary fits; we report convergence
        fit = model.fit(reml=True, method=["lbfgs", "powell"])
    return RatingsResult(fit=fit, table=table, formula=formula)
