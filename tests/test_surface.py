"""Friction by position: tripedal.Surface against the tests' independent reference model, the
uniform surface against no surface, and the refusals of bad surfaces."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tripedal
from determinism import assert_same_build
from reference_model import ReferenceModel
from tripedal import Gait, InvalidParameterError, Robot, SimulatedPlant, SolverOptions, Surface, _core, simulate, simulate_batch

# The paper's two materials: polymer before the line x = 0.01 m, sandpaper past it.
BOUNDARY: dict[str, Any] = dict(point=(0.01, 0.0), normal_deg=0.0, mu_before=0.33, mu_after=0.88, width=0.01)


def boundary_mu(x: float, y: float) -> float:
    s = x - 0.01
    return 0.33 + (0.88 - 0.33) * (1.0 + math.tanh(s / 0.01)) / 2.0


def test_boundary_right_hand_side_matches_the_reference_everywhere():
    ref = ReferenceModel(amplitudes_deg=(10.0, 30.0, -30.0), mu_at=boundary_mu)
    problem = tripedal.model._problem(Robot(), Gait(ref.amplitudes_deg), 1.0, None, None, None, surface=Surface.boundary(**BOUNDARY))
    rng = np.random.default_rng(3)
    for _ in range(30):
        z = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 0.05, 3.0, 1.0])
        t = float(rng.uniform(0, 2))
        dz, _ = _core.derivative(problem, t, z.tolist())
        assert np.allclose(dz, ref.rhs(t, z), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("method", ["bdf", "rodas5p"])
def test_robot_straddling_a_boundary_follows_the_reference_over_three_cycles(method):
    # Limb 1 starts on sandpaper (x ~ 0.125 m), limbs 2 and 3 on polymer (x ~ -0.06 m).
    ref = ReferenceModel(amplitudes_deg=(10.0, 30.0, -30.0), mu_at=boundary_mu)
    t_eval = np.linspace(0.0, 3.0, 31)
    sol = solve_ivp(ref.rhs, (0.0, 3.0), np.zeros(6), method="LSODA", t_eval=t_eval, rtol=1e-11, atol=1e-13)
    assert sol.success
    options = SolverOptions(method=method, rtol=1e-8, atol=1e-10)
    traj = simulate(Robot(), Gait((10.0, 30.0, -30.0)), 3.0, t_eval=t_eval, options=options, surface=Surface.boundary(**BOUNDARY))
    assert np.max(np.hypot(*(traj.state[:, :2] - sol.y[:2].T).T)) < 1e-6
    uniform = simulate(Robot(), Gait((10.0, 30.0, -30.0)), 3.0, t_eval=t_eval, options=options)
    assert np.max(np.hypot(*(traj.state[:, :2] - uniform.state[:, :2]).T)) > 1e-3, "the boundary changes the motion"


def test_uniform_surface_reproduces_the_robot_without_one():
    t_eval = np.linspace(0.0, 3.0, 7)
    gait = Gait((10.0, 30.0, -30.0))
    plain = simulate(Robot(), gait, 3.0, t_eval=t_eval)
    on = simulate(Robot(), gait, 3.0, t_eval=t_eval, surface=Surface.uniform(0.85))
    assert np.max(np.abs(plain.state - on.state)) <= 1e-12


def test_material_scales_the_surface_like_the_robots_own_mu():
    t_eval = np.linspace(0.0, 2.0, 5)
    gait = Gait((10.0, 30.0, -30.0))
    own = simulate(Robot(mu=(0.5, 0.6, 0.7)), gait, 2.0, t_eval=t_eval)
    factored = simulate(Robot(), gait, 2.0, t_eval=t_eval, surface=Surface.uniform(1.0, material=(0.5, 0.6, 0.7)))
    assert np.max(np.abs(own.state - factored.state)) <= 1e-12


def test_batch_takes_one_surface_per_run():
    gait = Gait((10.0, 30.0, -30.0))
    runs = simulate_batch(Robot(), gait, 1.0, t_eval=[0.0, 1.0], surface=[None, Surface.uniform(0.3)])
    assert not np.allclose(runs[0].state, runs[1].state)


def test_plant_on_a_surface_drives_its_feet_on_it():
    plant = SimulatedPlant(surface=Surface.boundary(**BOUNDARY), seed=1)
    assert plant.robot.mu == Robot().mu
    assert plant.surface is not None and plant.surface.material != (1.0, 1.0, 1.0), "the drawn spread is the feet's material"
    assert len(plant.execute((10.0, 30.0, -30.0))) > 0


def test_grid_and_csv_and_image_load_the_same_table(tmp_path):
    mu = np.array([[0.2, 0.4, 0.6], [0.3, 0.5, 0.7]])
    path = tmp_path / "table.csv"
    np.savetxt(path, mu, delimiter=",")
    assert Surface.from_csv(path, (0.0, 1.0, 0.0, 0.5)) == Surface.grid(mu, (0.0, 1.0, 0.0, 0.5))
    import matplotlib.image

    gray = np.array([[0.0, 1.0], [0.5, 0.25]])  # top row is y_max
    png = tmp_path / "table.png"
    matplotlib.image.imsave(png, gray, cmap="gray", vmin=0.0, vmax=1.0)
    surface = Surface.from_image(png, (0.0, 1.0, 0.0, 1.0), (0.2, 1.0))
    grid = np.asarray(surface.parameters["mu"])
    assert np.allclose(grid, 0.2 + 0.8 * gray[::-1], atol=0.01)


@pytest.mark.parametrize(
    "build, name",
    [
        (lambda: Surface.uniform(-0.1), "mu"),
        (lambda: Surface.boundary((0.0, 0.0), 0.0, 0.3, 0.9, 0.0), "width"),
        (lambda: Surface.boundary((0.0, math.nan), 0.0, 0.3, 0.9, 0.01), "point"),
        (lambda: Surface.boundary((0.0, 0.0), 0.0, math.inf, 0.9, 0.01), "mu_before"),
        (lambda: Surface.disc((0.0, 0.0), -1.0, 0.3, 0.9, 0.01), "radius"),
        (lambda: Surface.polygon([(0.0, 0.0), (1.0, 0.0)], 0.3, 0.9, 0.01), "vertices"),
        (lambda: Surface.polygon([(0, 0), (1, 0), (0.2, 0.2), (0, 1)], 0.3, 0.9, 0.01), "surface.vertices"),
        (lambda: Surface.grid([[0.3, -0.1], [0.3, 0.3]], (0.0, 1.0, 0.0, 1.0)), "mu"),
        (lambda: Surface.grid([[0.3, math.nan], [0.3, 0.3]], (0.0, 1.0, 0.0, 1.0)), "mu"),
        (lambda: Surface.grid([[0.3, 0.3]], (0.0, 1.0, 0.0, 1.0)), "mu"),
        (lambda: Surface.grid([[0.3, 0.3], [0.3, 0.3]], (0.0, 1.0, 1.0, 0.0)), "extent"),
        (lambda: Surface.uniform(0.5, material=(1.0, -1.0, 1.0)), "material[1]"),
        (lambda: simulate(Robot(mu=0.5), Gait((10.0, 30.0, -30.0)), 1.0, surface=Surface.uniform(0.5)), "mu"),
        (lambda: simulate(Robot(), Gait((10.0, 30.0, -30.0)), 1.0, surface="boundary"), "surface"),  # type: ignore[arg-type]
    ],
)
def test_bad_surfaces_are_refused_naming_the_parameter(build, name):
    with pytest.raises(InvalidParameterError) as e:
        build()
    assert e.value.name == name


def test_spec_strings_build_the_constructors_surfaces(tmp_path):
    from tripedal.surface import parse_surface

    assert parse_surface("boundary:0.01,0,0,0.33,0.88,0.01") == Surface.boundary(**BOUNDARY)
    assert parse_surface("uniform:0.4") == Surface.uniform(0.4)
    assert parse_surface("disc:0,0,0.2,0.3,0.9,0.01") == Surface.disc((0, 0), 0.2, 0.3, 0.9, 0.01)
    path = tmp_path / "t.csv"
    np.savetxt(path, np.full((2, 2), 0.5), delimiter=",")
    assert parse_surface(f"{path}@0,1,0,1") == Surface.grid(np.full((2, 2), 0.5), (0, 1, 0, 1))
    for bad in ["boundary:0,0,0.3", "wood:1", "boundary:a,b,c,d,e,f", f"{path}@0,1"]:
        with pytest.raises(InvalidParameterError) as e:
            parse_surface(bad, "--surface")
        assert e.value.name == "--surface"
    with pytest.raises(tripedal.DataFileError):
        parse_surface(f"{tmp_path / 'missing.csv'}@0,1,0,1")


def test_cli_refuses_a_bad_surface_before_any_work(capsys):
    from tripedal import cli

    for argv in (["follow", "--surface", "boundary:0,0,0"], ["virtual-robot", "--surface", "missing.csv@0,1,0,1"]):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 2
        assert "--surface" in capsys.readouterr().err
    assert cli.main(["follow", "--surface", "uniform:0.5", "--mu", "0.4", "--max-commands", "1"]) == 2
    assert "--mu" in capsys.readouterr().err


def test_cli_follow_walks_on_a_boundary(capsys):
    from tripedal import cli

    argv = ["follow", "--path", "rectangle:0.03,0.02", "--perfect", "--max-commands", "3", "--eps", "1e-3"]
    cli.main([*argv, "--surface", "boundary:0.01,0,0,0.33,0.88,0.01"])
    assert "on a boundary surface" in capsys.readouterr().out


def test_virtual_robot_physics_walks_on_its_surface():
    from tripedal.hardware.emulator import SimulatorPhysics

    surface = Surface.boundary(**BOUNDARY)
    on = SimulatorPhysics(surface=surface, seed=2)
    off = SimulatorPhysics(seed=2)
    start = on.state_at_centre(0.0, 0.0, 0.0)
    _, moved_on = on.command(start, (10, 30, -30), 1.0)
    _, moved_off = off.command(start, (10, 30, -30), 1.0)
    assert np.hypot(*(moved_on[-1, :2] - moved_off[-1, :2])) > 1e-3


def test_accuracy_sweep_across_a_boundary_differs_from_the_uniform_table():
    from tripedal import omnidirectional_accuracy

    thetas = (0.0, 90.0, 200.0)
    plain = omnidirectional_accuracy(thetas_deg=thetas, n_cycles=4, transient_cycles=1)
    uniform = omnidirectional_accuracy(thetas_deg=thetas, n_cycles=4, transient_cycles=1, surface=Surface.uniform(0.85))
    assert_same_build(uniform.theta_achieved_deg, plain.theta_achieved_deg, "a uniform table against the robot's own mu")
    across = omnidirectional_accuracy(thetas_deg=thetas, n_cycles=4, transient_cycles=1, surface=Surface.boundary(**BOUNDARY))
    assert np.max(np.abs(across.theta_achieved_deg - plain.theta_achieved_deg)) > 0.5


def _map_row_commands(gm, row, xi=0.4):
    """Commands as zone selection makes them (every alpha-limb, both signs), each moving exactly
    as the map's row says (direction and steady step per cycle), seen from a camera at heading xi."""
    from tripedal import CameraSample, select_amplitudes

    steady = gm.step_length_m[..., gm.transient_cycles :].mean(axis=2)
    for theta in (10.0, 130.0, 250.0, 290.0):
        amps = select_amplitudes(theta, gm)
        k = next(k for k in range(3) if amps[(k + 1) % 3] == 30.0 and amps[(k + 2) % 3] == -30.0)
        offset = float(np.interp(abs(amps[k]), gm.alphas_deg, gm.theta_deg[row]))
        step = float(np.interp(abs(amps[k]), gm.alphas_deg, steady[row]))
        body = math.radians(120.0 * k + (offset if amps[k] > 0 else -offset))
        yield amps, CameraSample(0.0, 0.0, 0.0, xi), CameraSample(1.0, step * math.cos(xi + body), step * math.sin(xi + body), xi)


