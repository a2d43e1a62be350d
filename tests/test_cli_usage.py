"""The command line as a first user meets it: negative numbers and comma lists that start with a
minus sign are values, controller names in any case, a robot file of one's own with options that
override it, and outputs that fail to be written (a full disk, simulated without root by a file-size
limit) reported in one line with everything measured kept, an earlier file of the same name
intact and no partial file left."""

from __future__ import annotations

import argparse
import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tripedal as tp
from cli_run import run_cli
from tripedal import cli
from tripedal.cli.options import robot_from_args

try:
    import resource
except ImportError:  # not POSIX
    resource = None  # type: ignore[assignment]


def parse(*argv: str) -> argparse.Namespace:
    return cli.build_parser().parse_args(list(argv))


def main(argv: list[str]) -> tuple[int, str, str]:
    return run_cli(argv)


# ----------------------------------------------------------------------------- values with a minus sign


def value_options() -> list[tuple[str, str, str]]:
    """(subcommand, option, dest) of every option that takes one value."""
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return [(name, a.option_strings[0], a.dest) for name, p in sub.choices.items() for a in p._actions if a.option_strings and a.nargs is None]


@pytest.mark.parametrize("value", ["-30,30,0", "-.1,.2,0", "-1", "-0.5", "-.5", "-1e-3", "-1,2;3,4", "-10:0:5"])
def test_a_value_that_starts_with_a_minus_sign_is_a_value(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    for command, option, dest in value_options():
        required = ["--motor-port", "m", "--camera-port", "c"] if command in ("run", "calibrate") else []
        positional = ["log.csv"] if command == "plot-run" else []
        try:
            a = parse(command, *positional, *required, option, value)
        except SystemExit:
            err = capsys.readouterr().err
            assert "expected one argument" not in err, (command, option, err)  # refused as a value, never taken for an option
            continue
        assert getattr(a, dest) is not None, (command, option)


def test_the_negative_values_of_the_examples_reach_the_commands() -> None:
    assert parse("simulate", "--amplitudes", "-30,30,0").amplitudes == [-30.0, 30.0, 0.0]
    assert parse("simulate", "--phases", "-90,0,90").phases == [-90.0, 0.0, 90.0]
    assert parse("virtual-robot", "--start", "-0.1,0.2,0").start == [-0.1, 0.2, 0.0]
    assert parse("follow", "--wind-dir", "-25").wind_dir == -25.0
    assert parse("run", "--motor-port", "m", "--camera-port", "c", "--waypoints", "-0.1,0.2;0.1,0").waypoints == [(-0.1, 0.2), (0.1, 0.0)]
    code, out, err = main(["simulate", "--amplitudes", "-30,30,0", "--cycles", "1", "--samples-per-cycle", "2"])
    assert code == 0 and "gait a = [-30.0, 30.0, 0.0]" in out, err


# ----------------------------------------------------------------------------- controller names


def test_controller_names_in_any_case_and_errors_in_argparse_words() -> None:
    assert parse("reproduce", "--controllers", "PI").controllers == ("pi",)
    assert parse("reproduce", "--controllers", "Basic, MPC").controllers == ("basic", "mpc")
    assert parse("follow", "--controller", "MPC").controller == "mpc"
    assert parse("run", "--motor-port", "m", "--camera-port", "c", "--controller", "Basic").controller == "basic"
    for argv in (["reproduce", "--controllers", "pid"], ["follow", "--controller", "pid"]):
        code, _, err = main(argv)
        assert code == 2 and err.count("\n") == 1
        assert "invalid choice: 'pid' (choose from 'basic', 'pi', 'mpc')" in err, err
    code, _, err = main(["reproduce", "--controllers", "pi,PI"])
    assert code == 2 and "'pi' is given twice" in err and "(" not in err.split("error:")[1].split("'pi'")[0]


# ----------------------------------------------------------------------------- a robot of one's own


@pytest.fixture
def robot_file(tmp_path: Path) -> tuple[Path, tp.Robot]:
    robot = tp.Robot(mass=1.1, inertia=1.5e-3, hinge_radius=0.06, limb_length=0.08, mu=(0.7, 0.8, 0.9), friction_eps=1e-5)
    return Path(robot.save_json(tmp_path / "robot.json")), robot


def test_the_robot_file_and_the_options_that_override_it(robot_file: tuple[Path, tp.Robot]) -> None:
    path, robot = robot_file
    assert robot_from_args(parse("simulate", "--robot", str(path))) == robot
    assert robot_from_args(parse("follow", "--robot", str(path), "--mass", "2", "--mu", "0.5")) == robot.replace(mass=2.0, mu=0.5)
    assert robot_from_args(parse("simulate")) == tp.Robot()  # no file: the paper's robot
    assert robot_from_args(parse("gait-map", "--robot", str(path), "--eps", "1e-4"), ("eps",)) == robot.replace(friction_eps=1e-4)
    assert robot_from_args(parse("virtual-robot", "--robot", str(path), "--mu", "0.4"), ("mu", "eps")) == robot.replace(mu=0.4)
    ports = ["--motor-port", "m", "--camera-port", "c"]
    assert parse("calibrate", *ports, "--robot", str(path)).robot == robot
    assert parse("run", *ports, "--controller", "mpc", "--robot", str(path)).robot == robot


def test_a_simulation_saved_with_a_robot_file_keeps_that_robot(robot_file: tuple[Path, tp.Robot], tmp_path: Path) -> None:
    path, robot = robot_file
    out = tmp_path / "walk.npz"
    code, _, err = main(["simulate", "--robot", str(path), "--limb-length", "0.07", "--cycles", "1", "--samples-per-cycle", "4", "--out", str(out)])
    assert code == 0, err
    back = tp.Trajectory.load(out)
    assert back.source is not None and back.source["robot"] == robot.replace(limb_length=0.07)
    assert back.sol(0.5).shape == (6,)


def test_a_bad_robot_file_is_one_line_naming_the_option_and_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "robot.json"
    bad.write_text('{"mass": 1.0, "legs": 3}')
    for argv in (["simulate"], ["gait-map"], ["follow"], ["virtual-robot"], ["calibrate", "--motor-port", "m", "--camera-port", "c"]):
        code, _, err = main([*argv, "--robot", str(bad)])
        assert code == 2 and err.count("\n") == 1 and "--robot" in err and str(bad) in err and "'legs'" in err, err
    code, _, err = main(["run", "--motor-port", "m", "--camera-port", "c", "--robot", str(tmp_path / "robot.json")])
    assert code == 2  # the file is refused before the controller is looked at
    good = tp.Robot().save_json(tmp_path / "good.json")
    code, _, err = main(["run", "--motor-port", "m", "--camera-port", "c", "--robot", str(good)])
    assert code == 2 and "--robot" in err and "--controller mpc" in err, err


def test_reproduce_is_the_papers_robot() -> None:
    with pytest.raises(SystemExit):
        parse("reproduce", "--robot", "robot.json")


# ----------------------------------------------------------------------------- outputs that cannot be written


def test_a_failed_write_keeps_the_earlier_file_and_the_measured_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """In-process: the writer fills half the file and then the disk is full (ENOSPC)."""
    from tripedal.control import FollowResult

    out = tmp_path / "run.csv"
    out.write_text("an earlier run\n")
    written = []

    def half_then_full(self: FollowResult, file: object) -> None:
        Path(str(file)).write_text("kind,t_s\n" * 100)
        written.append(file)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(FollowResult, "write_csv", half_then_full)
    plot = tmp_path / "run.png"
    code, stdout, err = main(["follow", "--path", "rectangle:0.02,0.02", "--out", str(out), "--plot", str(plot)])
    assert code == 1
    assert err.splitlines() == [f"tripedal follow: error: --out {out}: cannot be written (No space left on device)"]
    assert "Delta = " in stdout and f"wrote {plot}" in stdout  # the result is printed and the other output written
    assert out.read_text() == "an earlier run\n"
    assert written and not Path(str(written[0])).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.png"]


def limited(limit: int) -> None:
    """In the child: files may grow to ``limit`` bytes (writes beyond fail with EFBIG, as on a
    full disk; Python ignores SIGXFSZ)."""
    assert resource is not None
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


@pytest.mark.skipif(resource is None or not hasattr(resource, "RLIMIT_FSIZE"), reason="needs RLIMIT_FSIZE")
@pytest.mark.parametrize(
    "argv, option, limit",
    [
        (["follow", "--path", "rectangle:0.08,0.05", "--out", "{tmp}/out.csv"], "--out", 24_000),
        (["follow", "--path", "rectangle:0.08,0.05", "--animate", "{tmp}/out.gif", "--animation-speed", "8"], "--animate", 24_000),
        (["follow", "--path", "rectangle:0.08,0.05", "--animate", "{tmp}/out.mp4", "--animation-speed", "8"], "--animate", 24_000),
        (["simulate", "--cycles", "6", "--out", "{tmp}/out.npz"], "--out", 24_000),
        (["simulate", "--cycles", "6", "--out", "{tmp}/out.csv"], "--out", 24_000),
        (["gait-map", "--mu", "0.5", "--alphas", "0:30:1", "--cycles", "3", "--transient", "1", "--out", "{tmp}/out.npz"], "--out", 2_000),
        (["reproduce", "--seeds", "1", "--controllers", "basic", "--json", "{tmp}/out.json"], "--json", 2_000),
        (["plot-run", "{tmp}/log.csv", "--out", "{tmp}/out.png"], "--out", 24_000),
    ],
    ids=["follow-csv", "follow-gif", "follow-mp4", "simulate-npz", "simulate-csv", "gait-map", "reproduce-json", "plot-run"],
)
def test_a_full_disk_is_one_line_naming_the_file_and_exit_1(argv: list[str], option: str, limit: int, tmp_path: Path) -> None:
    if argv[-1].endswith(".mp4"):
        from tripedal.drawing import ffmpeg_executable

        if ffmpeg_executable() is None:
            pytest.skip("no ffmpeg")
    if argv[0] == "plot-run":
        result = tp.follow_path(tp.SimulatedPlant(), tp.paths.rectangle(0.08, 0.05), tp.Controller.pi())
        result.write_csv(tmp_path / "log.csv")
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    target = Path(args[args.index(option) + 1])
    target.write_bytes(b"earlier")
    before = sorted(p.name for p in tmp_path.iterdir())
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1"}  # a bytecode cache written under the limit is cut short
    child = subprocess.run(
        [sys.executable, "-m", "tripedal", *args], capture_output=True, text=True, timeout=300, preexec_fn=lambda: limited(limit), env=env
    )
    assert child.returncode == 1, (child.stdout, child.stderr)
    lines = child.stderr.strip().split("\n")
    assert len(lines) == 1 and lines[0].startswith(f"tripedal {args[0]}: error: {option} {target}: cannot be written ("), child.stderr
    assert "Traceback" not in child.stderr
    assert target.read_bytes() == b"earlier"  # the earlier file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # and no partial file is left
    if args[0] in ("follow", "simulate", "reproduce"):
        assert any(word in child.stdout for word in ("Delta = ", "final pose", "runs in")), child.stdout  # the results were printed first


@pytest.mark.skipif(resource is None or not hasattr(resource, "RLIMIT_FSIZE"), reason="needs RLIMIT_FSIZE")
def test_the_file_size_limit_really_fails_writes(tmp_path: Path) -> None:
    code = f"open({str(tmp_path / 'x')!r}, 'wb').write(b'0' * 100_000)"
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, preexec_fn=lambda: limited(24_000))
    assert child.returncode == 1 and "File too large" in child.stderr


