"""Warnings and errors of dynmodel: every fallback warns, and says so in the result's attrs.

dynmodel never guesses silently. Where it takes a fallback (fills a gap, resamples a frame rate,
ignores an option that does not apply, extrapolates beyond what a model has seen) it raises one
of the warning classes below, all subclasses of :class:`DynmodelWarning`, and records the
message in the ``dynmodel_warnings`` attribute of the dataset it returns (one line per warning),
so that the report's provenance section and anyone reading the file later see it too.

Filter them as any Python warning::

    import warnings
    from dynmodel.exceptions import DynmodelWarning
    warnings.simplefilter("error", DynmodelWarning)     # make every fallback an error

Examples
--------
>>> import warnings, xarray as xr
>>> from dynmodel.exceptions import FilledFramesWarning, warn
>>> ds = xr.Dataset()
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     ds = warn(FilledFramesWarning("2 missing frames filled by interpolation"), ds)
>>> caught[0].category.__name__, ds.attrs["dynmodel_warnings"]
('FilledFramesWarning', 'FilledFramesWarning: 2 missing frames filled by interpolation')
"""

from __future__ import annotations

import warnings as _warnings

from sklearn.exceptions import NotFittedError

__all__ = [
    "DynmodelWarning",
    "FilledFramesWarning",
    "FrameRateWarning",
    "ResamplingWarning",
    "ExtrapolationWarning",
    "IgnoredOptionWarning",
    "ModelSimplifiedWarning",
    "QualityWarning",
    "AudioUnavailableWarning",
    "NotFittedError",
    "warn",
    "recorded_warnings",
    "ATTR",
]

#: the attribute of a dataset that holds the warnings raised while it was made, one per line
ATTR = "dynmodel_warnings"


class DynmodelWarning(UserWarning):
    """Base class of every warning dynmodel raises: a fallback was taken; the result says so.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", DynmodelWarning)
    ...     try:
    ...         warn(FrameRateWarning("no timestamps in the file; 25 fps from its video"))
    ...     except DynmodelWarning as err:
    ...         print(type(err).__name__, "-", err)
    FrameRateWarning - no timestamps in the file; 25 fps from its video
    """


class FilledFramesWarning(DynmodelWarning):
    """Missing or low-confidence frames were filled (interpolated or padded)."""


class FrameRateWarning(DynmodelWarning):
    """The frame rate came from a fallback, or sources disagree about it."""


class ResamplingWarning(DynmodelWarning):
    """Sequences were resampled in time (variable or differing frame rates made one rate)."""


class ExtrapolationWarning(DynmodelWarning):
    """A value lies outside the range a model was fitted on (e.g. an exaggeration far from the mean)."""


class IgnoredOptionWarning(DynmodelWarning):
    """An option was given that has no effect with the other options chosen."""


class ModelSimplifiedWarning(DynmodelWarning):
    """A statistical model did not converge as specified and a simpler one was fitted instead."""


class QualityWarning(DynmodelWarning):
    """A result is computed but is doubtful (e.g. an alignment that froze many frames)."""


class AudioUnavailableWarning(DynmodelWarning):
    """A clip's audio track could not be read, so a step that uses audio went on without it."""


def warn(warning: DynmodelWarning, ds=None, stacklevel: int = 2):
    """Raise ``warning`` and, when ``ds`` is given, return a copy of it with the warning recorded.

    Parameters
    ----------
    warning : DynmodelWarning
        An instance of one of the classes above, with a message that says what was done and how
        to avoid it.
    ds : xarray.Dataset, optional
        The dataset the warning belongs to. Its ``attrs["dynmodel_warnings"]`` gains one line.
    stacklevel : int
        As for :func:`warnings.warn`, counted from the caller of this function.

    Returns
    -------
    xarray.Dataset or None
        ``ds`` with the warning recorded (a shallow copy), or None when ``ds`` is None.

    Examples
    --------
    >>> import warnings, xarray as xr
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     ds = warn(IgnoredOptionWarning("'window_size' has no effect without 'window'"), xr.Dataset())
    >>> recorded_warnings(ds)
    ["IgnoredOptionWarning: 'window_size' has no effect without 'window'"]
    """
    if not isinstance(warning, DynmodelWarning):
        raise TypeError(f"'warning' must be a DynmodelWarning instance, got {type(warning).__name__}.")
    _warnings.warn(warning, stacklevel=stacklevel + 1)
    if ds is None:
        return None
    ds = ds.copy(deep=False)
    line = f"{type(warning).__name__}: {warning}"
    previous = ds.attrs.get(ATTR, "")
    lines = [x for x in str(previous).split("\n") if x] if previous else []
    if line not in lines:
        lines.append(line)
    ds.attrs[ATTR] = "\n".join(lines)
    return ds


def recorded_warnings(ds) -> list[str]:
    """The warnings recorded in a dataset's attrs, one string each (empty list when none).

    Parameters
    ----------
    ds : xarray.Dataset
        Any dataset dynmodel made.

    Returns
    -------
    list of str
        ``"WarningClass: message"`` for every warning raised while it was made.

    Examples
    --------
    >>> import xarray as xr
    >>> recorded_warnings(xr.Dataset(attrs={"dynmodel_warnings": "A: x\\nB: y"}))
    ['A: x', 'B: y']
    """
    value = ds.attrs.get(ATTR, "")
    return [x for x in str(value).split("\n") if x]
