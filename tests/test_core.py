"""The core model and integrator: the paper's validation gaits, symmetries, normal forces,
agreement with an independent SciPy implementation, reference figures, and bad input."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import tripedal
from determinism import assert_same_build
from reference_model import ReferenceModel
from tripedal import Gait, Robot, SolverOptions, Wind, _core, simulate, simulate_batch
from tripedal.model import METHODS

TIGHT: dict[str, Any] = dict(rtol=1e-8, atol=1e-10)


def cycles(traj: tripedal.Trajectory) -> np.ndarray:
    """States at the integer-second output times."""
    return traj.state[np.isclose(traj.t % 1.0, 0.0) | np.isclose(traj.t % 1.0, 1.0)]


def rotate(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    out: np.ndarray = xy @ np.array([[c, s], [-s, c]])
    return out


def test_translation_gait_moves_toward_idle_limb_without_rotation():
    traj = simulate(Robot(), Gait((0, 30, -30)), 4.0, t_eval=np.arange(5.0), **TIGHT)
    assert traj.success, traj.message
    x, y, xi = traj.state[:, 0], traj.state[:, 1], traj.state[:, 4]
    assert np.all(np.diff(x) > 0.005)  # limb 1 (idle) is at body angle 0: +x
    assert np.max(np.abs(y)) < 1e-9
    assert np.max(np.abs(xi)) < 1e-9


def test_reference_figures_translation_and_rotation():
    traj = simulate(Robot(), Gait((0, 30, -30)), 6.0, t_eval=np.arange(7.0), **TIGHT)
    steps = np.diff(traj.state[:, 0]) * 100
    assert steps[0] == pytest.approx(0.62, abs=0.01)
    assert steps[2:] == pytest.approx(1.40, abs=0.01)
    rot = simulate(Robot(), Gait((30, 30, 30), phases_deg=(0, 120, 240)), 4.0, t_eval=np.arange(5.0), **TIGHT)
    turns = np.degrees(np.diff(rot.state[:, 4]))
    assert turns[1:] == pytest.approx(-45.0, abs=0.5)
    # Rotation in place: the centre stays within a few millimetres.
    assert np.max(np.hypot(rot.state[:, 0], rot.state[:, 1])) < 0.01


def test_normal_forces_sum_to_weight_and_split_equally_at_rest():
    robot = Robot()
    traj = simulate(robot, Gait((17, 30, -25), phases_deg=(0, 40, 80)), 2.0, t_eval=np.linspace(0, 2, 81))
    assert np.allclose(traj.normal_forces.sum(axis=1), robot.mass * robot.gravity, rtol=1e-12)
    still = simulate(robot, Gait((0, 0, 0)), 0.5, t_eval=[0.0, 0.25])
    assert np.allclose(still.normal_forces, robot.mass * robot.gravity / 3, rtol=1e-12)
    assert np.allclose(still.state, 0.0)


def test_right_hand_side_matches_independent_implementation():
    rng = np.random.default_rng(1)
    ref = ReferenceModel(amplitudes_deg=(12.0, 30.0, -30.0), phases_deg=(0.0, 10.0, 20.0))
    problem = tripedal.model._problem(Robot(), Gait(ref.amplitudes_deg, phases_deg=ref.phases_deg), 1.0, None, None, None)
    for _ in range(50):
        z = rng.normal(size=6) * np.array([0.1, 0.1, 0.05, 0.05, 3.0, 1.0])
        t = float(rng.uniform(0, 2))
        dz, normal = _core.derivative(problem, t, z.tolist())
        assert np.allclose(dz, ref.rhs(t, z), rtol=1e-10, atol=1e-10)
        assert np.allclose(normal, ref.normal_forces(t, z), rtol=1e-10)


def test_wind_drag_matches_independent_implementation():
    wind = Wind(speed=5.5, direction_deg=25.0)
    ref = ReferenceModel(amplitudes_deg=(10.0, 30.0, -30.0), wind_velocity=5.5 * np.exp(1j * np.radians(25.0)))
    problem = tripedal.model._problem(Robot(), Gait(ref.amplitudes_deg), 1.0, None, None, wind)
    z = np.array([0.02, -0.01, 0.03, -0.02, 0.4, 0.2])
    dz, _ = _core.derivative(problem, 0.3, z.tolist())
    assert np.allclose(dz, ref.rhs(0.3, z), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("method", ["bdf", "rodas5p"])
@pytest.mark.parametrize(
    "amplitudes, phases", [((10.0, 30.0, -30.0), (0.0, 0.0, 0.0)), ((-20.0, 30.0, -30.0), (0.0, 0.0, 0.0)), ((30.0, 30.0, 30.0), (0.0, 120.0, 240.0))]
)
def test_trajectory_agrees_with_scipy_reference(amplitudes, phases, method):
    ref = ReferenceModel(amplitudes_deg=amplitudes, phases_deg=phases)
    t_eval = np.linspace(0.0, 3.0, 31)
    sol = solve_ivp(ref.rhs, (0.0, 3.0), np.zeros(6), method="LSODA", t_eval=t_eval, rtol=1e-11, atol=1e-13)
    assert sol.success
    traj = simulate(Robot(), Gait(amplitudes, phases_deg=phases), 3.0, t_eval=t_eval, options=SolverOptions(method=method, **TIGHT))
    assert np.max(np.hypot(*(traj.state[:, :2] - sol.y[:2].T).T)) < 1e-6
    assert np.max(np.abs(traj.state[:, 4] - sol.y[4])) < 1e-5


def test_scipy_rk45_reference_at_large_eps_agrees_and_nfev_is_close():
    # At eps = 1e-2 the problem is not stiff, so SciPy's RK45 runs quickly and both take
    # comparable numbers of steps with the same tolerances.
    ref = ReferenceModel(amplitudes_deg=(10.0, 30.0, -30.0), eps=1e-2)
    t_eval = np.linspace(0.0, 2.0, 21)
    sol = solve_ivp(ref.rhs, (0.0, 2.0), np.zeros(6), method="RK45", t_eval=t_eval, rtol=1e-8, atol=1e-10)
    traj = simulate(Robot(friction_eps=1e-2), Gait((10, 30, -30)), 2.0, t_eval=t_eval, options=SolverOptions(method="rk45", **TIGHT))
    assert np.max(np.abs(traj.state[:, :2] - sol.y[:2].T)) < 1e-6
    assert traj.nfev == pytest.approx(sol.nfev, rel=0.15)


def rotate_roles(a: tuple[Any, ...], k: int) -> tuple[Any, ...]:
    """Limb i takes limb i-k's value."""
    return tuple(a[(i - k) % 3] for i in range(3))


