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
    ],
    ids=["simulate", "reproduce", "gait-map-pool"],
)
def test_the_cli_stops_on_ctrl_c_with_one_line_and_exit_130(argv: list[str], tmp_path) -> None:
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


def test_ctrl_c_during_a_follow_keeps_what_was_measured() -> None:
    from tripedal.control import Controller, follow_path
    from tripedal.paths import rectangle
    from tripedal.plant import SimulatedPlant

    class Interrupted(SimulatedPlant):
        def execute(self, amplitudes_deg):  # type: ignore[no-untyped-def]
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
