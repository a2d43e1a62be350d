"""Sphinx configuration of the documentation: ``sphinx-build -W -b html docs docs/_build``.

The pages are reST and Markdown (MyST: the guides control.md and surface.md are built as they
are); the API reference and the command-line reference are generated from the installed package
by ``_ext/tripedal_docs.py``.
"""

import sys
from importlib import metadata
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

project = "tripedal"
author = "The tripedal contributors"
release = metadata.version("tripedal")
version = release
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode", "myst_parser", "tripedal_docs"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# Every module page lists its members explicitly (tripedal-module), so no default member list.
autodoc_default_options = {"undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Type hints name matplotlib, numpy and pandas types that this reference does not document.
nitpicky = False
napoleon_google_docstring = True
napoleon_numpy_docstring = True
myst_heading_anchors = 3
html_theme = "alabaster"
html_title = f"tripedal {release}"
exclude_patterns = ["_build", "_ext", "**/.ipynb_checkpoints"]
