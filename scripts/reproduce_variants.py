"""Table III under every plant and map setting: the stopping plant (the firmware's way) against
the continuous one, 1 and 2 cycles per command, the steady map against the command map, the
paper's drag against the fitted one, and the former ablations; one JSON per variant (the
``tripedal reproduce --json`` schema) and a summary.

    python scripts/reproduce_variants.py --out-dir docs              # every variant, about 5 min on 2 cores
    python scripts/reproduce_variants.py --out-dir /tmp/t --only default,continuous

Each variant is also one ``tripedal reproduce`` command (printed with ``--commands``). The
default variant writes ``reproduce.json`` and Fig. 5 (``fig5.png``); the summary
(``reproduce_variants.json``) holds every variant's means, completed runs and PI's reductions,
and the tables of README and docs/control.md are printed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from tripedal._json import write_json
from tripedal.experiments import CONDITIONS, PAPER_REDUCTION_PCT, PAPER_TABLE_III, ReproduceSettings, Reproduction, reproduce
from tripedal.plant import Imperfections

#: name -> (file stem, settings beyond the defaults, the flags of `tripedal reproduce`)
VARIANTS: dict[str, tuple[str, dict[str, Any], str]] = {
    "default": ("reproduce", {}, ""),
    "command_map": ("reproduce_command_map", {"gait_map": "command"}, "--map command"),
    "2cycles": ("reproduce_2cycles", {"cycles_per_command": 2}, "--cycles-per-command 2"),
    "2cycles_command_map": (
        "reproduce_2cycles_command_map",
        {"cycles_per_command": 2, "gait_map": "command"},
        "--cycles-per-command 2 --map command",
    ),
    "continuous": ("reproduce_continuous", {"continuous": True}, "--continuous"),
    "continuous_2cycles": ("reproduce_continuous_2cycles", {"continuous": True, "cycles_per_command": 2}, "--continuous --cycles-per-command 2"),
    "fitted_wind": ("reproduce_fitted_wind", {"wind": "fitted"}, "--wind fitted"),
    "fitted_wind_2cycles": ("reproduce_fitted_wind_2cycles", {"wind": "fitted", "cycles_per_command": 2}, "--wind fitted --cycles-per-command 2"),
    "uniform_wind": ("reproduce_uniform_wind", {"wind": "uniform"}, "--wind uniform"),
    "latency1": ("reproduce_latency1", {"imperfections": Imperfections(command_latency=1)}, "--latency 1"),
    "perfect": ("reproduce_perfect", {"imperfections": Imperfections.none()}, "--perfect"),
}
TITLES = {"basic": "No PI", "pi": "With PI", "mpc": "MPC"}
KEPT = ("delta_m", "delta_m_sd", "completion_s", "completion_s_sd", "completed_runs", "runs")


def summary(rep: Reproduction) -> dict[str, Any]:
    cells: dict[str, Any] = {}
    for c in CONDITIONS:
        cells[c] = {k: {key: rep.summary(c, k)[key] for key in KEPT} for k in rep.settings.controllers}
        cells[c]["pi_reduction_pct"] = rep.reduction_pct(c)
        cells[c]["pi_reduction_per_seed_pct"] = rep.paired_reduction_pct(c)
        cells[c]["mpc_reduction_pct"] = rep.reduction_pct(c, "mpc", "pi")
    return {"settings": rep.settings.as_dict(), "cells": cells, "elapsed_s": rep.elapsed_s}


def table(name: str, s: dict[str, Any]) -> str:
    """Table III of one variant, markdown, beside the paper's."""
    lines = [
        f"**{name}**",
        "",
        "| | No flow Delta [m] | T_c [s] | 0 deg Delta | T_c | 25 deg Delta | T_c | completed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k in s["settings"]["controllers"]:
        row = [TITLES[k]]
        for c in CONDITIONS:
            m = s["cells"][c][k]
            tc = "–" if m["completion_s"] is None else f"{m['completion_s']:.1f} ± {m['completion_s_sd']:.1f}"
            row += [f"{m['delta_m']:.1f} ± {m['delta_m_sd']:.1f}", tc]
        row.append(", ".join(str(s["cells"][c][k]["completed_runs"]) for c in CONDITIONS))
        lines.append("| " + " | ".join(row) + " |")
    paper = ["paper No PI / With PI"]
    for c in CONDITIONS:
        paper += [f"{PAPER_TABLE_III[c]['basic'][key]:g} / {PAPER_TABLE_III[c]['pi'][key]:g}" for key in ("delta_m", "completion_s")]
    lines.append("| " + " | ".join(paper) + " | 1, 1, 1 |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out-dir", required=True, help="directory of the JSONs and Fig. 5 (must exist)")
    parser.add_argument("--only", help="comma-separated variants (default all): " + ", ".join(VARIANTS))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2, help="threads (default 2); gait-map's --workers counts processes")
    parser.add_argument("--commands", action="store_true", help="print each variant's `tripedal reproduce` command and stop")
    a = parser.parse_args()
    out = Path(a.out_dir)
    names = list(VARIANTS) if not a.only else [v.strip() for v in a.only.split(",")]
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants {unknown}: allowed are {', '.join(VARIANTS)}")
    if a.commands:
        for n in names:
            stem, _, flags = VARIANTS[n]
            figure = f" --plot {out / 'fig5.png'}" if n == "default" else ""
            print(f"tripedal reproduce {flags} --json {out / (stem + '.json')}{figure}".replace("  ", " "))
        return
    if not out.is_dir():
        parser.error(f"--out-dir {out} does not exist")
    summaries: dict[str, Any] = {}
    t0 = time.perf_counter()
    for n in names:
        stem, changes, flags = VARIANTS[n]
        rep = reproduce(ReproduceSettings(seeds=a.seeds, workers=a.threads, **changes))
        rep.write_json(out / f"{stem}.json")
        if n == "default":
            rep.figure(out / "fig5.png")
        summaries[n] = {"file": f"{stem}.json", "flags": flags, **summary(rep)}
        print(f"{n}: {len(rep.runs)} runs in {rep.elapsed_s:.0f} s; wrote {out / (stem + '.json')}", flush=True)
    file = out / "reproduce_variants.json"
    previous: dict[str, Any] = {}
    if file.exists() and a.only:
        import json

        previous = json.loads(file.read_text())["variants"]
    write_json(file, {"variants": {**previous, **summaries}, "paper_reduction_pct": PAPER_REDUCTION_PCT})
    print(f"wrote {file} ({time.perf_counter() - t0:.0f} s)\n")
    for n, s in summaries.items():
        print(table(n, s) + "\n")
    print("| PI's reduction of Delta (of the means) | no flow | 0 deg flow | 25 deg flow |")
    print("|---|---|---|---|")
    for n, s in summaries.items():
        print(f"| {n} | " + " | ".join(f"{s['cells'][c]['pi_reduction_pct']:.0f} %" for c in CONDITIONS) + " |")
    print("| paper (hardware) | " + " | ".join(f"{PAPER_REDUCTION_PCT[c]} %" for c in CONDITIONS) + " |")


if __name__ == "__main__":
    main()