def test_adaptive_selector_recovers_a_maps_own_friction_from_its_directions():
    from tripedal import CameraSample, default_gait_map
    from tripedal.selection import AdaptiveFrictionSelector

    gm = default_gait_map()
    selector = AdaptiveFrictionSelector(gm, window=4, theta_std_deg=1.0, step_std_fraction=None)
    row = 1  # mu 0.59
    assert np.allclose(selector.map_at(float(gm.mus[row])).theta_avg_deg, gm.theta_deg[row])
    start = CameraSample(0.0, 0.0, 0.0, 0.0)
    selector.observe((20.0, 30.0, -30.0), start, CameraSample(1.0, 0.3, 0.0, 0.0))  # from rest: left out
    for amps, begin, end in _map_row_commands(gm, row):
        selector.observe(amps, begin, end)
    assert selector.estimate() == pytest.approx(float(gm.mus[row]), abs=0.01)
    selector(45.0)
    assert selector.mu_history[-1] == pytest.approx(float(gm.mus[row]), abs=0.01)
    selector.clear()
    assert selector.estimate() is None and selector.mu_history == []


def test_step_lengths_carry_the_friction_when_directions_hardly_do():
    from tripedal import default_gait_map, estimate_mu

    gm = default_gait_map()
    steady = gm.step_length_m[..., gm.transient_cycles :].mean(axis=2)
    alphas = np.array([5.0, 10.0, 20.0])
    thetas = np.array([np.interp(alphas, gm.alphas_deg, gm.theta_deg[1])])[0]  # directions of mu 0.59
    steps = np.interp(alphas, gm.alphas_deg, steady[0])  # steps of mu 0.33
    by_steps = estimate_mu(alphas, thetas, gm, theta_std_deg=5.0, step_lengths_m=steps)
    assert by_steps.mu == pytest.approx(0.33, abs=0.05)
    assert by_steps.mu_std < estimate_mu(alphas, thetas, gm, theta_std_deg=5.0).mu_std
    own = estimate_mu(alphas, thetas, gm, theta_std_deg=5.0, step_lengths_m=np.interp(alphas, gm.alphas_deg, steady[1]))
    assert own.mu == pytest.approx(0.59, abs=0.01)
    with pytest.raises(InvalidParameterError, match="step_lengths_m"):
        estimate_mu(alphas, thetas, gm, step_lengths_m=[0.01, -0.01, 0.01])
    with pytest.raises(InvalidParameterError, match="step_std_fraction"):
        estimate_mu(alphas, thetas, gm, step_lengths_m=steps, step_std_fraction=0.0)


