"""The simulate API: bounded every-step output of batches, solve_ivp's statuses, method names in
any case and the ``method=`` shortcut, and the gait's limb angles in every trajectory (checked
against the gait's definition written out here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tripedal as tp
from tripedal import _core, cli
from tripedal.cli.options import options_from_args
from tripedal.model import EVERY_STEP_CYCLES

GAIT = tp.Gait((0, 30, -30))


# --- every-step output of a batch -----------------------------------------------------------


def test_a_batch_whose_every_step_output_would_not_fit_is_refused_before_work_starts() -> None:
    # Aborted the process (a Rust allocation failure) after minutes of work.
    with pytest.raises(tp.InvalidParameterError, match=r"3000 runs span 3e\+06 cycles") as e:
        tp.simulate_batch(tp.Robot(), [GAIT] * 3000, 1000.0)
    assert e.value.name == "t_end"
    # The single run's bound is the same budget.
    with pytest.raises(tp.InvalidParameterError, match="is 1001 cycles") as e:
        tp.simulate(tp.Robot(), GAIT, EVERY_STEP_CYCLES + 1.0)
    assert e.value.name == "t_end"
    half = EVERY_STEP_CYCLES / 2 + 1
    with pytest.raises(tp.InvalidParameterError, match="2 runs span"):
        tp.simulate_batch(tp.Robot(), [GAIT, GAIT], half)
    runs = tp.simulate_batch(tp.Robot(), [GAIT] * 3, 2.0)
    assert [r.status for r in runs] == [0, 0, 0] and all(len(r.t) > 100 for r in runs)


def test_the_rows_a_call_may_output_are_bounded_in_the_core() -> None:
    assert isinstance(_core.OUTPUT_ROW_BUDGET, int)
    # Rows of 22 floats: the budget is that of the facade's arrays.
    assert _core.OUTPUT_ROW_BUDGET * 22 * 8 < 600e6


# --- statuses -------------------------------------------------------------------------------


def test_a_terminal_event_ends_with_status_1_and_counts_as_success() -> None:
    traj = tp.simulate(tp.Robot(), GAIT, 3.0, t_eval=np.linspace(0, 3, 31), events=tp.AtTime(1.5))
    assert traj.status == 1 and traj.success and traj.t_event == pytest.approx(1.5, abs=1e-12)
    assert traj.raise_for_status() is traj
    plain = tp.simulate(tp.Robot(), GAIT, 3.0, t_eval=[3.0])
    assert plain.status == 0 and plain.success


def test_a_steady_state_stop_is_status_0() -> None:
    # The run stands for all of t_end (later cycles repeat the last): a success like reaching it.
    traj = tp.simulate_batch(tp.Robot(), GAIT, 20.0, t_eval=np.arange(21.0), steady_state=tp.SteadyState())[0]
    assert traj.steady_cycles is not None and traj.steady_cycles < 20
    assert traj.status == 0 and traj.success


def test_failures_stay_negative_and_raise() -> None:
    traj = tp.simulate(tp.Robot(), GAIT, 3.0, t_eval=[3.0], options=tp.SolverOptions(max_steps=10))
    assert traj.status == -2 and not traj.success
    with pytest.raises(tp.IntegrationError, match="status -2"):
        traj.raise_for_status()


# --- method names ---------------------------------------------------------------------------


@pytest.mark.parametrize(("given", "stored"), [("RK45", "rk45"), ("BDF", "bdf"), ("Rodas5P", "rodas5p"), ("Auto", "auto"), ("bdf", "bdf")])
def test_method_names_are_accepted_in_any_case_and_stored_in_lower_case(given: str, stored: str) -> None:
    assert tp.SolverOptions(method=given).method == stored
    assert tp.SolverOptions(method=given) == tp.SolverOptions(method=stored)
    assert options_from_args(cli.build_parser().parse_args(["simulate", "--method", given])).method == stored


@pytest.mark.parametrize("bad", ["LSODA", "", "bdf ", 5, None])
def test_unknown_methods_are_refused_naming_the_method(bad: object) -> None:
    with pytest.raises(tp.InvalidParameterError) as e:
        tp.SolverOptions(method=bad)  # type: ignore[arg-type]
    assert e.value.name == "method"


def test_method_is_a_shortcut_for_options_and_must_agree_with_them() -> None:
    robot = tp.Robot(friction_eps=1e-4)
    short = tp.simulate(robot, GAIT, 1.0, t_eval=[1.0], method="Rodas5P")
    long = tp.simulate(robot, GAIT, 1.0, t_eval=[1.0], options=tp.SolverOptions(method="rodas5p"))
    np.testing.assert_array_equal(short.state, long.state)
    assert short.njev > 0 and short.source is not None and short.source["options"].method == "rodas5p"
    same = tp.simulate(robot, GAIT, 1.0, t_eval=[1.0], method="BDF", options=tp.SolverOptions(method="bdf", rtol=1e-8))
    assert same.source is not None and same.source["options"] == tp.SolverOptions(method="bdf", rtol=1e-8)
    with pytest.raises(tp.InvalidParameterError, match=r"conflicts with options\.method") as e:
        tp.simulate(robot, GAIT, 1.0, method="rk45", options=tp.SolverOptions(method="bdf"))
    assert e.value.name == "method"
    runs = tp.simulate_batch(robot, [GAIT, GAIT], 1.0, t_eval=[1.0], method="rk45")
    assert all(r.njev == 0 and r.success for r in runs)
    with pytest.raises(tp.InvalidParameterError) as e:
        tp.simulate_batch(robot, GAIT, 1.0, method="ode45")
    assert e.value.name == "method"


# --- limb angles ----------------------------------------------------------------------------

HARMONIC_GAIT = tp.Gait(
    (10, 30, -25), frequency=1.5, phases_deg=(0, 120, 200), offsets_deg=(2, -3, 0), harmonics=((2, 3, 8.0, 30.0), (3, 2, -5.0, 0.0))
)


def gait_angles(gait: tp.Gait, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi_i = offset_i + a_i sin(w t + psi_i) + sum a_h sin(k w t + psi_h) and its rate, from the
    gait's definition."""
    w = 2 * math.pi * gait.frequency
    phi = np.empty((len(t), 3))
    rate = np.empty((len(t), 3))
    for i in range(3):
        a, psi = math.radians(gait.amplitudes_deg[i]), math.radians(gait.phases_deg[i])
        phi[:, i] = math.radians(gait.offsets_deg[i]) + a * np.sin(w * t + psi)
        rate[:, i] = a * w * np.cos(w * t + psi)
    for limb, k, a_deg, ph_deg in gait.harmonics:
        a, ph = math.radians(a_deg), math.radians(ph_deg)
        phi[:, limb - 1] += a * np.sin(k * w * t + ph)
        rate[:, limb - 1] += a * k * w * np.cos(k * w * t + ph)
    return phi, rate


