"""Tables of two materials: the map per material, the stall at a boundary and its escape, and
the mixed-table experiment on a small setting."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from determinism import assert_same_build
from tripedal import CameraSample, Controller, InvalidParameterError, Robot, Surface
from tripedal.gait_map import build_gait_map
from tripedal.mixed_table import MixedTableSettings, boundary_sweep, mixed_table

ALPHAS = (0.0, 10.0, 20.0, 30.0)


def test_a_map_on_a_surface_has_one_row_per_material_equal_to_the_map_at_that_mu():
    table = Surface.boundary(point=(0.04, 0.0), normal_deg=0.0, mu_before=0.88, mu_after=0.33, width=0.005)
    on_table = build_gait_map(surface=table, alphas_deg=ALPHAS, n_cycles=4, transient_cycles=1)
    plain = build_gait_map(mus=(0.33, 0.88), alphas_deg=ALPHAS, n_cycles=4, transient_cycles=1)
    assert on_table.mus.tolist() == [0.33, 0.88]
    assert_same_build(on_table.theta_deg, plain.theta_deg, "a row of the table's map against the map at that mu")
    # Per-limb material factors are part of the table: they move the map.
    scaled = build_gait_map(surface=table.with_material((1.0, 1.2, 0.9)), alphas_deg=ALPHAS, n_cycles=4, transient_cycles=1)
    assert np.max(np.abs(scaled.theta_deg - plain.theta_deg)) > 1.0
    with pytest.raises(InvalidParameterError, match="mus"):
        build_gait_map(surface=table, mus=(0.3, 0.5))
    with pytest.raises(InvalidParameterError, match="mu"):
        build_gait_map(Robot(mu=0.5), surface=table)


def test_materials_and_coefficients_of_every_kind():
    line = Surface.boundary(point=(0.01, 0.0), normal_deg=0.0, mu_before=0.33, mu_after=0.88, width=0.01)
    assert line.materials() == (0.33, 0.88)
    assert Surface.uniform(0.5).materials() == (0.5,)
    assert Surface.disc((0, 0), 0.1, 0.9, 0.3, 0.01).materials() == (0.3, 0.9)
    assert Surface.polygon([(0, 0), (1, 0), (0, 1)], 0.2, 0.6, 0.01).materials() == (0.2, 0.6)
    assert Surface.grid([[0.3, 0.3], [0.9, 0.3]], (0, 1, 0, 1)).materials() == (0.3, 0.9)
    with pytest.raises(InvalidParameterError, match="materials"):
        Surface.grid(np.linspace(0.1, 0.9, 20).reshape(4, 5), (0, 1, 0, 1)).materials()
    # The simulator's coefficient against the documented tanh edge.
    xs = np.linspace(-0.05, 0.07, 13)
    expected = 0.33 + 0.55 * (1.0 + np.tanh((xs - 0.01) / 0.01)) / 2.0
    assert np.allclose(line.mu_at(np.column_stack([xs, np.zeros_like(xs)])), expected, rtol=1e-14, atol=1e-14)
    assert float(line.mu_at((0.01, 5.0))) == pytest.approx(0.605)
    for bad in ([1.0, math.nan], [[1.0, 2.0, 3.0]], "here"):
        with pytest.raises(InvalidParameterError, match="points"):
            line.mu_at(bad)


def test_translation_gaits_cross_a_boundary_where_omnidirectional_gaits_stall():
    sweep = boundary_sweep(directions_deg=(0.0, 45.0), pairs=((0.33, 0.88), (0.88, 0.33)), cycles=20)
    for row, alone in zip(sweep.travelled_m, sweep.uniform_m):
        assert row[0] > sweep.distance_m + 0.05, "the translation gait walks on past the line"
        assert 0.0 < row[1] < sweep.distance_m, "the 45 deg gait stops before it"
        assert alone[1] > sweep.distance_m, "on one material the 45 deg gait would have passed it"
    with pytest.raises(InvalidParameterError, match="pairs"):
        boundary_sweep(pairs=((0.3, -1.0),))


def _pose(x: float, y: float, t: float = 0.0) -> CameraSample:
    return CameraSample(t, x, y, 0.0)


def test_a_stalled_robot_escapes_with_the_translation_gait_nearest_the_target():
    controller = Controller.pi(escape_stalls=True, stall_window=3)
    controller.reset()
    target = (0.1, 0.02)  # 11 deg from limb 1's direction, 49 deg past the alpha gait's zone edge
    chosen = [controller.step(_pose(0.0, 0.0, k), (0.0, 0.0), target, 0, 1.0).amplitudes_deg for k in range(8)]
    assert all(a[0] != 0.0 for a in chosen[:3]), "gait selection while progress is still unknown"
    assert chosen[3] == chosen[4] == chosen[5] == (0.0, 30.0, -30.0), "three commands towards limb 1"
    assert chosen[6][0] != 0.0, "then selection again"
    # A robot that makes progress never escapes, nor does one whose target just changed.
    moving = Controller.pi(escape_stalls=True)
    moving.reset()
    for k in range(8):
        step = moving.step(_pose(0.01 * k, 0.0, k), (0.0, 0.0), target, 0, 1.0)
        assert step.amplitudes_deg[0] != 0.0
    switching = Controller.pi(escape_stalls=True)
    switching.reset()
    for k in range(8):
        assert switching.step(_pose(0.0, 0.0, k), (0.0, 0.0), target, k % 2, 1.0).amplitudes_deg[0] != 0.0
    with pytest.raises(InvalidParameterError, match="stall_window"):
        Controller.pi(stall_window=0)
    with pytest.raises(InvalidParameterError, match="stall_progress_m"):
        Controller.pi(stall_progress_m=-1.0)
    with pytest.raises(InvalidParameterError, match="escape_stalls"):
        Controller.mpc(escape_stalls=True)


def test_mixed_table_experiment_on_a_small_setting(tmp_path):
    settings = MixedTableSettings(seeds=1, tables=("polymer", "boundary_y"), controllers=("pi", "pi_escape"), max_commands=40)
    result = mixed_table(settings)
    assert len(result.runs) == 4
    polymer = result.summary("polymer", "pi")
    assert polymer["completed_runs"] == 1 and 5.0 < polymer["completion_s"] < 30.0
    text = result.table()
    assert "boundary y = h/2" in text and "PI, M_avg + escape" in text
    doc = json.loads(result.write_json(tmp_path / "mixed.json").read_text())
    assert set(doc["tables"]) == {"polymer", "boundary_y"} and len(doc["runs"]) == 4
    fig = result.figure(tmp_path / "mixed.png")
    assert (tmp_path / "mixed.png").stat().st_size > 10_000 and fig is not None
    with pytest.raises(InvalidParameterError, match="tables"):
        MixedTableSettings(tables=("carpet",))
    with pytest.raises(InvalidParameterError, match="controllers"):
        MixedTableSettings(controllers=())


def test_the_mpc_predicts_on_the_table_it_is_given():
    from tripedal.control import MPCSettings

    pose = CameraSample(0.0, 0.0, 0.0, 0.0)
    plain = Controller.mpc(estimate_wind=False)
    same = Controller.mpc(estimate_wind=False, surface=Surface.uniform(Robot().mu))  # type: ignore[arg-type]  # the default robot's mu is one number
    for c in (plain, same):
        c.reset()
    # A uniform table of the robot's own mu is the robot without a table, decision for decision.
    assert plain.step(pose, (0.0, 0.0), (0.1, 0.03), 0, 1.0) == same.step(pose, (0.0, 0.0), (0.1, 0.03), 0, 1.0)
    slippery = Controller.mpc(estimate_wind=False, surface=Surface.uniform(0.05))
    slippery.reset()
    slippery.step(pose, (0.0, 0.0), (0.1, 0.03), 0, 1.0)
    assert not np.allclose(slippery._velocity, plain._velocity), "the predictions ran on the table"
    with pytest.raises(InvalidParameterError, match="mu"):
        Controller.mpc(robot=Robot(mu=0.5), surface=Surface.uniform(0.5))
    with pytest.raises(InvalidParameterError, match="surface"):
        MPCSettings(surface="sandpaper")  # type: ignore[arg-type]
