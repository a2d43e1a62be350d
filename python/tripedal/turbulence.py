"""Wind fields for the path-following experiments: uniform, graded and turbulent.

A :class:`WindField` describes the flow; :meth:`WindField.process` draws one seeded realisation
(:class:`WindProcess`), which hands the plant one :class:`tripedal.Wind` per command with the
turbulence as a gust table starting at the command's own ``t = 0`` (the simulator restarts
time at every command).

Turbulence: the speed is ``U (1 + intensity X(t))`` and the direction ``direction + sd Y(t)``,
with ``X`` and ``Y`` independent stationary Ornstein-Uhlenbeck processes of unit variance and
correlation time ``time_scale_s``, sampled every ``sample_dt_s`` and linear in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _validation as check
from .model import Wind

__all__ = ["FAN_EDGE_SPEED", "FAR_EDGE_SPEED", "FITTED_DRAG_AREA_M2", "PAPER_DRAG_AREA_M2", "PAPER_WIND_SPEED", "WindField", "WindProcess"]

#: The paper's simulated wind speed [m/s] (the mean of the two edges).
PAPER_WIND_SPEED = 5.5
#: Wind speed measured at the table's edge next to the fan [m/s].
FAN_EDGE_SPEED = 6.4
#: Wind speed measured at the table's far edge, 1 m downstream [m/s].
FAR_EDGE_SPEED = 4.5
#: The paper's drag area ``C_d A_d`` [m^2]: C_d = 1, A_d = 0.02 m^2.
PAPER_DRAG_AREA_M2 = 0.02
#: The drag area [m^2] for which the stopping plant's basic and PI runs in the measured flow
#: come closest to the paper's completion times and PI's reductions of Delta in flow
#: (``scripts/fit_wind.py``).
FITTED_DRAG_AREA_M2 = 0.014


@dataclass(frozen=True)
class WindField:
    """The flow over the table.

    ``speed`` [m/s] at the world origin, blowing towards ``direction_deg`` [deg, CCW from +x];
    ``gradient_per_m`` [1/m]: relative change of speed per metre downstream (negative: the flow
    slows away from the fan); ``intensity`` [-]: standard deviation of the speed relative to
    its mean; ``direction_sd_deg`` [deg]: standard deviation of the direction; ``time_scale_s``
    [s]: correlation time of both; ``sample_dt_s`` [s]: gust-table spacing. Drag uses the
    paper's ``C_d = 1``, ``A_d = 0.02 m^2`` and air at 1.204 kg/m^3 (``tripedal.Wind`` defaults).
    """

    speed: float = 0.0
    direction_deg: float = 0.0
    gradient_per_m: float = 0.0
    intensity: float = 0.0
    direction_sd_deg: float = 0.0
    time_scale_s: float = 1.0
    sample_dt_s: float = 0.05
    drag_area_m2: float = PAPER_DRAG_AREA_M2

    def __post_init__(self) -> None:
        for name, unit in (("speed", "m/s"), ("intensity", "-"), ("direction_sd_deg", "deg")):
            object.__setattr__(self, name, check.non_negative(name, getattr(self, name), unit))
        for name in ("time_scale_s", "sample_dt_s"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name), "s"))
        object.__setattr__(self, "drag_area_m2", check.positive("drag_area_m2", self.drag_area_m2, "m^2"))
        for name, unit in (("direction_deg", "deg"), ("gradient_per_m", "1/m")):
            object.__setattr__(self, name, check.finite(name, getattr(self, name), unit))

    @classmethod
    def uniform(cls, direction_deg: float, speed: float = PAPER_WIND_SPEED) -> WindField:
        """The paper's simulated flow: uniform and steady, 5.5 m/s.

        >>> from tripedal import WindField
        >>> wind = WindField.uniform(25.0)
        >>> wind.speed, wind.direction_deg, wind.intensity
        (5.5, 25.0, 0.0)
        """
        return cls(speed=speed, direction_deg=direction_deg)

    @classmethod
    def measured(
        cls,
        direction_deg: float,
        table_length: float = 1.0,
        intensity: float = 0.15,
        direction_sd_deg: float = 5.0,
        time_scale_s: float = 1.0,
    ) -> WindField:
        """The experiment's flow as far as the paper measured it: 6.4 m/s at the fan edge and
        4.5 m/s at the far edge, ``table_length`` [m] apart along the flow with the world origin
        midway (so 5.45 m/s there), plus turbulence. The paper gives neither the table size nor
        the turbulence; the defaults (1 m, about the Pixy2's view; 15 %, 5 deg, 1 s) are guesses
        for a floor fan."""
        table_length = check.positive("table_length", table_length, "m")
        mid = 0.5 * (FAN_EDGE_SPEED + FAR_EDGE_SPEED)
        return cls(
            speed=mid,
            direction_deg=direction_deg,
            gradient_per_m=(FAR_EDGE_SPEED - FAN_EDGE_SPEED) / (mid * table_length),
            intensity=intensity,
            direction_sd_deg=direction_sd_deg,
            time_scale_s=time_scale_s,
        )

    @property
    def is_calm(self) -> bool:
        return self.speed == 0.0

    @property
    def turbulent(self) -> bool:
        return self.speed > 0 and (self.intensity > 0 or self.direction_sd_deg > 0)

    def process(self, rng: np.random.Generator) -> WindProcess:
        """One realisation of the turbulence, drawn from ``rng``."""
        return WindProcess(self, rng)


class WindProcess:
    """A seeded realisation of a :class:`WindField`, extended lazily as time advances."""

    def __init__(self, field: WindField, rng: np.random.Generator) -> None:
        check.instance("field", field, WindField, "a tripedal.WindField")
        check.instance("rng", rng, np.random.Generator, "a numpy.random.Generator")
        self.field = field
        self._rng = rng
        self._decay = math.exp(-field.sample_dt_s / field.time_scale_s)
        self._xy = rng.standard_normal((1, 2))  # stationary start

    def _extend(self, n: int) -> None:
        if n <= len(self._xy):
            return
        m = n - len(self._xy)
        shocks = self._rng.standard_normal((m, 2)) * math.sqrt(1.0 - self._decay**2)
        out = np.empty((m, 2))
        last = self._xy[-1]
        for k in range(m):
            last = last * self._decay + shocks[k]
            out[k] = last
        self._xy = np.vstack([self._xy, out])

    def wind(self, t0: float, duration: float) -> Optional[Wind]:
        """The wind for a command running from ``t0`` for ``duration`` [s], with its gust
        table in the command's own time (0 at ``t0``); None when calm."""
        t0 = check.non_negative("t0", t0, "s")
        duration = check.non_negative("duration", duration, "s")
        check.size_budget("duration", check.product(duration + t0, 1.0 / self.field.sample_dt_s), what="gust samples")
        f = self.field
        if f.is_calm:
            return None
        d = math.radians(f.direction_deg)
        gradient = (f.gradient_per_m * math.cos(d), f.gradient_per_m * math.sin(d))
        if not f.turbulent:
            return Wind(speed=f.speed, direction_deg=f.direction_deg, gradient=gradient, drag_coefficient=1.0, area=f.drag_area_m2)
        dt = f.sample_dt_s
        k0 = math.floor(t0 / dt)
        k1 = math.ceil((t0 + duration) / dt)
        self._extend(k1 + 1)
        xy = self._xy[k0 : k1 + 1]
        speed = f.speed * np.maximum(0.0, 1.0 + f.intensity * xy[:, 0])
        angle = d + math.radians(f.direction_sd_deg) * xy[:, 1]
        gust = np.column_stack([speed * np.cos(angle) - f.speed * math.cos(d), speed * np.sin(angle) - f.speed * math.sin(d)])
        times = np.arange(k0, k1 + 1) * dt - t0
        return Wind(
            speed=f.speed,
            direction_deg=f.direction_deg,
            gradient=gradient,
            drag_coefficient=1.0,
            area=f.drag_area_m2,
            gust_times=times,
            gust_velocity=gust,
        )
