//! Adaptive integrators behind one driver loop.
//!
//! Everything the methods share lives here: the system traits, [`SolverOptions`], counters,
//! the mixed RMS error norm, Hairer's initial step, the guards on step count and step size, the
//! step-size controller of the one-step methods, cancellation, and [`drive`], the single
//! accept/reject loop. Each method is a [`Stepper`]: it attempts a step of a size the driver
//! gives it, reports the error norm of the candidate, and on acceptance exposes the step's
//! continuous extension and proposes the next size.
//!
//! - [`dopri`]: Dormand–Prince 5(4), the paper's `ode45`.
//! - [`rodas`]: Rodas5P, an L-stable Rosenbrock method with the exact Jacobian.
//! - [`bdf`]: variable-order (1..5) BDF/NDF in the manner of `ode15s`, with the Jacobian and
//!   its LU reused across steps.
//!
//! [`Method::Auto`] starts with Dormand–Prince and switches stepper inside the same loop (one
//! step budget, one set of counters) when Hairer's stiffness test fires.

pub mod bdf;
pub mod dopri;
pub mod rodas;

#[cfg(test)]
mod test_problems;

use crate::error::{require_positive, InvalidParameter};
use nalgebra::{Const, DimMin};
use std::sync::atomic::{AtomicBool, Ordering};

/// A first-order system `dy/dt = f(t, y)` of dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// The right-hand side `f(t, y)`.
    fn rhs(&self, t: f64, y: &[f64; N]) -> [f64; N];

    /// The largest error scale of each component [its units]: a component on which the
    /// right-hand side turns sharply over a known width (a slip speed against the friction
    /// law's `eps`) is measured against at most this, whatever `atol + rtol |y|` allows.
    /// Default: no bound (infinity).
    fn error_scale_bound(&self) -> [f64; N] {
        [f64::INFINITY; N]
    }
}

/// A system that also provides its exact Jacobian (the implicit methods need it).
pub trait JacobianSystem<const N: usize>: OdeSystem<N> {
    /// `(f(t, y), df/dy, df/dt)`; the Jacobian is row-major, `[i][k] = d f_i / d y_k`.
    fn jacobian(&self, t: f64, y: &[f64; N]) -> ([f64; N], [[f64; N]; N], [f64; N]);

    /// The number `k` of parameters whose sensitivities `s_p = dy/dp` are integrated with
    /// the state (by [`bdf`] only). Default 0.
    fn parameter_count(&self) -> usize {
        0
    }

    /// The terms of the variational equation `s_p' = J s_p + df/dp` at `(t, y)`: `df/dp`
    /// into `dfdp` (shape (k, N)), and `J = df/dy` returned. Called only when
    /// [`JacobianSystem::parameter_count`] is not zero.
    fn sensitivity_terms(&self, t: f64, y: &[f64; N], dfdp: &mut [[f64; N]]) -> [[f64; N]; N] {
        let _ = (t, y, dfdp);
        unreachable!("a system without parameters has no sensitivity terms")
    }

    /// Whether the sensitivities enter the local error test (CVODES' `errconS`). Default false.
    fn sensitivity_error_control(&self) -> bool {
        false
    }
}

/// Which integrator a run uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Dormand–Prince 5(4) (MATLAB's `ode45`, the paper's solver): explicit, so limited by
    /// stability to steps of order `eps` times a friction time while a foot sticks.
    Rk45,
    /// Rodas5P ([`rodas`]): L-stable, exact Jacobian, one LU per step; order 5.
    Rodas5P,
    /// Variable-order BDF/NDF ([`bdf`]): orders 1..5, Newton with a reused Jacobian and LU.
    Bdf,
    /// Starts with Dormand–Prince and switches, for the rest of the run, to [`AUTO_STIFF_METHOD`]
    /// once Hairer's stiffness test ([`StiffnessTest`]) finds the explicit steps held at the
    /// stability boundary; non-stiff runs stay explicit. A caller that knows its problem is
    /// stiff from the start ([`crate::simulate`] does, from the friction law) runs
    /// [`AUTO_STIFF_METHOD`] throughout instead. The default.
    #[default]
    Auto,
}

