"""Every subcommand x every one of its options (found in the parser, so a new option is covered
at once) x hostile values: junk, non-finite and huge numbers, negative numbers and lists, overlong
text, special files (FIFOs, devices, directories), damaged files and unwritable paths. Run in-process
through ``cli.main(argv)``: the only outcomes allowed are exit status 0, 1 (the work ran and
failed) or 2 (refused), with a failure told in exactly one line on stderr that names the option
or the value, and never a traceback. Each call's work is kept small by the base arguments
(one cycle, one command, few steps), so every case ends in well under a second; a watchdog turns
a call that blocks (a FIFO opened for reading waits for a writer for ever) into a failure."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import signal
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tripedal import cli
from tripedal.cli.exits import one_line
from tripedal.hardware import RunLog

pytestmark = pytest.mark.skipif(os.name != "posix", reason="FIFOs, /dev files and SIGALRM are POSIX")

#: Arguments that make each subcommand's work tiny; "{tmp}" is the test's folder.
BASE: dict[str, list[str]] = {
    "simulate": ["simulate", "--cycles", "1", "--samples-per-cycle", "2", "--max-steps", "20000"],
    "gait-map": ["gait-map", "--mu", "0.5", "--alphas", "10", "--cycles", "2", "--transient", "1", "--max-steps", "20000"],
    "follow": ["follow", "--path", "rectangle:0.02,0.02", "--max-commands", "1", "--camera-rate", "5", "--max-steps", "20000"],
    "reproduce": ["reproduce", "--seeds", "1", "--max-commands", "1", "--threads", "1", "--controllers", "basic", "--max-steps", "20000"],
    "run": ["run", "--motor-port", "{tmp}/no-motor", "--camera-port", "{tmp}/no-camera", "--log", "{tmp}/run-log.csv"],
    "calibrate": ["calibrate", "--motor-port", "{tmp}/no-motor", "--camera-port", "{tmp}/no-camera", "--out", "{tmp}/cal.npz"],
    "virtual-robot": ["virtual-robot"],
    "plot-run": ["plot-run", "{tmp}/log.csv", "--out", "{tmp}/plot.png"],
}
#: Options that act only together with another: tested with it.
COMPANIONS = {
    "--fps": ["--animate", "{tmp}/a.gif", "--animation-speed", "1000"],
    "--animation-speed": ["--animate", "{tmp}/a.gif", "--fps", "1"],
    "--mpc-knows-surface": ["--controller", "mpc"],
}

NUMBERS = [
    "",
    " ",
    "abc",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "1e300",
    "-1e300",
    "1e-300",
    "0",
    "-0",
    "-1",
    "-0.5",
    "-.5",
    "1.5",
    "3",
    "100000000000000000000",
    "-100000000000000000000",
    "1e23",
    "0x10",
    "1_0",  # underscores: int() and float() accept them
    "\uff11",  # a fullwidth 1, which float() accepts
    "\u00fc",
    "\u2028",
    "1\n2",
    "\x1b[2J",
    "a" * 10_000,
]
LISTS = [
    ",",
    ",,",
    "1,",
    "-30,30,0",
    "-.1,.2,0",
    "1,2",
    "1,2,3,4",
    "1," * 2_000 + "1",
    "1e300,1e300,1e300",
    "nan,0,0",
    "0:30:1",
    "0:1:1e-300",
    "-1:-2",
    "1e300:1e301",
]
SPECS = [
    "rectangle:",
    "rectangle:1e300,1e300",
    "rectangle:1e-300,1e-300",
    "sine:1e-300,1,1",
    "text:" + "W" * 500,
    "uniform:",
    "uniform:1e300",
    "disc:0,0,1e300,0.5,0.5,1e-300",
    "boundary:0,0,0,0.1,0.9,0",
    "x;y",
    "0,0;1e300,1e300",
    "reboot_at=1e300",
    "reboot_at=-1",
    "empty_rate=nan",
    "vanish_port=nowhere",
    "=1",
    "reboot_at=",
]
#: File values, made in the test's folder ("{tmp}").
FILES = [
    "{tmp}/fifo.csv",
    "{tmp}/fifo.npz",
    "{tmp}/fifo.png",
    "{tmp}/fifo.gif",
    "{tmp}/fifo.json",
    "{tmp}/fifo.mp4",
    "{tmp}/fifo.csv@0,1,0,1",
    "{tmp}",
    "{tmp}/",
    "/dev/zero",
    "/dev/null",
    "/dev/full",
    "{tmp}/no such dir/x.csv",
    "{tmp}/no such dir/x.png",
    "{tmp}/garbage.csv",
    "{tmp}/garbage.npz",
    "{tmp}/garbage.json",
    "{tmp}/garbage.png",
    "{tmp}/garbage.csv@0,1,0,1",
    "{tmp}/empty.csv",
    "{tmp}/empty.npz",
    "{tmp}/x.doc",
    "{tmp}/deep.json",
]
VALUES = NUMBERS + LISTS + SPECS + FILES
#: A warning line: "tripedal: warning: ..." (a likely unit slip), "tripedal run: warning: ..." (an old option name).
WARNING = re.compile(r"tripedal( [a-z-]+)?: warning: ")


class Blocked(BaseException):
    """The watchdog fired: the call blocked."""


@contextlib.contextmanager
def watchdog(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: object) -> None:
        raise Blocked

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """The test's folder: FIFOs, damaged files and a small run log (fresh per test: an output
    written by one case must not become another's input)."""
    tmp = tmp_path
    for suffix in (".csv", ".npz", ".png", ".gif", ".json", ".mp4"):
        os.mkfifo(tmp / f"fifo{suffix}")
    for suffix in (".csv", ".npz", ".json", ".png"):
        (tmp / f"garbage{suffix}").write_bytes(b"\x00\xff garbage, 1, 2\n\x93NUMPY nonsense")
        (tmp / f"empty{suffix}").write_bytes(b"")
    (tmp / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    with RunLog(tmp / "log.csv") as log:
        log.write_targets([(0.02, 0.0)])
        for k in range(5):
            log.write("sample", t_s=0.1 * k, x_m=0.004 * k, y_m=0.0, xi_rad=0.0)
        log.write("command", t_s=0.0, command=1, sent=1, a1_deg=0.0, a2_deg=30.0, a3_deg=-30.0)
    return tmp


def options(command: str) -> list[argparse.Action]:
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    return [a for a in sub._actions if not isinstance(a, argparse._HelpAction)]


def action_id(action: argparse.Action) -> str:
    return action.option_strings[0] if action.option_strings else action.dest


CASES = [(command, action_id(a)) for command in BASE for a in options(command)]


def with_value(base: list[str], action: argparse.Action, value: str) -> list[str]:
    """``base`` with ``action`` set to ``value`` (a positional replaced, an option appended or replaced)."""
    if not action.option_strings:
        index = next(i for i, v in enumerate(base) if v.endswith("log.csv"))
        return [*base[:index], value, *base[index + 1 :]]
    flag = action.option_strings[0]
    out = list(base)
    if flag in out:
        i = out.index(flag)
        del out[i : i + 2]
    return [*out, *COMPANIONS.get(flag, []), flag, value]


def run(argv: list[str]) -> tuple[int, str, list[str]]:
    """``cli.main(argv)`` in this process: its exit status, stderr and the RuntimeWarnings it
    raised (NumPy's overflow and invalid-value warnings, each two more lines on a terminal)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), watchdog(60.0), warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        try:
            code: int = cli.main(argv)
        except SystemExit as e:  # argparse's refusal
            code = int(e.code) if isinstance(e.code, int) else 2
    return code, err.getvalue(), [f"{w.filename}:{w.lineno}: {w.message}" for w in seen if issubclass(w.category, RuntimeWarning)]


@pytest.fixture
def contained(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """No virtual robot serves for ever (it stops as at Ctrl-C once built), and SIGTERM keeps
    this process's handler."""
    from tripedal.hardware.emulator import VirtualRobot

    def stop_at_once(self: VirtualRobot) -> None:
        self.stop()
        raise KeyboardInterrupt

    monkeypatch.setattr(VirtualRobot, "serve_forever", stop_at_once)
    term = signal.getsignal(signal.SIGTERM)
    threads = set(threading.enumerate())
    yield
    signal.signal(signal.SIGTERM, term)
    import matplotlib.pyplot as plt

    plt.close("all")
    assert not [t for t in threading.enumerate() if t not in threads and not t.daemon], "a command left a thread running"


@pytest.mark.parametrize("command, option", CASES, ids=[f"{c} {o}" for c, o in CASES])
def test_every_option_answers_every_hostile_value_in_one_line(
    command: str, option: str, folder: Path, contained: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(folder)  # a default output name lands in the folder
    action = next(a for a in options(command) if action_id(a) == option)
    if command == "plot-run" and option not in ("log", "--out"):
        import tripedal.hardware

        # the log's figure takes a second to draw, and these options do not change it
        monkeypatch.setattr(tripedal.hardware, "plot_run", lambda log, out: Path(out).write_bytes(b"png"))
    named = {o for a in options(command) for o in a.option_strings}
    named |= {a.dest for a in options(command) if len(a.dest) >= 4 or not a.option_strings}  # "hinge_radius", "log"
    base = [v.replace("{tmp}", str(folder)) for v in BASE[command]]
    values = [None] if action.nargs == 0 else VALUES
    problems = []
    for raw in values:
        value = None if raw is None else raw.replace("{tmp}", str(folder))
        argv = [*base, option] if value is None else with_value(base, action, value)
        argv = [v.replace("{tmp}", str(folder)) for v in argv]
        try:
            code, err, runtime_warnings = run(argv)
        except Blocked:
            problems.append(f"{option} {raw!r}: blocked")
            continue
        except BaseException as e:  # a traceback in a terminal
            problems.append(f"{option} {raw!r}: {type(e).__name__}: {str(e)[:200]}")
            continue
        # terminal lines: a message holds no newline, whatever the value; a likely unit slip and a
        # renamed option's old name each add their own one-line warning
        lines = [line for line in err.strip().split("\n") if not WARNING.match(line)] or [""]
        if code not in (0, 1, 2):
            problems.append(f"{option} {raw!r}: exit status {code}")
        elif "Traceback" in err:
            problems.append(f"{option} {raw!r}: a traceback on stderr")
        elif code != 0 and len(lines) != 1:
            problems.append(f"{option} {raw!r}: exit {code} with {len(lines)} lines on stderr: {err[:300]!r}")
        elif code == 2 and value is not None and not any(word in lines[0] for word in (*named, *shown(value))):
            problems.append(f"{option} {raw!r}: the error names no option and not the value: {lines[0][:200]!r}")
        elif "\x1b" in err:
            problems.append(f"{option} {raw!r}: a raw escape character on stderr")
        elif runtime_warnings:
            problems.append(f"{option} {raw!r}: {runtime_warnings[0]}")
    assert not problems, "\n".join(problems)


def shown(value: str) -> list[str]:
    """How an error line may show ``value``: as given, as a path, escaped to stay one line."""
    return [v[:40] for v in (value, str(Path(value)), one_line(value), one_line(str(Path(value))))]


def test_the_watchdog_catches_a_blocking_read(folder: Path) -> None:
    with pytest.raises(Blocked), watchdog(0.2):
        open(folder / "fifo.csv").close()  # blocks before returning


def test_every_subcommand_is_covered() -> None:
    parser_commands = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert set(parser_commands) == set(BASE)
    assert len(CASES) > 100
    assert np.unique([c for c, _ in CASES]).size == len(BASE)
