"""Fits the drag of the paper's flow: the drag area C_d A_d [m^2] for which the stopping plant's
basic and PI rows in flow come closest to the paper's Table III.

For each drag area on a grid, `tripedal reproduce` with the basic and PI controllers (the
measured flow, 10 seeds, the plant and map settings below) gives T_c and Delta per flow. The
simulation's rectangle, camera rate and in-cycle sway set the scale of both (its no-flow T_c and
Delta are not the paper's), so each flow cell is compared relative to the same controller's
no-flow cell, against the paper's same ratios (T_c: basic 39/16 and 21/16, PI 26/18 and 36/18;
Delta: basic 8.12/3.39 and 5.34/3.39, PI 2.81/1.81 and 2.73/1.81). The misfit is the mean of the
8 squared log-ratios (sim ratio over paper ratio) plus, per flow cell, the fraction of its runs
that did not complete (the paper's all did). The absolute misfit (T_c and Delta themselves
against the paper's) is written beside it.

    python scripts/fit_wind.py --out docs/wind_fit.json --plot docs/wind_fit.png
    python scripts/fit_wind.py --cycles-per-command 2 --out /tmp/fit2.json

The fitted value is `tripedal.turbulence.FITTED_DRAG_AREA_M2`, the `fitted` wind of `tripedal
reproduce`; rerun this after a change to the model or the plant and update it.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from tripedal._json import write_json
from tripedal.experiments import PAPER_TABLE_III, ReproduceSettings, Reproduction, reproduce
from tripedal.model import Wind
from tripedal.turbulence import FAN_EDGE_SPEED, FAR_EDGE_SPEED, PAPER_DRAG_AREA_M2

FLOWS = ("flow_0deg", "flow_25deg")
CONTROLLERS = ("basic", "pi")
KEPT = ("delta_m", "completion_s", "completed_runs", "runs")
DEFAULT_AREAS = (0.002, 0.004, 0.006, 0.008, 0.010, 0.012, 0.013, 0.014, 0.015, 0.016, 0.017, 0.018, 0.020)


def ratios(cells: dict[str, dict[str, dict[str, float]]]) -> dict[str, float]:
    """T_c and Delta of each flow cell over the same controller's no-flow cell."""
    out = {}
    for k in CONTROLLERS:
        for c in FLOWS:
            for key in ("completion_s", "delta_m"):
                out[f"{k}/{c}/{key}"] = cells[c][k][key] / cells["no_flow"][k][key]
    return out


def misfit(rep: Reproduction) -> dict[str, Any]:
    """The relative and absolute misfits of one reproduction against the paper (see above)."""
    cells = {c: {k: rep.summary(c, k) for k in CONTROLLERS} for c in ("no_flow", *FLOWS)}
    sim, paper = ratios(cells), ratios(PAPER_TABLE_III)
    incomplete = float(np.mean([1.0 - cells[c][k]["completed_runs"] / cells[c][k]["runs"] for c in FLOWS for k in CONTROLLERS]))

    def log_sq(a: float, b: float) -> float:
        return math.log(a / b) ** 2 if math.isfinite(a) and a > 0 else 4.0  # a cell without a completed run: a factor e^2 off

    relative = float(np.mean([log_sq(sim[key], paper[key]) for key in paper])) + incomplete
    absolute = float(
        np.mean([log_sq(cells[c][k][key], PAPER_TABLE_III[c][k][key]) for c in FLOWS for k in CONTROLLERS for key in ("completion_s", "delta_m")])
    )
    return {
        "misfit": relative,
        "absolute_misfit": absolute + incomplete,
        "incomplete_fraction": incomplete,
        "ratios": sim,
        "cells": {c: {k: {key: m[key] for key in KEPT} for k, m in row.items()} for c, row in cells.items()},
        "reduction_pct": {c: rep.reduction_pct(c) for c in ("no_flow", *FLOWS)},
    }


