"""The core's kinematics at given times and states (tripedal.kinematics): one code path with the
integrator (a trajectory's own rows bit for bit), the forces of an independent implementation of
the paper's equations, the inverse for measured feet, and inputs checked in the core."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tripedal as tp
from reference_model import ReferenceModel
from tripedal import _core
from tripedal.kinematics import RobotKinematics, kinematics_at, kinematics_of_limbs, limbs_from_contacts

ROBOT = tp.Robot(com_offset=(0.004, -0.002), mu=(0.8, 0.85, 0.9))
GAIT = tp.Gait((10, 30, -30), phases_deg=(0, 20, 40), offsets_deg=(2, 0, -3), harmonics=((2, 3, 5.0, 10.0),))
WIND = tp.Wind(speed=3.0, direction_deg=30.0, gradient=(0.5, -0.2), gust_times=[0.0, 1.0], gust_velocity=[[0.0, 0.0], [1.0, -0.5]])
SURFACE = tp.Surface.boundary(point=(0.01, 0.0), normal_deg=20.0, mu_before=0.33, mu_after=0.88, width=0.01, material=(1.0, 0.9, 1.1))


def _states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(-0.05, 0.05, (n, 2)), rng.uniform(-7, 7, n), rng.uniform(-2, 2, n)])


@pytest.mark.parametrize(
    "robot, wind, surface, method",
    [(ROBOT, WIND, None, "bdf"), (tp.Robot(), None, SURFACE, "auto"), (tp.Robot(friction_eps=1e-3), WIND, None, "rk45")],
)
def test_a_trajectorys_rows_are_the_kinematics_at_its_times_and_states_bit_for_bit(robot, wind, surface, method) -> None:
    traj = tp.simulate(robot, GAIT, 1.0, t_eval=np.linspace(0, 1, 41), wind=wind, surface=surface, method=method)
    kin = kinematics_at(robot, GAIT, traj.t, traj.state, wind, surface)
    assert traj.limb_angles is not None and traj.limb_rates is not None
    np.testing.assert_array_equal(kin.contacts, traj.contacts)
    np.testing.assert_array_equal(kin.normal_forces, traj.normal_forces)
    np.testing.assert_array_equal(kin.limb_angles, traj.limb_angles)
    np.testing.assert_array_equal(kin.limb_rates, traj.limb_rates)
    np.testing.assert_array_equal(kin.t, traj.t)


def test_forces_match_an_independent_implementation_of_the_equations_of_motion() -> None:
    robot = tp.Robot(mu=0.7, friction_eps=1e-3)
    gait = tp.Gait((20, 30, -30), phases_deg=(0, 40, 80), harmonics=((3, 2, 4.0, 30.0),))
    wind = tp.Wind(speed=4.0, direction_deg=120.0)
    ref = ReferenceModel(
        mu=0.7,
        eps=1e-3,
        amplitudes_deg=gait.amplitudes_deg,
        phases_deg=gait.phases_deg,
        harmonics=gait.harmonics,
        wind_velocity=complex(*wind.velocity),
    )
    t = np.linspace(0.0, 1.7, 23)
    states = _states(len(t))
    kin = kinematics_at(robot, gait, t, states, wind)
    for k in range(len(t)):
        dz = ref.rhs(t[k], states[k])
        force = kin.friction[k].sum(axis=0) + kin.wind_force[k]
        d, f = kin.contacts[k] - states[k, :2], kin.friction[k]
        torque = (d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0]).sum()
        np.testing.assert_allclose(force / robot.mass, dz[2:4], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(torque / robot.inertia, dz[5], rtol=1e-10, atol=1e-8)
        # Each foot at a limb length from its hinge, the weight shared with no torque.
        np.testing.assert_allclose(np.linalg.norm(kin.contacts[k] - kin.hinges[k], axis=1), robot.limb_length, rtol=1e-12)
        np.testing.assert_allclose(kin.normal_forces[k].sum(), robot.mass * robot.gravity, rtol=1e-12)
        np.testing.assert_allclose(kin.normal_forces[k] @ d, 0.0, atol=1e-12)
    np.testing.assert_allclose(kin.wind_velocity, np.tile(wind.velocity, (len(t), 1)), rtol=1e-15)


def test_friction_opposes_each_feet_slip_with_the_surfaces_coefficient() -> None:
    t = np.linspace(0.0, 1.0, 17)
    states = _states(len(t), seed=1)
    kin = kinematics_at(tp.Robot(friction_eps=1e-9), GAIT, t, states, surface=SURFACE)
    mu = SURFACE.mu_at(kin.contacts.reshape(-1, 2)).reshape(len(t), 3) * np.array(SURFACE.material)
    magnitude = np.linalg.norm(kin.friction, axis=-1)
    np.testing.assert_allclose(magnitude, mu * kin.normal_forces, rtol=1e-9)
    assert np.all((kin.friction * kin.contact_velocities).sum(axis=-1) < 0.0)


def test_limb_angles_given_directly_give_the_gaits_kinematics_bit_for_bit() -> None:
    t = np.linspace(0.0, 2.0, 9)
    states = _states(len(t), seed=2)
    by_gait = kinematics_at(ROBOT, GAIT, t, states, WIND)
    given = kinematics_of_limbs(ROBOT, t, states, by_gait.limb_angles, by_gait.limb_rates, WIND)
    for field in RobotKinematics.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(given, field), getattr(by_gait, field), err_msg=field)


def test_limbs_from_contacts_inverts_the_kinematics() -> None:
    t = np.linspace(0.0, 2.0, 31)
    states = _states(len(t), seed=3)
    kin = kinematics_at(ROBOT, GAIT, t, states)
    angles, rates = limbs_from_contacts(ROBOT, states, kin.contacts, kin.contact_velocities)
    wrapped = (kin.limb_angles + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(angles, wrapped, atol=1e-12)
    np.testing.assert_allclose(rates, kin.limb_rates, atol=1e-9)


def test_many_instants_at_once_equal_one_at_a_time() -> None:
    # Enough instants that the core releases the GIL, against calls too small to.
    t = np.linspace(0.0, 3.0, 2000)
    states = _states(len(t), seed=4)
    whole = kinematics_at(ROBOT, GAIT, t, states, WIND)
    for k in (0, 777, 1999):
        one = kinematics_at(ROBOT, GAIT, t[k : k + 1], states[k : k + 1], WIND)
        np.testing.assert_array_equal(one.friction[0], whole.friction[k])
        np.testing.assert_array_equal(one.wind_force[0], whole.wind_force[k])
    assert len(whole) == 2000


@pytest.mark.parametrize(
    "change, name",
    [
        ({"states": np.zeros((3, 6))}, "states"),
        ({"states": np.zeros((2, 5))}, "states"),
        ({"states": np.array([[0.0] * 6, [0.0, 0.0, 0.0, math.nan, 0.0, 0.0]])}, "states[1][3]"),
        ({"t": [0.0, math.inf]}, "t[1]"),
        ({"t": np.zeros((2, 1))}, "t"),
        ({"t": "ab"}, "t"),
        ({"gait": "a gait"}, "gait"),
        ({"robot": None}, "robot"),
        ({"wind": 1.0}, "wind"),
        ({"surface": 0.5}, "surface"),
    ],
)
def test_bad_inputs_are_refused_naming_the_input(change, name) -> None:
    args = {"robot": ROBOT, "gait": GAIT, "t": [0.0, 0.1], "states": np.zeros((2, 6))} | change
    with pytest.raises(tp.InvalidParameterError) as info:
        kinematics_at(**args)
    assert info.value.name == name


def test_the_core_checks_what_it_is_given() -> None:
    states, t = np.zeros((2, 6)), np.zeros(2)
    robot = ROBOT._as_core()
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics({**robot, "mass": -1.0}, GAIT._as_core(), None, None, t, states)
    assert info.value.name == "mass"
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics(robot, {**GAIT._as_core(), "amplitudes": (0.0, 2.0, 0.0)}, None, None, t, states)
    assert info.value.name == "amplitudes_deg[1]"
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics(robot, None, None, None, t, states)
    assert info.value.name == "limb_angles"
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics(robot, GAIT._as_core(), None, None, t, states, None, np.zeros((2, 3)))
    assert info.value.name == "limb_rates"
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics(robot, None, None, None, t, states, np.zeros((2, 3)), np.zeros((1, 3)))
    assert info.value.name == "limb_rates"
    with pytest.raises(tp.InvalidParameterError) as info:
        _core.kinematics(robot, GAIT._as_core(), None, None, [0.0, 1.0], states)  # type: ignore[arg-type]
    assert info.value.name == "t"
    with pytest.raises(tp.InvalidParameterError) as info:
        limbs_from_contacts(ROBOT, states, np.zeros((2, 3, 2)), np.zeros((2, 2, 2)))
    assert info.value.name == "contact_velocities"
