"""Landmark schemes: names and facial regions of each point.

``dlib68`` is the iBUG 300-W 68-point scheme that dlib, OpenFace and most trackers use;
``paper49`` is the 49-point scheme of the paper (``dlib68`` without the jaw, points 0-16, and the
inner mouth corners, 60 and 64).

Examples
--------
>>> from dynmodel.landmarks import schemes
>>> names, regions = schemes.scheme("dlib68")
>>> len(names), names[48], regions[48]
(68, 'mouth_outer_0', 'mouth')
>>> len(schemes.scheme("paper49")[0])
49
"""

from __future__ import annotations

import numpy as np

__all__ = ["scheme", "DLIB68_TO_PAPER49", "known_schemes"]

_DLIB68_PARTS = [
    # (name prefix, first index, last index inclusive, region)
    ("jaw", 0, 16, "jaw"),
    ("right_brow", 17, 21, "brows"),
    ("left_brow", 22, 26, "brows"),
    ("nose_bridge", 27, 30, "nose"),
    ("nose_base", 31, 35, "nose"),
    ("right_eye", 36, 41, "eyes"),
    ("left_eye", 42, 47, "eyes"),
    ("mouth_outer", 48, 59, "mouth"),
    ("mouth_inner", 60, 67, "mouth"),
]


def _dlib68() -> tuple[list[str], list[str]]:
    names, regions = [], []
    for prefix, first, last, region in _DLIB68_PARTS:
        for k in range(last - first + 1):
            names.append(f"{prefix}_{k}")
            regions.append(region)
    return names, regions


#: indices into dlib68 of the paper's 49 points (no jaw, no inner mouth corners 60 and 64)
DLIB68_TO_PAPER49 = np.array([i for i in range(17, 68) if i not in (60, 64)])


def known_schemes() -> list[str]:
    """Names of the landmark schemes dynmodel knows by name.

    Returns
    -------
    list of str
        Scheme names, as :func:`scheme` takes.

    Examples
    --------
    >>> "dlib68" in known_schemes()
    True
    """
    return ["dlib68", "paper49", "mediapipe478"]


def scheme(name: str) -> tuple[list[str], list[str]]:
    """Return ``(landmark_names, regions)`` of a named scheme.

    Parameters
    ----------
    name : str
        One of :func:`known_schemes`.

    Returns
    -------
    landmark_names : list of str
        One name per point.
    regions : list of str
        The face region of each point (``"jaw"``, ``"mouth"``, ...).

    Examples
    --------
    >>> names, regions = scheme("dlib68")
    >>> len(names), regions[0]
    (68, 'jaw')
    """
    if name == "dlib68":
        return _dlib68()
    if name == "paper49":
        names, regions = _dlib68()
        return [names[i] for i in DLIB68_TO_PAPER49], [regions[i] for i in DLIB68_TO_PAPER49]
    if name == "mediapipe478":
        from .mediapipe_regions import mediapipe478_regions

        regions = mediapipe478_regions()
        return [f"mp_{i}" for i in range(478)], regions
    from .._validation import check_option

    check_option("scheme", name, known_schemes())
    raise AssertionError(f"scheme {name!r} is listed in known_schemes() but has no definition")