def force_n(area_m2: float) -> float:
    """The mean drag [N] on the robot at rest in the middle of the measured flow."""
    w = Wind()
    speed = 0.5 * (FAN_EDGE_SPEED + FAR_EDGE_SPEED)
    return 0.5 * w.density * area_m2 * speed**2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="JSON of every grid point and the fit")
    parser.add_argument("--plot", help="PNG of the misfit against the drag area")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2, help="threads (default 2); gait-map's --workers counts processes")
    parser.add_argument("--cycles-per-command", type=int, default=1)
    parser.add_argument("--map", choices=("steady", "command"), default="steady")
    parser.add_argument("--continuous", action="store_true", help="fit the continuous plant instead of the stopping one")
    parser.add_argument("--areas", default=",".join(map(str, DEFAULT_AREAS)), help="drag areas C_d A_d to try [m^2], comma-separated")
    a = parser.parse_args()
    areas = [float(v) for v in a.areas.split(",")]
    points = []
    t0 = time.perf_counter()
    for area in areas:
        settings = ReproduceSettings(
            seeds=a.seeds,
            workers=a.threads,
            controllers=CONTROLLERS,
            wind="measured",
            drag_area_m2=area,
            cycles_per_command=a.cycles_per_command,
            gait_map=a.map,
            continuous=a.continuous,
        )
        m = misfit(reproduce(settings))
        points.append({"drag_area_m2": area, "force_n": force_n(area), **m})
        r = m["reduction_pct"]
        print(
            f"C_d A_d {area:.4f} m^2 ({force_n(area):.3f} N): misfit {m['misfit']:.3f} (absolute {m['absolute_misfit']:.3f}), "
            f"incomplete {100 * m['incomplete_fraction']:.0f} %, PI reductions {r['flow_0deg']:.0f} / {r['flow_25deg']:.0f} %",
            flush=True,
        )
    best = min(points, key=lambda p: p["misfit"])
    result = {
        "settings": {
            "seeds": a.seeds,
            "cycles_per_command": a.cycles_per_command,
            "gait_map": a.map,
            "continuous": a.continuous,
            "wind": "measured",
        },
        "paper_drag_area_m2": PAPER_DRAG_AREA_M2,
        "paper_force_n": force_n(PAPER_DRAG_AREA_M2),
        "fitted_drag_area_m2": best["drag_area_m2"],
        "fitted_force_n": best["force_n"],
        "fitted_over_paper": best["drag_area_m2"] / PAPER_DRAG_AREA_M2,
        "paper_ratios": ratios(PAPER_TABLE_III),
        "points": points,
        "elapsed_s": time.perf_counter() - t0,
    }
    write_json(a.out, result)
    print(
        f"fitted C_d A_d = {best['drag_area_m2']:g} m^2 ({best['force_n']:.3f} N), {best['drag_area_m2'] / PAPER_DRAG_AREA_M2:.2f} x the paper's "
        f"{PAPER_DRAG_AREA_M2:g} m^2; wrote {a.out} ({result['elapsed_s']:.0f} s)"
    )
    if a.plot:
        from tripedal.plotting import new_axes, save

        ax = new_axes(figsize=(6.0, 4.0))
        x = [p["drag_area_m2"] for p in points]
        ax.plot(x, [p["misfit"] for p in points], "o-", label="relative to no flow (fitted)")
        ax.plot(x, [p["absolute_misfit"] for p in points], "s--", label="absolute")
        ax.axvline(PAPER_DRAG_AREA_M2, color="0.5", lw=0.8, label="the paper's C_d A_d")
        ax.axvline(best["drag_area_m2"], color="C3", lw=0.8, label="fitted")
        ax.set_xlabel("C_d A_d [m^2]")
        ax.set_ylabel("misfit [-]")
        ax.set_title("basic and PI in flow against Table III", fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        save(ax, Path(a.plot))
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
