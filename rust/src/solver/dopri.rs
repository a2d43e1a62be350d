//! Dormand–Prince 5(4) (the method of MATLAB's `ode45` and SciPy's `RK45`).
//!
//! FSAL, embedded 4th-order error estimate, Hairer's PI step-size controller and initial step,
//! the method's 4th-order continuous extension (Hairer's `dopri5` dense output) so output times
//! cost no extra steps, and Hairer's stiffness estimate for [`super::Method::Auto`].

use super::{
    error_norm, initial_step, ControllerKind, DenseStep, JacobianSystem, SolverOptions, Stats,
    StepSizeController, Stepper, Tolerance,
};

// Dormand–Prince 5(4) tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients b5 - b4.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (Hairer, dopri5 `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size controller (Hairer's dopri5 defaults).
const SAFETY: f64 = 0.9;
const PI_BETA: f64 = 0.04;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
/// Order of the embedded error estimate.
const ERROR_ORDER: u32 = 4;

/// An accepted Dormand–Prince step with its stages, for dense output.
pub struct DopriStep<const N: usize> {
    t_old: f64,
    h: f64,
    y_old: [f64; N],
    y_new: [f64; N],
    k: [[f64; N]; 7],
}

impl<const N: usize> DopriStep<N> {
    /// Hairer's estimate of `h |lambda|` for the dominant eigenvalue, from the last two stages
    /// (both at `t + h`): `h |f(y7) - f(y6)| / |y7 - y6|`. Dormand–Prince is stable for
    /// `h |lambda| <~ 3.3`, so values near that mean the step is limited by stability.
    pub fn stiffness(&self) -> f64 {
        let mut num = 0.0;
        let mut den = 0.0;
        let k = &self.k;
        for i in 0..N {
            let y6 = self.y_old[i]
                + self.h
                    * (A61 * k[0][i]
                        + A62 * k[1][i]
                        + A63 * k[2][i]
                        + A64 * k[3][i]
                        + A65 * k[4][i]);
            let dk = k[6][i] - k[5][i];
            let dy = self.y_new[i] - y6;
            num += dk * dk;
            den += dy * dy;
        }
        if den > 0.0 {
            self.h * (num / den).sqrt()
        } else {
            0.0
        }
    }
}

impl<const N: usize> DenseStep<N> for DopriStep<N> {
    fn t_old(&self) -> f64 {
        self.t_old
    }
    fn t_new(&self) -> f64 {
        self.t_old + self.h
    }
    fn y_new(&self) -> &[f64; N] {
        &self.y_new
    }
    fn interpolate(&self, t: f64) -> [f64; N] {
        let theta = (t - self.t_old) / self.h;
        let theta1 = 1.0 - theta;
        let k = &self.k;
        let h = self.h;
        let mut y = [0.0; N];
        for i in 0..N {
            let r1 = self.y_old[i];
            let r2 = self.y_new[i] - r1;
            let r3 = h * k[0][i] - r2;
            let r4 = r2 - h * k[6][i] - r3;
            let r5 = h
                * (D1 * k[0][i]
                    + D3 * k[2][i]
                    + D4 * k[3][i]
                    + D5 * k[4][i]
                    + D6 * k[5][i]
                    + D7 * k[6][i]);
            y[i] = r1 + theta * (r2 + theta1 * (r3 + theta * (r4 + theta1 * r5)));
        }
        y
    }
}

#[inline]
fn combine<const N: usize>(y: &[f64; N], h: f64, terms: &[(f64, &[f64; N])]) -> [f64; N] {
    let mut out = *y;
    for &(a, k) in terms {
        let ha = h * a;
        for i in 0..N {
            out[i] += ha * k[i];
        }
    }
    out
}

/// The Dormand–Prince stepper: the current point, its derivative (FSAL) and the candidate.
pub struct Dopri<const N: usize> {
    t: f64,
    y: [f64; N],
    f: [f64; N],
    h: f64,
    /// The size of the last attempt [s] (the proposal clipped by the driver).
    h_attempt: f64,
    controller: StepSizeController,
    tol: Tolerance<N>,
    candidate: DopriStep<N>,
}

impl<const N: usize> Dopri<N> {
    /// Starts at `(t0, y0)`; one right-hand side, plus one for the initial step guess.
    pub fn new<S: JacobianSystem<N>>(
        system: &S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        options: &SolverOptions,
        stats: &mut Stats,
    ) -> Self {
        let f = system.rhs(t0, &y0);
        stats.nfev += 1;
        let h = initial_step(system, t0, &y0, &f, t_end - t0, ERROR_ORDER, options, stats);
        Self {
            t: t0,
            y: y0,
            f,
            h,
            h_attempt: h,
            controller: StepSizeController::new(
                SAFETY,
                MIN_FACTOR,
                MAX_FACTOR,
                ERROR_ORDER,
                ControllerKind::Pi { beta: PI_BETA },
            ),
            tol: Tolerance::new(options, system),
            candidate: DopriStep {
                t_old: t0,
                h: 0.0,
                y_old: y0,
                y_new: y0,
                k: [[0.0; N]; 7],
            },
        }
    }
}

impl<const N: usize> Stepper<N> for Dopri<N> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64; N] {
        &self.y
    }
    fn proposed_step(&self) -> f64 {
        self.h
    }

    fn attempt<S: JacobianSystem<N>>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> f64 {
        self.h_attempt = h;
        let (t, y) = (self.t, &self.y);
        let k1 = self.f;
        let k2 = system.rhs(t + C2 * h, &combine(y, h, &[(A21, &k1)]));
        let k3 = system.rhs(t + C3 * h, &combine(y, h, &[(A31, &k1), (A32, &k2)]));
        let k4 = system.rhs(
            t + C4 * h,
            &combine(y, h, &[(A41, &k1), (A42, &k2), (A43, &k3)]),
        );
        let k5 = system.rhs(
            t + C5 * h,
            &combine(y, h, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
        );
        let k6 = system.rhs(
            t + h,
            &combine(
                y,
                h,
                &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
            ),
        );
        let y_new = combine(
            y,
            h,
            &[(A71, &k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)],
        );
        let k7 = system.rhs(t_new, &y_new);
        stats.nfev += 6;
        let mut err = [0.0; N];
        for i in 0..N {
            err[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        self.candidate = DopriStep {
            t_old: t,
            h: t_new - t,
            y_old: *y,
            y_new,
            k: [k1, k2, k3, k4, k5, k6, k7],
        };
        let norm = error_norm(&err, y, &y_new, &self.tol);
        if norm.is_nan() {
            f64::INFINITY
        } else {
            norm
        }
    }

    fn candidate(&self) -> &dyn DenseStep<N> {
        &self.candidate
    }

    fn accept<S: JacobianSystem<N>>(&mut self, _system: &S, err: f64, _stats: &mut Stats) {
        let c = &self.candidate;
        self.t = c.t_old + c.h;
        self.y = c.y_new;
        self.f = c.k[6];
        self.h = self.controller.accept(self.h_attempt, err);
    }

    fn reject(&mut self, err: f64) {
        self.h = self.controller.reject(self.h_attempt, err);
    }

    fn stiffness(&self) -> Option<f64> {
        Some(self.candidate.stiffness())
    }
}
