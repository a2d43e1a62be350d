"""Forward sensitivities of ``simulate``: against central differences of whole runs for every
parameter, against the closed form of a body sliding to rest under Coulomb friction, plain runs
unchanged bit for bit, names checked, and the sensitivities saved and loaded."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

import tripedal as tp

T_EVAL = np.linspace(0.25, 2.0, 8)
TIGHT = tp.SolverOptions(method="bdf", rtol=1e-10, atol=1e-13)

#: The largest difference from central differences of whole runs, relative to the largest
#: sensitivity of that parameter and state component over the rows (at least 1e-9).
RTOL = 1e-4


def everything() -> dict[str, Any]:
    """An off-centre robot with uneven mu, a gait of three phases with offsets and a harmonic,
    wind and an external force: every parameter in play (friction_eps 1e-3 m/s, so that
    differences of whole runs are smooth)."""
    return {
        "robot": tp.Robot(mu=(0.4, 0.5, 0.45), friction_eps=1e-3, com_offset=(0.003, -0.002)),
        "gait": tp.Gait((10.0, 30.0, -30.0), phases_deg=(0.0, 30.0, 70.0), offsets_deg=(1.0, -2.0, 0.5), harmonics=((1, 2, 3.0, 0.3),)),
        "wind": tp.Wind(speed=4.0, direction_deg=40.0),
        "external_force_N": (0.01, -0.02),
    }


def run(case: dict[str, Any], **kwargs: Any) -> tp.Trajectory:
    force = case["external_force_N"]
    tr = tp.simulate(case["robot"], case["gait"], 2.0, t_eval=T_EVAL, wind=case["wind"], options=TIGHT, external_force_N=force, **kwargs)
    return tr.raise_for_status()


def moved(case: dict[str, Any], name: str, delta: float) -> dict[str, Any]:
    """The case with parameter ``name`` moved by ``delta`` [its unit]."""
    robot, gait, wind = case["robot"], case["gait"], case["wind"]
    out = dict(case)
    kind, _, limb = name.rpartition("_") if name[-1].isdigit() else (name, "", "")
    if kind == "mu" and limb:
        mu = list(robot.mu)
        mu[int(limb)] += delta
        out["robot"] = robot.replace(mu=tuple(mu))
    elif name == "mu":
        out["robot"] = robot.replace(mu=tuple(m + delta for m in robot.mu))
    elif name in ("friction_eps", "mass", "inertia"):
        out["robot"] = robot.replace(**{name: getattr(robot, name) + delta})
    elif name.startswith("com_offset_"):
        com = list(robot.com_offset)
        com["xy".index(name[-1])] += delta
        out["robot"] = robot.replace(com_offset=tuple(com))
    elif kind == "gain":
        i = int(limb)
        amps = list(gait.amplitudes_deg)
        amps[i] *= 1.0 + delta
        # Harmonics number their limbs from 1.
        harmonics = tuple((h[0], h[1], h[2] * (1.0 + delta) if h[0] == i + 1 else h[2], h[3]) for h in gait.harmonics)
        out["gait"] = gait.replace(amplitudes_deg=tuple(amps), harmonics=harmonics)
    elif kind == "offset":
        offsets = list(gait.offsets_deg)
        offsets[int(limb)] += math.degrees(delta)
        out["gait"] = gait.replace(offsets_deg=tuple(offsets))
    elif name.startswith("force_"):
        force = list(case["external_force_N"])
        force["xy".index(name[-1])] += delta
        out["external_force_N"] = tuple(force)
    elif name == "cd_area_m2":
        out["wind"] = dataclasses.replace(wind, drag_coefficient=wind.drag_coefficient + delta / wind.area)
    else:
        raise AssertionError(name)
    return out


#: Each parameter with its central-difference step (about 1e-4 of its scale) [its unit].
STEPS = {
    "mu": 1e-4,
    "mu_0": 1e-4,
    "mu_2": 1e-4,
    "friction_eps": 1e-7,
    "mass": 1e-4,
    "inertia": 1e-7,
    "com_offset_x": 1e-6,
    "com_offset_y": 1e-6,
    "gain_0": 1e-4,
    "gain_1": 1e-4,
    "offset_1": 1e-5,
    "offset_2": 1e-5,
    "force_x": 1e-5,
    "force_y": 1e-5,
    "cd_area_m2": 1e-6,
}


def relative_error(s: np.ndarray, fd: np.ndarray) -> float:
    """The largest |s - fd| over the rows, each state component against its largest value."""
    scale = np.maximum(np.maximum(np.abs(s).max(axis=0), np.abs(fd).max(axis=0)), 1e-9)
    return float((np.abs(s - fd) / scale).max())


def test_sensitivities_match_central_differences_of_whole_runs_for_every_parameter() -> None:
    case = everything()
    names = list(STEPS)
    tr = run(case, sensitivities=names)
    assert tr.sensitivities is not None and tr.sensitivities.shape == (len(T_EVAL), 6, len(names))
    assert tr.sensitivity_names == tuple(names)
    for j, name in enumerate(names):
        h = STEPS[name]
        fd = (run(moved(case, name, h)).state - run(moved(case, name, -h)).state) / (2.0 * h)
        assert relative_error(tr.sensitivities[:, :, j], fd) < RTOL, name


def test_a_body_sliding_to_rest_has_the_sensitivities_of_coulomb_friction() -> None:
    # Limbs still, sliding along x at v0 with a force F along x: x = v0 t - (mu g - F/M) t^2/2
    # until rest (every foot slips at v >> eps), so d x / d mu = -g t^2 / 2, d x / d F =
    # t^2 / (2 M), d x / d M = -F t^2 / (2 M^2); the centre of mass gives no torque.
    robot, mu, v0, force = tp.Robot(mu=0.85), 0.85, 0.3, 0.05
    t_end = 0.8 * v0 / (mu * robot.gravity - force / robot.mass)
    t = np.linspace(0.0, t_end, 11)
    tr = tp.simulate(
        robot,
        tp.Gait((0.0, 0.0, 0.0)),
        t_end,
        t_eval=t,
        state0=(0.0, 0.0, v0, 0.0, 0.4, 0.0),
        options=TIGHT,
        external_force_N=(force, 0.0),
        sensitivities=["mu", "force_x", "mass", "com_offset_y"],
    ).raise_for_status()
    assert tr.sensitivities is not None
    s = tr.sensitivities
    g, m = robot.gravity, robot.mass
    for j, da in enumerate((-g, 1.0 / m, -force / m**2)):
        np.testing.assert_allclose(s[:, 0, j], da * t**2 / 2.0, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(s[:, 2, j], da * t, rtol=1e-7, atol=1e-10)
    assert np.abs(s[:, [1, 3, 4, 5], :]).max() < 1e-9
    assert np.abs(s[:, :, 3]).max() < 1e-9


def test_asking_for_sensitivities_leaves_the_run_bit_for_bit() -> None:
    case = everything()
    plain = run(case)
    assert plain.sensitivities is None and plain.sensitivity_names == ()
    with_s = run(case, sensitivities=["mu", "gain_1", "cd_area_m2"])
    for name in ("t", "state", "normal_forces", "contacts"):
        assert np.array_equal(getattr(plain, name), getattr(with_s, name)), name
    assert (plain.naccept, plain.nfev) == (with_s.naccept, with_s.nfev)


def test_sensitivity_error_control_takes_more_steps() -> None:
    case = everything()
    loose = tp.SolverOptions(method="bdf", rtol=1e-6, atol=1e-9)

    def go(on: bool) -> tp.Trajectory:
        return tp.simulate(
            case["robot"], case["gait"], 2.0, t_eval=T_EVAL, options=loose, sensitivities=["mu", "offset_0"], sensitivity_error_control=on
        )

    off, on = go(False), go(True)
    assert on.success and on.naccept > off.naccept


@pytest.mark.parametrize(
    ("kwargs", "name", "says"),
    [
        ({"sensitivities": ["drag"]}, "sensitivities", "cd_area_m2"),
        ({"sensitivities": ["gain_3"]}, "sensitivities", "0..=2"),
        ({"sensitivities": ["mu", "mu"]}, "sensitivities", "once"),
        ({"sensitivities": "mu"}, "sensitivities", "list"),
        ({"sensitivities": ["mu"], "method": "rk45"}, "method", "bdf"),
        ({"sensitivities": ["mu"], "sensitivity_error_control": 1}, "sensitivity_error_control", "True"),
        ({"external_force_N": (1.0, math.nan)}, "external_force_N", "finite"),
    ],
)
def test_bad_requests_name_the_input_and_what_is_allowed(kwargs: dict[str, Any], name: str, says: str) -> None:
    with pytest.raises(tp.InvalidParameterError) as e:
        tp.simulate(tp.Robot(), tp.Gait((0.0, 30.0, -30.0)), 1.0, **kwargs)
    assert e.value.name == name and says in str(e.value)


def test_sensitivities_and_the_external_force_are_saved_and_loaded(tmp_path: Any) -> None:
    case = everything()
    tr = run(case, sensitivities=["mu", "force_y"])
    back = tp.Trajectory.load(tr.save(tmp_path / "run.npz"))
    assert back.sensitivity_names == ("mu", "force_y")
    assert back.sensitivities is not None and tr.sensitivities is not None
    assert np.array_equal(back.sensitivities, tr.sensitivities)
    # sol() runs the problem again, the external force included.
    np.testing.assert_array_equal(back.sol(T_EVAL[-1]), tr.state[-1])
