"""Sphinx configuration of the API reference: ``sphinx-build -W -b html docs/api <out>``."""

from importlib import metadata

project = "tripedal"
author = "The tripedal contributors"
release = metadata.version("tripedal")
version = release
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode"]
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# Type hints name matplotlib, numpy and pandas types that this reference does not document.
nitpicky = False
napoleon_google_docstring = True
napoleon_numpy_docstring = True
html_theme = "alabaster"
exclude_patterns = ["_build"]
