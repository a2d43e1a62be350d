"""Per-zone calibration against the virtual robot (prints the README's table).

For the virtual robot's default robot (the paper's, mu 0.85) with its default drawn
imperfections, per seed: how far the six zones of Table II differ (each zone's true direction
of ``[alpha, 30, -30]`` rotated to its lead limb, or mirrored, relative to that limb, one
command from rest, as the boards run it), and the steering error (mean and worst absolute
difference between the direction asked and the direction one command from rest walks, for a
sweep every 5 deg, all six zones) with the shipped 2-cycle command map (what the hardware path
uses without a calibration), with one calibrated map (``calibrate``, 3 commands per alpha, one
per limb), with per-zone maps (``calibrate --zones all``, 1 and 3 commands per alpha per zone)
and with the true per-zone map (the zones' noise-free directions: what per-zone selection can
reach at best). Calibrations run over real pyserial at ``--speed``; the robot time is the
commands' own (2 cycles at 1 Hz, the host's gap and 8 rest frames 0.1 s apart each). Run:
``python benches/zone_calibration.py [--seeds 0 1 2 3 4 5] [--speed 25] [--mu MU]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from tripedal import Robot
from tripedal.angles import signed_deg
from tripedal.command import HOST_GAP_S
from tripedal.gait_map import GaitMap, default_command_map
from tripedal.hardware import HardwarePlant, HardwareSettings
from tripedal.hardware.calibrate import CalibrationSettings, calibrate
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings
from tripedal.hardware.motor import quantise_amplitudes
from tripedal.selection import select_amplitudes

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from true_directions import direction_deg, zone_theta_deg

ALPHAS = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
SWEEP = tuple(float(t) for t in range(0, 360, 5))
#: (label, zones, commands per alpha) of each calibration.
RUNS = (("one map, 3 per alpha", "shared", 3), ("per zone, 1 per alpha and zone", "all", 1), ("per zone, 3 per alpha and zone", "all", 3))


def true_zone_table(physics: SimulatorPhysics) -> np.ndarray:
    """Each zone's true direction [deg], shape (6, len(ALPHAS)), relative to its lead limb, negated in the even zones."""
    return np.array([[zone_theta_deg(physics, alpha, z) for alpha in ALPHAS] for z in range(1, 7)])


def steering_errors(physics: SimulatorPhysics, gait_map: GaitMap) -> tuple[float, float]:
    """Mean and worst absolute steering error [deg] over :data:`SWEEP`, one command from rest each."""
    errors = np.array([abs(signed_deg(direction_deg(physics, quantise_amplitudes(select_amplitudes(th, gait_map))) - th)) for th in SWEEP])
    return float(errors.mean()), float(errors.max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--speed", type=float, default=25.0)
    parser.add_argument("--mu", type=float, default=None, help="the robot's friction coefficient (default the paper's robot's, 0.85)")
    a = parser.parse_args()
    host = HardwareSettings(speed=a.speed, frame_gap=0.02, boot_timeout=2.0, ready_margin=5.0, pose_timeout=5.0)
    per_command_s = host.cycles_per_command / host.frequency + HOST_GAP_S + CalibrationSettings().rest_frames * host.sample_interval
    shipped = default_command_map(2)
    rows: dict[str, list[tuple[float, float]]] = {}
    commands: dict[str, list[int]] = {}
    spreads, limb_spreads = [], []
    started = time.perf_counter()
    for seed in a.seeds:
        physics = SimulatorPhysics(None if a.mu is None else Robot(mu=a.mu), seed=seed)
        table = true_zone_table(physics)
        spread, limbs = np.ptp(table, axis=0), np.ptp(table[0::2], axis=0)
        spreads.append(float(spread.max()))
        limb_spreads.append(float(limbs.max()))
        print(f"seed {seed}: zones differ by up to {spread.max():.1f} deg (limbs, positive zones only: {limbs.max():.1f} deg)", flush=True)
        results = {"shipped command map": steering_errors(physics, shipped)}
        for label, zones, k in RUNS:
            with (
                VirtualRobot(VirtualRobotSettings(speed=a.speed, seed=seed, start=(0.45, 0.2, 0.3)), physics) as vr,
                HardwarePlant(vr.motor_port, vr.camera_port, host) as plant,
            ):
                cal = calibrate(plant, CalibrationSettings(alphas_deg=ALPHAS, commands_per_alpha=k, zones=zones))
            if not cal.completed or cal.gait_map is None:
                raise SystemExit(f"seed {seed}, {label}: calibration did not complete: {cal.message}")
            results[label] = steering_errors(physics, cal.gait_map)
            commands.setdefault(label, []).append(cal.commands)
        results["true per-zone map"] = steering_errors(physics, _true_map(shipped, table))
        for label, value in results.items():
            rows.setdefault(label, []).append(value)
            print(f"  {label:32} mean {value[0]:5.1f} deg, worst {value[1]:5.1f} deg", flush=True)
    print()
    print(f"zones differ (worst alpha) by {np.min(spreads):.1f} to {np.max(spreads):.1f} deg, median {np.median(spreads):.1f}")
    print(f"limbs differ (positive zones) by {np.min(limb_spreads):.1f} to {np.max(limb_spreads):.1f} deg, median {np.median(limb_spreads):.1f}")
    print()
    print(f"| map | commands (robot time) | mean error [deg], median over seeds {a.seeds} | worst error [deg], median (max) |")
    print("|---|---|---|---|")
    for label, values in rows.items():
        v = np.array(values)
        n = commands.get(label)
        cost = f"{np.median(n):.0f} ({np.median(n) * per_command_s / 60:.1f} min)" if n else "-"
        print(f"| {label} | {cost} | {np.median(v[:, 0]):.1f} | {np.median(v[:, 1]):.1f} ({v[:, 1].max():.1f}) |")
    print(f"({time.perf_counter() - started:.0f} s at speed {a.speed:g})")


def _true_map(shipped: GaitMap, table: np.ndarray) -> GaitMap:
    """A single-mu map at :data:`ALPHAS` whose zones are ``table`` [deg], (6, n_alpha)."""
    n = len(ALPHAS)
    one = shipped.for_mu(0)
    return dataclasses.replace(
        one,
        alphas_deg=np.array(ALPHAS),
        theta_deg=table.mean(axis=0)[None, :],
        theta_avg_deg=table.mean(axis=0),
        cycle_theta_deg=np.zeros((1, n, 1)),
        step_length_m=np.zeros((1, n, 1)),
        heading_change_deg=np.zeros((1, n, 1)),
        nfev=np.zeros((1, n), dtype=np.int64),
        cycles_simulated=np.ones((1, n), dtype=np.int64),
        zone_theta_deg=table,
    )


if __name__ == "__main__":
    main()
