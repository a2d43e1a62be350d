"""An independent pure-Python transcription of the paper's model (no wind), for SciPy references.

It follows the equations of ``rust/src/model.rs`` term by term but shares no code with the crate:
state ``z = [x, y, vx, vy, xi, omega]`` (SI), limb ``i`` hinged at body angle ``i * 120`` deg,
regularised Coulomb friction ``F_i = -mu_i N_i v_i / sqrt(|v_i|^2 + eps^2)``, normal forces from
the 3x3 vertical-force / zero-torque balance solved by Cramer's rule.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

RHS = Callable[[float, Sequence[float]], list[float]]


def make_rhs(
    amplitudes_deg: Sequence[float],
    frequency: float = 1.0,
    phases_deg: Sequence[float] = (0.0, 0.0, 0.0),
    mu: float = 0.85,
    eps: float = 1e-4,
    mass: float = 0.888,
    inertia: float = 1.0e-3,
    hinge_radius: float = 0.05,
    limb_length: float = 0.075,
    gravity: float = 9.81,
) -> RHS:
    """``f(t [s], z (6,)) -> dz/dt (6,)`` for the default robot with the given gait and friction."""
    a = [math.radians(v) for v in amplitudes_deg]
    psi = [math.radians(v) for v in phases_deg]
    beta = [0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0]
    w = 2.0 * math.pi * frequency
    weight = mass * gravity

    def rhs(t: float, z: Sequence[float]) -> list[float]:
        vx, vy, xi, om = z[2], z[3], z[4], z[5]
        d = []
        rv = []
        for i in range(3):
            phi = a[i] * math.sin(w * t + psi[i])
            phidot = a[i] * w * math.cos(w * t + psi[i])
            hx = hinge_radius * math.cos(xi + beta[i])
            hy = hinge_radius * math.sin(xi + beta[i])
            lx = limb_length * math.cos(xi + beta[i] + phi)
            ly = limb_length * math.sin(xi + beta[i] + phi)
            d.append((hx + lx, hy + ly))
            rate = om + phidot
            rv.append((-om * hy - rate * ly, om * hx + rate * lx))
        cross = lambda p, q: p[0] * q[1] - p[1] * q[0]  # noqa: E731
        det = cross(d[0], d[1]) + cross(d[1], d[2]) + cross(d[2], d[0])
        normal = [weight * cross(d[1], d[2]) / det, weight * cross(d[2], d[0]) / det, weight * cross(d[0], d[1]) / det]
        fx = fy = torque = 0.0
        for i in range(3):
            ux, uy = vx + rv[i][0], vy + rv[i][1]
            k = -mu * normal[i] / math.sqrt(ux * ux + uy * uy + eps * eps)
            fx += k * ux
            fy += k * uy
            torque += d[i][0] * k * uy - d[i][1] * k * ux
        return [vx, vy, fx / mass, fy / mass, om, torque / inertia]

    return rhs
