"""Type stubs of the Rust extension ``tripedal._core`` (built from rust/src/py.rs).

Inputs are the plain dicts that the facade in ``tripedal.model`` builds; SI units, radians.
"""

from collections.abc import Sequence
from typing import Optional, TypedDict

import numpy as np
import numpy.typing as npt

__all__ = [
    "OUTPUT_ROW_BUDGET",
    "check_gait",
    "check_options",
    "check_robot",
    "check_surface",
    "check_wind",
    "derivative",
    "kinematics",
    "limbs_from_contacts",
    "simulate_many",
    "surface_mu",
]

#: Most rows the runs of one ``simulate_many`` call may output at every step (``t_eval`` None)
#: between them; a run that would pass it stops with status -8.
OUTPUT_ROW_BUDGET: int

class _RobotOptional(TypedDict, total=False):
    hinge_angles: tuple[float, ...]  # [rad], per limb; default 2 pi i / N
    limb_lengths: tuple[float, ...]  # [m], per limb; default limb_length each
    support_stiffness: tuple[float, ...]  # [-], per limb, > 0; default 1 each

class RobotDict(_RobotOptional):
    mass: float  # [kg]
    inertia: float  # [kg m^2]
    hinge_radius: float  # [m]
    limb_length: float  # [m]
    mu: tuple[float, ...]  # [-], per limb: its length N (3..12) is the number of limbs
    friction_eps: float  # [m/s]
    gravity: float  # [m/s^2]
    com_offset: tuple[float, float]  # [m], body frame

class HarmonicDict(TypedDict):
    limb: int  # 0..N-1
    order: int  # k >= 1
    amplitude: float  # [rad]
    phase: float  # [rad]

class _GaitOptional(TypedDict, total=False):
    harmonics: list[HarmonicDict]

class GaitDict(_GaitOptional):
    amplitudes: tuple[float, ...]  # [rad], per limb
    frequency: float  # [Hz]
    phases: tuple[float, ...]  # [rad], per limb
    offsets: tuple[float, ...]  # [rad], per limb

class WindDict(TypedDict):
    velocity: tuple[float, float]  # [m/s]
    density: float  # [kg/m^3]
    drag_coefficient: float  # [-]
    area: float  # [m^2]
    gradient: tuple[float, float]  # [1/m]
    gust_times: Sequence[float]  # [s], (n,)
    gust_velocity: Sequence[tuple[float, float]]  # [m/s], (n, 2)

class SteadyStateDict(TypedDict):
    distance_tol: float  # [m]
    angle_tol: float  # [rad]
    min_cycles: int

class EventDict(TypedDict, total=False):
    kind: str  # "reach", "heading" or "time"
    point: tuple[float, float]  # [m], reach
    radius: float  # [m], reach
    heading: float  # [rad], heading
    time: float  # [s], time

class SurfaceDict(TypedDict, total=False):
    kind: str  # "uniform", "boundary", "disc", "polygon" or "grid"
    material: tuple[float, ...]  # [-], per limb (or empty: 1 each)
    mu: object  # [-]: a number (uniform) or rows of numbers, shape (ny, nx) (grid)
    point: tuple[float, float]  # [m], boundary
    normal: tuple[float, float]  # [-], unit vector, boundary
    mu_before: float  # [-], boundary
    mu_after: float  # [-], boundary
    centre: tuple[float, float]  # [m], disc
    radius: float  # [m], disc
    mu_inside: float  # [-], disc and polygon
    mu_outside: float  # [-], disc and polygon
    vertices: Sequence[tuple[float, float]]  # [m], (n, 2), polygon
    width: float  # [m], boundary, disc and polygon
    extent: tuple[float, float, float, float]  # [m], grid

class SensitivitiesDict(TypedDict):
    # names: mu, mu_<i>, friction_eps, mass, inertia, com_offset_x, com_offset_y, gain_<i>,
    # offset_<i>, force_x, force_y, cd_area_m2 (i the limb, from 0); an unknown name raises
    # InvalidParameterError listing them
    parameters: list[str]
    error_control: bool  # the sensitivities in the BDF's error test (default off)

class _ProblemOptional(TypedDict, total=False):
    t0: float  # [s], default 0
    steady_state: Optional[SteadyStateDict]
    events: list[EventDict]
    surface: Optional[SurfaceDict]
    external_force: tuple[float, float]  # [N], world frame, default (0, 0)
    sensitivities: SensitivitiesDict  # default none

