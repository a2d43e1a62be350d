"""Gaits and gait selection: Table II from the symmetry, and the robot goes where commanded."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tripedal as tp
from tripedal.angles import circular_mean_deg, signed_deg
from tripedal.gait_map import cycle_measures, default_gait_map
from tripedal.gaits import (
    alpha_limb_for,
    amplitudes_for,
    omnidirectional,
    rotation,
    translation,
    zone_for,
)
from tripedal.selection import select_amplitudes, select_gait

# Table II as printed: zone -> (theta interval (lo, hi], direction of its alpha-limb [deg], a(alpha)).
TABLE_II = {
    1: (0.0, 60.0, 0.0, lambda a: (a, 30.0, -30.0)),
    2: (60.0, 120.0, 120.0, lambda a: (-30.0, -a, 30.0)),
    3: (120.0, 180.0, 120.0, lambda a: (-30.0, a, 30.0)),
    4: (180.0, 240.0, 240.0, lambda a: (30.0, -30.0, -a)),
    5: (240.0, 300.0, 240.0, lambda a: (30.0, -30.0, a)),
    6: (300.0, 360.0, 360.0, lambda a: (-a, 30.0, -30.0)),
}


def table_zone(theta: float) -> int:
    """Zone by Table II's intervals, theta wrapped into (0, 360]."""
    w = theta % 360.0 or 360.0
    return next(z for z, (lo, hi, _, _) in TABLE_II.items() if lo < w <= hi)


def half_offset(offset_deg: float) -> float:
    """A stand-in inverse map, distinct for every offset (alpha = offset / 2)."""
    assert 0.0 <= offset_deg <= 60.0, offset_deg
    return offset_deg / 2.0


def table_amplitudes(theta: float) -> tuple[float, float, float]:
    w = theta % 360.0 or 360.0
    _, _, limb_dir, row = TABLE_II[table_zone(theta)]
    return row(half_offset(abs(w - limb_dir)))


BOUNDARIES = [0.0, 60.0, 120.0, 180.0, 240.0, 300.0, 360.0]
POINTS = (
    BOUNDARIES
    + [float(np.nextafter(b, math.inf)) for b in BOUNDARIES]
    + [float(np.nextafter(b, -math.inf)) for b in BOUNDARIES]
    + [30.0, 90.0, 150.0, 210.0, 270.0, 330.0, -30.0, -60.0, 420.0, 720.0, -360.0]
)


@pytest.mark.parametrize("theta", POINTS)
def test_zones_and_amplitudes_reproduce_table_ii_inside_and_on_every_boundary(theta: float) -> None:
    assert zone_for(theta) == table_zone(theta)
    assert amplitudes_for(theta, half_offset) == table_amplitudes(theta)


@given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_table_ii_for_any_angle(theta: float) -> None:
    assert zone_for(theta) == table_zone(theta)
    assert amplitudes_for(theta, half_offset) == pytest.approx(table_amplitudes(theta), abs=1e-9)


def test_zero_is_zone_six_and_boundaries_belong_to_the_lower_zone() -> None:
    assert [zone_for(b) for b in BOUNDARIES] == [6, 1, 2, 3, 4, 5, 6]
    assert alpha_limb_for(0.0) == (1, 0.0)
    assert alpha_limb_for(60.0) == (1, 60.0)
    assert alpha_limb_for(60.5) == (2, -59.5)


def test_zero_offset_gives_plain_zero_not_negative_zero() -> None:
    a = amplitudes_for(0.0, lambda d: d)
    assert a == (0.0, 30.0, -30.0) and math.copysign(1.0, a[0]) == 1.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_direction_is_rejected(bad: float) -> None:
    with pytest.raises(tp.InvalidParameterError, match="theta_deg"):
        zone_for(bad)


def test_constructors() -> None:
    assert omnidirectional(12.0).amplitudes_deg == (12.0, 30.0, -30.0)
    assert omnidirectional(-12.0, alpha_limb=2).amplitudes_deg == (-30.0, -12.0, 30.0)  # zone 2
    assert translation(1).amplitudes_deg == (0.0, 30.0, -30.0)
    assert translation(3, amplitude_deg=20.0).amplitudes_deg == (20.0, -20.0, 0.0)
    assert rotation().phases_deg == (0.0, 120.0, 240.0)
    assert rotation(clockwise=False).phases_deg == (180.0, 60.0, 300.0)
    with pytest.raises(tp.InvalidParameterError, match="alpha_limb"):
        omnidirectional(10.0, alpha_limb=4)
    with pytest.raises(tp.InvalidParameterError, match=r"toward_limb|alpha_limb"):
        translation(0)


def body_directions(gaits: list[tp.Gait], robot: tp.Robot, n_cycles: int = 4, transient: int = 2) -> np.ndarray:
    """Achieved body-frame direction [deg] per gait: circular mean of cycles after the transient."""
    trajs = tp.simulate_batch(robot, gaits, float(n_cycles), t_eval=np.arange(n_cycles + 1.0))
    states = np.array([tr.raise_for_status().state for tr in trajs])
    theta, _, _ = cycle_measures(states)
    return circular_mean_deg(theta[:, transient:])


def angle_error(a: Any, b: Any) -> np.ndarray:
    out: np.ndarray = np.abs(signed_deg(np.asarray(a) - np.asarray(b)))
    return out


def test_translation_goes_towards_the_still_limb_and_rotation_senses() -> None:
    robot = tp.Robot()
    dirs = body_directions([translation(k) for k in (1, 2, 3)], robot, n_cycles=3, transient=1)
    assert np.all(angle_error(dirs, [0.0, 120.0, 240.0]) < 0.5)
    cw, ccw = tp.simulate_batch(robot, [rotation(True), rotation(False)], 2.0, t_eval=[0.0, 2.0])
    assert cw.state[-1, 4] < -0.5 and ccw.state[-1, 4] > 0.5  # about -/+ 45 deg per cycle
    assert cw.state[-1, 4] == pytest.approx(-ccw.state[-1, 4], rel=1e-6)  # mirror images


def test_positive_alpha_turns_the_direction_ccw_as_table_ii_assumes() -> None:
    dirs = body_directions([omnidirectional(15.0), omnidirectional(-15.0)], tp.Robot(), n_cycles=3, transient=1)
    assert 10.0 < dirs[0] < 50.0
    # Mirror images, to the accuracy of the default rtol 1e-6 (each within 1e-4 deg of a tight run).
    assert dirs[1] == pytest.approx(-dirs[0], abs=3e-4)


COMMANDS = [20.0, 100.0, 170.0, 200.0, 290.0, 345.0]  # zones 1, 2, 3, 4, 5, 6


def test_selected_gaits_go_where_commanded_with_the_matching_single_mu_map() -> None:
    # The map's own robot and mu: the only errors left are interpolation in alpha.
    gm = default_gait_map().for_mu(2)
    robot = gm.robot.replace(mu=float(gm.mus[0]))
    assert sorted(zone_for(c) for c in COMMANDS) == [1, 2, 3, 4, 5, 6]
    dirs = body_directions([select_gait(c, gm) for c in COMMANDS], robot)
    assert np.all(angle_error(dirs, COMMANDS) < 1.0), dirs


def test_selected_gaits_with_m_avg_are_within_a_few_degrees_at_mu_085() -> None:
    dirs = body_directions([tp.Gait(select_amplitudes(c)) for c in COMMANDS], tp.Robot(mu=0.85))
    assert np.all(angle_error(dirs, COMMANDS) < 5.0), dirs
