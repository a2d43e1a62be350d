"""Per-zone gait maps: the map file's optional per-zone table, selection through a zone's own
curve, and ``calibrate --zones all`` against the virtual robot (each zone's measured curve
agrees with where that zone truly goes, which differs from zone to zone)."""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

import tripedal as tp
from tripedal import cli
from tripedal.exceptions import DataFileError, InvalidParameterError
from tripedal.gait_map import GaitMap, default_command_map, default_gait_map
from tripedal.gaits import alpha_limb_for, zone_for
from tripedal.hardware import HardwarePlant, HardwareSettings
from tripedal.hardware.calibrate import CalibrationSettings, calibrate
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings
from tripedal.selection import map_selector
from true_directions import zone_theta_deg
from virtual_boards import board_args

posix = pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX ptys")

SPEED = 50.0
HOST = HardwareSettings(speed=SPEED, frame_gap=0.02, boot_timeout=2.0, ready_margin=5.0, pose_timeout=5.0)
EVERY_DEGREE = np.arange(0.0, 360.0, 1.0) + 0.5


def zoned(gm: GaitMap, shifts_deg: list[float]) -> GaitMap:
    """``gm`` with a per-zone table: M_avg shifted by ``shifts_deg[z - 1]`` [deg] in zone z."""
    return dataclasses.replace(gm, zone_theta_deg=gm.theta_avg_deg[None, :] + np.array(shifts_deg)[:, None])


def test_a_map_with_zones_round_trips_and_one_without_writes_no_table(tmp_path: Path) -> None:
    gm = zoned(default_command_map(2), [0.0, 3.0, -2.0, 5.0, 1.0, -4.0])
    back = GaitMap.load(gm.save(tmp_path / "zones.npz"))
    assert back.equals(gm) and back.zone_theta_deg is not None and gm.zone_theta_deg is not None
    assert np.array_equal(back.zone_theta_deg, gm.zone_theta_deg)
    assert not back.equals(default_command_map(2))
    # a map without a table writes the file it wrote before there were tables: no array, no setting
    plain = default_gait_map().save(tmp_path / "plain.npz")
    with np.load(plain) as npz:
        assert "zone_theta_deg" not in npz.files and "zone_theta_deg" not in json.loads(str(npz["__meta__"]))
    loaded = GaitMap.load(plain)
    assert loaded.zone_theta_deg is None and loaded.equals(default_gait_map())


def test_the_shipped_maps_have_no_zones_and_select_as_a_table_of_equal_zones_does() -> None:
    for gm in (default_gait_map(), default_command_map(1), default_command_map(2)):
        assert gm.zone_theta_deg is None and gm.for_zone(3) is gm
        same = zoned(gm, [0.0] * 6)
        for theta in EVERY_DEGREE:
            np.testing.assert_allclose(tp.select_amplitudes(theta, same), tp.select_amplitudes(theta, gm), rtol=0.0, atol=1e-9)


