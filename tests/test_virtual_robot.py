"""The virtual robot against the real drivers over pyserial on ptys: protocol details, and every
fault of the README's fault table, each ending or recovering as documented with the log intact."""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional

import pytest
import serial

from tripedal.hardware import (
    BoardNotAnswering,
    EchoingBoard,
    HardwarePlant,
    HardwareSettings,
    NoValidPose,
    PortLost,
    ReadyTimeout,
    RunLog,
)
from tripedal.hardware.emulator import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings
from tripedal.plant import Imperfections

pytestmark = pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX ptys")

SPEED = 25.0
# margins wide enough for a machine whose cores are all busy (the boards and the host share them);
# the tests of a timeout shorten that one
HOST = HardwareSettings(speed=SPEED, frame_gap=0.02, boot_timeout=2.0, ready_margin=5.0, pose_timeout=5.0)
GAIT = (0.0, 30.0, -30.0)


@contextmanager
def virtual(faults: Optional[VirtualFaults] = None, perfect: bool = False, frequency: float = 1.0, **settings: object) -> Iterator[VirtualRobot]:
    """A running virtual robot; ``perfect`` drops the drawn imperfections so that step lengths
    are the model's (about 2 cm per command for GAIT); ``frequency`` [Hz] is the boards' (the
    host assumes 1 Hz)."""
    opts = {"speed": SPEED, "seed": 7, "faults": faults or VirtualFaults(), "frequency": frequency, **settings}
    physics = SimulatorPhysics(imperfections=Imperfections.none(), frequency=frequency) if perfect else None
    with VirtualRobot(VirtualRobotSettings(**opts), physics) as vr:  # type: ignore[arg-type]
        yield vr
    assert vr.error is None, vr.error


def rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(path.open()))


def test_reset_on_open_boot_lines_and_byte_10_as_data() -> None:
    with virtual() as vr:
        for _ in range(2):  # every open resets the board: a fresh boot line each time
            with serial.serial_for_url(vr.motor_port, baudrate=115200, timeout=1.0) as motor:
                assert motor.readline() == b"0\r\n"
                motor.write(bytes([10, 60, 60]))  # limb 1 at -50 deg: byte 10 is no line end
                assert motor.readline() == b"0\r\n"  # ready after the 2 cycles
            time.sleep(0.05)  # a pty shows no DTR: the board sees a reopen only after it saw the close
        assert vr.boots == 2 and vr.commands == [(-50, 0, 0), (-50, 0, 0)]
        with serial.serial_for_url(vr.camera_port, baudrate=115200, timeout=1.0) as camera:
            assert camera.readline() == b"calibration is 263\r\n"
            camera.write(b"0")
            lines = [camera.readline() for _ in range(9)]
        assert all(line.endswith(b"\r\n") and line[:-2].isdigit() for line in lines)


def test_plant_measures_the_true_motion_and_logs_every_sample(tmp_path: Path) -> None:
    with virtual(perfect=True) as vr, RunLog(tmp_path / "run.csv") as log, HardwarePlant(vr.motor_port, vr.camera_port, HOST, log=log) as plant:
        start = plant.observe()
        first = plant.execute(GAIT)
        samples = plant.execute(GAIT)
        true = vr.pose()
    end = samples[-1]
    # the translation gait moves along +x (about 2 cm per command); the camera agrees with the truth to ~pixel noise
    assert end.x - start.x > 0.03 and abs(end.y - start.y) < 0.005
    assert math.hypot(end.x - true[0], end.y - true[1]) < 0.004
    # at least the frame in flight at the ready line or one taken while moving, and the final one
    assert [s.t for s in samples] == sorted(s.t for s in samples) and len(samples) >= 2
    kinds = [r["kind"] for r in rows(tmp_path / "run.csv")]
    assert kinds.count("command") == 2 and kinds.count("ready") == 2
    assert kinds.count("sample") >= 1 + len(first) + len(samples)  # every valid pose is logged
    assert vr.commands == [(0, 30, -30)] * 2