/// The stiff method [`Method::Auto`] switches to (the fastest on the robot's model; see the
/// README's timing table).
pub const AUTO_STIFF_METHOD: Method = Method::Bdf;

impl Method {
    /// The name used by the Python API and the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk45 => "rk45",
            Method::Rodas5P => "rodas5p",
            Method::Bdf => "bdf",
            Method::Auto => "auto",
        }
    }

    /// Every method, in the order the API lists them.
    pub const ALL: [Method; 4] = [Method::Auto, Method::Rk45, Method::Rodas5P, Method::Bdf];

    /// Parses a [`Method::name`] (case-insensitive).
    pub fn from_name(name: &str) -> Result<Self, InvalidParameter> {
        let lower = name.to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|m| m.name() == lower)
            .ok_or_else(|| {
                InvalidParameter::new(
                    "method",
                    format!("{name:?}"),
                    "one of \"auto\", \"rk45\", \"rodas5p\", \"bdf\"",
                )
            })
    }
}

/// Integrator settings. Units follow the state's units; times are seconds.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct SolverOptions {
    /// Integrator. Default [`Method::Auto`].
    pub method: Method,
    /// Relative tolerance [-], `0 < rtol < 1`. Default 1e-6.
    pub rtol: f64,
    /// Absolute tolerance [state units], `> 0`. Default 1e-9.
    pub atol: f64,
    /// First step [s]; `None` chooses it automatically (Hairer's algorithm). Default `None`.
    pub first_step: Option<f64>,
    /// Largest step [s], `> 0` (may be infinite). Default infinity.
    pub max_step: f64,
    /// Smallest step [s] before the run ends with `StepTooSmall`; `None` is
    /// [`DEFAULT_MIN_STEP`] (a caller may choose smaller, as [`crate::simulate`] does for a
    /// friction law whose time scale is shorter). Default `None`.
    pub min_step: Option<f64>,
    /// Most step attempts (accepted + rejected) of the whole run, whatever the method, before
    /// it ends with `MaxSteps`. Default 20,000,000.
    pub max_steps: u64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            method: Method::Auto,
            rtol: 1e-6,
            atol: 1e-9,
            first_step: None,
            max_step: f64::INFINITY,
            min_step: None,
            max_steps: 20_000_000,
        }
    }
}

/// The smallest step [s] when [`SolverOptions::min_step`] is `None`.
pub const DEFAULT_MIN_STEP: f64 = 1e-12;

impl SolverOptions {
    /// [`SolverOptions::min_step`], or [`DEFAULT_MIN_STEP`] when it is `None` [s].
    pub fn min_step_or_default(&self) -> f64 {
        self.min_step.unwrap_or(DEFAULT_MIN_STEP)
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("rtol", self.rtol, "-")?;
        if self.rtol >= 1.0 {
            return Err(InvalidParameter::new("rtol", self.rtol, "0 < rtol < 1 [-]"));
        }
        require_positive("atol", self.atol, "state units")?;
        if let Some(h) = self.first_step {
            require_positive("first_step", h, "s")?;
        }
        if !(self.max_step > 0.0) {
            return Err(InvalidParameter::new(
                "max_step",
                self.max_step,
                "a number > 0 [s] (may be inf)",
            ));
        }
        if let Some(h) = self.min_step {
            require_positive("min_step", h, "s")?;
        }
        if self.max_steps == 0 {
            return Err(InvalidParameter::new("max_steps", 0, "an integer >= 1"));
        }
        Ok(())
    }
}

