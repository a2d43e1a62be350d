"""The omnidirectional accuracy sweep (``omnidirectional_accuracy``): errors of the gaits a map
selects."""

from __future__ import annotations

import numpy as np
import pytest

from tripedal.angles import signed_deg
from tripedal.selection import omnidirectional_accuracy


def test_accuracy_sweep_measures_errors_of_the_selected_gaits() -> None:
    rep = omnidirectional_accuracy(thetas_deg=[0.0, 25.0, 145.0, 265.0], n_cycles=3, transient_cycles=1, progress=False)
    assert abs(rep.error_deg[0]) < 1e-5  # straight at limb 1 is exact (to the solver's atol)
    # mu 0.85 robot driven by M_avg: small but non-zero errors, equal where symmetry says so
    assert 0.05 < rep.max_abs_error_deg < 5.0
    # rotated runs agree to solver accuracy (rtol 1e-6: about 1e-4 deg over 3 cycles), not bit for bit
    assert rep.error_deg[1] == pytest.approx(rep.error_deg[2], abs=5e-4) == pytest.approx(rep.error_deg[3], abs=5e-4)
    # achieved = command + error as angles (compared across the 0/360 wrap)
    gap = signed_deg(rep.theta_achieved_deg - rep.theta_command_deg - rep.error_deg)
    np.testing.assert_allclose(gap, 0.0, atol=1e-9)
