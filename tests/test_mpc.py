"""The model-predictive follower: it picks the obviously right gait, shortens its step near a
target, and its recursive least-squares wind estimate converges to a constant wind."""

from __future__ import annotations

import math
from typing import Any

import pytest

from tripedal.angles import signed_deg
from tripedal.control import Controller, ModelPredictiveController, follow_path
from tripedal.control.estimator import _HALF_RHO_CD_A
from tripedal.exceptions import InvalidParameterError
from tripedal.paths import WaypointPath
from tripedal.plant import CameraSample, Imperfections, SimulatedPlant
from tripedal.turbulence import WindField


def _bearing_deg(a: CameraSample, b: CameraSample) -> float:
    return math.degrees(math.atan2(b.y - a.y, b.x - a.x))


@pytest.mark.parametrize("bearing_deg", [30.0, 90.0, 150.0, 210.0, 270.0, 330.0])
def test_target_straight_ahead_in_each_zone_moves_the_robot_at_it(bearing_deg: float) -> None:
    # One target 20 cm away in the middle of each Table II zone, on a perfect plant: the chosen
    # command moves the robot within 20 deg of the target's bearing and nearer to it by most of a step.
    plant = SimulatedPlant(imperfections=Imperfections.none())
    ctl = Controller.mpc(estimate_wind=False)
    start = plant.observe()
    target = (0.2 * math.cos(math.radians(bearing_deg)), 0.2 * math.sin(math.radians(bearing_deg)))
    step = ctl.step(start, (start.x, start.y), target, 0, plant.command_period)
    end = plant.execute(step.amplitudes_deg)[-1]
    assert abs(signed_deg(_bearing_deg(start, end) - bearing_deg)) < 20.0
    assert math.hypot(target[0] - end.x, target[1] - end.y) < 0.2 - 0.01
    assert abs(step.theta_d_deg - bearing_deg) < 1e-9  # heading 0: body frame = world frame


@pytest.mark.parametrize("bearing_deg", [30.0, 90.0, 210.0])
def test_a_target_closer_than_one_step_gets_a_shorter_step(bearing_deg: float) -> None:
    # A full step is 1 to 2 cm: a target 5 mm away is met, within 2 mm at the end of the command
    # (the only predicted pose here), only by a reduced amplitude, and the robot then ends
    # nearer to it than the best full step ends.
    target = (0.005 * math.cos(math.radians(bearing_deg)), 0.005 * math.sin(math.radians(bearing_deg)))
    ends = []
    for scales in ((0.5, 0.25), ()):
        plant = SimulatedPlant(imperfections=Imperfections.none())
        ctl = Controller.mpc(estimate_wind=False, reach_radius_m=0.002, samples_per_command=1, step_scales=scales)
        start = plant.observe()
        step = ctl.step(start, (start.x, start.y), target, 0, plant.command_period)
        end = plant.execute(step.amplitudes_deg)[-1]
        ends.append(math.hypot(target[0] - end.x, target[1] - end.y))
        if scales:
            assert max(abs(a) for a in step.amplitudes_deg) < 30.0 - 1e-6
    assert ends[0] < 0.002 < ends[1]


def test_wind_estimate_converges_to_a_constant_wind() -> None:
    # A steady, uniform 4 m/s wind towards 60 deg on a perfect plant: after 12 commands the
    # estimate is within 15 % (magnitude) and 10 deg (direction) of the wind's drag at rest.
    speed, direction_deg = 4.0, 60.0
    plant = SimulatedPlant(wind=WindField.uniform(direction_deg, speed), imperfections=Imperfections.none())
    ctl = Controller.mpc()
    ctl.reset()
    pose = plant.observe()
    for _ in range(12):
        # A far target, so every command is a full step.
        step = ctl.step(pose, (0.0, 0.0), (-0.2, -0.1), 0, plant.command_period)
        pose = plant.execute(step.amplitudes_deg)[-1]
    ctl.step(pose, (0.0, 0.0), (-0.2, -0.1), 0, plant.command_period)
    fx, fy = ctl.wind_force_n
    true = _HALF_RHO_CD_A * speed**2
    assert abs(math.hypot(fx, fy) - true) < 0.15 * true
    assert abs(math.degrees(math.atan2(fy, fx)) - direction_deg) < 10.0


