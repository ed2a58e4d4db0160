"""Let ``dynmodel.align(...)`` and ``dynmodel.render(...)`` work although they are sub-packages.

The R-style API (:mod:`dynmodel.api`) has functions named like the pipeline stages that do the
work (``dm.align``, ``dm.render``). Python sets the attribute ``dynmodel.align`` to the
sub-package as soon as anything imports it, so the function would be shadowed. Giving the
sub-package's module object a ``__call__`` (module ``__class__`` assignment, allowed since
Python 3.5) keeps both: ``dynmodel.align`` is the sub-package, and calling it calls
:func:`dynmodel.api.align`.
"""

from __future__ import annotations

import sys
import types


def make_callable(module_name: str, api_name: str) -> None:
    """Make the module ``module_name`` callable as :mod:`dynmodel.api`'s ``api_name``."""

    class _StageModule(types.ModuleType):
        def __call__(self, *args, **kwargs):
            from . import api

            return getattr(api, api_name)(*args, **kwargs)

    _StageModule.__call__.__doc__ = f"Call :func:`dynmodel.api.{api_name}`."
    sys.modules[module_name].__class__ = _StageModule