@pytest.mark.parametrize("board", ["motor", "camera"])
def test_board_not_answering_after_open(board: str, tmp_path: Path) -> None:
    host = dataclasses.replace(HOST, boot_timeout=0.5)
    silent: dict[str, Any] = {f"{board}_silent": True}
    with virtual(VirtualFaults(**silent)) as vr, RunLog(tmp_path / "run.csv") as log:
        t = time.monotonic()
        with pytest.raises(BoardNotAnswering, match=f"{board} board on .* no boot line .* within 0.5 s"):
            HardwarePlant(vr.motor_port, vr.camera_port, host, log=log)
        assert time.monotonic() - t < host.boot_timeout + 1.0  # both waits count from opening; slack for a busy machine
        # both ports were released: they open exclusively again
        for path in (vr.motor_port, vr.camera_port):
            serial.serial_for_url(path, exclusive=True).close()
    assert "no boot line" in rows(tmp_path / "run.csv")[-1]["message"]


def test_ports_are_exclusive_while_the_plant_holds_them() -> None:
    from tripedal.hardware import HardwareError, MotorBoard

    with virtual() as vr, HardwarePlant(vr.motor_port, vr.camera_port, HOST):
        with pytest.raises(HardwareError, match=r"cannot open the motor board port .* no other program"):
            MotorBoard(vr.motor_port, HOST)


def test_ready_line_never_arriving_ends_with_a_clear_message(tmp_path: Path) -> None:
    host = dataclasses.replace(HOST, ready_margin=0.5)
    with (
        virtual(VirtualFaults(ready_lost_at=2)) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log) as plant,
    ):
        plant.execute(GAIT)
        t = time.monotonic()
        with pytest.raises(ReadyTimeout, match=r"no ready line .* command 2"):
            plant.execute(GAIT)
        assert time.monotonic() - t < host.command_wall_duration + host.ready_margin + 1.0  # slack for a busy machine
        logged = rows(tmp_path / "run.csv")  # before the log is closed
    kinds = [r["kind"] for r in logged]
    assert kinds.count("command") == 2 and kinds.count("ready") == 1
    assert any(r["kind"] == "sample" and r["command"] == "2" for r in logged)  # measured while it hung
    assert [(r["command"], r["acknowledged"], r["completed"]) for r in logged if r["kind"] == "outcome"] == [("1", "1", "1"), ("2", "0", "0")]
    assert "not settled: ReadyTimeout" in [r for r in logged if r["kind"] == "outcome"][-1]["message"]


def test_bad_frames_are_rejected_or_repaired_and_the_run_carries_on(tmp_path: Path) -> None:
    faults = VirtualFaults(empty_rate=0.15, garbage_rate=0.3, jump_rate=0.15)

    def seen() -> tuple[set[int], set[int]]:
        logged = rows(tmp_path / "run.csv")
        return {int(r["blocks"]) for r in logged if r["kind"] == "rejected"}, {int(r["blocks"]) for r in logged if r["kind"] == "sample"}

    with (
        virtual(faults, missing_rate=0.1, extra_rate=0.4) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST, log=log) as plant,
    ):
        c = plant.stats.camera_lines
        for _ in range(40):  # until every kind of bad frame has come by (the frame count varies with CPU load)
            end = plant.execute(GAIT)[-1]
            true = vr.pose()
            assert math.hypot(end.x - true[0], end.y - true[1]) < 0.005  # never a wrong pose
            rejected_blocks, accepted_blocks = seen()
            if {0, 2, 3} <= rejected_blocks and max(accepted_blocks) >= 4 and min(c.non_numeric, c.partial, c.blank) > 0:
                break
        stats = plant.stats
    assert {0, 2} <= rejected_blocks  # empty frames and a missing marker
    assert 3 in rejected_blocks  # a jumped marker breaks the triangle
    assert max(accepted_blocks) >= 4  # extra blocks: the robot's triangle is picked out
    c = stats.camera_lines
    assert c.non_numeric > 0 and c.partial > 0 and c.blank > 0 and stats.rejected > 0


def test_camera_never_seeing_the_robot_ends_with_no_valid_pose(tmp_path: Path) -> None:
    with (
        virtual(VirtualFaults(empty_rate=1.0)) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, dataclasses.replace(HOST, pose_timeout=0.5), log=log) as plant,
    ):
        with pytest.raises(NoValidPose, match="no frame showed the robot's three markers"):
            plant.execute(GAIT)
        logged = rows(tmp_path / "run.csv")
    assert [r["kind"] for r in logged].count("rejected") >= 3 and any(r["kind"] == "ready" for r in logged)