# ----------------------------------------------------------------------------- inputs that cannot be read


def without_root_read_override() -> list[str]:
    """A command prefix under which an unreadable file is unreadable even to root."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: an unreadable file stays readable")
    return ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--inh-caps=-dac_override,-dac_read_search"]


@pytest.mark.parametrize(
    "argv",
    [
        ["follow", "--surface", "{file}.csv@0,1,0,1"],
        ["follow", "--path", "{file}.csv"],
        ["simulate", "--robot", "{file}.json"],
        ["plot-run", "{file}.csv"],
        ["run", "--motor-port", "m", "--camera-port", "c", "--map", "{file}.npz"],
    ],
    ids=["surface", "path", "robot", "plot-run", "map"],
)
def test_an_unreadable_input_is_one_line_and_exit_2(argv: list[str], tmp_path: Path) -> None:
    prefix = without_root_read_override()
    args = [a.replace("{file}", str(tmp_path / "secret")) for a in argv]
    for suffix in (".csv", ".json", ".npz"):
        (tmp_path / f"secret{suffix}").write_text("0.5,0.5\n0.5,0.5\n")
        (tmp_path / f"secret{suffix}").chmod(0)
    child = subprocess.run([*prefix, sys.executable, "-m", "tripedal", *args], capture_output=True, text=True, timeout=120)
    assert child.returncode == 2, child.stderr
    lines = child.stderr.strip().split("\n")
    assert len(lines) == 1 and "permission denied" in lines[0] and "secret" in lines[0], child.stderr


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.parametrize(
    "argv",
    [
        ["follow", "--surface", "{fifo}.csv@0,1,0,1"],
        ["follow", "--path", "{fifo}.csv"],
        ["follow", "--out", "{fifo}.csv"],
        ["simulate", "--robot", "{fifo}.json"],
        ["simulate", "--plot", "{fifo}.png"],
        ["simulate", "--animate", "{fifo}.gif"],
        ["plot-run", "{fifo}.csv"],
        ["reproduce", "--json", "{fifo}.json"],
        ["run", "--motor-port", "m", "--camera-port", "c", "--map", "{fifo}.npz"],
        ["run", "--motor-port", "m", "--camera-port", "c", "--log", "{fifo}.csv", "--overwrite"],
        ["calibrate", "--motor-port", "m", "--camera-port", "c", "--out", "{fifo}.npz", "--overwrite"],
    ],
)
def test_a_fifo_is_refused_without_blocking(argv: list[str], tmp_path: Path) -> None:
    for suffix in (".csv", ".json", ".npz", ".png", ".gif"):
        os.mkfifo(tmp_path / f"fifo{suffix}")
    args = [a.replace("{fifo}", str(tmp_path / "fifo")) for a in argv]
    child = subprocess.run([sys.executable, "-m", "tripedal", *args], capture_output=True, text=True, timeout=120)
    assert child.returncode == 2, child.stderr
    lines = child.stderr.strip().split("\n")
    assert len(lines) == 1 and "FIFO" in lines[0] and "not a regular file" in lines[0], child.stderr


def test_an_unwritable_output_directory_is_refused_before_the_work(tmp_path: Path) -> None:
    code, _, err = main(["simulate", "--out", str(tmp_path / "missing" / "t.npz")])
    assert code == 2 and "does not exist" in err and err.count("\n") == 1


def test_a_saved_simulation_loads_back_as_a_trajectory(tmp_path: Path) -> None:
    out = tmp_path / "t.npz"
    code, _, err = main(["simulate", "--cycles", "1", "--samples-per-cycle", "4", "--out", str(out)])
    assert code == 0, err
    back = tp.Trajectory.load(out)
    assert back.t.shape == (5,) and back.source is not None and back.source["gait"].amplitudes_deg == (0.0, 30.0, -30.0)
    np.testing.assert_array_equal(back.t, np.linspace(0, 1, 5))
