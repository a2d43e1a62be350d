"""On-robot calibration against the virtual robot through real pyserial: the measured map agrees
with the virtual robot's true map, and driving with it beats the shipped simulated map."""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from read_only import read_only_dir
from tripedal import Robot, cli, default_gait_map
from tripedal.gait_map import GaitMap, default_command_map
from tripedal.hardware import HardwarePlant, HardwareSettings, read_run_log
from tripedal.hardware.calibrate import CalibrationSettings, calibrate
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings
from true_directions import direction_error_deg, map_theta_deg
from virtual_boards import board_args

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX ptys")

SPEED = 25.0
# margins wide enough for a machine whose cores are all busy (the boards and the host share them)
HOST = HardwareSettings(speed=SPEED, frame_gap=0.02, boot_timeout=2.0, ready_margin=5.0, pose_timeout=5.0)
MAPS = {"command": default_command_map(2), "steady": default_gait_map()}


def test_calibrated_map_matches_the_true_map_and_steers_better_than_the_default() -> None:
    # a robot the shipped map does not fit: mu 0.45 (the map averages 0.33, 0.59 and 0.87) and
    # the drawn per-limb imperfections (servo gain, offset and lag, friction, centre of mass)
    physics = SimulatorPhysics(Robot(mu=0.45), seed=11)
    # 6 commands per alpha (two per limb): the mean of 3 is within about 1.5 deg only most of the
    # time with 0.5 px pixel noise
    settings = CalibrationSettings(commands_per_alpha=6)
    with (
        VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=11, start=(0.45, 0.2, 0.3)), physics) as vr,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST) as plant,
    ):
        cal = calibrate(plant, settings)
    assert vr.error is None and cal.completed, cal.message
    assert cal.gait_map is not None and cal.friction is not None
    # the true map of this robot: each limb's direction from rest, averaged over the limbs the
    # calibration used (every limb equally often)
    for i, alpha in enumerate(cal.alphas_deg):
        true_mean = map_theta_deg(physics, alpha, cal.limbs[i])
        assert abs(cal.gait_map.theta_avg_deg[i] - true_mean) < 1.5, (alpha, cal.theta_deg[i], true_mean)
    assert sorted(np.bincount(cal.limbs.ravel())[1:].tolist()) == [14, 14, 14]
    # the fit against the simulated model robot lands near the true mu despite the imperfections
    assert abs(cal.friction.mu - 0.45) < 0.1, cal.friction

    calibrated, default = direction_error_deg(physics, cal.gait_map), direction_error_deg(physics, default_gait_map())
    assert calibrated < default - 1.0, (calibrated, default)
    # the map a calibration starts from is the command map of the board's 2 cycles: the robot
    # runs its commands from rest, so the measured map corrects it by little, the steady map by much
    assert cal.gait_map.command is not None and cal.gait_map.command.cycles == 2
    correction = {name: float(np.mean(np.abs(cal.gait_map.theta_avg_deg - m.theta_for(cal.alphas_deg)))) for name, m in MAPS.items()}
    assert correction["command"] < 2.0 and correction["steady"] > 5.0, correction


def test_calibration_stops_cleanly_when_the_robot_is_outside_the_field() -> None:
    with (
        VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=2, start=(0.08, 0.2, 0.0))) as vr,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST) as plant,
    ):
        cal = calibrate(plant, CalibrationSettings(margin_m=0.1))  # all markers in view, the centre 8 cm from the edge
    assert not cal.completed and cal.gait_map is None and cal.commands == 0
    assert "left the camera's field" in cal.message and vr.commands == []


