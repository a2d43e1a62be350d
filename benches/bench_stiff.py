"""Every integrator on one 10 s problem, in one process, timed interleaved.

Problem: gait (10, 30, -30) deg at 1 Hz, default robot, mu 0.85, from rest, t in [0, 10] s,
rtol 1e-8, atol 1e-10, friction eps 1e-4 and 1e-6 m/s (1e-5 too without ``--quick``).

Rows: tripedal bdf / auto / rodas5p / rk45 (Rust), numbalsoda's LSODA with a numba right-hand
side (skipped with a note when numba / numbalsoda are not installed; they are not tripedal
dependencies and need a Fortran compiler to build), SciPy's LSODA with a plain-float Python
right-hand side (once, eps 1e-4). The timed rows run in rounds, one call of each per round, so a
change in the machine's load hits every row alike; the median of the rounds is printed with the
end position's distance to a tight reference (rodas5p at rtol 1e-12). Then a work-precision
table (rtol 1e-5 .. 1e-9) of bdf, rodas5p and numbalsoda at each eps.

Usage: python benches/bench_stiff.py [--repeats 9] [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

import tripedal as tp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference_model import make_rhs

AMPLITUDES = (10.0, 30.0, -30.0)
T_END = 10.0
RTOL, ATOL = 1e-8, 1e-10
Solve = Callable[[], np.ndarray]


def interleaved(solvers: dict[str, Solve], repeats: int) -> dict[str, tuple[float, np.ndarray]]:
    """Median wall time [s] and end position [m] of each solver, timed in rounds."""
    ends = {name: solve() for name, solve in solvers.items()}  # warm-up (and numba compilation)
    times: dict[str, list[float]] = {name: [] for name in solvers}
    for _ in range(repeats):
        for name, solve in solvers.items():
            t0 = time.perf_counter()
            ends[name] = solve()
            times[name].append(time.perf_counter() - t0)
    return {name: (statistics.median(times[name]), ends[name]) for name in solvers}


def tripedal_solver(method: str, eps: float, rtol: float = RTOL, atol: float = ATOL) -> tuple[Solve, tp.Trajectory]:
    robot, gait = tp.Robot(friction_eps=eps), tp.Gait(AMPLITUDES)
    options = tp.SolverOptions(method=method, rtol=rtol, atol=atol)

    def solve() -> np.ndarray:
        return np.asarray(tp.simulate(robot, gait, T_END, t_eval=[T_END], options=options).raise_for_status().state[-1, :2])

    return solve, tp.simulate(robot, gait, T_END, t_eval=[T_END], options=options)


def numbalsoda_solver(eps: float) -> Optional[Callable[[float, float], np.ndarray]]:
    """``solve(rtol, atol) -> end position`` by numbalsoda's LSODA with a numba cfunc, or None."""
    try:
        import numba as nb
        from numbalsoda import lsoda, lsoda_sig
    except ImportError:
        return None
    a0, a1, a2 = (math.radians(v) for v in AMPLITUDES)
    w, mass, inertia, hr, ll, mu = 2.0 * math.pi, 0.888, 1.0e-3, 0.05, 0.075, 0.85
    weight, b1, b2 = mass * 9.81, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0

    @nb.njit(inline="always")  # type: ignore[untyped-decorator,unused-ignore]
    def limb(a: float, b: float, s: float, c: float, xi: float, om: float, vx: float, vy: float) -> tuple[float, float, float, float]:
        phi, rate = a * s, om + a * w * c
        hx, hy = hr * math.cos(xi + b), hr * math.sin(xi + b)
        lx, ly = ll * math.cos(xi + b + phi), ll * math.sin(xi + b + phi)
        return hx + lx, hy + ly, vx - om * hy - rate * ly, vy + om * hx + rate * lx

    @nb.cfunc(lsoda_sig)
    def rhs(t, z, dz, p):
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
        return np.asarray(usol[-1, :2])

    return solve


def scipy_lsoda(eps: float) -> tuple[float, np.ndarray, int, int]:
    from scipy.integrate import solve_ivp

    t0 = time.perf_counter()
    sol = solve_ivp(make_rhs(AMPLITUDES, eps=eps), (0.0, T_END), np.zeros(6), method="LSODA", rtol=RTOL, atol=ATOL, t_eval=[T_END])
    return time.perf_counter() - t0, sol.y[:2, -1], sol.nfev, sol.njev


