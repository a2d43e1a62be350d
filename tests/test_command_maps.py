"""Command maps: one command as the robot runs it (its cycles from rest, then the limbs still),
against direct simulation, its symmetry, the shipped maps, the file format, Monte-Carlo bands,
and that selecting through it sends the stopping plant where it is asked."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tripedal as tp
from tripedal.angles import signed_deg
from tripedal.command import HOST_GAP_S, CommandSpec
from tripedal.gait_map import (
    COMMAND_MAP_FILES,
    GaitMap,
    Uncertainty,
    build_gait_map,
    build_monte_carlo_map,
    command_map_path,
    default_command_map,
    default_gait_map,
)
from tripedal.plant import Imperfections, SimulatedPlant
from tripedal.selection import open_loop_commands, predicted_turn_deg, select_amplitudes

#: Across machines a last-bit difference in libm or NumPy moves a map built at rtol 1e-6 by up to
#: about 5e-4 deg and 2e-7 m (one ulp of a robot parameter, measured); these are 5x that.
THETA_TOL_DEG = 2.5e-3
STEP_TOL_M = 1e-6


@pytest.fixture(scope="module")
def two_cycle_map() -> GaitMap:
    return build_gait_map(mus=(0.33, 0.87), alphas_deg=[0.0, 10.0, 20.0, 30.0], per_command=CommandSpec(cycles=2), progress=False)


def _one_command(mu: float, amplitudes: tuple[float, float, float], cycles: int) -> tuple[float, float, float]:
    """Direction [deg], step [m] and turn [deg] of one command written out with simulate: the
    gait from rest for its cycles, then the limbs at zero for the host's gap."""
    robot = tp.Robot(mu=mu)
    moving = tp.simulate(robot, tp.Gait(amplitudes), float(cycles), t_eval=[float(cycles)]).raise_for_status()
    still = tp.simulate(
        robot, tp.Gait((0.0, 0.0, 0.0)), cycles + HOST_GAP_S, t_eval=[cycles + HOST_GAP_S], t0=float(cycles), state0=moving.state[-1]
    ).raise_for_status()
    x, y, _, _, xi, _ = still.state[-1]
    return math.degrees(math.atan2(y, x)), math.hypot(x, y), math.degrees(xi)


def test_a_command_map_is_one_command_from_rest_as_simulated_directly(two_cycle_map: GaitMap) -> None:
    gm = two_cycle_map
    assert gm.command == CommandSpec(cycles=2) and (gm.n_cycles, gm.transient_cycles) == (2, 0)
    assert gm.cycle_theta_deg.shape == gm.step_length_m.shape == (2, 4, 1)
    for i, mu in enumerate(gm.mus):
        for j, alpha in enumerate(gm.alphas_deg):
            theta, step, turn = _one_command(float(mu), (float(alpha), 30.0, -30.0), 2)
            assert gm.theta_deg[i, j] == pytest.approx(theta, abs=1e-9)
            # step and turn are stored per cycle, as in a steady map
            assert gm.step_length_m[i, j, 0] * 2 == pytest.approx(step, abs=1e-12)
            assert gm.heading_change_deg[i, j, 0] * 2 == pytest.approx(turn, abs=1e-9)
    np.testing.assert_allclose(gm.step_for(gm.alphas_deg), gm.step_length_m[..., 0].mean(axis=0) * 2)
    np.testing.assert_allclose(gm.turn_for(gm.alphas_deg), gm.heading_change_deg[..., 0].mean(axis=0) * 2)


def test_a_command_goes_elsewhere_than_the_steady_gait_and_turns_the_body(two_cycle_map: GaitMap) -> None:
    steady = build_gait_map(mus=(0.33, 0.87), alphas_deg=[0.0, 10.0, 20.0, 30.0], progress=False)
    # alpha 0 is the translation gait: straight at limb 1 and no turn, either way
    assert abs(two_cycle_map.theta_avg_deg[0]) < 1e-5 and abs(two_cycle_map.turn_for(0.0)) < 1e-5
    # from rest the first cycle goes much further towards limb 2 than the steady one
    assert np.all(two_cycle_map.theta_avg_deg[1:] - steady.theta_avg_deg[1:] > 5.0)
    assert np.all(two_cycle_map.turn_for([10.0, 20.0, 30.0]) < -2.0) and np.all(np.abs(steady.turn_for([10.0, 20.0, 30.0])) < 0.5)


