"""Independent implementations of the paper's equations for SciPy's solve_ivp.

- ``ReferenceModel``: complex numbers for the planar vectors and numpy's general 3x3 solve for
  the normal forces (the paper's matrix form; for more limbs the weighted minimum-norm forces,
  the feet on the ground found by enumerating active sets), optional wind; shares no code or formulation
  details with the Rust core beyond the paper; ``mu_at(x, y)`` [m -> -], when given, is the
  friction coefficient at each contact's world position. The tests' reference.
- ``make_rhs``: a plain-float transcription (Cramer's rule, no wind), the fastest right-hand
  side one would write in Python; the benchmarks give it to SciPy so speed ratios are fair.
"""

from __future__ import annotations

import cmath
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable, Optional, Union

import numpy as np


@dataclass
class ReferenceModel:
    """The robot of ``len(amplitudes_deg)`` limbs (3..12), limb i hinged at ``hinge_angles_deg[i]``
    (default 360 i / N) with length ``limb_lengths[i]`` (default ``limb_length``).

    Normal forces: three feet solve the paper's 3x3 system; more solve the balance
    ``A N = [M g, 0, 0]`` (A = [1 ... 1; r_x; r_y], contacts relative to the centre of mass) for
    the weighted minimum norm ``N = K A^T (A K A^T)^-1 b`` (K = diag(support_stiffness)), feet
    that would pull lifted: the set of feet on the ground is found by enumerating every subset
    of at least three feet and keeping the one that satisfies the optimality (KKT) conditions of
    ``min sum N_i^2 / k_i`` subject to ``A N = b``, ``N >= 0``.
    """

    mass: float = 0.888
    inertia: float = 1.0e-3
    hinge_radius: float = 0.05
    limb_length: float = 0.075
    mu: Union[float, Sequence[float]] = 0.85
    eps: float = 1e-6
    gravity: float = 9.81
    amplitudes_deg: tuple[float, ...] = (0.0, 30.0, -30.0)
    phases_deg: tuple[float, ...] = ()  # empty: 0 on every limb
    frequency: float = 1.0
    #: Fourier terms (limb 1..N, k, amplitude_deg, phase_deg) added to the sinusoids.
    harmonics: tuple[tuple[int, int, float, float], ...] = ()
    wind_velocity: Optional[complex] = None  # None: no aerodynamic drag at all
    wind_factor: float = 0.5 * 1.204 * 1.0 * 0.02  # 1/2 rho C_d A_d
    mu_at: Optional[Callable[[float, float], float]] = None  # None: mu everywhere
    hinge_angles_deg: Optional[Sequence[float]] = None
    limb_lengths: Optional[Sequence[float]] = None
    support_stiffness: Optional[Sequence[float]] = None
    offsets_deg: tuple[float, ...] = ()  # empty: 0 on every limb
    com_offset: complex = 0j  # [m], the centre of mass from the geometric centre, body frame

    @property
    def n(self) -> int:
        return len(self.amplitudes_deg)

    def _per_limb(self, values: Optional[Sequence[float]], default: float) -> list[float]:
        return [default] * self.n if values is None or len(values) == 0 else [float(v) for v in values]

    def _limbs(self, t: float, z: np.ndarray) -> tuple[list[complex], list[complex]]:
        """Each foot relative to the centre of mass [m] and its velocity [m/s] (complex)."""
        v = complex(z[2], z[3])
        xi, omega = z[4], z[5]
        w = 2.0 * math.pi * self.frequency
        phases = self._per_limb(self.phases_deg, 0.0)
        offsets_deg = self._per_limb(self.offsets_deg, 0.0)
        lengths = self._per_limb(self.limb_lengths, self.limb_length)
        angles = [360.0 * i / self.n for i in range(self.n)] if self.hinge_angles_deg is None else list(self.hinge_angles_deg)
        com = self.com_offset * cmath.exp(1j * xi)
        feet, velocities = [], []
        for i in range(self.n):
            beta = math.radians(angles[i])
            a = math.radians(self.amplitudes_deg[i])
            psi = math.radians(phases[i])
            phi = math.radians(offsets_deg[i]) + a * math.sin(w * t + psi)
            phidot = a * w * math.cos(w * t + psi)
            for on_limb, k, amp_deg, phase_deg in self.harmonics:
                if on_limb == i + 1:
                    amp, phase = math.radians(amp_deg), math.radians(phase_deg)
                    phi += amp * math.sin(k * w * t + phase)
                    phidot += amp * k * w * math.cos(k * w * t + phase)
            hinge = self.hinge_radius * cmath.exp(1j * (xi + beta))
            limb = lengths[i] * cmath.exp(1j * (xi + beta + phi))
            feet.append(hinge + limb - com)
            velocities.append(v + 1j * (omega * (hinge - com) + (omega + phidot) * limb))
        return feet, velocities

    def support(self, feet: Sequence[complex]) -> np.ndarray:
        """Normal forces [N], shape (N,), of feet at ``feet`` [m] relative to the centre of mass;
        ValueError if no set of three or more feet carries the weight (the robot tips)."""
        b = np.array([self.mass * self.gravity, 0.0, 0.0])
        a_mat = np.array([[1.0] * len(feet), [d.real for d in feet], [d.imag for d in feet]])
        if len(feet) == 3:
            return np.linalg.solve(a_mat, b)
        k = np.array(self._per_limb(self.support_stiffness, 1.0))
        tol = 1e-12 * b[0]
        for size in range(len(feet), 2, -1):
            for on in itertools.combinations(range(len(feet)), size):
                cols = list(on)
                a_on = a_mat[:, cols]
                lam = np.linalg.solve(a_on @ np.diag(k[cols]) @ a_on.T, b)
                normal = np.zeros(len(feet))
                normal[cols] = k[cols] * (a_on.T @ lam)
                lifted = [j for j in range(len(feet)) if j not in on]
                if np.all(normal[cols] >= -tol) and all(a_mat[:, j] @ lam <= tol for j in lifted):
                    return normal
        raise ValueError("no set of three or more feet carries the weight: the robot tips")

    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        feet, velocities = self._limbs(t, z)
        normal = self.support(feet)
        mus = [float(m) for m in self.mu] if isinstance(self.mu, Sequence) else [float(self.mu)] * self.n
        force = 0j
        torque = 0.0
        centre = complex(z[0], z[1])
        for i, (d, vel, n) in enumerate(zip(feet, velocities, normal)):
            mu = mus[i] if self.mu_at is None else self.mu_at((centre + d).real, (centre + d).imag)
            f = -mu * n * vel / math.sqrt(abs(vel) ** 2 + self.eps**2)
            force += f
            torque += (d.conjugate() * f).imag
        v = complex(z[2], z[3])
        if self.wind_velocity is not None:
            u = self.wind_velocity - v
            force += self.wind_factor * abs(u) * u
        return np.array([z[2], z[3], force.real / self.mass, force.imag / self.mass, z[5], torque / self.inertia])

    def normal_forces(self, t: float, z: np.ndarray) -> np.ndarray:
        return self.support(self._limbs(t, z)[0])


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
