"""Monte-Carlo gait maps: every uncertain parameter drawn, summaries, reproducibility across
chunking and workers, saving, bad input."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tripedal as tp
from tripedal.gait_map import GaitMap, MonteCarloGaitMap, Normal, Uncertainty, Uniform, build_monte_carlo_map
from tripedal.gait_map.monte_carlo import _draw

MC_UNCERTAINTY = Uncertainty(
    mu=Normal(0.85, 0.043),
    mass=Normal(0.888, 0.01),
    inertia=Uniform(0.9e-3, 1.1e-3),
    limb_length=Normal(0.075, 0.001),
    hinge_radius=Normal(0.05, 0.001),
    amplitude_error_deg=Normal(0.0, 0.5),
)
MC_ARGS: dict[str, Any] = dict(alphas_deg=[0.0, 20.0], n_cycles=3, transient_cycles=1, progress=False)


@pytest.fixture(scope="module")
def mc_map() -> MonteCarloGaitMap:
    return build_monte_carlo_map(6, seed=2024, uncertainty=MC_UNCERTAINTY, **MC_ARGS)


def test_monte_carlo_draws_every_parameter_and_summarises(mc_map: MonteCarloGaitMap) -> None:
    m = mc_map
    assert m.theta_samples_deg.shape == (6, 2) and m.theta_percentiles_deg.shape == (3, 2)
    for arr in (m.sample_mu, m.sample_mass, m.sample_inertia, m.sample_limb_length, m.sample_hinge_radius):
        assert arr.shape == (6,) and np.ptp(arr) > 0.0  # each one varied
    assert m.sample_amplitude_error_deg.shape == (6, 3) and np.ptp(m.sample_amplitude_error_deg) > 0.0
    assert m.n_failed == 0
    # amplitude errors break the symmetry: alpha = 0 no longer goes exactly straight
    assert np.ptp(m.theta_samples_deg[:, 0]) > 0.01
    np.testing.assert_allclose(m.theta_mean_deg, m.theta_samples_deg.mean(axis=0))
    lo, hi = m.band(2.5, 97.5)
    np.testing.assert_allclose([lo, hi], m.theta_percentiles_deg[[0, 2]])
    assert np.all(lo <= m.theta_mean_deg) and np.all(m.theta_mean_deg <= hi)


def test_monte_carlo_is_reproducible_and_independent_of_chunking_and_workers(mc_map: MonteCarloGaitMap) -> None:
    with ThreadPoolExecutor(max_workers=3) as pool:
        spread = build_monte_carlo_map(6, seed=2024, uncertainty=MC_UNCERTAINTY, executor=pool, chunk_size=1, **MC_ARGS)
    assert spread.equals(mc_map)
    more = build_monte_carlo_map(7, seed=2024, uncertainty=MC_UNCERTAINTY, chunk_size=5, **MC_ARGS)
    assert np.array_equal(more.theta_samples_deg[:6], mc_map.theta_samples_deg)  # sample i never depends on n
    other, _ = _draw(MC_UNCERTAINTY, tp.Robot(), 7, 6)
    assert not np.array_equal(other["mu"], mc_map.sample_mu)


def test_monte_carlo_save_load_and_bad_input(mc_map: MonteCarloGaitMap, tmp_path: Path) -> None:
    assert MonteCarloGaitMap.load(mc_map.save(tmp_path / "mc.npz")).equals(mc_map)
    with pytest.raises(tp.DataFileError, match="holds"):
        GaitMap.load(tmp_path / "mc.npz")
    with pytest.raises(tp.InvalidParameterError, match="n_samples"):
        build_monte_carlo_map(0, seed=1, **MC_ARGS)
    with pytest.raises(tp.InvalidParameterError, match="sample 0"):
        build_monte_carlo_map(2, seed=1, uncertainty=Uncertainty(mu=Normal(-1.0, 0.0)), **MC_ARGS)
    with pytest.raises(tp.InvalidParameterError, match="percentiles"):
        build_monte_carlo_map(2, seed=1, percentiles=(50.0, 10.0), **MC_ARGS)
    with pytest.raises(tp.InvalidParameterError, match="std"):
        Normal(0.85, -0.1)
