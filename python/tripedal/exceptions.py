"""Every exception the package raises, in one module.

- :class:`InvalidParameterError` (a ``ValueError``): an input outside its allowed range, raised
  before any work starts; it carries ``name``, ``value`` and ``allowed`` and survives ``pickle``
  (so it comes back intact from a process pool or a dask worker). The Rust core raises this very
  class.
- :class:`DataFileError` (an ``OSError``): a file that cannot be read or written, or whose contents
  are malformed; it carries the file name.
- :class:`IntegrationError`, :class:`GaitMapBuildError` (``RuntimeError``): work that ran and failed.
- :class:`PlantError` and its hardware subclasses: a plant that cannot go on.
- :class:`TripedalWarning` (a ``UserWarning``): a value that is allowed but implausible for
  this robot, most likely given in the wrong unit; the message names the likely slip.
"""

from __future__ import annotations

from typing import Any, Optional

__all__ = [
    "BoardNotAnswering",
    "DataFileError",
    "EchoingBoard",
    "GaitMapBuildError",
    "HardwareError",
    "IntegrationError",
    "InvalidParameterError",
    "NoValidPose",
    "PlantError",
    "PortLost",
    "ReadyTimeout",
    "TripedalWarning",
]


class InvalidParameterError(ValueError):
    """An input outside its allowed range; the message names it and what is allowed.

    ``name`` is the parameter as the user spelled it (``"mass"``, ``"--rtol"``), ``value`` the
    offending value formatted for a person, ``allowed`` what would be accepted. Built from those
    three, the message reads ``"{name} = {value} is not allowed: {allowed}"``.

    >>> import tripedal as tp
    >>> try:
    ...     tp.Robot(mass=-1.0)
    ... except tp.InvalidParameterError as e:
    ...     print(e.name, "|", e.allowed)
    mass | a finite number > 0 [kg]
    """

    def __init__(self, message: str, name: str = "", value: str = "", allowed: str = "") -> None:
        super().__init__(message)
        self.name = name
        self.value = value
        self.allowed = allowed

    @classmethod
    def of(cls, name: str, value: Any, allowed: str) -> InvalidParameterError:
        """The error for parameter ``name`` holding ``value``; ``allowed`` says what is."""
        shown = _short(value)
        return cls(f"{name} = {shown} is not allowed: {allowed}", name, shown, allowed)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.name, self.value, self.allowed))


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, so a message never embeds a whole array."""
    try:
        text = value if isinstance(value, str) and not value == "" else repr(value)
    except Exception:
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class TripedalWarning(UserWarning):
    """A value that is allowed but implausible for this robot (amplitudes that look like
    radians, a length that looks like centimetres, a mass that looks like grams); the message
    names the value and the likely unit slip. Silence it with ``warnings.filterwarnings("ignore",
    category=tripedal.TripedalWarning)``, or make it an error with ``"error"``."""


class DataFileError(OSError):
    """A file that cannot be read or written, or whose contents are malformed.

    ``filename`` names the file (as ``OSError`` does); the message says what is wrong with it.
    """

    def __init__(self, filename: Any, problem: str) -> None:
        super().__init__(f"{filename}: {problem}")
        self.filename = str(filename)
        self.problem = problem

    def __str__(self) -> str:
        return f"{self.filename}: {self.problem}"

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.filename, self.problem))


class IntegrationError(RuntimeError):
    """A simulation that did not reach ``t_end``; ``trajectory`` holds what was computed."""

    def __init__(self, trajectory: Any) -> None:
        super().__init__(f"simulation failed (status {trajectory.status}): {trajectory.message}")
        self.trajectory = trajectory


class GaitMapBuildError(RuntimeError):
    """Some simulations of a map build failed; ``status`` holds every run's status, shape as the map."""

    def __init__(self, message: str, status: Optional[Any] = None) -> None:
        super().__init__(message)
        self.status = status

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (str(self), self.status))


class PlantError(RuntimeError):
    """A plant that cannot go on (integration failure, robot out of the camera's view, lost
    device). :func:`tripedal.control.follow_path` ends the run and keeps what was measured."""


class HardwareError(PlantError):
    """A fault of the boards or the link; the message names the port and what to check. A
    :class:`PlantError`, so :func:`tripedal.control.follow_path` ends the run with it and keeps
    everything measured."""


class BoardNotAnswering(HardwareError):
    """A board printed no boot line within ``boot_timeout`` after its port was opened."""


class ReadyTimeout(HardwareError):
    """The motor board printed no ready line within a command's duration plus ``ready_margin``."""


class PortLost(HardwareError):
    """A port failed mid-run (cable unplugged, board powered off, device node gone)."""


class NoValidPose(HardwareError):
    """The camera delivered no frame consistent with the robot's markers within ``pose_timeout``."""


class EchoingBoard(HardwareError):
    """The motor board sent the command bytes back: it echoes its input instead of running the motor firmware."""
