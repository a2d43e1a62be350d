//! Variable-order BDF/NDF, orders 1..5, in the quasi-constant step-size form of Shampine and
//! Reichelt's `ode15s` (the form SciPy's `BDF` follows): the solution history is held as the
//! backward differences `D[0..=order+2]` of the interpolating polynomial on an equally spaced
//! grid; a change of step size re-expresses that polynomial on the new grid (`D <- (R U)^T D`).
//!
//! Each step predicts `y_pred = sum D[0..=order]` and solves the (numerical differentiation
//! formula's) corrector `y - c f(t_new, y) + psi = 0` with a simplified Newton iteration whose
//! matrix `I - c J` is factorised once and kept while the step size stays put; the Jacobian `J`
//! (exact, from dual numbers) is kept across steps and refreshed only when Newton fails to
//! converge with a stale one. The error estimate is `error_const[order] * (y_new - y_pred)` in
//! the mixed RMS norm of every method; after `order + 1` steps of equal size the order moves by
//! at most one towards the largest admissible next step. Dense output is the interpolating
//! polynomial itself.
//!
//! Forward sensitivities (when the system has parameters, [`Bdf::with_sensitivities`]) follow
//! the staggered direct method of CVODES: once the state's Newton iteration has converged at
//! `y_new`, each sensitivity's corrector `s - c (J s + df/dp) + psi_s = 0` of the same formula,
//! which is linear in `s`, is solved exactly with `I - c J(t_new, y_new)` (a fresh exact
//! Jacobian and LU, not the state's possibly stale iteration matrix, so no iteration is
//! needed). The sensitivities keep their own differences, rescaled with the state's at every
//! change of step size; they enter the error test only when asked
//! ([`JacobianSystem::sensitivity_error_control`]), otherwise the steps are those of the state
//! alone.
//!
//! Why it suits the robot: with regularised Coulomb friction the model is stiff while a foot
//! sticks, but smooth most of the time; a multistep method spends about 1.5 right-hand sides
//! per step where Rodas5P spends 7 plus a Jacobian and an LU.

use super::{
    initial_step, DenseStep, JacobianSystem, SmallLu, SolverOptions, Stats, Stepper, Tolerance,
};

/// Highest order.
pub const MAX_ORDER: usize = 5;
/// Newton converged when its remaining error is below this fraction of the error tolerance.
const NEWTON_TOL: f64 = 0.03;
/// Newton iterations per attempt before it counts as not converging.
const NEWTON_MAX_ITER: usize = 4;
/// Bounds of the step-size factor per step.
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
/// Step-size factor after a Newton failure with a fresh Jacobian.
const NEWTON_FAILURE_FACTOR: f64 = 0.5;
/// Klopfenstein–Shampine NDF coefficients `kappa_k` (`ode15s`); 0 would give plain BDF.
const KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// `gamma_k = sum_{j=1..k} 1/j`, `alpha_k = (1 - kappa_k) gamma_k` and the error constants
/// `kappa_k gamma_k + 1/(k+1)`, for `k = 0..=MAX_ORDER`.
struct Coefficients {
    gamma: [f64; MAX_ORDER + 1],
    alpha: [f64; MAX_ORDER + 1],
    error_const: [f64; MAX_ORDER + 2],
}

fn coefficients() -> Coefficients {
    let mut gamma = [0.0; MAX_ORDER + 1];
    for k in 1..=MAX_ORDER {
        gamma[k] = gamma[k - 1] + 1.0 / k as f64;
    }
    let mut alpha = [0.0; MAX_ORDER + 1];
    let mut error_const = [0.0; MAX_ORDER + 2];
    for k in 0..=MAX_ORDER {
        alpha[k] = (1.0 - KAPPA[k]) * gamma[k];
        error_const[k] = KAPPA[k] * gamma[k] + 1.0 / (k as f64 + 1.0);
    }
    // Order MAX_ORDER + 1 is only looked at to decide against raising the order.
    error_const[MAX_ORDER + 1] = 1.0 / (MAX_ORDER as f64 + 2.0);
    Coefficients {
        gamma,
        alpha,
        error_const,
    }
}