/// Work counters of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations (those inside Jacobian evaluations not counted).
    pub nfev: u64,
    /// Jacobian evaluations (implicit methods only).
    pub njev: u64,
    /// LU decompositions (implicit methods only).
    pub nlu: u64,
    /// Accepted steps.
    pub naccept: u64,
    /// Evaluations of the sensitivity terms (a Jacobian and `df/dp` each), one per accepted
    /// step and per start when sensitivities are asked for.
    pub nsens: u64,
    /// Rejected steps (error too large, or Newton did not converge).
    pub nreject: u64,
}

impl Stats {
    /// Accepted plus rejected steps.
    pub fn attempts(&self) -> u64 {
        self.naccept + self.nreject
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Termination {
    /// Reached `t_end`.
    Finished,
    /// The observer asked to stop after the step ending at `t` [s].
    Stopped { t: f64 },
    /// The step size `h` [s] fell below `min_step` (or below the resolution of `t`) at `t` [s].
    StepTooSmall { t: f64, h: f64 },
    /// `max_steps` attempts were used up at `t` [s].
    MaxSteps { t: f64, steps: u64 },
    /// The cancellation flag was raised (Ctrl-C); the run stopped at `t` [s].
    Interrupted { t: f64 },
}

/// One accepted step with its continuous extension.
pub trait DenseStep<const N: usize> {
    /// Start of the step [s].
    fn t_old(&self) -> f64;
    /// End of the step [s].
    fn t_new(&self) -> f64;
    /// State at the end of the step.
    fn y_new(&self) -> &[f64; N];
    /// State at `t` in `[t_old, t_new]` from the method's continuous extension.
    fn interpolate(&self, t: f64) -> [f64; N];
    /// The sensitivities `dy/dp` at `t` in `[t_old, t_new]` into `out` (shape (k, N), `k` the
    /// system's [`JacobianSystem::parameter_count`]) from the continuous extension of the
    /// variational equation's solution. Default: nothing (no sensitivities).
    fn interpolate_sensitivities(&self, t: f64, out: &mut [[f64; N]]) {
        let _ = (t, out);
    }
}

/// What the observer wants after an accepted step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// Result of [`drive`] apart from what the observer collected.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome<const N: usize> {
    pub termination: Termination,
    pub stats: Stats,
    /// Time [s] and state at the last accepted step.
    pub t: f64,
    pub y: [f64; N],
    /// Where [`Method::Auto`] switched to its stiff method [s], if it did.
    pub switched_at: Option<f64>,
}

/// The error scale of each component: `min(atol + rtol |y_i|, bound_i)`, the bound from
/// [`OdeSystem::error_scale_bound`] (infinite for most components, so the usual mixed scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance<const N: usize> {
    pub rtol: f64,
    pub atol: f64,
    pub bound: [f64; N],
}

impl<const N: usize> Tolerance<N> {
    /// The tolerances of `options` with the bounds of `system`.
    pub fn new<S: OdeSystem<N>>(options: &SolverOptions, system: &S) -> Self {
        Self {
            rtol: options.rtol,
            atol: options.atol,
            bound: system.error_scale_bound(),
        }
    }

    /// The scale of component `i` at magnitude `y_abs` [its units].
    #[inline]
    pub fn scale(&self, i: usize, y_abs: f64) -> f64 {
        (self.atol + self.rtol * y_abs).min(self.bound[i])
    }

    /// The scale of every component of `y`.
    #[inline]
    pub fn scales(&self, y: &[f64; N]) -> [f64; N] {
        std::array::from_fn(|i| self.scale(i, y[i].abs()))
    }
}

