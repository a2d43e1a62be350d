"""A robot with a failed servo: the plant's stuck limb holds its angle, the map of the commands
left covers more than half the circle, the planner reaches a target in its gap by alternating
two commands, `follow --stuck-limb` completes, and the fault detector notices a stuck limb and
stays quiet on a healthy robot."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tripedal import Gait, InvalidParameterError, Robot, cli, kinematics_at, simulate
from tripedal.command import CommandSpec, stuck_gait
from tripedal.control import Controller, FaultDetector, FaultSettings, follow_path
from tripedal.control.diagnosis import _chi2_quantile
from tripedal.exceptions import DataFileError
from tripedal.gait_map import ImpairedMap, build_impaired_map
from tripedal.paths import WaypointPath, rectangle
from tripedal.plant import Imperfections, SimulatedPlant
from tripedal.selection import ImpairedSelector

#: A coarse grid of commands (every 15 deg on each free limb) keeps the maps quick to build.
COARSE = (-30.0, -15.0, 0.0, 15.0, 30.0)


def test_a_stuck_limb_holds_its_angle_whatever_it_is_commanded() -> None:
    stuck = Imperfections(stuck_limbs={2: 12.0})
    a, b = SimulatedPlant(imperfections=stuck, seed=4), SimulatedPlant(imperfections=stuck, seed=4)
    a.execute((10.0, 30.0, -30.0))
    b.execute((10.0, -25.0, -30.0))  # limb 2 commanded otherwise: the same motion
    (t, states), (_, other) = a.truth, b.truth
    np.testing.assert_array_equal(states, other)
    angles = np.degrees(kinematics_at(a.robot, a.gait((10.0, 30.0, -30.0)), t, states).limb_angles)
    np.testing.assert_allclose(angles[:, 1], 12.0, atol=1e-12)  # limb 2 holds 12 deg over the cycle and the gap
    assert np.ptp(angles[:, 0]) > 15.0 and np.ptp(angles[:, 2]) > 50.0  # the others move
    # the same as the gait written out by hand: limb 2 still at 12 deg, the drawn servos on the others
    d = a.drawn
    w = 2.0 * math.pi
    by_hand = Gait(
        tuple(x * g / math.hypot(1.0, w * lag) if k != 1 else 0.0 for k, (x, g, lag) in enumerate(zip((10.0, 0.0, -30.0), d.gains, d.lag_s))),
        phases_deg=tuple(-math.degrees(math.atan(w * lag)) if k != 1 else 0.0 for k, lag in enumerate(d.lag_s)),
        offsets_deg=(d.offsets_deg[0], 12.0, d.offsets_deg[2]),
    )
    ref = simulate(a.robot, by_hand, 1.0, t_eval=[1.0], state0=states[0]).raise_for_status()
    cycle_end = states[np.searchsorted(t, 1.0)]
    np.testing.assert_allclose(cycle_end[[0, 1, 4]], ref.state[-1, [0, 1, 4]], atol=1e-6)


@pytest.mark.parametrize(
    ("stuck", "name"),
    [
        ({0: 0.0}, "stuck_limbs limb"),
        ({2: math.nan}, "stuck_limbs[2]"),
        ({2: 95.0}, "stuck_limbs[2]"),
        ([2], "stuck_limbs"),
        ({"2": 0.0}, "stuck_limbs limb"),
    ],
)
def test_stuck_limbs_are_checked(stuck: object, name: str) -> None:
    with pytest.raises(InvalidParameterError) as e:
        Imperfections(stuck_limbs=stuck)  # type: ignore[arg-type]
    assert e.value.name == name


def test_a_stuck_limb_beyond_the_robots_limbs_is_refused_by_the_plant() -> None:
    with pytest.raises(InvalidParameterError) as e:
        SimulatedPlant(imperfections=Imperfections(stuck_limbs={4: 0.0}))
    assert e.value.name == "imperfections.stuck_limbs limb"


def test_stuck_gait_holds_only_the_stuck_limbs() -> None:
    gait = Gait((10.0, 20.0, 30.0), phases_deg=(5.0, 6.0, 7.0), offsets_deg=(1.0, 2.0, 3.0), harmonics=((2, 2, 4.0, 0.0), (3, 2, 4.0, 0.0)))
    held = stuck_gait(gait, {2: -7.0})
    assert held.amplitudes_deg == (10.0, 0.0, 30.0) and held.phases_deg == (5.0, 0.0, 7.0) and held.offsets_deg == (1.0, -7.0, 3.0)
    assert held.harmonics == ((3, 2, 4.0, 0.0),)
    assert stuck_gait(gait, {}) is gait


@pytest.fixture(scope="module")
def limb2_map() -> ImpairedMap:
    return build_impaired_map(stuck_limbs={2: 0.0}, amplitudes_deg=COARSE, progress=False)


def test_the_map_of_limb_2_stuck_at_zero_is_mirror_symmetric_about_limb_2(limb2_map: ImpairedMap) -> None:
    # Mirroring about limb 2's axis (120 deg) swaps limbs 1 and 3 and negates their angles.
    directions = limb2_map.directions_deg()
    rows = {tuple(a): k for k, a in enumerate(limb2_map.amplitudes_deg)}
    for k, (a1, _, a3) in enumerate(limb2_map.amplitudes_deg):
        m = rows[(-a3, 0.0, -a1)]
        # to the solver's tolerance (rtol 1e-6): mirrored runs are separate integrations
        assert math.remainder(directions[k] - (240.0 - directions[m]), 360.0) == pytest.approx(0.0, abs=1e-3)
        assert limb2_map.step_length_m[0, k] == pytest.approx(limb2_map.step_length_m[0, m], rel=1e-4)


def test_the_map_covers_more_than_half_the_circle_and_the_planner_every_direction(limb2_map: ImpairedMap) -> None:
    cover = limb2_map.coverage()
    assert cover.gap_deg > 20.0  # a gap no command reaches ...
    assert cover.covered_deg > 180.0  # ... but the covered arc is wider than a half circle
    # the gap lies opposite limb 2, which is the axis of the mirror symmetry
    mid = cover.gap_from_deg + cover.gap_deg / 2.0
    assert math.remainder(mid - 300.0, 360.0) == pytest.approx(0.0, abs=cover.gap_deg / 4.0)
    planner = ImpairedSelector(limb2_map, learn=False)
    for theta in np.arange(0.0, 360.0, 5.0):
        mix = planner.plan(float(theta))
        d = planner.displacements_m()
        mean = (1.0 - mix.fraction) * d[mix.first] + mix.fraction * d[mix.second]
        assert math.remainder(math.degrees(math.atan2(mean[1], mean[0])) - theta, 360.0) == pytest.approx(0.0, abs=1e-6)
        assert mix.speed_m > 0.0


def test_the_map_file_carries_the_stuck_limb(limb2_map: ImpairedMap, tmp_path: Path) -> None:
    path = limb2_map.save(tmp_path / "impaired.npz")
    back = ImpairedMap.load(path)
    assert back.equals(limb2_map) and back.stuck_limbs == {2: 0.0} and back.command == CommandSpec(cycles=1)
    np.savez(tmp_path / "bad.npz", __meta__=np.array('{"format": "tripedal.ImpairedMap/1"}'))
    with pytest.raises(DataFileError):
        ImpairedMap.load(tmp_path / "bad.npz")


def test_the_planner_reaches_a_target_in_the_gap_by_alternating_two_commands(limb2_map: ImpairedMap) -> None:
    cover = limb2_map.coverage()
    theta = math.radians(cover.gap_from_deg + cover.gap_deg / 2.0)  # the middle of the gap
    target = (0.04 * math.cos(theta), 0.04 * math.sin(theta))
    plant = SimulatedPlant(imperfections=dataclasses.replace(Imperfections.none(), stuck_limbs={2: 0.0}))
    controller = Controller.pi(impaired_map=limb2_map)
    result = follow_path(plant, WaypointPath(np.array([target])), controller, max_commands=40)
    assert result.completed
    selector = controller.impaired_selector
    assert selector is not None
    run = [k for _, _, k in selector.history]
    assert len(set(run)) >= 2  # no one command goes there


def test_follow_with_a_stuck_limb_completes_the_rectangle(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["follow", "--stuck-limb", "2", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "limb 2 stuck at 0 deg, the controller told of it" in out and "status completed" in out


def test_follow_refuses_a_bad_stuck_limb(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["follow", "--stuck-limb", "4"]) == 2
    with pytest.raises(SystemExit) as refused:  # argparse's type check
        cli.main(["follow", "--stuck-limb", "2=100"])
    assert refused.value.code == 2
    assert cli.main(["follow", "--stuck-limb", "2", "--controller", "mpc"]) == 2
    err = capsys.readouterr().err
    assert "imperfections.stuck_limbs limb" in err and "in [-90, 90] [deg]" in err and "only with --controller pi" in err


def test_the_chi_square_quantile_is_exact_for_two_degrees_of_freedom() -> None:
    # chi-square(2) survival is exp(-x/2): its 1 - alpha quantile is -2 ln alpha
    assert _chi2_quantile(2, 1e-4) == pytest.approx(-2.0 * math.log(1e-4), rel=1e-9)


def test_the_detector_notices_a_stuck_limb_and_the_controller_plans_around_it() -> None:
    plant = SimulatedPlant(imperfections=Imperfections(stuck_limbs={2: 0.0}), seed=0)
    controller = Controller.pi(diagnose=True)
    result = follow_path(plant, rectangle(), controller)
    found = controller.diagnosis
    assert found is not None and found.limb == 2 and abs(found.angle_deg) <= 10.0
    assert found.command <= 2 * FaultSettings().window
    assert controller.impaired_selector is not None and result.completed


def test_the_detector_stays_quiet_on_a_healthy_robot() -> None:
    plant = SimulatedPlant(seed=1)
    controller = Controller.pi(diagnose=True)
    result = follow_path(plant, rectangle(), controller)
    assert result.completed and controller.diagnosis is None and controller.impaired_selector is None


def test_the_detector_tests_only_with_a_full_window() -> None:
    detector = FaultDetector(FaultSettings(window=2))
    plant = SimulatedPlant(imperfections=Imperfections(stuck_limbs={1: 30.0}), seed=0)
    start = plant.observe()
    end = plant.execute((30.0, 30.0, -30.0))[-1]
    assert detector.observe((30.0, 30.0, -30.0), start, end) is None and detector.statistics == []
    detector.observe((30.0, 30.0, -30.0), end, plant.execute((30.0, 30.0, -30.0))[-1])
    assert len(detector.statistics) == 1


def test_the_pi_settings_refuse_what_needs_every_limb() -> None:
    for name in ("escape_stalls", "adaptive_friction", "diagnose"):
        with pytest.raises(InvalidParameterError) as refused:
            settings: dict[str, Any] = {name: True}
            Controller.pi(stuck_limbs={2: 0.0}, **settings)
        assert refused.value.name == name
    with pytest.raises(InvalidParameterError) as e:
        Controller.pi(stuck_limbs={2: 0.0}, impaired_map=build_impaired_map(Robot(), {1: 0.0}, amplitudes_deg=COARSE, progress=False))
    assert e.value.name == "impaired_map"


def test_the_detector_revises_a_diagnosis_the_motion_no_longer_fits() -> None:
    commands = [(30.0, 30.0, -30.0), (-30.0, 30.0, 30.0), (30.0, -30.0, 30.0), (0.0, 30.0, -30.0)]
    detector = FaultDetector()

    def walk(plant: SimulatedPlant, n: int) -> None:
        pose = plant.observe()
        for k in range(n):
            end = plant.execute(commands[k % len(commands)])[-1]
            detector.observe(commands[k % len(commands)], pose, end)
            pose = end

    walk(SimulatedPlant(imperfections=dataclasses.replace(Imperfections.none(), stuck_limbs={1: 20.0})), 4)
    first = detector.diagnosis
    assert first is not None and first.limb == 1
    # the same detector on a robot whose limb 2 is stuck instead: the diagnosis follows the motion
    walk(SimulatedPlant(imperfections=dataclasses.replace(Imperfections.none(), stuck_limbs={2: -20.0})), FaultSettings().identify_window)
    assert detector.diagnosis is not None and detector.diagnosis.limb == 2 and abs(detector.diagnosis.angle_deg + 20.0) <= 5.0
    assert detector.diagnoses[0] is first and len(detector.diagnoses) >= 2


def test_a_five_limb_robot_with_a_stuck_limb_completes_the_rectangle() -> None:
    five = Robot(n_limbs=5)
    fault = FaultSettings(robot=five)
    assert fault.command_grid_deg == (-30.0, -15.0, 0.0, 15.0, 30.0)  # 5^4 commands of the four free limbs
    plant = SimulatedPlant(five, imperfections=Imperfections(stuck_limbs={2: 0.0}), seed=3)
    controller = Controller.pi(stuck_limbs={2: 0.0}, fault=fault)
    run = follow_path(plant, rectangle(), controller, max_commands=200)
    assert run.status == "completed", run.message
    assert controller.impaired_selector is not None and controller.impaired_selector.impaired_map.robot.n_limbs == 5