type Differences<const N: usize> = [[f64; N]; MAX_ORDER + 3];

type Square = [[f64; MAX_ORDER + 1]; MAX_ORDER + 1];

/// `R(factor)` of order `order`: `R[i][j] = prod_{r<=i} M[r][j]`, `M[0][j] = 1`,
/// `M[r][j] = (r - 1 - factor j) / r`.
fn r_matrix(order: usize, factor: f64) -> Square {
    let mut r = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
    for j in 0..=order {
        r[0][j] = 1.0;
    }
    for i in 1..=order {
        for j in 1..=order {
            r[i][j] = r[i - 1][j] * ((i as f64 - 1.0 - factor * j as f64) / i as f64);
        }
    }
    r
}

/// Re-expresses the differences `d[0..=order]` of the interpolating polynomial on a grid of
/// step `factor * h` instead of `h`: `D <- (R(factor) U)^T D`, `U = R(1)`.
fn change_step<const N: usize>(d: &mut Differences<N>, order: usize, factor: f64, u: &Square) {
    let r = r_matrix(order, factor);
    let mut ru = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
    for i in 0..=order {
        for k in 0..=order {
            let rik = r[i][k];
            if rik != 0.0 {
                for j in 0..=order {
                    ru[i][j] += rik * u[k][j];
                }
            }
        }
    }
    let mut out = [[0.0; N]; MAX_ORDER + 1];
    for (i, row) in out.iter_mut().enumerate().take(order + 1) {
        for k in 0..=order {
            let c = ru[k][i];
            for n in 0..N {
                row[n] += c * d[k][n];
            }
        }
    }
    d[..=order].copy_from_slice(&out[..=order]);
}

#[inline]
fn rms_scaled<const N: usize>(v: &[f64; N], scale: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for i in 0..N {
        let r = v[i] / scale[i];
        s += r * r;
    }
    (s / N as f64).sqrt()
}

/// The predictor `sum D[0..=order]` and `psi = sum_{j=1..=order} gamma_j D[j] / alpha_order`
/// of the corrector from the differences `d`.
#[inline]
fn predict<const N: usize>(
    d: &Differences<N>,
    order: usize,
    co: &Coefficients,
) -> ([f64; N], [f64; N]) {
    let mut y_pred = [0.0; N];
    for row in &d[..=order] {
        for i in 0..N {
            y_pred[i] += row[i];
        }
    }
    let mut psi = [0.0; N];
    for j in 1..=order {
        for i in 0..N {
            psi[i] += d[j][i] * co.gamma[j];
        }
    }
    for p in psi.iter_mut() {
        *p /= co.alpha[order];
    }
    (y_pred, psi)
}

/// The differences of the polynomial through the new point into `d_new`:
/// `D^{j+1} y_n = D^j y_n - D^j y_{n-1}`, with the correction `= D^{order+1} y_n`.
#[inline]
fn differences_through<const N: usize>(
    d: &Differences<N>,
    d_new: &mut Differences<N>,
    correction: &[f64; N],
    order: usize,
) {
    for i in 0..N {
        d_new[order + 2][i] = correction[i] - d[order + 1][i];
        d_new[order + 1][i] = correction[i];
    }
    for j in (0..=order).rev() {
        for i in 0..N {
            d_new[j][i] = d[j][i] + d_new[j + 1][i];
        }
    }
    if order + 3 < d.len() {
        d_new[order + 3..].copy_from_slice(&d[order + 3..]);
    }
}

/// The interpolating polynomial of the differences `d` of a step of size `h` [s] ending at
/// `t_new` [s] at time `t`:
/// `y(t) = D0 + sum_j D_j prod_{m<j} (t - t_new + m h) / ((m + 1) h)`.
#[inline]
fn polynomial_at<const N: usize>(
    d: &Differences<N>,
    t: f64,
    t_new: f64,
    h: f64,
    order: usize,
) -> [f64; N] {
    let mut y = d[0];
    let mut p = 1.0;
    for (j, dj) in d.iter().enumerate().take(order + 1).skip(1) {
        let m = (j - 1) as f64;
        p *= (t - (t_new - m * h)) / ((m + 1.0) * h);
        for (yi, di) in y.iter_mut().zip(dj) {
            *yi += di * p;
        }
    }
    y
}

