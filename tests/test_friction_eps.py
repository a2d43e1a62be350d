"""Small friction_eps: with the default options every method gives the converged answer or a
failing status that says why; the converged reference is BDF at tolerances tight enough to
resolve slip speeds far below eps (rtol 1e-11, atol 1e-15, steps down to 1e-16 s)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import tripedal as tp
from tripedal import cli

#: Relative accuracy of the end position asked of the defaults, against at least 1 mm (the gaits
#: here move 1-20 mm per cycle).
REL = 1e-4
FLOOR_M = 1e-3
EPS_DECADES = [10.0**-k for k in range(3, 13)]
CONVERGED = tp.SolverOptions(method="bdf", rtol=1e-11, atol=1e-15, min_step=1e-16)


def random_cases(seed: int, n: int) -> list[tuple[tp.Robot, tp.Gait]]:
    """Gaits with random amplitudes, phases, servo offsets, frequency and a second harmonic on
    one limb, on robots of random mu (seeded: the same cases on every machine)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        gait = tp.Gait(
            tuple(rng.uniform(-30, 30, 3)),
            frequency=float(rng.choice([0.5, 1.0, 2.0])),
            phases_deg=tuple(rng.uniform(0, 360, 3)),
            offsets_deg=tuple(rng.uniform(-5, 5, 3)),
            harmonics=((int(rng.integers(1, 4)), 2, float(rng.uniform(-8, 8)), float(rng.uniform(0, 360))),),
        )
        cases.append((tp.Robot(mu=float(rng.uniform(0.3, 0.9))), gait))
    return cases


def end_position(robot: tp.Robot, gait: tp.Gait, t_end: float, **kwargs: object) -> tp.Trajectory:
    return tp.simulate(robot, gait, t_end, t_eval=[t_end], **kwargs)  # type: ignore[arg-type]


def assert_converged_or_failed(traj: tp.Trajectory, reference: np.ndarray, what: str) -> None:
    if traj.status < 0:
        assert traj.message, what
        return
    error = float(np.hypot(*(traj.position[-1] - reference)))
    assert error <= REL * max(float(np.hypot(*reference)), FLOOR_M), f"{what}: end position off by {error:.3e} m ({traj.message})"


@pytest.mark.parametrize("case", range(3))
def test_every_method_converges_or_says_why_at_every_eps_decade(case: int) -> None:
    base_robot, gait = random_cases(2024, 3)[case]
    for eps in EPS_DECADES:
        robot = base_robot.replace(friction_eps=eps)
        # Rodas5P is correct at the smallest eps but takes ~1e6 steps per cycle there: a
        # quarter cycle keeps the test short.
        for method, t_end in (("auto", gait.period), ("bdf", gait.period), ("rodas5p", gait.period if eps >= 1e-9 else gait.period / 4)):
            reference = end_position(robot, gait, t_end, options=CONVERGED)
            assert reference.status == 0, reference.message
            traj = end_position(robot, gait, t_end, method=method)
            assert_converged_or_failed(traj, reference.position[-1], f"eps {eps:g}, {method}")
            if eps <= 1e-9:
                # The velocity tolerance tied to eps resolves every case down to 1e-12 m/s.
                assert traj.status == 0, f"eps {eps:g}, {method}: {traj.message}"


@pytest.mark.parametrize("case", range(3))
def test_rk45_converges_where_explicit_steps_suffice_and_refuses_at_once_where_not(case: int) -> None:
    base_robot, gait = random_cases(2024, 3)[case]
    # (1e-5 .. 1e-7 it runs, correctly, for seconds to minutes: left to the benches.)
    for eps in (1e-3, 1e-4, 1e-8, 1e-10, 1e-12):
        robot = base_robot.replace(friction_eps=eps)
        traj = end_position(robot, gait, gait.period, method="rk45")
        reference = end_position(robot, gait, gait.period, options=CONVERGED)
        assert_converged_or_failed(traj, reference.position[-1], f"eps {eps:g}, rk45")
        if eps <= 1e-8:
            assert traj.status == -2 and traj.naccept + traj.nreject == 0
            assert "rk45 is explicit" in traj.message and "bdf" in traj.message


def test_the_cli_at_eps_1e_10_prints_the_converged_position(capsys: pytest.CaptureFixture[str]) -> None:
    # Returned status 0 with x = 388.57 cm, the robot at 3.5 m/s.
    assert cli.main(["simulate", "--eps", "1e-10", "--cycles", "3"]) == 0
    out = capsys.readouterr().out
    match = re.search(r"final pose: x = (\S+) cm", out)
    assert match, out
    reference = end_position(tp.Robot(friction_eps=1e-10), tp.Gait((0, 30, -30)), 3.0, options=CONVERGED)
    assert float(match.group(1)) / 100 == pytest.approx(reference.position[-1, 0], rel=REL)
    assert reference.position[-1, 0] == pytest.approx(0.03434, abs=1e-5)


def test_a_friction_law_too_fast_for_the_time_resolution_fails_and_says_so() -> None:
    # At eps 1e-15 the defaults returned status 0 with the robot 21.7 m away.
    traj = end_position(tp.Robot(friction_eps=1e-15), tp.Gait((0, 30, -30)), 3.0)
    assert traj.status == -1 and not traj.success
    assert "friction_eps = 1e-15" in traj.message
    with pytest.raises(tp.IntegrationError, match="friction_eps"):
        traj.raise_for_status()
