"""`tripedal run`, `tripedal plot-run` and `tripedal virtual-robot` end to end: the closed-loop
controller of tripedal.control, unchanged, drives the virtual robot through real pyserial."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from read_only import read_only_dir
from tripedal import Surface, cli
from tripedal.hardware import read_run_log
from tripedal.hardware.emulator import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings
from virtual_boards import board_args

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX ptys")

SPEED = 25


def run_args(vr: VirtualRobot, log: Path, *extra: str) -> list[str]:
    return ["run", *board_args(vr, SPEED), "--log", str(log), *extra]


def run_in_background(vr: VirtualRobot, log: Path) -> subprocess.Popen[str]:
    """`tripedal run` along a long rectangle in a child process, returned once the virtual robot
    has received two commands (or after 30 s, or once the child ended)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "tripedal.cli", *run_args(vr, log, "--path", "rectangle:0.3,0.2")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30
        while len(vr.commands) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    return proc


def test_run_reaches_every_target_of_a_rectangle_and_plot_run_draws_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "run.csv"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=3)) as vr:
        rc = cli.main(run_args(vr, log, "--path", "rectangle:0.06,0.04", "--max-cycles", "40"))
        n_commands = len(vr.commands)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "completed: reached all 4 targets" in out
    run = read_run_log(log)
    assert len(run.targets) == 4 and len(run.reached_t) == 4
    assert len(run.commands) == n_commands  # every command the board received is in the log
    # sent amplitudes are whole degrees within the +-30 deg limit
    amplitudes = run.commands[:, 1:]
    assert (amplitudes == amplitudes.round()).all() and abs(amplitudes).max() <= 30
    png = tmp_path / "run.png"
    assert cli.main(["plot-run", str(log), "--out", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_run_with_waypoints_and_the_basic_controller(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=4, start=(0.30, 0.20, 0.0))) as vr:
        rc = cli.main(run_args(vr, tmp_path / "run.csv", "--waypoints", "0.33,0.20;0.33,0.23", "--controller", "basic", "--max-cycles", "20"))
    assert rc == 0, capsys.readouterr().out
    assert read_run_log(tmp_path / "run.csv").targets.tolist() == [[0.33, 0.20], [0.33, 0.23]]


def test_run_without_an_answering_board_exits_1_with_the_reason(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, faults=VirtualFaults(motor_silent=True))) as vr:
        rc = cli.main(run_args(vr, tmp_path / "run.csv"))
    assert rc == 1
    assert "motor board on" in capsys.readouterr().err
    assert "no boot line" in list(csv.DictReader((tmp_path / "run.csv").open()))[-1]["message"]


def test_run_running_out_of_commands_exits_1_and_keeps_the_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=5)) as vr:
        rc = cli.main(run_args(vr, tmp_path / "run.csv", "--max-cycles", "2"))
    assert rc == 1 and "max_commands" in capsys.readouterr().err
    run = read_run_log(tmp_path / "run.csv")
    assert len(run.commands) == 2 and run.outcomes.tolist() == [[1, 1, 1, 1], [2, 1, 1, 1]]  # sent, acknowledged, completed


def test_ctrl_c_stops_sending_and_closes_both_ports(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=6)) as vr:
        proc = run_in_background(vr, log)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        sent = len(vr.commands)
        time.sleep(0.3)  # longer than 2 commands at this speed: nothing more arrives
        assert len(vr.commands) == sent >= 2
        for port in (vr.motor_port, vr.camera_port):  # released: they lock exclusively again
            serial.serial_for_url(port, exclusive=True).close()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    rows = list(csv.DictReader(log.open()))
    assert rows[-1]["kind"] == "event" and rows[-1]["message"].startswith("interrupted")


def test_a_second_run_with_the_same_log_leaves_the_first_log_intact(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "run.csv"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=6)) as vr, VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=7)) as other:
        first = run_in_background(vr, log)
        try:
            for robot in (vr, other):  # the same ports, and another robot's ports
                boots = robot.boots
                # the same name: refused before any port is touched
                assert cli.main(run_args(robot, log)) == 2
                assert "exists already" in capsys.readouterr().err
                # --overwrite: the first run holds the log's lock, so it is refused before any port too
                assert cli.main(run_args(robot, log, "--overwrite")) == 2
                err = capsys.readouterr().err
                assert err.count("\n") == 1 and str(log) in err and "in use by another run" in err
                time.sleep(0.02)  # a board sees an open within milliseconds
                assert robot.boots == boots
        finally:
            first.send_signal(signal.SIGINT)
            first.communicate(timeout=10)
        assert other.boots == 0 and other.commands == []
    raw = log.read_bytes()
    assert b"\0" not in raw and raw.startswith(b"kind,wall_s,")
    run = read_run_log(log)  # the first run's log, whole
    assert len(run.commands) >= 2 and run.events[-1][1].startswith("interrupted")


@pytest.mark.parametrize("folder", ["missing", "read-only"])
def test_a_log_that_cannot_be_written_exits_2_before_a_port_is_opened(folder: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with read_only_dir(tmp_path / "read-only"), VirtualRobot(VirtualRobotSettings(speed=SPEED)) as vr:
        log = tmp_path / folder / "x.csv"
        assert cli.main(run_args(vr, log)) == 2
        time.sleep(0.02)  # a board sees an open within milliseconds
        assert vr.boots == 0 and vr.frames == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"tripedal run: error: --log {log}: ")


