"""The documentation: it builds with warnings as errors; every public name (each ``__all__`` entry
of every public module, and each public constant) is in the built reference; the command-line
reference lists every subcommand and option of the parser; the getting-started page runs as
written; and the examples in the package's docstrings pass doctest against the installed package."""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

import tripedal
from doc_blocks import code_blocks, run_shell_block, shell_blocks

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def public_modules() -> list[str]:
    """Every module of the package no part of whose name starts with an underscore."""
    found = [m.name for m in pkgutil.walk_packages(tripedal.__path__, "tripedal.")]
    return ["tripedal", *sorted(n for n in found if not any(part.startswith("_") for part in n.split(".")))]


def public_names(module_name: str) -> list[str]:
    """``__all__`` (without one: the classes and functions the module defines, not starting with
    an underscore) and the upper-case constants the module assigns; no dunders."""
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [k for k, v in vars(module).items() if not k.startswith("_") and getattr(v, "__module__", None) == module_name]
    source = inspect.getsource(module)
    constants = [k for k in vars(module) if k.isupper() and not k.startswith("_") and re.search(rf"^{k}\s*[:=]", source, flags=re.M)]
    return [k for k in dict.fromkeys([*names, *constants]) if not k.startswith("__")]


def inventory(build: Path) -> dict[str, str]:
    """Full name -> role (``py:class``, ...) of every object the built documentation describes."""
    raw = (build / "objects.inv").read_bytes()
    body = zlib.decompress(raw.split(b"\n", 4)[4]).decode("utf-8")
    found = {}
    for line in body.splitlines():
        m = re.match(r"(\S+)\s+(\S+:\S+)\s+-?\d+\s", line)
        if m:
            found[m.group(1)] = m.group(2)
    return found


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    out = tmp_path_factory.mktemp("html")
    run = subprocess.run(
        [sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    return out


def test_the_documentation_builds_without_warnings_with_its_pages(build: Path) -> None:
    for page in ("index", "getting-started", "cli", "control", "surface", "api/index", "api/gait_map", "api/hardware"):
        assert (build / f"{page}.html").stat().st_size > 0, page
    assert "mpc_front.png" in (build / "control.html").read_text(encoding="utf-8")  # the guide's figures come along
    assert (build / "_images" / "mpc_front.png").exists()


def test_every_public_module_is_documented(build: Path) -> None:
    modules = {name for name, role in inventory(build).items() if role == "py:module"}
    assert set(public_modules()) <= modules, f"modules without a section: {sorted(set(public_modules()) - modules)}"
    assert "tripedal.gait_map.limit" in modules


def test_every_public_name_is_in_the_built_reference(build: Path) -> None:
    documented = inventory(build)
    by_name: dict[str, list[str]] = {}
    for full in documented:
        by_name.setdefault(full.rsplit(".", 1)[-1], []).append(full)

    def same_object(full: str, value: object) -> bool:
        module_name, _, attr = full.rpartition(".")
        try:
            return getattr(importlib.import_module(module_name), attr) is value
        except (ImportError, AttributeError):
            return False

    missing = []
    for module_name in public_modules():
        module = importlib.import_module(module_name)
        for name in public_names(module_name):
            value = getattr(module, name)
            # documented under this module, or where it is defined (a re-export is the same object)
            if f"{module_name}.{name}" not in documented and not any(same_object(full, value) for full in by_name.get(name, [])):
                missing.append(f"{module_name}.{name}")
    assert not missing, f"public names the reference does not document: {missing}"


def test_the_cli_reference_is_the_parser(build: Path) -> None:
    import argparse

    from tripedal.cli import build_parser

    page = (build / "cli.html").read_text(encoding="utf-8")
    text = re.sub(r"<[^>]+>", "", page)
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) >= {"simulate", "gait-map", "follow", "reproduce", "run", "calibrate", "virtual-robot", "plot-run"}
    for name, subparser in sub.choices.items():
        assert f'id="cli-{name}"' in page, name
        for action in subparser._actions:
            if action.help is argparse.SUPPRESS:
                continue
            for option in action.option_strings:
                assert option in text, f"tripedal {name} {option}"
    assert "(default 0,30,-30)" in text and "add_robot_arguments" not in text  # usage, not the module's helpers


def test_getting_started_python_blocks_run_in_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    page = DOCS / "getting-started.md"
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    blocks = code_blocks(page, "python")
    assert len(blocks) >= 4
    for line, code in blocks:
        exec(compile(code, f"getting-started.md, block at line {line}", "exec"), namespace)
    plt.close("all")
    for file in ("walk.png", "walk.gif", "map.png", "follow.png"):
        assert (tmp_path / file).stat().st_size > 0, file


def test_getting_started_shell_blocks_run_in_order(tmp_path: Path) -> None:
    blocks = shell_blocks(DOCS / "getting-started.md")
    assert blocks
    for line, commands in blocks:
        written, _ = run_shell_block(f"getting-started.md line {line}", commands, tmp_path)
        assert written


def _docstring_tests(module_name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(module_name)
    return [t for t in doctest.DocTestFinder(exclude_empty=True).find(module, module_name) if t.examples]


@pytest.mark.parametrize("module_name", public_modules())
def test_docstring_examples_pass(module_name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # an example that writes a file writes it here
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in _docstring_tests(module_name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {module_name} failed (output above)"


def test_the_package_has_docstring_examples() -> None:
    # the first examples a user meets: simulate, the gait map, selection, zones, paths, errors
    with_examples = {t.name for m in public_modules() for t in _docstring_tests(m)}
    for name in (
        "tripedal.model.simulate",
        "tripedal.gait_map.maps.GaitMap.alpha_for",
        "tripedal.selection.select_amplitudes",
        "tripedal.gaits.zone_for",
        "tripedal.paths.rectangle",
        "tripedal.exceptions.InvalidParameterError",
    ):
        assert name in with_examples, name
