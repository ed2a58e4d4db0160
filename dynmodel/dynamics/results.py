"""Results for people who are not programmers: text and HTML summaries, tables, datasets.

Like statsmodels' ``Summary``: ``summary()`` returns an object that prints as text
(``as_text``) and renders as HTML in a notebook or report (``as_html``, ``_repr_html_``).

Examples
--------
>>> from dynmodel.dynamics.simulate import simulate_aligned
>>> aligned, _ = simulate_aligned(n_sequences=7, seed=7)
>>> result = fit_dynamics(aligned, n_modes=2, n_bootstrap=99)
>>> print(result.summary().as_text().splitlines()[0])
Dynamics model of 7 sequences (timing and amplitude)
>>> "typicality p-value" in result.to_dataframe().columns
True
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import xarray as xr

from .. import __version__
from .. import _dims as D
from .model import DynamicsModel

__all__ = ["Summary", "TypicalityResults", "DynamicsResults", "fit_dynamics", "explain_typicality",
           "FROZEN_CHECK"]

#: a judged sequence whose alignment froze more than this fraction of frames, and half again as
#: many as the median sequence's, is called out (a flagged one: the latter alone). Relative to the
#: median because the step pattern sets the level: under ``symmetricP1`` (typicality's
#: re-alignment) every slope-1/2 step holds a frame, and the GRID clips' paths hold 19-27 %.
FROZEN_CHECK = 0.2


def _heavy_null_df(table) -> float | None:
    """The degrees of freedom of a table's heavy-tailed null (``tails=ν``), or None (Gaussian or
    ``tails="auto"``, whose heavy-tailed null is only a confirming one)."""
    tails = str(table.attrs.get("tails", "gaussian"))
    return None if tails in ("gaussian", "auto") else float(tails)


def explain_typicality(table: pd.DataFrame, level: float = 0.05) -> pd.Series:
    """What each sequence's typicality result can and cannot tell, in plain words.

    Parameters
    ----------
    table : pandas.DataFrame
        A typicality table (:func:`dynmodel.dynamics.typicality.typicality`): the columns
        "typicality p-value", "corrected p-value", the flag column ``atypical at ... %`` and,
        when present, "frozen frames" and "alignment path".
    level : float
        The level the flags were made at.

    Returns
    -------
    pandas.Series
        One sentence or two per sequence (index: the sequences).

    Examples
    --------
    >>> t = pd.DataFrame({"typicality p-value": [0.001, 0.4], "corrected p-value": [0.011, 1.0],
    ...                   "atypical at 5 %": [True, False], "frozen frames": [0.14, 0.02]},
    ...                  index=["s1", "s2"])
    >>> print(explain_typicality(t)["s1"])  # doctest: +NORMALIZE_WHITESPACE
    flagged: this speaker's dynamics are outside what the other 1 predict (p = 0.001; 0.011 after
    correcting for 2 tests). The alignment of this clip froze 14 % of frames (median 8 %) -- check
    it: a poor alignment looks like odd timing.
    >>> print(explain_typicality(t)["s2"].split(";")[0])
    not flagged: within what the other 1 predict (p = 0.4)

    A flagged speaker whose others look heavy-tailed says so (the default's table has the test):

    >>> t["heavy-tail test p-value"] = [0.04, 0.5]
    >>> print(explain_typicality(t)["s1"].split("timing. ")[1])  # doctest: +NORMALIZE_WHITESPACE
    The other speakers look heavy-tailed (p = 0.04, Mardia's kurtosis test): such populations
    have far-out speakers of their own; tails='auto' asks a heavy-tailed null to agree.

    With ``tails="auto"``, a speaker the Gaussian null alone would flag says why it is not:

    >>> t = t.assign(**{"atypical at 5 %": [False, False], "typicality p-value": [0.03, 0.4],
    ...                 "typicality p-value (Gaussian null)": [0.001, 0.4], "heavy-tail test p-value": [0.04, 0.5],
    ...                 "typicality p-value (heavy-tailed null)": [0.03, 0.6]})
    >>> print(explain_typicality(t)["s1"].split("; ")[1])  # doctest: +NORMALIZE_WHITESPACE
    this does not show the speaker is typical, only that 1 others cannot tell it apart. The
    Gaussian null alone gives p = 0.001, but the other speakers look heavy-tailed (p = 0.04) and a
    heavy-tailed null gives p = 0.03 (tails='auto'): far out, as such populations' speakers can be.

    With a heavy-tailed null (``tails=3``) a flag says what it means, and no hint is given:

    >>> t = t.assign(**{"atypical at 5 %": [True, False], "typicality p-value": [0.001, 0.4]})
    >>> t = t.drop(columns=["typicality p-value (Gaussian null)", "typicality p-value (heavy-tailed null)"])
    >>> t.attrs["tails"] = "3.0"
    >>> print(explain_typicality(t)["s1"].split(" The alignment")[0])  # doctest: +NORMALIZE_WHITESPACE
    flagged: this speaker's dynamics are outside what the other 1 predict, even for a heavy-tailed
    population (Student t, 3 degrees of freedom) (p = 0.001; 0.011 after correcting for 2 tests).
    >>> "tails='auto'" in explain_typicality(t)["s1"]
    False
    """
    n = len(table)
    flag_col = f"atypical at {100 * level:g} %"
    frozen = table["frozen frames"] if "frozen frames" in table else pd.Series(np.nan, index=table.index)
    typical_frozen = float(np.nanmedian(frozen.values)) if np.isfinite(frozen.values).any() else np.nan
    from .typicality import TAIL_TEST_LEVEL

    heavy_below = float(table.attrs.get("heavy-tail test level", TAIL_TEST_LEVEL))
    out = {}
    tails = str(table.attrs.get("tails", "gaussian"))
    nu = _heavy_null_df(table)
    heavy_null = "" if nu is None else f", even for a heavy-tailed population (Student t, {nu:g} degrees of freedom)"
    for name, row in table.iterrows():
        p, pc = float(row["typicality p-value"]), float(row["corrected p-value"])
        if bool(row[flag_col]):
            text = (f"flagged: this speaker's dynamics are outside what the other {n - 1} predict{heavy_null} "
                    f"(p = {p:.2g}; {pc:.2g} after correcting for {n} tests).")
        else:
            text = (f"not flagged: within what the other {n - 1} predict (p = {p:.2g}); this does not show "
                    f"the speaker is typical, only that {n - 1} others cannot tell it apart.")
        if not bool(row[flag_col]) and "typicality p-value (heavy-tailed null)" in table:
            alone = float(row["typicality p-value (Gaussian null)"])
            if alone < level / n and float(row["heavy-tail test p-value"]) < heavy_below:
                text += (f" The Gaussian null alone gives p = {alone:.2g}, but the other speakers look "
                         f"heavy-tailed (p = {float(row['heavy-tail test p-value']):.2g}) and a heavy-tailed "
                         f"null gives p = {float(row['typicality p-value (heavy-tailed null)']):.2g} "
                         f"(tails='auto'): far out, as such populations' speakers can be.")
        f = float(frozen[name])
        if np.isfinite(f) and f > 1.5 * typical_frozen and (f > FROZEN_CHECK or bool(row[flag_col])):
            text += (f" The alignment of this clip froze {100 * f:.0f} % of frames (median "
                     f"{100 * typical_frozen:.0f} %) -- check it: a poor alignment looks like odd timing.")
        # (with tails=ν the null is heavy already: no hint)
        if (bool(row[flag_col]) and tails == "gaussian" and "typicality p-value (heavy-tailed null)" not in table
                and float(row.get("heavy-tail test p-value", np.nan)) < heavy_below):
            text += (f" The other speakers look heavy-tailed (p = {float(row['heavy-tail test p-value']):.2g}, "
                     f"Mardia's kurtosis test): such populations have far-out speakers of their own; "
                     f"tails='auto' asks a heavy-tailed null to agree.")
        out[name] = text
    return pd.Series(out, name="in plain words")



class Summary:
    """A titled list of notes and tables, as text or HTML.

    Parameters
    ----------
    title : str
        The summary's heading.

    Examples
    --------
    >>> import pandas as pd
    >>> s = Summary("Two sequences").add_text("A note.").add_table(pd.DataFrame({"x": [1.0, 2.5]}))
    >>> print(s.as_text())
    Two sequences
    =============
    A note.
    <BLANKLINE>
         x
    0    1
    1  2.5
    <BLANKLINE>
    """

    def __init__(self, title: str):
        self.title = title
        self.parts: list[tuple[str, object]] = []

    def add_text(self, text: str) -> "Summary":
        """Add a paragraph.

        Parameters
        ----------
        text : str
            Plain text (escaped in HTML).

        Returns
        -------
        Summary
            ``self``, so calls chain.

        Examples
        --------
        >>> Summary("Notes").add_text("One line.").as_text().splitlines()[-1]
        'One line.'
        """
        self.parts.append(("text", text))
        return self

    def add_table(self, table: pd.DataFrame, caption: str = "", float_format="{:.3g}") -> "Summary":
        """Add a table.

        Parameters
        ----------
        table : pandas.DataFrame
            The table; floats are formatted with ``float_format``, booleans shown as yes/no.
        caption : str
            A heading above the table.
        float_format : str
            A :meth:`str.format` pattern for floats.

        Returns
        -------
        Summary
            ``self``, so calls chain.

        Examples
        --------
        >>> import pandas as pd
        >>> s = Summary("T").add_table(pd.DataFrame({"flag": [True]}), caption="Flags")
        >>> s.as_text().splitlines()[2:]
        ['Flags', '   flag', '0   yes']
        """
        self.parts.append(("table", (table, caption, float_format)))
        return self

    @staticmethod
    def _formatted(table, float_format):
        out = table.copy()
        for col in out.columns:
            if out[col].dtype.kind == "f":
                out[col] = [float_format.format(v) if np.isfinite(v) else "" for v in out[col]]
            elif out[col].dtype.kind == "b":
                out[col] = np.where(out[col], "yes", "no")
        return out

    def as_text(self) -> str:
        """The summary as plain text (title underlined, then notes and tables).

        Returns
        -------
        str
            Text ending in a newline.

        Examples
        --------
        >>> Summary("Title").as_text().splitlines()
        ['Title', '=====']
        """
        lines = [self.title, "=" * len(self.title)]
        for kind, item in self.parts:
            if kind == "text":
                lines += [item, ""]
            else:
                table, caption, fmt = item
                if caption:
                    lines.append(caption)
                lines += [self._formatted(table, fmt).to_string(), ""]
        return "\n".join(lines).rstrip() + "\n"

    def as_html(self) -> str:
        """The summary as an HTML fragment (``<h3>`` title, paragraphs, tables).

        Returns
        -------
        str
            HTML, every text escaped.

        Examples
        --------
        >>> Summary("A & B").add_text("x < y").as_html()  # doctest: +ELLIPSIS
        '<h3>A &amp; B</h3>...<p>x &lt; y</p>...'
        """
        out = [f"<h3>{html.escape(self.title)}</h3>"]
        for kind, item in self.parts:
            if kind == "text":
                out.append(f"<p>{html.escape(item)}</p>")
            else:
                table, caption, fmt = item
                if caption:
                    out.append(f"<h4>{html.escape(caption)}</h4>")
                body = self._formatted(table, fmt).to_html(escape=True, border=0)
                out.append(body)
        return "\n".join(out)

    def __str__(self):
        return self.as_text()

    def __repr__(self):
        return self.as_text()

    def _repr_html_(self):
        return self.as_html()


@dataclass
class TypicalityResults:
    """Leave-one-out typicality of every sequence (see :func:`dynmodel.dynamics.typicality.typicality`).

    Parameters
    ----------
    table : pandas.DataFrame
        One row per sequence: distances, p-values, the corrected p-value and the flag column.
    level : float
        Family-wise error rate at which sequences are flagged.
    correction : {"holm", "bonferroni", "fdr_bh", "none"}
        Multiple-testing correction used.
    n_bootstrap : int
        Draws of the simulated null per sequence.
    random_state : int or numpy.random.Generator
        Seed of the simulation.
    params : dict
        Parameters of the dynamics model refitted for each sequence.
    reference : str
        The reference sequence of the common time base.
    realigned : bool
        Whether each sequence was judged on a common time base made without it.
    tails : str
        Tails of the simulated null (``"gaussian"`` or the degrees of freedom of each speaker's
        Student-t effect per direction).

    Examples
    --------
    >>> import pandas as pd
    >>> from dynmodel.dynamics import TypicalityResults
    >>> table = pd.DataFrame({"corrected p-value": [0.8, 0.01], "atypical at 5 %": [False, True]},
    ...                      index=pd.Index(["s1", "s2"], name="sequence"))
    >>> result = TypicalityResults(table, level=0.05, correction="holm", n_bootstrap=99,
    ...                            random_state=0, params={"n_modes": 2})
    >>> result.atypical()
    ['s2']
    """

    table: pd.DataFrame
    level: float
    correction: str
    n_bootstrap: int
    random_state: object
    params: dict
    reference: str = ""
    realigned: bool = False
    tails: str = "gaussian"

    @property
    def flag_column(self) -> str:
        """Name of the table's boolean column that flags atypical sequences, e.g. ``"atypical at 5 %"``.

        Examples
        --------
        >>> import pandas as pd
        >>> from dynmodel.dynamics import TypicalityResults
        >>> TypicalityResults(pd.DataFrame(), level=0.01, correction="holm", n_bootstrap=99,
        ...                   random_state=0, params={}).flag_column
        'atypical at 1 %'
        """
        return f"atypical at {100 * self.level:g} %"

    def atypical(self) -> list[str]:
        """Names of the sequences flagged atypical.

        Returns
        -------
        list of str
            In table order; empty when none is flagged.

        Examples
        --------
        >>> import pandas as pd
        >>> from dynmodel.dynamics import TypicalityResults
        >>> table = pd.DataFrame({"corrected p-value": [0.8, 0.01], "atypical at 5 %": [False, True]},
        ...                      index=pd.Index(["s1", "s2"], name="sequence"))
        >>> result = TypicalityResults(table, level=0.05, correction="holm", n_bootstrap=99,
        ...                            random_state=0, params={"n_modes": 2})
        >>> result.flag_column, result.atypical()
        ('atypical at 5 %', ['s2'])
        """
        return [str(s) for s in self.table.index[self.table[self.flag_column]]]

    def to_dataframe(self) -> pd.DataFrame:
        """The typicality table (a copy).

        Returns
        -------
        pandas.DataFrame
            One row per sequence.

        Examples
        --------
        >>> import pandas as pd
        >>> from dynmodel.dynamics import TypicalityResults
        >>> table = pd.DataFrame({"corrected p-value": [0.8, 0.01], "atypical at 5 %": [False, True]},
        ...                      index=pd.Index(["s1", "s2"], name="sequence"))
        >>> result = TypicalityResults(table, level=0.05, correction="holm", n_bootstrap=99,
        ...                            random_state=0, params={"n_modes": 2})
        >>> result.to_dataframe().index.tolist()
        ['s1', 's2']
        """
        return self.table.copy()

    def to_dataset(self) -> xr.Dataset:
        """The typicality table as a dataset over ``sequence``, with provenance attrs.

        Returns
        -------
        xarray.Dataset
            One variable per column (names in snake case, the column's words in ``long_name``).

        Examples
        --------
        >>> import pandas as pd
        >>> from dynmodel.dynamics import TypicalityResults
        >>> table = pd.DataFrame({"corrected p-value": [0.8, 0.01], "atypical at 5 %": [False, True]},
        ...                      index=pd.Index(["s1", "s2"], name="sequence"))
        >>> result = TypicalityResults(table, level=0.05, correction="holm", n_bootstrap=99,
        ...                            random_state=0, params={"n_modes": 2})
        >>> ds = result.to_dataset()
        >>> sorted(ds.data_vars), ds.attrs["correction"]
        (['atypical_at_5', 'corrected_p_value'], 'holm')
        """
        t = self.table
        ds = xr.Dataset(coords={D.SEQUENCE: t.index.values.astype(str)})
        for col in t.columns:
            ds[_var_name(col)] = ((D.SEQUENCE,), t[col].values)
            ds[_var_name(col)].attrs["long_name"] = col
        ds.attrs.update(self.provenance())
        return ds

    def provenance(self) -> dict:
        """How the typicality was computed, as attrs (analysis, version, level, correction, model).

        Returns
        -------
        dict
            Attribute name -> netCDF-safe value.

        Examples
        --------
        >>> import pandas as pd
        >>> from dynmodel.dynamics import TypicalityResults
        >>> table = pd.DataFrame({"corrected p-value": [0.8, 0.01], "atypical at 5 %": [False, True]},
        ...                      index=pd.Index(["s1", "s2"], name="sequence"))
        >>> result = TypicalityResults(table, level=0.05, correction="holm", n_bootstrap=99,
        ...                            random_state=0, params={"n_modes": 2})
        >>> result.provenance()["model_n_modes"], result.provenance()["level"]
        (2, 0.05)
        """
        return {"analysis": "dynmodel.dynamics.typicality", "dynmodel_version": __version__,
                "level": self.level, "correction": self.correction, "n_bootstrap": self.n_bootstrap,
                "random_state": str(self.random_state), "reference": self.reference,
                "null": str(self.table.attrs.get("null_scale", "")), "tails": self.tails,
                # below this p-value the second null of "data+members" / "members+data" must agree
                "null_confirmed_below": _gate_text(self.table.attrs.get("confirmed below")),
                "realign_step_pattern": str(self.table.attrs.get("realign_step_pattern", "")),
                # the Savitzky-Golay window (frames) of the features the re-alignment compared
                "realign_smoothing": str(self.table.attrs.get("realign_smoothing", "")),
                # below null_confirmed_below, a re-alignment on features smoothed over this many
                # frames must agree (-1: none)
                "realign_confirm_smoothing": str(self.table.attrs.get("confirmed by smoothing", "")),
                **{f"model_{k}": ("" if v is None else v) for k, v in self.params.items()}}

    def method(self) -> str:
        """How every sequence was judged, in plain words: the re-alignment and its DTW step
        pattern, the modes, which null, the correction, and what a p-value can tell.

        Returns
        -------
        str
            One paragraph (the first of :meth:`summary`; the report prints it above the table).

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> fit_dynamics(aligned, n_bootstrap=19).typicality.method().split(":")[0]
        'Each sequence is judged by a model fitted without it (leave-one-out)'
        """
        corr = {"holm": "Holm", "bonferroni": "Bonferroni", "fdr_bh": "Benjamini-Hochberg (false discovery rate)",
                "none": "no"}[self.correction]
        flagged = self.atypical()
        pattern = self.table.attrs.get("realign_step_pattern")
        smoothing = self.table.attrs.get("realign_smoothing", 0)
        realigned = (" on a common time base made without it (the alignment redone without it"
                     + (f", DTW step pattern {pattern}" if pattern else "")
                     + (f", comparing features smoothed over {smoothing} frames" if smoothing and smoothing > 0 else "")
                     + ", so the reference is judged like everyone else)") if self.realigned else ""
        return (
            f"Each sequence is judged{realigned} by a model fitted without it (leave-one-out): its Mahalanobis "
            f"distance in {_modes_used(self.table)} modes and its residual (what those modes miss) are "
            f"{self._null_text()}, so either can flag. {self._confirm_text()}{self._tails_text()}"
            f"{corr} correction for testing {len(self.table)} sequences; flagged at {100 * self.level:g} %: "
            f"{', '.join(flagged) if flagged else 'none'}. A p-value says how surprising a speaker's dynamics "
            f"would be if all came from one population; it says neither how large nor what kind of "
            f"difference (see the scores), and a clip the alignment handled badly can look atypical "
            f"(the frozen-frames column)."
        )

    def _confirm_text(self) -> str:
        confirm = self.table.attrs.get("confirmed by smoothing", -1)
        if confirm is None or confirm < 0:
            return ""
        gate = self.table.attrs.get("confirmed below", self.level / len(self.table))
        how = f"on features smoothed over {confirm} frames" if confirm else "on unsmoothed features"
        return (f"The alignment was also redone {how}, and a p-value below {gate:.2g} stands only where that "
                f"re-alignment finds it too (the larger p-value is kept): an alignment error depends on what "
                f"the DTW compares, odd timing shows in both (by default from 20 to 49 sequences). ")

    def _tails_text(self) -> str:
        if self.table.attrs.get("tails") != "auto":
            return ""
        attrs = self.table.attrs  # all three are set by tails="auto"
        gate = self.level / len(self.table)  # where tails="auto" confirms, whatever the null_scale
        nu, test, heavy = attrs["heavy-tailed null"], attrs["heavy-tail test level"], attrs["heavy-tailed sets"]
        return (f"Where the other sequences look heavy-tailed (Mardia's kurtosis test of their two leading "
                f"modes, p < {test:g}: {heavy} of {len(self.table)} sequences here), a p-value below {gate:.2g} "
                f"stands only where a heavy-tailed null (Student t, {nu:g} degrees of freedom) agrees too "
                f"(tails='auto'): a far-out speaker of a heavy-tailed population is not called atypical, at "
                f"the price of some power. ")

    def _heavy_text(self) -> str:
        """With ``tails=ν``: what the simulated population's speakers are."""
        nu = _heavy_null_df(self.table)
        if nu is None:
            return ""
        return (f"heavy-tailed: each speaker's effect along each direction a Student t with {nu:g} "
                f"degrees of freedom, so a flag means outside even a heavy-tailed population; ")

    def _null_text(self) -> str:
        null = self.table.attrs.get("null_scale")
        if null in ("data+members", "members+data"):
            simulated = (f"a simulated null ({self._heavy_text()}{self.n_bootstrap} draws per sequence, seed "
                         f"{self.random_state}, widened by the data)")
            members = ("the same statistics of the other sequences in log scale (a Student-t prediction "
                       "interval, which includes what the alignment does to them)")
            first, second = (simulated, members) if null == "data+members" else (members, simulated)
            gate = self.table.attrs.get("confirmed below", float("nan"))
            return (f"compared with {first}; a p-value below {gate:.2g} ({100 * self.level:g} % / "
                    f"{len(self.table)} sequences, where a family-wise correction makes its first flag) stands "
                    f"only where {second} agrees "
                    f"(the larger of the two is kept there), so a flag needs both nulls "
                    f"({'the default below 20 sequences' if null == 'data+members' else 'the default from 20'}); "
                    f"the typicality p-value is the smaller of the distance's and the residual's, judged as a min-P")
        if null == "both":
            return (f"each judged twice, against a simulated null ({self.n_bootstrap} draws per sequence, seed "
                    f"{self.random_state}) and, in log scale, against the same statistics of the other sequences "
                    f"(a Student-t prediction interval), and the larger of the two p-values kept (a sequence is "
                    f"flagged only where both agree); the typicality p-value is the "
                    f"smaller of the distance's and the residual's, judged as a min-P")
        if null == "members":
            return ("compared, in log scale, with the same statistics of the other sequences (a Student-t "
                    "prediction interval from their mean and spread, which includes what the alignment does "
                    "to them; the default from 20 sequences where the simulated draws are too few to confirm "
                    "a flag); the typicality p-value is the smaller of the two "
                    "p-values, judged against two p-values correlated as the others' statistics are (min-P)")
        return (f"compared with a simulated null ({self._heavy_text()}{self.n_bootstrap} draws per sequence, seed "
                f"{self.random_state}); the typicality p-value is the smaller of their two p-values, judged "
                f"against the smaller of each simulated draw's two (min-P)")

    def explanations(self) -> pd.Series:
        """Each sequence's result in plain words (:func:`explain_typicality`).

        Returns
        -------
        pandas.Series
            One sentence per sequence, indexed by sequence.

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> explanations = fit_dynamics(aligned, n_bootstrap=19).typicality.explanations()
        >>> explanations.index.tolist() == aligned.sequence.values.tolist()
        True
        """
        return explain_typicality(self.table, self.level)

    def summary(self) -> Summary:
        """The method in plain words and the table of p-values.

        Returns
        -------
        Summary
            Print ``summary().as_text()`` or embed ``as_html()``.

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> results = fit_dynamics(aligned, n_bootstrap=19)
        >>> print(results.typicality.summary().as_text())  # doctest: +ELLIPSIS
        Typicality of 6 sequences
        =========================
        Each sequence is judged by a model fitted without it (leave-one-out)...
        """
        s = Summary(f"Typicality of {len(self.table)} sequences")
        s.add_text(self.method())
        s.add_table(self.table[_shown(self.table) + [self.flag_column]], "Leave-one-out typicality")
        for name, text in self.explanations().items():
            if text.startswith("flagged") or "froze" in text:
                s.add_text(f"{name}: {text}")
        return s


_SHOWN = ["distance (Mahalanobis)", "distance p-value", "residual", "residual p-value",
          "typicality p-value", "corrected p-value", "frozen frames", "alignment cost"]


def _shown(table):
    return [c for c in _SHOWN if c in table.columns]


def _gate_text(gate):
    return "" if gate is None or not np.isfinite(gate) else f"{float(gate):.6g}"


def _modes_used(table) -> str:
    used = sorted(set(int(m) for m in table["modes used"])) if "modes used" in table else []
    return "the kept" if not used else (str(used[0]) if len(used) == 1 else f"{used[0]}-{used[-1]}")


def _var_name(column: str) -> str:
    keep = "".join(ch if ch.isalnum() else "_" for ch in column.lower())
    while "__" in keep:
        keep = keep.replace("__", "_")
    return keep.strip("_")


@dataclass
class DynamicsResults:
    """A fitted dynamics model, the scores of its sequences and their typicality.

    Parameters
    ----------
    model : DynamicsModel
        The fitted model.
    scores : xarray.DataArray
        Every sequence's scores, ``(sequence, dynamics_mode)``.
    typicality : TypicalityResults, optional
        Their leave-one-out typicality (None when not judged).
    sequences : list of str
        The sequences' names.

    Examples
    --------
    >>> from dynmodel.dynamics import fit_dynamics
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> results = fit_dynamics(aligned, n_bootstrap=19)
    >>> results.scores.dims, results.typicality.correction
    (('sequence', 'dynamics_mode'), 'holm')
    """

    model: DynamicsModel
    scores: xr.DataArray
    typicality: TypicalityResults | None = None
    sequences: list = field(default_factory=list)

    def to_dataframe(self) -> pd.DataFrame:
        """One row per sequence: scores on every mode, then the typicality columns.

        Returns
        -------
        pandas.DataFrame
            Indexed by sequence.

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> results = fit_dynamics(aligned, n_bootstrap=19)
        >>> table = results.to_dataframe()
        >>> table.columns[0], len(table)
        ('score on mode 1', 6)
        """
        t = self.scores.to_pandas()
        t.columns = [f"score on mode {m}" for m in t.columns]
        t.index = t.index.astype(str)
        if self.typicality is not None:
            t = t.join(self.typicality.to_dataframe())
        return t

    def to_dataset(self) -> xr.Dataset:
        """Scores, mean dynamics, modes table and typicality as one labelled dataset.

        Returns
        -------
        xarray.Dataset
            The model's dataset (:func:`~dynmodel.dynamics.model_to_dataset`) with ``score`` and the
            typicality variables.

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> results = fit_dynamics(aligned, n_bootstrap=19)
        >>> ds = results.to_dataset()
        >>> ds.score.dims, ds.attrs["model"].startswith("DynamicsModel(")
        (('sequence', 'dynamics_mode'), True)
        """
        from .storage import model_to_dataset

        ds = model_to_dataset(self.model)
        ds["score"] = self.scores
        if self.typicality is not None:
            ds = ds.merge(self.typicality.to_dataset(), compat="override")
        ds.attrs.update(self.model.provenance())
        return ds

    def summary(self) -> Summary:
        """The model and the typicality in plain words, with the modes table and the p-values.

        Returns
        -------
        Summary
            Print ``summary().as_text()`` or embed ``as_html()``.

        Examples
        --------
        >>> from dynmodel.dynamics import fit_dynamics
        >>> from dynmodel.dynamics.simulate import simulate_aligned
        >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
        >>> results = fit_dynamics(aligned, n_bootstrap=19)
        >>> print(results.summary().as_text())  # doctest: +ELLIPSIS
        Dynamics model of 6 sequences (timing and amplitude)
        ====================================================
        Timing is the log rate of each sequence's time map...
        """
        m = self.model
        what = {"both": "timing and amplitude", "timing": "timing", "amplitude": "amplitude"}[m.part]
        s = Summary(f"Dynamics model of {m.n_sequences_} sequences ({what})")
        mean_duration = float(m.mean_time_map_.values[-1] - m.mean_time_map_.values[0]) / m.fps_
        ref_duration = (len(m.mean_time_map_) - 1) / m.fps_
        text = (
            f"Timing is the log rate of each sequence's time map, amplitude its trajectory on the common "
            f"time base of {len(m.mean_time_map_)} reference frames ({m.reference_ or 'reference'}). "
            f"The mean timing runs on the group's mean time base: {mean_duration:.2f} s, against "
            f"{ref_duration:.2f} s for the reference. {m.n_modes_} modes kept, explaining "
            f"{100 * float(m.explained_variance_ratio_.sum()):.1f} % of the variance."
        )
        if m.part == "both":
            text += (f" Balance: each block scaled to unit total variance, then timing given "
                     f"{100 * m.timing_weight:g} % and amplitude {100 * (1 - m.timing_weight):g} % of the total.")
        s.add_text(text)
        s.add_table(m.modes_table(), "Modes of dynamics", float_format="{:.1f}")
        if self.typicality is not None:
            s.add_text(self.typicality.method())
            s.add_table(self.typicality.table[_shown(self.typicality.table) + [self.typicality.flag_column]],
                        "Leave-one-out typicality")
            for name, text in self.typicality.explanations().items():
                if text.startswith("flagged") or "froze" in text:
                    s.add_text(f"{name}: {text}")
        return s


def fit_dynamics(aligned, n_modes=None, variance=0.95, part="both", timing_weight=0.5, min_rate=None, level=0.05,
                 correction="holm", n_bootstrap=999, random_state=0, typicality=True, realign="auto",
                 tails="gaussian", null_scale="auto", rate_floor=0.45,
                 realign_step_pattern="auto", realign_smoothing=None,
                 confirm_smoothing="auto") -> DynamicsResults:
    """Fit a :class:`DynamicsModel`, score every sequence and judge its typicality, in one call.

    ``n_modes``, ``variance``, ``part``, ``timing_weight`` and ``min_rate`` are the model's
    (:class:`DynamicsModel`); ``level``, ``correction``, ``n_bootstrap``, ``random_state``,
    ``realign``, ``tails``, ``null_scale``, ``rate_floor``, ``realign_step_pattern``,
    ``realign_smoothing`` and ``confirm_smoothing`` the typicality's (:func:`dynmodel.dynamics.typicality.typicality`).

    Parameters
    ----------
    aligned : xarray.Dataset
        An ``aligned`` dataset with at least 5 sequences (4 to judge each one).
    n_modes, variance, part, timing_weight, min_rate
        The model's parameters (see :class:`DynamicsModel`).
    level : float
        Family-wise error rate at which sequences are flagged atypical.
    correction : {"holm", "bonferroni", "fdr_bh", "none"}
        Multiple-testing correction of the typicality p-values.
    n_bootstrap : int
        Draws of the simulated null per sequence.
    random_state : int or numpy.random.Generator
        Seed of the simulation.
    typicality : bool
        Judge the typicality (False: only fit and score).
    realign, tails, null_scale, rate_floor, realign_step_pattern, realign_smoothing, confirm_smoothing
        The typicality's options (see :func:`dynmodel.dynamics.typicality.loo_statistics`): judge
        each sequence on a time base made without it, the null's tails (``"auto"``: a
        heavy-tailed null must agree where the others look heavy-tailed), which null each part is
        judged against (the other members' own statistics from 20 sequences), the floor of
        frozen time maps' rates, the re-alignment's DTW step pattern (``"symmetricP1"``
        unless ``tails=`` is a number), the smoothing of the features it compares (``dm.align``'s),
        and that of a second re-alignment which must agree where a flag is made (9 frames from
        20 to 49 sequences).

    Returns
    -------
    DynamicsResults
        The model, the scores and the typicality.

    Examples
    --------
    >>> from dynmodel.dynamics import fit_dynamics
    >>> from dynmodel.dynamics.simulate import simulate_aligned
    >>> aligned, _ = simulate_aligned(n_sequences=6, n_frames=30)
    >>> results = fit_dynamics(aligned, n_bootstrap=19)
    >>> results.sequences == aligned.sequence.values.tolist(), results.typicality.atypical()
    (True, [])
    """
    from .typicality import typicality as judge

    model = DynamicsModel(n_modes=n_modes, variance=variance, part=part, timing_weight=timing_weight,
                          min_rate=min_rate).fit(aligned)
    typ = judge(model, aligned, level=level, correction=correction, n_bootstrap=n_bootstrap,
                random_state=random_state, realign=realign, tails=tails, null_scale=null_scale,
                rate_floor=rate_floor, realign_step_pattern=realign_step_pattern,
                realign_smoothing=realign_smoothing, confirm_smoothing=confirm_smoothing) if typicality else None
    return DynamicsResults(model=model, scores=model.transform(aligned), typicality=typ,
                           sequences=[str(s) for s in aligned[D.SEQUENCE].values])
