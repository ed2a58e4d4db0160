"""Analysis of the ratings that come back from a perceptual study (e.g. of trustworthiness).

A ratings table has one row per trial: who rated (``participant``), whose face it was
(``speaker``), what was done to it (``manipulation``, ``level``) and the ``rating``. The model is
a linear mixed model with crossed random effects for participants and speakers, fitted with
statsmodels' ``MixedLM``. By default it has the **maximal random-effects structure the design
supports** (Barr, Levy, Scheepers & Tily 2013, "keep it maximal"): a random intercept *and a random
slope of the level* for every participant and for every speaker::

    rating ~ C(level)  +  (1 + level || participant)  +  (1 + level || speaker)

which is ``lme4::lmer(rating ~ factor(level) + (1 + level || participant) + (1 + level || speaker))``
in R. Why: participants and speakers differ in how much the manipulation moves them; a model with
random intercepts only (``(1 | participant) + (1 | speaker)``) treats those differences as
independent noise and rejects a true null in 27-38 % of simulated studies when they exist
(slope SD 0.3; ``benchmarks/bench_ratings.py``).

**Simplifications, documented.** statsmodels' crossed variance components are independent, so
the intercepts and slopes are uncorrelated (lme4's ``||``, the usual first simplification of a
maximal model). The slope is that of the numeric level, centred on the levels' mean, also when
the fixed effects treat the level as a factor. When the maximal model does not converge, the
slope with the fewer groups (usually the speakers') is dropped first, then the other; each drop
raises a :class:`~dynmodel.exceptions.ModelSimplifiedWarning` saying what was dropped, and the
result's ``formula`` and ``simplified`` say it too.

**Inference.** With a handful of speakers a Wald z test is liberal. Each fixed effect gets a t
reference with Satterthwaite-type degrees of freedom: its variance is split into the parts due to
the participants' slopes (``P - 1`` df), the speakers' slopes (``S - 1`` df) and the residual, and
the df combine them (Welch-Satterthwaite), capped at the containing slope's between-group df
(``min(P, S) - 1``, SAS's containment rule): a slope variance estimated at zero from four
speakers is no evidence that it is zero. With four speakers this is conservative when speakers
do not differ (the price of generalising to new speakers from four). ``benchmarks/bench_ratings.py`` measures the
false-positive rate and the interval coverage under intercept-only and random-slope truths.
Alternatives (not computed by dynmodel): a cluster-robust (sandwich) standard error by speaker,
which needs many more speakers than a face study has, or a permutation test of the level effect by
speaker (with ``S`` speakers only ``2^S`` sign flips exist: 16 for four speakers, so a p-value
below 1/16 is impossible -- one reason the default is the model).

Examples
--------
>>> from dynmodel import ratings
>>> table = ratings.simulate_ratings(n_participants=12, speakers=["s1", "s2", "s3"], seed=1)
>>> result = ratings.fit_ratings_model(table)
>>> result.to_dataframe().columns.tolist()
['term', 'estimate', 'std. error', 't', 'df', 'p-value', 'CI 2.5 %', 'CI 97.5 %']
>>> print(result.summary().as_text().splitlines()[0])
Ratings by manipulation level: linear mixed model
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats as st

from ._validation import check_option, check_range
from .exceptions import ModelSimplifiedWarning

__all__ = ["REQUIRED_COLUMNS", "read_ratings", "validate_ratings", "simulate_ratings",
           "fit_ratings_model", "RatingsResult", "RANDOM_EFFECTS"]

REQUIRED_COLUMNS = ("participant", "speaker", "level", "rating")
#: random-effects structures of :func:`fit_ratings_model`, from the maximal one down
RANDOM_EFFECTS = ("maximal", "intercepts")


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
    participant_slope_sd: float = 0.0,
    speaker_slope_sd: float = 0.0,
    round_to_scale: bool = True,
    seed: int = 0,
) -> pd.DataFrame:
    """Simulate a ratings table (1-7 scale) with a known effect of the exaggeration level.

    The rating rises by ``effect_per_level`` per unit of level, plus each participant's and each
    speaker's own slope (``participant_slope_sd``, ``speaker_slope_sd``: random slopes, the
    usual case in real studies); it is SIMULATED data, for trying the analysis before real
    ratings exist and for ``benchmarks/bench_ratings.py``.

    Parameters
    ----------
    n_participants : int
    speakers, levels : sequence
    effect_per_level, participant_sd, speaker_sd, noise_sd : float
        True fixed effect per unit of level; SD of the participants' and speakers' intercepts
        and of the trial noise.
    repeats : int
        Ratings of each participant x speaker x level.
    participant_slope_sd, speaker_slope_sd : float
        SD of the participants' and speakers' own effects per unit of level.
    round_to_scale : bool
        Round to whole points and clip to 1-7 as a rating scale does (default).
    seed : int

    Returns
    -------
    pandas.DataFrame
        One row per trial.

    Examples
    --------
    >>> len(simulate_ratings(n_participants=2, speakers=["a"], levels=(0, 1), repeats=1))
    4
    """
    rng = np.random.default_rng(seed)
    participants = [f"p{k + 1:02d}" for k in range(n_participants)]
    speakers = list(speakers)
    p_eff = dict(zip(participants, rng.normal(0, participant_sd, n_participants)))
    s_eff = dict(zip(speakers, rng.normal(0, speaker_sd, len(speakers))))
    p_slope = dict(zip(participants, rng.normal(0, participant_slope_sd, n_participants)))
    s_slope = dict(zip(speakers, rng.normal(0, speaker_slope_sd, len(speakers))))
    rows = []
    for p in participants:
        for s in speakers:
            for level in levels:
                for _ in range(repeats):
                    slope = effect_per_level + p_slope[p] + s_slope[s]
                    mean = 4.0 + slope * (level - 1.0) + p_eff[p] + s_eff[s]
                    rating = mean + rng.normal(0, noise_sd)
                    if round_to_scale:
                        rating = float(np.clip(np.round(rating), 1, 7))
                    rows.append({"participant": p, "speaker": s, "manipulation": "exaggerate",
                                 "level": level, "rating": rating})
    return pd.DataFrame(rows)


@dataclass
class RatingsResult:
    """The fitted ratings model, in plain words.

    Parameters
    ----------
    fit : object
        The fitted mixed model (statsmodels; fixed effects ``beta`` with covariance ``cov_beta``).
    table : pandas.DataFrame
        The ratings it was fitted on.
    formula : str
        The model in R's notation.
    terms : list of str
        The fixed-effect terms, as patsy names them.
    df : pandas.Series
        Satterthwaite-type degrees of freedom of each fixed effect (see the module docstring).
    simplified : list of str
        Random slopes dropped because the maximal model did not converge (empty if none).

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
    terms: list
    df: pd.Series
    simplified: list = field(default_factory=list)

    @property
    def fe_params(self) -> pd.Series:
        """Fixed-effect estimates, named as patsy/statsmodels name them (``C(level)[T.1.5]``).

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> result = fit_ratings_model(simulate_ratings(n_participants=8, repeats=1, seed=0))
        >>> result.fe_params.index.tolist()
        ['Intercept', 'C(level)[T.1.0]', 'C(level)[T.1.5]']
        """
        return pd.Series(self.fit.beta, index=self.terms)

    @property
    def bse_fe(self) -> pd.Series:
        """Standard errors of the fixed effects.

        Examples
        --------
        >>> from dynmodel.ratings import simulate_ratings, fit_ratings_model
        >>> result = fit_ratings_model(simulate_ratings(n_participants=8, repeats=1, seed=0))
        >>> bool((result.bse_fe > 0).all())
        True
        """
        return pd.Series(np.sqrt(np.diag(self.fit.cov_beta)), index=self.terms)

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
        ['term', 'estimate', 'std. error', 't', 'df', 'p-value', 'CI 2.5 %', 'CI 97.5 %']
        """
        fe, se = self.fe_params, self.bse_fe
        df = self.df.loc[fe.index].values
        t = fe.values / se.values
        half = st.t.ppf(0.975, df) * se.values
        return pd.DataFrame({
            "term": [_plain_term(term, self.formula) for term in fe.index],
            "estimate": fe.values,
            "std. error": se.values,
            "t": t,
            "df": df,
            "p-value": 2 * st.t.sf(np.abs(t), df),
            "CI 2.5 %": fe.values - half,
            "CI 97.5 %": fe.values + half,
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
        ['participant', 'speaker', 'participant slope of level', 'speaker slope of level', 'residual']
        """
        rows = [{"grouping": n, "variance": float(v)} for n, v in self.fit.variances.items()]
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
            "Fitted by": "REML (dynmodel.mixed_model, lme4's formulation)",
            "Simplified": "no" if not self.simplified else "dropped " + ", ".join(self.simplified),
            "Tests": "t, Satterthwaite-type df",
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


