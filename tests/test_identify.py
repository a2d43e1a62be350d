"""Fitting imperfections by least squares with the sensitivities' Jacobian: commands of a robot
with known mu, servo gains and offsets and a constant force (the data simulated with them and
camera noise added, no one tuning to them) give those back within the stated intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tripedal as tp
from tripedal.identify import CommandRecord, fit_commands

pytest.importorskip("scipy")

GAITS = [(0, 30, -30), (30, -30, 0), (-30, 0, 30), (20, 30, -30), (30, 30, 30), (10, -30, 30), (0, -30, 30), (-30, 30, 0)]
#: Camera noise [m] on x, y and on the heading times the reach.
NOISE_M = 2e-4


def commands(seed: int) -> tuple[list[CommandRecord], np.ndarray]:
    """Eight commands of two cycles from random poses, and the true parameters (mu, gains,
    offsets [rad], force [N])."""
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.4, 0.85)
    gains, offsets, force = rng.normal(0, 0.05, 3), np.radians(rng.normal(0, 1.5, 3)), rng.normal(0, 0.004, 2)
    robot = tp.Robot(mu=mu, friction_eps=1e-4)
    out = []
    for amplitudes in GAITS:
        gait = tp.Gait(amplitudes)
        true_gait = gait.replace(
            amplitudes_deg=tuple(a * (1 + g) for a, g in zip(gait.amplitudes_deg, gains)), offsets_deg=tuple(math.degrees(o) for o in offsets)
        )
        start = (rng.normal(0, 0.05), rng.normal(0, 0.05), rng.uniform(-math.pi, math.pi))
        end = tp.simulate(robot, true_gait, 2.0, t_eval=[2.0], state0=(start[0], start[1], 0, 0, start[2], 0), external_force_N=tuple(force)).state[
            -1
        ]
        noise = rng.normal(0, NOISE_M, 3)
        out.append(CommandRecord(start, gait, 2.0, (end[0] + noise[0], end[1] + noise[1], end[4] + noise[2] / 0.125)))
    return out, np.array([mu, *gains, *offsets, *force])


def test_the_fit_recovers_mu_gains_offsets_and_force_within_its_intervals() -> None:
    cmds, truth = commands(3)
    fit = fit_commands(cmds, robot=tp.Robot(friction_eps=1e-4))
    assert fit.names == ("mu", "gain_0", "gain_1", "gain_2", "offset_0", "offset_1", "offset_2", "force_x", "force_y")
    z = (fit.values - truth) / fit.sigma
    assert np.all(np.abs(z) < 4.0), z
    # The fitted model explains the commands to about the camera's noise.
    assert fit.rms_after_m < 2.0 * NOISE_M < fit.rms_before_m
    assert "mu" in fit.table()


def test_a_fit_of_the_force_alone_finds_a_pushing_force() -> None:
    cmds, truth = commands(5)
    exact = tp.Robot(mu=truth[0], friction_eps=1e-4)
    # Gains and offsets known (zero here by construction of a new set): only the force is left.
    cmds_known = [
        CommandRecord(
            c.start_pose,
            c.gait.replace(
                amplitudes_deg=tuple(a * (1 + g) for a, g in zip(c.gait.amplitudes_deg, truth[1:4])),
                offsets_deg=tuple(math.degrees(o) for o in truth[4:7]),
            ),
            c.duration_s,
            c.end_pose,
        )
        for c in cmds
    ]
    fit = fit_commands(cmds_known, robot=exact, fit=["force"])
    assert fit.names == ("force_x", "force_y")
    assert np.all(np.abs(fit.values - truth[7:]) < 4.0 * fit.sigma), (fit.values, truth[7:], fit.sigma)


@pytest.mark.parametrize("bad", [[], ["wind"], "mu"])
def test_bad_fit_groups_are_named(bad: object) -> None:
    cmds, _ = commands(0)
    with pytest.raises(tp.InvalidParameterError) as e:
        fit_commands(cmds[:2], fit=bad)  # type: ignore[arg-type]
    assert e.value.name == "fit"
