"""Unit tests of tripedal.hardware that need no board: command encoding, tolerant line reading,
the deadline helper, the marker pose estimator, settings validation and the run log."""

from __future__ import annotations

import csv
import errno
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import serial

from read_only import read_only_dir
from reference_pose import exhaustive_residual
from tripedal import InvalidParameterError
from tripedal.exceptions import DataFileError
from tripedal.hardware import (
    LOG_COLUMNS,
    Block,
    Deadline,
    HardwareError,
    HardwareSettings,
    LineReader,
    RunLog,
    WallClock,
    encode_command,
    estimate_pose,
    quantise_amplitudes,
    read_run_log,
)

S = HardwareSettings()


def blocks_for(x: float, y: float, xi: float, *, settings: HardwareSettings = S, r: float = 0.05) -> list[Block]:
    """The three marker blocks (exact, rounded to pixels) of a robot at pose (x, y, xi)."""
    out = []
    for k in range(3):
        a = xi + 2 * math.pi * k / 3
        mx, my = x + r * math.cos(a), y + r * math.sin(a)
        out.append(Block(2 if k == 0 else 1, round(mx / settings.metres_per_px), round(settings.y_flip_px - my / settings.metres_per_px)))
    return out


def test_command_bytes_are_amplitude_plus_60_rounded_and_clamped() -> None:
    assert encode_command((0, 30, -30)) == bytes([60, 90, 30])
    assert quantise_amplitudes((12.4, 12.6, -45.0)) == (12, 13, -30)
    assert quantise_amplitudes((0.5, -0.5, 2.5)) == (1, -1, 3)  # halves away from zero
    # byte 10 (a = -50) is ordinary data when the limit allows it
    assert encode_command((-50, 0, 0), limit_deg=55) == bytes([10, 60, 60])


@pytest.mark.parametrize("bad", [(0, 1), (0, float("nan"), 0), ("a", 0, 0), None])
def test_bad_amplitudes_raise_before_sending(bad: object) -> None:
    with pytest.raises(InvalidParameterError, match="amplitudes_deg"):
        quantise_amplitudes(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "change",
    [
        {"limit_deg": 60},
        {"speed": 0},
        {"frame_gap": float("nan")},
        {"ready_tolerance": 0.5},
        {"link_latency": -0.01},
        {"marker_signature": 2},
        {"cycles_per_command": 0},
        {"max_blocks": 0},
        {"nearest_blocks": 2},
        {"speed": "fast"},
    ],
)
def test_settings_reject_values_that_break_the_protocol(change: dict[str, Any]) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(change))):
        HardwareSettings(**change)


def test_line_reader_skips_and_counts_cr_blank_and_partial_lines() -> None:
    port = serial.serial_for_url("loop://", timeout=0.05)
    reader = LineReader("test", "loop://", port, (OSError,), WallClock())
    try:
        port.write(b"12\r\n\r\n ab\rc \n\r\r\n7\r\n34")
        lines: list[Any] = []
        deadline = Deadline(WallClock(), 5.0)
        while len(lines) < 3 and not deadline.expired():
            line = reader.wait_for(lambda line: True, Deadline(WallClock(), 0.1))
            if line is not None:
                lines.append(line)
        assert [line.text for line in lines] == ["12", "abc", "7"]
        assert lines[0].raw == b"12\r" and lines[0].t <= lines[2].t <= time.monotonic()  # stamped on arrival
        c = reader.counters
        assert (c.lines, c.blank, c.stray_cr) == (5, 2, 2)
        reader.end_partial()  # "34" never got its line end
        assert c.partial == 1
    finally:
        reader.close()


class StepClock:
    """A clock that moves only when told to (or slept on)."""

    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += seconds


def test_deadline_counts_down_on_the_injected_clock() -> None:
    clock = StepClock()
    d = Deadline(clock, 2.0)
    assert d.remaining() == 2.0 and not d.expired()
    clock.sleep(1.5)
    assert d.remaining() == pytest.approx(0.5)
    clock.sleep(1.0)
    assert d.expired() and d.remaining() == 0.0
    assert Deadline(clock, 1.0, start=clock.t - 2.0).expired()  # measured from a given start


def test_pose_from_three_markers_recovers_centre_and_heading() -> None:
    for x, y, xi in [(0.3, 0.2, 0.0), (0.5, 0.1, 2.0), (0.2, 0.35, -2.5)]:
        pose = estimate_pose(blocks_for(x, y, xi))
        assert pose.valid, pose.reason
        # pixel rounding: <= half a pixel (1.5 mm) per marker
        assert math.hypot(pose.x - x, pose.y - y) < 0.002
        assert abs(math.remainder(pose.xi - xi, 2 * math.pi)) < 0.05


