"""The installed package's version, in a module of its own so that any layer can name it without
importing the package's facade (``tripedal/__init__.py``)."""

from importlib import metadata as _metadata

__all__ = ["__version__"]

try:
    __version__ = _metadata.version("tripedal")
except _metadata.PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"
