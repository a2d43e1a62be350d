"""The command line's version, ``python -m tripedal``, its --animate flags and plot-run's output name."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

import tripedal
from tripedal import cli


def test_version_comes_from_the_package_metadata(capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    assert tripedal.__version__ == version("tripedal")
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"tripedal {tripedal.__version__}"


def test_python_dash_m_runs_the_command() -> None:
    run = subprocess.run([sys.executable, "-m", "tripedal", "--version"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.strip() == f"tripedal {tripedal.__version__}"


def test_simulate_animate_writes_one_frame_per_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gif = tmp_path / "walk.gif"
    assert cli.main(["simulate", "--cycles", "2", "--animate", str(gif), "--fps", "5"]) == 0
    with Image.open(gif) as im:
        assert im.n_frames == 11  # type: ignore[attr-defined, unused-ignore]  # 2 s at 5 frames/s, both ends
    assert f"wrote {gif}: 11 frames" in capsys.readouterr().out


def test_animate_refuses_a_bad_file_before_simulating(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--cycles", "2", "--animate", str(tmp_path / "walk.avi")]) == 2
    err = capsys.readouterr()
    assert "--animate" in err.err and ".gif or .mp4" in err.err and "final pose" not in err.out


def test_mp4_without_ffmpeg_is_one_clear_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    from tripedal import drawing

    monkeypatch.setattr(drawing.animation, "ffmpeg_executable", lambda: None)
    assert cli.main(["simulate", "--cycles", "1", "--animate", str(tmp_path / "walk.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs ffmpeg" in err[0]


def test_follow_plot_and_animate(tmp_path: Path) -> None:
    args = ["follow", "--path", "rectangle:0.03,0.02", "--perfect", "--max-commands", "6", "--eps", "1e-3"]
    args += ["--plot", str(tmp_path / "f.png"), "--animate", str(tmp_path / "f.gif"), "--fps", "4"]
    cli.main(args)
    assert (tmp_path / "f.png").stat().st_size > 10_000
    with Image.open(tmp_path / "f.gif") as im:
        assert im.n_frames >= 2  # type: ignore[attr-defined, unused-ignore]  # a GIF's frame count (typed in newer Pillow)


def test_plot_run_writes_log_png_beside_the_log_and_keeps_the_follow_plot(tmp_path: Path) -> None:
    log, plot = tmp_path / "run.csv", tmp_path / "run.png"
    args = ["follow", "--path", "rectangle:0.03,0.02", "--perfect", "--max-commands", "4", "--eps", "1e-3"]
    assert cli.main([*args, "--out", str(log), "--plot", str(plot)]) in (0, 1)
    before = plot.read_bytes()
    assert cli.main(["plot-run", str(log)]) == 0
    assert (tmp_path / "run.csv.png").stat().st_size > 10_000
    assert plot.read_bytes() == before


@pytest.mark.skipif(os.name != "posix", reason="the virtual robot needs POSIX pseudo-terminals")
def test_plot_run_animate_draws_a_run_log(tmp_path: Path) -> None:
    from tripedal.control import Controller, follow_path
    from tripedal.hardware import HardwarePlant, HardwareSettings, RunLog, read_run_log
    from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings
    from tripedal.paths import rectangle

    log = tmp_path / "run.csv"
    with VirtualRobot(VirtualRobotSettings(speed=25, seed=3)) as vr, RunLog(log) as run_log:
        with HardwarePlant(vr.motor_port, vr.camera_port, HardwareSettings(speed=25, frame_gap=0.02, boot_timeout=0.5), log=run_log) as plant:
            start = plant.observe()
            path = rectangle(0.03, 0.02).translated((start.x, start.y))
            for i, (tx, ty) in enumerate(path.targets):
                run_log.write("target", target=i + 1, target_x_m=float(tx), target_y_m=float(ty))
            follow_path(plant, path, Controller.pi(), max_commands=3)
    gif = tmp_path / "run.gif"
    assert cli.main(["plot-run", str(log), "--animate", str(gif), "--fps", "4", "--animation-speed", "4"]) == 0
    run = read_run_log(log)
    span = run.samples[-1, 0] - run.samples[0, 0]
    with Image.open(gif) as im:
        assert im.n_frames == int(span + 1e-9) + 1  # type: ignore[attr-defined, unused-ignore]  # one frame per second of robot time at 4 frames/s, 4x
