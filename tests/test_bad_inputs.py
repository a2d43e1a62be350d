# Wrong types are what these tests pass, on purpose.
# mypy: disable-error-code="arg-type, list-item"
"""Random wrong types and values, one parameter at a time, to every public constructor, builder
and CLI subcommand: the only error ever seen is InvalidParameterError (DataFileError for a file
name that names no readable or writable file; GaitMapBuildError when a value that is allowed
makes a run fail), the CLI answers with exit status 2, and every call returns within a second
(sizes are refused before anything is allocated)."""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Sequence
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tripedal as tp
from tripedal import cli, command, export
from tripedal.control import Controller, follow_path
from tripedal.exceptions import DataFileError, GaitMapBuildError, InvalidParameterError, PlantError
from tripedal.gait_map import Normal, Uncertainty, Uniform, build_gait_map, build_monte_carlo_map, default_gait_map, estimate_mu, process_pool
from tripedal.hardware import calibrate, rescue
from tripedal.paths import WaypointPath, load_csv, path_from_spec, polyline, rectangle, sine, text
from tripedal.plant import CameraSample, Imperfections, SimulatedPlant
from tripedal.selection import map_selector, omnidirectional_accuracy, select_amplitudes, select_gait
from tripedal.turbulence import WindField

# No deadline: a valid but extreme value (mu 1e16) builds a real map, and timing is no contract of a test.
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: A view of 1e8 zeros: as big as a real array to every size check, but it allocates nothing.
HUGE_ARRAY = np.broadcast_to(np.float64(0.0), (10**8,))

#: Wrong types and values of every kind. ``BAD_SAFE`` leaves out large finite positive numbers,
#: which are valid for some parameters (a mass of 1e300 kg) and too slow to simulate for others.
BAD_SAFE = st.one_of(
    st.sampled_from(["", "abc", "1.5", "nan", "rk45"]),
    st.none(),
    st.sampled_from([math.nan, math.inf, -math.inf, -1.0, -1, 0, 0.0, True, False, 10**400, -(10**400)]),
    st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=2)), max_size=4),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)),
    st.just(HUGE_ARRAY),
    st.just(object()),
)
BAD = st.one_of(BAD_SAFE, st.just(1e300))


def only_invalid_parameter(call: Callable[[], Any], also: tuple[type[BaseException], ...] = ()) -> None:
    """Runs ``call``; it may succeed or raise InvalidParameterError (or one of ``also``), nothing else.
    The random values include implausible ones (a mass of 1e300 kg), whose unit-slip warnings are expected."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", tp.TripedalWarning)
            call()
    except InvalidParameterError as e:
        assert e.name, f"the error names no parameter: {e}"
        assert len(str(e)) < 600, "an error message must not embed a whole array"
    except also:
        pass


def fields(**choices: Any) -> st.SearchStrategy[tuple[str, Any]]:
    """One (parameter name, bad value) pair: the name drawn from ``choices``' keys, the value from its strategy."""
    return st.one_of(*(st.tuples(st.just(name), strategy) for name, strategy in choices.items()))


def pick(names: Sequence[str], strategy: st.SearchStrategy[Any] = BAD) -> st.SearchStrategy[tuple[str, Any]]:
    return fields(**dict.fromkeys(names, strategy))


ROBOT = ("mass", "inertia", "hinge_radius", "limb_length", "mu", "friction_eps", "gravity", "com_offset")
GAIT = ("amplitudes_deg", "frequency", "phases_deg", "offsets_deg")
WIND = ("speed", "direction_deg", "density", "drag_coefficient", "area", "gradient", "gust_times", "gust_velocity")
OPTIONS = ("method", "rtol", "atol", "first_step", "max_step", "min_step", "max_steps")
IMPERFECTIONS = (
    "amplitude_gain_sd",
    "amplitude_offset_sd_deg",
    "com_offset_sd_m",
    "mu_spread",
    "servo_lag_s",
    "camera_noise_px",
    "quantise_pixels",
    "command_latency",
)
WIND_FIELD = ("speed", "direction_deg", "gradient_per_m", "intensity", "direction_sd_deg", "time_scale_s", "sample_dt_s")
REPRODUCE = (
    "seeds",
    "first_seed",
    "workers",
    "wind",
    "rectangle_m",
    "max_commands",
    "reach_radius_m",
    "cycles_per_command",
    "camera_rate_hz",
    "kp_deg_per_cm",
    "ki_deg_per_cm",
    "integral_limit_deg",
    "max_correction_deg",
    "integral_at_switch",
    "imperfections",
    "robot",
    "options",
    "controllers",
    "mpc_time_weight",
)


