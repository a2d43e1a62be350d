"""Gait maps: building (also through executors), inverting, saving, the shipped default, steady-state
builds, the Coulomb limit, bad input."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tripedal as tp
from determinism import MAP_STEP_TOL_M, MAP_THETA_TOL_DEG, assert_across_machines, assert_same_build
from tripedal.gait_map import GaitMap, build_gait_map, default_gait_map, default_map_path

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def small_map() -> GaitMap:
    return build_gait_map(mus=(0.33, 0.87), alphas_deg=[0.0, 10.0, 20.0, 30.0], n_cycles=3, transient_cycles=1, progress=False)


def test_map_shapes_and_symmetry_endpoints(small_map: GaitMap) -> None:
    gm = small_map
    assert gm.theta_deg.shape == (2, 4) and gm.theta_avg_deg.shape == (4,)
    assert gm.cycle_theta_deg.shape == gm.step_length_m.shape == gm.heading_change_deg.shape == (2, 4, 3)
    # alpha = 0 is the translation gait: straight at limb 1, no turn (to the solver's atol 1e-9 m
    # on a 1.4 cm step: 4e-6 deg).
    assert np.all(np.abs(gm.theta_deg[:, 0]) < 1e-5) and np.all(np.abs(gm.heading_change_deg[:, 0]) < 1e-5)
    # alpha = 30 makes limbs 1 and 2 equal: by symmetry the direction is close to 60 deg.
    assert np.all(np.abs(gm.theta_deg[:, -1] - 60.0) < 1.0)
    assert np.all(np.diff(gm.theta_avg_deg) > 0.0)
    np.testing.assert_allclose(gm.theta_avg_deg, gm.theta_deg.mean(axis=0))
    # steady after the transient: the averaged cycles agree closely
    assert np.ptp(gm.cycle_theta_deg[..., 1:], axis=-1).max() < 0.1
    assert np.all(gm.step_length_m[..., 1:] > 0.01)  # > 1 cm per cycle


def test_inverse_and_forward_interpolation_agree(small_map: GaitMap) -> None:
    gm = small_map
    alphas = np.array([0.0, 5.0, 17.5, 30.0])
    np.testing.assert_allclose(gm.alpha_for(gm.theta_for(alphas)), alphas, atol=1e-9)
    assert float(gm.alpha_for(gm.theta_avg_deg[2])) == pytest.approx(20.0)
    with pytest.raises(tp.InvalidParameterError, match="covers"):
        gm.alpha_for(65.0)
    with pytest.raises(tp.InvalidParameterError, match="covers"):
        gm.theta_for(31.0)
    assert float(gm.alpha_for(60.0, clip=True)) == 30.0  # saturates inside the zone's range
    with pytest.raises(tp.InvalidParameterError, match="clipping"):
        gm.alpha_for(61.0, clip=True)


def test_non_monotone_map_refuses_to_invert_beyond_the_turn(small_map: GaitMap) -> None:
    theta = np.array([0.0, 20.0, 15.0, 40.0])
    gm = dataclasses.replace(small_map, theta_avg_deg=theta)
    assert float(gm.alpha_for(10.0)) == pytest.approx(5.0)
    with pytest.raises(tp.InvalidParameterError, match="not monotone"):
        gm.alpha_for(30.0)


def test_save_load_round_trip_is_lossless(small_map: GaitMap, tmp_path: Path) -> None:
    path = small_map.save(tmp_path / "m.npz")
    loaded = GaitMap.load(path)
    assert loaded.equals(small_map)
    assert loaded.robot == small_map.robot
    with np.load(path) as data:
        meta = json.loads(str(data["__meta__"][()]))
    assert meta["tripedal_version"] == tp.__version__ and meta["format"].startswith("tripedal.GaitMap")


def test_corrupt_and_foreign_files_are_rejected_naming_the_file(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(tp.DataFileError, match=r"garbage.npz: is not an .npz archive") as err:
        GaitMap.load(garbage)
    assert isinstance(err.value, OSError) and err.value.filename == str(garbage)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.arange(3))
    with pytest.raises(tp.DataFileError, match=r"corrupt|not a tripedal"):
        GaitMap.load(foreign)
    other = tmp_path / "other.npz"
    np.savez(other, __meta__=np.array(json.dumps({"format": "something/else"})))
    with pytest.raises(tp.DataFileError, match="something/else"):
        GaitMap.load(other)
    with pytest.raises(tp.DataFileError, match="does not exist"):
        GaitMap.load(tmp_path / "missing.npz")
    with pytest.raises(tp.InvalidParameterError, match=r".npz"):
        default_gait_map().save(tmp_path / "m.json")
    with pytest.raises(tp.DataFileError, match="does not exist"):
        default_gait_map().save(tmp_path / "no such dir" / "m.npz")


def _resave(gm: GaitMap, path: Path, **arrays: np.ndarray) -> Path:
    """``gm`` saved to ``path`` with some arrays replaced (and nothing checked on the way)."""
    gm.save(path)
    with np.load(path) as data:
        contents = {k: data[k] for k in data.files}
    contents.update(arrays)
    np.savez(path, **contents)
    return path


@pytest.mark.parametrize(
    "arrays, match",
    [
        (dict(theta_avg_deg=np.array([0.0, np.nan, 20.0, 30.0])), "theta_avg_deg holds NaN"),
        (dict(alphas_deg=np.array([30.0, 20.0, 10.0, 0.0])), "alphas_deg is not strictly increasing"),
        (dict(alphas_deg=np.zeros(0)), "alphas_deg is empty"),
        (dict(alphas_deg=np.array(["a", "b", "c", "d"])), "alphas_deg has dtype"),
        (dict(nfev=np.zeros((2, 4))), "nfev has dtype"),
        (dict(theta_deg=np.zeros((3, 4))), "theta_deg has shape"),
        (dict(mus=np.array([0.33, -0.87])), "mus must hold"),
    ],
)
def test_load_checks_the_contents_and_names_the_file(small_map: GaitMap, tmp_path: Path, arrays: dict[str, np.ndarray], match: str) -> None:
    path = _resave(small_map, tmp_path / "bad.npz", **arrays)
    with pytest.raises(tp.DataFileError, match=match) as err:
        GaitMap.load(path)
    assert err.value.filename == str(path)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(alphas_deg=[]), "alphas_deg = \\[\\] is not allowed: a 1-D array of finite numbers \\[deg\\], at least 1"),
        (dict(alphas_deg=[10.0, 0.0]), "strictly increasing"),
        (dict(alphas_deg=[0.0, np.nan]), "finite"),
        (dict(alphas_deg=[0.0, 95.0]), "90 deg"),
        (dict(mus=[]), "mus = \\[\\] is not allowed"),
        (dict(mus=[0.5, np.inf]), "finite"),
        (dict(mus=[0.0]), "> 0"),
        (dict(n_cycles=3, transient_cycles=3), "fewer than n_cycles = 3"),
        (dict(n_cycles=0), "n_cycles"),
        (dict(transient_cycles=-1), "transient_cycles"),
    ],
)
def test_bad_input_is_rejected_before_any_run(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(tp.InvalidParameterError, match=match):
        build_gait_map(**kwargs)


def test_shipped_map_matches_a_fresh_build_of_some_of_its_runs_across_machines() -> None:
    # The shipped file was built on another machine: equal to the cross-machine tolerance, not bit for bit.
    shipped = default_gait_map()
    assert default_map_path().is_file()
    opts = tp.SolverOptions(**shipped.options)
    assert opts == tp.SolverOptions(rtol=1e-6, atol=1e-9)  # the file says how it was built: the current defaults but rtol/atol
    picks = [0, 17]  # alpha 0 and 17 deg at mu 0.59: 2 runs of the shipped 10 cycles
    fresh = build_gait_map(
        shipped.robot,
        mus=shipped.mus[1:2],  # type: ignore[arg-type]  # an array of mus is accepted where the annotation says a sequence
        alphas_deg=shipped.alphas_deg[picks],
        n_cycles=shipped.n_cycles,
        transient_cycles=shipped.transient_cycles,
        options=opts,
        progress=False,
    )
    assert_across_machines(fresh.cycle_theta_deg[0], shipped.cycle_theta_deg[1, picks], atol=MAP_THETA_TOL_DEG, what="per-cycle theta [deg]")
    assert_across_machines(fresh.step_length_m[0], shipped.step_length_m[1, picks], atol=MAP_STEP_TOL_M, what="step length [m]")
    assert_across_machines(fresh.theta_deg[0], shipped.theta_deg[1, picks], atol=MAP_THETA_TOL_DEG, what="theta [deg]")
    assert shipped.robot == tp.Robot() and shipped.mus.tolist() == [0.33, 0.59, 0.87]
    assert shipped.alphas_deg.tolist() == list(range(31)) and (shipped.n_cycles, shipped.transient_cycles) == (10, 2)


#: Environment that makes this machine compute like an older x86-64 CPU: glibc's libm without its
#: FMA/AVX2 kernels, NumPy without its AVX2/AVX-512 ufunc kernels (features a CPU lacks are ignored).
OTHER_CPU_ENV = {
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR AVX512_SKX AVX512F AVX2 FMA3",
}


def test_shipped_map_matches_a_fresh_build_with_another_cpus_kernels() -> None:
    # The same comparison in a child process that rounds like another CPU: the map moves (by about
    # 1e-4 deg here), within the cross-machine tolerance.
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np, tripedal as tp\n"
        "from tripedal.gait_map import build_gait_map, default_gait_map\n"
        "s = default_gait_map()\n"
        "f = build_gait_map(s.robot, mus=s.mus[1:2], alphas_deg=s.alphas_deg[[0, 17]], n_cycles=s.n_cycles,\n"
        "    transient_cycles=s.transient_cycles, options=tp.SolverOptions(**s.options), progress=False)\n"
        "print(np.nanmax(np.abs(f.cycle_theta_deg[0] - s.cycle_theta_deg[1, [0, 17]])))\n"
        "print(np.nanmax(np.abs(f.step_length_m[0] - s.step_length_m[1, [0, 17]])))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, **OTHER_CPU_ENV}, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    theta_diff, step_diff = (float(v) for v in out.stdout.split())
    assert theta_diff <= MAP_THETA_TOL_DEG and step_diff <= MAP_STEP_TOL_M


def test_a_map_rebuilt_in_one_process_is_the_same_bit_for_bit() -> None:
    # One machine, one build: the same map again, also in another chunking.
    args: dict[str, Any] = dict(mus=(0.59,), alphas_deg=[3.0, 17.0, 29.0], n_cycles=4, transient_cycles=1, progress=False)
    first = build_gait_map(**args)
    again = build_gait_map(**args, chunk_size=1)
    assert_same_build(again.cycle_theta_deg, first.cycle_theta_deg, "per-cycle theta")
    assert_same_build(again.step_length_m, first.step_length_m, "step length")


def test_dask_local_cluster_matches_the_local_build_bit_for_bit(small_map: GaitMap) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            remote = build_gait_map(
                mus=(0.33, 0.87),
                alphas_deg=[0.0, 10.0, 20.0, 30.0],
                n_cycles=3,
                transient_cycles=1,
                progress=False,
                executor=client.get_executor(),
                chunk_size=3,
            )
    assert remote.equals(small_map)


def test_progress_bar_on_request_and_off_with_false(capsys: pytest.CaptureFixture[str]) -> None:
    args: dict[str, Any] = dict(mus=(0.85,), alphas_deg=[10.0], n_cycles=2, transient_cycles=1)
    build_gait_map(progress=True, **args)
    assert "gait map" in capsys.readouterr().err
    build_gait_map(progress=False, **args)
    build_gait_map(**args)  # default: only after 2 s, and this build is shorter
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------- steady state


def test_steady_state_map_equals_the_full_average_and_runs_fewer_cycles() -> None:
    kw: dict[str, Any] = dict(mus=(0.33, 0.87), alphas_deg=[0.0, 7.0, 19.0, 30.0], n_cycles=10, transient_cycles=2, progress=False)
    full = build_gait_map(steady_state=None, **kw)
    short = build_gait_map(**kw)
    assert np.all(full.cycles_simulated == 10)
    assert np.all(short.cycles_simulated < 10) and short.steady_state == dataclasses.asdict(tp.SteadyState())
    # Stopped where consecutive cycles agreed to 1e-6 m and 1e-3 deg: the average over cycles
    # 3..10 agrees with the full run's to the same order.
    np.testing.assert_allclose(short.theta_deg, full.theta_deg, atol=1e-3)
    np.testing.assert_allclose(short.step_length_m, full.step_length_m, atol=5e-6)
    assert short.nfev.sum() < 0.6 * full.nfev.sum()


def test_a_tolerance_below_the_solver_noise_falls_back_to_the_full_run() -> None:
    kw: dict[str, Any] = dict(mus=(0.87,), alphas_deg=[10.0], n_cycles=5, transient_cycles=2, progress=False)
    strict = build_gait_map(steady_state=tp.SteadyState(distance_tol_m=1e-14, angle_tol_deg=1e-12), **kw)
    full = build_gait_map(steady_state=None, **kw)
    assert strict.cycles_simulated[0, 0] == 5
    assert_same_build(strict.cycle_theta_deg, full.cycle_theta_deg, "no steady state found against the full run")


def test_periodic_continuation_repeats_the_last_cycles_measures() -> None:
    from tripedal.gait_map.runner import continue_periodically, cycle_measures

    traj = tp.simulate(tp.Robot(), tp.Gait((12.0, 30.0, -30.0)), 4.0, t_eval=np.arange(5.0))
    extended = continue_periodically(traj.state, 9)
    theta, step, turn = cycle_measures(extended)
    assert_same_build(extended[:5], traj.state, "the continuation's first rows")
    for m in (theta, step, turn):
        np.testing.assert_allclose(m[4:], m[3], rtol=1e-12, atol=1e-12)


def test_coulomb_limit_map_extrapolates_towards_vanishing_eps() -> None:
    from tripedal.gait_map import coulomb_limit_map

    kw: dict[str, Any] = dict(mus=(0.87,), alphas_deg=[5.0, 15.0], n_cycles=4, transient_cycles=2, progress=False)
    options = tp.SolverOptions(method="bdf", rtol=1e-9, atol=1e-12)
    lim = coulomb_limit_map(coarsest_eps=1e-5, options=options, **kw)
    near = build_gait_map(tp.Robot(friction_eps=1e-9), options=options, **kw).theta_deg
    finest = lim.maps[-1].theta_deg
    assert 3.0 < lim.decade_factor < 12.0
    # Much closer to eps 1e-9 than the finest map it started from, and its error estimate says
    # how far that finest map was.
    assert np.all(np.abs(lim.theta_deg - near) < 0.2 * np.abs(finest - near) + 1e-5)
    np.testing.assert_allclose(lim.error_deg, np.abs(finest - near), rtol=0.5, atol=1e-5)
    with pytest.raises(tp.InvalidParameterError, match="coarsest_eps"):
        coulomb_limit_map(coarsest_eps=-1.0, **kw)


def test_a_map_measured_per_command_loads_although_its_last_axis_is_not_n_cycles(small_map: GaitMap, tmp_path: Path) -> None:
    per_run = {k: getattr(small_map, k)[:, :, :2] for k in ("cycle_theta_deg", "step_length_m", "heading_change_deg")}
    measured = dataclasses.replace(small_map, **per_run, n_cycles=1, transient_cycles=0)
    assert GaitMap.load(measured.save(tmp_path / "measured.npz")).equals(measured)


def test_a_long_build_says_how_long_before_it_starts(capsys: pytest.CaptureFixture[str]) -> None:
    from tripedal.gait_map import runner

    kw: dict[str, Any] = dict(mus=(0.5, 0.7, 0.9), alphas_deg=np.arange(0.0, 30.5, 0.5), n_cycles=3, transient_cycles=1)
    n = 3 * 61
    assert n < runner.PILOT_MIN_RUNS  # so the bar's own build below is not announced
    quiet = build_gait_map(progress=False, **kw)
    old = runner.PILOT_MIN_RUNS
    try:
        runner.PILOT_MIN_RUNS = 100
        loud = build_gait_map(progress=True, **kw)
    finally:
        runner.PILOT_MIN_RUNS = old
    err = capsys.readouterr().err
    assert f"gait map: {n} simulations of 3 cycles, about" in err
    # Timing the pilot and resizing the chunks changes nothing in the result.
    assert loud.equals(quiet)
