"""The option value types of the ``tripedal`` command line: numbers checked by the shared input
checks (:mod:`tripedal._validation`), comma-separated lists, and ``--alphas`` ranges counted before
they are built. Each raises ``argparse.ArgumentTypeError``, so a bad value exits with status 2 and
argparse's message naming the flag."""

from __future__ import annotations

import argparse
import math
from typing import Any, Callable, Optional

import numpy as np

from .. import _validation as check
from ..exceptions import DataFileError, InvalidParameterError

__all__ = [
    "CONTROLLERS",
    "MAX_ALPHAS",
    "controller_name",
    "controller_names",
    "drag_area",
    "finite_float",
    "int_in",
    "limb_floats",
    "non_negative_float",
    "non_negative_int",
    "parse_alphas",
    "parse_floats",
    "parse_waypoints",
    "positive_float",
    "positive_floats",
    "positive_int",
    "robot_file",
    "stuck_limb",
    "surface_spec",
    "triple",
]


def _number_type(check_value: Callable[[str, Any], Any], what: str) -> Callable[[str], Any]:
    """An argparse type: ``text`` parsed as a number (``int`` if ``what`` says integer) and
    checked by one of the shared helpers, whose words become argparse's message."""

    def parse(text: str) -> Any:
        try:
            value: Any = int(text) if what == "integer" else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if what == 'integer' else 'a number'}") from None
        try:
            return check_value("value", value)
        except InvalidParameterError as e:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {e.allowed}") from None

    parse.__name__ = what
    return parse