def test_calibrate_command_writes_a_map_that_run_drives_with(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, png, log = tmp_path / "map.npz", tmp_path / "map.png", tmp_path / "calibrate.csv"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=5, start=(0.45, 0.2, 0.0))) as vr:
        common = board_args(vr, SPEED)
        rc = cli.main(["calibrate", *common, "--alphas", "0:30:10", "--out", str(out), "--plot", str(png), "--log", str(log)])
        assert rc == 0, capsys.readouterr().err
        assert "mu = " in capsys.readouterr().out
        gm = GaitMap.load(out)
        assert gm.alphas_deg.tolist() == [0, 10, 20, 30] and np.all(np.diff(gm.theta_avg_deg) > 0)
        assert gm.cycle_theta_deg.shape == (1, 4, 3) and png.stat().st_size > 10_000
        assert len(read_run_log(log).commands) >= 12
        # an existing --out is refused before any port is opened
        boots = vr.boots
        assert cli.main(["calibrate", *common, "--out", str(out)]) == 2 and vr.boots == boots
        rc = cli.main(["run", *common, "--map", str(out), "--waypoints", "0.48,0.2", "--log", str(tmp_path / "run.csv"), "--max-commands", "10"])
    assert rc == 0, capsys.readouterr().err


@pytest.mark.parametrize("bad", [["--alphas", "0:40:10"], ["--alphas", "10,5"], ["--commands-per-alpha", "0"], ["--speed", "0"]])
def test_calibrate_checks_its_arguments_before_a_port_is_opened(bad: list[str], tmp_path: Path) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED)) as vr:
        rc = cli.main(["calibrate", "--motor-port", vr.motor_port, "--camera-port", vr.camera_port, "--out", str(tmp_path / "m.npz"), *bad])
        time.sleep(0.05)  # a board sees an open within milliseconds
        assert rc == 2 and vr.boots == 0


@pytest.mark.parametrize("option", ["--out", "--plot", "--log"])
def test_calibrate_refuses_an_output_it_could_not_write_before_a_port_is_opened(
    option: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = {"--out": "m.npz", "--plot": "m.png", "--log": "cal.csv"}
    paths = {o: tmp_path / n for o, n in names.items()}
    with read_only_dir(tmp_path / "ro") as ro, VirtualRobot(VirtualRobotSettings(speed=SPEED)) as vr:
        paths[option] = ro / names[option]
        args = [a for o, p in paths.items() for a in (o, str(p))]
        assert cli.main(["calibrate", *board_args(vr, SPEED), *args]) == 2
        time.sleep(0.05)  # a board sees an open within milliseconds
        assert vr.boots == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{option} {paths[option]}: " in err
    assert not any(p.exists() for p in paths.values())


def test_calibrate_keeps_the_map_and_the_log_when_their_folder_goes_during_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    cwd, folder = tmp_path / "cwd", tmp_path / "results"
    cwd.mkdir()
    folder.mkdir()
    monkeypatch.chdir(cwd)
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=5, start=(0.45, 0.2, 0.0))) as vr:

        def remove_the_folder() -> None:  # after two commands: the map and the log are written at the end
            while len(vr.commands) < 2 and not done.is_set():
                time.sleep(0.005)
            shutil.rmtree(folder)

        done = threading.Event()
        remover = threading.Thread(target=remove_the_folder)
        remover.start()
        try:
            out, png, log = folder / "map.npz", folder / "map.png", folder / "cal.csv"
            rc = cli.main(["calibrate", *board_args(vr, SPEED), "--alphas", "0,30", "--out", str(out), "--plot", str(png), "--log", str(log)])
        finally:
            done.set()
            remover.join()
        commands = len(vr.commands)
    assert rc == 1 and not folder.exists()
    err = capsys.readouterr().err
    maps, pngs, logs = (list(cwd.glob(pattern)) for pattern in ("map-rescued-*.npz", "map-rescued-*.png", "cal-rescued-*.csv"))
    assert len(maps) == 1 and len(pngs) == 1 and len(logs) == 1, err
    assert f"--out {out}" in err and f"saved as {maps[0]} instead" in err
    assert f"--plot {png}" in err and f"saved as {pngs[0]} instead" in err and pngs[0].stat().st_size > 10_000
    assert f"run log {log}" in err and str(logs[0]) in err
    assert GaitMap.load(maps[0]).alphas_deg.tolist() == [0, 30]
    run = read_run_log(logs[0])
    assert len(run.commands) == commands >= 6 and run.events[-1][1].startswith("calibration completed")
