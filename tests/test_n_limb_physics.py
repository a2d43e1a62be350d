"""The crate's robots of 4, 5 and 6 limbs against the tests' independent reference model
(``reference_model.ReferenceModel``: weighted minimum-norm normal forces, the feet on the
ground found by enumerating active sets), the force balance at every output time of a run,
and the symmetries of a radially symmetric robot: its gait rotated by one limb rotates the
motion by 360/N deg, and the gait's mirror image mirrors it."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

import tripedal as tp
from reference_model import ReferenceModel
from tripedal import _core
from tripedal.model import _problem


def _random_robot_and_gait(n: int, rng: np.random.Generator, lean: bool = False) -> tuple[tp.Robot, tp.Gait]:
    """An uneven n-limb robot (hinges jittered by up to 12 deg, limb lengths, stiffnesses and
    friction per limb) and a random gait with phases, offsets and a harmonic. ``lean``: the
    centre of mass 2 to 4.5 cm off the centre and every limb's offset swinging its foot towards
    limb 1's side (or away from it) by 30 to 65 deg, so that the feet crowd on one side and
    some lift."""
    hinges = np.array([360.0 * i / n + rng.uniform(-12.0, 12.0) for i in range(n)])
    off, towards = (float(rng.uniform(0.02, 0.045)), float(rng.uniform(0.0, 2.0 * math.pi))) if lean else (0.0, 0.0)
    robot = tp.Robot(
        n_limbs=n,
        hinge_angles_deg=tuple(float(v) for v in hinges),
        limb_lengths=tuple(float(v) for v in rng.uniform(0.06, 0.09, n)),
        support_stiffness=tuple(float(v) for v in rng.uniform(0.5, 2.0, n)),
        mu=tuple(float(v) for v in rng.uniform(0.6, 0.95, n)),
        friction_eps=1e-3,
        com_offset=(off * math.cos(towards), off * math.sin(towards)),
    )
    if lean:
        side = float(rng.uniform(30.0, 65.0) * rng.choice([-1.0, 1.0]))
        offsets = side * np.sign(np.round(np.sin(np.radians(hinges)), 9))
        amplitudes = rng.uniform(-20.0, 20.0, n)
    else:
        offsets, amplitudes = rng.uniform(-10.0, 10.0, n), rng.uniform(-60.0, 60.0, n)
    gait = tp.Gait(
        tuple(float(v) for v in amplitudes),
        frequency=float(rng.uniform(0.5, 2.0)),
        phases_deg=tuple(float(v) for v in rng.uniform(0.0, 360.0, n)),
        offsets_deg=tuple(float(v) for v in offsets),
        harmonics=((int(rng.integers(1, n + 1)), 2, 5.0, 40.0),),
    )
    return robot, gait


def _reference(robot: tp.Robot, gait: tp.Gait, wind: tp.Wind | None = None) -> ReferenceModel:
    return ReferenceModel(
        mass=robot.mass,
        inertia=robot.inertia,
        hinge_radius=robot.hinge_radius,
        mu=robot.mu_per_limb,
        eps=robot.friction_eps,
        gravity=robot.gravity,
        amplitudes_deg=gait.amplitudes_deg,
        phases_deg=gait.phases_deg,
        offsets_deg=gait.offsets_deg,
        frequency=gait.frequency,
        harmonics=gait.harmonics,
        wind_velocity=None if wind is None else complex(*wind.velocity),
        hinge_angles_deg=robot.hinge_angles_per_limb_deg,
        limb_lengths=robot.limb_lengths_per_limb,
        support_stiffness=robot.support_stiffness,
        com_offset=complex(*robot.com_offset),
    )


@pytest.mark.parametrize("n", [4, 5, 6])
def test_the_derivative_and_normal_forces_match_the_reference_model_with_feet_lifting(n: int) -> None:
    rng = np.random.default_rng(100 + n)
    lifted = checked = 0
    for k in range(12):
        robot, gait = _random_robot_and_gait(n, rng, lean=k % 2 == 1)
        wind = tp.Wind(speed=float(rng.uniform(0.0, 4.0)), direction_deg=float(rng.uniform(0.0, 360.0)))
        ref = _reference(robot, gait, wind)
        problem = _problem(robot, gait, 1.0, None, None, wind)
        for _ in range(12):
            z = rng.normal(size=6) * np.array([0.1, 0.1, 0.05, 0.05, 3.0, 1.0])
            t = float(rng.uniform(0.0, 2.0))
            try:
                normal_ref = ref.normal_forces(t, z)
            except ValueError:  # this pose tips the robot: the crate's derivative is not asked for
                continue
            dz, normal = _core.derivative(problem, t, z.tolist())
            np.testing.assert_allclose(normal, normal_ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(dz, ref.rhs(t, z), rtol=1e-9, atol=1e-9)
            lifted += int(np.sum(np.asarray(normal) == 0.0))
            checked += 1
    # The random robots and poses exercise the lift-off: some feet carry nothing.
    assert checked >= 100 and lifted >= 20, (checked, lifted)


def test_equal_feet_around_the_centre_share_the_weight_equally_and_stiffer_feet_carry_more() -> None:
    for n in (4, 5, 6, 12):
        robot = tp.Robot(n_limbs=n)
        weight = robot.mass * robot.gravity
        traj = tp.simulate(robot, tp.Gait((0.0,) * n), 0.2, t_eval=[0.0, 0.2])
        np.testing.assert_allclose(traj.normal_forces, weight / n, rtol=1e-12)
    # Four feet on a square, one diagonal twice as stiff: the minimum-norm split is 2:1 by
    # stiffness along the diagonals (each diagonal's feet balance each other's moment).
    stiff = tp.Robot(n_limbs=4, support_stiffness=(2, 1, 2, 1))
    traj = tp.simulate(stiff, tp.Gait((0.0,) * 4), 0.1, t_eval=[0.0])
    w = stiff.mass * stiff.gravity
    np.testing.assert_allclose(traj.normal_forces[0], [w / 3, w / 6, w / 3, w / 6], rtol=1e-12)


@pytest.mark.parametrize(("n", "seed"), [(4, 204), (5, 305), (6, 6)])  # leaning robots that lift feet without tipping
def test_forces_balance_the_weight_at_every_output_time_as_feet_lift_and_land(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot, gait = _random_robot_and_gait(n, rng, lean=True)
    traj = tp.simulate(robot, gait, 2.0 / gait.frequency, t_eval=np.linspace(0.0, 2.0 / gait.frequency, 201))
    assert traj.status == 0, traj.message
    on_ground = traj.normal_forces > 0.0
    assert not np.all(on_ground) and np.any(np.diff(on_ground, axis=0)), "no foot lifts and lands"
    weight = robot.mass * robot.gravity
    arms = traj.contacts - traj.position[:, None, :]  # the centre of mass is the state's (x, y)
    assert np.all(traj.normal_forces >= -1e-12 * weight)
    np.testing.assert_allclose(traj.normal_forces.sum(axis=1), weight, rtol=1e-12)
    np.testing.assert_allclose(np.einsum("ki,kij->kj", traj.normal_forces, arms), 0.0, atol=1e-12 * weight)
    ref = _reference(robot, gait)
    for k in range(0, len(traj.t), 20):
        np.testing.assert_allclose(traj.normal_forces[k], ref.normal_forces(traj.t[k], traj.state[k]), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("n", [4, 5, 6])
def test_a_gait_rotated_by_one_limb_rotates_the_motion_by_360_over_n_deg(n: int) -> None:
    rng = np.random.default_rng(n)
    robot = tp.Robot(n_limbs=n, friction_eps=1e-3)
    amplitudes, phases = rng.uniform(-35.0, 35.0, n), rng.uniform(0.0, 360.0, n)
    gait = tp.Gait(tuple(float(v) for v in amplitudes), phases_deg=tuple(float(v) for v in phases))
    # Limb i + 1 does what limb i did.
    turned = tp.Gait(tuple(float(v) for v in np.roll(amplitudes, 1)), phases_deg=tuple(float(v) for v in np.roll(phases, 1)))
    options = tp.SolverOptions(rtol=1e-10, atol=1e-13)
    t_eval = np.linspace(0.0, 2.0, 9)
    a, b = tp.simulate_batch(robot, [gait, turned], 2.0, t_eval=t_eval, options=options)
    assert a.status == 0 and b.status == 0, (a.message, b.message)
    rot = cmath.exp(2j * math.pi / n)
    pa = (a.state[:, 0] + 1j * a.state[:, 1]) * rot
    assert np.max(np.abs(pa)) > 1e-3  # the gait moves the robot
    np.testing.assert_allclose(b.state[:, 0], pa.real, atol=1e-9)
    np.testing.assert_allclose(b.state[:, 1], pa.imag, atol=1e-9)
    np.testing.assert_allclose(b.state[:, 4], a.state[:, 4], atol=1e-9)
    np.testing.assert_allclose(b.normal_forces, np.roll(a.normal_forces, 1, axis=1), atol=1e-8)


@pytest.mark.parametrize("n", [4, 5])
def test_the_mirror_image_of_a_gait_mirrors_the_motion(n: int) -> None:
    # Mirroring across the body's x axis takes limb i (at 360 i / N deg, 0-based) to limb -i
    # and its angle phi to -phi; the motion then goes (x, y, xi) -> (x, -y, -xi).
    rng = np.random.default_rng(50 + n)
    robot = tp.Robot(n_limbs=n, friction_eps=1e-3)
    amplitudes, phases = rng.uniform(-35.0, 35.0, n), rng.uniform(0.0, 360.0, n)
    image = [(-i) % n for i in range(n)]
    gait = tp.Gait(tuple(float(v) for v in amplitudes), phases_deg=tuple(float(v) for v in phases))
    mirrored = tp.Gait(tuple(float(-amplitudes[j]) for j in image), phases_deg=tuple(float(phases[j]) for j in image))
    options = tp.SolverOptions(rtol=1e-10, atol=1e-13)
    a, b = tp.simulate_batch(robot, [gait, mirrored], 2.0, t_eval=np.linspace(0.0, 2.0, 9), options=options)
    assert a.status == 0 and b.status == 0, (a.message, b.message)
    assert np.max(np.abs(a.state[:, 1])) > 1e-3  # the gait moves the robot off the mirror line
    np.testing.assert_allclose(b.state[:, 0], a.state[:, 0], atol=1e-9)
    np.testing.assert_allclose(b.state[:, 1], -a.state[:, 1], atol=1e-9)
    np.testing.assert_allclose(b.state[:, 4], -a.state[:, 4], atol=1e-9)
    np.testing.assert_allclose(b.normal_forces, a.normal_forces[:, image], atol=1e-8)
