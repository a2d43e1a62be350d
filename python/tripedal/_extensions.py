"""Convenience methods implemented by a higher layer, without an import upwards.

``Trajectory.plot``, ``GaitMap.plot``, ``FollowResult.to_pandas`` and the like are one-line
forwards to the figures, drawing and export layers, which sit above the model: those layers
:func:`register` their functions here when they are imported (``tripedal/__init__.py`` imports
them), and the methods :func:`call` them by name, as pandas' plotting accessor does. This module
imports nothing from the package, so the model never depends on the screen.
"""

from __future__ import annotations

from typing import Any, Callable

__all__ = ["call", "register"]

_IMPLEMENTATIONS: dict[str, Callable[..., Any]] = {}


def register(name: str, function: Callable[..., Any]) -> None:
    """Makes ``function`` the implementation of the method ``name`` (e.g. ``"Trajectory.plot"``)."""
    _IMPLEMENTATIONS[name] = function


def call(name: str, *args: Any, **kwargs: Any) -> Any:
    """Calls the implementation registered as ``name``; a RuntimeError names the layer that is
    missing (a partial install, or a module imported on its own during the package's import)."""
    try:
        function = _IMPLEMENTATIONS[name]
    except KeyError:
        raise RuntimeError(f"{name} is provided by a layer that has not been imported (import tripedal first)") from None
    return function(*args, **kwargs)
