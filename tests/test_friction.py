"""Friction estimation from observed directions (``estimate_mu``) against maps of known mu."""

from __future__ import annotations

import pytest

import tripedal as tp
from tripedal.gait_map import GaitMap, build_gait_map, estimate_mu


@pytest.fixture(scope="module")
def mu_map() -> GaitMap:
    return build_gait_map(mus=(0.5, 0.65, 0.8, 0.95), alphas_deg=[5.0, 10.0, 15.0, 20.0], n_cycles=3, transient_cycles=1, progress=False)


def test_friction_estimate_recovers_mu_from_simulated_observations(mu_map: GaitMap) -> None:
    truth = build_gait_map(mus=(0.72,), alphas_deg=mu_map.alphas_deg, n_cycles=3, transient_cycles=1, progress=False)
    est = estimate_mu(truth.alphas_deg, truth.theta_deg[0], mu_map)
    assert est.mu == pytest.approx(0.72, abs=0.03) and not est.at_bound
    assert 0.0 < est.mu_std < 0.05
    noisy = estimate_mu(truth.alphas_deg, truth.theta_deg[0], mu_map, theta_std_deg=1.0)
    assert noisy.mu == est.mu and noisy.mu_std > est.mu_std  # more noise, wider uncertainty
    with pytest.raises(tp.InvalidParameterError, match="one per alpha"):
        estimate_mu([5.0, 10.0], [1.0], mu_map)
    with pytest.raises(tp.InvalidParameterError, match=">= 2 mus"):
        estimate_mu([5.0, 10.0], [1.0, 2.0], truth)
    with pytest.raises(tp.InvalidParameterError, match="theta_std_deg"):
        estimate_mu([5.0], [10.0], mu_map)
