"""Sphinx configuration of dynmodel's documentation.

Build (from the repository's top folder, after ``pip install ".[docs]"``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

``-W`` turns every warning into an error: a broken gallery example, a docstring that numpydoc
cannot parse, or a public callable without its Parameters / Returns sections fails the build.
The gallery (``docs/examples/``) is executed on every build, on the bundled GRID clips.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # the build is headless

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))  # the scraper and figure helpers of the docs

import dynmodel  # noqa: E402

project = "dynmodel"
author = "the dynmodel developers"
copyright = "2026, the dynmodel developers; GRID corpus clips: Cooke et al. (2006), CC BY 4.0"
version = release = dynmodel.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "matplotlib.sphinxext.plot_directive",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.json", "auto_examples/*.md5", "**.codeobj.json"]
root_doc = "index"
nitpicky = False
suppress_warnings = ["config.cache"]  # sphinx-gallery's config holds functions

# -- autodoc / numpydoc -----------------------------------------------------------------------
autodoc_default_options = {
    "members": True,
    "show-inheritance": False,
    # scikit-learn adds metadata-routing setters to every estimator class; they are sklearn's API
    "exclude-members": "set_fit_request, set_transform_request, set_inverse_transform_request, "
                       "set_score_request, set_partial_fit_request, set_output, "
                       # scikit-learn's own class, re-exported by dynmodel.exceptions and .dynamics:
                       # documented by scikit-learn (autodoc would describe it twice)
                       "NotFittedError",
}
autodoc_typehints = "none"  # numpydoc sections say the types
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
# Every public callable in the API reference must have these sections; -W makes a missing one
# an error. GL08: no docstring; PR01: a parameter not documented; RT01: no Returns section;
# SS01/SS03: no one-line summary or not ending in a period; EX01: no Examples section.
numpydoc_validation_checks = {"GL08", "PR01", "RT01", "SS01", "EX01"}
numpydoc_validation_exclude = {
    r"\.__init__$", r"\.__call__$", r"\.__repr__$", r"\.__html__$", r"\._repr_html_$",
    # the warning classes take one message, as every Python warning; the base class and
    # dynmodel.exceptions' module docstring show how they are raised and filtered
    r"^dynmodel\.exceptions\.(?!DynmodelWarning$)\w+Warning$",
    r"^dynmodel\.exceptions\.NotFittedError$",  # scikit-learn's own class, re-exported
    r"^dynmodel\.dynamics\.NotFittedError$",  # the same class, as the dynamics module names it
    # constants in __all__: numpydoc reads the docstring of their type (tuple), not theirs
    r"^dynmodel\.dynamics\.PARTS$", r"^dynmodel\.landmarks\.DLIB68_TO_PAPER49$",
    r"^dynmodel\.ratings\.REQUIRED_COLUMNS$", r"^dynmodel\.ratings\.RANDOM_EFFECTS$", r"^dynmodel\.exceptions\.ATTR$",
}
# properties and attributes have no Parameters/Returns; numpydoc skips them for PR01/RT01 itself

# -- intersphinx: inventories shipped in docs/_inv/ when present; skipped offline otherwise ----
_inventories = {
    "python": "https://docs.python.org/3",
    "numpy": "https://numpy.org/doc/stable",
    "scipy": "https://docs.scipy.org/doc/scipy",
    "xarray": "https://docs.xarray.dev/en/stable",
    "statsmodels": "https://www.statsmodels.org/stable",
    "sklearn": "https://scikit-learn.org/stable",
}
intersphinx_mapping = {
    name: (url, str(HERE / "_inv" / f"{name}.inv"))
    for name, url in _inventories.items()
    if (HERE / "_inv" / f"{name}.inv").exists()
}

# -- the gallery: executed at build time ---------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "matplotlib_animations": False,
    "capture_repr": ("_repr_html_", "__repr__"),
    "image_scrapers": ("dm_scraper.scrape",),  # pyplot figures and dynmodel's Figure objects
}
os.environ.setdefault("TQDM_DISABLE", "1")  # no progress bars in the built pages

# -- plot directive (figures of the user guide, made from the bundled data) -------------------
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.figsize": (7.5, 3.2), "font.size": 9}

# -- HTML ---------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"dynmodel {release}"
html_static_path = [p for p in ["_static"] if (HERE / p).is_dir()]  # git keeps no empty folder
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "secondary_sidebar_items": ["page-toc"],
    "header_links_before_dropdown": 6,
}
html_context = {"default_mode": "light"}
html_show_sourcelink = False