def test_selection_inverts_each_zones_own_curve() -> None:
    gm = default_command_map(2)
    shifts = [0.0, 6.0, -6.0, 10.0, 3.0, -8.0]
    zm = zoned(gm, shifts)
    chosen: dict[float, set[int]] = {}
    for theta in (20.0, 100.0, 140.0, 220.0, 260.0, 340.0):  # offset 20 deg (or -20) in zones 1..6
        zone = zone_for(theta)
        _, offset = alpha_limb_for(theta)
        a = tp.select_amplitudes(theta, zm)
        alpha = abs(a[(zone // 2) % 3])  # the alpha-limb's amplitude
        # the zone's own curve at that alpha is the asked offset, i.e. the shared one shifted
        assert zm.for_zone(zone).theta_for(alpha) == pytest.approx(abs(offset), abs=1e-9)
        assert gm.theta_for(alpha) == pytest.approx(abs(offset) - shifts[zone - 1], abs=1e-9)
        chosen.setdefault(round(alpha, 6), set()).add(zone)
    assert len(chosen) == 6  # six zones, six different alphas for the same offset
    # the controllers' selector (run --map) selects through the zones too
    select = map_selector(zm, tolerance_deg=10.0)
    assert all(select(theta) == tp.select_amplitudes(theta, zm) for theta in EVERY_DEGREE)


def test_a_zone_that_falls_short_of_its_edge_or_starts_beyond_it_saturates_at_its_nearest_direction() -> None:
    gm = default_command_map(2)
    curve = np.interp(gm.alphas_deg, [0.0, 15.0, 30.0], [-20.0, 50.0, 40.0])  # rises to 50 deg, then falls
    table = np.tile(gm.theta_avg_deg, (6, 1))
    table[0] = curve
    zm = dataclasses.replace(gm, zone_theta_deg=table)
    assert zm.zone_alpha_for(1, 55.0) == 15.0  # beyond the top: the alpha of the top
    assert zm.zone_alpha_for(1, 45.0) == pytest.approx(15.0 * 65.0 / 70.0)  # the first crossing, on the rising part
    assert zm.zone_alpha_for(1, 0.0) == pytest.approx(15.0 * 20.0 / 70.0)
    for offset in (0.0, 17.0, 42.0, 59.0):  # a rising zone inverts as alpha_for does
        assert zm.zone_alpha_for(2, offset) == pytest.approx(float(gm.alpha_for(offset, clip=True)), abs=1e-9)
    with pytest.raises(InvalidParameterError) as e:
        zm.zone_alpha_for(7, 10.0)
    assert e.value.name == "zone"


@pytest.mark.parametrize(
    ("table", "words"),
    [(np.zeros((3, 31)), "zone_theta_deg has shape (3, 31)"), (np.full((6, 31), np.nan), "zone_theta_deg holds NaN")],
)
def test_a_malformed_zone_table_is_refused_by_name(table: np.ndarray, words: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.npz"
    gm = default_gait_map()
    arrays = {f.name: getattr(gm, f.name) for f in dataclasses.fields(gm) if isinstance(getattr(gm, f.name), np.ndarray)}
    with np.load(gm.save(tmp_path / "good.npz")) as npz:
        meta = npz["__meta__"]
    np.savez(path, __meta__=meta, zone_theta_deg=table, **arrays)
    with pytest.raises(DataFileError, match=words.replace("(", r"\(").replace(")", r"\)")):
        GaitMap.load(path)


def test_a_zone_table_written_as_a_setting_is_refused_by_name(tmp_path: Path) -> None:
    gm = default_gait_map()
    arrays = {f.name: getattr(gm, f.name) for f in dataclasses.fields(gm) if isinstance(getattr(gm, f.name), np.ndarray)}
    with np.load(gm.save(tmp_path / "good.npz")) as npz:
        meta = json.loads(str(npz["__meta__"]))
    meta["zone_theta_deg"] = np.tile(gm.theta_avg_deg, (6, 1)).tolist()
    path = tmp_path / "bad.npz"
    np.savez(path, __meta__=np.array(json.dumps(meta)), **arrays)
    with pytest.raises(DataFileError, match="zone_theta_deg is a setting"):
        GaitMap.load(path)


def test_calibration_settings_refuse_unknown_zones_by_name() -> None:
    for bad in ("some", "", 6, None):
        with pytest.raises(InvalidParameterError) as e:
            CalibrationSettings(zones=bad)  # type: ignore[arg-type]
        assert e.value.name == "zones"


@posix
def test_calibrating_every_zone_measures_each_zones_own_curve() -> None:
    physics = SimulatorPhysics(seed=2)  # the default robot and drawn imperfections: zones up to 87 deg apart
    alphas = (0.0, 15.0, 30.0)
    with (
        VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=2, start=(0.45, 0.2, 0.3)), physics) as vr,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST) as plant,
    ):
        cal = calibrate(plant, CalibrationSettings(alphas_deg=alphas, commands_per_alpha=1, zones="all"))
    assert vr.error is None and cal.completed, cal.message
    assert cal.gait_map is not None and cal.zones is not None and cal.gait_map.zone_theta_deg is not None
    assert all(sorted(row) == [1, 2, 3, 4, 5, 6] for row in cal.zones.tolist())
    true = np.array([[zone_theta_deg(physics, a, z) for a in alphas] for z in range(1, 7)])
    assert np.ptp(true, axis=0).max() > 30.0  # the zones differ: one shared map cannot fit them
    # one command per alpha and zone: a step of 1.5 to 3.5 cm seen through 0.5 px noise is good to about 2 deg
    error = np.abs(cal.gait_map.zone_theta_deg - true)
    assert error.max() < 7.0 and error.mean() < 3.0, error.round(1)
    mean = np.degrees(np.angle(np.exp(1j * np.radians(true)).mean(axis=0)))
    np.testing.assert_allclose(cal.gait_map.theta_avg_deg, mean, rtol=0.0, atol=3.0)


@posix
def test_calibrate_zones_all_writes_a_per_zone_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "zones.npz"
    with VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=5, start=(0.45, 0.2, 0.0))) as vr:
        rc = cli.main(["calibrate", *board_args(vr, SPEED), "--zones", "all", "--alphas", "0,30", "--commands-per-alpha", "1", "--out", str(out)])
        assert rc == 0, capsys.readouterr().err
    assert "theta per zone [deg]" in capsys.readouterr().out
    gm = GaitMap.load(out)
    assert gm.zone_theta_deg is not None and gm.zone_theta_deg.shape == (6, 2) and gm.cycle_theta_deg.shape == (1, 2, 6)


@posix
@pytest.mark.parametrize("bad", ["some", "ALL", "1"])
def test_calibrate_refuses_a_bad_zones_value_by_name_before_a_port_is_opened(bad: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with VirtualRobot(VirtualRobotSettings(speed=SPEED)) as vr:
        rc = cli.main(["calibrate", *board_args(vr, SPEED), "--zones", bad, "--out", str(tmp_path / "m.npz")])
        time.sleep(0.05)  # a board sees an open within milliseconds
        assert rc == 2 and vr.boots == 0
    assert "--zones" in capsys.readouterr().err
