"""The hardware path selects gaits through the command map of the board's cycles per command
(the firmware stops after each command), unless told otherwise, and the virtual robot moves as
that map says."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from tripedal import Robot, cli, control
from tripedal.gait_map import GaitMap, default_command_map, default_gait_map
from tripedal.hardware import HardwareSettings
from tripedal.hardware.calibrate import reference_map
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings
from tripedal.plant import Imperfections
from true_directions import direction_error_deg
from virtual_boards import board_args

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX ptys")

SPEED = 25


def test_run_selects_through_the_boards_command_map_unless_another_map_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[GaitMap] = []
    real = control.map_selector

    def spy(gait_map: Any = None, **kwargs: Any) -> Any:
        seen.append(gait_map)
        return real(gait_map, **kwargs)

    monkeypatch.setattr(control, "map_selector", spy)
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=3, start=(0.30, 0.20, 0.0))) as vr:
        for k, extra in enumerate(([], ["--map", "steady"])):
            log = tmp_path / f"run{k}.csv"
            rc = cli.main(["run", *board_args(vr, SPEED), "--log", str(log), "--waypoints", "0.33,0.20", "--max-commands", "1", *extra])
            assert rc in (0, 1)
    assert HardwareSettings().cycles_per_command == 2
    assert seen[0] is default_command_map(2) and seen[1] is default_gait_map()
    assert reference_map(2) is default_command_map(2) and reference_map(1) is default_command_map(1) and reference_map(3) is default_gait_map()


def test_the_virtual_robot_goes_where_the_command_map_says_and_not_where_the_steady_map_says() -> None:
    # a perfect virtual robot at mu 0.59, one of the maps' rows: whole-degree commands of the
    # 2-cycle command map land within a few tenths of a degree of the map (its interpolation
    # between whole degrees, and the quantised alpha); the steady map is degrees off
    physics = SimulatorPhysics(Robot(mu=0.59), imperfections=Imperfections.none())
    command, steady = default_command_map(2).for_mu(1), default_gait_map().for_mu(1)
    thetas = tuple(range(10, 360, 40))
    on_command, on_steady = direction_error_deg(physics, command, thetas), direction_error_deg(physics, steady, thetas)
    assert on_command < 1.0 and on_steady > 3.0, (on_command, on_steady)
