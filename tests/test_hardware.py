"""Unit tests of tripedal.hardware that need no board: command encoding, tolerant line reading,
the marker pose estimator, settings validation and the run log."""

from __future__ import annotations

import csv
import math

import pytest
import serial

from tripedal import InvalidParameterError
from tripedal.hardware import (
    LOG_COLUMNS,
    Block,
    HardwareError,
    HardwareSettings,
    RunLog,
    _LineReader,
    encode_command,
    estimate_pose,
    quantise_amplitudes,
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
    [{"limit_deg": 60}, {"speed": 0}, {"frame_gap": float("nan")}, {"reboot_fraction": 1.0}, {"marker_signature": 2}, {"cycles_per_command": 0}],
)
def test_settings_reject_values_that_break_the_protocol(change: dict) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(change))):
        HardwareSettings(**change)


def test_line_reader_skips_and_counts_cr_blank_and_partial_lines() -> None:
    port = serial.serial_for_url("loop://", timeout=0)
    reader = _LineReader("test", "loop://", port)
    port.write(b"12\r\n\r\n ab\rc \n\r\r\n7\r\n34")
    reader.pump()
    lines = []
    while (line := reader.pop()) is not None:
        lines.append(line)
    assert lines == ["12", "abc", "7"]
    c = reader.counters
    assert (c.lines, c.blank, c.stray_cr) == (5, 2, 2)
    reader.end_partial()  # "34" never got its line end
    assert c.partial == 1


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


def test_run_log_rows_are_on_disk_as_soon_as_written(tmp_path) -> None:
    path = tmp_path / "run.csv"
    log = RunLog(path)
    log.write("command", t_s=0.5, command=1, a1_deg=0, a2_deg=30, a3_deg=-30)
    rows = list(csv.DictReader(path.open()))  # read before close: flushed per row
    assert tuple(rows[0].keys()) == LOG_COLUMNS
    assert rows[0]["kind"] == "command" and rows[0]["a2_deg"] == "30" and rows[0]["t_s"] == "0.5"
    log.close()


def test_unopenable_port_names_the_port() -> None:
    from tripedal.hardware import MotorBoard

    with pytest.raises(HardwareError, match="/dev/does-not-exist"):
        MotorBoard("/dev/does-not-exist")