@FAST
@given(pick(ROBOT))
def test_robot(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: tp.Robot(**dict([field])))


@FAST
@given(pick(GAIT))
def test_gait(field: tuple[str, Any]) -> None:
    kwargs = {"amplitudes_deg": (0.0, 30.0, -30.0), **dict([field])}
    only_invalid_parameter(lambda: tp.Gait(**kwargs))


@FAST
@given(pick(WIND))
def test_wind(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: tp.Wind(**dict([field])))


def test_wind_blames_the_speed_the_user_set() -> None:
    with pytest.raises(InvalidParameterError, match="speed = nan") as err:
        tp.Wind(speed=math.nan)
    assert err.value.name == "speed"


@FAST
@given(pick(OPTIONS))
def test_solver_options(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: tp.SolverOptions(**dict([field])))


@FAST
@given(pick(IMPERFECTIONS))
def test_imperfections(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: Imperfections(**dict([field])))


@FAST
@given(pick(WIND_FIELD))
def test_wind_field(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: WindField(**dict([field])))


@FAST
@given(pick(REPRODUCE, BAD_SAFE))
def test_reproduce_settings(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: tp.ReproduceSettings(**dict([field])))


@FAST
@given(
    pick(
        (
            "kp_deg_per_cm",
            "ki_deg_per_cm",
            "select",
            "integral_limit_deg",
            "max_correction_deg",
            "integral_at_switch",
            "adaptive_friction",
            "gait_map",
            "escape_stalls",
            "stall_window",
            "stall_progress_m",
            "unknown",
        )
    )
)
def test_controller_pi(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: Controller.pi(**dict([field])))


@FAST
@given(pick(("gait_map", "window", "theta_std_deg", "step_std_fraction")))
def test_adaptive_friction_selector(field: tuple[str, Any]) -> None:
    from tripedal.selection import AdaptiveFrictionSelector

    only_invalid_parameter(lambda: AdaptiveFrictionSelector(**dict([field])))


MPC = (
    "time_weight",
    "direction_step_deg",
    "step_scales",
    "short_step_within_m",
    "reach_radius_m",
    "samples_per_command",
    "horizon",
    "horizon_candidates",
    "estimate_wind",
    "forgetting",
    "force_step_n",
    "residual_sd_m",
    "max_force_n",
    "robot",
    "surface",
    "estimate_gains",
    "gain_prior_sd",
    "frequency",
    "options",
    "select",
    "unknown",
)


@FAST
@given(pick(MPC))
def test_controller_mpc(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: Controller.mpc(**dict([field])))


@FAST
@given(pick(("cycles_per_command", "frequency", "camera_rate", "start_pose", "frame_origin", "robot", "wind", "imperfections", "seed", "options")))
def test_simulated_plant(field: tuple[str, Any]) -> None:
    name, value = field
    if name == "frequency" and isinstance(value, float) and value > 1e3:
        value = -value  # a valid frequency that high is the core's to bound, not a constructor's
    only_invalid_parameter(lambda: SimulatedPlant(**{name: value}))


SIMULATE = ("robot", "gait", "t_end", "t_eval", "rtol", "atol", "state0", "wind", "options")


