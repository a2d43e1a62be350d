# Kinematics' optional arrays (forces, slip, wind) are set in every drawing these tests make,
# and each artist they read is drawn.
# mypy: disable-error-code="index, union-attr, operator, arg-type, list-item"
"""The robot drawing and the animation: the drawn geometry and forces are the model's, and the
GIF's frames show the robot moving the way the simulation moved."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PIL import Image

import tripedal as tp
from tripedal import _core, drawing
from tripedal.model import _problem

ROBOT = tp.Robot(com_offset=(0.004, -0.002), mu=(0.8, 0.85, 0.9))
GAIT = tp.Gait((10, 30, -30), phases_deg=(0, 20, 40), offsets_deg=(2, 0, -3))


@pytest.fixture(scope="module")
def traj() -> tp.Trajectory:
    return tp.simulate(ROBOT, GAIT, 2.0, t_eval=np.linspace(0, 2, 201))


def test_kinematics_reproduce_the_cores_contacts_normal_forces_and_accelerations(traj) -> None:
    kin = drawing.kinematics(traj, ROBOT, GAIT)
    # The drawing runs the integrator's own functions on the trajectory's own rows.
    np.testing.assert_array_equal(kin.contacts, traj.contacts)
    np.testing.assert_array_equal(kin.normal_forces, traj.normal_forces)
    problem = _problem(ROBOT, GAIT, 2.0, None, None, None)
    for k in range(0, len(traj.t), 13):
        dz, _ = _core.derivative(problem, traj.t[k], traj.state[k])
        force = kin.friction[k].sum(axis=0)
        d, f = kin.contacts[k] - kin.com[k], kin.friction[k]
        torque = (d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0]).sum()
        np.testing.assert_allclose(force, ROBOT.mass * np.array(dz[2:4]), atol=1e-9)
        np.testing.assert_allclose(torque, ROBOT.inertia * dz[5], atol=1e-9)


def test_sticking_feet_have_slip_speed_below_the_threshold(traj) -> None:
    kin = drawing.kinematics(traj, ROBOT, GAIT)
    speed = np.linalg.norm(kin.slip_velocity, axis=-1)
    assert kin.sticking.any() and (~kin.sticking).any()
    assert np.all(speed[kin.sticking] < 3 * ROBOT.friction_eps)
    assert np.all(speed[~kin.sticking] >= 3 * ROBOT.friction_eps)


def _without_problem(traj: tp.Trajectory) -> tp.Trajectory:
    return dataclasses.replace(traj, source=None)


def test_without_the_gait_limb_angles_come_from_the_contacts(traj) -> None:
    exact = drawing.kinematics(traj, ROBOT, GAIT)
    approx = drawing.kinematics(_without_problem(traj), ROBOT)
    np.testing.assert_allclose(approx.limb_angles, exact.limb_angles, atol=1e-9)
    np.testing.assert_allclose(approx.contacts, exact.contacts, atol=1e-12)
    # Contact velocities from finite differences of the samples: the forces roughly the model's.
    np.testing.assert_allclose(approx.normal_forces, exact.normal_forces, rtol=1e-9)
    sliding = np.linalg.norm(exact.slip_velocity, axis=-1) > 0.01  # well above the differences' error
    assert sliding.any()
    np.testing.assert_allclose(approx.friction[sliding], exact.friction[sliding], atol=0.05 * ROBOT.mass * ROBOT.gravity)


def test_between_samples_a_run_that_knows_its_problem_is_drawn_from_its_continuous_extension(traj) -> None:
    times = [0.505, 1.0, 1.2345]
    kin = drawing.kinematics(traj, times=times)
    states = traj.sol(times)
    np.testing.assert_array_equal(kin.com, states[:, 0:2])
    np.testing.assert_array_equal(kin.heading, states[:, 4])
    exact = tp.kinematics_at(ROBOT, GAIT, times, states)
    np.testing.assert_array_equal(kin.contacts, exact.contacts)
    np.testing.assert_array_equal(kin.friction, exact.friction)
    limb = kin.contacts[0] - kin.hinges[0]
    np.testing.assert_allclose(np.linalg.norm(limb, axis=1), ROBOT.limb_length, rtol=1e-12)


def test_between_samples_a_run_without_its_problem_is_interpolated_linearly(traj) -> None:
    kin = drawing.kinematics(_without_problem(traj), ROBOT, GAIT, times=[0.505])
    np.testing.assert_allclose(kin.com[0], 0.5 * (traj.state[50, :2] + traj.state[51, :2]), rtol=1e-12)
    limb = kin.contacts[0] - kin.hinges[0]
    np.testing.assert_allclose(np.linalg.norm(limb, axis=1), ROBOT.limb_length, rtol=1e-12)


def test_a_run_on_a_surface_is_drawn_with_the_surfaces_friction() -> None:
    surface = tp.Surface.boundary(point=(0.005, 0.0), normal_deg=0.0, mu_before=0.3, mu_after=0.9, width=0.002)
    run = tp.simulate(tp.Robot(), GAIT, 1.0, t_eval=np.linspace(0, 1, 21), surface=surface)
    kin = drawing.kinematics(run)
    mu = surface.mu_at(kin.contacts.reshape(-1, 2)).reshape(kin.normal_forces.shape)
    sliding = np.linalg.norm(kin.slip_velocity, axis=-1) > 1e-3  # where |F| = mu N to 1e-6
    assert sliding.any()
    np.testing.assert_allclose(np.linalg.norm(kin.friction, axis=-1)[sliding], (mu * kin.normal_forces)[sliding], rtol=1e-6)


def test_times_outside_the_run_are_refused(traj) -> None:
    with pytest.raises(tp.InvalidParameterError, match="within the trajectory"):
        drawing.kinematics(traj, ROBOT, GAIT, times=[2.5])


def _body_centroid(frame: Image.Image) -> np.ndarray:
    rgb = np.asarray(frame.convert("RGB"), dtype=int)
    target = np.array([int(drawing.BODY_COLOR[i : i + 2], 16) for i in (1, 3, 5)])
    rows, cols = np.nonzero(np.abs(rgb - target).sum(axis=-1) < 30)
    assert len(rows) > 50, "the body is visible"
    return np.array([cols.mean(), rows.mean()])


@pytest.mark.parametrize("direction_deg", [0.0, 120.0])
def test_gif_frames_show_the_body_moving_with_the_simulation(tmp_path, direction_deg) -> None:
    # The translation gait walks towards the idle limb; rotating the start heading turns the walk.
    xi0 = np.radians(direction_deg)
    traj = tp.simulate(tp.Robot(), tp.Gait((0, 30, -30)), 4.0, t_eval=np.linspace(0, 4, 401), state0=[0, 0, 0, 0, xi0, 0])
    stats = traj.animate(tmp_path / "run.gif", gait=tp.Gait((0, 30, -30)), fps=5, dpi=50)
    assert stats.frames == 21  # one every 0.2 s from 0 to 4 s
    with Image.open(stats.path) as gif:
        assert gif.n_frames == 21  # type: ignore[attr-defined, unused-ignore]  # a GIF's frame count (typed in newer Pillow)
        gif.seek(0)
        first = _body_centroid(gif)
        gif.seek(gif.n_frames - 1)  # type: ignore[attr-defined, unused-ignore]  # a GIF's frame count (typed in newer Pillow)
        last = _body_centroid(gif)
    moved_px = (last - first) * np.array([1.0, -1.0])  # image rows grow downwards
    moved_m = traj.position[-1] - traj.position[0]
    cos = moved_px @ moved_m / (np.linalg.norm(moved_px) * np.linalg.norm(moved_m))
    assert np.linalg.norm(moved_px) > 5
    assert cos > 0.98


def test_animation_refuses_unknown_endings_and_explains_missing_ffmpeg(traj, tmp_path, monkeypatch) -> None:
    with pytest.raises(tp.InvalidParameterError, match=r"\.gif or \.mp4"):
        traj.animate(tmp_path / "run.avi", ROBOT, GAIT)
    monkeypatch.setattr(drawing.animation, "ffmpeg_executable", lambda: None)
    with pytest.raises(RuntimeError, match="needs ffmpeg"):
        traj.animate(tmp_path / "run.mp4", ROBOT, GAIT)
    assert not (tmp_path / "run.mp4").exists()


@pytest.mark.skipif(drawing.ffmpeg_executable() is None, reason="no ffmpeg here (nor imageio-ffmpeg)")
def test_mp4_has_the_frames_of_the_gif(traj, tmp_path) -> None:
    import subprocess

    stats = traj.animate(tmp_path / "run.mp4", ROBOT, GAIT, fps=10, dpi=50)
    assert stats.frames == 21
    # ffmpeg decodes the whole file and reports the frames it found.
    probe = subprocess.run([drawing.ffmpeg_executable(), "-i", str(stats.path), "-f", "null", "-"], capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0
    assert f"frame={stats.frames}" in probe.stderr.replace(" ", "")


def test_follow_animation_has_one_frame_per_step_of_robot_time(tmp_path) -> None:
    from tripedal.control import Controller, follow_path
    from tripedal.paths import rectangle
    from tripedal.plant import Imperfections, SimulatedPlant

    plant = SimulatedPlant(tp.Robot(friction_eps=1e-3), None, Imperfections.none(), 0)
    result = follow_path(plant, rectangle(0.03, 0.02), Controller.pi(), max_commands=3)
    stats = result.animate(tmp_path / "follow.gif", fps=4, speed=2.0, dpi=40)
    span = result.samples[-1, 0] - result.samples[0, 0]
    assert stats.frames == int(np.floor(span / 0.5 + 1e-9)) + 1
    with Image.open(stats.path) as gif:
        assert gif.n_frames == stats.frames  # type: ignore[attr-defined, unused-ignore]  # a GIF's frame count (typed in newer Pillow)


def test_draw_robot_returns_axes_with_the_robot(traj) -> None:
    ax = traj.draw(1.0, ROBOT, GAIT)
    assert ax.get_xlabel() == "x [cm]"
    assert len(ax.patches) == 1  # the body
    assert "t =   1.00 s" in [t.get_text() for t in ax.texts]


def test_feet_area_follows_the_normal_forces_and_arrows_the_friction(traj) -> None:
    from matplotlib.figure import Figure

    kin = drawing.kinematics(traj, ROBOT, GAIT, tp.Wind(speed=4.0, direction_deg=30.0))
    artist = drawing.RobotArtist(Figure().add_subplot(), kin, robot=ROBOT)
    k = 57
    artist.update(k)
    share = kin.normal_forces[k] / (kin.weight / 3)
    np.testing.assert_allclose(artist.feet.get_sizes(), artist.marker_area * share)
    u, v = artist.quiver.U, artist.quiver.V
    f = kin.friction[k]
    np.testing.assert_allclose(np.arctan2(v, u), np.arctan2(f[:, 1], f[:, 0]))
    colours = [tuple(c) for c in artist.feet.get_facecolors()]  # type: ignore[attr-defined]  # a PathCollection's
    from matplotlib.colors import to_rgba

    assert colours == [to_rgba(drawing.STICK_COLOR if s else drawing.SLIP_COLOR) for s in kin.sticking[k]]
    tail, tip = np.array(artist.wind.get_position()), np.array(artist.wind.xy)
    np.testing.assert_allclose(np.degrees(np.arctan2(*(tip - tail)[::-1])), 30.0)
    assert artist.wind_text.get_text() == "wind 4.0 m/s"


def test_animation_inputs_are_checked_before_drawing(traj, tmp_path) -> None:
    with pytest.raises(tp.InvalidParameterError, match="fps"):
        traj.animate(tmp_path / "a.gif", ROBOT, GAIT, fps=0)
    with pytest.raises(tp.InvalidParameterError, match="speed"):
        traj.animate(tmp_path / "a.gif", ROBOT, GAIT, speed=-1.0)
    with pytest.raises(tp.InvalidParameterError, match=f"at most {drawing.MAX_FRAMES} frames"):
        traj.animate(tmp_path / "a.gif", ROBOT, GAIT, fps=1000, speed=0.1)
    with pytest.raises(tp.InvalidParameterError, match="gait"):
        traj.animate(tmp_path / "a.gif", ROBOT, "not a gait")
    assert list(tmp_path.iterdir()) == []