@pytest.mark.parametrize("shift", [1, 2])
def test_shifting_limb_roles_rotates_trajectory_by_120_deg(shift):
    amplitudes, phases = (7.0, 30.0, -30.0), (0.0, 15.0, 50.0)
    t_eval = np.linspace(0, 3, 31)
    base = simulate(Robot(), Gait(amplitudes, phases_deg=phases), 3.0, t_eval=t_eval, **TIGHT)
    shifted = simulate(Robot(), Gait(rotate_roles(amplitudes, shift), phases_deg=rotate_roles(phases, shift)), 3.0, t_eval=t_eval, **TIGHT)
    angle = shift * 2 * math.pi / 3
    assert np.allclose(shifted.position, rotate(base.position, angle), atol=1e-8)
    assert np.allclose(shifted.heading, base.heading, atol=1e-7)


def test_mirrored_amplitudes_mirror_the_trajectory_about_x():
    a, p = (7.0, 30.0, -25.0), (0.0, 15.0, 50.0)
    t_eval = np.linspace(0, 3, 31)
    base = simulate(Robot(), Gait(a, phases_deg=p), 3.0, t_eval=t_eval, **TIGHT)
    mirror = simulate(Robot(), Gait((-a[0], -a[2], -a[1]), phases_deg=(p[0], p[2], p[1])), 3.0, t_eval=t_eval, **TIGHT)
    assert np.allclose(mirror.state[:, 0], base.state[:, 0], atol=1e-8)
    assert np.allclose(mirror.state[:, 1], -base.state[:, 1], atol=1e-8)
    assert np.allclose(mirror.state[:, 4], -base.state[:, 4], atol=1e-7)


def test_initial_pose_rotation_is_equivariant():
    t_eval = np.linspace(0, 2, 21)
    base = simulate(Robot(), Gait((5, 30, -30)), 2.0, t_eval=t_eval, **TIGHT)
    turned = simulate(Robot(), Gait((5, 30, -30)), 2.0, t_eval=t_eval, state0=[0, 0, 0, 0, 1.0, 0], **TIGHT)
    assert np.allclose(turned.position, rotate(base.position, 1.0), atol=1e-8)
    assert np.allclose(turned.heading - 1.0, base.heading, atol=1e-7)