_SLOPES = {"participant": "participant slope of level", "speaker": "speaker slope of level"}


def _lme4_formula(term, slopes):
    parts = [f"({'1 + level || ' if g in slopes else '1 | '}{g})" for g in ("participant", "speaker")]
    return f"rating ~ {term} + " + " + ".join(parts)


def _fit(data, term, slopes, maxiter=200):
    import patsy

    from .mixed_model import fit_crossed

    X = patsy.dmatrix(term, data, return_type="dataframe")
    components = {"participant": (data["participant"].values, np.ones(len(data))),
                  "speaker": (data["speaker"].values, np.ones(len(data)))}
    for g in slopes:
        components[_SLOPES[g]] = (data[g].values, data["_slope"].values)
    return fit_crossed(data["rating"].values, X.values, components, maxiter=maxiter), list(X.columns)


def _satterthwaite_df(fit, terms, data, slopes):
    """Welch-Satterthwaite df of every fixed effect from its slope and residual variance parts.

    For a contrast whose design column ``c`` moves with the level by ``dc/dlevel`` (1 per unit
    of level for the slope; the level difference for a factor's contrast), a random slope of SD
    ``σ_g`` adds about ``σ_g² (dc/dlevel)² / G`` to its variance, estimated from ``G - 1`` df
    (``G`` groups); the rest of the variance has the residual df. Without random slopes the
    residual df alone (large) applies.
    """
    fe = pd.Series(fit.beta, index=terms)
    var = pd.Series(np.diag(fit.cov_beta), index=terms)
    n = len(data)
    comps = fit.variances
    levels = np.sort(data["level"].unique())
    groups = {g: data[g].nunique() for g in ("participant", "speaker")}
    df = {}
    for term in fe.index:
        if term.startswith("C(level)[T."):
            gain = float(term[len("C(level)[T."):-1]) - levels[0]
        elif term == "I(level - 1)":
            gain = 1.0
        else:
            gain = 0.0
        if gain == 0.0:  # the intercept: its variance comes from the random intercepts
            parts = [(comps.get(g, 0.0) / groups[g], groups[g] - 1) for g in ("participant", "speaker")]
        else:
            parts = [(comps.get(_SLOPES[g], 0.0) * gain ** 2 / groups[g], groups[g] - 1) for g in slopes]
        parts = [(v, d) for v, d in parts if v > 0 and d > 0]
        total = float(var[term])
        rest = max(total - sum(v for v, _ in parts), 0.0)
        residual_df = max(n - len(fe) - sum(groups.values()), 1)
        parts.append((rest, residual_df))
        denom = sum(v ** 2 / d for v, d in parts)
        value = float(np.clip(total ** 2 / denom, 1.0, residual_df)) if denom > 0 else float(residual_df)
        # containment: an effect inside a random slope has at most that slope's between-group df,
        # also when its variance is estimated near zero (a boundary fit would otherwise give the
        # residual df: liberal, 8 % false positives with four speakers in bench_ratings.py)
        if gain != 0.0 and slopes:
            value = min(value, float(min(groups[g] for g in slopes) - 1))
        df[term] = max(value, 1.0)
    return pd.Series(df)