#: argparse types: a finite number, one > 0, one >= 0, an integer >= 1, an integer >= 0.
finite_float = _number_type(check.finite, "finite number")
positive_float = _number_type(check.positive, "positive number")
non_negative_float = _number_type(check.non_negative, "non-negative number")
positive_int = _number_type(lambda name, v: check.integer(name, v, minimum=1), "integer")
non_negative_int = _number_type(lambda name, v: check.integer(name, v, minimum=0), "integer")


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer from ``low`` to ``high``."""
    return _number_type(lambda name, v: check.integer(name, v, minimum=low, maximum=high), "integer")


def stuck_limb(text: str) -> tuple[int, float]:
    """An argparse type: ``LIMB`` or ``LIMB=ANGLE_DEG`` (limb from 1, default angle 0 deg), the
    angle finite and within the servo's +-90 deg; the limb's upper bound is the robot's, checked
    where the robot is known."""
    from ..command import check_stuck_limbs

    limb_text, _, angle_text = text.partition("=")
    try:
        limb, angle = int(limb_text), float(angle_text) if angle_text.strip() else 0.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LIMB or LIMB=ANGLE_DEG (a limb number from 1, an angle [deg])") from None
    try:
        ((k, a),) = check_stuck_limbs("--stuck-limb", {limb: angle}).items()
    except InvalidParameterError as e:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {e.allowed}") from None
    return k, a


def drag_area(text: str) -> float:
    """An argparse type: a drag area C_d A_d [m^2] > 0, or ``paper`` (0.02, C_d = 1, A_d = 0.02
    m^2) or ``fitted`` (the area fitted to the paper's runs in flow)."""
    from ..turbulence import FITTED_DRAG_AREA_M2, PAPER_DRAG_AREA_M2

    named = {"paper": PAPER_DRAG_AREA_M2, "fitted": FITTED_DRAG_AREA_M2}
    if text.strip().lower() in named:
        return named[text.strip().lower()]
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number, 'paper' or 'fitted'") from None
    try:
        return check.in_range("value", value, 1e-9, 100.0, "m^2")
    except InvalidParameterError as e:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {e.allowed}") from None


#: The controllers of ``--controller`` and ``--controllers``.
CONTROLLERS = ("basic", "pi", "mpc")


def _choice_error(name: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"invalid choice: {name!r} (choose from {', '.join(repr(k) for k in CONTROLLERS)})")


def controller_name(text: str) -> str:
    """An argparse type: a controller name in any case (``PI`` is ``pi``); argparse's ``choices``
    then checks it."""
    return text.strip().lower()


def controller_names(text: str) -> tuple[str, ...]:
    """An argparse type: ``"basic,pi,mpc"``, a comma-separated list of distinct controller
    names in any case."""
    names = [controller_name(k) for k in text.split(",") if k.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"{text!r} names no controller: choose from {', '.join(repr(k) for k in CONTROLLERS)}")
    for k, name in enumerate(names):
        if name not in CONTROLLERS:
            raise _choice_error(name)
        if name in names[:k]:
            raise argparse.ArgumentTypeError(f"{name!r} is given twice")
    return tuple(names)


def robot_file(text: str) -> Any:
    """An argparse type: the :class:`tripedal.Robot` of a JSON file (``Robot.save_json``), read
    here, so that a bad file stops the command before any work."""
    from ..model import Robot

    try:
        return Robot.load_json(text)
    except (InvalidParameterError, DataFileError) as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def parse_floats(text: str, n: Optional[int] = None) -> list[float]:
    """Parses ``"a,b,c"`` into finite floats; ``n`` demands exactly that many."""
    try:
        values = [float(v) for v in text.replace(";", ",").split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: finite numbers")
    if n is not None and len(values) != n:
        raise argparse.ArgumentTypeError(f"{text!r} has {len(values)} numbers, expected {n}")
    if not values:
        raise argparse.ArgumentTypeError(f"{text!r} has no numbers")
    return values


def positive_floats(text: str) -> list[float]:
    """An argparse type: ``"a,b,c"``, each a finite number > 0."""
    values = parse_floats(text)
    if not all(v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: numbers > 0")
    return values


def limb_floats(text: str) -> list[float]:
    """An argparse type: ``"a1,...,aN"``, one finite number per limb of a robot of 3 to 12 limbs."""
    values = parse_floats(text)
    if not check.MIN_LIMBS <= len(values) <= check.MAX_LIMBS:
        raise argparse.ArgumentTypeError(f"{text!r} has {len(values)} numbers: allowed are {check.MIN_LIMBS} to {check.MAX_LIMBS}, one per limb")
    return values


def triple(text: str) -> list[float]:
    """An argparse type: ``"a,b,c"``, exactly three finite numbers."""
    return parse_floats(text, 3)


def parse_waypoints(text: str) -> list[tuple[float, float]]:
    """An argparse type: ``"x,y;x,y;..."`` [m], at least one point."""
    points = []
    for part in text.split(";"):
        if part.strip():
            x, y = parse_floats(part, 2)
            points.append((x, y))
    if not points:
        raise argparse.ArgumentTypeError(f"{text!r} has no waypoints: allowed is 'x,y;x,y;...' [m]")
    return points


#: Most amplitudes ``--alphas`` may list (each is one simulation per mu).
MAX_ALPHAS = 100_000


def parse_alphas(text: str) -> list[float]:
    """``"0:30:1"`` (start:stop:step, stop included) or ``"0,10,20"`` [deg]; at most
    ``MAX_ALPHAS`` values, counted before any is made."""
    if ":" in text:
        try:
            parts = [float(v) for v in text.split(":")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not start:stop[:step] in degrees") from None
        if len(parts) not in (2, 3) or not all(math.isfinite(v) for v in parts) or (len(parts) == 3 and parts[2] <= 0):
            raise argparse.ArgumentTypeError(f"{text!r}: allowed is start:stop[:step] of finite numbers with step > 0")
        start, stop, step = parts[0], parts[1], parts[2] if len(parts) == 3 else 1.0
        count = math.floor((stop - start) / step + 0.5) + 1
        if count > MAX_ALPHAS:
            raise argparse.ArgumentTypeError(f"{text!r} gives {count:.3g} amplitudes: allowed are at most {MAX_ALPHAS}")
        if count < 1:
            raise argparse.ArgumentTypeError(f"{text!r} gives no amplitudes: allowed is start <= stop")
        return [float(v) for v in np.arange(start, stop + step / 2, step)]
    return parse_floats(text)


def surface_spec(text: str) -> Any:
    """A :class:`tripedal.Surface` from ``--surface`` text (see ``tripedal.surface.SPEC_HELP``),
    its file read here, so that a bad surface stops the command before any work."""
    from ..surface import parse_surface

    try:
        return parse_surface(text)
    except (InvalidParameterError, DataFileError) as e:
        raise argparse.ArgumentTypeError(str(e)) from None
