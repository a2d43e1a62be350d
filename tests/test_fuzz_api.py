"""Every public callable of the package, every parameter, a fixed list of hostile values: each
call succeeds or raises InvalidParameterError with a non-empty ``name`` (DataFileError where the
parameter names a file, PlantError or HardwareError where a plant or a board is documented to
fail, GaitMapBuildError where a build's runs may fail), never another exception, never a
warning other than TripedalWarning, and never a hang (every case runs under an alarm).

The callables are enumerated from ``tripedal.__all__`` and each public module's ``__all__`` (or
its own public names where it has none): classes (their constructors), their public methods,
class- and static methods, and functions. Each needs a valid call in ``VALID`` below, whose
arguments stand in for the ones not under test, or an entry in ``SKIPPED`` saying why it is not
called: a callable added to the package without either fails
``test_every_public_callable_is_covered``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import importlib
import inspect
import itertools
import math
import os
import pkgutil
import shutil
import signal
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Callable, Optional

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import tripedal as tp
from tripedal.exceptions import DataFileError, GaitMapBuildError, HardwareError, IntegrationError, InvalidParameterError, PlantError

#: Seconds one case may take before it counts as a hang.
CASE_SECONDS = 10.0

# The alarm that bounds each case, the virtual robot's pseudo-terminals and the address-space cap are POSIX.
pytestmark = pytest.mark.skipif(not hasattr(signal, "setitimer") or os.name != "posix", reason="needs POSIX (alarms, pseudo-terminals)")

# ---------------------------------------------------------------- the hostile values


def hostile_values() -> list[tuple[str, Any]]:
    """Fresh each time: a generator and ``itertools.count()`` are used up by one call."""
    return [
        ("None", None),
        ("True", True),
        ("'abc'", "abc"),
        ("b'x'", b"x"),
        ("10**400", 10**400),
        ("-10**400", -(10**400)),
        ("nan", math.nan),
        ("inf", math.inf),
        ("-inf", -math.inf),
        ("-1", -1),
        ("0", 0),
        ("1e300", 1e300),
        ("1e-300", 1e-300),
        ("1+2j", 1 + 2j),
        ("a set", {3.0, 1.0, 2.0}),
        ("a dict", {"a": 1}),
        ("object()", object()),
        ("[]", []),
        ("[10**400, 0, 0]", [10**400, 0.0, 0.0]),
        ("[nan, 1j, True]", [math.nan, 1j, True]),
        ("range(10**12)", range(10**12)),
        ("a generator", (float(k) for k in range(3))),
        ("itertools.count()", itertools.count()),
        ("array (2, 2, 2)", np.zeros((2, 2, 2))),
        ("str array", np.array(["a", "b", "c"])),
        ("complex array", np.array([1j, 0.0, 0.0])),
        ("0-d array", np.array(1.0)),
        ("1e8-element view", np.broadcast_to(np.float64(0.0), (10**8,))),
    ]


# ---------------------------------------------------------------- enumerating the API

#: Modules not enumerated, and why.
SKIPPED_MODULES = {
    # Runs the command line on import.
    "tripedal.__main__": "runs the command line when imported",
    # The command line's entry is argv: every subcommand and option is fuzzed at that level by
    # tests/test_bad_inputs.py and tests/test_cli_hostile.py; its functions take parsed argparse
    # namespaces or option text. The package's modules are skipped with it.
    "tripedal.cli": "the command line, fuzzed through argv in test_bad_inputs.py and test_cli_hostile.py",
}

#: Callables enumerated but not called, and why.
SKIPPED = {
    "tripedal.plant.Plant": "a Protocol: fuzzed through SimulatedPlant and HardwarePlant",
    "tripedal.identify.Identification": "a result of fit_commands, built only there",
    "tripedal.control.base.Controller": "an abstract base: fuzzed through PIController, BasicController and ModelPredictiveController",
    "tripedal.control.base.Controller.reset": "an abstract method: fuzzed through each controller's own",
    "tripedal.plant.Plant.observe": "a Protocol method",
    "tripedal.plant.Plant.execute": "a Protocol method",
    "tripedal.plant.Plant.close": "a Protocol method",
    "tripedal.hardware.clock.Clock": "a Protocol: fuzzed through WallClock",
    "tripedal.hardware.clock.Clock.now": "a Protocol method",
    "tripedal.hardware.clock.Clock.sleep": "a Protocol method",
    "tripedal.hardware.emulator_physics.Physics": "a Protocol: fuzzed through SimulatorPhysics",
    "tripedal.hardware.emulator_physics.Physics.command": "a Protocol method",
    "tripedal.hardware.emulator_physics.Physics.centre": "a Protocol method",
    "tripedal.hardware.emulator_physics.Physics.state_at_centre": "a Protocol method",
    "tripedal.gait_map.monte_carlo.Distribution": "a Protocol: fuzzed through Normal and Uniform",
    "tripedal.gait_map.monte_carlo.Distribution.sample": "a Protocol method",
    "tripedal.hardware.emulator.VirtualRobot.serve_forever": "blocks until Ctrl-C by contract (and takes no argument)",
    "tripedal.hardware.clock.WallClock.sleep": "sleeps as long as asked (1e300 s is a valid request); its checks are fuzzed through Deadline",
}


def _public_modules() -> list[str]:
    names = ["tripedal"]
    for info in pkgutil.walk_packages(tp.__path__, "tripedal."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]) or info.name == "tripedal.__main__":
            names.append(info.name)
    return sorted(n for n in names if n not in SKIPPED_MODULES and not n.startswith(tuple(m + "." for m in SKIPPED_MODULES)))


def _is_api_callable(obj: Any) -> bool:
    if inspect.isclass(obj):
        return not issubclass(obj, BaseException)  # exceptions are raised by the package, not called
    return inspect.isfunction(obj) or (hasattr(obj, "__wrapped__") and callable(obj))


def _key(obj: Any) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


@functools.lru_cache(maxsize=1)
def public_callables() -> dict[str, Any]:
    """Every public callable by its qualified name (where it is defined): classes, functions,
    and each class's public methods, class methods and static methods."""
    out: dict[str, Any] = {}
    for modname in _public_modules():
        module = importlib.import_module(modname)
        names = getattr(module, "__all__", None)
        if names is None:
            names = [n for n, o in vars(module).items() if not n.startswith("_") and getattr(o, "__module__", None) == modname]
        for name in names:
            obj = getattr(module, name)
            if not _is_api_callable(obj) or not getattr(obj, "__module__", "").startswith("tripedal"):
                continue
            out.setdefault(_key(obj), obj)
            if inspect.isclass(obj):
                for klass in obj.__mro__:
                    if not klass.__module__.startswith("tripedal"):
                        continue
                    for attr, raw in vars(klass).items():
                        if attr.startswith("_"):
                            continue
                        if isinstance(raw, (classmethod, staticmethod)) or inspect.isfunction(raw):
                            out.setdefault(f"{_key(klass)}.{attr}", (klass, attr))
    return out


# ---------------------------------------------------------------- valid objects to call with

_CLEANUP: list[Callable[[], None]] = []


@functools.cache
def workdir() -> Path:
    """A folder of valid input files; every case runs in it (an accepted hostile file name is
    created here, never in the source tree)."""
    import tempfile

    d = Path(tempfile.mkdtemp(prefix="tripedal-fuzz-"))
    _CLEANUP.append(lambda: shutil.rmtree(d, ignore_errors=True))  # registered first, so removed last
    gm().save(d / "map.npz")
    mc().save(d / "mc.npz")
    im().save(d / "im.npz")
    traj().save(d / "traj.npz")
    (d / "points.csv").write_text("alpha_deg,theta_deg\n0,0\n10,20\n")
    (d / "path.csv").write_text("x_m,y_m\n0.02,0\n0.02,0.02\n")
    (d / "mu.csv").write_text("0.5,0.6\n0.7,0.8\n")
    plt.imsave(d / "mu.png", np.array([[0.0, 1.0], [1.0, 0.0]]), cmap="gray")
    follow().write_csv(d / "run.csv")
    tp.Robot().save_json(d / "robot.json")
    return d


@functools.cache
def traj() -> tp.Trajectory:
    return tp.simulate(tp.Robot(), gait(), 0.2, t_eval=np.linspace(0.0, 0.2, 5))


def gait() -> tp.Gait:
    return tp.Gait((0.0, 30.0, -30.0))


@functools.cache
def command_map() -> tp.GaitMap:
    return tp.default_command_map(1)


@functools.cache
def command_run() -> Any:
    from tripedal.command import simulate_commands

    return simulate_commands(tp.Robot(), gait(), 0.05, 0.01, t_eval=[0.0, 0.05, 0.06])[0]


def _write_x(path: Path) -> None:
    """A writer for ``save_elsewhere``: one line of text."""
    path.write_text("x\n")


@functools.cache
def gm() -> tp.GaitMap:
    return tp.default_gait_map()


#: A build of two short runs, whose solver stops within a bounded number of steps whatever the
#: value under test (a valid run of two cycles takes about 2000).
BOUNDED = tp.SolverOptions(max_steps=200_000)
SMALL_BUILD: dict[str, Any] = {"alphas_deg": (0.0, 10.0), "n_cycles": 2, "transient_cycles": 1, "progress": False, "options": BOUNDED}


@functools.cache
def im() -> tp.ImpairedMap:
    return tp.build_impaired_map(stuck_limbs={2: 0.0}, amplitudes_deg=(0.0, 30.0), progress=False, options=BOUNDED)


@functools.cache
def mc() -> tp.MonteCarloGaitMap:
    return tp.build_monte_carlo_map(2, 0, **SMALL_BUILD)


