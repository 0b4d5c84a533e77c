"""Sphinx configuration of qpik's documentation: the guides in Markdown (MyST), the API reference
from the docstrings (Google style, with reST roles and ``.. math::``).

    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import importlib.util

import qpik

project = "qpik"
release = version = qpik.__version__
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.napoleon",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
# _generated/ holds the tables the benchmark scripts write; the guides include them.
exclude_patterns = ["_build", "_generated"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # a NamedTuple's fields are documented once, by autodoc
html_theme = "furo" if importlib.util.find_spec("furo") else "alabaster"
html_title = f"qpik {release}"


_PROSE: dict[str, list[str]] = {}


def _keep_prose(app, what, name, obj, options, lines):  # type: ignore[no-untyped-def]
    """qpik's property and attribute docstrings are prose ("Weights of the rows, read-only:
    make a new task to change them"), not napoleon's "type: description" (the type comes from
    the annotation): they are kept as written, around napoleon."""
    if what in ("attribute", "property"):
        _PROSE[name] = list(lines)


def _restore_prose(app, what, name, obj, options, lines):  # type: ignore[no-untyped-def]
    if name in _PROSE:
        lines[:] = _PROSE.pop(name)


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("autodoc-process-docstring", _keep_prose, priority=400)  # before napoleon (500)
    app.connect("autodoc-process-docstring", _restore_prose, priority=600)  # and after it