@pytest.mark.parametrize("continuous", [False, True])
def test_adaptive_pi_estimates_the_table_from_its_own_commands(continuous: bool):
    # against the maps of what the plant does: a stopping robot's commands start from rest (the
    # 1-cycle command map), a continuous robot's cycles are steady (the steady map)
    from tripedal import Controller, Imperfections, default_command_map, default_gait_map, follow_path
    from tripedal.paths import path_from_spec

    estimates = {}
    for mu in (0.33, 0.87):
        controller = Controller.pi(adaptive_friction=True, gait_map=default_gait_map() if continuous else default_command_map(1))
        plant = SimulatedPlant(Robot(), imperfections=Imperfections.none(), surface=Surface.uniform(mu), continuous=continuous)
        follow_path(plant, path_from_spec("rectangle:0.08,0.05"), controller, max_commands=14)
        assert controller.friction_selector is not None
        history = np.array(controller.friction_selector.mu_history)
        assert np.isnan(history[:4]).all(), "M_avg until the window holds 3 commands after the first"
        estimates[mu] = float(np.nanmedian(history))
    assert estimates[0.33] == pytest.approx(0.33, abs=0.02 if not continuous else 0.08)
    assert estimates[0.87] == pytest.approx(0.87, abs=0.02 if not continuous else 0.12)