/// The sensitivities the stepper carries: one set of differences per parameter.
struct SensitivityHistory<const N: usize> {
    /// Differences of each parameter's sensitivity, shape (k, MAX_ORDER + 3, N).
    d: Vec<Differences<N>>,
    /// The same through the candidate point.
    d_new: Vec<Differences<N>>,
    /// `df/dp` at the last evaluation, shape (k, N).
    dfdp: Vec<[f64; N]>,
    /// Whether the sensitivities enter the error test.
    error_control: bool,
    /// Their error scale `atol + rtol |s|` (no bound).
    tol: Tolerance<N>,
}

impl<const N: usize> SensitivityHistory<N> {
    /// The histories of sensitivities `s0` (shape (k, N); missing rows zero) at `(t0, y0)`,
    /// starting at order 1 with a first step `h` [s].
    fn new<S: JacobianSystem<N>>(
        system: &S,
        (t0, y0): (f64, &[f64; N]),
        s0: &[[f64; N]],
        h: f64,
        tol: Tolerance<N>,
        stats: &mut Stats,
    ) -> Self {
        let k = system.parameter_count();
        let mut dfdp = vec![[0.0; N]; k];
        let jac = system.sensitivity_terms(t0, y0, &mut dfdp);
        stats.nsens += 1;
        let d: Vec<Differences<N>> = (0..k)
            .map(|p| {
                let s = s0.get(p).copied().unwrap_or([0.0; N]);
                let mut d = [[0.0; N]; MAX_ORDER + 3];
                d[0] = s;
                let js = mat_vec(&jac, &s);
                for i in 0..N {
                    d[1][i] = (js[i] + dfdp[p][i]) * h;
                }
                d
            })
            .collect();
        Self {
            d_new: d.clone(),
            d,
            dfdp,
            error_control: system.sensitivity_error_control(),
            tol: Tolerance {
                bound: [f64::INFINITY; N],
                ..tol
            },
        }
    }

    /// Solves every sensitivity's corrector at the state's converged `y_new` (`c` that of
    /// `I - c J`) into the candidate differences; returns the largest error norm of the
    /// sensitivities (0 without error control), `None` when `I - c J` is singular.
    #[allow(clippy::too_many_arguments)]
    fn correct<S: JacobianSystem<N>>(
        &mut self,
        system: &S,
        t_new: f64,
        y_new: &[f64; N],
        c: f64,
        order: usize,
        co: &Coefficients,
        stats: &mut Stats,
    ) -> Option<f64> {
        let jac = system.sensitivity_terms(t_new, y_new, &mut self.dfdp);
        stats.nsens += 1;
        let lu = SmallLu::new(std::array::from_fn(|i| {
            std::array::from_fn(|k| f64::from(u8::from(i == k)) - c * jac[i][k])
        }))?;
        let mut worst: f64 = 0.0;
        for ((d, d_new), dfdp) in self.d.iter().zip(self.d_new.iter_mut()).zip(&self.dfdp) {
            let (s_pred, psi) = predict(d, order, co);
            let js = mat_vec(&jac, &s_pred);
            let rhs: [f64; N] = std::array::from_fn(|i| c * (js[i] + dfdp[i]) - psi[i]);
            let correction = lu.solve(&rhs);
            if self.error_control {
                let s_new: [f64; N] = std::array::from_fn(|i| s_pred[i] + correction[i]);
                let error: [f64; N] =
                    std::array::from_fn(|i| co.error_const[order] * correction[i]);
                worst = worst.max(super::error_norm(&error, &d[0], &s_new, &self.tol));
            }
            differences_through(d, d_new, &correction, order);
        }
        Some(worst)
    }
}

