"""The simulated plant: it is the model when perfect (a command as the firmware runs it, or the
continuous plant), the virtual robot's physics is its physics, its imperfections and camera,
and wind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from determinism import assert_same_build
from tripedal import Gait, InvalidParameterError, Robot, simulate
from tripedal.command import HOST_GAP_S
from tripedal.control import Controller, follow_path
from tripedal.exceptions import PlantError
from tripedal.hardware.emulator import SimulatorPhysics
from tripedal.paths import WaypointPath
from tripedal.plant import PIXY_M_PER_PX, Imperfections, SimulatedPlant
from tripedal.turbulence import FAN_EDGE_SPEED, FAR_EDGE_SPEED, WindField

A = (10.0, 30.0, -30.0)


def test_the_continuous_plant_is_the_model_restarted_every_command() -> None:
    plant = SimulatedPlant(imperfections=Imperfections.none(), camera_rate=20.0, continuous=True)
    plant.execute(A)
    last = plant.execute(A)[-1]
    ref = simulate(Robot(), Gait(A), 2.0, t_eval=[0.0, 1.0, 2.0])
    # A restart at t = 1 s is a new integration: equal to the solver's tolerance (rtol 1e-6).
    np.testing.assert_allclose([last.x, last.y, last.xi], ref.state[-1, [0, 1, 4]], atol=2e-6)
    assert last.t == pytest.approx(2.0) and plant.gap_s == 0.0


def _command_by_hand(robot: Robot, gait: Gait, state0: np.ndarray, duration: float, gap: float) -> np.ndarray:
    """One command written out: the gait for ``duration``, then limbs still at the gait's
    offsets from the end state for ``gap``; the end state (6,)."""
    moving = simulate(robot, gait, duration, t_eval=[duration], state0=state0).raise_for_status()
    still = Gait((0.0, 0.0, 0.0), offsets_deg=gait.offsets_deg)
    end: np.ndarray = (
        simulate(robot, still, duration + gap, t_eval=[duration + gap], t0=duration, state0=moving.state[-1]).raise_for_status().state[-1]
    )
    return end


@pytest.mark.parametrize("mu", [0.33, 0.87])
def test_the_stopping_plant_runs_its_cycles_then_holds_the_limbs_while_the_body_comes_to_rest(mu: float) -> None:
    robot = Robot(mu=mu)
    plant = SimulatedPlant(robot, imperfections=Imperfections.none(), camera_rate=20.0, cycles_per_command=2)
    samples = [plant.execute(a) for a in (A, (-30.0, -20.0, 30.0))]
    state = np.zeros(6)
    for a, taken in zip((A, (-30.0, -20.0, 30.0)), samples):
        state = _command_by_hand(robot, Gait(a), state, 2.0, HOST_GAP_S)
        # the next command starts from rest: the body stopped within the host's gap
        assert math.hypot(state[2], state[3]) < 1e-6 and abs(state[5]) < 1e-5
        last = taken[-1]
        np.testing.assert_allclose([last.x, last.y, last.xi], state[[0, 1, 4]], atol=1e-9)
    # frames every 50 ms while the limbs move and over the gap, the last at the gap's end
    t = np.array([s.t for s in samples[0]])
    assert len(t) == 40 + 1 and t[39] == pytest.approx(2.0) and t[-1] == pytest.approx(2.0 + HOST_GAP_S)
    assert samples[1][-1].t == pytest.approx(2 * (2.0 + HOST_GAP_S))


def test_the_virtual_robot_moves_as_the_simulated_plant_command_by_command() -> None:
    # the same robot (seed 4's drawn servo gains, offsets and lags, friction and centre of mass)
    # and the same commands: the default plant (stopping, 65 ms gap) at the firmware's 2 cycles
    # per command and the virtual robot's physics
    exact_camera = Imperfections(camera_noise_px=0.0, quantise_pixels=False)
    plant = SimulatedPlant(seed=4, imperfections=exact_camera, cycles_per_command=2, start_pose=(0.3, 0.2, 0.4))
    physics = SimulatorPhysics(seed=4)
    assert physics.plant.drawn == plant.drawn
    state = physics.state_at_centre(0.3, 0.2, 0.4)
    for a in ((10, 30, -30), (-30, 25, 30), (30, -30, -5)):
        last = plant.execute(a)[-1]
        t, states = physics.command(state, a, 2.0)
        assert t[-1] == pytest.approx(2.0 + HOST_GAP_S)
        state = states[-1]
        x, y = physics.centre(state)
        np.testing.assert_allclose([last.x, last.y, last.xi], [x, y, state[4]], atol=1e-9)


def test_same_seed_same_run_and_different_seeds_differ() -> None:
    def run(seed: int) -> np.ndarray:
        p = SimulatedPlant(seed=seed, camera_rate=10.0, wind=WindField.measured(25.0))
        return np.array([[s.x, s.y, s.xi] for s in p.execute(A)])

    assert_same_build(run(3), run(3), "one seed run twice")
    assert SimulatedPlant(seed=1).drawn != SimulatedPlant(seed=2).drawn
    assert not np.array_equal(run(3), run(4))


def test_switching_one_imperfection_off_keeps_the_others_draws() -> None:
    full = SimulatedPlant(seed=5).drawn
    no_mu = SimulatedPlant(seed=5, imperfections=Imperfections(mu_spread=0.0)).drawn
    assert no_mu.mu == (0.85, 0.85, 0.85)
    assert no_mu.gains == full.gains and no_mu.com_offset == full.com_offset and no_mu.lag_s == full.lag_s


def test_servo_lag_attenuates_and_delays_each_limb() -> None:
    imp = Imperfections(0.0, 0.0, 0.0, 0.0, 0.05, 0.0, False, 0)
    p = SimulatedPlant(imperfections=imp, seed=0)
    g = p.gait((30.0, 30.0, -30.0))
    for a, phase, tau in zip(g.amplitudes_deg, g.phases_deg, p.drawn.lag_s):
        wt = 2 * math.pi * tau
        assert abs(a) == pytest.approx(30.0 / math.sqrt(1 + wt**2))
        assert phase == pytest.approx(-math.degrees(math.atan(wt)))


def test_camera_sees_the_geometric_centre_on_the_pixel_grid() -> None:
    robot = Robot(com_offset=(0.004, -0.002))
    imp = Imperfections(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True, 0)
    p = SimulatedPlant(robot, imperfections=imp, start_pose=(0.0123, 0.0456, 0.3))
    s = p.observe()
    # The centre of mass sits at the drawn offset from the centre the camera reports ...
    _t, states = p.truth
    c, si = math.cos(0.3), math.sin(0.3)
    assert states[0, 0] - (c * 0.004 + si * 0.002) == pytest.approx(0.0123)
    # ... and the camera reports it to within half a pixel, at a pixel centre.
    assert abs(s.x - 0.0123) <= 0.5 * PIXY_M_PER_PX + 1e-12 and abs(s.y - 0.0456) <= 0.5 * PIXY_M_PER_PX + 1e-12
    u = (s.x - p.frame_origin[0]) / PIXY_M_PER_PX
    assert u - math.floor(u) == pytest.approx(0.5)


def test_command_latency_runs_each_command_one_period_late() -> None:
    imp = Imperfections(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 1)
    p = SimulatedPlant(imperfections=imp, camera_rate=5.0)
    first = p.execute(A)[-1]
    assert (first.x, first.y) == (0.0, 0.0)  # idle while the first command is in flight
    p.execute((0.0, 0.0, 0.0))
    assert p.executed == [(0.0, 0.0, 0.0), A]


def test_leaving_the_camera_view_is_a_plant_error_and_the_loop_keeps_the_samples() -> None:
    def plant() -> SimulatedPlant:  # the frame's left edge 3 cm behind the start
        return SimulatedPlant(imperfections=Imperfections.none(), camera_rate=5.0, frame_origin=(-0.03, -0.05))

    p = plant()
    with pytest.raises(PlantError, match="left the camera's view"):
        for _ in range(10):
            p.execute((30.0, -30.0, 0.0))  # towards limb 3, at 240 deg
    r = follow_path(plant(), WaypointPath(np.array([[-0.2, 0.0]])), Controller.basic(), max_commands=20)
    assert r.status == "plant_error" and "left the camera's view" in r.message and len(r.samples) > 5


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: Imperfections(amplitude_gain_sd=-0.1), "amplitude_gain_sd"),
        (lambda: Imperfections(command_latency=-1), "command_latency"),
        (lambda: SimulatedPlant(cycles_per_command=0), "cycles_per_command"),
        (lambda: SimulatedPlant(camera_rate=0.0), "camera_rate"),
        (lambda: SimulatedPlant(gap_s=-0.1), "gap_s"),
        (lambda: SimulatedPlant(continuous=True, gap_s=0.065), "gap_s"),
        (lambda: SimulatedPlant(continuous=1), "continuous"),  # type: ignore[arg-type]
        (lambda: SimulatedPlant(start_pose=(0.0, math.nan, 0.0)), "start_pose"),
        (lambda: SimulatedPlant().execute((1.0, 2.0)), "amplitudes_deg"),
        (lambda: WindField(speed=-1.0), "speed"),
        (lambda: WindField(time_scale_s=0.0), "time_scale_s"),
    ],
)
def test_bad_plant_and_wind_settings(make: object, words: str) -> None:
    with pytest.raises(InvalidParameterError, match=words):
        make()  # type: ignore[operator]


def test_measured_wind_has_the_papers_edge_speeds() -> None:
    f = WindField.measured(0.0, table_length=1.0)
    scale = lambda x: 1.0 + f.gradient_per_m * x  # noqa: E731
    assert f.speed * scale(-0.5) == pytest.approx(FAN_EDGE_SPEED)
    assert f.speed * scale(0.5) == pytest.approx(FAR_EDGE_SPEED)


def test_turbulence_statistics_and_continuity_across_commands() -> None:
    f = WindField(speed=5.0, direction_deg=30.0, intensity=0.2, direction_sd_deg=10.0, time_scale_s=0.5)
    proc = f.process(np.random.default_rng(0))
    w = proc.wind(0.0, 2000.0)
    assert w is not None and w.gust_times[0] == 0.0
    v = np.asarray(w.velocity) + w.gust_velocity
    speed = np.hypot(v[:, 0], v[:, 1])
    direction = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    assert speed.mean() == pytest.approx(5.0, rel=0.03) and speed.std() == pytest.approx(1.0, rel=0.15)
    assert direction.mean() == pytest.approx(30.0, abs=1.0) and direction.std() == pytest.approx(10.0, rel=0.15)
    # The same realisation seen by two consecutive commands agrees where they meet.
    a, b = proc.wind(3.0, 1.0), proc.wind(4.0, 1.0)
    assert a is not None and b is not None
    np.testing.assert_allclose(a.gust_velocity[-1], b.gust_velocity[0])
    assert b.gust_times[0] == pytest.approx(0.0)