/// The mixed RMS error norm `sqrt(mean((err_i / scale_i(max(|y0_i|, |y1_i|)))^2))` every
/// method's step-size control uses ([`Tolerance::scale`]).
#[inline]
pub fn error_norm<const N: usize>(
    err: &[f64; N],
    y0: &[f64; N],
    y1: &[f64; N],
    tol: &Tolerance<N>,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let scale = tol.scale(i, y0[i].abs().max(y1[i].abs()));
        let r = err[i] / scale;
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// The first step [s], at most `span` [s]: `options.first_step` if given, else Hairer's
/// automatic choice for a method whose error estimate has order `order` (one right-hand side).
#[allow(clippy::too_many_arguments)]
pub fn initial_step<const N: usize, S: OdeSystem<N>>(
    system: &S,
    t0: f64,
    y0: &[f64; N],
    f0: &[f64; N],
    span: f64,
    order: u32,
    options: &SolverOptions,
    stats: &mut Stats,
) -> f64 {
    if let Some(h) = options.first_step {
        return h.min(span);
    }
    let tol = Tolerance::new(options, system);
    let scale = |i: usize| tol.scale(i, y0[i].abs());
    let rms =
        |v: &dyn Fn(usize) -> f64| ((0..N).map(|i| v(i) * v(i)).sum::<f64>() / N as f64).sqrt();
    let d0 = rms(&|i| y0[i] / scale(i));
    let d1 = rms(&|i| f0[i] / scale(i));
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(span).min(options.max_step);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y0[i] + h0 * f0[i];
    }
    let f1 = system.rhs(t0 + h0, &y1);
    stats.nfev += 1;
    let d2 = rms(&|i| (f1[i] - f0[i]) / scale(i)) / h0;
    let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (order as f64 + 1.0))
    };
    let h = (100.0 * h0).min(h1).min(span).min(options.max_step);
    // NaN (a non-finite start) becomes the smallest allowed step, so the guards report it.
    if h.is_nan() {
        options.min_step_or_default()
    } else {
        h
    }
}

/// LU factorisation with partial pivoting of a small dense matrix held on the stack; for the
/// 6x6 Newton matrices of [`bdf`] it is several times faster than a general routine.
#[derive(Clone, Debug)]
pub struct SmallLu<const N: usize> {
    /// Unit lower factor below the diagonal, upper factor on and above it (rows permuted).
    lu: [[f64; N]; N],
    /// `1 / U[i][i]`.
    inv_diag: [f64; N],
    /// Row `i` of the factors is row `perm[i]` of the matrix.
    perm: [usize; N],
}

