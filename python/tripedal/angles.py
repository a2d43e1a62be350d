"""Angles in degrees: wrapping into an interval, and the circular mean.

Every module that wraps or averages angles uses these, so that an angle compared across the
package is wrapped the same way: :func:`wrap_deg` into ``[0, 360)`` or ``(0, 360]`` (Table II's
zones), :func:`signed_deg` into ``[-180, 180)`` (a signed error or offset), and
:func:`circular_mean_deg` of many directions, in ``(-180, 180]``.
"""

from __future__ import annotations

import warnings
from typing import Literal, Union, overload

import numpy as np

from . import _validation as check
from .exceptions import InvalidParameterError

__all__ = ["circular_mean_deg", "signed_deg", "wrap_deg"]


def wrap_deg(angle_deg: float, interval: Literal["[0, 360)", "(0, 360]"] = "[0, 360)", name: str = "theta_deg") -> float:
    """``angle_deg`` [deg] wrapped into ``interval``: ``"[0, 360)"`` (0 stays 0) or
    ``"(0, 360]"`` (0 and every multiple of 360 map to 360, as Table II's half-open zones
    need). A non-finite angle raises InvalidParameterError naming ``name``."""
    check.choice("interval", interval, ("[0, 360)", "(0, 360]"))
    return _wrap_deg(angle_deg, interval, check.text("name", name))


def _wrap_deg(angle_deg: float, interval: Literal["[0, 360)", "(0, 360]"] = "[0, 360)", name: str = "theta_deg") -> float:
    # wrap_deg for the package's own interval and name (only the angle is checked)
    wrapped = check.finite(name, angle_deg, "deg") % 360.0
    if interval == "(0, 360]":
        return 360.0 if wrapped == 0.0 else wrapped
    return wrapped


@overload
def signed_deg(angle_deg: float) -> float: ...


@overload
def signed_deg(angle_deg: np.ndarray) -> np.ndarray: ...


def signed_deg(angle_deg: Union[float, np.ndarray]) -> Union[float, np.ndarray]:
    """``angle_deg`` [deg], a number or an array of any shape, wrapped into ``[-180, 180)``:
    ``(angle + 180) % 360 - 180``, e.g. the signed difference of two directions. A number
    gives a float, an array an array of its shape; NaN stays NaN."""
    if not isinstance(angle_deg, (np.ndarray, list, tuple)):
        return (check.real("angle_deg", angle_deg, "deg", "an angle [deg] or an array of angles") + 180.0) % 360.0 - 180.0
    arr = check.float_array("angle_deg", angle_deg, "an angle [deg] or an array of angles")
    out: np.ndarray = (arr + 180.0) % 360.0 - 180.0
    return out


def circular_mean_deg(theta_deg: np.ndarray, axis: int = -1, ignore_nan: bool = False) -> np.ndarray:
    """Circular mean [deg] of angles ``theta_deg`` [deg] along ``axis``, in (-180, 180];
    ``ignore_nan`` leaves NaN entries (missing measurements) out (NaN where every entry is)."""
    allowed = "an array of angles [deg], at least one along axis"
    theta = check.float_array("theta_deg", theta_deg, allowed)
    if theta.ndim == 0:
        raise InvalidParameterError.of("theta_deg", theta_deg, allowed)
    axis = check.integer("axis", axis, minimum=-theta.ndim, maximum=theta.ndim - 1)
    if theta.shape[axis] == 0:
        raise InvalidParameterError.of("theta_deg", theta_deg, allowed)
    ignore_nan = check.flag("ignore_nan", ignore_nan)
    rad = np.radians(theta)
    if not ignore_nan:
        out: np.ndarray = np.degrees(np.arctan2(np.mean(np.sin(rad), axis=axis), np.mean(np.cos(rad), axis=axis)))
        return out
    with warnings.catch_warnings():  # all NaN along the axis: NaN, as documented, without a warning
        warnings.simplefilter("ignore", RuntimeWarning)
        out = np.degrees(np.arctan2(np.nanmean(np.sin(rad), axis=axis), np.nanmean(np.cos(rad), axis=axis)))
    return out