def test_follows_a_path_and_records_each_decision_time() -> None:
    # Through follow_path unchanged: every target of a short path is reached, and one decision
    # time [s] is kept per command.
    plant = SimulatedPlant(seed=1)
    ctl = Controller.mpc()
    r = follow_path(plant, WaypointPath([(0.04, 0.0), (0.04, 0.03)]), ctl, max_commands=20)  # type: ignore[arg-type]  # a list of points is accepted where the annotation says array
    assert r.completed
    assert len(ctl.decision_times_s) == r.n_commands
    assert all(t > 0.0 for t in ctl.decision_times_s)


def test_a_two_command_horizon_still_heads_for_the_target_and_follows_a_path() -> None:
    # With the second command predicted too, a target straight ahead is still approached, and a
    # two-target path is completed.
    plant = SimulatedPlant(imperfections=Imperfections.none())
    ctl = Controller.mpc(estimate_wind=False, horizon=2)
    start = plant.observe()
    step = ctl.step(start, (start.x, start.y), (0.0, 0.2), 0, plant.command_period)
    end = plant.execute(step.amplitudes_deg)[-1]
    assert abs(_bearing_deg(start, end) - 90.0) < 20.0
    r = follow_path(SimulatedPlant(seed=2), WaypointPath([(0.04, 0.0), (0.04, 0.03)]), Controller.mpc(horizon=2), max_commands=20)  # type: ignore[arg-type]  # a list of points is accepted where the annotation says array
    assert r.completed


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("time_weight", -1.0),
        ("step_scales", (1.5,)),
        ("forgetting", 0.0),
        ("direction_step_deg", 0.0),
        ("reach_radius_m", 0.0),
        ("estimate_wind", 1),
        ("estimate_gains", "yes"),
        ("gain_prior_sd", 0.0),
        ("horizon", 3),
        ("horizon_candidates", 0),
    ],
)
def test_bad_settings_are_refused_by_name(name: str, value: Any) -> None:
    with pytest.raises(InvalidParameterError) as info:
        Controller.mpc(**{name: value})
    assert info.value.name == name


def test_mpc_refuses_an_unknown_setting_by_name() -> None:
    with pytest.raises(InvalidParameterError) as info:
        Controller.mpc(kp_deg_per_cm=3.0)
    assert info.value.name == "kp_deg_per_cm"
    assert isinstance(Controller.mpc(), ModelPredictiveController)


def test_gain_estimate_converges_to_the_plants_limb_gains() -> None:
    # A plant whose only imperfection is its per-limb gains (sd 15 %), no wind, no camera noise:
    # after a path with every heading change of a rectangle and a diagonal, each estimated gain
    # error is within 0.03 of the drawn one.
    imperfections = Imperfections(0.15, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0)
    plant = SimulatedPlant(imperfections=imperfections, seed=0)
    ctl = Controller.mpc(estimate_wind=False, estimate_gains=True)
    path = WaypointPath([(0.08, 0.0), (0.08, 0.05), (0.0, 0.05), (0.0, 0.0), (0.08, 0.05)])  # type: ignore[arg-type]  # a list of points is accepted where the annotation says array
    r = follow_path(plant, path, ctl, max_commands=60)
    assert r.completed
    true = [g - 1.0 for g in plant.drawn.gains]
    assert max(abs(a - b) for a, b in zip(ctl.gain_errors, true)) < 0.03
    assert max(abs(g) for g in true) > 0.1  # the test would be empty with small gain errors
