"""The command line's shared pieces: one set of integrator flags with SolverOptions' defaults, the
renamed ``run --max-commands``, typed ``--fault`` values, output paths checked before the work
starts, and sizes refused before anything is built."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

import tripedal.control
import tripedal.experiments
import tripedal.gait_map
from tripedal import InvalidParameterError, SolverOptions, cli
from tripedal.hardware.emulator import VirtualFaults

SIMULATING = ("simulate", "gait-map", "follow", "reproduce")


def parse(*argv: str) -> argparse.Namespace:
    return cli.build_parser().parse_args(list(argv))


@pytest.mark.parametrize("command", SIMULATING)
def test_every_simulating_subcommand_has_the_solver_options_defaults(command: str) -> None:
    a = parse(command)
    assert cli.options_from_args(a) == SolverOptions()


def test_run_counts_commands_and_keeps_the_old_flag_as_a_hidden_alias(capsys: pytest.CaptureFixture[str]) -> None:
    ports = ("run", "--motor-port", "a", "--camera-port", "b")
    assert parse(*ports).max_commands == 100
    assert parse(*ports, "--max-commands", "7").max_commands == 7
    assert parse(*ports, "--max-cycles", "3").max_commands == 3
    with pytest.raises(SystemExit):
        parse("run", "--help")
    text = capsys.readouterr().out
    assert "--max-commands" in text and "--max-cycles" not in text


def test_virtual_robot_seed_defaults_to_0_as_its_help_says(capsys: pytest.CaptureFixture[str]) -> None:
    assert parse("virtual-robot").seed == 0
    with pytest.raises(SystemExit):
        parse("virtual-robot", "--help")
    assert "(default 0)" in " ".join(capsys.readouterr().out.split())


def test_fault_values_follow_the_field_types() -> None:
    pairs = [("reboot_at", "3"), ("motor_silent", "yes"), ("camera_silent", "0"), ("empty_rate", "0.5"), ("vanish_port", "camera")]
    values = cli.fault_values(VirtualFaults, pairs)
    assert values == {"reboot_at": 3, "motor_silent": True, "camera_silent": False, "empty_rate": 0.5, "vanish_port": "camera"}
    assert type(values["reboot_at"]) is int and type(values["empty_rate"]) is float
    for bad in [("reboot_at", "3.5"), ("motor_silent", "maybe"), ("gremlins", "1")]:
        with pytest.raises(InvalidParameterError, match="--fault"):
            cli.fault_values(VirtualFaults, [bad])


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
        (cli, "simulate"),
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