def test_pose_flips_y_and_scales_pixels_to_metres() -> None:
    # an equilateral triangle of side 28 px (8.66 cm), lead marker to the right of the centre
    pose = estimate_pose([Block(2, 128, 100), Block(1, 104, 114), Block(1, 104, 86)])
    assert pose.valid, pose.reason
    assert pose.x == pytest.approx(112 * S.metres_per_px)
    assert pose.y == pytest.approx((160 - 100) * S.metres_per_px)
    assert pose.xi == pytest.approx(0.0, abs=1e-12)
    # a lead marker lower in the image (larger pixel y) is at a negative heading after the flip
    tilted = blocks_for(0.3, 0.2, -0.5)
    assert tilted[0].y_px > sum(b.y_px for b in tilted) / 3
    assert estimate_pose(tilted).xi == pytest.approx(-0.5, abs=0.05)


@pytest.mark.parametrize("n_blocks", [0, 1, 2])
def test_frames_with_fewer_than_three_markers_are_rejected(n_blocks: int) -> None:
    pose = estimate_pose(blocks_for(0.3, 0.2, 0.4)[:n_blocks])
    assert not pose.valid and math.isnan(pose.x) and f"{n_blocks} blocks" in pose.reason


def test_five_blocks_pick_the_triangle_that_fits_the_robot() -> None:
    true = blocks_for(0.3, 0.2, 1.0)
    spurious = [Block(1, 40, 30), Block(2, 250, 180)]
    pose = estimate_pose(spurious[:1] + true[1:] + spurious[1:] + true[:1])
    assert pose.valid and math.hypot(pose.x - 0.3, pose.y - 0.2) < 0.002
    assert sorted(pose.markers) == [1, 2, 4]


def test_a_jumped_marker_breaks_the_triangle_and_the_frame_is_rejected() -> None:
    b = blocks_for(0.3, 0.2, 0.0)
    b[1] = Block(b[1].signature, b[1].x_px + 20, b[1].y_px)
    pose = estimate_pose(b)
    assert not pose.valid and "off by" in pose.reason


def test_marker_signature_setting_ignores_other_colours() -> None:
    b = blocks_for(0.3, 0.2, 0.0)
    assert not estimate_pose(b, HardwareSettings(marker_signature=3)).valid
    assert estimate_pose(b, HardwareSettings(marker_signature=1)).valid


def test_many_blocks_search_only_those_near_the_last_pose_and_find_the_robot() -> None:
    # 252 spurious blocks, many of them lead-coloured: random triples fit the triangle better
    # than the true markers do, so only the last pose tells the robot apart
    rng = np.random.default_rng(0)
    true = blocks_for(0.3, 0.2, 0.4)
    noise = [Block(int(rng.integers(1, 4)), int(rng.integers(0, 316)), int(rng.integers(0, 208))) for _ in range(252)]
    near_robot = [b for b in noise if math.hypot(b.x_px * S.metres_per_px - 0.3, (S.y_flip_px - b.y_px) * S.metres_per_px - 0.2) < 0.12]
    noise = [b for b in noise if b not in near_robot]  # the clutter is elsewhere in the view
    frame = noise[:100] + true + noise[100:]
    pose = estimate_pose(frame, S, near=(0.31, 0.19))  # the robot moved 1.4 cm since
    assert pose.valid and math.hypot(pose.x - 0.3, pose.y - 0.2) < 0.002 and pose.considered == S.nearest_blocks
    assert sorted(pose.markers) == [100, 101, 102]
    # without a last pose at most max_blocks are searched, so the cost stays bounded
    assert estimate_pose(frame, S).considered == S.max_blocks


def test_pair_pruned_search_agrees_with_trying_every_triangle() -> None:
    rng = np.random.default_rng(1)
    for _ in range(30):
        x, y, xi = rng.uniform(0.15, 0.8), rng.uniform(0.05, 0.45), rng.uniform(-3, 3)
        frame = blocks_for(x, y, xi) + [Block(int(rng.integers(1, 3)), int(rng.integers(0, 316)), int(rng.integers(0, 208))) for _ in range(6)]
        best = exhaustive_residual(frame, S)
        pose = estimate_pose(frame)
        assert pose.valid == (best <= S.side_tolerance)
        assert pose.residual == pytest.approx(best)