def test_the_mirrored_gait_goes_to_the_mirrored_direction_with_the_opposite_turn() -> None:
    # [-alpha, 30, -30] is [alpha, 30, -30] mirrored about limb 1's axis (Table II, zone 6)
    theta, step, turn = _one_command(0.59, (15.0, 30.0, -30.0), 1)
    m_theta, m_step, m_turn = _one_command(0.59, (-15.0, 30.0, -30.0), 1)
    # (to the solver's tolerance: the mirrored run takes its own steps)
    assert m_theta == pytest.approx(-theta, abs=1e-4) and m_turn == pytest.approx(-turn, abs=1e-4) and m_step == pytest.approx(step, rel=1e-5)


@pytest.mark.parametrize("cycles", sorted(COMMAND_MAP_FILES))
def test_shipped_command_maps_equal_a_fresh_build_of_some_of_their_entries(cycles: int) -> None:
    shipped = default_command_map(cycles)
    assert command_map_path(cycles).is_file() and shipped.command == CommandSpec(cycles=cycles, gap_s=HOST_GAP_S)
    assert shipped.robot == tp.Robot() and shipped.mus.tolist() == [0.33, 0.59, 0.87] and shipped.alphas_deg.tolist() == list(range(31))
    picks = [3, 17, 30]
    fresh = build_gait_map(
        shipped.robot,
        mus=shipped.mus[1:2],  # type: ignore[arg-type]  # an array of mus is accepted where the annotation says a sequence
        alphas_deg=shipped.alphas_deg[picks],
        per_command=shipped.command,
        options=tp.SolverOptions(**shipped.options),
        progress=False,
    )
    np.testing.assert_allclose(fresh.theta_deg[0], shipped.theta_deg[1, picks], rtol=0, atol=THETA_TOL_DEG)
    np.testing.assert_allclose(fresh.step_length_m[0], shipped.step_length_m[1, picks], rtol=0, atol=STEP_TOL_M)
    np.testing.assert_allclose(fresh.heading_change_deg[0], shipped.heading_change_deg[1, picks], rtol=0, atol=THETA_TOL_DEG)


def test_only_the_shipped_cycles_have_a_shipped_command_map() -> None:
    with pytest.raises(tp.InvalidParameterError, match="per_command=CommandSpec"):
        default_command_map(3)
    assert default_command_map(2) is default_command_map(2)  # loaded once


