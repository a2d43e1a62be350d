"""Every ```python block of the README runs as written, in order, in one namespace (as a reader
pasting them into one notebook would); blocks that need the robot's serial ports are skipped.
Every ```bash block that is not the set-up runs too, command by command in one empty folder (the
hardware block against the virtual robot it starts). The figures the README gives for the simulated
robot alone (not the closed loop) are measured again and must round to what it prints."""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path
from typing import Optional

import numpy as np
import pytest

import tripedal as tp
from doc_blocks import code_blocks, is_install, run_shell_block, shell_blocks
from tripedal import Robot

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks() -> list[tuple[int, str]]:
    return code_blocks(README, "python")


def needs_hardware(code: str) -> bool:
    return "/dev/tty" in code or "COM3" in code


def test_readme_has_python_blocks() -> None:
    blocks = python_blocks()
    assert len(blocks) >= 4
    assert sum(needs_hardware(code) for _, code in blocks) == 1  # only the one driving the real robot


def test_readme_python_blocks_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    has_pandas = importlib.util.find_spec("pandas") is not None
    ran = 0
    for line, code in python_blocks():
        if needs_hardware(code) or ("to_pandas" in code and not has_pandas):
            continue
        exec(compile(code, f"README.md, block at line {line}", "exec"), namespace)
        ran += 1
    plt.close("all")
    assert ran >= 3
    assert (tmp_path / "walk.gif").exists() and (tmp_path / "map.npz").exists()


# --- the README's shell blocks ------------------------------------------------------------------

#: Commands of the README that take long as written run scaled down here (the files they write
#: and read are the same): (subcommand, flag, README value or None, value here).
SCALED: list[tuple[str, str, Optional[str], str]] = [("gait-map", "--monte-carlo", "1000", "8"), ("reproduce", "--seeds", None, "2")]


def test_readme_shell_blocks_are_install_commands_or_run_here() -> None:
    blocks = shell_blocks(README)
    assert sum(is_install(c) for _, c in blocks) == 2
    assert sum(any(c[:2] == ["tripedal", "virtual-robot"] for c in cmds) for _, cmds in blocks) == 1
    assert len(blocks) >= 6


#: The blocks that run here: all but the two that install the package (.ci/run runs those in a fresh venv).
RUNNABLE = [k for k, (_, commands) in enumerate(shell_blocks(README)) if not is_install(commands)]


@pytest.mark.parametrize("index", RUNNABLE)
def test_readme_shell_block_runs_as_written(index: int, tmp_path: Path) -> None:
    """Each block's commands run in order in one empty folder, each one exits 0, and every file a
    command is told to write exists afterwards (so a command never reads a file that the block
    did not write, and none overwrites another's output)."""
    line, commands = shell_blocks(README)[index]
    if any(c[:2] == ["tripedal", "virtual-robot"] for c in commands) and os.name != "posix":
        pytest.skip("the virtual robot needs POSIX pseudo-terminals")
    written, used = run_shell_block(f"README.md line {line}", commands, tmp_path, SCALED)
    assert written
    scaled_here = {k for k, (sub, *_) in enumerate(SCALED) if any(c[:2] == ["tripedal", sub] for c in commands)}
    assert used == scaled_here, "a scaled-down command of SCALED no longer matches the README"


# --- the README's simulated figures ---------------------------------------------------------------


def readme_figures(pattern: str) -> list[str]:
    """The numbers ``pattern``'s groups capture in the README (whitespace and line breaks
    normalised, the typographic minus read as "-")."""
    text = " ".join(README.read_text(encoding="utf-8").split()).replace("−", "-")
    m = re.search(pattern, text)
    assert m, f"the README no longer says {pattern!r}: update this test with it"
    return list(m.groups())


