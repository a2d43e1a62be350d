"""How the ``tripedal`` command ends: its exit codes (:class:`ExitCode`), every failure told as one
line on stderr (:func:`one_line`, :func:`fail`, :class:`Parser`), and the mapping of the
package's exceptions to those lines and codes (:func:`run`)."""

from __future__ import annotations

import argparse
import enum
import os
import re
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any, Callable, NoReturn, Optional

from .. import _validation as check
from ..exceptions import DataFileError, GaitMapBuildError, IntegrationError, InvalidParameterError, PlantError

__all__ = ["ExitCode", "Parser", "fail", "flag_of", "one_line", "run"]


class ExitCode(enum.IntEnum):
    """The exit status of ``tripedal``."""

    #: The work ran and succeeded.
    OK = 0
    #: The work ran and failed (a run that failed, an output that could not be written, a fault).
    FAILED = 1
    #: An input refused before the work started (argparse's own refusals exit with it too).
    USAGE = 2
    #: Ctrl-C (128 + SIGINT, as a shell reports it).
    INTERRUPTED = 130


#: Characters that would end or colour a terminal line: escaped in error messages, which embed
#: the user's values and must stay one line.
_LINE_BREAKING = re.compile("[\x00-\x08\x0a-\x1f\x7f\x85\u2028\u2029]")


def one_line(text: str) -> str:
    """``text`` with line ends and other control characters escaped (``\\n``, ``\\x1b``)."""
    return _LINE_BREAKING.sub(lambda m: repr(m.group())[1:-1], text)


def fail(text: str) -> None:
    """Says ``text`` on stderr as one line."""
    print(one_line(text), file=sys.stderr, flush=True)


class Parser(argparse.ArgumentParser):
    """argparse with two changes: a value that starts with a minus sign and a digit
    (``--amplitudes -30,30,0``, ``--start -.1,.2,0``) is always a value, never an option (no
    option of this command starts so), and a refused value is one line on stderr (the error,
    not the whole usage; ``--help`` shows that)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse reads "-3" and "-.5" as numbers; this pattern (newer Pythons' own) makes "-30,30,0" one too
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> NoReturn:
        self.exit(ExitCode.USAGE, one_line(f"{self.prog}: error: {message}") + "\n")


#: Python parameter name -> dest of the flag that sets it, where the two differ (for error messages).
_FLAG_FOR = {
    "amplitudes_deg": "amplitudes",
    "phases_deg": "phases",
    "friction_eps": "eps",
    "n_cycles": "cycles",
    "transient_cycles": "transient",
    "n_samples": "monte_carlo",
    "mus": "mu",
    "alphas_deg": "alphas",
    "kp_deg_per_cm": "kp",
    "ki_deg_per_cm": "ki",
    "command_latency": "latency",
    "gradient_per_m": "wind_gradient",
    "intensity": "turbulence",
    "direction_sd_deg": "turbulence_dir",
    "std": "mu_std",
    "camera_rate_hz": "camera_rate",
    "reach_radius_m": "reach_radius",
    "gap_s": "gap",
    "gait_map": "map",
    "speed": "animation_speed",
    "time_weight": "mpc_time_weight",
    "workers": "threads",  # reproduce's; gait-map's --workers is found by the name itself
}


def flag_of(parser: argparse.ArgumentParser, command: str, name: str) -> Optional[str]:
    """The flag of subcommand ``command`` that sets the Python parameter ``name``, if any."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices.get(command)
    if sub is None:
        return None
    base = name.split("[", 1)[0].rsplit(".", 1)[-1]  # "amplitudes_deg[2]" is set by --amplitudes, "Settings.speed" by --speed
    for candidate in (_FLAG_FOR.get(base, base), base):
        dest = candidate.replace("-", "_").lstrip("_")
        for action in sub._actions:
            if action.dest == dest and action.option_strings:
                return str(action.option_strings[0])
    return None


def _quiet_stdout() -> None:
    """Points stdout at /dev/null once its reader has gone (``tripedal ... | head``), so that
    Python's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real stdout (a test capturing it)
        pass


def run(build_parser: Callable[[], argparse.ArgumentParser], argv: Optional[Sequence[str]]) -> ExitCode:
    """Parses ``argv`` with the parser ``build_parser()`` makes and runs the subcommand's handler
    (its ``func`` default); each exception of the package becomes one line on stderr and its
    exit code: a refused input :attr:`ExitCode.USAGE`, a failure of the work or the machine
    :attr:`ExitCode.FAILED`, Ctrl-C :attr:`ExitCode.INTERRUPTED`."""
    check.one_line_warnings()  # a TripedalWarning (a likely unit slip) is one line on stderr
    command = ["tripedal"]
    with _RememberCtrlC() as interrupted:
        try:
            return _run(build_parser, argv, command)
        except Exception:
            # Ctrl-C that lands inside C code can surface as another exception (matplotlib's Agg
            # renderer reports it as "Invalid bounding box"): the user still pressed Ctrl-C.
            if interrupted.is_set():
                fail(f"{command[-1]}: interrupted")
                return ExitCode.INTERRUPTED
            raise


class _RememberCtrlC:
    """While active (in the main thread, over Python's default handler), SIGINT sets an event
    before raising KeyboardInterrupt as usual."""

    def __enter__(self) -> threading.Event:
        self.event = threading.Event()
        self.previous: Any = None
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            event = self.event

            def handler(signum: int, frame: Any) -> None:
                event.set()
                signal.default_int_handler(signum, frame)

            self.previous = signal.signal(signal.SIGINT, handler)
        return self.event

    def __exit__(self, *exc: Any) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)


def _run(build_parser: Callable[[], argparse.ArgumentParser], argv: Optional[Sequence[str]], named: list[str]) -> ExitCode:
    """:func:`run` without its Ctrl-C guard; appends the command's name to ``named`` once parsed."""
    command = "tripedal"
    parser: Optional[argparse.ArgumentParser] = None
    args: Optional[argparse.Namespace] = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = f"tripedal {args.command}"
        named.append(command)
        func: Callable[[argparse.Namespace], ExitCode] = args.func
        return func(args)
    except InvalidParameterError as e:
        flag = None
        if parser is not None and args is not None and e.name and not e.name.startswith("-"):
            flag = flag_of(parser, args.command, e.name)
        fail(f"{command}: error: {flag + ': ' if flag else ''}{e}")
        return ExitCode.USAGE
    except DataFileError as e:
        fail(f"{command}: error: {e}")
        return ExitCode.USAGE
    except (IntegrationError, GaitMapBuildError, PlantError) as e:
        fail(f"{command}: {e}")
        return ExitCode.FAILED
    except BrokenPipeError:  # stdout's reader has gone: nothing more can be said there
        _quiet_stdout()
        return ExitCode.FAILED
    except OSError as e:  # the machine's, not the input's: a full disk, a lost device
        where = f"{e.filename}: " if e.filename else ""
        fail(f"{command}: error: {where}{e.strerror or e}")
        return ExitCode.FAILED
    except MemoryError:
        fail(f"{command}: error: out of memory")
        return ExitCode.FAILED
    except KeyboardInterrupt:
        fail(f"{command}: interrupted")
        return ExitCode.INTERRUPTED