@FAST
@given(pick(SIMULATE))
def test_simulate(field: tuple[str, Any]) -> None:
    name, value = field
    kwargs: dict[str, Any] = {"robot": tp.Robot(), "gait": tp.Gait((0.0, 30.0, -30.0)), "t_end": 0.05, "t_eval": [0.0, 0.05]}
    if name == "t_end":
        kwargs["t_eval"] = None  # a long run is refused only when it would output every step
    kwargs[name] = value
    only_invalid_parameter(lambda: tp.simulate(**kwargs))
    only_invalid_parameter(lambda: tp.simulate_batch(kwargs.pop("robot"), kwargs.pop("gait"), **kwargs))


class StopPlant:
    """A plant that reports one pose and fails at the first command, so a loop ends at once."""

    command_period = 1.0

    def observe(self) -> CameraSample:
        return CameraSample(0.0, 0.0, 0.0, 0.0)

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        raise PlantError("stop")

    def close(self) -> None:
        pass


@FAST
@given(pick(("plant", "path", "controller", "max_commands", "reach_radius", "on_command", "on_sample")))
def test_follow_path(field: tuple[str, Any]) -> None:
    kwargs: dict[str, Any] = {"plant": StopPlant(), "path": rectangle(), "controller": Controller.basic(), **dict([field])}
    only_invalid_parameter(lambda: follow_path(**kwargs))


BUILD = ("robot", "mus", "alphas_deg", "n_cycles", "transient_cycles", "options", "progress", "executor", "amplitude_deg", "frequency", "chunk_size")
SMALL_BUILD: dict[str, Any] = {"mus": (0.5,), "alphas_deg": [10.0], "n_cycles": 2, "transient_cycles": 1, "progress": False}


@FAST
@given(pick(BUILD, BAD_SAFE))
def test_build_gait_map(field: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: build_gait_map(**{**SMALL_BUILD, **dict([field])}), also=(GaitMapBuildError,))


@FAST
@given(pick((*BUILD[2:], "n_samples", "seed", "uncertainty", "percentiles"), BAD_SAFE))
def test_build_monte_carlo_map(field: tuple[str, Any]) -> None:
    kwargs = {"n_samples": 1, "seed": 0, **{k: v for k, v in SMALL_BUILD.items() if k != "mus"}, **dict([field])}
    only_invalid_parameter(lambda: build_monte_carlo_map(**kwargs), also=(GaitMapBuildError,))


@FAST
@given(fields(mean=BAD, std=BAD, low=BAD, high=BAD), pick(("mu", "mass", "inertia", "limb_length", "hinge_radius", "amplitude_error_deg")))
def test_distributions_and_uncertainty(dist: tuple[str, Any], field: tuple[str, Any]) -> None:
    name, value = dist
    make = Normal if name in ("mean", "std") else Uniform
    only_invalid_parameter(lambda: make(**{**dict.fromkeys(("mean", "std") if make is Normal else ("low", "high"), 0.0), name: value}))
    only_invalid_parameter(lambda: Uncertainty(**dict([field])))


@FAST
@given(pick(("alphas_deg", "thetas_deg", "gait_map", "theta_std_deg", "grid_points", "step_lengths_m", "step_std_fraction")))
def test_estimate_mu(field: tuple[str, Any]) -> None:
    kwargs = {"alphas_deg": [10.0, 20.0], "thetas_deg": [20.0, 40.0], "gait_map": default_gait_map(), "step_lengths_m": [0.02, 0.03], **dict([field])}
    only_invalid_parameter(lambda: estimate_mu(**kwargs))