def fit_ratings_model(table: pd.DataFrame, level: str = "categorical", random_effects: str = "maximal",
                      _maxiter: int = 200) -> RatingsResult:
    """Fit the ratings' mixed model (maximal random effects by default) with statsmodels MixedLM.

    Parameters
    ----------
    table : DataFrame
        Columns ``participant``, ``speaker``, ``level``, ``rating`` (see :func:`validate_ratings`).
    level : {"categorical", "linear"}
        Treat the manipulation level as a factor (each level against the lowest) or as a number
        (one slope per unit of level).
    random_effects : {"maximal", "intercepts"}
        ``"maximal"`` (default): random intercepts and random slopes of the level by participant
        and by speaker, ``(1 + level || participant) + (1 + level || speaker)``, simplified
        (with a :class:`~dynmodel.exceptions.ModelSimplifiedWarning`) when it does not converge.
        ``"intercepts"``: ``(1 | participant) + (1 | speaker)`` only -- anti-conservative when
        the level's effect varies between participants or speakers (the module docstring).
    _maxiter : int
        Iteration limit of each MixedLM fit (private: the tests lower it to force non-convergence).

    Returns
    -------
    RatingsResult

    Examples
    --------
    >>> table = simulate_ratings(n_participants=10, speakers=["a", "b", "c"], seed=3)
    >>> fit_ratings_model(table, level="linear").formula
    'rating ~ I(level - 1) + (1 + level || participant) + (1 + level || speaker)'
    """
    check_option("level", level, ("categorical", "linear"))
    check_option("random_effects", random_effects, RANDOM_EFFECTS)
    table = validate_ratings(table)
    # as a number, the level is centred on 1 (the original) so that the intercept is the
    # original stimulus's mean rating; the random slopes' covariate is centred on the levels'
    # mean so that uncorrelated intercepts and slopes are a mild assumption
    term = "C(level)" if level == "categorical" else "I(level - 1)"
    numeric = table["level"].astype(float)
    data = table.assign(_all=1, _slope=numeric - numeric.unique().mean())
    wanted = ["participant", "speaker"] if random_effects == "maximal" else []
    # the slope with fewer groups is the first to go when the maximal model does not converge
    order = sorted(wanted, key=lambda g: data[g].nunique())
    slopes, dropped = list(wanted), []
    while True:
        try:
            fit, terms = _fit(data, term, slopes, maxiter=_maxiter)
            ok = fit.converged and bool(np.all(np.isfinite(np.diag(fit.cov_beta))))
        except (np.linalg.LinAlgError, ValueError) as err:  # a singular design
            fit, ok, failure = None, False, str(err)
        if ok or not slopes:
            break
        drop = order[len(dropped)]
        slopes.remove(drop)
        dropped.append(f"the random slope of level by {drop}")
        warnings.warn(ModelSimplifiedWarning(
            f"the ratings model with {_lme4_formula(term, slopes + [drop])} did not converge; "
            f"fitted {_lme4_formula(term, slopes)} instead (dropped {dropped[-1]}). Its tests of the "
            f"level are liberal if {drop}s differ in how the level moves them (see the "
            f"dynmodel.ratings docstring for alternatives)."), stacklevel=2)
    if fit is None:
        raise ValueError(f"the ratings model could not be fitted even with random intercepts only: {failure}")
    return RatingsResult(fit=fit, table=table, formula=_lme4_formula(term, slopes), terms=terms,
                         df=_satterthwaite_df(fit, terms, data, slopes), simplified=dropped)
