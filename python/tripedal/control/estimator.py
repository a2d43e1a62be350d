"""What the model-predictive follower learns of the plant: a constant wind force and each
limb's amplitude gain error, by recursive least squares with exponential forgetting.

The follower (:class:`~tripedal.control.mpc.ModelPredictiveController`) predicts each command
on its nominal model; after choosing one it reports the predicted end position ``p`` [m],
shape (2,), and the Jacobian ``J`` of ``p`` with respect to the estimated parameters (the force
[m/N] first, then the gain errors [m]) to the estimate's ``expect``. At the next decision its
``observe`` takes the measured position: the residual ``y = p_measured -
p_predicted`` updates ``K = P J^T (lambda R + J P J^T)^-1``, ``theta += K y``, ``P = (P - K J
P) / lambda``, from ``P`` = (0.5 N)^2 per force component and ``gain_prior_sd``^2 per gain
error, with ``R = residual_sd_m^2 I``; ``|F|`` is bounded by ``max_force_n`` [N] and each gain
error by +-0.5. The force enters a prediction as the uniform
:class:`~tripedal.model.Wind` whose drag on the robot at rest equals it.

The follower's settings (:class:`~tripedal.control.mpc.MPCSettings`) are checked where they are
given; this module's names take them as checked, and are the follower's internals.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..model import Wind

__all__: list[str] = []

#: ``1/2 rho C_d A`` of the default :class:`~tripedal.model.Wind` [kg/m]: drag per squared speed.
_HALF_RHO_CD_A = 0.5 * Wind().density * Wind().drag_coefficient * Wind().area

#: Bound on each estimated gain error [-], and the step of its finite difference [-] (a limb
#: at zero amplitude gives a zero column, which the estimate tolerates).
_MAX_GAIN_ERROR = 0.5
_GAIN_STEP = 0.02


def _wind_for_force(force_n: np.ndarray) -> Optional[Wind]:
    """The uniform :class:`Wind` whose drag on a body at rest is ``force_n`` [N], shape (2,)."""
    magnitude = float(np.hypot(force_n[0], force_n[1]))
    if magnitude == 0.0:
        return None
    return Wind(speed=math.sqrt(magnitude / _HALF_RHO_CD_A), direction_deg=math.degrees(math.atan2(force_n[1], force_n[0])))


class _WindGainEstimate:
    """The estimate: ``force`` [N], shape (2,), world frame, and ``gains`` [-], shape (N,), one
    per limb of ``n_limbs`` (the servos run ``(1 + g) a`` for a commanded ``a``); each estimated
    only if asked, else zeros."""

    def __init__(
        self,
        estimate_wind: bool,
        estimate_gains: bool,
        gain_prior_sd: float,
        forgetting: float,
        residual_sd_m: float,
        max_force_n: float,
        n_limbs: int = 3,
    ) -> None:
        self.n_limbs = n_limbs
        self.estimate_wind, self.estimate_gains = estimate_wind, estimate_gains
        self.gain_prior_sd, self.forgetting = gain_prior_sd, forgetting
        self.residual_sd_m, self.max_force_n = residual_sd_m, max_force_n
        self.reset()

    def reset(self) -> None:
        """Back to the prior: no force, no gain errors, nothing expected."""
        self.force = np.zeros(2)
        self.gains = np.zeros(self.n_limbs)
        n_gains = self.n_limbs if self.estimate_gains else 0
        self.cov = np.diag([0.5**2] * (2 if self.estimate_wind else 0) + [self.gain_prior_sd**2] * n_gains)
        self._pending: Optional[tuple[np.ndarray, np.ndarray]] = None

    def expect(self, predicted: np.ndarray, jacobian: np.ndarray) -> None:
        """The predicted end position [m], shape (2,), of the command chosen, and its Jacobian
        with respect to the estimated parameters, shape (2, k)."""
        self._pending = (predicted, jacobian)

    def observe(self, measured: np.ndarray) -> None:
        """Updates the estimate with the measured position [m], shape (2,), at the end of the
        last command expected (nothing before the first)."""
        # The residual is J (theta_true - theta_estimate), over the force, then the gain errors.
        if self._pending is None:
            return
        predicted, jac = self._pending
        lam = self.forgetting
        noise = self.residual_sd_m**2 * np.eye(2)
        k = self.cov @ jac.T @ np.linalg.inv(lam * noise + jac @ self.cov @ jac.T)
        step = k @ (measured - predicted)
        self.cov = (self.cov - k @ jac @ self.cov) / lam
        if self.estimate_wind:
            self.force = self.force + step[0:2]
            norm = float(np.hypot(*self.force))
            if norm > self.max_force_n:
                self.force *= self.max_force_n / norm
        if self.estimate_gains:
            self.gains = np.clip(self.gains + step[-self.n_limbs :], -_MAX_GAIN_ERROR, _MAX_GAIN_ERROR)
