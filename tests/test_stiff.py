"""The stiff-aware integrator: rodas5p against rk45 and an independent SciPy reference,
the "auto" choice, counters, statuses, option validation and the CLI flag."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tripedal as tp
from tripedal.cli import main

sys.path.insert(0, str(Path(__file__).parent))
from reference_model import make_rhs

TIGHT: dict[str, Any] = dict(rtol=1e-8, atol=1e-10)


def run(method: str, eps: float = 1e-4, cycles: int = 2, amplitudes=(10.0, 30.0, -30.0), **kw) -> tp.Trajectory:
    robot = tp.Robot(friction_eps=eps, **kw)
    options = tp.SolverOptions(method=method, **TIGHT)
    return tp.simulate(robot, tp.Gait(amplitudes), float(cycles), t_eval=np.arange(cycles + 1.0), options=options).raise_for_status()


def translation_angle_deg(traj: tp.Trajectory, first: int, last: int) -> float:
    """Mean over cycles first..last (1-based) of the displacement angle relative to the heading at
    the cycle's start [deg] (the gait map's definition); ``traj`` sampled at cycle boundaries."""
    angles = []
    for k in range(first, last + 1):
        d = traj.state[k, :2] - traj.state[k - 1, :2]
        rel = np.arctan2(d[1], d[0]) - traj.state[k - 1, 4]
        angles.append(np.angle(np.exp(1j * rel)))
    return float(np.degrees(np.mean(angles)))


@pytest.fixture(scope="module")
def scipy_reference() -> np.ndarray:
    """Two cycles of gait (10, 30, -30) at eps 1e-4 by SciPy's LSODA on a pure-Python model."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(make_rhs((10.0, 30.0, -30.0), eps=1e-4), (0.0, 2.0), np.zeros(6), method="LSODA", rtol=1e-11, atol=1e-13, t_eval=[0.0, 1.0, 2.0])
    assert sol.success, sol.message
    states: np.ndarray = sol.y.T
    return states


def test_rodas5p_and_rk45_agree_with_each_other_and_scipy(scipy_reference: np.ndarray) -> None:
    rodas, rk45 = run("rodas5p"), run("rk45")
    for traj in (rodas, rk45):
        gap = np.abs(traj.state[:, :2] - scipy_reference[:, :2]).max()
        assert gap < 1e-6, f"position differs from SciPy by {gap:.2e} m"
    assert np.abs(rodas.state[:, :2] - rk45.state[:, :2]).max() < 1e-6
    # The robot actually moved: the comparison is not between zeros.
    assert np.hypot(*rodas.state[-1, :2]) > 0.01


def test_rodas5p_is_far_cheaper_than_rk45_when_stiff() -> None:
    rodas, rk45 = run("rodas5p"), run("rk45")
    assert rodas.nfev + 5 * rodas.njev < rk45.nfev / 5, (rodas.nfev, rodas.njev, rk45.nfev)


def test_rodas5p_work_grows_less_than_twofold_from_eps_1e4_to_1e6() -> None:
    coarse, fine = run("rodas5p", eps=1e-4), run("rodas5p", eps=1e-6)
    assert fine.naccept + fine.nreject < 2 * (coarse.naccept + coarse.nreject)


def test_counters_reflect_the_method() -> None:
    rodas, rk45 = run("rodas5p", cycles=1), run("rk45", cycles=1)
    assert rk45.njev == 0 and rk45.nlu == 0
    assert rodas.njev == rodas.naccept + 1
    assert rodas.nlu == rodas.naccept + rodas.nreject
    assert rodas.nfev == 1 + 7 * (rodas.naccept + rodas.nreject)


def test_auto_picks_the_method_by_the_stiffness_of_the_friction_law() -> None:
    # eps = 0.2 m/s: friction is nearly viscous and slow, nothing to gain from an implicit method.
    soft = run("auto", eps=0.2, cycles=1)
    assert soft.njev == 0 and "switched" not in soft.message and "throughout" not in soft.message
    # eps = 1e-3 m/s: mu g / eps = 8e3 1/s, starts explicit; Hairer's test finds it stiff.
    middle = run("auto", eps=1e-3, cycles=1)
    assert middle.njev > 0 and "switched from rk45 to bdf" in middle.message
    # eps = 1e-5 m/s: an explicit method would be held at its stability limit throughout.
    stiff = run("auto", eps=1e-5, cycles=1)
    assert stiff.njev > 0 and "bdf throughout" in stiff.message
    # Auto's answer is the same trajectory as the implicit methods', to their tolerance.
    assert np.abs(stiff.state[:, :2] - run("rodas5p", eps=1e-5, cycles=1).state[:, :2]).max() < 1e-7


