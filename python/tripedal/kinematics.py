"""The model's kinematics and forces at given times and states, computed by the Rust core.

:func:`kinematics_at` evaluates, for each instant, what the integrator itself evaluates there:
the feet (contact points and their velocities), the hinges, the limb angles, the normal forces,
the friction forces (with the surface's coefficient when a surface is given) and the wind. It
runs the crate's own functions (one code path with the right-hand side), so at a trajectory's
output times its contacts and normal forces are the trajectory's own, bit for bit.
:func:`kinematics_of_limbs` does the same for limb angles given directly (measured or commanded
rather than a gait), and :func:`limbs_from_contacts` recovers those angles from measured feet.

World frame, SI units; ``n`` instants, ``N`` limbs (3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _core
from . import _validation as check
from .model import Gait, Robot, Wind
from .params import check_gait_fits
from .surface import Surface, check_robot_on

__all__ = ["RobotKinematics", "kinematics_at", "kinematics_of_limbs", "limbs_from_contacts"]


@dataclass(frozen=True)
class RobotKinematics:
    """The robot at ``n`` instants, world frame (SI units), as the integrator computes it.

    ``t`` [s] (n,); ``contacts`` [m] (n, N, 2): the feet ``r_i``; ``contact_velocities`` [m/s]
    (n, N, 2): the feet's velocities ``dr_i/dt`` (their slip on the table); ``hinges`` [m]
    (n, N, 2); ``limb_angles`` [rad] (n, N): ``phi_i``, and ``limb_rates`` [rad/s] (n, N);
    ``normal_forces`` [N] (n, N); ``friction`` [N] (n, N, 2): each foot's friction force;
    ``wind_force`` [N] (n, 2): the drag on the body, and ``wind_velocity`` [m/s] (n, 2): the
    wind at the centre of mass (both zero without wind).
    """

    t: np.ndarray
    contacts: np.ndarray
    contact_velocities: np.ndarray
    hinges: np.ndarray
    limb_angles: np.ndarray
    limb_rates: np.ndarray
    normal_forces: np.ndarray
    friction: np.ndarray
    wind_force: np.ndarray
    wind_velocity: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def _row_values(n_limbs: int) -> int:
    """Floats of a :class:`RobotKinematics` per instant: four (n, N, 2) arrays, three (n, N), two (n, 2)."""
    return 4 * 2 * n_limbs + 3 * n_limbs + 2 * 2


_UNITS = {"t": "s", "states": "SI", "limb_angles": "rad", "limb_rates": "rad/s", "contacts": "m", "contact_velocities": "m/s"}


def _arrays(n_limbs: int, **values: Any) -> dict[str, np.ndarray]:
    """Each value as a float64 array of its own shape (``t`` no longer than the result's memory
    budget allows); the core checks shapes and finiteness."""
    return {
        name: check.float_array(
            name,
            value,
            f"an array of finite numbers [{_UNITS[name]}]",
            budget=check.ELEMENT_BUDGET / (_row_values(n_limbs) if name == "t" else 1),
        )
        for name, value in values.items()
    }


def _environment(robot: Any, wind: Any, surface: Any) -> tuple[Robot, Any, Any]:
    robot = check.instance("robot", robot, Robot, "a tripedal.Robot")
    if wind is not None:
        check.instance("wind", wind, Wind, "a tripedal.Wind or None")
    return robot, None if wind is None else wind._as_core(), None if surface is None else check_robot_on(robot, surface)._as_core()


def kinematics_at(robot: Robot, gait: Gait, t: Any, states: Any, wind: Optional[Wind] = None, surface: Optional[Surface] = None) -> RobotKinematics:
    """The robot driven by ``gait`` at times ``t`` [s], shape (n,), in ``states``, shape (n, 6)
    (columns x, y, vx, vy, xi, omega, SI): a :class:`RobotKinematics`. ``wind`` adds its drag
    (None: still air); ``surface`` gives each foot its coefficient (None: ``robot.mu``).

    >>> import numpy as np, tripedal as tp
    >>> kin = tp.kinematics_at(tp.Robot(), tp.Gait((0, 30, -30)), [0.0], np.zeros((1, 6)))
    >>> kin.contacts.shape, round(float(kin.normal_forces.sum()), 6)  # the weight, M g [N]
    ((1, 3, 2), 8.71128)
    """
    robot, wind_core, surface_core = _environment(robot, wind, surface)
    gait = check_gait_fits(robot, check.instance("gait", gait, Gait, "a tripedal.Gait"))
    a = _arrays(robot.n_limbs, t=t, states=states)
    return RobotKinematics(**_core.kinematics(robot._as_core(), gait._as_core(), wind_core, surface_core, a["t"], a["states"]))


def kinematics_of_limbs(
    robot: Robot,
    t: Any,
    states: Any,
    limb_angles: Any,
    limb_rates: Any,
    wind: Optional[Wind] = None,
    surface: Optional[Surface] = None,
) -> RobotKinematics:
    """:func:`kinematics_at` for a limb motion given directly: ``limb_angles`` [rad] and
    ``limb_rates`` [rad/s], each shape (n, N), at times ``t`` [s] (n,) in ``states`` (n, 6)
    (measured or commanded angles rather than a gait's)."""
    robot, wind_core, surface_core = _environment(robot, wind, surface)
    a = _arrays(robot.n_limbs, t=t, states=states, limb_angles=limb_angles, limb_rates=limb_rates)
    raw = _core.kinematics(robot._as_core(), None, wind_core, surface_core, a["t"], a["states"], a["limb_angles"], a["limb_rates"])
    return RobotKinematics(**raw)


def limbs_from_contacts(robot: Robot, states: Any, contacts: Any, contact_velocities: Any) -> tuple[np.ndarray, np.ndarray]:
    """The limb angles [rad] (in [-pi, pi)) and rates [rad/s], each shape (n, N), that put
    ``robot``'s feet at ``contacts`` [m] (n, N, 2) moving at ``contact_velocities`` [m/s]
    (n, N, 2) in ``states`` (n, 6): the inverse of the limb kinematics, for measured feet. A
    foot off its limb's circle (a measurement error) gives the angle of its direction from the
    hinge and the rate of the velocity's component across the limb."""
    robot = check.instance("robot", robot, Robot, "a tripedal.Robot")
    a = _arrays(robot.n_limbs, states=states, contacts=contacts, contact_velocities=contact_velocities)
    angles, rates = _core.limbs_from_contacts(robot._as_core(), a["states"], a["contacts"], a["contact_velocities"])
    return angles, rates
