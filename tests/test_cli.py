"""The command line's shared pieces: one set of integrator flags with SolverOptions' defaults, one
meaning and one default per option name (renamed options keep their old names as hidden aliases
that warn), exit codes as an IntEnum, typed ``--fault`` values, output paths checked before the
work starts, and sizes refused before anything is built."""

from __future__ import annotations

import argparse
import inspect
from pathlib import Path

import pytest

import tripedal.control
import tripedal.experiments
import tripedal.gait_map
from tripedal import InvalidParameterError, SolverOptions, cli
from tripedal.cli.exits import ExitCode
from tripedal.cli.options import options_from_args
from tripedal.cli.virtual import fault_values
from tripedal.hardware.emulator import VirtualFaults

SIMULATING = ("simulate", "gait-map", "follow", "reproduce")
FOLLOW_PATH_MAX_COMMANDS = inspect.signature(tripedal.control.follow_path).parameters["max_commands"].default


def parse(*argv: str) -> argparse.Namespace:
    return cli.build_parser().parse_args(list(argv))


@pytest.mark.parametrize("command", SIMULATING)
def test_every_simulating_subcommand_has_the_solver_options_defaults(command: str) -> None:
    a = parse(command)
    assert options_from_args(a) == SolverOptions()


def test_run_counts_commands_and_keeps_the_old_flag_as_a_hidden_alias_that_warns(capsys: pytest.CaptureFixture[str]) -> None:
    ports = ("run", "--motor-port", "a", "--camera-port", "b")
    assert parse(*ports).max_commands == parse("follow").max_commands == FOLLOW_PATH_MAX_COMMANDS
    assert parse(*ports, "--max-commands", "7").max_commands == 7
    capsys.readouterr()
    assert parse(*ports, "--max-cycles", "3").max_commands == 3
    assert capsys.readouterr().err == "tripedal run: warning: --max-cycles is deprecated (it counts commands): use --max-commands\n"
    with pytest.raises(SystemExit):
        parse("run", "--help")
    text = capsys.readouterr().out
    assert "--max-commands" in text and "--max-cycles" not in text


@pytest.mark.parametrize(
    "command, old, new, value, dest",
    [
        ("reproduce", "--workers", "--threads", "3", "threads"),
        ("follow", "--time-weight", "--mpc-time-weight", "0.5", "mpc_time_weight"),
    ],
)
def test_renamed_options_keep_their_old_names_with_a_one_line_warning(
    command: str, old: str, new: str, value: str, dest: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert getattr(parse(command, old, value), dest) == getattr(parse(command, new, value), dest) != getattr(parse(command), dest)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"tripedal {command}: warning: {old} is deprecated") and err.endswith(f"use {new}\n")


def test_an_option_name_has_one_meaning_and_one_default_across_subcommands() -> None:
    """``--mpc-time-weight`` and ``--reach-radius`` are the same in every subcommand that has
    them, ``--workers`` counts processes wherever it is shown (reproduce's threads are
    ``--threads``), and ``--max-commands`` is each subcommand's library default: follow_path's
    for follow and run, the experiment's for reproduce."""
    assert parse("follow").mpc_time_weight == parse("reproduce").mpc_time_weight == tripedal.experiments.ReproduceSettings().mpc_time_weight
    assert parse("follow").reach_radius == parse("run", "--motor-port", "a", "--camera-port", "b").reach_radius
    assert parse("reproduce").max_commands == tripedal.experiments.ReproduceSettings().max_commands
    assert parse("reproduce").threads == tripedal.experiments.ReproduceSettings().workers
    shown = [
        (name, action)
        for name, sub in next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices.items()
        for action in sub._actions
        if "--workers" in action.option_strings and action.help != argparse.SUPPRESS
    ]
    assert [name for name, _ in shown] == ["gait-map"] and "processes" in str(shown[0][1].help)


def test_the_exit_codes_are_one_int_enum_with_the_shell_values() -> None:
    assert [(c.name, int(c)) for c in ExitCode] == [("OK", 0), ("FAILED", 1), ("USAGE", 2), ("INTERRUPTED", 130)]
    with pytest.raises(SystemExit) as refused:
        cli.main(["follow", "--max-commands", "0"])
    assert refused.value.code == ExitCode.USAGE