@pytest.mark.parametrize(
    "bad",
    [
        ["--reach-radius", "0"],
        ["--reach-radius", "nan"],
        ["--waypoints", "nan,0.1"],
        ["--waypoints", "1,1;1,1"],
        ["--max-cycles", "0"],
        ["--speed", "0"],
        ["--limit-deg", "90"],
        ["--frame-gap", "-1"],
        ["--ready-tolerance", "0.5"],
        ["--path", "rectangle:0,1"],
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else str(v),
)
def test_bad_arguments_exit_2_before_a_port_is_opened(bad: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED)) as vr:
        try:
            rc = cli.main(run_args(vr, tmp_path / "run.csv", *bad))
        except SystemExit as e:  # refused by the option's argparse type
            rc = e.code  # type: ignore[assignment]  # argparse exits with an int
        time.sleep(0.02)  # a board sees an open within milliseconds
        assert vr.boots == 0 and vr.frames == 0  # no board was reset
    assert rc == 2
    err = capsys.readouterr().err
    assert "tripedal run: error:" in err  # the message itself is the validation layer's
    assert not (tmp_path / "run.csv").exists()


def test_run_without_a_log_name_picks_one_that_is_free(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=8)) as vr:
        args = [a for a in run_args(vr, tmp_path / "unused.csv", "--max-cycles", "1") if a not in ("--log", str(tmp_path / "unused.csv"))]
        assert cli.main(args) == 1 and cli.main(args) == 1  # one command each: out of commands
    logs = sorted(tmp_path.glob("tripedal-run-*.csv"))
    assert len(logs) == 2 and all(len(read_run_log(p).commands) == 1 for p in logs)


def test_run_vv_prints_every_line_in_and_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=9)) as vr:
        assert cli.main(run_args(vr, tmp_path / "run.csv", "--max-cycles", "1", "-vv")) == 1
    err = capsys.readouterr().err
    assert "tripedal.hardware.motor DEBUG: motor board out t=" in err and "tripedal.hardware.camera DEBUG: camera board in  t=" in err
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=9)) as vr:
        assert cli.main(run_args(vr, tmp_path / "run2.csv", "--max-cycles", "1", "-v")) == 1
    err = capsys.readouterr().err
    assert "tripedal.hardware INFO: motor board on" in err and "DEBUG" not in err


def test_plot_run_rejects_a_file_that_is_not_a_run_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    assert cli.main(["plot-run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "columns" in err and "missing" in err
    garbled = tmp_path / "garbled.csv"
    garbled.write_text("kind,t_s,x_m,y_m,xi_rad,a1_deg,a2_deg,a3_deg,target_x_m,target_y_m,message\nsample,0.1,oops,0,0,,,,,,\n")
    assert cli.main(["plot-run", str(garbled)]) == 2
    assert "line 2" in capsys.readouterr().err


def test_virtual_robot_command_prints_both_ports_and_stops_on_ctrl_c() -> None:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tripedal.cli",
            "virtual-robot",
            "--speed",
            "20",
            "--seed",
            "1",
            "--fault",
            "reboot_at=3",
            "--fault",
            "garbage_rate=0.5",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    motor = proc.stdout.readline().split()[-1]
    camera = proc.stdout.readline().split()[-1]
    assert motor.startswith("/dev/") and camera.startswith("/dev/")
    with serial.serial_for_url(camera, baudrate=115200, timeout=5) as port:
        assert port.readline().startswith(b"calibration is")
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0 and "stopped after" in out


def test_virtual_robot_command_rejects_unknown_faults(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["virtual-robot", "--fault", "gremlins=1"]) == 2
    assert "allowed names are motor_silent" in capsys.readouterr().err


def test_run_live_without_a_display_rewrites_a_png(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    log = tmp_path / "run.csv"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=3)) as vr:
        rc = cli.main(run_args(vr, log, "--path", "rectangle:0.06,0.04", "--max-cycles", "40", "--live"))
    assert rc == 0, capsys.readouterr().err
    png = tmp_path / "run.live.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000  # the last drawing, written at the end
    assert not list(tmp_path.glob("*.tmp.png"))


def test_run_with_the_mpc_controller_reaches_every_target_of_a_rectangle(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The model-predictive follower drives the board protocol unchanged: the camera pose is all it needs.
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=3)) as vr:
        rc = cli.main(run_args(vr, tmp_path / "run.csv", "--path", "rectangle:0.06,0.04", "--controller", "mpc", "--max-cycles", "40"))
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "completed: reached all 4 targets" in out
    assert len(read_run_log(tmp_path / "run.csv").reached_t) == 4


def test_run_with_adaptive_friction_and_the_stall_escape_on_a_virtual_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The PI's own friction estimate and stall escape need only the camera poses, so they run on the boards unchanged.
    physics = SimulatorPhysics(seed=3, surface=Surface.uniform(0.5))
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=3), physics=physics) as vr:
        args = run_args(vr, tmp_path / "run.csv", "--path", "rectangle:0.06,0.04", "--adaptive-friction", "--escape-stalls", "--max-cycles", "40")
        rc = cli.main(args)
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "completed: reached all 4 targets" in out
