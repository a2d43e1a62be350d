"""The MPC's Δ–T_c front: its time weight swept from "error only" to "time only".

Runs the model-predictive follower at every time weight of ``--weights`` (and the basic update
and the PI controller as reference points) on the reproduction's rectangle, over ``--seeds``
plant seeds, in no flow and in 25 deg flow (the measured wind), on a thread pool as
``tripedal reproduce`` does. Prints a table and writes ``mpc_front.png`` (``--out``): mean completion
time T_c [s] (over the completed runs) against mean Δ [m] (over all runs), one panel per flow,
each point labelled with its weight, error bars one standard deviation over the seeds; a point
with runs that did not complete is hollow and says how many did.

``python scripts/mpc_front.py`` (a few minutes on 2 cores); ``--out docs/mpc_front.png`` rebuilds the figure of
docs/control.md, which was measured on the continuous plant (commands back to back): ``--continuous``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from tripedal import _validation as check
from tripedal.control import default_selector
from tripedal.exceptions import InvalidParameterError
from tripedal.experiments import CONDITIONS, ReproduceSettings, RunSummary, run_one
from tripedal.plotting import figure_path, new_figure

WEIGHTS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 64.0)
FLOWS = ("no_flow", "flow_25deg")
REFERENCES = ("basic", "pi")
_FLOW_TITLES = {"no_flow": "no flow", "flow_0deg": "0 deg flow", "flow_25deg": "25 deg flow"}


@dataclass(frozen=True)
class FrontPoint:
    """One controller setting in one flow: ``controller`` ("mpc", "basic" or "pi"),
    ``time_weight`` [-] (None for the references), ``condition``, and its runs."""

    controller: str
    time_weight: Optional[float]
    condition: str
    runs: tuple[RunSummary, ...]

    @property
    def label(self) -> str:
        return f"{self.time_weight:g}" if self.time_weight is not None else {"basic": "basic", "pi": "PI"}[self.controller]

    @property
    def completed(self) -> int:
        return sum(r.completed for r in self.runs)

    def delta_m(self) -> tuple[float, float]:
        """Mean and sd over every run of Δ [m]."""
        return _mean_sd([r.delta_m for r in self.runs])

    def completion_s(self) -> tuple[float, float]:
        """Mean and sd over the completed runs of T_c [s] (nan if none completed)."""
        return _mean_sd([r.completion_s for r in self.runs if r.completed])


def _mean_sd(values: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else 0.0


def front(
    weights: Sequence[float] = WEIGHTS,
    seeds: int = 5,
    conditions: Sequence[str] = FLOWS,
    references: Sequence[str] = REFERENCES,
    settings: Optional[ReproduceSettings] = None,
) -> list[FrontPoint]:
    """Every point of the front: each of ``weights`` [-] (each >= 0) for the MPC, then each of
    ``references`` ("basic", "pi"), in each of ``conditions`` (names of
    :data:`tripedal.experiments.CONDITIONS`), over plant seeds ``0 .. seeds - 1`` (from
    ``settings.first_seed``); ``settings`` gives everything else (default
    :class:`ReproduceSettings`: its rectangle, command limit, wind and ``workers`` threads)."""
    base = ReproduceSettings() if settings is None else check.instance("settings", settings, ReproduceSettings, "a ReproduceSettings or None")
    seeds = check.integer("seeds", seeds, minimum=1, maximum=1000)
    if not isinstance(weights, (list, tuple)) or not all(check._is_number(w) for w in weights):
        raise InvalidParameterError.of("weights", weights, "a sequence of time weights >= 0 [-]")
    weights = tuple(check.non_negative("weights", w, "-") for w in weights)
    for name, values, allowed in (("conditions", conditions, tuple(CONDITIONS)), ("references", references, REFERENCES)):
        if not isinstance(values, (list, tuple)) or not all(v in allowed for v in values):
            raise InvalidParameterError.of(name, values, "a sequence of names from " + ", ".join(allowed))
    if not conditions or not (weights or references):
        raise InvalidParameterError.of("conditions", conditions, "at least one condition and one weight or reference")
    select = default_selector()
    settings_for = {w: dataclasses.replace(base, mpc_time_weight=w) for w in weights}
    cells = [("mpc", w, c) for c in conditions for w in weights] + [(k, None, c) for c in conditions for k in references]
    with ThreadPoolExecutor(max_workers=base.workers) as pool:
        futures = {
            cell: [
                pool.submit(run_one, base if cell[1] is None else settings_for[cell[1]], cell[2], cell[0], seed, select)
                for seed in range(base.first_seed, base.first_seed + seeds)
            ]
            for cell in cells
        }
        # the keys mix None and float widths
        return [FrontPoint(k, w, c, tuple(f.result() for f in futures[(k, w, c)])) for k, w, c in cells]  # type: ignore[index]


def table(points: Sequence[FrontPoint]) -> str:
    """The front as text: per flow and setting, Δ [m] and T_c [s] (mean +- sd) and runs completed."""
    lines = [f"{'flow':<13}{'setting':<10}{'Delta [m]':>18}{'T_c [s]':>16}{'completed':>11}"]
    for p in points:
        (d, d_sd), (tc, tc_sd) = p.delta_m(), p.completion_s()
        setting = f"w {p.label}" if p.time_weight is not None else p.label
        lines.append(f"{_FLOW_TITLES[p.condition]:<13}{setting:<10}{d:>9.2f} +- {d_sd:5.2f}{tc:>8.1f} +- {tc_sd:4.1f}{p.completed:>7}/{len(p.runs)}")
    return "\n".join(lines)


def plot(points: Sequence[FrontPoint], path: Any) -> Path:
    """Writes the front to ``path`` (a figure file): one panel per flow, mean T_c [s] on x,
    mean Δ [m] on y. Returns the path written."""
    file = figure_path("path", path)
    conditions = list(dict.fromkeys(p.condition for p in points))
    fig = new_figure((5.2 * len(conditions), 4.6), for_file=True)
    axes = fig.subplots(1, len(conditions), squeeze=False)[0]
    styles = {"mpc": ("C0", "o"), "pi": ("C1", "s"), "basic": ("C3", "D")}
    for ax, condition in zip(axes, conditions):
        here = [p for p in points if p.condition == condition]
        mpc = sorted((p for p in here if p.controller == "mpc"), key=lambda p: p.time_weight or 0.0)
        if mpc:
            ax.plot([p.completion_s()[0] for p in mpc], [p.delta_m()[0] for p in mpc], "-", color="C0", lw=0.8, alpha=0.6, zorder=1)
        # Neighbouring weights often land close together: their labels take turns around the point.
        offsets = [(7, 4), (7, -11), (-16, 6), (-16, -12)]
        for n, p in enumerate(here):
            color, marker = styles[p.controller]
            (d, d_sd), (tc, tc_sd) = p.delta_m(), p.completion_s()
            if not math.isfinite(tc):
                continue
            full = p.completed == len(p.runs)
            ax.errorbar(tc, d, xerr=tc_sd, yerr=d_sd, fmt="none", ecolor=color, elinewidth=0.8, alpha=0.3, zorder=2)
            ax.plot(tc, d, marker, color=color, mfc=color if full else "white", ms=7, zorder=3)
            note = p.label if full else f"{p.label} ({p.completed}/{len(p.runs)} done)"
            offset = offsets[n % len(offsets)] if p.controller == "mpc" else (8, -13)
            ax.annotate(note, (tc, d), xytext=offset, textcoords="offset points", fontsize="small", color=color, zorder=4)
        missing = [p.label for p in here if not math.isfinite(p.completion_s()[0])]
        if missing:
            ax.text(0.02, 0.02, "no run completed: " + ", ".join(missing), transform=ax.transAxes, fontsize="small")
        ax.set_title(f"{_FLOW_TITLES[condition]} ({len(here[0].runs)} seeds)", fontsize="medium")
        ax.set_xlabel("mean completion time T_c [s]")
        ax.set_ylabel("mean cumulative error Δ [m]")
        ax.grid(alpha=0.3)
    names = {"mpc": "MPC (time weight)", "pi": "PI", "basic": "basic"}
    handles = [axes[0].plot([], [], styles[k][1], color=styles[k][0], label=name)[0] for k, name in names.items()]
    handles.append(axes[0].plot([], [], "o", color="C0", mfc="white", label="not every run completed")[0])
    axes[0].legend(handles=handles, loc="upper right", fontsize="small")
    fig.savefig(file, dpi=120)
    return file


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--weights", default=",".join(f"{w:g}" for w in WEIGHTS), help="comma-separated MPC time weights [-]")
    p.add_argument("--seeds", type=int, default=5, help="plant seeds 0 .. seeds - 1 (default 5)")
    p.add_argument("--threads", type=int, default=2, help="threads (default 2); gait-map's --workers counts processes")
    p.add_argument("--continuous", action="store_true", help="the continuous plant (commands back to back) instead of the stopping one")
    p.add_argument("--out", type=Path, default=Path("mpc_front.png"), help="figure to write (default mpc_front.png here)")
    a = p.parse_args()
    try:
        weights = [float(w) for w in a.weights.split(",")]
    except ValueError:
        raise SystemExit(f"--weights: {a.weights!r} is not a comma-separated list of numbers") from None
    t0 = time.perf_counter()
    points = front(weights, a.seeds, settings=ReproduceSettings(workers=a.threads, continuous=a.continuous))
    print(table(points))
    print(f"wrote {plot(points, a.out)} ({sum(len(p.runs) for p in points)} runs in {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