@functools.cache
def fig3_runs() -> tuple[tp.Trajectory, tp.Trajectory]:
    """One cycle of Fig. 3's two gaits, 100 samples per cycle as the figure draws them."""
    from tripedal.figures import FIG3_ROTATION, FIG3_TRANSLATION

    t = np.linspace(0.0, 1.0, 101)
    return tp.simulate(tp.Robot(), FIG3_TRANSLATION, 1.0, t_eval=t), tp.simulate(tp.Robot(), FIG3_ROTATION, 1.0, t_eval=t)


def sim_plant() -> tp.SimulatedPlant:
    return tp.SimulatedPlant(seed=0, camera_rate=5.0)


@functools.cache
def follow() -> tp.FollowResult:
    from tripedal.paths import rectangle

    return tp.follow_path(tp.SimulatedPlant(seed=0, camera_rate=10.0), rectangle(0.02, 0.02), tp.Controller.basic(), max_commands=2)


@functools.cache
def reproduction() -> Any:
    return tp.reproduce(tp.ReproduceSettings(seeds=1, max_commands=1, workers=1, controllers=("basic", "pi")))


@functools.cache
def mixed() -> Any:
    from tripedal.mixed_table import MixedTableSettings, mixed_table

    return mixed_table(MixedTableSettings(seeds=1, max_commands=1, workers=1, tables=("polymer",), controllers=("basic",)))


@functools.cache
def sweep() -> Any:
    from tripedal.mixed_table import boundary_sweep

    return boundary_sweep(directions_deg=(0.0, 10.0), pairs=((0.33, 0.88),), distance_m=0.01, cycles=2)


@functools.cache
def robot_kinematics() -> Any:
    from tripedal.kinematics import kinematics_at

    return kinematics_at(tp.Robot(), gait(), [0.0, 0.1], np.zeros((2, 6)))


@functools.cache
def kin() -> Any:
    from tripedal.drawing import kinematics

    return kinematics(traj(), tp.Robot(), gait())


def axes() -> Any:
    return plt.figure().add_subplot()


@functools.cache
def calibration() -> Any:
    from tripedal.hardware.calibrate import Calibration

    theta = np.array([[0.5, -0.3, 0.1], [18.0, 19.5, 21.0]])
    step, turn = np.full((2, 3), 0.02), np.zeros((2, 3))
    return Calibration(np.array([0.0, 10.0]), theta, step, turn, np.array([[1, 2, 3], [1, 2, 3]]), None, None, True, "completed", 6, 12.0)


def blocks() -> list[Any]:
    from tripedal.hardware import Block

    return [Block(2, 100, 100), Block(1, 86, 76), Block(1, 114, 76)]


@functools.cache
def virtual_robot() -> Any:
    """One virtual robot (both boards) 20 times faster than real time, for the hardware plant's methods."""
    from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings

    vr = VirtualRobot(VirtualRobotSettings(speed=20.0, boot_delay=0.0, seed=0)).start()
    _CLEANUP.append(vr.stop)
    return vr


def _new_virtual_robot() -> Any:
    from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings

    return VirtualRobot(VirtualRobotSettings(speed=20.0, boot_delay=0.0, seed=0)).start()


@functools.cache
def _boards() -> tuple[Any, Any]:
    """A motor board and a camera board on a virtual robot of their own, booted."""
    from tripedal.hardware import CameraBoard, MotorBoard

    vr = _closing(_new_virtual_robot())
    m = MotorBoard(vr.motor_port, hardware_settings())
    _CLEANUP.append(m.close)
    c = CameraBoard(vr.camera_port, hardware_settings())
    _CLEANUP.append(c.close)
    m.wait_boot()
    c.wait_boot()
    return m, c


def ready_motor_board() -> Any:
    board = _boards()[0]
    board.acknowledge()
    return board


def camera_board() -> Any:
    return _boards()[1]


def hardware_settings() -> Any:
    return tp.HardwareSettings(speed=20.0, frame_gap=0.02, boot_timeout=1.0)


@functools.cache
def hardware_plant() -> Any:
    vr = virtual_robot()
    p = tp.HardwarePlant(vr.motor_port, vr.camera_port, hardware_settings())
    _CLEANUP.append(p.close)
    return p


@functools.cache
def loop_reader() -> Any:
    """A line reader on pyserial's loopback port (what is written comes back)."""
    import serial

    from tripedal.hardware import LineReader, WallClock

    reader = LineReader("loop", "loop://", serial.serial_for_url("loop://", timeout=0.1), (OSError,), WallClock())
    _CLEANUP.append(reader.close)
    return reader


@functools.cache
def live_view() -> Any:
    from tripedal.hardware.live import LiveView

    view = LiveView([(0.0, 0.0), (0.1, 0.0)], workdir() / "live.png", interval=0.2)
    _CLEANUP.append(lambda: view.close(timeout=2.0))
    return view


_RUN_LOGS: list[Any] = []


def run_log(defer: bool = False) -> Any:
    """A fresh run log on log.csv for one case's method, the previous case's closed first: a
    live log holds its file's lock until closed, and a second log of that file is refused."""
    from tripedal.hardware.runlog import RunLog

    while _RUN_LOGS:
        _RUN_LOGS.pop().close()
    log = RunLog("log.csv", overwrite=True, defer=defer)
    _RUN_LOGS.append(log)
    return log


# A port name that no system has: a board constructor's argument checks must come before it
# tries to open it (and so before it would reset a real board).
NO_PORT = "/nonexistent/tripedal-port"


