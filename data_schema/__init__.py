"""Declarative schemas of dynmodel's on-disk datasets (installed as ``dynmodel._schemas``).

One TOML file per dataset kind; :mod:`dynmodel.schema` reads them. See ``README.md``.
"""
