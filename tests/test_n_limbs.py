"""The facade for robots of 3..12 limbs: ``Robot(n_limbs=...)`` and its per-limb fields,
gaits of N values, the counts checked against each other by name, N-column results, files and
tables, and the three-limb numbers unchanged.

The stored rows below were printed (repr) by the three-limb build that preceded robots of other
limb counts; every three-limb call must still give them, whether the robot says
``n_limbs=3`` or not.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest

import tripedal as tp
from cli_run import run_cli

T_EVAL = np.array([0.25, 0.5, 1.0, 1.5, 2.0])

#: x [m], y [m], heading [rad] and the three normal forces [N] at T_EVAL.
THREE_LIMB_ROWS: dict[str, list[tuple[float, ...]]] = {
    "translation_bdf": [
        (0.006038302419240578, 3.096408031539298e-13, -1.2339771209931941e-11, 3.645449117681695, 2.532915441159152, 2.5329154411591537),
        (0.003115966210998666, 8.19318869877275e-13, 1.0535107386731492e-09, 2.90376, 2.903759999999999, 2.9037600000000006),
        (0.006233654776906972, 8.728295047793209e-10, -2.1862631083047577e-08, 2.90376, 2.9037599999999992, 2.90376),
        (0.01716836080492439, 6.330807454415895e-10, -2.1848517945484388e-08, 2.9037600000000006, 2.90376, 2.9037600000000006),
        (0.020286206794397948, 5.613244581583083e-10, -2.176289319921805e-08, 2.90376, 2.90376, 2.903760000000001),
    ],
    "rotation_rk45_wind": [
        (0.008985409884095687, -0.004141205164603524, -0.03971886047303886, 3.04762577841152, 2.723256832451434, 2.940397389137046),
        (0.009633816615104908, -0.005675156945605535, 0.23597590140600247, 3.033555734726029, 2.5707794467479537, 3.106944818526017),
        (-0.0037787089631558806, 0.0015065777286012063, -0.033224516504860496, 2.7766548261368347, 3.1820152906115515, 2.752609883251614),
        (0.0051788496477025185, -0.004929873804350906, 0.19688778280565322, 3.0335557347260296, 2.570779446747954, 3.106944818526017),
        (-0.007944309345902883, 0.0027711693152521135, -0.07230070926540542, 2.7766548261368342, 3.1820152906115515, 2.7526098832516137),
    ],
    "offcentre_auto": [
        (0.01196269844468407, -0.01837429898518627, -0.03888342612630703, 3.824570738862177, 1.1457594082257179, 3.740949852912106),
        (-0.009417834033532996, 0.009286394777115053, -0.21727275826334944, 2.9989813610807974, 2.841072475323505, 2.871226163595697),
        (-0.009300294902859605, 0.006783556363338103, 0.007185615510944235, 3.11653851640856, 2.414462891501622, 3.1802785920898167),
        (-0.013941673369451084, 0.010953613389682149, -0.18385067204710226, 2.998981361080798, 2.841072475323505, 2.8712261635956975),
        (-0.013743668220046239, 0.008460117607831883, 0.040593919425442326, 3.1165385164085597, 2.414462891501624, 3.180278592089817),
    ],
}


def _three_limb_case(name: str, **robot_fields: Any) -> tuple[tp.Robot, tp.Gait, Any, tp.SolverOptions]:
    if name == "translation_bdf":
        return tp.Robot(**robot_fields), tp.Gait((0, 30, -30)), None, tp.SolverOptions(method="bdf")
    if name == "rotation_rk45_wind":
        return (
            tp.Robot(mu=(0.8, 0.85, 0.9), **robot_fields),
            tp.Gait((20, 20, 20), phases_deg=(0, 30, 60)),
            tp.Wind(speed=1.5, direction_deg=40.0),
            tp.SolverOptions(method="rk45", rtol=1e-3, atol=1e-6),
        )
    robot = tp.Robot(mu=(0.7, 0.9, 0.85), com_offset=(0.004, -0.002), **robot_fields)
    gait = tp.Gait((25, -10, 35), phases_deg=(0, 90, 200), offsets_deg=(5, -5, 0), harmonics=((2, 2, 5.0, 30.0),))
    return robot, gait, tp.Wind(speed=0.8, direction_deg=-120.0), tp.SolverOptions()


@pytest.mark.parametrize("name", sorted(THREE_LIMB_ROWS))
@pytest.mark.parametrize("explicit", [False, True])
def test_three_limb_runs_give_the_numbers_of_the_three_limb_build(name: str, explicit: bool) -> None:
    robot, gait, wind, options = _three_limb_case(name, **({"n_limbs": 3} if explicit else {}))
    traj = tp.simulate(robot, gait, 2.0, t_eval=T_EVAL, wind=wind, options=options)
    assert traj.status == 0, traj.message
    got = np.column_stack([traj.state[:, 0], traj.state[:, 1], traj.state[:, 4], traj.normal_forces])
    stored = np.array(THREE_LIMB_ROWS[name])
    np.testing.assert_allclose(got[:, :2], stored[:, :2], rtol=0, atol=1e-12)  # [m]
    np.testing.assert_allclose(got[:, 2], stored[:, 2], rtol=0, atol=1e-12 / robot.hinge_radius)  # [rad]: 1e-12 m at the hinges
    np.testing.assert_allclose(got[:, 3:], stored[:, 3:], rtol=0, atol=1e-9)  # [N]


# --- robots and gaits of N limbs --------------------------------------------------------------


def test_a_robot_of_n_limbs_hinges_its_limbs_evenly_and_keeps_the_papers_values() -> None:
    robot = tp.Robot(n_limbs=5)
    assert robot.n_limbs == 5 and robot.mass == tp.Robot().mass and robot.mu_per_limb == (0.85,) * 5
    np.testing.assert_allclose(robot.hinge_angles_per_limb_deg, [0, 72, 144, 216, 288])
    assert robot.limb_lengths_per_limb == (0.075,) * 5
    odd = tp.Robot(n_limbs=4, hinge_angles_deg=(0, 100, 180, 270), limb_lengths=(0.07, 0.075, 0.08, 0.075), support_stiffness=(1, 2, 1, 2))
    assert odd.hinge_angles_per_limb_deg == (0.0, 100.0, 180.0, 270.0) and odd.limb_lengths == (0.07, 0.075, 0.08, 0.075)
    # The hinges are where the robot says: a foot at phi = 0 sits at its hinge angle, R + l_i out.
    kin = tp.kinematics_at(odd, tp.Gait((0, 0, 0, 0)), [0.0], np.zeros((1, 6)))
    reach = np.hypot(kin.contacts[0, :, 0], kin.contacts[0, :, 1])
    np.testing.assert_allclose(reach, 0.05 + np.array(odd.limb_lengths), rtol=1e-12)
    np.testing.assert_allclose(np.degrees(np.arctan2(kin.contacts[0, :, 1], kin.contacts[0, :, 0])) % 360, [0, 100, 180, 270], atol=1e-9)
    assert tp.Gait((10, 20, 30, 40, 50)).n_limbs == 5 and tp.Gait((0, 30, -30)).n_limbs == 3


@pytest.mark.parametrize(
    ("make", "name", "allowed"),
    [
        (lambda: tp.Robot(n_limbs=2), "n_limbs", "from 3 to 12"),
        (lambda: tp.Robot(n_limbs=13), "n_limbs", "from 3 to 12"),
        (lambda: tp.Robot(n_limbs=cast(Any, 4.0)), "n_limbs", "an integer"),
        (lambda: tp.Robot(n_limbs=5, mu=(0.8, 0.8, 0.8)), "mu", "5 numbers"),
        (lambda: tp.Robot(mu=(0.8,) * 5), "mu", "3 numbers"),
        (lambda: tp.Robot(n_limbs=4, hinge_angles_deg=(0, 90, 180)), "hinge_angles_deg", "4 finite numbers"),
        (lambda: tp.Robot(n_limbs=4, limb_lengths=(0.07,) * 5), "limb_lengths", "4 finite numbers"),
        (lambda: tp.Robot(n_limbs=4, support_stiffness=(1, 1, 1, 0)), "support_stiffness[3]", "> 0"),
        (lambda: tp.Robot(n_limbs=4, support_stiffness=(1, 1, float("nan"), 1)), "support_stiffness", "finite"),
        (lambda: tp.Gait((1.0, 2.0)), "amplitudes_deg", "3 to 12"),
        (lambda: tp.Gait((1.0,) * 13), "amplitudes_deg", "3 to 12"),
        (lambda: tp.Gait((10, 20, 30, 40), phases_deg=(0, 0, 0)), "phases_deg", "4 finite numbers"),
        (lambda: tp.Gait((10, 20, 30, 40), offsets_deg=(0,) * 5), "offsets_deg", "4 finite numbers"),
        (lambda: tp.Gait((10, 20, 30, 40), harmonics=((5, 2, 1.0, 0.0),)), "harmonics[0] limb", "from 1 to 4"),
        (lambda: tp.Surface.uniform(0.85, material=(1, 1)), "material", "3 to 12"),
    ],
)
def test_counts_that_do_not_fit_are_refused_naming_the_input(make: Any, name: str, allowed: str) -> None:
    with pytest.raises(tp.InvalidParameterError, match=allowed) as e:
        make()
    assert e.value.name == name


def test_a_gait_or_surface_of_another_limb_count_than_the_robots_is_refused_before_work_starts() -> None:
    five, gait3 = tp.Robot(n_limbs=5), tp.Gait((0, 30, -30))
    with pytest.raises(tp.InvalidParameterError, match="3 values for a robot of 5 limbs") as e:
        tp.simulate(five, gait3, 1.0)
    assert e.value.name == "gait.amplitudes_deg"
    with pytest.raises(tp.InvalidParameterError, match="robot of 5 limbs"):
        tp.simulate_batch([tp.Robot(), five], gait3, 1.0)
    with pytest.raises(tp.InvalidParameterError, match="robot of 5 limbs"):
        tp.kinematics_at(five, gait3, [0.0], np.zeros((1, 6)))
    surface = tp.Surface.uniform(0.5, material=(1.0, 0.5, 1.0))
    with pytest.raises(tp.InvalidParameterError, match="3 factors for a robot of 5 limbs") as e:
        tp.simulate(five, tp.Gait((0, 30, -30, 30, -30)), 1.0, surface=surface)
    assert e.value.name == "surface.material"
    # Factors of 1 (the default) fit any robot; N factors weigh each foot's coefficient.
    gait5 = tp.Gait((0, 30, -30, 30, -30), phases_deg=(0, 20, 40, 60, 80))
    t_eval = np.linspace(0.0, 0.5, 6)
    plain, ones, halved = tp.simulate_batch(
        five, gait5, 0.5, t_eval=t_eval, surface=[None, tp.Surface.uniform(0.85), tp.Surface.uniform(0.85, material=(1, 0.5, 1, 1, 1))]
    )
    np.testing.assert_array_equal(ones.state, plain.state)
    assert halved.status == 0 and np.max(np.abs(halved.state[:, :2] - plain.state[:, :2])) > 1e-5
    kin = tp.kinematics_at(five, gait5, halved.t, halved.state, surface=tp.Surface.uniform(0.85, material=(1, 0.5, 1, 1, 1)))
    slipping = np.linalg.norm(kin.contact_velocities, axis=-1) > 1e-3
    ratio = np.linalg.norm(kin.friction, axis=-1)[slipping] / kin.normal_forces[slipping]
    np.testing.assert_allclose(ratio, np.broadcast_to([0.85, 0.425, 0.85, 0.85, 0.85], slipping.shape)[slipping], rtol=1e-3)


def test_a_batch_mixes_robots_of_different_limb_counts_each_with_its_own_columns() -> None:
    robots = [tp.Robot(), tp.Robot(n_limbs=5), tp.Robot(n_limbs=12)]
    gaits = [tp.Gait((0, 30, -30)), tp.Gait((0, 40, 40, -40, -40)), tp.Gait(tuple(10.0 * np.sin(np.arange(12.0))))]
    runs = tp.simulate_batch(robots, gaits, 1.0, t_eval=np.linspace(0.0, 1.0, 11))
    assert [r.normal_forces.shape for r in runs] == [(11, 3), (11, 5), (11, 12)]
    for robot, gait, run in zip(robots, gaits, runs):
        alone = tp.simulate(robot, gait, 1.0, t_eval=np.linspace(0.0, 1.0, 11))
        np.testing.assert_array_equal(run.state, alone.state)  # a batch is its runs, bit for bit


def test_an_n_limb_run_has_n_columns_and_carries_its_weight() -> None:
    robot = tp.Robot(n_limbs=6, support_stiffness=(1, 2, 1, 2, 1, 2), mu=(0.8, 0.85, 0.9, 0.8, 0.85, 0.9))
    gait = tp.Gait((0, 25, -25, 0, 25, -25), phases_deg=(0, 30, 60, 90, 120, 150))
    (traj,) = tp.simulate_batch(robot, gait, 1.0, t_eval=np.linspace(0.0, 1.0, 11))
    assert traj.status == 0, traj.message
    assert traj.n_limbs == 6
    assert traj.normal_forces.shape == (11, 6) and traj.contacts.shape == (11, 6, 2) and traj.limb_angles is not None
    assert traj.limb_angles.shape == (11, 6) and traj.limb_rates is not None and traj.limb_rates.shape == (11, 6)
    np.testing.assert_allclose(traj.normal_forces.sum(axis=1), robot.mass * robot.gravity, rtol=1e-12)
    np.testing.assert_allclose(traj.limb_angles[:, 1], np.radians(25) * np.sin(2 * np.pi * traj.t + np.radians(30)), atol=1e-12)


def test_a_robot_that_tips_stops_with_status_minus_3_and_a_message_naming_the_time() -> None:
    # Limbs 1 and 2 of an uneven four-limb robot swing apart until the centre of mass leaves
    # the feet that are left.
    robot = tp.Robot(n_limbs=4, hinge_angles_deg=(0, 110, 200, 270), friction_eps=1e-3)
    traj = tp.simulate(robot, tp.Gait((-80, 80, 0, 0)), 1.0)
    assert traj.status == -3 and not traj.success
    assert "between t = " in traj.message and "tip" in traj.message
    with pytest.raises(tp.IntegrationError, match="tip") as e:
        traj.raise_for_status()
    assert e.value.trajectory is traj


# --- files and tables ---------------------------------------------------------------------------


def test_an_n_limb_robot_round_trips_through_its_dict_and_file(tmp_path: Path) -> None:
    robot = tp.Robot(
        n_limbs=5,
        mu=(0.8, 0.81, 0.82, 0.83, 0.84),
        hinge_angles_deg=(0, 70, 145, 215, 290),
        limb_lengths=(0.07,) * 5,
        support_stiffness=(1, 2, 3, 4, 5),
    )
    d = robot.to_dict()
    assert d["n_limbs"] == 5 and d["hinge_angles_deg"] == [0, 70, 145, 215, 290] and d["support_stiffness"] == [1, 2, 3, 4, 5]
    assert tp.Robot.from_dict(json.loads(json.dumps(d, allow_nan=False))) == robot
    assert tp.Robot.load_json(robot.save_json(tmp_path / "five.json")) == robot
    # A file written before robots had other limb counts is the three-limb robot it was.
    old = tmp_path / "old.json"
    old.write_text(
        json.dumps(
            {
                "format": "tripedal.Robot/1",
                "mass": 0.9,
                "inertia": 1e-3,
                "hinge_radius": 0.05,
                "limb_length": 0.07,
                "mu": [0.8, 0.85, 0.9],
                "friction_eps": 1e-6,
                "gravity": 9.81,
                "com_offset": [0, 0],
            }
        )
    )
    loaded = tp.Robot.load_json(old)
    assert loaded.n_limbs == 3 and loaded == tp.Robot(mass=0.9, limb_length=0.07, mu=(0.8, 0.85, 0.9))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"n_limbs": 4, "mu": [0.8, 0.8, 0.8]}))
    with pytest.raises(tp.DataFileError, match="mu"):
        tp.Robot.load_json(bad)


def test_an_n_limb_trajectory_saves_loads_and_tabulates_with_n_columns(tmp_path: Path) -> None:
    pytest.importorskip("pandas")
    robot, gait = tp.Robot(n_limbs=5, hinge_angles_deg=(0, 70, 145, 215, 290)), tp.Gait((0, 30, 15, -15, -30), frequency=2.0)
    traj = tp.simulate(robot, gait, 0.5, t_eval=np.linspace(0.0, 0.5, 6))
    back = tp.Trajectory.load(traj.save(tmp_path / "five.npz"))
    np.testing.assert_array_equal(back.normal_forces, traj.normal_forces)
    np.testing.assert_array_equal(back.contacts, traj.contacts)
    assert back.source is not None and back.source["robot"] == robot and back.source["gait"] == gait
    np.testing.assert_array_equal(back.sol([0.25]), traj.sol([0.25]))
    frame = traj.to_pandas()
    assert [c for c in frame.columns if c.startswith("N")] == [f"N{i}_N" for i in range(1, 6)]
    assert "r5y_m" in frame.columns and "phi5_rad" in frame.columns and "phidot5_rad_s" in frame.columns
    np.testing.assert_array_equal(frame["N5_N"].to_numpy(), traj.normal_forces[:, 4])


# --- drawing --------------------------------------------------------------------------------


def test_an_n_limb_robot_is_drawn_with_n_limbs_from_its_own_run(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from tripedal import drawing

    robot, gait = tp.Robot(n_limbs=5), tp.Gait((0, 40, 40, -40, -40))
    traj = tp.simulate(robot, gait, 1.0, t_eval=np.linspace(0.0, 1.0, 21))
    kin = drawing.kinematics(traj)  # the run's own robot and gait
    assert kin.hinges.shape == (21, 5, 2) and kin.contacts.shape == (21, 5, 2)
    artist = drawing.RobotArtist(Figure().add_subplot(), kin)
    artist.update(10)
    assert len(artist.limbs) == 5 and artist.body.get_xy().shape[0] in (5, 6)  # a closed polygon may repeat its first vertex
    for i, line in enumerate(artist.limbs):  # each limb from its hinge to its foot [cm]
        np.testing.assert_allclose(np.column_stack(line.get_data()), 100 * np.array([kin.hinges[10, i], kin.contacts[10, i]]))
    assert kin.normal_forces is not None
    np.testing.assert_allclose(artist.feet.get_sizes(), artist.marker_area * np.clip(kin.normal_forces[10] / (kin.weight / 5), 0.05, 3.0))
    # Measured poses of a five-limb run: the robot of as many limbs as the commands have amplitudes.
    samples = np.column_stack([traj.t, traj.state[:, 0], traj.state[:, 1], traj.state[:, 4]])
    poses = drawing.pose_kinematics(samples, np.array([[0.0, 0, 40, 40, -40, -40]]))
    assert poses.contacts.shape == (21, 5, 2)
    stats = traj.animate(tmp_path / "five.gif", fps=5, dpi=40)
    assert stats.frames == 6 and stats.size_bytes > 0
    # Limbs numbered out of angular order: the body's outline still goes round the hinges.
    odd = tp.Robot(n_limbs=4, hinge_angles_deg=(0, 200, 90, 290))
    run = tp.simulate(odd, tp.Gait((0, 0, 0, 0)), 0.1, t_eval=[0.0])
    outline = drawing.RobotArtist(Figure().add_subplot(), drawing.kinematics(run))
    outline.update(0)
    corners = outline.body.get_xy()[:4]
    np.testing.assert_allclose(np.degrees(np.arctan2(corners[:, 1], corners[:, 0])) % 360, [0, 90, 200, 290], atol=1e-9)


# --- command line -----------------------------------------------------------------------------


def _main(argv: list[str]) -> tuple[int, str, str]:
    return run_cli(argv)


def test_simulate_runs_n_limbs_and_writes_n_columns_of_forces_contacts_and_limb_angles(tmp_path: Path) -> None:
    out = tmp_path / "five.csv"
    code, text, err = _main(
        [
            "simulate",
            "--limbs",
            "5",
            "--amplitudes",
            "0,30,15,-15,-30",
            "--phases",
            "0,10,20,30,40",
            "--cycles",
            "1",
            "--samples-per-cycle",
            "4",
            "--out",
            str(out),
        ]
    )
    assert code == 0, err
    assert "5 limbs, gait a = [0.0, 30.0, 15.0, -15.0, -30.0]" in text
    header = out.read_text().splitlines()[0].split(",")
    assert header[7:12] == [f"N{i}_N" for i in range(1, 6)] and header[12:22] == [f"r{i}{c}_m" for i in range(1, 6) for c in "xy"]
    assert header[22:] == [f"phi{i}_rad" for i in range(1, 6)]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    traj = tp.simulate(tp.Robot(n_limbs=5), tp.Gait((0, 30, 15, -15, -30), phases_deg=(0, 10, 20, 30, 40)), 1.0, t_eval=np.linspace(0.0, 1.0, 5))
    assert traj.limb_angles is not None
    np.testing.assert_allclose(table[:, 7:12], traj.normal_forces, rtol=1e-9)
    np.testing.assert_allclose(table[:, 22:], traj.limb_angles, rtol=1e-9, atol=1e-12)
    # Three limbs keep their columns, now followed by the limb angles.
    code, _, err = _main(["simulate", "--cycles", "1", "--samples-per-cycle", "2", "--out", str(tmp_path / "three.csv")])
    assert code == 0, err
    assert (tmp_path / "three.csv").read_text().splitlines()[0].endswith("N3_N,r1x_m,r1y_m,r2x_m,r2y_m,r3x_m,r3y_m,phi1_rad,phi2_rad,phi3_rad")


def test_simulate_takes_the_limb_count_of_the_robot_file_or_the_amplitudes_and_refuses_counts_that_differ(tmp_path: Path) -> None:
    six = tp.Robot(n_limbs=6).save_json(tmp_path / "six.json")
    code, text, err = _main(["simulate", "--robot", str(six), "--amplitudes", "0,30,30,0,-30,-30", "--cycles", "1", "--samples-per-cycle", "2"])
    assert code == 0 and "6 limbs, gait a = [0.0, 30.0, 30.0, 0.0, -30.0, -30.0]" in text, err
    code, text, err = _main(["simulate", "--amplitudes", "0,30,0,-30", "--cycles", "1", "--samples-per-cycle", "2"])
    assert code == 0 and "4 limbs" in text, err
    for argv, words in (
        (["--limbs", "4", "--amplitudes", "0,30,-30"], "--amplitudes has 3 values for a robot of 4 limbs"),
        (["--amplitudes", "0,30,0,-30", "--phases", "0,0,0"], "--phases has 3 values for a robot of 4 limbs"),
        (["--robot", str(six), "--limbs", "5"], "--limbs 5 differs from --robot's robot of 6 limbs"),
        (["--robot", str(six), "--amplitudes", "0,30,-30"], "--amplitudes has 3 values for a robot of 6 limbs"),
        (["--amplitudes", "0,30"], "allowed are 3 to 12"),
        (["--robot", str(six)], "--amplitudes is needed for a robot of 6 limbs"),
        (["--limbs", "5"], "--amplitudes is needed for a robot of 5 limbs"),
        (["--limbs", "13"], "13"),
    ):
        code, _, err = _main(["simulate", *argv])
        assert code == 2 and words in err, (argv, err)


# --- the hardware stays three-limbed --------------------------------------------------------------


def test_the_hardware_path_refuses_a_robot_of_another_limb_count_by_name(tmp_path: Path) -> None:
    from tripedal.hardware import HardwareSettings
    from tripedal.hardware.calibrate import calibrate
    from tripedal.hardware.emulator import SimulatorPhysics

    five = tp.Robot(n_limbs=5)
    with pytest.raises(tp.InvalidParameterError, match=r"robot of 5 limbs: the hardware .* drives 3 limbs only") as e:
        SimulatorPhysics(five)
    assert e.value.name == "robot"

    class Untouched:  # a plant that fails the test if the calibration reaches it
        settings = HardwareSettings()

        def now(self) -> float:
            raise AssertionError("the plant was used")

        observe = execute = now

    with pytest.raises(tp.InvalidParameterError, match="5 limbs") as e:
        calibrate(Untouched(), robot=five)  # type: ignore[arg-type]  # a stand-in for a HardwarePlant
    assert e.value.name == "robot"
    path = str(five.save_json(tmp_path / "five.json"))
    ports = ["--motor-port", str(tmp_path / "no-motor"), "--camera-port", str(tmp_path / "no-camera")]
    for argv in (["run", *ports, "--controller", "mpc", "--robot", path], ["calibrate", *ports, "--robot", path], ["virtual-robot", "--robot", path]):
        code, _, err = _main(argv)
        assert code == 2 and "--robot is a robot of 5 limbs" in err and "drives 3 limbs only" in err, (argv, err)