def reference(eps: float) -> np.ndarray:
    options = tp.SolverOptions(method="rodas5p", rtol=1e-12, atol=1e-14)
    return np.asarray(tp.simulate(tp.Robot(friction_eps=eps), tp.Gait(AMPLITUDES), T_END, t_eval=[T_END], options=options).state[-1, :2])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=9, help="timed rounds; the median is printed (default 9)")
    parser.add_argument("--quick", action="store_true", help="eps 1e-4 and 1e-6 only, no rk45 below 1e-4, no SciPy")
    a = parser.parse_args()
    print(f"gait {AMPLITUDES} deg, 1 Hz, mu 0.85, {T_END:g} s from rest, rtol {RTOL:g}, atol {ATOL:g}; medians of {a.repeats} interleaved rounds")
    eps_values = (1e-4, 1e-6) if a.quick else (1e-4, 1e-5, 1e-6)
    for eps in eps_values:
        ref = reference(eps)
        print(f"\n== eps = {eps:g} m/s (reference end position: rodas5p at rtol 1e-12: {ref[0]:.10f}, {ref[1]:.10f} m)")
        methods = ["bdf", "auto", "rodas5p"] + (["rk45"] if eps >= 1e-4 else [])
        solvers, counts = {}, {}
        for m in methods:
            solvers[f"tripedal {m}"], traj = tripedal_solver(m, eps)
            counts[f"tripedal {m}"] = (traj.nfev, traj.njev, traj.naccept + traj.nreject)
        nb = numbalsoda_solver(eps)
        if nb is not None:
            solvers["numbalsoda LSODA"] = lambda nb=nb: nb(RTOL, ATOL)  # type: ignore[misc]
        results = interleaved(solvers, a.repeats)
        base = results.get("numbalsoda LSODA", (math.nan, None))[0]
        print(f"{'integrator':<20} {'wall [ms]':>10} {'nfev':>9} {'njev':>6} {'steps':>7} {'|err| [m]':>10} {'numbalsoda / this':>18}")
        for name, (wall, end) in results.items():
            nfev, njev, steps = counts.get(name, ("-", "-", "-"))
            print(f"{name:<20} {1e3 * wall:10.2f} {nfev!s:>9} {njev!s:>6} {steps!s:>7} {np.hypot(*(end - ref)):10.1e} {base / wall:17.2f}x")
        if nb is None:
            print("numbalsoda LSODA: skipped (pip install numba numbalsoda; building numbalsoda needs gfortran)")
        if eps == 1e-4 and not a.quick:
            wall, end, nfev, njev = scipy_lsoda(eps)
            print(f"{'scipy LSODA (once)':<20} {1e3 * wall:10.2f} {nfev:>9} {njev:>6} {'-':>7} {np.hypot(*(end - ref)):10.1e} {base / wall:17.2f}x")

    for eps in (1e-4, 1e-6):
        ref = reference(eps)
        nb = numbalsoda_solver(eps)
        print(f"\n== work-precision at eps {eps:g}: end-position error [m] and median wall time [ms] (atol = rtol / 100)")
        print(f"{'rtol':>6} {'bdf err':>9} {'bdf ms':>8} {'rodas5p err':>12} {'rodas5p ms':>11} {'numbalsoda err':>15} {'numbalsoda ms':>14}")
        for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
            solvers = {m: tripedal_solver(m, eps, rtol, rtol / 100)[0] for m in ("bdf", "rodas5p")}
            if nb is not None:
                solvers["numbalsoda"] = lambda nb=nb, rtol=rtol: nb(rtol, rtol / 100)  # type: ignore[misc]
            res = interleaved(solvers, max(3, a.repeats // 3))
            cells = [f"{np.hypot(*(res[m][1] - ref)):9.1e} {1e3 * res[m][0]:8.2f}" for m in ("bdf",)]
            cells += [f"{np.hypot(*(res['rodas5p'][1] - ref)):12.1e} {1e3 * res['rodas5p'][0]:11.2f}"]
            if nb is not None:
                cells += [f"{np.hypot(*(res['numbalsoda'][1] - ref)):15.1e} {1e3 * res['numbalsoda'][0]:14.2f}"]
            print(f"{rtol:>6g} " + " ".join(cells))


if __name__ == "__main__":
    main()
