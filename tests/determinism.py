"""The two determinism contracts a test may check, as two named assertions.

- Same build, same machine: a run gives the same bits whatever the thread count, chunking,
  executor (threads, processes, dask), batch size or order, and a saved file reads back the bits
  it was written with. :func:`assert_same_build` checks that, with ``np.array_equal``.
- Across machines (another x86-64 CPU, another libm or NumPy build): the crate's own arithmetic is
  IEEE double without fused multiply-adds, but the transcendental functions it calls (glibc's
  libm picks FMA or non-FMA kernels per CPU) and NumPy's ufuncs (SIMD kernels chosen per CPU) may
  round the last bit differently. An adaptive integrator turns a last-bit difference into a
  difference of the order of its tolerance (measured: one ulp of mass, inertia or limb length
  moves the default map by up to 2.8e-4 deg in theta, 4.6e-4 deg per cycle and 2.1e-7 m in a step
  at rtol 1e-6). Anything stored (the shipped maps, files from earlier builds, the docs' JSON) is
  compared with :func:`assert_across_machines` and a tolerance stated beside it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Cross-machine tolerances of a gait map built at rtol 1e-6 (5x the one-ulp sensitivity above).
MAP_THETA_TOL_DEG = 2.5e-3
MAP_STEP_TOL_M = 1e-6


def assert_same_build(actual: Any, expected: Any, what: str = "") -> None:
    """Bit for bit (NaNs equal): the contract for one build on one machine."""
    a, e = np.asarray(actual), np.asarray(expected)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != {e.shape}"
    equal_nan = a.dtype.kind in "fc" and e.dtype.kind in "fc"
    if not np.array_equal(a, e, equal_nan=equal_nan):
        diff = np.abs(a.astype(float) - e.astype(float)) if a.dtype.kind in "fciu" else None
        worst = "" if diff is None else f", largest difference {np.nanmax(diff):.3g}"
        raise AssertionError(f"{what}: not bit for bit{worst}")


def assert_across_machines(actual: Any, expected: Any, *, atol: float, what: str = "") -> None:
    """Equal within ``atol`` (same units as the values; NaNs must match): the contract across
    machines and builds."""
    a, e = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != {e.shape}"
    assert np.array_equal(np.isnan(a), np.isnan(e)), f"{what}: NaNs differ"
    ok = ~np.isnan(a)
    worst = float(np.max(np.abs(a[ok] - e[ok]), initial=0.0))
    assert worst <= atol, f"{what}: differs by {worst:.3g}, more than the cross-machine tolerance {atol:g}"