def test_default_method_is_auto() -> None:
    assert tp.SolverOptions().method == "auto"
    assert tp.simulate(tp.Robot(), tp.Gait((0.0, 30.0, -30.0)), 0.5).njev > 0


def test_gait_map_angles_agree_between_methods() -> None:
    for alpha in (0.0, 20.0):
        a = translation_angle_deg(run("rodas5p", cycles=4, amplitudes=(alpha, 30.0, -30.0)), 3, 4)
        b = translation_angle_deg(run("rk45", cycles=4, amplitudes=(alpha, 30.0, -30.0)), 3, 4)
        assert abs(a - b) < 0.05, (alpha, a, b)


def test_rodas5p_reports_max_steps_with_partial_trajectory() -> None:
    options = tp.SolverOptions(method="rodas5p", max_steps=50)
    traj = tp.simulate(tp.Robot(), tp.Gait((10.0, 30.0, -30.0)), 5.0, options=options)
    assert traj.status == -2 and "max_steps" in traj.message
    assert 0.0 < traj.t_final < 5.0 and len(traj.t) > 1
    with pytest.raises(tp.IntegrationError):
        traj.raise_for_status()


@pytest.mark.parametrize("bad", ["lsoda", "", "RK 45", 3])
def test_bad_method_is_rejected_naming_the_choices(bad: object) -> None:
    with pytest.raises(tp.InvalidParameterError, match=r"method.*rodas5p"):
        tp.SolverOptions(method=bad)  # type: ignore[arg-type]


def test_cli_method_flag(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--cycles", "1", "--samples-per-cycle", "4", "--method", "rodas5p"]) == 0
    out = capsys.readouterr().out
    assert "method rodas5p" in out and "njev" in out
    with pytest.raises(SystemExit):
        main(["simulate", "--method", "lsoda"])


def test_bdf_agrees_with_rodas5p_and_rk45() -> None:
    # eps 1e-4, where the explicit method is still affordable: three methods, one trajectory.
    bdf, rodas, rk45 = (run(m, eps=1e-4, cycles=3) for m in ("bdf", "rodas5p", "rk45"))
    assert np.abs(bdf.state[:, :2] - rodas.state[:, :2]).max() < 1e-7
    assert np.abs(bdf.state[:, :2] - rk45.state[:, :2]).max() < 1e-7


def test_bdf_reuses_jacobians_and_factorisations() -> None:
    bdf = run("bdf", eps=1e-6, cycles=2)
    attempts = bdf.naccept + bdf.nreject
    assert bdf.njev * 5 < bdf.naccept and bdf.nlu * 2 < attempts, (bdf.njev, bdf.nlu, attempts)
    # A few Newton iterations per step where Rodas5P spends seven stages.
    assert bdf.nfev < 4 * attempts


def test_bdf_cost_hardly_grows_as_friction_approaches_coulomb() -> None:
    coarse, fine = run("bdf", eps=1e-4), run("bdf", eps=1e-7)
    assert fine.nfev < 1.5 * coarse.nfev, (coarse.nfev, fine.nfev)


@settings(max_examples=6, deadline=None)
@given(
    st.tuples(st.floats(-30.0, 30.0), st.floats(-30.0, 30.0), st.floats(-30.0, 30.0)),
    st.tuples(st.floats(0.0, 360.0), st.floats(0.0, 360.0), st.floats(0.0, 360.0)),
)
@pytest.mark.filterwarnings("ignore::tripedal.TripedalWarning")  # any amplitudes, radian-like ones too
def test_default_physics_is_within_5e_5_m_of_the_coulomb_limit(amplitudes, phases) -> None:
    # eps 1e-8 m/s stands in for the limit: the error shrinks about 6x per decade of eps, so it
    # is 1/40 of the default's.
    t_eval = np.linspace(0.0, 3.0, 31)
    options = tp.SolverOptions(method="bdf", rtol=1e-9, atol=1e-12)
    gait = tp.Gait(amplitudes, phases_deg=phases)
    default = tp.simulate(tp.Robot(), gait, 3.0, t_eval=t_eval, options=options)
    limit = tp.simulate(tp.Robot(friction_eps=1e-8), gait, 3.0, t_eval=t_eval, options=options)
    if default.status == 0 and limit.status == 0:  # some random gaits tip the robot
        assert np.hypot(*(default.state[:, :2] - limit.state[:, :2]).T).max() < 5e-5