@pytest.mark.parametrize("port", ["motor", "camera"])
def test_port_vanishing_mid_run(port: str, tmp_path: Path) -> None:
    with virtual(VirtualFaults(vanish_at=2, vanish_port=port)) as vr, RunLog(tmp_path / "run.csv") as log:
        plant = HardwarePlant(vr.motor_port, vr.camera_port, HOST, log=log)
        plant.execute(GAIT)
        with pytest.raises(PortLost, match=f"{port} board port .* unplugged"):
            plant.execute(GAIT)
        plant.close()
        plant.close()  # idempotent, even with a vanished port
        logged = rows(tmp_path / "run.csv")
    assert [r["kind"] for r in logged].count("command") == 2
    assert any(r["kind"] == "sample" and r["command"] == "1" for r in logged)


def test_motor_board_rebooting_mid_run_is_detected_and_the_run_recovers(tmp_path: Path) -> None:
    events: list[str] = []
    # reboots are told apart from ready lines by timing: run slower so that CPU load cannot blur
    # it (the boot line comes 0.35 s into a 0.8 s command; up to 0.6 s is early); a reboot is
    # known once the command's time plus ready_margin has passed without a ready line
    speed = 2.5
    host = dataclasses.replace(HOST, speed=speed, ready_margin=1.0)
    with (
        virtual(VirtualFaults(reboot_at=2), perfect=True, speed=speed) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log, on_event=events.append) as plant,
    ):
        plant.execute(GAIT)
        after_reboot = plant.execute(GAIT)[-1]
        assert plant.stats.motor_reboots == 1 and vr.boots == 2
        end = plant.execute(GAIT)[-1]  # the board takes commands again
        true = vr.pose()
    assert any("rebooted during command 2" in e for e in events)
    assert end.x - after_reboot.x > 0.015 and math.hypot(end.x - true[0], end.y - true[1]) < 0.004
    logged = rows(tmp_path / "run.csv")
    assert any("rebooted" in r["message"] for r in logged if r["kind"] == "event")
    # the boot line acknowledged command 2, which did not run in full; the others did
    outcomes = [(r["command"], r["sent"], r["acknowledged"], r["completed"]) for r in logged if r["kind"] == "outcome"]
    assert outcomes == [("1", "1", "1", "1"), ("2", "1", "1", "0"), ("3", "1", "1", "1")]
    assert vr.overruns == 0  # nothing was sent while the board was busy


@pytest.mark.parametrize("delay", [0.0, 1.0], ids=["while-idle", "during-next-command"])
def test_a_duplicate_ready_line_never_desyncs_host_and_board(delay: float, tmp_path: Path) -> None:
    # the board prints command 1's ready line twice: at once (the host is still taking its last
    # frame) or 1 s later (0.2 s of wall time at speed 5: the next command is running by then)
    speed = 5.0
    host = dataclasses.replace(HOST, speed=speed)
    with (
        virtual(VirtualFaults(duplicate_ready_at=1, duplicate_delay=delay), perfect=True, speed=speed) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log) as plant,
    ):
        start = plant.observe()
        for _ in range(3):
            end = plant.execute(GAIT)[-1]
        true = vr.pose()
        stats = plant.stats
    logged = rows(tmp_path / "run.csv")
    assert vr.overruns == 0 and len(vr.commands) == stats.commands == 3  # never sent while the board was busy
    assert stats.motor_reboots == 0 and stats.stray_ready == 1 and stats.completed == 3
    stray = [r for r in logged if r["kind"] == "ready" and r["completed"] == "0"]
    assert len(stray) == 1 and any(why in stray[0]["message"] for why in ("idle", "early", "followed by another ready line"))
    assert [(r["acknowledged"], r["completed"]) for r in logged if r["kind"] == "outcome"] == [("1", "1")] * 3
    # three full commands of about 2 cm each, measured where the robot truly is
    assert end.x - start.x > 0.045 and math.hypot(end.x - true[0], end.y - true[1]) < 0.004


def plant_clock_origin(plant: HardwarePlant) -> float:
    """The host-clock time [s, ``time.monotonic``] at which the plant's time is 0."""
    return time.monotonic() - plant.now() / plant.settings.speed