/// `a v` for a row-major square matrix.
#[inline]
fn mat_vec<const N: usize>(a: &[[f64; N]; N], v: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| (0..N).fold(0.0, |acc, k| acc + a[i][k] * v[k]))
}

/// The last attempt's candidate (its polynomial is the stepper's second difference buffer).
#[derive(Clone, Copy)]
struct Candidate<const N: usize> {
    t_old: f64,
    t_new: f64,
    h: f64,
    order: usize,
    y_new: [f64; N],
}

/// The BDF stepper. Counters: one right-hand side per Newton iteration, a Jacobian when Newton
/// fails with a stale one, an LU when the step size (or the Jacobian) changed.
pub struct Bdf<const N: usize> {
    coefficients: Coefficients,
    t: f64,
    y: [f64; N],
    /// The step [s] the differences are expressed in.
    h: f64,
    /// The next step the method proposes [s].
    h_proposed: f64,
    order: usize,
    equal_steps: usize,
    d: Differences<N>,
    jac: [[f64; N]; N],
    /// `J` was evaluated during this step's attempts (so a Newton failure is real).
    jac_fresh: bool,
    lu: Option<SmallLu<N>>,
    /// The `c` of the factorised `I - c J`.
    lu_c: f64,
    /// After a rejection on the error estimate the factorisation is kept for the smaller step
    /// (Newton converges with a slightly stale matrix; `ode15s` does the same).
    keep_lu: bool,
    newton_tol: f64,
    tol: Tolerance<N>,
    // The last attempt.
    newton_failed: bool,
    safety: f64,
    candidate: Candidate<N>,
    /// The differences through the candidate point, computed by `attempt`.
    d_new: Differences<N>,
    /// `U` of [`change_step`] for each order (it depends on the order only).
    u: [Square; MAX_ORDER + 1],
    /// The sensitivities, when the system has parameters.
    sens: Option<Box<SensitivityHistory<N>>>,
}

impl<const N: usize> Bdf<N> {
    /// Starts at `(t0, y0)` at order 1: one Jacobian, plus one right-hand side for the initial
    /// step guess.
    pub fn new<S: JacobianSystem<N>>(
        system: &S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        options: &SolverOptions,
        stats: &mut Stats,
    ) -> Self {
        let (f0, jac, _) = system.jacobian(t0, &y0);
        stats.njev += 1;
        let h = initial_step(system, t0, &y0, &f0, t_end - t0, 1, options, stats);
        let mut d = [[0.0; N]; MAX_ORDER + 3];
        d[0] = y0;
        for i in 0..N {
            d[1][i] = f0[i] * h;
        }
        Self {
            coefficients: coefficients(),
            t: t0,
            y: y0,
            h,
            h_proposed: h,
            order: 1,
            equal_steps: 0,
            d,
            jac,
            jac_fresh: true,
            lu: None,
            lu_c: 0.0,
            keep_lu: false,
            newton_tol: NEWTON_TOL,
            tol: Tolerance::new(options, system),
            newton_failed: false,
            safety: 0.9,
            candidate: Candidate {
                t_old: t0,
                t_new: t0,
                h,
                order: 1,
                y_new: y0,
            },
            d_new: d,
            u: std::array::from_fn(|order| r_matrix(order, 1.0)),
            sens: None,
        }
    }

    /// [`Bdf::new`] carrying the sensitivities of the system's parameters from `s0` (shape
    /// (k, N); empty or missing rows: zero) at `t0`: one evaluation of the sensitivity terms
    /// more.
    #[allow(clippy::too_many_arguments)]
    pub fn with_sensitivities<S: JacobianSystem<N>>(
        system: &S,
        t0: f64,
        y0: [f64; N],
        s0: &[[f64; N]],
        t_end: f64,
        options: &SolverOptions,
        stats: &mut Stats,
    ) -> Self {
        let mut bdf = Self::new(system, t0, y0, t_end, options, stats);
        if system.parameter_count() > 0 {
            let history = SensitivityHistory::new(system, (t0, &y0), s0, bdf.h, bdf.tol, stats);
            bdf.sens = Some(Box::new(history));
        }
        bdf
    }

