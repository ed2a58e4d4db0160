"""Parameter checks, written once: an option, a type, a range, a name in a dataset.

Every public function checks its arguments with these, so that every message has the same
shape (MNE's ``_check_option`` style): the parameter, what is allowed, what was received.

Examples
--------
>>> check_option("method", "gdtw", ("dtw", "ddtw", "wddtw", "gwddtw"))
Traceback (most recent call last):
ValueError: Invalid value for 'method': allowed are 'dtw', 'ddtw', 'wddtw', 'gwddtw', got 'gdtw'.
>>> check_range("alpha", 1.5, low=-5, high=5)
1.5
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Iterable

__all__ = ["check_option", "check_type", "check_range", "check_int", "check_name", "check_names",
           "allowed_text"]


def allowed_text(allowed: Iterable[Any]) -> str:
    """``'a', 'b', 'c'`` for the allowed values of a message."""
    return ", ".join(repr(a) for a in allowed)


def check_option(name: str, value, allowed: Iterable[Any], extra: str = ""):
    """Return ``value`` if it is one of ``allowed``, else a ``ValueError`` that lists them.

    Parameters
    ----------
    name : str
        The parameter's name, as the user wrote it.
    value : object
        What the user gave.
    allowed : iterable
        The values allowed.
    extra : str
        A sentence added to the message (e.g. how to choose).
    """
    allowed = tuple(allowed)
    try:
        ok = value in allowed
    except TypeError:  # unhashable or incomparable
        ok = False
    if not ok:
        raise ValueError(f"Invalid value for {name!r}: allowed are {allowed_text(allowed)}, got {value!r}."
                         + (f" {extra}" if extra else ""))
    return value


def check_type(name: str, value, types, what: str | None = None):
    """Return ``value`` if it is an instance of ``types``, else a ``TypeError`` naming them."""
    if not isinstance(value, types):
        if what is None:
            seq = types if isinstance(types, tuple) else (types,)
            what = " or ".join(t.__name__ for t in seq)
        raise TypeError(f"{name!r} must be {what}, got {type(value).__name__} ({value!r}).")
    return value


def check_range(name: str, value, low: float | None = None, high: float | None = None,
                low_inclusive: bool = True, high_inclusive: bool = True) -> float:
    """A finite real number within ``[low, high]`` (bounds optional), as float, or a clear error."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name!r} must be a number, got {type(value).__name__} ({value!r}).")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"Invalid value for {name!r}: must be a finite number, got {value!r}.")
    bad_low = low is not None and (value < low if low_inclusive else value <= low)
    bad_high = high is not None and (value > high if high_inclusive else value >= high)
    if bad_low or bad_high:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        interval = ("[" if low_inclusive else "(") + f"{lo}, {hi}" + ("]" if high_inclusive else ")")
        raise ValueError(f"Invalid value for {name!r}: allowed are numbers in {interval}, got {value!r}.")
    return value


def check_int(name: str, value, low: int | None = None, high: int | None = None) -> int:
    """An integer within ``[low, high]`` (bounds optional), or a clear error (``True`` is refused)."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise TypeError(f"{name!r} must be an integer, got {type(value).__name__} ({value!r}).")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        lo = "" if low is None else f">= {low}"
        hi = "" if high is None else f"<= {high}"
        rule = " and ".join(x for x in (lo, hi) if x)
        raise ValueError(f"Invalid value for {name!r}: allowed are integers {rule}, got {value!r}.")
    return value


def check_name(name: str, value, names: Iterable[str], what: str = "sequence") -> str:
    """``value`` if it names one of ``names`` (e.g. the sequences of a dataset), else a clear error."""
    names = [str(n) for n in names]
    if not isinstance(value, str) or value not in names:
        shown = names if len(names) <= 12 else names[:12] + [f"... ({len(names)} in all)"]
        raise ValueError(f"Invalid value for {name!r}: no {what} {value!r}; the {what}s are "
                         f"{', '.join(shown)}.")
    return value


def check_names(name: str, values: Iterable[str], names: Iterable[str], what: str = "sequence") -> list[str]:
    """Every element of ``values`` names one of ``names``; all unknown ones are listed at once."""
    names = [str(n) for n in names]
    values = [values] if isinstance(values, str) else list(values)
    unknown = [v for v in values if v not in names]
    if unknown:
        raise ValueError(f"Invalid value for {name!r}: unknown {what}(s) {unknown}; the {what}s are "
                         f"{', '.join(names)}.")
    return values