def test_a_command_map_saves_its_spec_and_an_old_file_loads_as_a_steady_map(two_cycle_map: GaitMap, tmp_path: Path) -> None:
    path = two_cycle_map.save(tmp_path / "command.npz")
    loaded = GaitMap.load(path)
    assert loaded.equals(two_cycle_map) and loaded.command == CommandSpec(cycles=2)
    # a file written before command maps existed has no per_command in its settings
    with np.load(path) as data:
        contents = {k: data[k] for k in data.files}
    meta = json.loads(str(contents["__meta__"][()]))
    steady = build_gait_map(mus=(0.5, 0.7), alphas_deg=[0.0, 30.0], n_cycles=3, transient_cycles=1, progress=False)
    steady_file = steady.save(tmp_path / "steady.npz")
    with np.load(steady_file) as data:
        old = {k: data[k] for k in data.files}
    old_meta = json.loads(str(old["__meta__"][()]))
    del old_meta["per_command"]
    old["__meta__"] = np.array(json.dumps(old_meta))
    np.savez(tmp_path / "old.npz", **old)
    assert GaitMap.load(tmp_path / "old.npz").command is None
    # a malformed spec, or cycles that disagree with it, names the file
    for bad in ({"cycles": 0, "gap_s": 0.065}, {"cycles": 2}, {"cycles": 3, "gap_s": 0.065}):
        meta["per_command"] = bad
        contents["__meta__"] = np.array(json.dumps(meta))
        np.savez(tmp_path / "bad.npz", **contents)
        with pytest.raises(tp.DataFileError, match=r"bad\.npz"):
            GaitMap.load(tmp_path / "bad.npz")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(per_command=CommandSpec(), n_cycles=10), "n_cycles"),
        (dict(per_command=CommandSpec(), transient_cycles=0), "transient_cycles"),
        (dict(per_command=2), "per_command"),
    ],
)
def test_bad_command_map_builds_are_refused(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(tp.InvalidParameterError, match=match):
        build_gait_map(**kwargs)


@pytest.mark.parametrize("make, match", [(lambda: CommandSpec(cycles=0), "cycles"), (lambda: CommandSpec(gap_s=-1.0), "gap_s")])
def test_bad_command_specs(make: object, match: str) -> None:
    with pytest.raises(tp.InvalidParameterError, match=match):
        make()  # type: ignore[operator]


def test_a_monte_carlo_command_map_without_uncertainty_is_the_command_map(two_cycle_map: GaitMap) -> None:
    mc = build_monte_carlo_map(
        2, 0, Uncertainty(mu=None), robot=tp.Robot(mu=0.87), alphas_deg=[0.0, 10.0, 20.0, 30.0], per_command=CommandSpec(cycles=2), progress=False
    )
    assert mc.per_command == CommandSpec(cycles=2).as_dict() and mc.n_failed == 0
    for row in mc.theta_samples_deg:
        np.testing.assert_array_equal(row, two_cycle_map.theta_deg[1])
    np.testing.assert_array_equal(mc.step_length_m[0], two_cycle_map.step_length_m[1, :, 0])


@pytest.mark.parametrize("cycles", [1, 2])
def test_selecting_through_the_command_map_sends_the_stopping_plant_where_it_is_asked(cycles: int) -> None:
    # a perfect robot at mu 0.59 (one of the map's rows): the map of its own mu predicts each
    # command from rest up to the interpolation between whole-degree alphas; the steady map
    # sends it elsewhere
    command_map, steady_map = default_command_map(cycles).for_mu(1), default_gait_map().for_mu(1)

    def error(gm: GaitMap, theta: float) -> float:
        plant = SimulatedPlant(tp.Robot(mu=0.59), imperfections=Imperfections.none(), cycles_per_command=cycles, camera_rate=5.0)
        start, end = plant.observe(), plant.execute(select_amplitudes(theta, gm))[-1]
        went = math.degrees(math.atan2(end.y - start.y, end.x - start.x))
        return abs(signed_deg(went - theta))

    thetas = (20.0, 95.0, 170.0, 250.0, 340.0)  # in five of the six zones
    assert max(error(command_map, th) for th in thetas) < 0.1
    assert min(error(steady_map, th) for th in thetas) > 3.0


def test_open_loop_commands_corrected_for_the_known_turn_walk_straight() -> None:
    # 8 commands without feedback on a perfect stopping robot at mu 0.59, through the 2-cycle
    # map's own row: uncorrected, each command's turn (-4 deg here) bends the track; corrected,
    # each aims at the direction minus the turns before it and the track stays on the line
    gm = default_command_map(2).for_mu(1)

    def chord_deg(commands: list[tuple[float, ...]]) -> float:
        plant = SimulatedPlant(tp.Robot(mu=0.59), imperfections=Imperfections.none(), cycles_per_command=2, camera_rate=5.0)
        start = plant.observe()
        for a in commands:
            end = plant.execute(a)[-1]
        return math.degrees(math.atan2(end.y - start.y, end.x - start.x))

    turn = predicted_turn_deg(40.0, gm)
    assert turn == pytest.approx(float(gm.turn_for(float(gm.alpha_for(40.0)))))
    assert predicted_turn_deg(-40.0, gm) == pytest.approx(-turn) and turn < -3.0
    straight = open_loop_commands(40.0, 8, gm)
    assert straight[0] == select_amplitudes(40.0, gm) and straight[-1] != straight[0]
    assert abs(chord_deg(straight) - 40.0) < 0.5
    assert abs(chord_deg([select_amplitudes(40.0, gm)] * 8) - 40.0) > 10.0
