"""Where the emulated robot truly goes (shared by tests/ and benches/): the direction one
command moves a :class:`~tripedal.hardware.emulator.SimulatorPhysics`, its true gait map, and how
far a gait map's choices miss. What a calibration measures, computed without the boards."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tripedal.angles import circular_mean_deg, signed_deg
from tripedal.gait_map import GaitMap
from tripedal.gaits import family_amplitudes, mirror_amplitudes, rotate_amplitudes
from tripedal.hardware.emulator import SimulatorPhysics
from tripedal.hardware.motor import quantise_amplitudes
from tripedal.selection import select_amplitudes

#: The directions [deg] :func:`direction_error_deg` asks for by default: every 15 deg.
EVERY_15_DEG = tuple(float(t) for t in range(0, 360, 15))


def direction_deg(physics: SimulatorPhysics, amplitudes_deg: tuple[int, int, int], duration: float = 2.0) -> float:
    """The direction [deg, from +x] one command of ``amplitudes_deg`` [deg], shape (3,), for
    ``duration`` [s] moves the geometric centre, from rest at heading 0 (then coasting to rest)."""
    start = physics.state_at_centre(0.4, 0.2, 0.0)
    _, states = physics.command(start, amplitudes_deg, duration)
    (x0, y0), (x1, y1) = physics.centre(start), physics.centre(states[-1])
    return math.degrees(math.atan2(y1 - y0, x1 - x0))


def map_theta_deg(physics: SimulatorPhysics, alpha_deg: float, limbs: Sequence[int]) -> float:
    """The robot's true gait map at ``alpha_deg`` [deg]: the direction [deg] of
    ``[alpha, 30, -30]`` with alpha on each of ``limbs`` (1..3) in turn, as the boards run it
    (whole degrees), relative to that limb, averaged over them on the circle."""
    each = [direction_deg(physics, quantise_amplitudes(np.roll([alpha_deg, 30.0, -30.0], limb - 1).tolist())) - 120.0 * (limb - 1) for limb in limbs]
    return float(circular_mean_deg(np.array(each)))


def zone_theta_deg(physics: SimulatorPhysics, alpha_deg: float, zone: int) -> float:
    """The robot's true map of Table II's ``zone`` (1..6) at ``alpha_deg`` [deg]: the direction
    [deg] of ``[alpha, 30, -30]`` rotated to the zone's lead limb (mirrored in the even zones),
    as the boards run it, relative to that limb, negated in the even zones."""
    limb, mirrored = zone // 2 % 3 + 1, zone % 2 == 0
    lead = family_amplitudes(alpha_deg)
    command = rotate_amplitudes(mirror_amplitudes(lead) if mirrored else lead, limb)
    offset = signed_deg(direction_deg(physics, quantise_amplitudes(command)) - 120.0 * (limb - 1))
    return -offset if mirrored else offset


def direction_error_deg(physics: SimulatorPhysics, gait_map: GaitMap, thetas_deg: Sequence[float] = EVERY_15_DEG) -> float:
    """Mean absolute error [deg] between each of ``thetas_deg`` [deg] and the direction the
    robot goes when ``gait_map`` selects the command for it (one command from rest)."""
    errors = [abs(signed_deg(direction_deg(physics, quantise_amplitudes(select_amplitudes(th, gait_map))) - th)) for th in thetas_deg]
    return float(np.mean(errors))
