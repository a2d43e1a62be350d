"""The controller and the follow loop: sign convention, integral, bounds, reach, bad input.

Most tests drive a kinematic stand-in plant (it crawls a fixed step per command in the
commanded direction), so they test the loop and the control law, not the robot's physics.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from tripedal import InvalidParameterError
from tripedal.angles import signed_deg
from tripedal.control import (
    BasicSettings,
    CommandRecord,
    Controller,
    ControlStep,
    MPCSettings,
    PIController,
    PISettings,
    follow_path,
)
from tripedal.exceptions import PlantError
from tripedal.gait_map import default_gait_map
from tripedal.paths import WaypointPath, line_error, path_distance, rectangle
from tripedal.plant import CameraSample, Imperfections, SimulatedPlant
from tripedal.selection import map_selector


def encode(theta_deg: float) -> tuple[float, float, float]:
    """A stand-in gait selection: the direction [deg] / 4 as the first amplitude."""
    return (theta_deg / 4.0, 0.0, 0.0)


class CrawlPlant:
    """Moves ``step`` [m] per command in the commanded body direction plus a world ``drift``
    [m per command]; ``frames`` camera samples per command; fails after ``fail_after``."""

    command_period = 1.0

    def __init__(self, step: float = 0.014, drift: Sequence[float] = (0.0, 0.0), frames: int = 4, fail_after: int = 10**9) -> None:
        self.pose = np.zeros(3)
        self.t = 0.0
        self.step, self.drift, self.frames, self.fail_after = step, np.asarray(drift, float), frames, fail_after
        self.commands: list[tuple[float, float, float]] = []

    def observe(self) -> CameraSample:
        return CameraSample(self.t, self.pose[0], self.pose[1], self.pose[2])

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        if len(self.commands) >= self.fail_after:
            raise PlantError("lost the robot")
        self.commands.append(tuple(amplitudes_deg))  # type: ignore[arg-type]
        d = math.radians(4.0 * amplitudes_deg[0]) + self.pose[2]
        start = self.pose.copy()
        move = self.step * np.array([math.cos(d), math.sin(d)]) + self.drift
        out = []
        for k in range(1, self.frames + 1):
            self.pose[:2] = start[:2] + move * k / self.frames
            out.append(CameraSample(self.t + k / self.frames, self.pose[0], self.pose[1], self.pose[2]))
        self.t += 1.0
        return out

    def close(self) -> None:
        pass


def pose(x: float, y: float, xi_deg: float = 0.0) -> CameraSample:
    return CameraSample(0.0, x, y, math.radians(xi_deg))


def test_line_error_is_positive_right_of_the_direction_of_travel() -> None:
    assert line_error((0.5, -0.2), (0.0, 0.0), (1.0, 0.0)) == pytest.approx(0.2)
    assert line_error((0.5, 0.2), (0.0, 0.0), (1.0, 0.0)) == pytest.approx(-0.2)
    assert line_error((0.3, 0.5), (0.0, 0.0), (0.0, 1.0)) == pytest.approx(0.3)  # right of a line going +y


def test_a_robot_left_of_the_line_steers_right_and_right_of_it_steers_left() -> None:
    c = Controller.pi(select=encode)
    left = c.step(pose(0.02, 0.01), (0.0, 0.0), (0.10, 0.0), 0, 1.0)
    assert left.error_m == pytest.approx(-0.01)
    # theta_D points at the target (slightly right); PI turns further right (clockwise).
    assert left.correction_deg == pytest.approx(-(15.0 * 1.0 + 1.0 * 1.0))
    c.reset()
    right = c.step(pose(0.02, -0.01), (0.0, 0.0), (0.10, 0.0), 0, 1.0)
    assert right.correction_deg > 0


def test_theta_d_is_the_bearing_in_the_body_frame() -> None:
    c = Controller.basic(select=encode)
    s = c.step(pose(0.0, 0.0, xi_deg=30.0), (0.0, 0.0), (0.0, 0.1), 0, 1.0)
    assert s.theta_d_deg == pytest.approx(60.0)
    assert s.theta_pi_deg == pytest.approx(60.0) and s.amplitudes_deg == encode(60.0)


@pytest.mark.parametrize("mode", ["reset", "keep"])
def test_integral_at_a_target_switch(mode: str) -> None:
    c = Controller.pi(select=encode, integral_at_switch=mode)
    for _ in range(3):
        c.step(pose(0.05, -0.01), (0.0, 0.0), (0.10, 0.0), 0, 1.0)  # e = +1 cm, Ts = 1 s
    assert c.integral_m_s == pytest.approx(0.03)
    s = c.step(pose(0.10, 0.02), (0.10, 0.0), (0.10, 0.05), 1, 1.0)  # new segment, e = 0
    assert s.error_m == pytest.approx(0.0)
    assert c.integral_m_s == pytest.approx(0.0 if mode == "reset" else 0.03)


def test_anti_windup_and_correction_bounds() -> None:
    def run(max_correction_deg: float) -> float:
        c = Controller.pi(select=encode, integral_limit_deg=5.0, max_correction_deg=max_correction_deg)
        for _ in range(50):
            s = c.step(pose(0.05, -0.03), (0.0, 0.0), (0.10, 0.0), 0, 1.0)  # e = +3 cm for 50 s
        assert c.settings.ki_deg_per_cm * c.integral_m_s * 100 == pytest.approx(5.0)  # |Ki I| held at 5 deg
        return s.correction_deg

    assert run(90.0) == pytest.approx(15.0 * 3 + 5.0)
    assert run(40.0) == pytest.approx(40.0)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"kp_deg_per_cm": -1.0}, "kp_deg_per_cm"),
        ({"ki_deg_per_cm": math.nan}, "ki_deg_per_cm"),
        ({"integral_limit_deg": -2.0}, "integral_limit_deg"),
        ({"max_correction_deg": 200.0}, "max_correction_deg"),
        ({"integral_at_switch": "halve"}, "integral_at_switch"),
    ],
)
def test_bad_controller_settings(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(InvalidParameterError, match=words):
        Controller.pi(select=encode, **kwargs)


def test_the_controllers_are_siblings_each_with_only_its_own_settings() -> None:
    pi, mpc = {f.name for f in dataclasses.fields(PISettings)}, {f.name for f in dataclasses.fields(MPCSettings)}
    assert pi & mpc == {"select"} and {f.name for f in dataclasses.fields(BasicSettings)} == {"select"}
    assert not isinstance(Controller.mpc(), PIController) and not isinstance(Controller.basic(), PIController)
    for name, value in (("kp_deg_per_cm", 15.0), ("adaptive_friction", False), ("escape_stalls", True)):
        with pytest.raises(InvalidParameterError, match=rf"{name}.*not a setting of Controller\.mpc"):
            Controller.mpc(**{name: value})  # type: ignore[arg-type]  # a PI setting given to the MPC, on purpose
    with pytest.raises(InvalidParameterError, match=r"not a setting of Controller\.pi"):
        Controller.pi(time_weight=1.0)
    with pytest.raises(TypeError):
        Controller()  # type: ignore[abstract]


def test_a_controller_built_from_its_settings_decides_as_its_constructor_does() -> None:
    by_constructor = Controller.pi(4.0, 0.5, select=encode, max_correction_deg=20.0)
    by_settings = PIController(PISettings(kp_deg_per_cm=4.0, ki_deg_per_cm=0.5, select=encode, max_correction_deg=20.0))
    basic, no_gains = Controller.basic(select=encode), Controller.pi(0.0, 0.0, select=encode)
    for k in range(4):
        here = pose(0.01 * k, 0.02 - 0.01 * k)
        assert by_constructor.step(here, (0.0, 0.0), (0.1, 0.0), 0, 1.0) == by_settings.step(here, (0.0, 0.0), (0.1, 0.0), 0, 1.0)
        assert basic.step(here, (0.0, 0.0), (0.1, 0.0), 0, 1.0) == no_gains.step(here, (0.0, 0.0), (0.1, 0.0), 0, 1.0)


def test_a_controller_of_ones_own_observes_each_outcome_and_decides_the_next_command() -> None:
    class Straight(Controller):
        """Always the first amplitude for 0 deg; records what the loop reports."""

        def reset(self) -> None:
            self.seen: list[CameraSample] = []

        def _observe(self, pose: CameraSample) -> None:
            self.seen.append(pose)

        def _decide(
            self, pose: CameraSample, line_start: tuple[float, float], target: tuple[float, float], segment: int, period: float
        ) -> ControlStep:
            return ControlStep(0.0, 0.0, 0.0, 0.0, 0.0, encode(0.0))

    ctl = Straight()
    r = follow_path(CrawlPlant(), WaypointPath(np.array([[0.05, 0.0]])), ctl, max_commands=10)
    assert r.completed and len(ctl.seen) == r.n_commands > 1
    # It saw the pose each command was decided from: the first sample, then each command's last.
    assert [(s.t, s.x) for s in ctl.seen] == [(c.t, c.x) for c in r.commands]
    with pytest.raises(InvalidParameterError, match="segment"):
        ctl.decide(pose(0.0, 0.0), (0.0, 0.0), (0.1, 0.0), -1, 1.0)


def test_follow_reaches_every_target_and_reports_callbacks() -> None:
    plant = CrawlPlant()
    seen: list[CameraSample] = []
    issued: list[CommandRecord] = []
    r = follow_path(plant, rectangle(), Controller.basic(select=encode), max_commands=50, on_sample=seen.append, on_command=issued.append)
    assert r.completed and r.status == "completed"
    assert len(r.reached_s) == 4 and np.all(np.diff(r.reached_s) > 0)
    assert len(seen) == len(r.samples) == 1 + 4 * r.n_commands
    assert len(issued) == r.n_commands == len(plant.commands)
    # Every target was reached inside the radius, at the sample the loop says.
    for i, t in enumerate(r.reached_s):
        k = int(np.flatnonzero(r.samples[:, 0] == t)[0])
        assert np.hypot(*(r.samples[k, 1:3] - rectangle().targets[i])) <= 0.015
    assert r.completion_s == pytest.approx(r.reached_s[-1])
    used = r.path_errors_m[r.samples[:, 0] <= r.reached_s[-1]]
    assert r.delta_m == pytest.approx(used.sum()) and r.max_error_m == pytest.approx(used.max())
    # Once-per-command error: the poses the commands were based on, one every 4 frames here.
    assert r.command_mean_error_m == pytest.approx(r.path_errors_m[0 : 4 * r.n_commands : 4].mean())


def test_pi_cancels_a_steady_drift_that_the_basic_loop_does_not() -> None:
    path = WaypointPath(np.array([[0.3, 0.0]]))
    basic = follow_path(CrawlPlant(drift=(0.0, 0.004)), path, Controller.basic(select=encode), max_commands=60)
    pi = follow_path(CrawlPlant(drift=(0.0, 0.004)), path, Controller.pi(select=encode), max_commands=60)
    assert basic.completed and pi.completed
    assert pi.delta_m < 0.5 * basic.delta_m


def test_the_command_limit_and_a_failing_plant_end_the_run_keeping_the_samples() -> None:
    r = follow_path(CrawlPlant(), rectangle(), Controller.basic(select=encode), max_commands=3)
    assert r.status == "max_commands" and not r.completed and math.isnan(r.completion_s)
    assert len(r.samples) == 1 + 3 * 4
    r = follow_path(CrawlPlant(fail_after=2), rectangle(), Controller.basic(select=encode), max_commands=30)
    assert r.status == "plant_error" and "lost the robot" in r.message
    assert len(r.samples) == 1 + 2 * 4


@pytest.mark.parametrize(
    "kwargs, words", [({"reach_radius": -0.01}, "reach_radius"), ({"reach_radius": 0.0}, "reach_radius"), ({"max_commands": 0}, "max_commands")]
)
def test_bad_loop_settings(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(InvalidParameterError, match=words):
        follow_path(CrawlPlant(), rectangle(), Controller.basic(select=encode), **kwargs)


def test_a_selection_that_cannot_reach_a_direction_fails_before_moving() -> None:
    def partial(theta_deg: float) -> tuple[float, float, float]:
        if 100.0 < theta_deg < 140.0:
            raise InvalidParameterError("no gait for this direction")
        return encode(theta_deg)

    plant = CrawlPlant()
    with pytest.raises(InvalidParameterError, match=r"commanded direction 105.00 deg"):
        follow_path(plant, rectangle(), Controller.basic(select=partial))
    assert plant.commands == []


def test_a_map_that_does_not_reach_60_deg_is_rejected() -> None:
    gm = default_gait_map()
    import dataclasses

    keep = gm.alphas_deg <= 20.0
    short = dataclasses.replace(gm, alphas_deg=gm.alphas_deg[keep], theta_avg_deg=gm.theta_avg_deg[keep])
    with pytest.raises(InvalidParameterError, match="cannot be selected"):
        map_selector(short)


def test_path_distance_measures_to_the_nearest_segment() -> None:
    poly = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(path_distance(np.array([[0.5, 0.2], [1.3, 0.5], [1.2, -0.1]]), poly), [0.2, 0.3, math.hypot(0.2, 0.1)])


def test_selection_and_map_move_the_perfect_robot_within_a_few_degrees_of_the_command() -> None:
    from tripedal import Gait, Robot, simulate_batch

    select = map_selector()
    thetas = [10.0, 100.0, 200.0, 290.0]
    trajs = simulate_batch(Robot(), [Gait(select(t)) for t in thetas], 3.0, t_eval=np.arange(0.0, 3.01, 1.0))
    for theta, tr in zip(thetas, trajs):
        s = tr.state
        d = s[3, :2] - s[2, :2]  # the third cycle, past the start-up transient
        moved = math.degrees(math.atan2(d[1], d[0]) - s[2, 4])
        assert abs(signed_deg(moved - theta)) < 3.0, (theta, moved)


def test_the_basic_loop_reaches_every_target_with_a_perfect_robot_and_no_wind() -> None:
    plant = SimulatedPlant(imperfections=Imperfections.none(), camera_rate=10.0)
    r = follow_path(plant, rectangle(), Controller.basic(), max_commands=40)
    assert r.completed, r.message
    assert len(r.reached_s) == 4


def test_a_follow_result_is_written_as_a_run_log_that_plot_run_reads(tmp_path) -> None:
    from tripedal import cli
    from tripedal.hardware import read_run_log
    from tripedal.plant import Imperfections, SimulatedPlant

    plant = SimulatedPlant(imperfections=Imperfections.none(), camera_rate=20.0)
    result = follow_path(plant, rectangle(0.04, 0.03), Controller.pi(), max_commands=6)
    log = result.write_csv(tmp_path / "follow.csv")
    run = read_run_log(log)
    np.testing.assert_allclose(run.samples, result.samples)  # t, x, y and xi in radians
    np.testing.assert_allclose(run.targets, result.path.targets)
    np.testing.assert_allclose(run.commands[:, 1:], [c.step.amplitudes_deg for c in result.commands])
    assert cli.main(["plot-run", str(log), "--out", str(tmp_path / "follow.png")]) == 0
    assert (tmp_path / "follow.png").stat().st_size > 0