def test_wind_pushes_downwind_and_contacts_are_consistent():
    t_eval = np.linspace(0, 2, 21)
    calm = simulate(Robot(), Gait((0, 30, -30)), 2.0, t_eval=t_eval)
    windy = simulate(Robot(), Gait((0, 30, -30)), 2.0, t_eval=t_eval, wind=Wind(speed=5.5, direction_deg=90.0))
    assert windy.state[-1, 1] > calm.state[-1, 1] + 1e-4
    robot = Robot()
    hinge_to_contact = np.linalg.norm(windy.contacts - windy.position[:, None, :], axis=2)
    assert np.all(hinge_to_contact <= robot.hinge_radius + robot.limb_length + 1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_dense_output_is_as_accurate_as_the_steps(method: str) -> None:
    """Output times cost no extra steps, and the continuous extension between steps agrees with
    a tight reference as well as the step ends do."""
    t_eval = np.linspace(0, 1, 11)
    options = SolverOptions(method=method, rtol=1e-8, atol=1e-10)
    dense = simulate(Robot(), Gait((10, 30, -30)), 1.0, t_eval=t_eval, options=options)
    steps = simulate(Robot(), Gait((10, 30, -30)), 1.0, options=options)
    assert steps.t[0] == 0.0 and steps.t[-1] == 1.0 and len(steps.t) == steps.naccept + 1
    assert dense.nfev == steps.nfev
    reference = simulate(Robot(), Gait((10, 30, -30)), 1.0, t_eval=t_eval, options=SolverOptions(method="rodas5p", rtol=1e-12, atol=1e-14))
    assert np.abs(dense.state[:, :2] - reference.state[:, :2]).max() < 2e-8


def test_batch_equals_individual_runs():
    gaits = [Gait((a, 30, -30)) for a in (0, 10, 20, 30)]
    robots = [Robot(mu=m) for m in (0.33, 0.59, 0.87, 0.85)]
    t_eval = np.arange(3.0)
    batch = simulate_batch(robots, gaits, 2.0, t_eval=t_eval)
    for r, g, b in zip(robots, gaits, batch):
        single = simulate(r, g, 2.0, t_eval=t_eval)
        assert_same_build(b.state, single.state, "a batch run against the single run")
        assert single.nfev == b.nfev


def test_failure_keeps_partial_trajectory():
    traj = simulate(Robot(), Gait((0, 30, -30)), 5.0, t_eval=np.linspace(0, 5, 51), options=SolverOptions(method="rk45", max_steps=20_000))
    assert traj.status == -2 and not traj.success
    assert "max_steps" in traj.message
    assert 0 < len(traj.t) < 51 and traj.t[-1] <= traj.t_final
    with pytest.raises(tripedal.IntegrationError, match="max_steps") as info:
        traj.raise_for_status()
    assert info.value.trajectory is traj
    assert isinstance(info.value, RuntimeError)


def test_tipping_is_reported_with_time_and_limb():
    # Centre of mass shifted towards limb 1 while limb 1 swings far round: the centre leaves
    # the contact triangle.
    robot = Robot(com_offset=(0.045, 0.0))
    traj = simulate(robot, Gait((90, 0, 0)), 2.0, t_eval=np.linspace(0, 2, 201))
    assert traj.status == -3, traj.message
    assert "tip" in traj.message and "limb" in traj.message
    assert traj.t_final < 2.0 and len(traj.t) > 0
    assert np.all(traj.normal_forces >= -1e-6)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mass=0.0), "mass"),
        (dict(mass=-1.0), "mass"),
        (dict(inertia=float("nan")), "inertia"),
        (dict(hinge_radius=-0.05), "hinge_radius"),
        (dict(limb_length=float("inf")), "limb_length"),
        (dict(mu=-0.1), "mu"),
        (dict(mu=(0.8, 0.9, float("nan"))), "mu"),
        (dict(friction_eps=0.0), "friction_eps"),
        (dict(com_offset=(0.06, 0.0)), "com_offset"),
    ],
)
def test_bad_robot_parameters_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Robot(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(amplitudes_deg=(0, 95, -30)), "amplitudes_deg"),
        (dict(amplitudes_deg=(0, float("nan"), -30)), "amplitudes_deg"),
        (dict(amplitudes_deg=(0, 30)), "amplitudes_deg"),
        (dict(amplitudes_deg=(0, 30, 30), frequency=0.0), "frequency"),
        (dict(amplitudes_deg=(0, 30, 30), phases_deg=(0, float("inf"), 0)), "phases"),
        (dict(amplitudes_deg=(80, 30, 30), offsets_deg=(15, 0, 0)), "amplitudes_deg"),
    ],
)
def test_bad_gait_raises_value_error_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Gait(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(t_end=0.0), "t_end"),
        (dict(t_end=float("nan")), "t_end"),
        (dict(t_end=1.0, t_eval=[0.0, 2.0]), r"t_eval\[1\]"),
        (dict(t_end=1.0, t_eval=[0.5, 0.2]), r"t_eval\[1\]"),
        (dict(t_end=1.0, t_eval=[0.0, float("nan")]), r"t_eval\[1\]"),
        (dict(t_end=1.0, rtol=0.0), "rtol"),
        (dict(t_end=1.0, atol=-1.0), "atol"),
        (dict(t_end=1.0, state0=[0, 0, 0, 0, float("nan"), 0]), "state0"),
        (dict(t_end=1.0, state0=[0, 0, 0]), "state0"),
    ],
)
def test_bad_simulation_inputs_raise_before_work(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate(Robot(), Gait((0, 30, -30)), **kwargs)


def test_bad_wind_raises():
    with pytest.raises(ValueError, match=r"wind.density"):
        Wind(speed=5.5, density=-1.0)
    with pytest.raises(ValueError, match="gust_times"):
        Wind(speed=1.0, gust_times=[0.0, 0.0], gust_velocity=[[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="gust_velocity"):
        Wind(speed=1.0, gust_times=[0.0, 1.0], gust_velocity=[[0, 0]])


def test_batch_names_the_bad_problem():
    with pytest.raises(ValueError, match="problem 1: t_end"):
        simulate_batch(Robot(), [Gait((0, 30, -30))] * 2, [1.0, -1.0])


@settings(max_examples=30, deadline=None)
@given(
    st.floats(min_value=-90, max_value=90),
    st.floats(min_value=-90, max_value=90),
    st.floats(min_value=-90, max_value=90),
    st.floats(min_value=0.0, max_value=2.0),
)
@pytest.mark.filterwarnings("ignore::tripedal.TripedalWarning")  # any amplitudes, radian-like ones too
def test_normal_forces_always_sum_to_weight_or_tip_is_reported(a1, a2, a3, mu):
    robot = Robot(mu=mu)
    traj = simulate(robot, Gait((a1, a2, a3)), 0.5, t_eval=np.linspace(0, 0.5, 11), rtol=1e-5, atol=1e-8)
    assert traj.status in (0, -3), traj.message
    assert np.allclose(traj.normal_forces.sum(axis=1), robot.mass * robot.gravity, rtol=1e-9)
    if traj.status == 0:
        assert np.all(traj.normal_forces > -1e-9 * robot.mass * robot.gravity)


def test_terminal_events_end_the_run_where_they_happen() -> None:
    t_eval = np.linspace(0.0, 10.0, 101)
    reach = tripedal.ReachPoint((0.05, 0.0), 0.002)
    traj = simulate(Robot(), Gait((0, 30, -30)), 10.0, t_eval=t_eval, events=[tripedal.AtTime(8.0), reach], **TIGHT)
    assert traj.event_index == 1 and traj.status == 1 and traj.success and "reach" in traj.message
    assert traj.state_event is not None and traj.t_event is not None
    assert traj.t[-1] == traj.t_event and np.all(traj.t <= traj.t_event)
    assert np.hypot(traj.state_event[0] - 0.05, traj.state_event[1]) == pytest.approx(0.002, abs=1e-9)
    assert_same_build(traj.state[-1], traj.state_event, "last row against the event state")
    # The state at the event time agrees with a run that outputs exactly there.
    at = simulate(Robot(), Gait((0, 30, -30)), float(traj.t_event), t_eval=[traj.t_event], **TIGHT)
    np.testing.assert_allclose(at.state[-1, :2], traj.state_event[:2], atol=1e-8)
    turn = simulate(Robot(), Gait((30, 30, 30), phases_deg=(0, 120, 240)), 10.0, t_eval=[10.0], events=tripedal.HeadingCrossing(-100.0))
    assert turn.state_event is not None and math.degrees(turn.state_event[4]) == pytest.approx(-100.0, abs=1e-9)
    timed = simulate(Robot(), Gait((0, 30, -30)), 10.0, t_eval=[10.0], events=tripedal.AtTime(2.5))
    assert timed.t_event == pytest.approx(2.5, abs=1e-11)
    assert simulate(Robot(), Gait((0, 30, -30)), 1.0, t_eval=[1.0]).event_index is None


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: tripedal.ReachPoint((0.0, 0.0), -1.0), "radius"),
        (lambda: tripedal.ReachPoint((math.nan, 0.0), 1.0), "point"),
        (lambda: tripedal.HeadingCrossing(math.inf), "heading_deg"),
        (lambda: simulate(Robot(), Gait((0, 30, -30)), 1.0, events=["soon"]), "events[0]"),
    ],
)
def test_bad_events_are_refused_naming_the_input(make, name) -> None:
    with pytest.raises(tripedal.InvalidParameterError) as info:
        make()
    assert info.value.name.startswith(name)


