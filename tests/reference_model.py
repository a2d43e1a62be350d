"""Independent implementations of the paper's equations for SciPy's solve_ivp.

- ``ReferenceModel``: complex numbers for the planar vectors and numpy's general 3x3 solve for
  the normal forces (the paper's matrix form), optional wind; shares no code or formulation
  details with the Rust core beyond the paper; ``mu_at(x, y)`` [m -> -], when given, is the
  friction coefficient at each contact's world position. The tests' reference.
- ``make_rhs``: a plain-float transcription (Cramer's rule, no wind), the fastest right-hand
  side one would write in Python; the benchmarks give it to SciPy so speed ratios are fair.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np


@dataclass
class ReferenceModel:
    mass: float = 0.888
    inertia: float = 1.0e-3
    hinge_radius: float = 0.05
    limb_length: float = 0.075
    mu: float = 0.85
    eps: float = 1e-6
    gravity: float = 9.81
    amplitudes_deg: tuple[float, float, float] = (0.0, 30.0, -30.0)
    phases_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency: float = 1.0
    #: Fourier terms (limb 1..3, k, amplitude_deg, phase_deg) added to the sinusoids.
    harmonics: tuple[tuple[int, int, float, float], ...] = ()
    wind_velocity: Optional[complex] = None  # None: no aerodynamic drag at all
    wind_factor: float = 0.5 * 1.204 * 1.0 * 0.02  # 1/2 rho C_d A_d
    mu_at: Optional[Callable[[float, float], float]] = None  # None: mu everywhere

    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        v = complex(z[2], z[3])
        xi, omega = z[4], z[5]
        w = 2.0 * math.pi * self.frequency
        offsets = []
        velocities = []
        for i in range(3):
            beta = 2.0 * math.pi * i / 3.0
            a = math.radians(self.amplitudes_deg[i])
            psi = math.radians(self.phases_deg[i])
            phi = a * math.sin(w * t + psi)
            phidot = a * w * math.cos(w * t + psi)
            for on_limb, k, amp_deg, phase_deg in self.harmonics:
                if on_limb == i + 1:
                    amp, phase = math.radians(amp_deg), math.radians(phase_deg)
                    phi += amp * math.sin(k * w * t + phase)
                    phidot += amp * k * w * math.cos(k * w * t + phase)
            hinge = self.hinge_radius * cmath.exp(1j * (xi + beta))
            limb = self.limb_length * cmath.exp(1j * (xi + beta + phi))
            offsets.append(hinge + limb)
            velocities.append(v + 1j * (omega * hinge + (omega + phidot) * limb))
        a_mat = np.array([[1.0, 1.0, 1.0], [d.real for d in offsets], [d.imag for d in offsets]])
        normal = np.linalg.solve(a_mat, np.array([self.mass * self.gravity, 0.0, 0.0]))
        force = 0j
        torque = 0.0
        centre = complex(z[0], z[1])
        for d, vel, n in zip(offsets, velocities, normal):
            mu = self.mu if self.mu_at is None else self.mu_at((centre + d).real, (centre + d).imag)
            f = -mu * n * vel / math.sqrt(abs(vel) ** 2 + self.eps**2)
            force += f
            torque += (d.conjugate() * f).imag
        if self.wind_velocity is not None:
            u = self.wind_velocity - v
            force += self.wind_factor * abs(u) * u
        return np.array([z[2], z[3], force.real / self.mass, force.imag / self.mass, omega, torque / self.inertia])

    def normal_forces(self, t: float, z: np.ndarray) -> np.ndarray:
        xi = z[4]
        w = 2.0 * math.pi * self.frequency
        offsets = []
        for i in range(3):
            beta = 2.0 * math.pi * i / 3.0
            phi = math.radians(self.amplitudes_deg[i]) * math.sin(w * t + math.radians(self.phases_deg[i]))
            offsets.append(self.hinge_radius * cmath.exp(1j * (xi + beta)) + self.limb_length * cmath.exp(1j * (xi + beta + phi)))
        a_mat = np.array([[1.0, 1.0, 1.0], [d.real for d in offsets], [d.imag for d in offsets]])
        return np.linalg.solve(a_mat, np.array([self.mass * self.gravity, 0.0, 0.0]))


RHS = Callable[[float, Sequence[float]], list[float]]


def make_rhs(
    amplitudes_deg: Sequence[float],
    frequency: float = 1.0,
    phases_deg: Sequence[float] = (0.0, 0.0, 0.0),
    mu: float = 0.85,
    eps: float = 1e-6,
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
