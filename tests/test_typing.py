"""A user's script type-checks under strict mypy against the installed package, and runs with the
types it was checked with (a float from ``GaitMap.alpha_for(40.0)``, a Figure from
``Trajectory.plot()``, ...); wrong uses of the same calls are refused, so the check can fail."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

USER_SCRIPT = """
import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

import tripedal as tp
from tripedal.experiments import ReproduceSettings, Reproduction
from tripedal.paths import rectangle

robot = tp.Robot()
gait = tp.Gait(amplitudes_deg=(0.0, 30.0, -30.0))
traj: tp.Trajectory = tp.simulate(robot, gait, 1.0, t_eval=np.linspace(0.0, 1.0, 11))
fig: Figure = traj.plot()
ax: Axes = traj.draw(0.5, robot, gait)
table: pd.DataFrame = traj.to_pandas()
rows: int = len(table)

gm: tp.GaitMap = tp.build_gait_map(alphas_deg=[0.0, 10.0, 20.0, 30.0], n_cycles=4, progress=False)
alpha: float = gm.alpha_for(40.0)
alphas: npt.NDArray[np.float64] = gm.alpha_for(np.array([20.0, 40.0]))
listed: npt.NDArray[np.float64] = gm.alpha_for([20.0, 40.0], clip=True)
theta: float = gm.theta_for(10.0)
map_table: pd.DataFrame = gm.to_pandas()
map_ax: Axes = gm.plot()

controller: tp.Controller = tp.Controller.pi()
result: tp.FollowResult = tp.follow_path(tp.SimulatedPlant(), rectangle(0.03, 0.02), controller, max_commands=2)
follow_ax: Axes = result.plot()
follow_table: pd.DataFrame = result.to_pandas()
delta: float = result.delta_m
runs: pd.DataFrame = Reproduction(ReproduceSettings(seeds=1), [], 0.0).to_pandas()

assert isinstance(fig, Figure) and isinstance(ax, Axes) and isinstance(follow_ax, Axes) and isinstance(map_ax, Axes)
assert type(alpha) is float and type(theta) is float
assert isinstance(alphas, np.ndarray) and alphas.shape == (2,) and isinstance(listed, np.ndarray)
assert all(isinstance(t, pd.DataFrame) for t in (table, map_table, follow_table, runs))
print("ran with the checked types")
"""

#: Wrong uses, one a line (never run): the line -> the type mypy must say its expression has.
WRONG_USES = {
    "as_array: npt.NDArray[np.float64] = gm.alpha_for(40.0)": '"float"',
    "as_float: float = gm.alpha_for(np.array([40.0]))": '"ndarray',
    "as_axes: Axes = traj.plot()": '"Figure"',
    "as_figure: Figure = tp.FollowResult.plot(result)": '"Axes"',
    "as_text: str = traj.to_pandas()": '"DataFrame"',
}
WRONG_SCRIPT = (
    "import numpy as np\nimport numpy.typing as npt\nfrom matplotlib.axes import Axes\nfrom matplotlib.figure import Figure\n"
    "import tripedal as tp\n"
    "gm = tp.default_gait_map()\ntraj = tp.simulate(tp.Robot(), tp.Gait((0.0, 30.0, -30.0)), 1.0)\n"
    "result: tp.FollowResult\n" + "\n".join(WRONG_USES) + "\n"
)


def _have(dist: str) -> bool:
    try:
        metadata.version(dist)
    except metadata.PackageNotFoundError:
        return False
    return True


@pytest.fixture(scope="module")
def checked(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    if importlib.util.find_spec("mypy") is None or importlib.util.find_spec("pandas") is None or not _have("pandas-stubs"):
        pytest.skip("needs mypy, pandas and pandas-stubs (the test extras)")
    folder = tmp_path_factory.mktemp("user")
    (folder / "user.py").write_text(USER_SCRIPT, encoding="utf-8")
    (folder / "wrong.py").write_text(WRONG_SCRIPT, encoding="utf-8")
    (folder / "mypy.ini").write_text("[mypy]\nstrict = True\n", encoding="utf-8")  # the user's config, not the project's
    run = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", "mypy.ini", "--cache-dir", "cache", "--no-color-output", "user.py", "wrong.py"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=600,
    )
    return folder, run


def test_a_user_script_passes_strict_mypy(checked: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    _, run = checked
    assert "user.py" not in run.stdout, run.stdout
    assert "note: Revealed type" not in run.stdout


def test_wrong_uses_of_the_same_calls_are_refused(checked: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    _, run = checked
    errors = {int(m.group(1)): m.group(2) for m in re.finditer(r"^wrong\.py:(\d+): error: (.*)$", run.stdout, flags=re.M)}
    first = WRONG_SCRIPT.splitlines().index(next(iter(WRONG_USES))) + 1
    for k, (line, expression) in enumerate(WRONG_USES.items()):
        message = errors.get(first + k, "")
        assert "Incompatible types in assignment" in message and f"expression has type {expression}" in message, f"{line}: {message or run.stdout}"
    assert len(errors) == len(WRONG_USES), run.stdout


def test_the_user_script_runs_with_the_types_it_was_checked_with(checked: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    folder, _ = checked
    run = subprocess.run(
        [sys.executable, "user.py"], cwd=folder, capture_output=True, text=True, timeout=120, env={**os.environ, "MPLBACKEND": "Agg"}
    )
    assert run.returncode == 0, run.stderr
    assert "ran with the checked types" in run.stdout