def test_a_first_harmonic_in_phase_is_a_larger_amplitude() -> None:
    # Fourier terms go through the same exact kinematics: k = 1 in phase adds to the amplitude.
    t_eval = np.linspace(0.0, 3.0, 31)
    options = SolverOptions(rtol=1e-10, atol=1e-13)
    with_harmonic = simulate(Robot(), Gait((10, 30, -30), harmonics=((1, 1, 5.0, 0.0),)), 3.0, t_eval=t_eval, options=options)
    larger = simulate(Robot(), Gait((15, 30, -30)), 3.0, t_eval=t_eval, options=options)
    np.testing.assert_allclose(with_harmonic.state, larger.state, atol=1e-8)


def test_harmonics_match_the_independent_reference() -> None:
    # A third harmonic on limb 2, against the tests' SciPy model with the same waveform.
    gait = Gait((10, 30, -30), harmonics=((2, 3, 8.0, 30.0),))
    ref = ReferenceModel(amplitudes_deg=(10.0, 30.0, -30.0), harmonics=((2, 3, 8.0, 30.0),))
    t_eval = np.linspace(0.0, 2.0, 21)
    sol = solve_ivp(ref.rhs, (0.0, 2.0), np.zeros(6), method="LSODA", t_eval=t_eval, rtol=1e-11, atol=1e-13)
    traj = simulate(Robot(), gait, 2.0, t_eval=t_eval, **TIGHT)
    assert np.max(np.hypot(*(traj.state[:, :2] - sol.y[:2].T).T)) < 1e-6