impl<const N: usize> SmallLu<N> {
    /// Factorises `a`; `None` when a pivot is zero or not finite.
    pub fn new(mut a: [[f64; N]; N]) -> Option<Self> {
        let mut perm: [usize; N] = std::array::from_fn(|i| i);
        let mut inv_diag = [0.0; N];
        for k in 0..N {
            let mut p = k;
            for i in k + 1..N {
                if a[i][k].abs() > a[p][k].abs() {
                    p = i;
                }
            }
            if !(a[p][k].abs() > 0.0 && a[p][k].is_finite()) {
                return None;
            }
            a.swap(k, p);
            perm.swap(k, p);
            inv_diag[k] = 1.0 / a[k][k];
            for i in k + 1..N {
                let l = a[i][k] * inv_diag[k];
                a[i][k] = l;
                for j in k + 1..N {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        Some(Self {
            lu: a,
            inv_diag,
            perm,
        })
    }

    /// The solution `x` of `A x = b`.
    #[inline]
    pub fn solve(&self, b: &[f64; N]) -> [f64; N] {
        let mut x: [f64; N] = std::array::from_fn(|i| b[self.perm[i]]);
        for i in 0..N {
            for j in 0..i {
                x[i] -= self.lu[i][j] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                x[i] -= self.lu[i][j] * x[j];
            }
            x[i] *= self.inv_diag[i];
        }
        x
    }
}

/// Step-size control of the one-step methods: `h_new = h * clamp(safety * err^-1/(q+1) ...)`,
/// with Hairer's PI stabilisation (Dormand–Prince) or Gustafsson's predictive controller
/// (Rodas5P), and the same rejection rule for both.
#[derive(Clone, Copy, Debug)]
pub struct StepSizeController {
    /// Safety factor [-].
    pub safety: f64,
    /// Smallest and largest factor per step [-].
    pub min_factor: f64,
    pub max_factor: f64,
    /// `1 / (q + 1)` for an error estimate of order `q`.
    pub exponent: f64,
    pub kind: ControllerKind,
    last_rejected: bool,
    /// Error norm and step of the previous accepted step (PI / predictive memory).
    err_prev: f64,
    h_prev: Option<f64>,
}

/// Which memory the controller uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControllerKind {
    /// Hairer's PI controller of `dopri5` with this `beta`.
    Pi { beta: f64 },
    /// Gustafsson's predictive controller of Hairer's `rodas`.
    Predictive,
}

impl StepSizeController {
    pub fn new(
        safety: f64,
        min_factor: f64,
        max_factor: f64,
        order: u32,
        kind: ControllerKind,
    ) -> Self {
        Self {
            safety,
            min_factor,
            max_factor,
            exponent: 1.0 / (order as f64 + 1.0),
            kind,
            last_rejected: false,
            err_prev: match kind {
                ControllerKind::Pi { .. } => 1e-4,
                ControllerKind::Predictive => 1e-2,
            },
            h_prev: None,
        }
    }

    /// The next step [s] after accepting step `h` [s] with error norm `err`.
    pub fn accept(&mut self, h: f64, err: f64) -> f64 {
        let factor = match self.kind {
            ControllerKind::Pi { beta } => {
                let err_c = err.max(1e-10);
                let f = self.safety
                    * err_c.powf(-(self.exponent - 0.75 * beta))
                    * self.err_prev.powf(beta);
                self.err_prev = err.max(1e-4);
                f.clamp(self.min_factor, self.max_factor)
            }
            ControllerKind::Predictive => {
                let clamp = |f: f64| f.clamp(self.min_factor, self.max_factor);
                let mut f = clamp(self.safety / err.powf(self.exponent));
                if let Some(h_prev) = self.h_prev {
                    let gus = self.safety * (h / h_prev)
                        / (err * err / self.err_prev).powf(self.exponent);
                    f = f.min(clamp(gus));
                }
                self.h_prev = Some(h);
                self.err_prev = err.max(1e-2);
                f
            }
        };
        let factor = if self.last_rejected {
            factor.min(1.0)
        } else {
            factor
        };
        self.last_rejected = false;
        h * factor
    }

    /// The next step [s] after rejecting step `h` [s] with error norm `err` (infinite when the
    /// attempt failed outright).
    pub fn reject(&mut self, h: f64, err: f64) -> f64 {
        self.last_rejected = true;
        let factor = if err.is_finite() {
            (self.safety * err.powf(-self.exponent)).max(self.min_factor)
        } else {
            self.min_factor
        };
        h * factor
    }
}

/// One integration method as the driver sees it. The stepper holds the current point `(t, y)`
/// and whatever history the method keeps.
pub trait Stepper<const N: usize> {
    /// Current time [s] and state.
    fn t(&self) -> f64;
    fn y(&self) -> &[f64; N];
    /// The step size [s] the method proposes next.
    fn proposed_step(&self) -> f64;
    /// Computes the candidate of a step of size `h` [s] ending at `t_new` (exactly `t_end` on
    /// the last step) and returns its error norm (<= 1 accepts; infinite when the attempt
    /// failed, e.g. a singular matrix or a Newton iteration that did not converge).
    fn attempt<S: JacobianSystem<N>>(
        &mut self,
        system: &S,
        h: f64,
        t_new: f64,
        stats: &mut Stats,
    ) -> f64;
    /// The candidate of the last attempt as an accepted step, with its continuous extension.
    fn candidate(&self) -> &dyn DenseStep<N>;
    /// Moves to the candidate; updates the proposed step.
    fn accept<S: JacobianSystem<N>>(&mut self, system: &S, err: f64, stats: &mut Stats);
    /// Discards the candidate; updates the proposed step.
    fn reject(&mut self, err: f64);
    /// Hairer's stiffness estimate `h |lambda|` of the candidate, for explicit methods.
    fn stiffness(&self) -> Option<f64> {
        None
    }
}

/// Hairer's stiffness detection of `dopri5`: stiff once [`StiffnessTest::STIFF_STEPS`] accepted
/// steps had `h |lambda| >` [`StiffnessTest::STABILITY_BOUNDARY`] without
/// [`StiffnessTest::RESET_STEPS`] consecutive non-stiff steps in between.
#[derive(Clone, Copy, Debug, Default)]
pub struct StiffnessTest {
    stiff_steps: u32,
    non_stiff_steps: u32,
}

impl StiffnessTest {
    /// `h |lambda|` above which a Dormand–Prince step is at its stability boundary (~3.3).
    pub const STABILITY_BOUNDARY: f64 = 3.25;
    /// Steps at the boundary that make the problem stiff.
    pub const STIFF_STEPS: u32 = 15;
    /// Consecutive steps inside the boundary that reset the count.
    pub const RESET_STEPS: u32 = 6;

    /// Feeds the stiffness estimate of one accepted step; true when the problem is judged stiff.
    pub fn update(&mut self, h_lambda: f64) -> bool {
        if h_lambda > Self::STABILITY_BOUNDARY {
            self.non_stiff_steps = 0;
            self.stiff_steps += 1;
        } else {
            self.non_stiff_steps += 1;
            if self.non_stiff_steps == Self::RESET_STEPS {
                self.stiff_steps = 0;
            }
        }
        self.stiff_steps >= Self::STIFF_STEPS
    }
}

/// The stepper of one method, so that [`Method::Auto`] can change method inside one loop.
enum Active<const N: usize>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    Dopri(dopri::Dopri<N>),
    Rodas(rodas::Rodas<N>),
    Bdf(Box<bdf::Bdf<N>>),
}

macro_rules! each {
    ($self:expr, $s:ident => $e:expr) => {
        match $self {
            Active::Dopri($s) => $e,
            Active::Rodas($s) => $e,
            Active::Bdf($s) => $e,
        }
    };
}

impl<const N: usize> Active<N>
where
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    fn start<S: JacobianSystem<N>>(
        method: Method,
        system: &S,
        t0: f64,
        y0: [f64; N],
        t_end: f64,
        options: &SolverOptions,
        stats: &mut Stats,
    ) -> Self {
        match method {
            Method::Rk45 | Method::Auto => {
                Active::Dopri(dopri::Dopri::new(system, t0, y0, t_end, options, stats))
            }
            Method::Rodas5P => {
                Active::Rodas(rodas::Rodas::new(system, t0, y0, t_end, options, stats))
            }
            Method::Bdf => Active::Bdf(Box::new(bdf::Bdf::new(
                system, t0, y0, t_end, options, stats,
            ))),
        }
    }
}