    /// The current order (1..=5).
    pub fn order(&self) -> usize {
        self.order
    }

    fn factorise(&mut self, c: f64, stats: &mut Stats) {
        let jac = &self.jac;
        let m: [[f64; N]; N] = std::array::from_fn(|i| {
            std::array::from_fn(|k| f64::from(u8::from(i == k)) - c * jac[i][k])
        });
        self.lu = SmallLu::new(m);
        self.lu_c = c;
        stats.nlu += 1;
    }

    /// Simplified Newton on `y - c f(t, y) + psi = 0` from `y_pred`; `Some((y, y - y_pred,
    /// iterations))` when it converged.
    #[allow(clippy::too_many_arguments)]
    fn newton<S: JacobianSystem<N>>(
        &self,
        system: &S,
        t_new: f64,
        y_pred: &[f64; N],
        c: f64,
        psi: &[f64; N],
        scale: &[f64; N],
        stats: &mut Stats,
    ) -> Option<([f64; N], [f64; N], usize)> {
        let lu = self.lu.as_ref()?;
        let mut y = *y_pred;
        let mut d = [0.0; N];
        let mut dy_norm_old: Option<f64> = None;
        for k in 0..NEWTON_MAX_ITER {
            let f = system.rhs(t_new, &y);
            stats.nfev += 1;
            if f.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let rhs: [f64; N] = std::array::from_fn(|i| c * f[i] - psi[i] - d[i]);
            let dy = lu.solve(&rhs);
            let dy_norm = rms_scaled(&dy, scale);
            let rate = dy_norm_old.map(|old| dy_norm / old);
            if let Some(rate) = rate {
                let remaining = (NEWTON_MAX_ITER - k) as i32;
                if rate >= 1.0 || rate.powi(remaining) / (1.0 - rate) * dy_norm > self.newton_tol {
                    return None;
                }
            }
            for i in 0..N {
                y[i] += dy[i];
                d[i] += dy[i];
            }
            let converged = dy_norm == 0.0
                || rate.is_some_and(|rate| rate / (1.0 - rate) * dy_norm < self.newton_tol);
            if converged {
                return Some((y, d, k + 1));
            }
            dy_norm_old = Some(dy_norm);
        }
        None
    }
}

/// The candidate of the last attempt: the interpolating polynomial through the new point.
impl<const N: usize> DenseStep<N> for Bdf<N> {
    fn t_old(&self) -> f64 {
        self.candidate.t_old
    }
    fn t_new(&self) -> f64 {
        self.candidate.t_new
    }
    fn y_new(&self) -> &[f64; N] {
        &self.candidate.y_new
    }
    fn interpolate(&self, t: f64) -> [f64; N] {
        let Candidate {
            t_new, h, order, ..
        } = self.candidate;
        polynomial_at(&self.d_new, t, t_new, h, order)
    }
    fn interpolate_sensitivities(&self, t: f64, out: &mut [[f64; N]]) {
        let Candidate {
            t_new, h, order, ..
        } = self.candidate;
        if let Some(sens) = &self.sens {
            for (row, d) in out.iter_mut().zip(&sens.d_new) {
                *row = polynomial_at(d, t, t_new, h, order);
            }
        }
    }
}