@pytest.mark.parametrize(
    "harmonics, name",
    [
        ([(4, 1, 1.0, 0.0)], "harmonics[0] limb"),
        ([(1, 0, 1.0, 0.0)], "harmonics[0] k"),
        ([(1, 2, math.nan, 0.0)], "harmonics[0] amplitude_deg"),
        ([(1, 2, 70.0, 0.0)], "amplitudes_deg[0]"),
        ("3rd", "harmonics"),
    ],
)
def test_bad_harmonics_are_refused_naming_them(harmonics, name) -> None:
    with pytest.raises(tripedal.InvalidParameterError) as info:
        Gait((30, 30, -30), harmonics=harmonics)
    assert info.value.name == name


def test_a_run_can_continue_another_from_its_end() -> None:
    options = SolverOptions(rtol=1e-10, atol=1e-13)
    gait = Gait((12, 30, -30))
    whole = simulate(Robot(), gait, 3.0, t_eval=[3.0], options=options)
    first = simulate(Robot(), gait, 1.3, t_eval=[1.3], options=options)
    rest = simulate(Robot(), gait, 3.0, t_eval=[1.3, 3.0], state0=first.state[-1], t0=1.3, options=options)
    assert rest.t[0] == 1.3
    np.testing.assert_allclose(rest.state[-1, :2], whole.state[-1, :2], atol=1e-8)
    with pytest.raises(tripedal.InvalidParameterError, match="t_eval"):
        simulate(Robot(), gait, 3.0, t_eval=[0.5], t0=1.0)


def test_dense_output_object_returns_the_runs_continuous_extension() -> None:
    traj = simulate(Robot(), Gait((10, 30, -30)), 2.0, t_eval=[0.0, 2.0])
    times = np.array([1.5, 0.25, 1.0])
    direct = simulate(Robot(), Gait((10, 30, -30)), 2.0, t_eval=np.sort(times))
    assert_same_build(traj.sol(times), direct.state[np.argsort(np.argsort(times))], "sol() against a run with those outputs")
    assert traj.sol(1.0).shape == (6,)
    with pytest.raises(tripedal.InvalidParameterError, match="within the run"):
        traj.sol(2.5)