@FAST
@given(BAD, pick(("gait_map", "tolerance_deg", "thetas_deg", "robot", "n_cycles", "transient_cycles", "options", "progress", "executor"), BAD_SAFE))
def test_selection(theta: Any, field: tuple[str, Any]) -> None:
    gm = default_gait_map()
    only_invalid_parameter(lambda: select_amplitudes(theta))
    only_invalid_parameter(lambda: select_gait(theta, gm))
    only_invalid_parameter(lambda: gm.alpha_for(theta))
    only_invalid_parameter(lambda: gm.theta_for(theta))
    only_invalid_parameter(lambda: tp.zone_for(theta))
    only_invalid_parameter(lambda: tp.omnidirectional(theta))
    only_invalid_parameter(lambda: tp.translation(theta))
    only_invalid_parameter(lambda: tp.rotation(theta))
    name, value = field
    if name == "tolerance_deg" or name == "gait_map":
        only_invalid_parameter(lambda: map_selector(**{name: value}))
    else:
        kwargs = {"thetas_deg": [10.0], "n_cycles": 2, "transient_cycles": 1, "progress": False, name: value}
        only_invalid_parameter(lambda: omnidirectional_accuracy(**kwargs), also=(GaitMapBuildError,))


@FAST
@given(BAD, pick(("width", "height")), pick(("length", "amplitude", "wavelength", "spacing")), pick(("word", "height", "letter_gap")))
def test_paths(value: Any, box: tuple[str, Any], wave: tuple[str, Any], letters: tuple[str, Any]) -> None:
    only_invalid_parameter(lambda: WaypointPath(value))
    only_invalid_parameter(lambda: WaypointPath([[0.0, 0.0]], name=value))
    only_invalid_parameter(lambda: polyline(value))
    only_invalid_parameter(lambda: rectangle(**dict([box])))
    only_invalid_parameter(lambda: sine(**dict([wave])))
    only_invalid_parameter(lambda: text(**dict([letters])))
    only_invalid_parameter(lambda: path_from_spec(value), also=(DataFileError,))
    only_invalid_parameter(lambda: load_csv(value), also=(DataFileError,))


def test_process_pool_refuses_bad_worker_counts() -> None:
    for bad in (0, -1, 1.5, "2", None, True):
        with pytest.raises(InvalidParameterError, match="workers"):
            process_pool(bad)


# ---------------------------------------------------------------- the command line

#: Values no option accepts: not numbers, not finite, or not a file that can be written.
JUNK = ["", "abc", "[1]", "{}", "None", "nan", "inf", "-inf", "1e400"]
#: Per option of each subcommand: the values that are wrong for it besides JUNK.
CLI: dict[str, tuple[list[str], dict[str, list[str]]]] = {
    "simulate": (
        ["simulate", "--cycles", "1", "--samples-per-cycle", "4"],
        {
            "--amplitudes": ["1,2", "0,30,95", "a,b,c"],
            "--phases": ["1,2,3,4"],
            "--frequency": ["-1", "0"],
            "--cycles": ["0", "-3", "1.5", "10000000000"],
            "--samples-per-cycle": ["0", "1.5", "10000000000"],
            "--wind-speed": ["-1"],
            "--wind-dir": [],
            "--method": ["lsoda", "RK23"],  # RK45 in any case is rk45
            "--rtol": ["-1", "0"],
            "--atol": ["-1", "0"],
            "--max-steps": ["0", "2.5"],
            "--mass": ["-1", "0"],
            "--mu": ["-0.5", "0"],
            "--eps": ["0"],
            "--out": ["/no/such/dir/t.csv", "t.txt", "/"],
            "--plot": ["/no/such/dir/p.png", "p.doc"],
        },
    ),
    "gait-map": (
        ["gait-map", "--mu", "0.5", "--alphas", "10", "--cycles", "2", "--transient", "1"],
        {
            "--mu": ["-1", "0", "0.5,-0.5"],
            "--alphas": ["0:1e9:1e-9", "0:30:0", "0:30:-1", "95", "30:0", "a:b"],
            "--cycles": ["0", "1.5", "-1"],
            "--transient": ["-1", "5"],
            "--monte-carlo": ["-1", "1.5"],
            "--seed": ["-1"],
            "--mu-std": ["-1"],
            "--amplitude-std": ["-1"],
            "--workers": ["-1", "1.5"],
            "--eps": ["0", "-1"],
            "--rtol": ["0"],
            "--out": ["/no/such/dir/m.npz", "m.csv"],
            "--plot": ["/no/such/dir/m.png"],
        },
    ),
    "follow": (
        ["follow", "--path", "rectangle:0.02,0.02", "--max-commands", "2", "--camera-rate", "5"],
        {
            "--path": ["circle", "rectangle:-1,1", "sine:1,1", "text:", "text:Q", "/no/such/file.csv"],
            "--controller": ["pid"],
            "--kp": ["-1"],
            "--ki": ["-1"],
            "--wind-speed": ["-1"],
            "--turbulence": ["-1"],
            "--turbulence-dir": ["-1"],
            "--seed": ["-1", "0.5"],
            "--latency": ["-1"],
            "--cycles-per-command": ["0"],
            "--camera-rate": ["0", "-60", "1e9"],
            "--max-commands": ["0", "-1"],
            "--reach-radius": ["0", "-0.01"],
            "--method": ["euler"],
            "--out": ["/no/such/dir/f.csv", "f.json"],
            "--plot": ["/no/such/dir/f.png"],
            "--inertia": ["0"],
        },
    ),
    "reproduce": (
        ["reproduce", "--seeds", "1", "--max-commands", "1", "--threads", "1"],
        {
            "--seeds": ["0", "-1", "1000000000"],
            "--first-seed": ["-1"],
            "--threads": ["0"],
            "--wind": ["gale"],
            "--latency": ["-1"],
            "--cycles-per-command": ["0"],
            "--max-commands": ["0"],
            "--atol": ["0"],
            "--plot": ["/no/such/dir/f.png", "f.txt"],
            "--json": ["/no/such/dir/r.json", "r.csv"],
        },
    ),
}