def test_run_log_rows_are_on_disk_as_soon_as_written(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    log = RunLog(path)
    log.write("command", t_s=0.5, command=1, a1_deg=0, a2_deg=30, a3_deg=-30, sent=1)
    rows = list(csv.DictReader(path.open()))  # read before close: flushed per row
    assert tuple(rows[0].keys()) == LOG_COLUMNS
    assert rows[0]["kind"] == "command" and rows[0]["a2_deg"] == "30" and rows[0]["t_s"] == "0.5"
    log.close()


def test_run_log_never_truncates_an_existing_file(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    path.write_text("the first run's log\n")
    with pytest.raises(DataFileError, match="exists already"):
        RunLog(path)
    with pytest.raises(DataFileError, match="exists already"):
        RunLog(path, defer=True)  # refused when the name is checked, before any port is opened
    assert path.read_text() == "the first run's log\n"
    with pytest.raises(DataFileError, match="does not exist"):
        RunLog(tmp_path / "missing" / "run.csv", defer=True)
    deferred = RunLog(path, overwrite=True, defer=True)
    assert path.read_text() == "the first run's log\n"  # nothing happens before open()
    deferred.open()
    deferred.close()
    assert path.read_text().startswith("kind,wall_s")


def test_a_deferred_log_leaves_an_existing_file_alone_and_removes_the_one_it_created_unused(tmp_path: Path) -> None:
    old = tmp_path / "old.csv"
    old.write_text("the first run's log\n")
    RunLog(old, overwrite=True, defer=True).close()  # the ports could not be had: never opened
    assert old.read_text() == "the first run's log\n"
    new = tmp_path / "new.csv"
    log = RunLog(new, defer=True)
    assert new.exists() and new.stat().st_size == 0  # taken (and locked) before any port is opened
    log.close()
    assert not new.exists()


@pytest.mark.parametrize("name", ["missing/run.csv", "ro/run.csv"])
def test_a_log_that_cannot_be_created_is_refused_when_the_log_is_made(name: str, tmp_path: Path) -> None:
    with read_only_dir(tmp_path / "ro"):
        with pytest.raises(DataFileError, match="does not exist" if name.startswith("missing") else "cannot be created"):
            RunLog(tmp_path / name, defer=True)


def test_a_log_in_use_is_never_truncated_by_a_second_log_in_the_same_process(tmp_path: Path) -> None:
    # flock locks belong to an open file description: a second open conflicts even in one process
    path = tmp_path / "run.csv"
    first = RunLog(path)
    first.write("event", t_s=0.0, message="first")
    for overwrite in (True, False):
        with pytest.raises(DataFileError, match=r"run\.csv: (is in use by another run|exists already)"):
            RunLog(path, overwrite=overwrite, defer=True)
    first.write("event", t_s=1.0, message="second")
    first.close()
    assert [m for _, m in read_run_log(path).events] == ["first", "second"]
    RunLog(path, overwrite=True).close()  # released by close: replaced now
    assert len(read_run_log(path).events) == 0


def test_a_log_another_process_writes_is_refused_and_stays_whole(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    code = (
        "import sys\n"
        "from tripedal.hardware import RunLog\n"
        f"log = RunLog({str(path)!r})\n"
        "for i in range(200): log.write('sample', t_s=0.01 * i, x_m=0.3, y_m=0.2, xi_rad=0.0)\n"
        "print('ready', flush=True)\n"
        "sys.stdin.readline()\n"
        "for i in range(200, 400): log.write('sample', t_s=0.01 * i, x_m=0.3, y_m=0.2, xi_rad=0.0)\n"
        "log.close()\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdin is not None
        assert child.stdout.readline() == "ready\n"
        for defer in (True, False):
            with pytest.raises(DataFileError, match=r"run\.csv: is in use by another run"):
                RunLog(path, overwrite=True, defer=defer)
        child.stdin.write("go\n")
        child.stdin.flush()
        assert child.wait(timeout=30) == 0
    finally:
        child.kill()
    raw = path.read_bytes()
    assert b"\0" not in raw and len(read_run_log(path).samples) == 400


class FullDiskLog(RunLog):
    """A run log whose disk takes ``room`` more bytes, then refuses every write (ENOSPC)."""

    room = 0

    def _write_some(self, data: bytearray) -> int:
        if self.room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = super()._write_some(data[: self.room])
        self.room -= n
        return n


def _write_samples(log: RunLog, n: int, start: int = 0) -> None:
    for i in range(start, start + n):
        log.write("sample", t_s=0.01 * i, x_m=0.3, y_m=0.2, xi_rad=float(i))


def test_rows_the_disk_refused_are_written_once_it_has_room_again(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    log = FullDiskLog(path, defer=True)
    log.room = 1000
    _write_samples(log, 30)
    on_disk = path.read_bytes()
    assert len(on_disk) == 1000 and log.write_error is not None and "No space left" in log.write_error
    log.room = 10**9  # space freed: the next row writes the backlog first
    _write_samples(log, 1, start=30)
    log.close()
    assert log.write_error is None and log.rescued_to is None
    assert path.read_bytes().startswith(on_disk) and read_run_log(path).samples[:, 3].tolist() == list(range(31))


def test_a_log_the_disk_keeps_refusing_is_saved_whole_elsewhere(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    log = FullDiskLog(path)
    log.room = 1000
    _write_samples(log, 50)
    log.close()
    assert log.rescued_to is not None and log.rescued_to != path and log.rescued_to.name.startswith("run-rescued-")
    assert log.write_error is not None and str(log.rescued_to) in log.write_error
    assert path.read_bytes() == log.rescued_to.read_bytes()[:1000]  # what the disk took is the start of the whole log
    assert read_run_log(log.rescued_to).samples[:, 3].tolist() == list(range(50))


def test_a_follow_log_the_disk_refuses_is_an_error_and_leaves_no_copy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    # written from memory: the caller still has the run, so it is told, not left a rescued copy
    import tripedal as tp
    from tripedal.hardware import runlog

    result = tp.follow_path(tp.SimulatedPlant(camera_rate=10.0), tp.paths.rectangle(0.02, 0.02), tp.Controller.basic(), max_commands=2)
    monkeypatch.chdir(tmp_path)

    class RoomFor1000Bytes(FullDiskLog):
        room = 1000

    monkeypatch.setattr(runlog, "RunLog", RoomFor1000Bytes)
    with pytest.raises(DataFileError, match=r"run\.csv: cannot be written \(No space left on device\)"):
        result.write_csv(tmp_path / "run.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]  # the 1000 bytes the disk took, nothing elsewhere
    assert not [r for r in caplog.records if r.levelname == "WARNING"]  # no "rows are kept" promise


def test_a_log_removed_while_written_is_saved_whole_elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "out"
    folder.mkdir()
    log = RunLog(folder / "run.csv")
    _write_samples(log, 10)
    shutil.rmtree(folder)  # the folder goes; the rows keep going to the open file
    _write_samples(log, 10, start=10)
    log.close()
    assert log.rescued_to is not None and log.rescued_to.parent == tmp_path and "removed" in str(log.write_error)
    assert read_run_log(log.rescued_to).samples[:, 3].tolist() == list(range(20))


def test_a_log_named_relative_to_a_folder_left_meanwhile_stays_where_it_was_taken(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # the working directory changes during the run: the log is still whole, none is rescued
    (tmp_path / "run").mkdir()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "run")
    log = RunLog("run.csv")
    _write_samples(log, 5)
    monkeypatch.chdir(tmp_path / "elsewhere")
    _write_samples(log, 5, start=5)
    log.close()
    assert log.write_error is None and log.rescued_to is None
    assert read_run_log(tmp_path / "run" / "run.csv").samples[:, 3].tolist() == list(range(10))
    assert list((tmp_path / "elsewhere").iterdir()) == []
    monkeypatch.chdir(tmp_path / "run")
    unused = RunLog("new.csv", defer=True)
    monkeypatch.chdir(tmp_path / "elsewhere")
    unused.close()  # created, never opened: removed where it was made
    assert not (tmp_path / "run" / "new.csv").exists()


def test_a_fifo_or_device_is_never_taken_for_a_log(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    with pytest.raises(DataFileError, match="not a regular file"):
        RunLog(fifo, overwrite=True, defer=True)  # refused at once: opening it does not wait for a reader


def test_default_log_names_never_collide(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    logs = [RunLog() for _ in range(3)]  # the same second
    names = {log.path for log in logs}
    for log in logs:
        log.close()
    assert len(names) == 3 and all(n is not None and Path(tmp_path, n).exists() for n in names)


def test_importing_tripedal_reading_logs_and_estimating_poses_need_no_pyserial(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    with RunLog(log) as run:
        run.write("sample", t_s=0.1, x_m=0.3, y_m=0.2, xi_rad=0.0)
    code = (
        "import sys; sys.modules['serial'] = None; sys.modules['termios'] = None\n"  # any import of them fails
        "import tripedal, tripedal.hardware as h\n"
        f"assert len(h.read_run_log({str(log)!r}).samples) == 1\n"
        "assert h.estimate_pose([h.Block(2, 128, 100), h.Block(1, 104, 114), h.Block(1, 104, 86)]).valid\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    loaded = subprocess.run(
        [sys.executable, "-c", "import sys, tripedal; print(sorted(m for m in sys.modules if m.split('.')[0] in ('serial', 'termios')))"],
        check=True,
        capture_output=True,
        text=True,
    )
    assert loaded.stdout.strip() == "[]"


def test_read_run_log_names_the_file_when_it_cannot(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"nothing\.csv"):
        read_run_log(tmp_path / "nothing.csv")


def test_unopenable_port_names_the_port() -> None:
    from tripedal.hardware import MotorBoard

    with pytest.raises(HardwareError, match="/dev/does-not-exist"):
        MotorBoard("/dev/does-not-exist")