class ProblemDict(_ProblemOptional):
    robot: RobotDict
    gait: GaitDict
    wind: Optional[WindDict]
    state0: tuple[float, float, float, float, float, float]
    t_end: float  # [s]
    t_eval: Optional[npt.NDArray[np.float64]]  # [s], (n,)

class OptionsDict(TypedDict):
    rtol: float
    atol: float
    first_step: Optional[float]  # [s]
    max_step: float  # [s]
    min_step: Optional[float]  # [s]; None: 1e-12, or less for a stiff friction law
    max_steps: int
    method: str  # "auto", "rk45", "rodas5p" or "bdf"

class TrajectoryDict(TypedDict):
    t: npt.NDArray[np.float64]  # (n,)
    state: npt.NDArray[np.float64]  # (n, 6)
    normal_forces: npt.NDArray[np.float64]  # (n, N)
    contacts: npt.NDArray[np.float64]  # (n, N, 2)
    limb_angles: npt.NDArray[np.float64]  # [rad], (n, N)
    limb_rates: npt.NDArray[np.float64]  # [rad/s], (n, N)
    sensitivities: Optional[npt.NDArray[np.float64]]  # d state / d parameter, (n, 6, k); None: none asked
    sensitivity_names: tuple[str, ...]  # (k,), the parameters of the last axis
    nfev: int
    njev: int
    nlu: int
    naccept: int
    nreject: int
    status: int
    message: str
    t_final: float
    steady_cycles: Optional[int]
    event_index: Optional[int]
    t_event: Optional[float]
    state_event: Optional[list[float]]

class RobotKinematicsDict(TypedDict):
    t: npt.NDArray[np.float64]  # [s], (n,)
    contacts: npt.NDArray[np.float64]  # [m], (n, N, 2), world frame
    contact_velocities: npt.NDArray[np.float64]  # [m/s], (n, N, 2)
    hinges: npt.NDArray[np.float64]  # [m], (n, N, 2)
    limb_angles: npt.NDArray[np.float64]  # [rad], (n, N)
    limb_rates: npt.NDArray[np.float64]  # [rad/s], (n, N)
    normal_forces: npt.NDArray[np.float64]  # [N], (n, N)
    friction: npt.NDArray[np.float64]  # [N], (n, N, 2)
    wind_force: npt.NDArray[np.float64]  # [N], (n, 2)
    wind_velocity: npt.NDArray[np.float64]  # [m/s], (n, 2), at the centre of mass

def check_robot(robot: RobotDict) -> None: ...
def check_gait(gait: GaitDict) -> None: ...
def check_wind(wind: WindDict) -> None: ...
def check_surface(surface: SurfaceDict) -> None: ...
def surface_mu(surface: SurfaceDict, points: Sequence[Sequence[float]]) -> list[float]:
    """The coefficient [-] at each point [m], shape (n, 2) -> (n,), without the material factor."""

def check_options(options: OptionsDict) -> None: ...
def derivative(problem: ProblemDict, t: float, z: Sequence[float]) -> tuple[list[float], list[float]]:
    """dz/dt, shape (6,), and normal forces [N], shape (N,)."""

def kinematics(
    robot: RobotDict,
    gait: Optional[GaitDict],
    wind: Optional[WindDict],
    surface: Optional[SurfaceDict],
    t: npt.NDArray[np.float64],
    states: npt.NDArray[np.float64],
    limb_angles: Optional[npt.NDArray[np.float64]] = None,
    limb_rates: Optional[npt.NDArray[np.float64]] = None,
) -> RobotKinematicsDict:
    """The robot at times t [s] (n,) in states (n, 6), its limbs following gait or (gait None)
    limb_angles [rad] at limb_rates [rad/s], each (n, N); every input checked first."""

def limbs_from_contacts(
    robot: RobotDict, states: npt.NDArray[np.float64], contacts: npt.NDArray[np.float64], contact_velocities: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Limb angles [rad] and rates [rad/s], each (n, N), of feet at contacts [m] moving at
    contact_velocities [m/s] (each (n, N, 2)) in states (n, 6)."""

def simulate_many(problems: Sequence[ProblemDict], options: OptionsDict) -> list[TrajectoryDict]:
    """Runs every problem in parallel with the GIL released."""
