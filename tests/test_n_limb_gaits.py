"""Gaits, maps, selection, the plant and path following for robots of N limbs: the family's
symmetries, every direction reached for N = 4, 5, 6, the map file carrying N (and three-limb
files still loading), the plant's three-limb draws unchanged, ``follow --limbs 5`` completing."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import tripedal as tp
from tripedal import cli
from tripedal.angles import circular_mean_deg, signed_deg
from tripedal.control import Controller, follow_path
from tripedal.gait_map import GaitMap, MapSweep, MonteCarloGaitMap, Normal, Uncertainty, build_gait_map, build_monte_carlo_map, cycle_measures
from tripedal.gait_map.maps import default_map_path
from tripedal.gaits import (
    alpha_limb_for,
    amplitudes_for,
    family_amplitudes,
    family_text,
    limb_angles_deg,
    mirror_amplitudes,
    omnidirectional,
    rotate_amplitudes,
    rotation,
    zone_for,
)
from tripedal.paths import rectangle
from tripedal.plant import SimulatedPlant
from tripedal.selection import _map_frame, map_selector, select_amplitudes

#: A small map: enough alphas for linear interpolation to be within a fraction of a degree.
SMALL = MapSweep(alphas_deg=(0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0), n_cycles=4, transient_cycles=1, progress=False)
MU = 0.59


def achieved(robot: tp.Robot, amplitudes: list[tuple[float, ...]], cycles: int = 4, transient: int = 1) -> np.ndarray:
    """Direction [deg] of each gait from rest, as a map measures it (cycles after the transient)."""
    trajs = tp.simulate_batch(robot, [tp.Gait(a) for a in amplitudes], float(cycles), t_eval=np.arange(cycles + 1.0))
    assert all(tr.status == 0 for tr in trajs)
    theta, _, _ = cycle_measures(np.array([tr.state for tr in trajs]))
    return np.asarray(circular_mean_deg(theta[:, transient:]))


def test_three_limb_family_is_the_papers() -> None:
    for alpha in (0.0, 7.5, 30.0, -12.0):
        assert family_amplitudes(alpha) == (alpha, 30.0, -30.0)
        assert omnidirectional(alpha).amplitudes_deg == (alpha, 30.0, -30.0)
    assert mirror_amplitudes((10.0, 30.0, -30.0)) == (-10.0, 30.0, -30.0)
    assert rotate_amplitudes((10.0, 30.0, -30.0), 2) == (-30.0, 10.0, 30.0)
    assert limb_angles_deg(3) == (0.0, 120.0, 240.0)
    assert rotation(True).phases_deg == (0.0, 120.0, 240.0) and rotation(False).phases_deg == (180.0, 60.0, 300.0)
    assert family_text(3) == "[alpha, 30, -30]"


@pytest.mark.parametrize("n", [4, 5, 6, 7])
def test_family_and_its_images_per_limb_count(n: int) -> None:
    a = family_amplitudes(12.0, n)
    assert len(a) == n and max(abs(v) for v in a) == 30.0
    assert mirror_amplitudes(mirror_amplitudes(a)) == a
    assert rotate_amplitudes(a, 1) == a and rotate_amplitudes(rotate_amplitudes(a, 2), n) == a
    # Even counts: opposite limbs in anti-phase go nowhere, so the family has them otherwise.
    if n % 2 == 0:
        assert any(a[i] != -a[i + n // 2] for i in range(n // 2))
    assert limb_angles_deg(n)[1] == pytest.approx(360.0 / n)
    # 2N zones of 180/N deg: each limb owns the sector within half a spacing of it.
    spacing = 360.0 / n
    limb, offset = alpha_limb_for(spacing / 2.0, n)
    assert limb == 1 and offset == pytest.approx(spacing / 2.0)
    assert alpha_limb_for(spacing / 2.0 + 1.0, n)[0] == 2
    assert sorted({zone_for(t, n) for t in np.arange(1.0, 360.0, spacing / 4.0)}) == list(range(1, 2 * n + 1))
    # Rotation in place (clockwise): its mirror image turns the other way by the same angle.
    cw, ccw = rotation(True, n_limbs=n), rotation(False, n_limbs=n)
    robot = tp.Robot(n_limbs=n)
    turns = [np.degrees(tp.simulate(robot, g, 2.0).state[-1, 4]) for g in (cw, ccw)]
    assert turns[0] == pytest.approx(-turns[1], abs=1e-4) and turns[0] < -1.0  # mirror images to the solver tolerance


def test_amplitudes_for_mirrors_and_rotates_the_family() -> None:
    for n in (4, 5, 6):
        spacing = 360.0 / n
        up = amplitudes_for(2 * spacing + 10.0, lambda offset: offset / 3.0, n_limbs=n)
        assert up == rotate_amplitudes(family_amplitudes(10.0 / 3.0, n), 3)
        down = amplitudes_for(2 * spacing - 10.0, lambda offset: offset / 3.0, n_limbs=n)
        assert down == rotate_amplitudes(mirror_amplitudes(family_amplitudes(10.0 / 3.0, n)), 3)


@pytest.mark.parametrize("n", [4, 5, 6])
def test_n_limb_map_reaches_every_direction(n: int) -> None:
    """The family's map covers its zone (0 to 180/N deg) and the selected gaits go where they are
    sent on the robot the map was built for: every 20 deg, within 2 deg."""
    robot = tp.Robot(n_limbs=n, mu=MU)
    gm = build_gait_map(tp.Robot(n_limbs=n), mus=[MU], sweep=SMALL)
    assert gm.n_limbs == n and gm.zone_half_width_deg == pytest.approx(180.0 / n)
    assert gm.theta_avg_deg[0] <= 0.5 and gm.theta_avg_deg[-1] >= 180.0 / n - 0.5
    assert np.all(np.diff(gm.theta_avg_deg) > 0.0)
    select = map_selector(gm, tolerance_deg=0.5)
    commands = np.arange(0.0, 360.0, 20.0)
    got = achieved(robot, [select(float(c)) for c in commands])
    assert np.max(np.abs(signed_deg(got - commands))) < 2.0
    # Unlike the three-limb pattern carried over to even N: opposite limbs in anti-phase, its
    # motion is its own half-turn image half a cycle later, so once steady it goes nowhere.
    if n % 2 == 0:
        carried = tuple(30.0 * float(np.sign(np.round(np.sin(np.radians(b)), 12))) for b in limb_angles_deg(n))
        tr = tp.simulate(robot, tp.Gait(carried), 6.0, t_eval=[3.0, 6.0])
        assert np.hypot(*(tr.state[1, :2] - tr.state[0, :2])) < 1e-5


def test_five_limb_map_saved_loaded_and_selected(tmp_path: Path) -> None:
    gm = build_gait_map(tp.Robot(n_limbs=5), mus=[0.33, 0.87], sweep=SMALL)
    path = gm.save(tmp_path / "five.npz")
    with zipfile.ZipFile(path) as z:
        meta = json.loads(np.load(z.open("__meta__.npy")).item())
    assert meta["robot"]["n_limbs"] == 5
    loaded = GaitMap.load(path)
    assert loaded.equals(gm) and loaded.n_limbs == 5
    a = select_amplitudes(100.0, loaded)
    assert len(a) == 5
    # Limb 2 (72 deg) is nearest; 28 deg CCW of it: the family rotated to limb 2.
    assert a == rotate_amplitudes(family_amplitudes(float(loaded.alpha_for(28.0)), 5), 2)
    # The adaptive selector reads its observations back into the map's frame.
    alpha, theta = _map_frame(a, 100.0, loaded.amplitude_deg)  # type: ignore[misc]
    assert alpha == pytest.approx(float(loaded.alpha_for(28.0))) and theta == pytest.approx(28.0)
    mirrored = select_amplitudes(60.0, loaded)
    alpha, theta = _map_frame(mirrored, 60.0, loaded.amplitude_deg)  # type: ignore[misc]
    assert alpha == pytest.approx(float(loaded.alpha_for(12.0))) and theta == pytest.approx(12.0)


def test_three_limb_map_files_still_load() -> None:
    """The shipped maps were written before robots had a limb count: their robot has none."""
    with zipfile.ZipFile(default_map_path()) as z:
        meta = json.loads(np.load(z.open("__meta__.npy")).item())
    assert "n_limbs" not in meta["robot"]
    gm = GaitMap.load(default_map_path())
    assert gm.n_limbs == 3 and select_amplitudes(100.0, gm) == select_amplitudes(100.0)


def test_five_limb_monte_carlo_map(tmp_path: Path) -> None:
    unc = Uncertainty(mu=Normal(0.85, 0.04), amplitude_error_deg=Normal(0.0, 1.0))
    mc = build_monte_carlo_map(2, 7, unc, robot=tp.Robot(n_limbs=5), alphas_deg=(0.0, 30.0), n_cycles=3, transient_cycles=1, progress=False)
    assert mc.sample_amplitude_error_deg.shape == (2, 5) and mc.n_failed == 0
    loaded = MonteCarloGaitMap.load(mc.save(tmp_path / "mc5.npz"))
    assert loaded.equals(mc) and loaded.robot.n_limbs == 5
    # Three limbs draw their three errors after the fields, as always: the first three of five are not theirs.
    mc3 = build_monte_carlo_map(2, 7, unc, alphas_deg=(0.0,), n_cycles=3, transient_cycles=1, progress=False)
    assert mc3.sample_amplitude_error_deg.shape == (2, 3)
    np.testing.assert_array_equal(mc3.sample_mu, mc.sample_mu)


def test_plant_draws_per_limb_and_keeps_the_three_limb_draws() -> None:
    """N values per per-limb draw from the one robot stream, in the order gains, offsets, lag, mu,
    then the centre of mass: the three-limb plant draws what it always drew."""
    imp = tp.Imperfections()
    for n in (3, 5):
        plant = SimulatedPlant(tp.Robot(n_limbs=n), imperfections=imp, seed=11)
        rng = np.random.default_rng(np.random.SeedSequence(11).spawn(3)[0])
        z = [rng.standard_normal(n) for _ in range(4)]
        com = rng.standard_normal(2) * imp.com_offset_sd_m
        d = plant.drawn
        np.testing.assert_array_equal(d.gains, 1.0 + imp.amplitude_gain_sd * z[0])
        np.testing.assert_array_equal(d.offsets_deg, imp.amplitude_offset_sd_deg * z[1])
        np.testing.assert_array_equal(d.mu, np.maximum(0.85 * (1.0 + imp.mu_spread * z[3]), 0.05 * 0.85))
        assert d.com_offset == (com[0], com[1]) and len(plant.gait([0.0] * n).amplitudes_deg) == n
    with pytest.raises(tp.InvalidParameterError, match="amplitudes_deg"):
        SimulatedPlant(tp.Robot(n_limbs=5)).execute((0.0, 30.0, -30.0))


def test_five_limb_robot_follows_the_rectangle_with_pi_and_mpc() -> None:
    robot = tp.Robot(n_limbs=5)
    select = map_selector(build_gait_map(robot, sweep=SMALL), tolerance_deg=1.0)
    for controller in (Controller.pi(select=select), Controller.mpc(select, robot=robot, direction_step_deg=20.0)):
        result = follow_path(SimulatedPlant(robot, seed=1), rectangle(), controller)
        assert result.completed, result.message
        assert all(len(c.step.amplitudes_deg) == 5 for c in result.commands)


def test_cli_gait_map_follow_and_simulate_with_limbs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "five.npz"
    code = cli.main(["gait-map", "--limbs", "5", "--mu", "0.59", "--alphas", "0:30:15", "--cycles", "3", "--transient", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "[alpha, 30, 30, -30, -30]" in text and "5 limbs" in text
    assert GaitMap.load(out).n_limbs == 5
    assert cli.main(["follow", "--limbs", "5", "--seed", "2"]) == 0
    assert "completed" in capsys.readouterr().out
    assert cli.main(["follow", "--limbs", "4", "--map", str(out)]) == 2
    assert "5-limb robot" in capsys.readouterr().err
    assert cli.main(["simulate", "--limbs", "4", "--cycles", "1", "--samples-per-cycle", "2", "--amplitudes", "0,30,-30,30"]) == 0
    capsys.readouterr()
    assert cli.main(["simulate", "--limbs", "4", "--cycles", "1", "--amplitudes", "0,30,-30"]) == 2
    assert "--amplitudes" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exited:
        cli.main(["gait-map", "--limbs", "13"])
    assert exited.value.code == 2 and "3 to 12" in capsys.readouterr().err
