"""Ctrl-C stops the Rust core: a SIGINT sent to a process in the middle of a long run raises
KeyboardInterrupt there within a fraction of a second, never a panic."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from typing import Any

import pytest

# A long map build's time estimate, printed before its work; the only line besides the interruption's.
ANNOUNCEMENT = re.compile(r"[\w -]+: \d+ simulations of \d+ cycles, about \d+ s on \d+ cores")

pytestmark = pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery to a child is POSIX-only")

# Long calls: each would run for minutes (rk45 at the default eps, with a step budget large
# enough that it is not refused at once). The child prints READY right before the call.
CALLS = {
    "simulate": "tp.simulate(tp.Robot(), tp.Gait((10, 30, -30)), 1e4, t_eval=[0.0], options=tp.SolverOptions(method='rk45', max_steps=10**12))",
    "simulate_batch": "tp.simulate_batch(tp.Robot(), [tp.Gait((a, 30, -30)) for a in range(64)], 2e3, t_eval=[0.0])",
}


def interrupt(call: str) -> tuple[float, str]:
    code = textwrap.dedent(
        f"""
        import sys, time, tripedal as tp
        try:
            print("READY", flush=True)
            {call}
        except KeyboardInterrupt:
            print("INTERRUPTED", time.monotonic(), flush=True)
            sys.exit(0)
        print("FINISHED", flush=True)
        """
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "READY"
    time.sleep(1.0)  # well inside the call
    sent = time.monotonic()  # CLOCK_MONOTONIC: one clock for both processes
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=30)
    caught = [float(line.split()[1]) for line in out.splitlines() if line.startswith("INTERRUPTED")]
    return (caught[0] - sent if caught else float("inf")), out + err


@pytest.mark.parametrize("name", sorted(CALLS))
def test_sigint_raises_keyboard_interrupt_promptly(name: str) -> None:
    latency, output = interrupt(CALLS[name])
    assert "INTERRUPTED" in output, output
    assert "Panic" not in output and "panicked" not in output, output
    # The target is 0.2 s; 0.5 s leaves a margin for a loaded CI machine.
    assert latency < 0.5, f"{latency:.3f} s"


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--amplitudes", "10,30,-30", "--cycles", "900", "--method", "rk45", "--max-steps", "1000000000000", "--out", "{tmp}/never.npz"],
        ["reproduce", "--seeds", "200"],
        ["gait-map", "--workers", "2", "--monte-carlo", "2000", "--alphas", "0:30:1", "--out", "{tmp}/never.npz"],
        ["gait-map", "--monte-carlo", "2000", "--alphas", "0:30:1"],
        ["follow", "--path", "text:USC", "--controller", "mpc", "--max-commands", "1000", "--plot", "{tmp}/never.png"],
        ["plot-run", "{tmp}/long.csv", "--animate", "{tmp}/never.gif", "--fps", "5", "--animation-speed", "1"],
    ],
    ids=["simulate", "reproduce", "gait-map-pool", "gait-map", "follow", "plot-run-animation"],
)
def test_the_cli_stops_on_ctrl_c_with_one_line_and_exit_130(argv: list[str], tmp_path) -> None:
    long_log(tmp_path / "long.csv")
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    child = subprocess.Popen([sys.executable, "-m", "tripedal", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stderr is not None
    before: list[str] = []
    if args[0] == "gait-map":
        # The workers start after the pilot runs that print the time estimate: wait for it, so
        # that the signal reaches the pool's work and not the pilot.
        before.append(child.stderr.readline().rstrip("\n"))
        assert ANNOUNCEMENT.fullmatch(before[0]), before
        time.sleep(2.0)
    else:
        time.sleep(2.5)  # past start-up and argument checks, inside the work
    assert child.poll() is None, child.communicate()
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    elapsed = time.monotonic() - sent
    assert child.returncode == 130, (child.returncode, out, err)
    lines = before + err.strip().splitlines()
    assert lines[-1] == f"tripedal {args[0]}: interrupted", err
    assert all(ANNOUNCEMENT.fullmatch(line) for line in lines[:-1]), err
    assert elapsed < 5.0, f"{elapsed:.2f} s"  # includes interpreter and pool shutdown
    assert not [p.name for p in tmp_path.iterdir() if "never" in p.name or ".partial" in p.name]  # no output, no partial file


def long_log(path) -> None:
    """A run log of 500 s of samples (2500 animation frames at 5 per second)."""
    from tripedal.hardware import RunLog

    with RunLog(path) as log:
        log.write_targets([(0.1, 0.0)])
        for k in range(2501):
            log.write("sample", t_s=0.2 * k, x_m=0.0001 * k, y_m=0.0, xi_rad=0.0)
        log.write("command", t_s=0.0, command=1, sent=1, a1_deg=0.0, a2_deg=30.0, a3_deg=-30.0)


def test_ctrl_c_in_a_follow_keeps_the_measured_run(tmp_path) -> None:
    out = tmp_path / "run.csv"
    argv = ["follow", "--path", "text:USC", "--controller", "mpc", "--max-commands", "1000", "--out", str(out)]
    child = subprocess.Popen([sys.executable, "-m", "tripedal", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout is not None
    first = child.stdout.readline()  # "following ...": the loop starts now (the letters take it seconds)
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    stdout, err = child.communicate(timeout=60)
    stdout = first + stdout
    assert child.returncode == 130 and err.strip().splitlines() == ["tripedal follow: interrupted"], (stdout, err)
    assert "status interrupted" in stdout and f"wrote {out}" in stdout
    from tripedal.hardware import read_run_log

    assert len(read_run_log(out).samples) > 10


def test_a_loop_interrupted_before_its_first_sample_raises_keyboard_interrupt() -> None:
    from tripedal.control import Controller, follow_path
    from tripedal.paths import rectangle
    from tripedal.plant import SimulatedPlant

    class InterruptedAtOnce(SimulatedPlant):
        def observe(self):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        follow_path(InterruptedAtOnce(), rectangle(0.08, 0.05), Controller.pi(), max_commands=5)


#: A child that receives SIGINT while the package is being imported: a meta-path hook sends it
#: when the import reaches tripedal.control, deep inside ``import tripedal``.
DURING_IMPORT = """
import os, signal, sys
class Hook:
    def find_spec(self, name, path=None, target=None):
        if name == "tripedal.control":
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, Hook())
sys.argv = ["tripedal", "simulate"]
{entry}
"""


def test_ctrl_c_during_the_import_is_one_line_and_130() -> None:
    code = DURING_IMPORT.format(entry="from _tripedal_entry import main\nsys.exit(main())")
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert child.returncode == 130 and child.stderr == "tripedal: interrupted\n", child.stderr
    # the same signal with the package's own entry point shows why the entry module exists
    plain = subprocess.run(
        [sys.executable, "-c", DURING_IMPORT.format(entry="from tripedal.cli import main\nsys.exit(main())")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "Traceback" in plain.stderr and "KeyboardInterrupt" in plain.stderr


def test_the_console_script_is_the_entry_module() -> None:
    from importlib.metadata import entry_points

    if sys.version_info >= (3, 10):
        scripts = list(entry_points(group="console_scripts"))
    else:  # a dict of groups before 3.10
        scripts = list(entry_points().get("console_scripts", ()))
    (script,) = [e for e in scripts if e.name == "tripedal"]
    assert script.value == "_tripedal_entry:main"


def test_ctrl_c_during_a_follow_keeps_what_was_measured() -> None:
    from tripedal.control import Controller, follow_path
    from tripedal.paths import rectangle
    from tripedal.plant import SimulatedPlant

    class Interrupted(SimulatedPlant):
        history: list[Any]

        def execute(self, amplitudes_deg):
            if len(self.history) >= 3:
                raise KeyboardInterrupt
            out = super().execute(amplitudes_deg)
            self.history.append(out)
            return out

    plant = Interrupted(camera_rate=20.0)
    plant.history = []
    result = follow_path(plant, rectangle(0.08, 0.05), Controller.pi(), max_commands=50)
    assert result.status == "interrupted" and result.n_commands == 4  # the fourth was being sent
    assert len(result.samples) > 3 * 20  # every sample of the three commands kept


def test_a_process_pool_left_by_ctrl_c_stops_its_workers_without_finishing_their_work() -> None:
    from tripedal.gait_map import process_pool

    pool = process_pool(2)
    with pytest.raises(KeyboardInterrupt):
        with pool:
            assert pool.submit(abs, -1).result(timeout=60) == 1  # the workers are up
            running = [pool.submit(time.sleep, 60.0) for _ in range(3)]
            workers = list(pool._processes.values())  # type: ignore[attr-defined]
            time.sleep(0.5)
            assert any(f.running() for f in running)
            raised = time.monotonic()
            raise KeyboardInterrupt
    assert time.monotonic() - raised < 2.0
    assert workers and not any(w.is_alive() for w in workers)


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.1])
def test_ctrl_c_right_after_a_runs_start_line_is_one_line_and_130(delay: float, tmp_path) -> None:
    from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings
    from virtual_boards import board_args

    with VirtualRobot(VirtualRobotSettings(speed=25, seed=6)) as vr:
        argv = ["run", *board_args(vr, 25), "--log", str(tmp_path / "run.csv"), "--path", "rectangle:0.3,0.2"]
        child = subprocess.Popen([sys.executable, "-m", "tripedal", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert child.stdout is not None
        for line in child.stdout:
            if line.startswith("start at"):
                break
        time.sleep(delay)
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=30)
    assert child.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and "Traceback" not in err, err


def test_ctrl_c_during_a_calibration_is_one_line_and_130(tmp_path) -> None:
    from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings
    from virtual_boards import board_args

    with VirtualRobot(VirtualRobotSettings(speed=25, seed=6)) as vr:
        argv = ["calibrate", *board_args(vr, 25), "--log", str(tmp_path / "cal.csv"), "--out", str(tmp_path / "never.npz")]
        child = subprocess.Popen([sys.executable, "-m", "tripedal", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert child.stdout is not None
        child.stdout.readline()  # the boards are up
        time.sleep(1.0)
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=30)
    assert child.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert not (tmp_path / "never.npz").exists()
