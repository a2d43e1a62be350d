"""How often a duplicate ready line fools the host (prints a table; no pass/fail).

The virtual robot prints the ready line of command ``--at`` (2) twice, the second
``duplicate_delay`` [s, robot time] after the first (or, with ``--fractions``, a stray ready
line at that fraction of command ``--at``, just before its real one), then the host runs
``--commands`` (6) commands of the translation gait. Per speed and delay, summed over the seeds:

* busy sends: commands the host sent while the board was still running one (the virtual
  robot's ``overruns`` bytes / 3);
* false completions: commands the log marks ``completed`` 1 before the board had printed the
  ready line that ended them (``VirtualRobot.ready_at`` against the ``outcome`` row's time);
* stray: ready lines the host logged as ending no command; not completed: commands the log
  marks ``completed`` 0 (a ready line taken for a reboot's boot line); errors: runs that ended
  with a hardware error;
* late board: commands whose ready line the virtual board printed later after its nominal end
  than the host's window allows (``ready_tolerance`` of the duration plus ``link_latency``,
  i.e. a board clock off by more than the tolerance): the virtual boards share the machine with
  the host, so CPU load delays them; a busy send or false completion on such a command is
  counted again in the last columns.

Run: ``python benches/duplicate_ready.py [--speeds 5,20] [--delays 0.1:4.0:0.1 | --fractions 0.9,0.97,0.99]
[--seeds 1,2,3] [--frequency 1.02]``.
"""

from __future__ import annotations

import argparse
import csv
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from tripedal.hardware import HardwareError, HardwarePlant, HardwareSettings, RunLog
from tripedal.hardware.emulator import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings
from tripedal.plant import Imperfections

GAIT = (0.0, 30.0, -30.0)


def one_run(speed: float, faults: VirtualFaults, seed: int, commands: int, frequency: float = 1.0) -> dict[str, int]:
    """One run; ``frequency`` [Hz] is the board's (the host assumes 1 Hz): 1.02 is a board whose clock runs 2 % fast."""
    host = HardwareSettings(speed=speed, frame_gap=0.02, boot_timeout=2.0, pose_timeout=5.0)
    physics = SimulatorPhysics(imperfections=Imperfections.none(), frequency=frequency)
    error = 0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        settings = VirtualRobotSettings(speed=speed, seed=seed, faults=faults, frequency=frequency)
        with VirtualRobot(settings, physics) as vr, RunLog(path) as log, HardwarePlant(vr.motor_port, vr.camera_port, host, log=log) as plant:
            plant.observe()
            try:
                for _ in range(commands):
                    plant.execute(GAIT)
            except HardwareError:
                error = 1
            t0 = plant._t0
            time.sleep(2 * host.command_wall_duration)  # queued commands finish on the board
            started_at, ready_at = list(vr.started_at), list(vr.ready_at)
            overruns = vr.overruns
        rows = list(csv.DictReader(path.open()))
    d = host.command_wall_duration
    window = getattr(host, "ready_tolerance", 0.03) * d + getattr(host, "link_latency", 0.01)  # the same for a version without them
    late = {k + 1 for k, (start, end) in enumerate(zip(started_at, ready_at)) if end - start - d > window}
    false = false_late = 0
    for r in rows:
        if r["kind"] == "outcome" and r["completed"] == "1":
            k, decided = int(r["command"]), t0 + float(r["t_s"]) / speed
            if k > len(ready_at) or ready_at[k - 1] > decided:
                false += 1
                false_late += k in late
    # a busy send of command k + 1 went out before the board ended command k
    sent = {int(r["command"]): t0 + float(r["t_s"]) / speed for r in rows if r["kind"] == "command"}
    busy_late = sum(k in late and k + 1 in sent and sent[k + 1] < ready_at[k - 1] for k in range(1, len(ready_at) + 1))
    stray = sum(r["kind"] == "ready" and r["completed"] == "0" for r in rows)
    return {
        "busy": overruns // 3,
        "false": false,
        "stray": stray,
        "incomplete": sum(r["kind"] == "outcome" and r["completed"] == "0" for r in rows),
        "errors": error,
        "late": len(late),
        "busy_late": busy_late,
        "false_late": false_late,
    }


def parse_range(text: str) -> list[float]:
    if ":" in text:
        a, b, step = (float(v) for v in text.split(":"))
        return [round(v, 6) for v in np.arange(a, b + step / 2, step)]
    return [float(v) for v in text.split(",")]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--speeds", default="5,20")
    p.add_argument("--delays", default="0.1:1.9:0.2", help="duplicate delays [s, robot time], start:stop:step or a list")
    p.add_argument("--fractions", help="instead of duplicates: a stray ready line at these fractions of the command, start:stop:step or a list")
    p.add_argument("--seeds", default="1,2,3")
    p.add_argument("--commands", type=int, default=6)
    p.add_argument("--at", type=int, default=2, help="the command whose ready line is printed twice")
    p.add_argument("--frequency", type=float, default=1.0, help="the board's frequency [Hz] (1.02: its clock runs 2 %% fast)")
    a = p.parse_args()
    logging.getLogger("tripedal").addHandler(logging.NullHandler())  # the stray-line warnings are counted, not printed
    seeds = [int(v) for v in a.seeds.split(",")]
    column = "fraction" if a.fractions else "delay [s]"
    print(
        f"{'speed':>5} {column:>9} {'runs':>4} {'commands':>8} {'busy sends':>10} {'false completed':>15} {'stray':>5} "
        f"{'not completed':>13} {'errors':>6} "
        f"{'late board':>10} {'busy, late':>10} {'false, late':>11}"
    )
    keys = ("busy", "false", "stray", "incomplete", "errors", "late", "busy_late", "false_late")
    totals: dict[float, dict[str, int]] = {}
    for speed in parse_range(a.speeds):
        for delay in parse_range(a.fractions or a.delays):
            if a.fractions:
                faults = VirtualFaults(early_ready_at=a.at, early_ready_fraction=delay)
            else:
                faults = VirtualFaults(duplicate_ready_at=a.at, duplicate_delay=delay)
            sums = dict.fromkeys(keys, 0)
            for seed in seeds:
                for key, value in one_run(speed, faults, seed, a.commands, a.frequency).items():
                    sums[key] += value
            t = totals.setdefault(speed, dict.fromkeys(("runs", *keys), 0))
            for key in keys:
                t[key] += sums[key]
            t["runs"] += len(seeds)
            print(
                f"{speed:5g} {delay:9.3f} {len(seeds):4d} {a.commands * len(seeds):8d} {sums['busy']:10d} {sums['false']:15d} {sums['stray']:5d} "
                f"{sums['incomplete']:13d} {sums['errors']:6d} {sums['late']:10d} {sums['busy_late']:10d} {sums['false_late']:11d}",
                flush=True,
            )
    for speed, t in totals.items():
        print(
            f"speed {speed:g}: {t['runs']} runs, {t['busy']} busy sends, {t['false']} commands falsely marked completed, "
            f"{t['incomplete']} marked not completed, {t['errors']} errors; "
            f"{t['late']} commands the virtual board ended late beyond the tolerance, with {t['busy_late']} of the busy sends "
            f"and {t['false_late']} of the false completions"
        )


if __name__ == "__main__":
    main()
