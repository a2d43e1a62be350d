"""Benchmark of the stiff-aware integrators: one 10 s problem through every integrator, in one process and one run.

Problem: gait (10, 30, -30) deg at 1 Hz, default robot, mu 0.85, from rest, t in [0, 10] s,
rtol 1e-8, atol 1e-10, friction eps 1e-4 m/s (and 1e-5, 1e-6 for the scaling).

Rows: tripedal rk45 / rodas5p / auto (Rust), SciPy RK45 and LSODA with a Python right-hand side,
numbalsoda LSODA with a numba right-hand side (skipped with a note when numba / numbalsoda are
not installed; they are not tripedal dependencies). Prints the median wall time of several runs,
evaluation counts, the end position and its distance to a tight reference (tripedal rodas5p at
rtol 1e-12), the ratios, and a work-precision table (equal accuracy) at eps 1e-4.

SciPy RK45 at eps 1e-4 needs ~2 M Python right-hand sides for 10 s (minutes): by default it is run
once over ``--scipy-rk45-span`` seconds (1 s) and its time scaled by 10 / span (marked "scaled").
Usage: python benches/bench_stiff.py [--repeats 5] [--scipy-rk45-span 1] [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

import tripedal as tp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference_model import make_rhs

AMPLITUDES = (10.0, 30.0, -30.0)
T_END = 10.0
RTOL, ATOL = 1e-8, 1e-10


def median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    out = fn()  # warm-up (and numba compilation)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def tripedal_row(method: str, eps: float, repeats: int, rtol: float = RTOL, atol: float = ATOL) -> dict[str, Any]:
    robot, gait = tp.Robot(friction_eps=eps), tp.Gait(AMPLITUDES)
    options = tp.SolverOptions(method=method, rtol=rtol, atol=atol)
    wall, traj = median_time(lambda: tp.simulate(robot, gait, T_END, t_eval=[T_END], options=options), repeats)
    traj.raise_for_status()
    return dict(name=f"tripedal {method}", wall=wall, nfev=traj.nfev, njev=traj.njev, end=traj.state[-1, :2], note="")


def scipy_row(method: str, eps: float, repeats: int, span: float) -> dict[str, Any]:
    from scipy.integrate import solve_ivp

    rhs = make_rhs(AMPLITUDES, eps=eps)
    solve = lambda: solve_ivp(rhs, (0.0, span), np.zeros(6), method=method, rtol=RTOL, atol=ATOL, t_eval=[span])  # noqa: E731
    if span < T_END:
        t0 = time.perf_counter()
        sol = solve()
        wall = (time.perf_counter() - t0) * T_END / span
        note = f"ran {span:g} s once, time scaled x{T_END / span:g}"
        return dict(name=f"scipy {method}", wall=wall, nfev=sol.nfev, njev=sol.njev, end=None, note=note)
    wall, sol = median_time(solve, repeats)
    return dict(name=f"scipy {method}", wall=wall, nfev=sol.nfev, njev=sol.njev, end=sol.y[:2, -1], note="")


def numbalsoda_solver(eps: float) -> Optional[Callable[[float, float], np.ndarray]]:
    """``solve(rtol, atol) -> end state`` by numbalsoda's LSODA with a numba cfunc, or None."""
    try:
        import numba as nb
        from numbalsoda import lsoda, lsoda_sig
    except ImportError:
        return None
    a0, a1, a2 = (math.radians(v) for v in AMPLITUDES)
    w, mass, inertia, hr, ll, mu = 2.0 * math.pi, 0.888, 1.0e-3, 0.05, 0.075, 0.85
    weight, b1, b2 = mass * 9.81, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0

    @nb.njit(inline="always")
    def limb(a: float, b: float, s: float, c: float, xi: float, om: float, vx: float, vy: float) -> tuple[float, float, float, float]:
        phi, rate = a * s, om + a * w * c
        hx, hy = hr * math.cos(xi + b), hr * math.sin(xi + b)
        lx, ly = ll * math.cos(xi + b + phi), ll * math.sin(xi + b + phi)
        return hx + lx, hy + ly, vx - om * hy - rate * ly, vy + om * hx + rate * lx

    @nb.cfunc(lsoda_sig)
    def rhs(t, z, dz, p):  # type: ignore[no-untyped-def]
        vx, vy, xi, om = z[2], z[3], z[4], z[5]
        s, c = math.sin(w * t), math.cos(w * t)
        d0x, d0y, u0x, u0y = limb(a0, 0.0, s, c, xi, om, vx, vy)
        d1x, d1y, u1x, u1y = limb(a1, b1, s, c, xi, om, vx, vy)
        d2x, d2y, u2x, u2y = limb(a2, b2, s, c, xi, om, vx, vy)
        c01, c12, c20 = d0x * d1y - d0y * d1x, d1x * d2y - d1y * d2x, d2x * d0y - d2y * d0x
        det = c01 + c12 + c20
        k0 = -mu * weight * c12 / det / math.sqrt(u0x * u0x + u0y * u0y + eps * eps)
        k1 = -mu * weight * c20 / det / math.sqrt(u1x * u1x + u1y * u1y + eps * eps)
        k2 = -mu * weight * c01 / det / math.sqrt(u2x * u2x + u2y * u2y + eps * eps)
        dz[0], dz[1], dz[4] = vx, vy, om
        dz[2] = (k0 * u0x + k1 * u1x + k2 * u2x) / mass
        dz[3] = (k0 * u0y + k1 * u1y + k2 * u2y) / mass
        dz[5] = (k0 * (d0x * u0y - d0y * u0x) + k1 * (d1x * u1y - d1y * u1x) + k2 * (d2x * u2y - d2y * u2x)) / inertia

    address, times = rhs.address, np.array([0.0, T_END])

    def solve(rtol: float, atol: float) -> np.ndarray:
        usol, ok = lsoda(address, np.zeros(6), times, rtol=rtol, atol=atol, mxstep=10**8)
        if not ok:
            raise RuntimeError("numbalsoda LSODA failed")
        return usol[-1]

    return solve