@st.composite
def bad_command_line(draw: st.DrawFn) -> list[str]:
    command = draw(st.sampled_from(sorted(CLI)))
    base, options = CLI[command]
    option = draw(st.sampled_from(sorted(options)))
    value = draw(st.sampled_from(options[option] + (JUNK if option not in ("--out", "--plot", "--json", "--figure") else ["", "/no/such/dir/x"])))
    return [*base, option, value]


@FAST
@given(bad_command_line())
def test_cli_refuses_every_bad_option_with_status_2(argv: list[str]) -> None:
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own refusal
        code = e.code  # type: ignore[assignment]
    assert code == 2, argv


def test_cli_names_the_flag_of_a_value_refused_after_parsing(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--cycles", "1", "--amplitudes", "0,30,95"]) == 2
    assert "--amplitudes" in capsys.readouterr().err


# ---------------------------------------------------------------- silent wrong answers, now refused


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: tp.Gait({0.0, 30.0, -30.0}), "amplitudes_deg"),  # a set has no order: it walked the other way
        (lambda: tp.Gait((0.0, 30.0, -30.0), phases_deg=frozenset({0.0, 120.0, 240.0})), "phases_deg"),
        (lambda: build_gait_map(alphas_deg=True), "alphas_deg"),  # was alphas [1.0]
        (lambda: build_gait_map(alphas_deg={0.0, 10.0}), "alphas_deg"),
        (lambda: build_gait_map(mus=[0.5 + 0.1j]), "mus"),  # was built with a ComplexWarning
        (lambda: tp.Gait((0.0, 30j, -30.0)), "amplitudes_deg"),
        (lambda: tp.Robot(mu=[10**400, 0.0, 0.0]), "mu"),  # was OverflowError
        (lambda: tp.Gait((10**400, 0.0, 0.0)), "amplitudes_deg"),
        (lambda: tp.Controller.pi().amplitudes("abc"), "theta_deg"),  # was "Unknown format code 'f'"
        (lambda: tp.Surface.uniform(0.5, material=None), "material"),
        (lambda: tp.Robot().replace(masss=1.0), "masss"),  # was TypeError
        (lambda: tp.simulate(tp.Robot(), tp.Gait((0.0, 30.0, -30.0)), 1.0, t_eval=range(10**12)), "t_eval"),  # was converted first
        # each of these checked nothing: an AttributeError or TypeError from deep inside
        (lambda: tp.HardwarePlant("/nonexistent/port", "/nonexistent/port", settings="abc"), "settings"),  # before any port is opened
        (lambda: tp.hardware.estimate_pose([], settings="abc"), "settings"),
        (lambda: tp.simulate(tp.Robot(), tp.Gait((0.0, 30.0, -30.0)), 0.1, t_eval=[0.0, 0.1]).draw(None), "t"),
        (lambda: tp.omnidirectional_accuracy(surface="abc", thetas_deg=[10.0], n_cycles=2, transient_cycles=1), "surface"),
        (lambda: Normal(0.85, 0.04).sample("rng", 3), "rng"),
        (lambda: tp.gait_map.circular_mean_deg("abc"), "theta_deg"),
        (lambda: tp.AdaptiveFrictionSelector().observe((10.0, 30.0, -30.0), None, None), "start"),
        (lambda: Controller.basic().step(CameraSample(0.0, 0.0, 0.0, 0.0), None, (0.1, 0.0), 0, 2.0), "line_start"),
        (lambda: tp.Robot().save_json("robot.npz"), "path"),  # was named "file", which save_json has not
        (lambda: command.still_gait(None), "gait"),
        (lambda: export.gait_map_frame("map.npz"), "gm"),
        (lambda: calibrate.reference_map([2]), "cycles"),  # was "unhashable type"
        (lambda: rescue.save_elsewhere(lambda p: None, "run.csv", dirs="abc"), "dirs"),  # each letter was a folder
        # one command of the plant: a batch's state rows or winds ran them all and returned the first
        (lambda: SimulatedPlant(camera_rate=5.0).simulate_command((0.0, 30.0, -30.0), np.zeros((2, 6)), duration=0.05), "state0"),
        (lambda: SimulatedPlant(camera_rate=5.0).simulate_command((0.0, 30.0, -30.0), np.zeros(6), wind=[None, None], duration=0.05), "wind"),
    ],
)
def test_inputs_that_gave_a_wrong_answer_or_a_traceback_are_refused(call: Callable[[], Any], name: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning, nothing built quietly
        with pytest.raises(InvalidParameterError) as err:
            call()
    assert err.value.name == name


def test_an_unbounded_iterable_is_never_iterated() -> None:
    start = time.perf_counter()
    for call in (
        lambda: tp.Surface.uniform(0.5, material=itertools.count()),
        lambda: tp.Gait(itertools.count()),
        lambda: build_gait_map(alphas_deg=itertools.count()),
        lambda: tp.hardware.quantise_amplitudes(itertools.count()),
    ):
        with pytest.raises(InvalidParameterError):
            call()
    assert time.perf_counter() - start < 5.0  # each is refused at once; iterating one never ends


def test_motor_amplitude_limit_is_what_the_firmware_takes() -> None:
    from tripedal.hardware import quantise_amplitudes

    for bad in (-5, 0, 0.5, 60, True, math.nan):
        with pytest.raises(InvalidParameterError) as err:
            quantise_amplitudes((0.0, 30.0, -30.0), bad)  # -5 gave (5, 5, 5)
        assert err.value.name == "limit_deg"
    assert quantise_amplitudes((0.0, 30.0, -30.0), 59) == (0, 30, -30)


@pytest.mark.parametrize(
    "change", [{"lead_signature": 99}, {"lead_signature": 0}, {"marker_signature": 8}, {"limit_deg": True}, {"exclusive": "yes"}]
)
def test_hardware_settings_refuse_signatures_pixy_cannot_report_and_booleans_as_numbers(change: dict[str, Any]) -> None:
    with pytest.raises(InvalidParameterError) as err:
        tp.HardwareSettings(**change)
    assert err.value.name == f"HardwareSettings.{next(iter(change))}"


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        ({"frequency": -1.0}, "frequency"),
        ({"frequency": 0.0}, "frequency"),
        ({"amplitude_deg": -30.0}, "amplitude_deg"),
        ({"amplitude_deg": 120.0}, "amplitude_deg"),
        ({"options": {**default_gait_map().options, "method": "euler"}}, "method"),
        ({"options": {**default_gait_map().options, "rtol": -1.0}}, "rtol"),
        ({"options": {**default_gait_map().options, "order": 3}}, "unknown settings"),
        ({"alphas_deg": default_gait_map().alphas_deg + 100.0}, "alphas_deg"),
    ],
)
def test_a_loaded_map_must_make_sense(tmp_path: Any, change: dict[str, Any], problem: str) -> None:
    import dataclasses

    path = dataclasses.replace(default_gait_map(), **change).save(tmp_path / "bad.npz")
    with pytest.raises(DataFileError, match=problem) as err:
        tp.GaitMap.load(path)
    assert err.value.filename == str(path)