def test_virtual_robot_seed_defaults_to_0_as_its_help_says(capsys: pytest.CaptureFixture[str]) -> None:
    assert parse("virtual-robot").seed == 0
    with pytest.raises(SystemExit):
        parse("virtual-robot", "--help")
    assert "(default 0)" in " ".join(capsys.readouterr().out.split())


def test_fault_values_follow_the_field_types() -> None:
    pairs = [("reboot_at", "3"), ("motor_silent", "yes"), ("camera_silent", "0"), ("empty_rate", "0.5"), ("vanish_port", "camera")]
    values = fault_values(VirtualFaults, pairs)
    assert values == {"reboot_at": 3, "motor_silent": True, "camera_silent": False, "empty_rate": 0.5, "vanish_port": "camera"}
    assert type(values["reboot_at"]) is int and type(values["empty_rate"]) is float
    for bad in [("reboot_at", "3.5"), ("motor_silent", "maybe"), ("gremlins", "1")]:
        with pytest.raises(InvalidParameterError, match="--fault"):
            fault_values(VirtualFaults, [bad])


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--cycles", "1", "--out", "{missing}/t.csv"],
        ["simulate", "--cycles", "1", "--plot", "{missing}/p.png"],
        ["gait-map", "--alphas", "10", "--cycles", "2", "--transient", "1", "--out", "{missing}/m.npz"],
        ["follow", "--max-commands", "1", "--out", "{missing}/f.csv"],
        ["reproduce", "--seeds", "1", "--json", "{missing}/r.json"],
    ],
)
def test_a_missing_output_directory_is_refused_before_the_work(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    ran: list[str] = []
    for module, name in [
        (cli.simulation, "simulate"),
        (tripedal.gait_map, "build_gait_map"),
        (tripedal.control, "follow_path"),
        (tripedal.experiments, "reproduce"),
    ]:
        monkeypatch.setattr(module, name, lambda *a, _name=name, **k: ran.append(_name))
    missing = str(tmp_path / "no such dir")
    assert cli.main([arg.format(missing=missing) for arg in argv]) == 2
    assert not ran
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, words",
    [
        (["gait-map", "--alphas", "0:1e9:1e-9"], "at most 100000"),
        (["simulate", "--cycles", "1000000", "--samples-per-cycle", "1000"], "--cycles x --samples-per-cycle"),
        (["follow", "--camera-rate", "1e9"], "camera_rate"),
    ],
)
def test_sizes_are_refused_up_front(argv: list[str], words: str, capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = cli.main(argv)
    except SystemExit as e:
        code = e.code  # type: ignore[assignment]
    assert code == 2
    assert words in capsys.readouterr().err


def test_ctrl_c_that_surfaces_as_another_exception_still_exits_130(capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C landing inside C code may come out as another exception (matplotlib's Agg renderer
    turns it into "ValueError: Invalid bounding box"); the command still ends as interrupted, with
    one line and no traceback, and puts Python's own Ctrl-C handler back."""
    import os
    import signal

    from tripedal.cli.exits import run

    def handler(args: argparse.Namespace) -> ExitCode:
        try:
            os.kill(os.getpid(), signal.SIGINT)  # the handler runs as the call returns
        except KeyboardInterrupt:
            raise ValueError("Invalid bounding box") from None
        return ExitCode.OK

    def parser() -> argparse.ArgumentParser:
        p = argparse.ArgumentParser(prog="tripedal")
        sub = p.add_subparsers(dest="command")
        sub.add_parser("draw").set_defaults(func=handler)
        return p

    assert run(parser, ["draw"]) == ExitCode.INTERRUPTED
    assert capsys.readouterr().err.strip() == "tripedal draw: interrupted"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler

    # Without Ctrl-C the same exception is not hidden.
    def failing(args: argparse.Namespace) -> ExitCode:
        raise ValueError("a bug")

    def parser2() -> argparse.ArgumentParser:
        p = argparse.ArgumentParser(prog="tripedal")
        p.add_subparsers(dest="command").add_parser("draw").set_defaults(func=failing)
        return p

    with pytest.raises(ValueError, match="a bug"):
        run(parser2, ["draw"])