@pytest.mark.parametrize("t_eval", [np.linspace(0.5, 2.5, 41), None])
def test_the_trajectory_holds_the_limb_angles_and_rates_of_its_gait(t_eval: object) -> None:
    traj = tp.simulate(tp.Robot(), HARMONIC_GAIT, 2.5, t_eval=t_eval, t0=0.5 if t_eval is not None else 0.0)
    assert traj.limb_angles is not None and traj.limb_rates is not None
    assert traj.limb_angles.shape == traj.limb_rates.shape == (len(traj.t), 3)
    phi, rate = gait_angles(HARMONIC_GAIT, traj.t)
    np.testing.assert_allclose(traj.limb_angles, phi, rtol=0, atol=1e-14)
    np.testing.assert_allclose(traj.limb_rates, rate, rtol=0, atol=1e-13)


def test_limb_angles_are_saved_loaded_and_tabled(tmp_path) -> None:
    traj = tp.simulate(tp.Robot(), HARMONIC_GAIT, 1.0, t_eval=np.linspace(0, 1, 11))
    back = tp.Trajectory.load(traj.save(tmp_path / "run.npz"))
    assert back.limb_angles is not None and back.limb_rates is not None
    assert traj.limb_angles is not None and traj.limb_rates is not None
    np.testing.assert_array_equal(back.limb_angles, traj.limb_angles)
    np.testing.assert_array_equal(back.limb_rates, traj.limb_rates)
    # A file written before limb angles were recorded loads with them None.
    with np.load(tmp_path / "run.npz") as data:
        old = {k: data[k] for k in data.files if k not in ("limb_angles", "limb_rates")}
    np.savez(tmp_path / "old.npz", **old)
    before = tp.Trajectory.load(tmp_path / "old.npz")
    assert before.limb_angles is None and before.limb_rates is None
    np.testing.assert_array_equal(before.state, traj.state)
    pd = pytest.importorskip("pandas")
    df = traj.to_pandas()
    assert traj.limb_angles is not None and traj.limb_rates is not None
    np.testing.assert_array_equal(df["phi2_rad"].to_numpy(), traj.limb_angles[:, 1])
    np.testing.assert_array_equal(df["phidot3_rad_s"].to_numpy(), traj.limb_rates[:, 2])
    assert isinstance(before.to_pandas(), pd.DataFrame) and "phi1_rad" not in before.to_pandas()