def print_table(rows: list[dict[str, Any]], reference: np.ndarray, base: str) -> None:
    base_wall = next((r["wall"] for r in rows if r["name"] == base), None)
    print(
        f"{'integrator':<22} {'wall [ms]':>10} {'nfev':>10} {'njev':>7} {'x_end [m]':>13} {'y_end [m]':>13} {'|err| [m]':>9} {'vs ' + base:>22}  note"
    )
    for r in rows:
        end = r["end"]
        pos = f"{end[0]:13.9f} {end[1]:13.9f} {np.hypot(*(end - reference)):9.1e}" if end is not None else f"{'-':>13} {'-':>13} {'-':>9}"
        ratio = f"{r['wall'] / base_wall:.2f}x time" if base_wall else "-"
        nfev = "-" if r["nfev"] is None else str(r["nfev"])
        njev = "-" if r["njev"] is None else str(r["njev"])
        print(f"{r['name']:<22} {1e3 * r['wall']:10.2f} {nfev:>10} {njev:>7} {pos} {ratio:>22}  {r['note']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per row; the median is printed (default 5)")
    parser.add_argument(
        "--scipy-rk45-span",
        type=float,
        default=1.0,
        help="seconds SciPy RK45 integrates at eps 1e-4 (default 1, time scaled to 10 s; 10 runs it fully)",
    )
    parser.add_argument("--quick", action="store_true", help="eps 1e-4 only, no SciPy RK45")
    a = parser.parse_args()
    print(f"gait {AMPLITUDES} deg, 1 Hz, mu 0.85, {T_END:g} s from rest, rtol {RTOL:g}, atol {ATOL:g}; medians of {a.repeats} runs")
    nbsolve_by_eps = {}
    summary = []
    for eps in (1e-4,) if a.quick else (1e-4, 1e-5, 1e-6):
        ref = tp.simulate(
            tp.Robot(friction_eps=eps), tp.Gait(AMPLITUDES), T_END, t_eval=[T_END], options=tp.SolverOptions(method="rodas5p", rtol=1e-12, atol=1e-14)
        ).state[-1, :2]
        print(f"\n== eps = {eps:g} m/s (reference end position: rodas5p at rtol 1e-12: {ref[0]:.10f}, {ref[1]:.10f} m)")
        rows = [tripedal_row(m, eps, a.repeats) for m in ("rodas5p", "auto")]
        rows.append(tripedal_row("rk45", eps, 1 if eps < 1e-4 else a.repeats))
        nbsolve = numbalsoda_solver(eps)
        nbsolve_by_eps[eps] = nbsolve
        if nbsolve is None:
            rows.append(
                dict(
                    name="numbalsoda LSODA",
                    wall=math.nan,
                    nfev=None,
                    njev=None,
                    end=None,
                    note="skipped: numba/numbalsoda not installed (pip install numba numbalsoda)",
                )
            )
        else:
            wall, end = median_time(lambda solve=nbsolve: solve(RTOL, ATOL), a.repeats)
            rows.append(dict(name="numbalsoda LSODA", wall=wall, nfev=None, njev=None, end=end[:2], note="numba cfunc rhs; counters not exposed"))
        if eps == 1e-4:
            rows.append(scipy_row("LSODA", eps, 1, T_END))
            if not a.quick:
                rows.append(scipy_row("RK45", eps, 1, min(a.scipy_rk45_span, T_END)))
        print_table(rows, ref, "numbalsoda LSODA" if nbsolve else "tripedal rk45")
        summary.append((eps, rows[0]))

    if len(summary) > 1:
        base = summary[0][1]
        print("\n== rodas5p cost scaling with eps (rtol 1e-8)")
        for eps, row in summary:
            print(
                f"eps {eps:g}: {1e3 * row['wall']:.2f} ms, nfev {row['nfev']}, njev {row['njev']} -> "
                f"{row['wall'] / base['wall']:.2f}x time, {row['nfev'] / base['nfev']:.2f}x nfev of eps 1e-4"
            )

    eps = 1e-4
    ref = tp.simulate(
        tp.Robot(friction_eps=eps), tp.Gait(AMPLITUDES), T_END, t_eval=[T_END], options=tp.SolverOptions(method="rodas5p", rtol=1e-12, atol=1e-14)
    ).state[-1, :2]
    print(f"\n== work-precision at eps {eps:g} (equal accuracy): end-position error [m] and median wall time [ms]")
    print(f"{'rtol (atol = rtol/100)':>22} {'rodas5p err':>12} {'rodas5p ms':>11} {'numbalsoda err':>15} {'numbalsoda ms':>14}")
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        r = tripedal_row("rodas5p", eps, a.repeats, rtol=rtol, atol=rtol / 100)
        line = f"{rtol:>22g} {np.hypot(*(r['end'] - ref)):12.1e} {1e3 * r['wall']:11.2f}"
        nbsolve = nbsolve_by_eps[eps]
        if nbsolve is not None:
            wall, end = median_time(lambda solve=nbsolve, tol=rtol: solve(tol, tol / 100), a.repeats)
            line += f" {np.hypot(*(end[:2] - ref)):15.1e} {1e3 * wall:14.2f}"
        print(line)


if __name__ == "__main__":
    main()