/// Attempts between two looks at the cancellation flag (a relaxed atomic load: ~free).
const CANCEL_POLL_ATTEMPTS: u64 = 256;

/// Integrates `system` from `(t0, y0)` to `t_end > t0` with `options.method`.
///
/// `observer` sees every accepted step (with its continuous extension) and may stop the run.
/// `cancel`, when raised by another thread, ends the run with [`Termination::Interrupted`]
/// within [`CANCEL_POLL_ATTEMPTS`] attempts. `options` must already be valid
/// ([`SolverOptions::validate`]). The run makes at most `options.max_steps` attempts in all.
pub fn drive<const N: usize, S, F>(
    system: &S,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
    observer: F,
) -> Outcome<N>
where
    S: JacobianSystem<N>,
    F: FnMut(&dyn DenseStep<N>) -> Control,
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    drive_with(system, t0, (y0, &[]), t_end, options, cancel, observer)
}

/// [`drive`] from the initial sensitivities `start.1` (shape (k, N), `k` the system's
/// [`JacobianSystem::parameter_count`]; empty: zero) as well as the initial state. With
/// sensitivities the method must be [`Method::Bdf`] (panics otherwise; the callers refuse
/// other methods with a named error).
pub fn drive_with<const N: usize, S, F>(
    system: &S,
    t0: f64,
    start: ([f64; N], &[[f64; N]]),
    t_end: f64,
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
    mut observer: F,
) -> Outcome<N>
where
    S: JacobianSystem<N>,
    F: FnMut(&dyn DenseStep<N>) -> Control,
    Const<N>: DimMin<Const<N>, Output = Const<N>>,
{
    let (y0, s0) = start;
    let mut stats = Stats::default();
    let mut stepper = if system.parameter_count() > 0 {
        assert_eq!(
            options.method,
            Method::Bdf,
            "sensitivities are integrated by the BDF only"
        );
        Active::Bdf(Box::new(bdf::Bdf::with_sensitivities(
            system, t0, y0, s0, t_end, options, &mut stats,
        )))
    } else {
        Active::start(options.method, system, t0, y0, t_end, options, &mut stats)
    };
    let mut stiffness = (options.method == Method::Auto).then(StiffnessTest::default);
    let mut switched_at = None;
    let mut attempts: u64 = 0;
    let min_step = options.min_step_or_default();
    let end = |termination, stepper: &Active<N>, stats, switched_at| Outcome {
        termination,
        stats,
        t: each!(stepper, s => s.t()),
        y: *each!(stepper, s => s.y()),
        switched_at,
    };
    loop {
        let t = each!(&stepper, s => s.t());
        let h = each!(&stepper, s => s.proposed_step());
        if t >= t_end {
            return end(Termination::Finished, &stepper, stats, switched_at);
        }
        if attempts >= options.max_steps {
            let termination = Termination::MaxSteps { t, steps: attempts };
            return end(termination, &stepper, stats, switched_at);
        }
        if !(h >= min_step.max(16.0 * f64::EPSILON * t.abs())) {
            let termination = Termination::StepTooSmall { t, h };
            return end(termination, &stepper, stats, switched_at);
        }
        if attempts % CANCEL_POLL_ATTEMPTS == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return end(Termination::Interrupted { t }, &stepper, stats, switched_at);
        }
        let h = h.min(options.max_step);
        // Stretch or shrink the last step to land on t_end exactly.
        let (h, t_new) = if t + h * 1.0001 >= t_end {
            (t_end - t, t_end)
        } else {
            (h, t + h)
        };
        attempts += 1;
        let err = each!(&mut stepper, s => s.attempt(system, h, t_new, &mut stats));
        if err <= 1.0 {
            stats.naccept += 1;
            let control = observer(each!(&stepper, s => s.candidate()));
            let stiff_now = match (&mut stiffness, &stepper) {
                (Some(test), Active::Dopri(s)) => test.update(s.stiffness().unwrap_or(0.0)),
                _ => false,
            };
            each!(&mut stepper, s => s.accept(system, err, &mut stats));
            if control == Control::Stop {
                let t = each!(&stepper, s => s.t());
                return end(Termination::Stopped { t }, &stepper, stats, switched_at);
            }
            if stiff_now {
                let t = each!(&stepper, s => s.t());
                let y = *each!(&stepper, s => s.y());
                stiffness = None;
                switched_at = Some(t);
                if t < t_end {
                    stepper =
                        Active::start(AUTO_STIFF_METHOD, system, t, y, t_end, options, &mut stats);
                }
            }
        } else {
            stats.nreject += 1;
            each!(&mut stepper, s => s.reject(err));
        }
    }
}

#[cfg(test)]
mod tests;