# ---------------------------------------------------------------- likely unit slips, warned


@pytest.mark.parametrize(
    ("call", "slip"),
    [
        (lambda: tp.Gait((0.0, 0.52, -0.52)), "radians"),
        (lambda: tp.rotation(amplitude_deg=0.52), "radians"),
        (lambda: tp.Robot(limb_length=7.5), "centimetres"),
        (lambda: tp.Robot(hinge_radius=5.0), "centimetres"),
        (lambda: tp.Robot(mass=888.0), "grams"),
        (lambda: rectangle(8.0, 5.0), "centimetres"),
        (lambda: path_from_spec("rectangle:8,5"), "centimetres"),
    ],
)
def test_a_likely_unit_slip_is_warned_with_the_slip_named(call: Callable[[], Any], slip: str) -> None:
    with pytest.warns(tp.TripedalWarning, match=slip):
        call()


def test_the_papers_robot_and_gaits_raise_no_unit_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", tp.TripedalWarning)
        tp.Robot()
        tp.Robot(mass=20.0, limb_length=0.5, hinge_radius=0.5)  # large, but not a unit slip
        tp.Gait((0.0, 30.0, -30.0))
        tp.Gait((2.0, 0.0, 0.0))  # a small gait beyond 1.6 deg
        tp.Gait((0.5, 0.0, 1e-9))  # one limb barely moving: not a walking gait in radians
        tp.Gait((0.0, 0.0, 0.0))  # standing still
        tp.rotation()
        rectangle()
        text()
        sine()


