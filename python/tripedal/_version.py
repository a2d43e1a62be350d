"""The installed package's version, ``tripedal.__version__``: a module of its own, so that any
module can record it (a gait map file does) without importing the package above it."""

from importlib import metadata

try:
    __version__ = metadata.version("tripedal")
except metadata.PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"