impl<const N: usize> Stepper<N> for Bdf<N> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64; N] {
        &self.y
    }
    fn proposed_step(&self) -> f64 {
        self.h_proposed
    }

    fn attempt<S: JacobianSystem<N>>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> f64 {
        if h != self.h {
            change_step(&mut self.d, self.order, h / self.h, &self.u[self.order]);
            if let Some(sens) = self.sens.as_deref_mut() {
                for d in &mut sens.d {
                    change_step(d, self.order, h / self.h, &self.u[self.order]);
                }
            }
            self.h = h;
            self.equal_steps = 0;
        }
        self.newton_failed = false;
        let order = self.order;
        let (y_pred, psi) = predict(&self.d, order, &self.coefficients);
        let scale = self.tol.scales(&y_pred);
        let c = h / self.coefficients.alpha[order];
        if c != self.lu_c {
            if self.keep_lu {
                // Reused for the smaller step and the equal steps after it, as in ode15s.
                self.lu_c = c;
            } else {
                self.lu = None;
            }
        }
        self.keep_lu = false;

        let solution = loop {
            if self.lu.is_none() {
                self.factorise(c, stats);
            }
            match self.newton(system, t_new, &y_pred, c, &psi, &scale, stats) {
                Some(solution) => break Some(solution),
                None if self.jac_fresh => break None,
                None => {
                    self.jac = system.jacobian(t_new, &y_pred).1;
                    stats.njev += 1;
                    self.jac_fresh = true;
                    self.lu = None;
                }
            }
        };
        let Some((y_new, correction, iterations)) = solution else {
            self.newton_failed = true;
            self.lu = None;
            return f64::INFINITY;
        };

        self.safety =
            0.9 * (2 * NEWTON_MAX_ITER + 1) as f64 / (2 * NEWTON_MAX_ITER + iterations) as f64;
        let error_const = self.coefficients.error_const[order];
        let error: [f64; N] = std::array::from_fn(|i| error_const * correction[i]);
        let mut err = super::error_norm(&error, &self.y, &y_new, &self.tol);
        if let Some(sens) = self.sens.as_deref_mut() {
            if err <= 1.0 || (sens.error_control && !err.is_nan()) {
                let co = &self.coefficients;
                match sens.correct(system, t_new, &y_new, c, order, co, stats) {
                    Some(e) => err = err.max(e),
                    None => return f64::INFINITY,
                }
            }
        }
        if !(err <= 1.0) {
            return if err.is_nan() { f64::INFINITY } else { err };
        }
        differences_through(&self.d, &mut self.d_new, &correction, order);
        self.candidate = Candidate {
            t_old: self.t,
            t_new,
            h,
            order,
            y_new,
        };
        err
    }

    fn candidate(&self) -> &dyn DenseStep<N> {
        self
    }

    fn accept<S: JacobianSystem<N>>(&mut self, _system: &S, err: f64, _stats: &mut Stats) {
        self.t = self.candidate.t_new;
        self.y = self.candidate.y_new;
        std::mem::swap(&mut self.d, &mut self.d_new);
        if let Some(sens) = self.sens.as_deref_mut() {
            std::mem::swap(&mut sens.d, &mut sens.d_new);
        }
        self.jac_fresh = false;
        self.equal_steps += 1;
        self.h_proposed = self.h;
        let order = self.order;
        if self.equal_steps < order + 1 {
            return;
        }
        let ec = &self.coefficients.error_const;
        let scale = self.tol.scales(&self.y);
        let err_lower = if order > 1 {
            let e: [f64; N] = std::array::from_fn(|i| ec[order - 1] * self.d[order][i]);
            rms_scaled(&e, &scale)
        } else {
            f64::INFINITY
        };
        let err_higher = if order < MAX_ORDER {
            let e: [f64; N] = std::array::from_fn(|i| ec[order + 1] * self.d[order + 2][i]);
            rms_scaled(&e, &scale)
        } else {
            f64::INFINITY
        };
        // The admissible step factor at orders order-1, order, order+1.
        let factors = [
            err_lower.powf(-1.0 / order as f64),
            err.powf(-1.0 / (order as f64 + 1.0)),
            err_higher.powf(-1.0 / (order as f64 + 2.0)),
        ];
        let mut best = 1;
        for k in [0, 2] {
            if factors[k] > factors[best] {
                best = k;
            }
        }
        self.order = order + best - 1;
        let factor = (self.safety * factors[best]).min(MAX_FACTOR);
        self.h_proposed = self.h * factor;
    }

    fn reject(&mut self, err: f64) {
        let factor = if self.newton_failed {
            NEWTON_FAILURE_FACTOR
        } else {
            self.keep_lu = true;
            (self.safety * err.powf(-1.0 / (self.order as f64 + 1.0))).max(MIN_FACTOR)
        };
        self.h_proposed = self.h * factor;
    }
}
