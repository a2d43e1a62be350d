"""The paper's gaits and gait selection from a desired direction (Table II), for N limbs.

Angles in degrees. Body frame: 0 deg points at limb 1 (the lead limb at body angle 0), limb
i sits at ``360 (i - 1) / N`` deg (120 and 240 deg for limbs 2 and 3 of the paper's robot),
angles grow counter-clockwise (CCW).

Sign convention, checked against the simulator: ``[alpha, 30, -30]`` with ``alpha > 0``
translates at ``theta = M(alpha) in (0, 60)`` deg, i.e. CCW from limb 1 towards limb 2, and
``[-alpha, 30, -30]`` goes to ``-M(alpha)`` (mirror symmetry about limb 1's axis). Table II of
the paper, as printed, agrees with this; zone selection here is derived from the symmetry and
reproduces the table exactly.

The family for N limbs (:func:`family_amplitudes`, all limbs in phase, ``A`` the amplitude,
default 30 deg), chosen by measuring what translates (``scripts/n_limb_gaits.py``,
``docs/n_limbs.md``):

- odd N: the lead limb at ``alpha``, the (N - 1) / 2 limbs after it CCW at ``+A`` and the
  rest at ``-A``; for N = 3 this is the paper's ``[alpha, A, -A]``. ``alpha`` from 0 to A
  turns the direction from the lead limb CCW past the zone's edge at ``180 / N`` deg.
- even N: the lead limb still, the next limb CCW at ``A - alpha``, the N / 2 - 1 limbs after
  it at ``-A`` and the rest at ``+A``. A gait whose opposite limbs move in anti-phase (as the
  odd-N pattern would have them) has a motion that half a cycle and half a turn map onto its
  negative, so it goes nowhere; this one does, and at ``alpha = A`` (the lead limb and its
  neighbour still) it is mirror-symmetric about the zone's edge, so it reaches it exactly.

The other lead limbs are rotations of the family, the CW side its mirror image
(:func:`mirror_amplitudes`): a direction's zone is its nearest limb and the sign of its
offset from it, ``2 N`` zones of ``180 / N`` deg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
    "family_amplitudes",
    "family_text",
    "limb_angles_deg",
    "mirror_amplitudes",
    "omnidirectional",
    "rotate_amplitudes",
    "rotation",
    "translation",
    "wrap_deg",
    "zone_for",
]

Triple = tuple[float, float, float]
#: One value per limb, shape (N,).
Amplitudes = tuple[float, ...]

#: Body-frame direction of each limb of the paper's robot [deg], shape (3,).
LIMB_ANGLES_DEG: Triple = (0.0, 120.0, 240.0)


def _limbs(n_limbs: int) -> int:
    return check.limb_count("n_limbs", n_limbs)


def limb_angles_deg(n_limbs: int = 3) -> Amplitudes:
    """Body-frame direction of each limb [deg] of a symmetric robot of ``n_limbs`` limbs,
    ``360 (i - 1) / N`` for limb i, shape (N,)."""
    n = _limbs(n_limbs)
    return LIMB_ANGLES_DEG if n == 3 else tuple(360.0 * i / n for i in range(n))


def alpha_limb_for(theta_deg: float, n_limbs: int = 3) -> tuple[int, float]:
    """The alpha-limb (1..N) for direction ``theta_deg`` [deg] and the signed offset [deg] from it.

    The alpha-limb is the nearest limb; the offset lies in (-180/N, 180/N] deg ((-60, 60] for
    three limbs), so every limb owns the half-open sector ``(limb - 180/N, limb + 180/N]``,
    matching Table II's ``(a, b]`` intervals.
    """
    n = _limbs(n_limbs)
    theta = _wrap_deg(theta_deg, "(0, 360]")
    spacing = 360.0 / n
    k = math.ceil((theta - spacing / 2.0) / spacing)  # 0..n (n for the last half sector)
    return k % n + 1, theta - spacing * k


def zone_for(theta_deg: float, n_limbs: int = 3) -> int:
    """Table II's zone (1..2N, 1..6 for three limbs) of the desired direction ``theta_deg``
    [deg, body frame].

    ``theta_deg`` is wrapped into (0, 360], so 0 deg (limb 1 straight ahead) is zone 2N (for
    three limbs zone 6, ``300 < theta <= 360``). Odd zones have a positive offset from their
    alpha-limb, even zones a non-positive one.

    >>> from tripedal.gaits import zone_for
    >>> zone_for(0.0), zone_for(100.0), zone_for(359.0)
    (6, 2, 6)
    """
    n = _limbs(n_limbs)
    limb, offset = alpha_limb_for(theta_deg, n)
    zone = 2 * (limb - 1) + (1 if offset > 0.0 else 0)
    return 2 * n if zone == 0 else zone


def family_amplitudes(alpha_deg: float, n_limbs: int = 3, amplitude_deg: float = 30.0) -> Amplitudes:
    """The family's amplitudes [deg], shape (N,), with limb 1 as the lead limb: for odd N
    ``alpha_deg`` on limb 1, the (N - 1) / 2 limbs after it at ``+amplitude_deg`` and the rest
    at ``-amplitude_deg`` (``[alpha, 30, -30]`` for three limbs); for even N limb 1 still,
    limb 2 at ``amplitude_deg - alpha_deg``, the N / 2 - 1 limbs after it at
    ``-amplitude_deg`` and the rest at ``+amplitude_deg`` (see the module's description).

    >>> from tripedal.gaits import family_amplitudes
    >>> family_amplitudes(10.0, 5), family_amplitudes(10.0, 4)
    ((10.0, 30.0, 30.0, -30.0, -30.0), (0.0, 20.0, -30.0, 30.0))
    """
    n = _limbs(n_limbs)
    alpha = check.finite("alpha_deg", alpha_deg, "deg")
    a = check.finite("amplitude_deg", amplitude_deg, "deg")
    if n % 2:
        half = (n - 1) // 2
        return (alpha + 0.0, *([a] * half), *([-a] * half))
    half = n // 2 - 1
    return (0.0, a - alpha + 0.0, *([-a] * half), *([a] * half))


def family_text(n_limbs: int = 3, amplitude_deg: float = 30.0) -> str:
    """The family of :func:`family_amplitudes` written out, e.g. ``"[alpha, 30, -30]"`` for three
    limbs and ``"[0, 30 - alpha, -30, 30]"`` for four (for titles and printouts).

    >>> from tripedal.gaits import family_text
    >>> family_text(5)
    '[alpha, 30, 30, -30, -30]'
    """
    n = _limbs(n_limbs)
    a = f"{check.finite('amplitude_deg', amplitude_deg, 'deg'):g}"
    values = family_amplitudes(0.0, n, 1.0)
    words = [f"{a}" if v > 0 else f"-{a}" if v < 0 else "0" for v in values]
    words[0 if n % 2 else 1] = "alpha" if n % 2 else f"{a} - alpha"
    return "[" + ", ".join(words) + "]"


def rotate_amplitudes(amplitudes_deg: Sequence[float], limb: int) -> Amplitudes:
    """Amplitudes [deg] (N,) for limb 1 as lead limb moved to lead limb ``limb`` (1..N): limb
    ``i`` gets what limb ``i - limb + 1`` had, so the motion turns by ``360 (limb - 1) / N`` deg."""
    values = check.limb_values("amplitudes_deg", amplitudes_deg, "deg")
    n = len(values)
    k = check.integer("limb", limb, minimum=1, maximum=n) - 1
    return tuple(values[(i - k) % n] for i in range(n))


def mirror_amplitudes(amplitudes_deg: Sequence[float]) -> Amplitudes:
    """The mirror image [deg] (N,) about limb 1's axis: limb ``i`` (1-based) takes the negated
    amplitude of limb ``N + 2 - i`` (limb 1 its own), so the motion is mirrored, ``(x, y, xi)``
    to ``(x, -y, -xi)``. ``[alpha, 30, -30]`` becomes ``[-alpha, 30, -30]``."""
    values = check.limb_values("amplitudes_deg", amplitudes_deg, "deg")
    n = len(values)
    return tuple(-values[(n - i) % n] + 0.0 for i in range(n))  # + 0.0 turns -0.0 into 0.0


def amplitudes_for(theta_deg: float, alpha_of: Callable[[float], float], amplitude_deg: float = 30.0, n_limbs: int = 3) -> Amplitudes:
    """Limb amplitudes ``(a1, ..., aN)`` [deg] that translate in direction ``theta_deg`` [deg].

    ``alpha_of(offset_deg)`` maps the unsigned offset from the alpha-limb, in [0, 180/N] deg
    ([0, 60] for three limbs), to the family parameter alpha [deg] (the inverse of M_avg). A
    positive offset takes the family (:func:`family_amplitudes`) rotated to the alpha-limb, a
    zero or negative one its mirror image: for three limbs the alpha-limb gets ``sign(offset) *
    alpha`` (minus for a zero offset, as in Table II's even zones), the next limb CCW
    ``+amplitude_deg`` and the one after it ``-amplitude_deg``.

    >>> from tripedal.gaits import amplitudes_for
    >>> amplitudes_for(100.0, lambda offset_deg: 10.0)  # zone 2: limb 2 carries alpha
    (-30.0, -10.0, 30.0)
    """
    n = _limbs(n_limbs)
    limb, offset = alpha_limb_for(theta_deg, n)
    check.finite("amplitude_deg", amplitude_deg, "deg")
    if not callable(alpha_of):
        raise InvalidParameterError.of("alpha_of", alpha_of, "a function of the offset [deg] returning alpha [deg]")
    alpha = check.finite("alpha_of(offset)", alpha_of(abs(offset)), "deg")
    lead = family_amplitudes(alpha, n, amplitude_deg)
    return rotate_amplitudes(lead if offset > 0.0 else mirror_amplitudes(lead), limb)


def omnidirectional(alpha_deg: float, alpha_limb: int = 1, amplitude_deg: float = 30.0, frequency: float = 1.0, n_limbs: int = 3) -> Gait:
    """The omnidirectional gait of ``n_limbs`` limbs: :func:`family_amplitudes` with
    ``alpha_deg`` [deg], rotated to lead limb ``alpha_limb`` (1..N), all limbs in phase;
    ``frequency`` [Hz]. For three limbs: ``alpha_deg`` on ``alpha_limb``, the next limb CCW at
    ``+amplitude_deg`` and the one after at ``-amplitude_deg`` (those two in anti-phase);
    ``omnidirectional(a)`` is ``[a, 30, -30]``.
    """
    n = _limbs(n_limbs)
    limb = check.integer("alpha_limb", alpha_limb, minimum=1, maximum=n)
    return Gait(rotate_amplitudes(family_amplitudes(alpha_deg, n, amplitude_deg), limb), frequency=frequency)


def translation(toward_limb: int, amplitude_deg: float = 30.0, frequency: float = 1.0, n_limbs: int = 3) -> Gait:
    """Translation towards limb ``toward_limb`` (1..N): the family at ``alpha = 0``. For three
    limbs that limb is still and the other two move in anti-phase at ``amplitude_deg`` [deg];
    ``frequency`` [Hz]. For N = 3, 4 and 5 the gait is mirror-symmetric about the limb's axis
    and goes straight along it; for even N >= 6 it heads a few degrees off it and turns (six
    limbs: -3.6 deg and 4.9 deg per cycle at mu 0.59), see ``docs/n_limbs.md``."""
    return omnidirectional(0.0, alpha_limb=toward_limb, amplitude_deg=amplitude_deg, frequency=frequency, n_limbs=n_limbs)


def rotation(clockwise: bool = True, amplitude_deg: float = 30.0, frequency: float = 1.0, n_limbs: int = 3) -> Gait:
    """Rotation in place: all limbs at ``amplitude_deg`` [deg], limb i at phase ``360 (i - 1) / N``.

    For three limbs phases (0, 120, 240) deg turn clockwise (about -45 deg per cycle at 30
    deg, mu 0.85); (180, 60, 300) deg, its exact mirror image (limbs 2 and 3 swapped, every limb
    reversed), turn counter-clockwise by the same angle. ``frequency`` [Hz].
    """
    if not isinstance(clockwise, (bool, np.bool_)):
        raise InvalidParameterError.of("clockwise", clockwise, "True or False")
    n = _limbs(n_limbs)
    a = check.finite("amplitude_deg", amplitude_deg, "deg")
    cw = limb_angles_deg(n)
    # The mirror image: limb i runs limb N + 2 - i's phase, reversed (half a cycle on).
    phases = cw if clockwise else tuple((cw[(n - i) % n] + 180.0) % 360.0 for i in range(n))
    return Gait((a,) * n, frequency=frequency, phases_deg=phases)
