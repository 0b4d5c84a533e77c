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