def assert_printed(printed: str, measured: float) -> None:
    """``printed`` is ``measured`` rounded to the decimals it shows (half a unit of its last
    digit, plus a little for another machine's last bits)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    assert abs(float(printed) - measured) <= 0.5 * 10.0**-decimals + 1e-9 * abs(measured), f"the README prints {printed}, the code gives {measured}"


def cycle_steps(robot: Robot, gait: tp.Gait, cycles: int, rtol: float = 1e-10) -> np.ndarray:
    """The state at each cycle boundary, from rest, converged (bdf, tight tolerances)."""
    options = tp.SolverOptions(method="bdf", rtol=rtol, atol=rtol * 1e-2)
    return tp.simulate(robot, gait, cycles * gait.period, t_eval=np.arange(cycles + 1) * gait.period, options=options).raise_for_status().state


def test_readme_reference_figures_of_the_validation_gaits() -> None:
    from tripedal.figures import FIG3_ROTATION, FIG3_TRANSLATION

    first, per_cycle = readme_figures(r"steps (\S+) cm in the first cycle, then (\S+) cm per cycle along \+x")
    x = cycle_steps(Robot(), FIG3_TRANSLATION, 4)[:, 0]
    assert_printed(first, 100 * (x[1] - x[0]))
    assert_printed(per_cycle, 100 * (x[4] - x[3]))
    first, per_cycle = readme_figures(r"at the former default eps 1e-4 m/s: (\S+) and (\S+) cm\)")
    x = cycle_steps(Robot(friction_eps=1e-4), FIG3_TRANSLATION, 4)[:, 0]
    assert_printed(first, 100 * (x[1] - x[0]))
    assert_printed(per_cycle, 100 * (x[4] - x[3]))
    (turn,) = readme_figures(r"phases `\(0, 120, 240\)`, turns (\S+) deg per cycle")
    xi = cycle_steps(Robot(), FIG3_ROTATION, 4)[:, 4]
    assert_printed(turn, np.degrees(xi[4] - xi[3]))


def test_readme_fig3_caption_says_what_the_figure_prints() -> None:
    # scripts/fig3.py: 8 cycles at rtol 1e-8; translation after the first cycle, rotation over all of them
    from tripedal.figures import FIG3_ROTATION, FIG3_TRANSLATION

    (step,) = readme_figures(r"within each cycle and (\S+) cm net per cycle after the first")
    turn_all, turn_steady = readme_figures(r"heading, (\S+) deg per cycle over the 8 cycles \((\S+) after the first\)")
    x = cycle_steps(Robot(), FIG3_TRANSLATION, 8, rtol=1e-8)[:, 0]
    xi = cycle_steps(Robot(), FIG3_ROTATION, 8, rtol=1e-8)[:, 4]
    assert_printed(step, 100 * (x[8] - x[1]) / 7)
    assert_printed(turn_all, np.degrees(xi[8] - xi[0]) / 8)
    assert_printed(turn_steady, np.degrees(xi[8] - xi[7]))


def test_readme_omnidirectional_accuracy_and_the_map_figures() -> None:
    mean, worst = readme_figures(r"`tp.omnidirectional_accuracy\(\)`\): mean \|error\| (\S+) deg, max (\S+) deg")
    report = tp.omnidirectional_accuracy()
    assert_printed(mean, report.mean_abs_error_deg)
    assert_printed(worst, report.max_abs_error_deg)
    gm = tp.default_gait_map()
    own = tp.build_gait_map(mus=[0.85], progress=False)
    below, alpha, span = readme_figures(
        r"M at mu 0.85 lies up to (\S+) deg below M_avg, near alpha (\d+); the three mus of the map span up to (\S+) deg"
    )
    gap = gm.theta_avg_deg - own.theta_deg[0]
    assert_printed(below, float(gap.max()))
    assert float(gm.alphas_deg[np.argmax(gap)]) == float(alpha)
    assert_printed(span, float(np.ptp(gm.theta_deg, axis=0).max()))
    mean, worst = readme_figures(r"\(`build_gait_map\(mus=\[0.85\]\)`\) it is (\S+) deg mean, (\S+) deg max")
    report = tp.omnidirectional_accuracy(own)
    assert_printed(mean, report.mean_abs_error_deg)
    assert_printed(worst, report.max_abs_error_deg)
    (end,) = readme_figures(r"M_avg\(30\) = (\S+) deg, not 60")
    assert_printed(end, float(gm.theta_avg_deg[-1]))