def test_the_cli_shows_a_unit_warning_as_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--cycles", "1", "--samples-per-cycle", "4", "--amplitudes", "0,0.52,-0.52"]) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if "radians" in line]
    assert warned == [line for line in err if line.strip()], err  # nothing else: no source line, no traceback
    assert len(warned) == 1 and warned[0].startswith("tripedal: warning: amplitudes_deg = (0, 0.52, -0.52)")


def test_a_batch_input_of_the_wrong_length_is_told_what_is_allowed() -> None:
    # a list of one is not broadcast: the message says so instead of "1 is not allowed: 1 or 2"
    g = tp.Gait((0.0, 30.0, -30.0))
    with pytest.raises(
        InvalidParameterError, match=r"robots = a sequence of 1 is not allowed: one value for all runs \(not in a list\) or a sequence of 2"
    ):
        tp.simulate_batch([tp.Robot()], [g, g], 0.05)
    with pytest.raises(InvalidParameterError, match=r"state0 = shape \(1, 6\) is not allowed: shape \(6,\) for all runs or \(2, 6\)"):
        tp.simulate_batch(tp.Robot(), [g, g], 0.05, state0=np.zeros((1, 6)))


def test_a_robot_list_changed_in_place_is_checked_at_the_next_run() -> None:
    """Robot keeps its fields checked from construction; a list (mu, com_offset) can still change
    in place, so a run re-checks it and refuses what is no longer allowed."""
    mu = [0.5, 0.6, 0.7]
    robot = tp.Robot(mu=mu)
    mu[0] = float("nan")
    with pytest.raises(InvalidParameterError, match=r"mu\[0\]"):
        tp.simulate(robot, tp.Gait((10.0, 30.0, -30.0)), 0.5)
