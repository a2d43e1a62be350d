"""The paper's gaits and gait selection from a desired direction (Table II).

Angles in degrees. Body frame: 0 deg points at limb 1 (the lead limb at body angle 0),
limbs 2 and 3 sit at 120 and 240 deg, angles grow counter-clockwise (CCW).

Sign convention, checked against the simulator: ``[alpha, 30, -30]`` with ``alpha > 0``
translates at ``theta = M(alpha) in (0, 60)`` deg, i.e. CCW from limb 1 towards limb 2, and
``[-alpha, 30, -30]`` goes to ``-M(alpha)`` (mirror symmetry about limb 1's axis). Table II of
the paper, as printed, agrees with this; zone selection here is derived from the symmetry and
reproduces the table exactly.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from . import _validation as check
from .angles import _wrap_deg, wrap_deg
from .exceptions import InvalidParameterError
from .model import Gait

__all__ = [
    "LIMB_ANGLES_DEG",
    "alpha_limb_for",
    "amplitudes_for",
    "omnidirectional",
    "rotation",
    "translation",
    "wrap_deg",
    "zone_for",
]

Triple = tuple[float, float, float]

#: Body-frame direction of each limb [deg], shape (3,).
LIMB_ANGLES_DEG: Triple = (0.0, 120.0, 240.0)


def alpha_limb_for(theta_deg: float) -> tuple[int, float]:
    """The alpha-limb (1..3) for direction ``theta_deg`` [deg] and the signed offset [deg] from it.

    The alpha-limb is the nearest limb; the offset lies in (-60, 60] deg, so every limb owns
    the half-open sector ``(limb - 60, limb + 60]``, matching Table II's ``(a, b]`` intervals.
    """
    theta = _wrap_deg(theta_deg, "(0, 360]")
    k = math.ceil((theta - 60.0) / 120.0)  # 0, 1, 2, or 3 for (300, 360]
    return k % 3 + 1, theta - 120.0 * k


def zone_for(theta_deg: float) -> int:
    """Table II's zone (1..6) of the desired direction ``theta_deg`` [deg, body frame].

    ``theta_deg`` is wrapped into (0, 360], so 0 deg (limb 1 straight ahead) is zone 6
    (``300 < theta <= 360``). Odd zones have a positive offset from their alpha-limb, even
    zones a non-positive one.

    >>> from tripedal.gaits import zone_for
    >>> zone_for(0.0), zone_for(100.0), zone_for(359.0)
    (6, 2, 6)
    """
    limb, offset = alpha_limb_for(theta_deg)
    zone = 2 * (limb - 1) + (1 if offset > 0.0 else 0)
    return 6 if zone == 0 else zone


def amplitudes_for(theta_deg: float, alpha_of: Callable[[float], float], amplitude_deg: float = 30.0) -> Triple:
    """Limb amplitudes ``(a1, a2, a3)`` [deg] that translate in direction ``theta_deg`` [deg].

    ``alpha_of(offset_deg)`` maps the unsigned offset from the alpha-limb, in [0, 60] deg, to
    the alpha amplitude [deg] (the inverse of M_avg). The alpha-limb gets ``sign(offset) *
    alpha`` (minus for a zero offset, as in Table II's even zones), the next limb CCW gets
    ``+amplitude_deg`` and the one after it ``-amplitude_deg``.

    >>> from tripedal.gaits import amplitudes_for
    >>> amplitudes_for(100.0, lambda offset_deg: 10.0)  # zone 2: limb 2 carries alpha
    (-30.0, -10.0, 30.0)
    """
    limb, offset = alpha_limb_for(theta_deg)
    amplitude = check.finite("amplitude_deg", amplitude_deg, "deg")
    if not callable(alpha_of):
        raise InvalidParameterError.of("alpha_of", alpha_of, "a function of the offset [deg] returning alpha [deg]")
    alpha = check.finite("alpha_of(offset)", alpha_of(abs(offset)), "deg")
    amplitudes = [0.0, 0.0, 0.0]
    k = limb - 1
    amplitudes[k] = (alpha if offset > 0.0 else -alpha) + 0.0  # + 0.0 turns -0.0 into 0.0
    amplitudes[(k + 1) % 3] = amplitude
    amplitudes[(k + 2) % 3] = -amplitude
    return amplitudes[0], amplitudes[1], amplitudes[2]


def _limb_index(name: str, limb: int) -> int:
    return check.integer(name, limb, minimum=1, maximum=3) - 1


def omnidirectional(alpha_deg: float, alpha_limb: int = 1, amplitude_deg: float = 30.0, frequency: float = 1.0) -> Gait:
    """The omnidirectional gait: ``alpha_deg`` on ``alpha_limb`` (1..3), the next limb CCW at
    ``+amplitude_deg`` and the one after at ``-amplitude_deg`` (all in phase, so those two are
    in anti-phase) [deg]; ``frequency`` [Hz]. ``omnidirectional(a)`` is ``[a, 30, -30]``.
    """
    k = _limb_index("alpha_limb", alpha_limb)
    amplitude = check.finite("amplitude_deg", amplitude_deg, "deg")
    amplitudes = [0.0, 0.0, 0.0]
    amplitudes[k] = check.finite("alpha_deg", alpha_deg, "deg")
    amplitudes[(k + 1) % 3] = amplitude
    amplitudes[(k + 2) % 3] = -amplitude
    return Gait((amplitudes[0], amplitudes[1], amplitudes[2]), frequency=frequency)


def translation(toward_limb: int, amplitude_deg: float = 30.0, frequency: float = 1.0) -> Gait:
    """Translation towards limb ``toward_limb`` (1..3): that limb still, the other two in
    anti-phase at ``amplitude_deg`` [deg]; ``frequency`` [Hz]."""
    return omnidirectional(0.0, alpha_limb=toward_limb, amplitude_deg=amplitude_deg, frequency=frequency)


def rotation(clockwise: bool = True, amplitude_deg: float = 30.0, frequency: float = 1.0) -> Gait:
    """Rotation in place: all limbs at ``amplitude_deg`` [deg], phases 120 deg apart.

    Phases (0, 120, 240) deg turn clockwise (about -45 deg per cycle at 30 deg, mu 0.85);
    (180, 60, 300) deg, its exact mirror image (limbs 2 and 3 swapped, every limb reversed),
    turn counter-clockwise by the same angle. ``frequency`` [Hz].
    """
    if not isinstance(clockwise, (bool, np.bool_)):
        raise InvalidParameterError.of("clockwise", clockwise, "True or False")
    a = check.finite("amplitude_deg", amplitude_deg, "deg")
    phases = (0.0, 120.0, 240.0) if clockwise else (180.0, 60.0, 300.0)
    return Gait((a, a, a), frequency=frequency, phases_deg=phases)