@pytest.mark.parametrize(("fraction", "speed"), [(0.5, 5.0), (0.9, 5.0), (0.985, 2.5)], ids=["mid-command", "late", "just-before-the-end"])
def test_a_stray_ready_line_during_a_command_never_ends_it(fraction: float, speed: float, tmp_path: Path) -> None:
    # What a duplicate of the previous ready line looks like when it arrives during the next
    # command: a `0` at `fraction` of command 2, before the board's real one. Timing tells the
    # first two from the end (the board's clock is good to 3 %); the last is within that
    # tolerance, so the host waits until a working board must have printed its own line (run
    # slower so that CPU load cannot delay the virtual board's line beyond that).
    host = dataclasses.replace(HOST, speed=speed)
    with (
        virtual(VirtualFaults(early_ready_at=2, early_ready_fraction=fraction), perfect=True, speed=speed) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log) as plant,
    ):
        for _ in range(3):
            plant.execute(GAIT)
        origin = plant_clock_origin(plant)
        stats, ends = plant.stats, list(vr.ready_at)
    assert vr.overruns == 0 and len(vr.commands) == 3  # never sent while the board was busy
    assert stats.stray_ready == 1 and stats.completed == 3 and stats.motor_reboots == 0
    logged = rows(tmp_path / "run.csv")
    outcomes = [r for r in logged if r["kind"] == "outcome"]
    assert [(r["acknowledged"], r["completed"]) for r in outcomes] == [("1", "1")] * 3
    # each command is marked completed only once the board had ended it
    assert all(origin + float(r["t_s"]) / speed >= end for r, end in zip(outcomes, ends))
    stray = [r for r in logged if r["kind"] == "ready" and r["completed"] == "0"]
    assert len(stray) == 1 and stray[0]["command"] == "2"


@pytest.mark.parametrize("frequency", [1.02, 0.98], ids=["2%-fast", "2%-slow"])
def test_a_board_whose_clock_is_slightly_off_completes_every_command(frequency: float, tmp_path: Path) -> None:
    # the board runs its 2 cycles at `frequency` while the host expects 1 Hz: its ready lines come 2 % early or late
    host = dataclasses.replace(HOST, speed=5.0)
    with (
        virtual(perfect=True, speed=5.0, frequency=frequency) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log) as plant,
    ):
        for _ in range(2):
            plant.execute(GAIT)
        stats = plant.stats
    assert stats.completed == 2 and stats.motor_reboots == 0 and stats.stray_ready == 0 and vr.overruns == 0


def test_a_board_whose_clock_runs_fast_beyond_the_tolerance_is_waited_out(tmp_path: Path) -> None:
    # 8 % fast: its ready lines cannot be told from the boot line of a reboot late in the command,
    # so the host errs on waiting (the command's duration plus ready_margin) and says why (run
    # slower so that CPU load cannot delay the virtual board's line into the tolerance)
    events: list[str] = []
    host = dataclasses.replace(HOST, speed=2.5, ready_margin=0.3)
    with (
        virtual(perfect=True, speed=2.5, frequency=1.08) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, host, log=log, on_event=events.append) as plant,
    ):
        for _ in range(2):
            plant.execute(GAIT)
        stats = plant.stats
    assert vr.overruns == 0 and stats.completed == 0 and stats.motor_reboots == 2
    assert sum("clock runs more than 3 % fast" in e for e in events) == 2


def test_an_echoing_board_is_named_as_such(tmp_path: Path) -> None:
    with (
        virtual(VirtualFaults(echo=True)) as vr,
        RunLog(tmp_path / "run.csv") as log,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST, log=log) as plant,
    ):
        with pytest.raises(EchoingBoard, match=r"echoes what it is sent: it printed b'<Z\\x1e0\\r'"):
            plant.execute(GAIT)
        logged = rows(tmp_path / "run.csv")
    assert logged[-1]["kind"] == "outcome" and logged[-1]["message"].startswith("not settled: EchoingBoard")


def test_debug_logging_shows_every_line_in_and_out(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG, logger="tripedal.hardware")
    with virtual() as vr, HardwarePlant(vr.motor_port, vr.camera_port, HOST) as plant:
        plant.execute(GAIT)
    motor = [r.getMessage() for r in caplog.records if r.name == "tripedal.hardware.motor"]
    camera = [r.getMessage() for r in caplog.records if r.name == "tripedal.hardware.camera"]
    assert motor[0].startswith("motor board in  t=")  # the boot line comes first
    assert sum("in  t=" in m and m.endswith("b'0\\r\\n'") for m in motor) == 2  # boot and ready lines
    assert sum("out t=" in m and m.endswith("b'<Z\\x1e'") for m in motor) == 1  # the command bytes 60, 90, 30
    assert any("out t=" in m and m.endswith("b'0'") for m in camera) and any(m.startswith("camera board in  t=") for m in camera)