def test_adaptive_friction_settings_are_checked():
    from tripedal import Controller, default_gait_map
    from tripedal.control import map_selector

    with pytest.raises(InvalidParameterError, match="select"):
        Controller.pi(select=map_selector(), adaptive_friction=True)
    with pytest.raises(InvalidParameterError, match="gait_map"):
        Controller.pi(gait_map=default_gait_map())
    with pytest.raises(InvalidParameterError, match="adaptive_friction"):
        Controller.pi(adaptive_friction="yes")
    with pytest.raises(InvalidParameterError, match="gait_map"):
        Controller.pi(adaptive_friction=True, gait_map=default_gait_map().for_mu(0))
    # The model-predictive follower has no such setting: it chooses among simulated candidates.
    with pytest.raises(InvalidParameterError, match=r"not a setting of Controller\.mpc"):
        Controller.mpc(adaptive_friction=True)
    assert Controller.pi().friction_selector is None


def test_cli_follow_selects_through_the_estimated_friction(capsys):
    from tripedal import cli

    argv = ["follow", "--path", "rectangle:0.03,0.02", "--perfect", "--max-commands", "5", "--eps", "1e-3", "--adaptive-friction"]
    cli.main([*argv, "--surface", "uniform:0.5"])
    assert "adaptive friction" in capsys.readouterr().out
    assert cli.main([*argv, "--controller", "basic"]) == 2
    assert "--adaptive-friction" in capsys.readouterr().err
    cli.main([*argv, "--escape-stalls"])
    assert "stall escape" in capsys.readouterr().out
    assert cli.main([*argv[:-1], "--escape-stalls", "--controller", "mpc"]) == 2
    assert "--escape-stalls" in capsys.readouterr().err
    knows = ["follow", "--path", "rectangle:0.03,0.02", "--perfect", "--max-commands", "2", "--controller", "mpc", "--mpc-knows-surface"]
    assert cli.main([*knows, "--surface", "boundary:0.01,0,0,0.33,0.88,0.005"]) == 1  # 2 commands do not complete it
    assert "predicting on the surface" in capsys.readouterr().out
    assert cli.main(knows) == 2
    assert "--mpc-knows-surface" in capsys.readouterr().err