def _v(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Callable[[], tuple[Callable[..., Any], dict[str, Any]]]:
    """``fn`` with valid arguments (positional ones are turned into keywords)."""
    sig = inspect.signature(fn)
    bound = dict(sig.bind_partial(*args, **kwargs).arguments)
    for p in sig.parameters.values():
        if p.kind is p.VAR_KEYWORD and p.name in bound:
            bound.update(bound.pop(p.name))
    return lambda: (fn, dict(bound))


def _m(instance: Callable[[], Any], method: str, **kwargs: Any) -> Callable[[], tuple[Callable[..., Any], dict[str, Any]]]:
    """A method of a fresh (or cached) instance with valid arguments."""
    return lambda: (getattr(instance(), method), kwargs)


def _rebuilt(cls: type, instance: Callable[[], Any]) -> Callable[[], tuple[Callable[..., Any], dict[str, Any]]]:
    """The constructor of dataclass ``cls`` with the fields of a valid ``instance()``."""
    return lambda: (cls, {f.name: getattr(instance(), f.name) for f in dataclasses.fields(cls)})


def _lazy(fn: Callable[..., Any], **kwargs: Callable[[], Any]) -> Callable[[], tuple[Callable[..., Any], dict[str, Any]]]:
    """Like ``_v``, with each argument built when the case runs."""
    return lambda: (fn, {k: v() for k, v in kwargs.items()})


def _command() -> Any:
    """One short command for the fits of ``tripedal.identify``."""
    from tripedal import identify

    return identify.CommandRecord((0.0, 0.0, 0.0), tp.Gait((0, 30, -30)), 0.5, (0.004, 0.0, 0.0))


def _valid() -> dict[str, Callable[[], tuple[Callable[..., Any], dict[str, Any]]]]:
    from tripedal import (
        angles,
        command,
        control,
        drawing,
        experiments,
        export,
        figures,
        gaits,
        identify,
        kinematics,
        mixed_table,
        paths,
        plant,
        plotting,
        selection,
        surface,
    )
    from tripedal.gait_map import friction, impaired, io, limit, maps, monte_carlo, runner
    from tripedal.hardware import calibrate as hcal
    from tripedal.hardware import camera, clock, live, motor, pose, rescue, runlog, transport
    from tripedal.hardware import emulator as vrm
    from tripedal.hardware import plant as hplant
    from tripedal.hardware import plot as hplot
    from tripedal.hardware import settings as hsettings

    robot = tp.Robot()
    sample = tp.CameraSample(0.0, 0.0, 0.0, 0.0)
    sample2 = tp.CameraSample(2.0, 0.01, 0.005, 0.0)
    rng = lambda: np.random.default_rng(0)  # noqa: E731
    line = lambda: transport.Line(0.0, "0", b"0")  # noqa: E731
    V: dict[str, Callable[[], tuple[Callable[..., Any], dict[str, Any]]]] = {
        # model
        "tripedal.params.Robot": _v(tp.Robot),
        "tripedal.params.Robot.replace": _m(tp.Robot, "replace", mass=1.0),
        "tripedal.params.Robot.to_dict": _m(tp.Robot, "to_dict"),
        "tripedal.params.Robot.from_dict": _v(tp.Robot.from_dict, d={"format": "tripedal.Robot/1", "mass": 0.9}),
        "tripedal.params.Robot.save_json": _m(tp.Robot, "save_json", path="r.json"),
        "tripedal.params.Robot.load_json": _v(tp.Robot.load_json, path="robot.json"),
        "tripedal.params.Gait": _v(tp.Gait, amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.params.Gait.replace": _m(gait, "replace", frequency=2.0),
        "tripedal.params.Wind": _v(tp.Wind),
        "tripedal.params.SolverOptions": _v(tp.SolverOptions),
        "tripedal.params.SolverOptions.replace": _m(tp.SolverOptions, "replace", rtol=1e-5),
        "tripedal.params.SteadyState": _v(tp.SteadyState),
        "tripedal.params.ReachPoint": _v(tp.ReachPoint, point=(0.1, 0.0), radius=0.01),
        "tripedal.params.HeadingCrossing": _v(tp.HeadingCrossing, heading_deg=10.0),
        "tripedal.params.AtTime": _v(tp.AtTime, time=0.1),
        "tripedal.model.simulate": _v(
            tp.simulate, robot=robot, gait=gait(), t_end=0.05, t_eval=[0.0, 0.05], options=tp.SolverOptions(max_steps=5000)
        ),
        "tripedal.model.simulate_batch": _v(
            tp.simulate_batch, robots=robot, gaits=gait(), t_end=0.05, t_eval=[0.0, 0.05], options=tp.SolverOptions(max_steps=5000)
        ),
        "tripedal.model.Trajectory": _rebuilt(tp.Trajectory, traj),
        "tripedal.model.Trajectory.sol": _m(traj, "sol", t=0.1),
        "tripedal.model.Trajectory.raise_for_status": _m(traj, "raise_for_status"),
        "tripedal.model.Trajectory.plot": _m(traj, "plot"),
        "tripedal.model.Trajectory.draw": _m(traj, "draw", t=0.1),
        "tripedal.model.Trajectory.animate": _m(traj, "animate", path="t.gif", **TINY_GIF),
        "tripedal.model.Trajectory.to_pandas": _m(traj, "to_pandas"),
        "tripedal.model.Trajectory.save": _m(traj, "save", path="t.npz"),
        "tripedal.model.Trajectory.load": _v(tp.Trajectory.load, path="traj.npz"),
        # commands
        "tripedal.command.CommandSpec": _v(command.CommandSpec, cycles=1, gap_s=0.01),
        "tripedal.command.CommandSpec.as_dict": _m(command.CommandSpec, "as_dict"),
        "tripedal.command.CommandSpec.duration": _m(command.CommandSpec, "duration", frequency=2.0),
        "tripedal.command.CommandSpec.from_dict": _v(command.CommandSpec.from_dict, values={"cycles": 1, "gap_s": 0.01}),
        "tripedal.command.CommandRun": _rebuilt(command.CommandRun, command_run),
        "tripedal.command.simulate_commands": _v(
            command.simulate_commands,
            robots=robot,
            gaits=gait(),
            duration=0.05,
            gap_s=0.01,
            t_eval=[0.0, 0.05, 0.06],
            state0=np.zeros(6),
            wind=None,
            options=tp.SolverOptions(max_steps=5000),
            surface=None,
        ),
        "tripedal.command.still_gait": _v(command.still_gait, gait=gait()),
        "tripedal.command.stuck_gait": _v(command.stuck_gait, gait=gait(), stuck_limbs={2: 0.0}),
        "tripedal.command.check_stuck_limbs": _v(command.check_stuck_limbs, name="stuck_limbs", stuck_limbs={2: 0.0}, n_limbs=3),
        # kinematics
        "tripedal.kinematics.RobotKinematics": lambda: (
            kinematics.RobotKinematics,
            {f.name: getattr(robot_kinematics(), f.name) for f in dataclasses.fields(kinematics.RobotKinematics)},
        ),
        "tripedal.kinematics.kinematics_at": _v(
            kinematics.kinematics_at, robot=robot, gait=gait(), t=[0.0, 0.1], states=np.zeros((2, 6)), wind=tp.Wind(speed=1.0), surface=None
        ),
        "tripedal.kinematics.kinematics_of_limbs": _v(
            kinematics.kinematics_of_limbs,
            robot=robot,
            t=[0.0, 0.1],
            states=np.zeros((2, 6)),
            limb_angles=np.zeros((2, 3)),
            limb_rates=np.ones((2, 3)),
            wind=None,
            surface=surface.Surface.uniform(0.5),
        ),
        "tripedal.kinematics.limbs_from_contacts": _lazy(
            kinematics.limbs_from_contacts,
            robot=tp.Robot,
            states=lambda: np.zeros((2, 6)),
            contacts=lambda: robot_kinematics().contacts,
            contact_velocities=lambda: robot_kinematics().contact_velocities,
        ),
        # gaits
        "tripedal.angles.wrap_deg": _v(angles.wrap_deg, angle_deg=370.0),
        "tripedal.angles.signed_deg": _v(angles.signed_deg, angle_deg=370.0),
        "tripedal.angles.circular_mean_deg": _v(angles.circular_mean_deg, theta_deg=np.array([10.0, 20.0])),
        "tripedal.gaits.alpha_limb_for": _v(gaits.alpha_limb_for, theta_deg=30.0),
        "tripedal.gaits.zone_for": _v(gaits.zone_for, theta_deg=30.0),
        "tripedal.gaits.amplitudes_for": _v(gaits.amplitudes_for, theta_deg=30.0, alpha_of=lambda offset: offset / 3.0),
        "tripedal.gaits.omnidirectional": _v(gaits.omnidirectional, alpha_deg=10.0),
        "tripedal.gaits.translation": _v(gaits.translation, toward_limb=1),
        "tripedal.gaits.rotation": _v(gaits.rotation),
        "tripedal.gaits.family_amplitudes": _v(gaits.family_amplitudes, alpha_deg=10.0, n_limbs=5),
        "tripedal.gaits.family_text": _v(gaits.family_text, n_limbs=4),
        "tripedal.gaits.limb_angles_deg": _v(gaits.limb_angles_deg, n_limbs=5),
        "tripedal.gaits.mirror_amplitudes": _v(gaits.mirror_amplitudes, amplitudes_deg=(10.0, 30.0, 30.0, -30.0, -30.0)),
        "tripedal.gaits.rotate_amplitudes": _v(gaits.rotate_amplitudes, amplitudes_deg=(10.0, 30.0, -30.0), limb=2),
        # surface
        "tripedal.surface.Surface": _v(surface.Surface, kind="uniform", parameters={"mu": 0.5}),
        "tripedal.surface.Surface.uniform": _v(surface.Surface.uniform, mu=0.5),
        "tripedal.surface.Surface.boundary": _v(surface.Surface.boundary, point=(0.0, 0.0), normal_deg=0.0, mu_before=0.3, mu_after=0.8, width=0.005),
        "tripedal.surface.Surface.disc": _v(surface.Surface.disc, centre=(0.0, 0.0), radius=0.1, mu_inside=0.3, mu_outside=0.8, width=0.005),
        "tripedal.surface.Surface.polygon": _v(
            surface.Surface.polygon, vertices=[(0.0, 0.0), (0.1, 0.0), (0.0, 0.1)], mu_inside=0.3, mu_outside=0.8, width=0.005
        ),
        "tripedal.surface.Surface.grid": _v(surface.Surface.grid, mu=[[0.5, 0.6], [0.7, 0.8]], extent=(0.0, 1.0, 0.0, 1.0)),
        "tripedal.surface.Surface.from_csv": _v(surface.Surface.from_csv, path="mu.csv", extent=(0.0, 1.0, 0.0, 1.0)),
        "tripedal.surface.Surface.from_image": _v(surface.Surface.from_image, path="mu.png", extent=(0.0, 1.0, 0.0, 1.0), mu_range=(0.3, 0.9)),
        "tripedal.surface.Surface.materials": _m(lambda: surface.Surface.uniform(0.5), "materials"),
        "tripedal.surface.Surface.mu_at": _m(lambda: surface.Surface.uniform(0.5), "mu_at", points=[(0.0, 0.0)]),
        "tripedal.surface.Surface.with_material": _m(lambda: surface.Surface.uniform(0.5), "with_material", material=(1.0, 0.9, 1.0)),
        "tripedal.surface.parse_surface": _v(surface.parse_surface, spec="uniform:0.5"),
        # paths
        "tripedal.paths.WaypointPath": _v(paths.WaypointPath, targets=[(0.1, 0.0)]),
        "tripedal.paths.WaypointPath.length": _m(paths.rectangle, "length"),
        "tripedal.paths.WaypointPath.translated": _m(paths.rectangle, "translated", offset=(0.1, 0.0)),
        "tripedal.paths.load_csv": _v(paths.load_csv, file="path.csv"),
        "tripedal.paths.path_from_spec": _v(paths.path_from_spec, spec="rectangle"),
        "tripedal.paths.polyline": _v(paths.polyline, points=[(0.1, 0.0), (0.1, 0.1)]),
        "tripedal.paths.rectangle": _v(paths.rectangle),
        "tripedal.paths.sine": _v(paths.sine),
        "tripedal.paths.text": _v(paths.text),
        # identify
        "tripedal.identify.CommandRecord": _v(
            identify.CommandRecord, start_pose=(0.0, 0.0, 0.0), gait=tp.Gait((0, 30, -30)), duration_s=0.5, end_pose=(0.0, 0.0, 0.0)
        ),
        "tripedal.identify.fit_commands": _v(identify.fit_commands, commands=[_command()], fit=["force"]),
        "tripedal.identify.Identification.table": _m(lambda: identify.fit_commands([_command()], fit=["force"]), "table"),
        # turbulence
        "tripedal.turbulence.WindField": _v(tp.WindField),
        "tripedal.turbulence.WindField.measured": _v(tp.WindField.measured, direction_deg=25.0),
        "tripedal.turbulence.WindField.uniform": _v(tp.WindField.uniform, direction_deg=25.0),
        "tripedal.turbulence.WindField.process": _m(lambda: tp.WindField.measured(0.0), "process", rng=rng()),
        "tripedal.turbulence.WindProcess": _lazy(
            __import__("tripedal.turbulence", fromlist=["x"]).WindProcess, field=lambda: tp.WindField.measured(0.0), rng=rng
        ),
        "tripedal.turbulence.WindProcess.wind": _m(lambda: tp.WindField.measured(0.0).process(rng()), "wind", t0=0.0, duration=1.0),
        # plant
        "tripedal.plant.CameraSample": _v(tp.CameraSample, t=0.0, x=0.0, y=0.0, xi=0.0),
        "tripedal.plant.Imperfections": _v(tp.Imperfections),
        "tripedal.plant.Imperfections.none": _v(tp.Imperfections.none),
        "tripedal.plant.DrawnImperfections": _v(
            plant.DrawnImperfections,
            gains=(1.0, 1.0, 1.0),
            offsets_deg=(0.0, 0.0, 0.0),
            lag_s=(0.0, 0.0, 0.0),
            mu=(0.85, 0.85, 0.85),
            com_offset=(0.0, 0.0),
        ),
        "tripedal.plant.SimulatedPlant": _v(tp.SimulatedPlant, camera_rate=5.0),
        "tripedal.plant.SimulatedPlant.observe": _m(sim_plant, "observe"),
        "tripedal.plant.SimulatedPlant.execute": _m(sim_plant, "execute", amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.plant.SimulatedPlant.gait": _m(sim_plant, "gait", amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.plant.SimulatedPlant.close": _m(sim_plant, "close"),
        "tripedal.plant.SimulatedPlant.frame_times": _m(sim_plant, "frame_times"),
        "tripedal.plant.SimulatedPlant.simulate_command": _m(
            lambda: tp.SimulatedPlant(seed=0, camera_rate=5.0, options=tp.SolverOptions(max_steps=5000)),
            "simulate_command",
            amplitudes_deg=(0.0, 30.0, -30.0),
            state0=np.zeros(6),
            t_eval=[0.05],
            duration=0.05,
            gap_s=0.01,
            wind=None,
        ),
        # control
        "tripedal.control.base.default_selector": _v(control.default_selector),
        "tripedal.paths.line_error": _v(paths.line_error, position=(0.0, 0.01), line_start=(0.0, 0.0), line_end=(0.1, 0.0)),
        "tripedal.paths.path_distance": _v(paths.path_distance, points=np.zeros((2, 2)), polyline=np.array([[0.0, 0.0], [0.1, 0.0]])),
        "tripedal.selection.map_selector": _v(selection.map_selector),
        "tripedal.control.base.ControlStep": _v(control.ControlStep, 0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 30.0, -30.0)),
        "tripedal.control.loop.CommandRecord": _v(control.CommandRecord, 1, 0.0, 0.0, 0.0, 0.0, 0, (0.1, 0.0), None),
        "tripedal.control.base.Controller.basic": _v(tp.Controller.basic),
        "tripedal.control.base.Controller.pi": _v(tp.Controller.pi),
        "tripedal.control.base.Controller.mpc": _v(tp.Controller.mpc),
        "tripedal.control.base._Selecting.amplitudes": _m(tp.Controller.pi, "amplitudes", theta_deg=30.0),
        "tripedal.control.base.Controller.check_directions": _m(tp.Controller.pi, "check_directions", step_deg=30.0),
        "tripedal.control.base.Controller.decide": _m(
            tp.Controller.pi, "decide", pose=sample, line_start=(0.0, 0.0), target=(0.1, 0.0), segment=0, period=2.0
        ),
        "tripedal.control.base.Controller.observe": _m(tp.Controller.pi, "observe", pose=sample),
        "tripedal.control.base.Controller.step": _m(
            tp.Controller.pi, "step", pose=sample, line_start=(0.0, 0.0), target=(0.1, 0.0), segment=0, period=2.0
        ),
        "tripedal.control.pi.PISettings": _rebuilt(control.PISettings, control.PISettings),
        "tripedal.control.pi.PIController": _v(control.PIController, settings=control.PISettings()),
        "tripedal.control.pi.PIController.reset": _m(tp.Controller.pi, "reset"),
        "tripedal.control.pi.BasicSettings": _rebuilt(control.BasicSettings, control.BasicSettings),
        "tripedal.control.pi.BasicController": _v(control.BasicController, settings=control.BasicSettings()),
        "tripedal.control.pi.BasicController.reset": _m(tp.Controller.basic, "reset"),
        "tripedal.control.diagnosis.FaultSettings": _v(control.FaultSettings, window=1),
        "tripedal.control.diagnosis.Diagnosis": _v(control.Diagnosis, 2, 0.0, 4, 40.0, 30.0, 35.0),
        "tripedal.control.diagnosis.FaultDetector": _v(control.FaultDetector, settings=control.FaultSettings(window=1)),
        "tripedal.control.diagnosis.FaultDetector.clear": _m(control.FaultDetector, "clear"),
        "tripedal.control.diagnosis.FaultDetector.observe": _m(
            control.FaultDetector, "observe", amplitudes_deg=(10.0, 30.0, -30.0), start=sample, end=sample2
        ),
        "tripedal.control.mpc.MPCSettings": _v(control.MPCSettings, samples_per_command=1),
        "tripedal.control.mpc.ModelPredictiveController": _v(control.ModelPredictiveController, settings=control.MPCSettings()),
        "tripedal.control.mpc.ModelPredictiveController.reset": _m(tp.Controller.mpc, "reset"),
        "tripedal.control.loop.FollowResult": _rebuilt(control.FollowResult, follow),
        "tripedal.control.loop.FollowResult.nominal": _m(follow, "nominal"),
        "tripedal.control.loop.FollowResult.write_csv": _m(follow, "write_csv", file="f.csv"),
        "tripedal.control.loop.FollowResult.plot": _m(follow, "plot"),
        "tripedal.control.loop.FollowResult.animate": _m(follow, "animate", path="f.gif", **TINY_GIF),
        "tripedal.control.loop.FollowResult.to_pandas": _m(follow, "to_pandas"),
        "tripedal.control.loop.follow_path": _lazy(
            tp.follow_path, plant=sim_plant, path=lambda: paths.rectangle(0.02, 0.02), controller=tp.Controller.basic, max_commands=lambda: 1
        ),
        # selection
        "tripedal.selection.select_amplitudes": _v(selection.select_amplitudes, theta_deg=30.0),
        "tripedal.selection.select_gait": _v(selection.select_gait, theta_deg=30.0),
        "tripedal.selection.predicted_turn_deg": _lazy(selection.predicted_turn_deg, theta_deg=lambda: 30.0, gait_map=command_map),
        "tripedal.selection.open_loop_commands": _lazy(
            selection.open_loop_commands, theta_deg=lambda: 30.0, n_commands=lambda: 2, gait_map=command_map
        ),
        "tripedal.selection.AccuracyReport": _v(selection.AccuracyReport, *([np.zeros(1)] * 5), 0.0, 0.0),
        "tripedal.selection.AdaptiveFrictionSelector": _v(selection.AdaptiveFrictionSelector),
        "tripedal.selection.AdaptiveFrictionSelector.clear": _m(selection.AdaptiveFrictionSelector, "clear"),
        "tripedal.selection.AdaptiveFrictionSelector.estimate": _m(selection.AdaptiveFrictionSelector, "estimate"),
        "tripedal.selection.AdaptiveFrictionSelector.map_at": _m(selection.AdaptiveFrictionSelector, "map_at", mu=0.5),
        "tripedal.selection.AdaptiveFrictionSelector.observe": _m(
            selection.AdaptiveFrictionSelector, "observe", amplitudes_deg=(10.0, 30.0, -30.0), start=sample, end=sample2
        ),
        "tripedal.selection.Mixture": _v(selection.Mixture, 0, 1, 0.5, 0.01),
        "tripedal.selection.ImpairedSelector": _lazy(selection.ImpairedSelector, impaired_map=im),
        "tripedal.selection.ImpairedSelector.clear": _m(lambda: selection.ImpairedSelector(im()), "clear"),
        "tripedal.selection.ImpairedSelector.displacements_m": _m(lambda: selection.ImpairedSelector(im()), "displacements_m"),
        "tripedal.selection.ImpairedSelector.plan": _m(lambda: selection.ImpairedSelector(im()), "plan", theta_deg=30.0),
        "tripedal.selection.ImpairedSelector.observe": _m(
            lambda: selection.ImpairedSelector(im()), "observe", amplitudes_deg=(30.0, 0.0, 30.0), start=sample, end=sample2
        ),
        "tripedal.selection.omnidirectional_accuracy": _v(
            selection.omnidirectional_accuracy, thetas_deg=(10.0,), n_cycles=2, transient_cycles=1, progress=False, options=BOUNDED
        ),
        # gait maps
        "tripedal.gait_map.maps.GaitMap": _rebuilt(maps.GaitMap, gm),
        "tripedal.gait_map.maps.GaitMap.alpha_for": _m(gm, "alpha_for", theta_deg=20.0),
        "tripedal.gait_map.maps.GaitMap.theta_for": _m(gm, "theta_for", alpha_deg=10.0),
        "tripedal.gait_map.maps.GaitMap.step_for": _m(gm, "step_for", alpha_deg=10.0),
        "tripedal.gait_map.maps.GaitMap.turn_for": _m(command_map, "turn_for", alpha_deg=10.0),
        "tripedal.gait_map.maps.GaitMap.to_pandas": _m(gm, "to_pandas"),
        "tripedal.gait_map.maps.GaitMap.for_mu": _m(gm, "for_mu", mu_index=0),
        "tripedal.gait_map.maps.GaitMap.for_zone": _m(gm, "for_zone", zone=3),
        "tripedal.gait_map.maps.GaitMap.zone_alpha_for": _m(gm, "zone_alpha_for", zone=3, offset_deg=20.0),
        "tripedal.gait_map.maps.GaitMap.equals": _m(gm, "equals", other=gm()),
        "tripedal.gait_map.maps.GaitMap.save": _m(gm, "save", path="m.npz"),
        "tripedal.gait_map.maps.GaitMap.load": _v(maps.GaitMap.load, path="map.npz"),
        "tripedal.gait_map.maps.GaitMap.plot": _m(gm, "plot"),
        "tripedal.gait_map.maps.build_gait_map": _v(maps.build_gait_map, mus=(0.5,), **SMALL_BUILD),
        "tripedal.gait_map.maps.MapSweep": _v(maps.MapSweep, alphas_deg=(0.0, 10.0), n_cycles=3, transient_cycles=1),
        "tripedal.gait_map.maps.MapSweep.replace": _m(maps.MapSweep, "replace", n_cycles=3),
        "tripedal.gait_map.maps.MapSweep.cycles": _m(maps.MapSweep, "cycles"),
        "tripedal.gait_map.maps.default_gait_map": _v(maps.default_gait_map),
        "tripedal.gait_map.maps.default_map_path": _v(maps.default_map_path),
        "tripedal.gait_map.maps.command_map_path": _v(maps.command_map_path, cycles=2),
        "tripedal.gait_map.maps.default_command_map": _v(maps.default_command_map, cycles=1),
        "tripedal.gait_map.monte_carlo.Normal": _v(monte_carlo.Normal, mean=0.85, std=0.04),
        "tripedal.gait_map.monte_carlo.Normal.sample": _m(lambda: monte_carlo.Normal(0.85, 0.04), "sample", rng=rng(), size=3),
        "tripedal.gait_map.monte_carlo.Uniform": _v(monte_carlo.Uniform, low=0.5, high=0.9),
        "tripedal.gait_map.monte_carlo.Uniform.sample": _m(lambda: monte_carlo.Uniform(0.5, 0.9), "sample", rng=rng(), size=3),
        "tripedal.gait_map.monte_carlo.Uncertainty": _v(monte_carlo.Uncertainty),
        "tripedal.gait_map.monte_carlo.Uncertainty.describe": _m(monte_carlo.Uncertainty, "describe"),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap": _rebuilt(monte_carlo.MonteCarloGaitMap, mc),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.band": _m(mc, "band", low=2.5, high=97.5),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.equals": _m(mc, "equals", other=mc()),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.save": _m(mc, "save", path="mc2.npz"),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.load": _v(monte_carlo.MonteCarloGaitMap.load, path="mc.npz"),
        "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.plot": _m(mc, "plot"),
        "tripedal.gait_map.monte_carlo.build_monte_carlo_map": _v(monte_carlo.build_monte_carlo_map, n_samples=1, seed=0, **SMALL_BUILD),
        "tripedal.gait_map.impaired.build_impaired_map": _v(
            impaired.build_impaired_map, stuck_limbs={2: 0.0}, amplitudes_deg=(0.0, 30.0), progress=False, options=BOUNDED
        ),
        "tripedal.gait_map.impaired.ImpairedMap": _rebuilt(impaired.ImpairedMap, im),
        "tripedal.gait_map.impaired.ImpairedMap.coverage": _m(im, "coverage", min_step_fraction=0.2),
        "tripedal.gait_map.impaired.ImpairedMap.directions_deg": _m(im, "directions_deg"),
        "tripedal.gait_map.impaired.ImpairedMap.displacements_m": _m(im, "displacements_m"),
        "tripedal.gait_map.impaired.ImpairedMap.turns_deg": _m(im, "turns_deg"),
        "tripedal.gait_map.impaired.ImpairedMap.equals": _m(im, "equals", other=im()),
        "tripedal.gait_map.impaired.ImpairedMap.save": _m(im, "save", path="im2.npz"),
        "tripedal.gait_map.impaired.ImpairedMap.load": _v(impaired.ImpairedMap.load, path="im.npz"),
        "tripedal.gait_map.impaired.Coverage": _v(impaired.Coverage, np.zeros(1), 0.0, 10.0, 0.0, 10.0, 1.0),
        "tripedal.gait_map.friction.FrictionEstimate": _v(
            friction.FrictionEstimate, 0.5, 0.1, 5.0, 1.0, 2, False, np.zeros(2), np.zeros(2), np.zeros(2)
        ),
        "tripedal.gait_map.friction.estimate_mu": _lazy(
            friction.estimate_mu, alphas_deg=lambda: [10.0, 20.0], thetas_deg=lambda: [20.0, 40.0], gait_map=gm
        ),
        "tripedal.gait_map.limit.CoulombLimit": _v(limit.CoulombLimit, *([np.zeros(1)] * 5), 6.0, (1e-4, 1e-5, 1e-6), (None, None, None)),
        "tripedal.gait_map.limit.coulomb_limit_map": _v(limit.coulomb_limit_map, coarsest_eps=1e-3, mus=(0.5,), **SMALL_BUILD),
        "tripedal.gait_map.runner.check_alphas": _v(runner.check_alphas, name="alphas_deg", values=(0.0, 10.0)),
        "tripedal.gait_map.runner.check_cycles": _v(runner.check_cycles, n_cycles=3, transient_cycles=1),
        "tripedal.gait_map.runner.check_mus": _v(runner.check_mus, values=(0.5,)),
        "tripedal.gait_map.runner.continue_periodically": _v(runner.continue_periodically, boundaries=np.zeros((3, 6)), n_cycles=4),
        "tripedal.gait_map.runner.cycle_measures": _v(runner.cycle_measures, states=np.zeros((2, 3, 6))),
        "tripedal.gait_map.runner.process_pool": _v(runner.process_pool, workers=1),
        "tripedal.gait_map.runner.run_cycles": _v(
            runner.run_cycles,
            robots=[robot],
            gaits=[gait()],
            n_cycles=2,
            options=BOUNDED,
            progress=False,
            executor=None,
            chunk_size=None,
            desc="runs",
        ),
        "tripedal.gait_map.io.load_fields": _v(io.load_fields, cls=maps.GaitMap, path="map.npz"),
        "tripedal.gait_map.io.maps_equal": _lazy(io.maps_equal, a=gm, b=gm),
        "tripedal.gait_map.io.options_dict": _v(io.options_dict, options=None),
        "tripedal.gait_map.io.read_points": _v(io.read_points, path="points.csv"),
        "tripedal.gait_map.io.save_map": _lazy(io.save_map, obj=gm, path=lambda: "m2.npz"),
        # experiments
        "tripedal.experiments.ReproduceSettings": _v(tp.ReproduceSettings),
        "tripedal.experiments.ReproduceSettings.as_dict": _m(tp.ReproduceSettings, "as_dict"),
        "tripedal.experiments.ReproduceSettings.selection_map": _m(lambda: tp.ReproduceSettings(gait_map="command"), "selection_map"),
        "tripedal.experiments.reproduce": _v(
            tp.reproduce, settings=tp.ReproduceSettings(seeds=1, max_commands=1, workers=1, controllers=("basic",), wind="uniform")
        ),
        "tripedal.experiments.wind_for": _v(experiments.wind_for, condition="flow_0deg"),
        "tripedal.experiments.RunSummary": _lazy(
            experiments.RunSummary,
            condition=lambda: "no_flow",
            controller=lambda: "basic",
            seed=lambda: 0,
            delta_m=lambda: 0.0,
            mean_error_m=lambda: 0.0,
            max_error_m=lambda: 0.0,
            completion_s=lambda: 1.0,
            command_mean_error_m=lambda: 0.0,
            completed=lambda: True,
            status=lambda: "completed",
            n_commands=lambda: 1,
            samples=lambda: np.zeros((1, 4)),
            command_xy=lambda: np.zeros((2, 2)),
        ),
        "tripedal.experiments.RunSummary.of": _lazy(
            experiments.RunSummary.of, condition=lambda: "no_flow", controller=lambda: "basic", seed=lambda: 0, r=follow
        ),
        "tripedal.experiments.Reproduction": _lazy(
            experiments.Reproduction, settings=lambda: reproduction().settings, runs=lambda: reproduction().runs, elapsed_s=lambda: 1.0
        ),
        "tripedal.experiments.Reproduction.figure": _m(reproduction, "figure"),
        "tripedal.experiments.Reproduction.paired_reduction_pct": _m(reproduction, "paired_reduction_pct", condition="no_flow"),
        "tripedal.experiments.Reproduction.reduction_pct": _m(reproduction, "reduction_pct", condition="no_flow"),
        "tripedal.experiments.Reproduction.select": _m(reproduction, "select", condition="no_flow", controller="basic"),
        "tripedal.experiments.Reproduction.summary": _m(reproduction, "summary", condition="no_flow", controller="basic"),
        "tripedal.experiments.Reproduction.table": _m(reproduction, "table"),
        "tripedal.experiments.Reproduction.to_json": _m(reproduction, "to_json"),
        "tripedal.experiments.Reproduction.notes": _m(reproduction, "notes"),
        "tripedal.experiments.Reproduction.to_pandas": _m(reproduction, "to_pandas"),
        "tripedal.experiments.Reproduction.write_json": _m(reproduction, "write_json", file="r.json"),
        # mixed tables
        "tripedal.mixed_table.MixedTableSettings": _v(mixed_table.MixedTableSettings),
        "tripedal.mixed_table.MixedTableSettings.surface": _m(mixed_table.MixedTableSettings, "surface", table="boundary_x"),
        "tripedal.mixed_table.mixed_table": _v(
            mixed_table.mixed_table,
            settings=mixed_table.MixedTableSettings(seeds=1, max_commands=1, workers=1, tables=("polymer",), controllers=("basic",)),
        ),
        "tripedal.mixed_table.MixedTable": _lazy(
            mixed_table.MixedTable, settings=lambda: mixed().settings, runs=lambda: mixed().runs, elapsed_s=lambda: 1.0
        ),
        "tripedal.mixed_table.MixedTable.figure": _m(mixed, "figure"),
        "tripedal.mixed_table.MixedTable.select": _m(mixed, "select", table="polymer", controller="basic"),
        "tripedal.mixed_table.MixedTable.summary": _m(mixed, "summary", table="polymer", controller="basic"),
        "tripedal.mixed_table.MixedTable.table": _m(mixed, "table"),
        "tripedal.mixed_table.MixedTable.to_json": _m(mixed, "to_json"),
        "tripedal.mixed_table.MixedTable.write_json": _m(mixed, "write_json", file="x.json"),
        "tripedal.mixed_table.boundary_sweep": _v(
            mixed_table.boundary_sweep, directions_deg=(0.0,), pairs=((0.33, 0.88),), distance_m=0.01, cycles=2
        ),
        "tripedal.mixed_table.BoundarySweep": _lazy(
            mixed_table.BoundarySweep,
            directions_deg=lambda: sweep().directions_deg,
            pairs=lambda: sweep().pairs,
            travelled_m=lambda: sweep().travelled_m,
            uniform_m=lambda: sweep().uniform_m,
            distance_m=lambda: 0.01,
            cycles=lambda: 2,
        ),
        "tripedal.mixed_table.BoundarySweep.plot": _m(sweep, "plot"),
        # export
        "tripedal.export.follow_frame": _lazy(export.follow_frame, result=follow),
        "tripedal.export.gait_map_frame": _lazy(export.gait_map_frame, gm=gm),
        "tripedal.export.reproduction_frame": _lazy(export.reproduction_frame, rep=reproduction),
        "tripedal.export.load_trajectory": _v(export.load_trajectory, path="traj.npz"),
        "tripedal.export.save_trajectory": _lazy(export.save_trajectory, traj=traj, path=lambda: "t2.npz"),
        "tripedal.export.trajectory_frame": _lazy(export.trajectory_frame, traj=traj),
        # figures
        "tripedal.figures.fig3": _lazy(figures.fig3, trajectories=fig3_runs),
        "tripedal.figures.plot_boundary_sweep": _lazy(figures.plot_boundary_sweep, sweep=sweep),
        "tripedal.figures.plot_follow": _lazy(figures.plot_follow, result=follow),
        "tripedal.figures.plot_follow_errors": _lazy(figures.plot_follow_errors, result=follow),
        "tripedal.figures.plot_gait_map": _lazy(figures.plot_gait_map, gm=gm),
        "tripedal.figures.plot_mixed_table": _lazy(figures.plot_mixed_table, result=mixed),
        "tripedal.figures.plot_monte_carlo_map": _lazy(figures.plot_monte_carlo_map, mc=mc),
        "tripedal.figures.plot_reproduction": _lazy(figures.plot_reproduction, rep=reproduction),
        "tripedal.figures.plot_trajectory": _lazy(figures.plot_trajectory, traj=traj),
        # drawing
        "tripedal.model.AnimationStats": _v(drawing.AnimationStats, Path("x.gif"), 1, 1.0, 10),
        "tripedal.drawing.robot.Kinematics": _rebuilt(drawing.Kinematics, kin),
        "tripedal.drawing.robot.RobotArtist": _lazy(drawing.RobotArtist, ax=axes, kin=kin),
        "tripedal.drawing.robot.RobotArtist.artists": _m(lambda: drawing.RobotArtist(axes(), kin()), "artists"),
        "tripedal.drawing.robot.RobotArtist.update": _m(lambda: drawing.RobotArtist(axes(), kin()), "update", k=1),
        "tripedal.drawing.animation.animate": _lazy(drawing.animate, traj=traj, path=lambda: "a.gif", **_tiny_gif()),
        "tripedal.drawing.animation.animate_follow": _lazy(drawing.animate_follow, result=follow, path=lambda: "a.gif", **_tiny_gif()),
        "tripedal.drawing.animation.animate_kinematics": _lazy(drawing.animate_kinematics, kin=kin, path=lambda: "a.gif", **_tiny_gif(speed=False)),
        "tripedal.drawing.animation.animate_poses": _lazy(
            drawing.animate_poses, samples=lambda: follow().samples, commands=lambda: _commands_array(), path=lambda: "a.gif", **_tiny_gif()
        ),
        "tripedal.drawing.animation.check_animation_path": _v(drawing.check_animation_path, path="a.gif"),
        "tripedal.drawing.robot.draw_robot": _lazy(drawing.draw_robot, traj=traj, t=lambda: 0.1),
        "tripedal.drawing.animation.ffmpeg_executable": _v(drawing.ffmpeg_executable),
        "tripedal.drawing.robot.kinematics": _lazy(drawing.kinematics, traj=traj),
        "tripedal.drawing.robot.legend_handles": _v(drawing.legend_handles),
        "tripedal.drawing.robot.pose_kinematics": _lazy(
            drawing.pose_kinematics, samples=lambda: follow().samples, commands=lambda: _commands_array()
        ),
        "tripedal.drawing.robot.snapshot": _lazy(drawing.snapshot, ax=axes, traj=traj, times=lambda: [0.1]),
        # plotting
        "tripedal.plotting.figure_path": _v(plotting.figure_path, name="path", path="p.png"),
        "tripedal.plotting.new_figure": _v(plotting.new_figure),
        "tripedal.plotting.new_axes": _v(plotting.new_axes),
        "tripedal.plotting.is_pyplot_figure": _v(plotting.is_pyplot_figure, fig=None),
        "tripedal.plotting.save": _lazy(plotting.save, target=axes, path=lambda: "p.png"),
        "tripedal.plotting.finish": _lazy(plotting.finish, fig=plt.figure, path=lambda: None),
        "tripedal.plotting.finish_axes": _lazy(plotting.finish_axes, ax=axes, path=lambda: None),
        "tripedal.plotting.root_figure": _lazy(plotting.root_figure, ax=axes),
        "tripedal.plotting.axes_for": _v(plotting.axes_for, ax=None, path=None, figsize=(4.0, 4.0)),
        "tripedal.plotting.tidy": _lazy(plotting.tidy, ax=axes),
        "tripedal.plotting.legend_outside": _lazy(plotting.legend_outside, ax=axes),
        "tripedal.plotting.wind_arrow": _lazy(plotting.wind_arrow, ax=axes, direction_deg=lambda: 25.0),
        "tripedal.plotting.plot_path": _lazy(plotting.plot_path, traj=traj),
        # hardware
        "tripedal.hardware.settings.HardwareSettings": _v(tp.HardwareSettings),
        "tripedal.hardware.settings.three_limbed": _v(hsettings.three_limbed, name="robot", robot=tp.Robot()),
        "tripedal.hardware.motor.quantise_amplitudes": _v(motor.quantise_amplitudes, amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.hardware.motor.encode_command": _v(motor.encode_command, amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.hardware.motor.is_ready_line": _lazy(motor.is_ready_line, line=line),
        "tripedal.hardware.motor.MotorBoard": _v(motor.MotorBoard, url=NO_PORT),
        "tripedal.hardware.camera.CameraBoard": _v(camera.CameraBoard, url=NO_PORT),
        "tripedal.hardware.motor.MotorBoard.send": _m(ready_motor_board, "send", amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.hardware.motor.MotorBoard.pop": _m(ready_motor_board, "pop"),
        "tripedal.hardware.motor.MotorBoard.acknowledge": _m(ready_motor_board, "acknowledge"),
        "tripedal.hardware.motor.MotorBoard.wait_boot": _m(ready_motor_board, "wait_boot"),
        "tripedal.hardware.motor.MotorBoard.close": _m(
            lambda: motor.MotorBoard(_closing(_new_virtual_robot()).motor_port, hardware_settings()), "close"
        ),
        "tripedal.hardware.camera.CameraBoard.request": _m(camera_board, "request", t=0.0),
        "tripedal.hardware.camera.CameraBoard.frame_due": _m(camera_board, "frame_due"),
        "tripedal.hardware.camera.CameraBoard.poll_frame": _m(camera_board, "poll_frame"),
        "tripedal.hardware.camera.CameraBoard.wait_frame": _m(camera_board, "wait_frame"),
        "tripedal.hardware.camera.CameraBoard.wait_boot": _m(camera_board, "wait_boot"),
        "tripedal.hardware.camera.CameraBoard.close": _m(
            lambda: camera.CameraBoard(_closing(_new_virtual_robot()).camera_port, hardware_settings()), "close"
        ),
        "tripedal.hardware.camera.Block": _v(camera.Block, 2, 100, 100),
        "tripedal.hardware.camera.Frame": _lazy(camera.Frame, t=lambda: 0.0, blocks=lambda: tuple(blocks()), dropped_lines=lambda: 0),
        "tripedal.hardware.clock.WallClock": _v(clock.WallClock),
        "tripedal.hardware.clock.WallClock.now": _m(clock.WallClock, "now"),
        "tripedal.hardware.clock.Deadline": _lazy(clock.Deadline, clock=clock.WallClock, seconds=lambda: 1.0),
        "tripedal.hardware.clock.Deadline.expired": _m(lambda: clock.Deadline(clock.WallClock(), 1.0), "expired"),
        "tripedal.hardware.clock.Deadline.remaining": _m(lambda: clock.Deadline(clock.WallClock(), 1.0), "remaining"),
        "tripedal.hardware.pose.PoseEstimate": _v(pose.PoseEstimate, True, 0.0, 0.0, 0.0, 0.0, (0, 1, 2), ""),
        "tripedal.hardware.pose.estimate_pose": _lazy(pose.estimate_pose, blocks=blocks),
        "tripedal.hardware.transport.Line": _v(transport.Line, 0.0, "0", b"0"),
        "tripedal.hardware.transport.LineCounters": _v(transport.LineCounters),
        "tripedal.hardware.transport.LineCounters.as_dict": _m(transport.LineCounters, "as_dict"),
        "tripedal.hardware.transport.parse_int": _v(transport.parse_int, text="12"),
        "tripedal.hardware.transport.open_port": _v(transport.open_port, name="motor board", url=NO_PORT, settings=tp.HardwareSettings()),
        "tripedal.hardware.transport.wait_for_input": _lazy(
            transport.wait_for_input, bell=lambda: loop_reader().bell, readers=lambda: [loop_reader()], timeout=lambda: 0.01
        ),
        "tripedal.hardware.transport.LineReader": lambda: (
            transport.LineReader,
            {"name": "loop", "url": "loop://", "port": _loop_port(), "errors": (OSError,), "clock": clock.WallClock()},
        ),
        "tripedal.hardware.transport.LineReader.close": _m(_fresh_loop_reader, "close"),
        "tripedal.hardware.transport.LineReader.discard_input": _m(loop_reader, "discard_input"),
        "tripedal.hardware.transport.LineReader.end_partial": _m(loop_reader, "end_partial"),
        "tripedal.hardware.transport.LineReader.has_input": _m(loop_reader, "has_input"),
        "tripedal.hardware.transport.LineReader.pop": _m(loop_reader, "pop"),
        "tripedal.hardware.transport.LineReader.skip": _lazy(lambda line: loop_reader().skip(line), line=line),
        "tripedal.hardware.transport.LineReader.wait_for": _lazy(
            lambda accept, deadline: loop_reader().wait_for(accept, deadline),
            accept=lambda: motor.is_ready_line,
            deadline=lambda: clock.Deadline(clock.WallClock(), 0.01),
        ),
        "tripedal.hardware.transport.LineReader.write": _m(loop_reader, "write", data=b"\n"),
        "tripedal.hardware.runlog.default_log_name": _v(runlog.default_log_name),
        "tripedal.hardware.rescue.check_output": _v(rescue.check_output, path=Path("out.csv"), overwrite=False, what="run log"),
        "tripedal.hardware.rescue.check_space": _v(rescue.check_space, path=Path("out.csv"), directory=Path(".")),
        "tripedal.hardware.rescue.rescue_dirs": _v(rescue.rescue_dirs, path=Path("out.csv")),
        "tripedal.hardware.rescue.save_elsewhere": _v(rescue.save_elsewhere, write=_write_x, path=Path("out.csv"), dirs=[Path(".")]),
        "tripedal.hardware.runlog.RunLog": _v(runlog.RunLog, path="log.csv", overwrite=True),
        "tripedal.hardware.runlog.RunLog.check": _m(lambda: run_log(defer=True), "check"),
        "tripedal.hardware.runlog.RunLog.open": _m(lambda: run_log(defer=True), "open"),
        "tripedal.hardware.runlog.RunLog.close": _m(run_log, "close"),
        "tripedal.hardware.runlog.RunLog.write": _m(run_log, "write", kind="event", t_s=0.0, message="x"),
        "tripedal.hardware.runlog.RunLog.write_control": _m(run_log, "write_control", record=follow().commands[0]),
        "tripedal.hardware.runlog.RunLog.write_targets": _m(run_log, "write_targets", targets=[(0.1, 0.0)]),
        "tripedal.hardware.runlog.RunRecord": _lazy(
            runlog.RunRecord, **{f.name: (lambda n=f.name: getattr(runlog.read_run_log("run.csv"), n)) for f in dataclasses.fields(runlog.RunRecord)}
        ),
        "tripedal.hardware.runlog.read_run_log": _v(runlog.read_run_log, path="run.csv"),
        "tripedal.hardware.runlog.write_follow_log": _lazy(runlog.write_follow_log, result=follow, path=lambda: "w.csv"),
        "tripedal.hardware.plot.plot_run": _v(hplot.plot_run, log_path="run.csv", out="run.png"),
        "tripedal.hardware.plant.HardwareStats": _v(hplant.HardwareStats),
        "tripedal.hardware.plant.HardwarePlant": _v(tp.HardwarePlant, motor_port=NO_PORT, camera_port=NO_PORT),
        "tripedal.hardware.plant.HardwarePlant.now": _m(hardware_plant, "now"),
        "tripedal.hardware.plant.HardwarePlant.observe": _m(hardware_plant, "observe"),
        "tripedal.hardware.plant.HardwarePlant.execute": _m(hardware_plant, "execute", amplitudes_deg=(0.0, 30.0, -30.0)),
        "tripedal.hardware.plant.HardwarePlant.close": _m(hardware_plant, "close"),
        "tripedal.hardware.calibrate.CalibrationSettings": _v(hcal.CalibrationSettings),
        "tripedal.hardware.calibrate.reference_map": _v(hcal.reference_map, cycles=2),
        "tripedal.hardware.calibrate.Calibration": _rebuilt(hcal.Calibration, calibration),
        "tripedal.hardware.calibrate.calibrate": _lazy(
            hcal.calibrate,
            plant=hardware_plant,
            settings=lambda: hcal.CalibrationSettings(alphas_deg=(0.0, 30.0), commands_per_alpha=1, rest_frames=1),
        ),
        "tripedal.hardware.calibrate.plot_calibration": _lazy(hcal.plot_calibration, cal=calibration, out=lambda: "cal.png"),
        "tripedal.hardware.live.LiveView": _v(live.LiveView, targets=[(0.0, 0.0), (0.1, 0.0)], png="live.png"),
        "tripedal.hardware.live.LiveView.sample": _m(live_view, "sample", t=0.0, x=0.0, y=0.0, xi=0.0),
        "tripedal.hardware.live.LiveView.command": _m(live_view, "command", index=1, amplitudes_deg=(0.0, 30.0, -30.0), rejected=0),
        "tripedal.hardware.live.LiveView.close": _m(lambda: _FakeLiveViewClose(), "close"),
        # the virtual robot
        "tripedal.hardware.emulator.VirtualFaults": _v(vrm.VirtualFaults),
        "tripedal.hardware.emulator.VirtualRobotSettings": _v(vrm.VirtualRobotSettings),
        "tripedal.hardware.emulator_physics.SimulatorPhysics": _v(vrm.SimulatorPhysics),
        "tripedal.hardware.emulator_physics.SimulatorPhysics.centre": _m(vrm.SimulatorPhysics, "centre", state=np.zeros(6)),
        "tripedal.hardware.emulator_physics.SimulatorPhysics.command": _m(
            vrm.SimulatorPhysics, "command", state=np.zeros(6), amplitudes_deg=(0, 30, -30), duration=0.2
        ),
        "tripedal.hardware.emulator_physics.SimulatorPhysics.state_at_centre": _m(vrm.SimulatorPhysics, "state_at_centre", x=0.0, y=0.0, xi=0.0),
        "tripedal.hardware.emulator.VirtualRobot": _v(vrm.VirtualRobot, settings=vrm.VirtualRobotSettings(boot_delay=0.0)),
        "tripedal.hardware.emulator.VirtualRobot.pose": _m(virtual_robot, "pose"),
        "tripedal.hardware.emulator.VirtualRobot.start": _m(lambda: _closing(vrm.VirtualRobot(vrm.VirtualRobotSettings(boot_delay=0.0))), "start"),
        "tripedal.hardware.emulator.VirtualRobot.stop": _m(lambda: vrm.VirtualRobot(vrm.VirtualRobotSettings(boot_delay=0.0)), "stop"),
    }
    return V


class _FakeLiveViewClose:
    """``LiveView.close`` on a view whose process is started per case (a spawn costs a second),
    so the method is called unbound on a view that was built once."""

    def close(self, timeout: Any = 10.0) -> None:
        from tripedal.hardware.live import LiveView

        LiveView.close(live_view(), timeout)


def _closing(obj: Any) -> Any:
    _CLEANUP.append(obj.stop)
    return obj


def _loop_port() -> Any:
    import serial

    return serial.serial_for_url("loop://", timeout=0.1)


def _fresh_loop_reader() -> Any:
    from tripedal.hardware import LineReader, WallClock

    return LineReader("loop", "loop://", _loop_port(), (OSError,), WallClock())


#: An animation as cheap as it gets: one frame per second of the run, 10 dpi, one inch a side.
TINY_GIF: dict[str, Any] = {"fps": 1, "speed": 1.0, "dpi": 20, "figsize": (2.0, 2.0)}


def _tiny_gif(speed: bool = True) -> dict[str, Callable[[], Any]]:
    return {k: (lambda v=v: v) for k, v in TINY_GIF.items() if speed or k != "speed"}  # type: ignore[misc]


def _commands_array() -> np.ndarray:
    r = follow()
    return np.array([[c.t, *c.step.amplitudes_deg] for c in r.commands])


@functools.lru_cache(maxsize=1)
def valid_calls() -> dict[str, Callable[[], tuple[Callable[..., Any], dict[str, Any]]]]:
    return _valid()


#: Besides InvalidParameterError, what each callable may raise: the exceptions its documentation
#: promises for an allowed value that the work then cannot use.
FILE = (DataFileError,)
BUILD = (GaitMapBuildError,)
PLANT = (PlantError,)
HARDWARE = (HardwareError,)
ALSO: dict[str, tuple[type[BaseException], ...]] = {
    "tripedal.model.Trajectory.load": FILE,
    "tripedal.model.Trajectory.save": FILE,
    "tripedal.model.Trajectory.plot": FILE,
    "tripedal.model.Trajectory.draw": FILE,
    "tripedal.model.Trajectory.animate": FILE,
    "tripedal.model.Trajectory.raise_for_status": (IntegrationError,),
    "tripedal.params.Robot.save_json": FILE,
    "tripedal.params.Robot.load_json": FILE,
    "tripedal.hardware.rescue.check_output": FILE,
    "tripedal.hardware.rescue.check_space": FILE,
    "tripedal.surface.Surface.from_csv": FILE,
    "tripedal.surface.Surface.from_image": FILE,
    "tripedal.surface.parse_surface": FILE,
    "tripedal.paths.load_csv": FILE,
    "tripedal.paths.path_from_spec": FILE,
    "tripedal.plant.SimulatedPlant.execute": PLANT,
    "tripedal.plant.SimulatedPlant.observe": PLANT,
    "tripedal.control.loop.follow_path": PLANT,
    "tripedal.control.loop.FollowResult.write_csv": FILE,
    "tripedal.control.loop.FollowResult.plot": FILE,
    "tripedal.control.loop.FollowResult.animate": FILE,
    "tripedal.selection.omnidirectional_accuracy": BUILD,
    "tripedal.gait_map.maps.GaitMap.save": FILE,
    "tripedal.gait_map.maps.GaitMap.load": FILE,
    "tripedal.gait_map.maps.GaitMap.plot": FILE,
    "tripedal.gait_map.maps.build_gait_map": BUILD,
    "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.save": FILE,
    "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.load": FILE,
    "tripedal.gait_map.monte_carlo.MonteCarloGaitMap.plot": FILE,
    "tripedal.gait_map.monte_carlo.build_monte_carlo_map": BUILD,
    "tripedal.gait_map.limit.coulomb_limit_map": BUILD,
    "tripedal.gait_map.impaired.build_impaired_map": BUILD,
    "tripedal.gait_map.impaired.ImpairedMap.save": FILE,
    "tripedal.gait_map.impaired.ImpairedMap.load": FILE,
    "tripedal.gait_map.runner.run_cycles": BUILD,
    "tripedal.gait_map.io.load_fields": FILE,
    "tripedal.gait_map.io.read_points": FILE,
    "tripedal.gait_map.io.save_map": FILE,
    "tripedal.experiments.Reproduction.figure": FILE,
    "tripedal.experiments.Reproduction.write_json": FILE,
    "tripedal.mixed_table.MixedTable.figure": FILE,
    "tripedal.mixed_table.MixedTable.write_json": FILE,
    "tripedal.mixed_table.BoundarySweep.plot": FILE,
    "tripedal.export.load_trajectory": FILE,
    "tripedal.export.save_trajectory": FILE,
    "tripedal.hardware.runlog.RunLog": FILE,
    "tripedal.hardware.runlog.RunLog.check": FILE,
    "tripedal.hardware.runlog.RunLog.open": FILE,
    "tripedal.hardware.runlog.read_run_log": FILE,
    "tripedal.hardware.runlog.write_follow_log": FILE,
    "tripedal.hardware.plot.plot_run": FILE,
    "tripedal.hardware.calibrate.plot_calibration": FILE,
    "tripedal.hardware.live.LiveView": FILE,
    "tripedal.hardware.motor.MotorBoard": HARDWARE,
    "tripedal.hardware.motor.MotorBoard.send": HARDWARE,
    "tripedal.hardware.motor.MotorBoard.pop": HARDWARE,
    "tripedal.hardware.motor.MotorBoard.wait_boot": HARDWARE,
    "tripedal.hardware.camera.CameraBoard": HARDWARE,
    "tripedal.hardware.camera.CameraBoard.frame_due": HARDWARE,
    "tripedal.hardware.camera.CameraBoard.poll_frame": HARDWARE,
    "tripedal.hardware.camera.CameraBoard.wait_frame": HARDWARE,
    "tripedal.hardware.camera.CameraBoard.wait_boot": HARDWARE,
    "tripedal.hardware.transport.open_port": HARDWARE,
    "tripedal.hardware.transport.LineReader.write": HARDWARE,
    "tripedal.hardware.transport.LineReader.wait_for": HARDWARE,
    "tripedal.hardware.plant.HardwarePlant": HARDWARE,
    "tripedal.hardware.plant.HardwarePlant.execute": HARDWARE,
    "tripedal.hardware.plant.HardwarePlant.observe": HARDWARE,
    "tripedal.hardware.calibrate.calibrate": HARDWARE,
    "tripedal.hardware.emulator_physics.SimulatorPhysics.command": (IntegrationError,),
}
for _name in ("fig3", "plot_boundary_sweep", "plot_follow", "plot_follow_errors", "plot_gait_map", "plot_mixed_table", "plot_monte_carlo_map"):
    ALSO[f"tripedal.figures.{_name}"] = FILE
for _name in ("plot_reproduction", "plot_trajectory"):
    ALSO[f"tripedal.figures.{_name}"] = FILE
for _name in (
    "animation.animate",
    "animation.animate_follow",
    "animation.animate_kinematics",
    "animation.animate_poses",
    "animation.check_animation_path",
    "robot.draw_robot",
):
    ALSO[f"tripedal.drawing.{_name}"] = FILE
for _name in ("figure_path", "save", "finish", "finish_axes", "axes_for", "plot_path"):
    ALSO[f"tripedal.plotting.{_name}"] = FILE


#: Allowed values that start long work by design, not called: (callable, parameter) -> the values' labels, and why.
EXEMPT: dict[tuple[str, str], tuple[set[str], str]] = {
    ("tripedal.experiments.reproduce", "settings"): ({"None"}, "None runs the paper's whole experiment (60 runs, about a minute)"),
    ("tripedal.mixed_table.mixed_table", "settings"): ({"None"}, "None runs every mixed table (200 runs, minutes)"),
    ("tripedal.hardware.calibrate.calibrate", "settings"): ({"None"}, "None runs the whole default calibration (21 commands)"),
    ("tripedal.hardware.transport.wait_for_input", "timeout"): ({"inf", "1e300"}, "waits as long as asked when no line comes"),
}


# ---------------------------------------------------------------- running one case


class CaseTimeout(BaseException):
    """Raised by the alarm in a case that ran too long (a BaseException, so no ``except
    Exception`` in the package swallows it)."""


@contextlib.contextmanager
def alarm(seconds: float) -> Iterator[None]:
    def ring(signum: int, frame: Any) -> None:
        raise CaseTimeout(f"still running after {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _close(result: Any) -> None:
    """Releases what a successful call opened (threads, ports, processes, files)."""
    from tripedal.hardware.emulator import VirtualRobot

    if isinstance(result, VirtualRobot):
        result.stop()
    elif type(result).__name__ in ("LineReader", "RunLog", "HardwarePlant", "MotorBoard", "CameraBoard", "LiveView"):
        with contextlib.suppress(Exception):
            result.close()
    elif isinstance(result, tuple) and len(result) == 2 and hasattr(result[0], "close") and type(result[0]).__module__.startswith("serial"):
        result[0].close()  # open_port's port
    elif hasattr(result, "shutdown") and callable(result.shutdown):  # process_pool's executor
        result.shutdown(wait=True)


def run_case(fn: Callable[..., Any], kwargs: dict[str, Any], also: tuple[type[BaseException], ...]) -> Optional[str]:
    """None if the call behaved, else what went wrong."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with alarm(CASE_SECONDS):
                result = fn(**kwargs)
            _close(result)
        except CaseTimeout as e:
            return f"hang: {e}"
        except InvalidParameterError as e:
            if not e.name:
                return f"InvalidParameterError without a name: {e}"
            if len(str(e)) > 600:
                return f"InvalidParameterError of {len(str(e))} characters"
        except also:
            pass
        except Exception as e:
            return f"{type(e).__name__}: {str(e)[:200]}"
        finally:
            plt.close("all")
    bad = [w for w in caught if not issubclass(w.category, getattr(tp, "TripedalWarning", ()) or ())]
    if bad:
        return f"warning {bad[0].category.__name__}: {str(bad[0].message)[:200]}"
    return None


def parameters(fn: Callable[..., Any]) -> list[str]:
    """The names to feed hostile values to: every named parameter, and for ``**kwargs`` one
    name the callable does not know."""
    out = []
    for p in inspect.signature(fn).parameters.values():
        if p.kind is p.VAR_KEYWORD:
            out.append("unknown_setting")
        elif p.kind is not p.VAR_POSITIONAL:
            out.append(p.name)
    return out


# ---------------------------------------------------------------- the tests


#: Address space the fuzzed process may take [bytes] (it needs about 1.5 GB): a call that
#: allocates beyond it raises MemoryError, a failure here, instead of exhausting the machine.
ADDRESS_SPACE = 8 * 2**30


@pytest.fixture(scope="module", autouse=True)
def _in_workdir() -> Iterator[None]:
    old = os.getcwd()
    os.chdir(workdir())
    try:
        import resource

        limit = resource.getrlimit(resource.RLIMIT_AS)
        cap = ADDRESS_SPACE if limit[0] == resource.RLIM_INFINITY else min(limit[0], ADDRESS_SPACE)
        resource.setrlimit(resource.RLIMIT_AS, (cap, limit[1]))
    except (ImportError, ValueError, OSError):  # not POSIX, or a hard limit below the cap
        limit = None
    try:
        yield
    finally:
        if limit is not None:
            resource.setrlimit(resource.RLIMIT_AS, limit)
        while _RUN_LOGS:
            _RUN_LOGS.pop().close()
        os.chdir(old)
        while _CLEANUP:
            with contextlib.suppress(Exception):
                _CLEANUP.pop()()


def test_every_public_callable_is_covered() -> None:
    names = set(public_callables())
    missing = sorted(names - set(valid_calls()) - set(SKIPPED))
    assert not missing, f"public callables without a valid call in VALID or a reason in SKIPPED: {missing}"
    stale = sorted((set(valid_calls()) | set(SKIPPED)) - names)
    assert not stale, f"entries for callables that are not public (renamed or removed?): {stale}"


@pytest.mark.parametrize("name", sorted(set(valid_calls()) & set(public_callables())))
def test_hostile_values(name: str) -> None:
    also = ALSO.get(name, ())
    fn, kwargs = valid_calls()[name]()
    problem = run_case(fn, dict(kwargs), also)
    assert problem is None, f"the valid call {name}(**{kwargs}) failed: {problem}"
    failures = []
    for param in parameters(fn):
        skip = EXEMPT.get((name, param), (set(), ""))[0]
        for label, value in hostile_values():
            if label in skip:
                continue
            fn, kwargs = valid_calls()[name]()
            problem = run_case(fn, {**kwargs, param: value}, also)
            if problem is not None:
                failures.append(f"{param}={label}: {problem}")
    assert not failures, f"{name}: {len(failures)} bad outcomes\n" + "\n".join(failures)
