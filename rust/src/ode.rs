//! Adaptive Dormand–Prince 5(4) integrator (the method of MATLAB's `ode45` and SciPy's `RK45`).
//!
//! FSAL, embedded 4th-order error estimate measured in the mixed RMS norm
//! `sqrt(mean((err_i / (atol + rtol max(|y0_i|, |y1_i|)))^2))`, Hairer's PI step-size
//! controller, Hairer's automatic initial step, guards on the step count and the step size, and
//! the method's 4th-order continuous extension (Hairer's `dopri5` dense output) so output times
//! cost no extra steps.

use crate::error::{require_positive, InvalidParameter};

/// A first-order system `dy/dt = f(t, y)` of dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// The right-hand side `f(t, y)`.
    fn rhs(&self, t: f64, y: &[f64; N]) -> [f64; N];
}

/// Which integrator [`crate::simulate`] uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Dormand–Prince 5(4) (MATLAB's `ode45`, the paper's solver): explicit, so limited by
    /// stability to steps of order `eps` times a friction time while a foot sticks.
    Rk45,
    /// Rodas5P ([`crate::rosenbrock`]): L-stable, exact Jacobian; its step follows accuracy.
    Rodas5P,
    /// Starts with Dormand–Prince and switches to Rodas5P for the rest of the run once Hairer's
    /// stiffness test (the one of `dopri5`, [`StiffnessTest`]) finds the explicit steps held
    /// at the stability boundary; non-stiff runs stay explicit. The default.
    #[default]
    Auto,
}

impl Method {
    /// The name used by the Python API and the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk45 => "rk45",
            Method::Rodas5P => "rodas5p",
            Method::Auto => "auto",
        }
    }

    /// Parses `"rk45"`, `"rodas5p"` or `"auto"` (case-insensitive).
    pub fn from_name(name: &str) -> Result<Self, InvalidParameter> {
        match name.to_ascii_lowercase().as_str() {
            "rk45" => Ok(Method::Rk45),
            "rodas5p" => Ok(Method::Rodas5P),
            "auto" => Ok(Method::Auto),
            _ => Err(InvalidParameter::new(
                "method",
                format!("{name:?}"),
                "one of \"auto\", \"rk45\", \"rodas5p\"",
            )),
        }
    }
}

/// Integrator settings. Units follow the state's units; times are seconds.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct SolverOptions {
    /// Integrator used by [`crate::simulate`]. Default [`Method::Auto`].
    pub method: Method,
    /// Relative tolerance [-]. Default 1e-6.
    pub rtol: f64,
    /// Absolute tolerance [state units]. Default 1e-9.
    pub atol: f64,
    /// First step [s]; `None` chooses it automatically (Hairer's algorithm). Default `None`.
    pub first_step: Option<f64>,
    /// Largest step [s]. Default infinity.
    pub max_step: f64,
    /// Smallest step [s] before the run ends with `StepTooSmall`. Default 1e-12.
    pub min_step: f64,
    /// Most step attempts (accepted + rejected) before the run ends with `MaxSteps`.
    /// Default 20,000,000.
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
            min_step: 1e-12,
            max_steps: 20_000_000,
        }
    }
}

impl SolverOptions {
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
        require_positive("min_step", self.min_step, "s")?;
        if self.max_steps == 0 {
            return Err(InvalidParameter::new("max_steps", 0, "an integer >= 1"));
        }
        Ok(())
    }
}

/// Work counters of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub nfev: u64,
    /// Jacobian evaluations (implicit methods only).
    pub njev: u64,
    /// LU decompositions (implicit methods only).
    pub nlu: u64,
    /// Accepted steps.
    pub naccept: u64,
    /// Rejected steps.
    pub nreject: u64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Termination {
    /// Reached `t_end`.
    Finished,
    /// The observer asked to stop after the step ending at `t` [s].
    Stopped { t: f64 },
    /// The step size fell below `min_step` (or below the resolution of `t`) at `t` [s].
    StepTooSmall { t: f64, h: f64 },
    /// `max_steps` attempts were used up at `t` [s].
    MaxSteps { t: f64, steps: u64 },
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
}

/// What the observer wants after an accepted step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Stop,
}

/// Result of [`integrate`] apart from what the observer collected.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome<const N: usize> {
    pub termination: Termination,
    pub stats: Stats,
    /// Time [s] and state at the last accepted step.
    pub t: f64,
    pub y: [f64; N],
}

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

/// The mixed RMS error norm used by the step-size control.
#[inline]
pub fn error_norm<const N: usize>(
    err: &[f64; N],
    y0: &[f64; N],
    y1: &[f64; N],
    rtol: f64,
    atol: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let scale = atol + rtol * y0[i].abs().max(y1[i].abs());
        let r = err[i] / scale;
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// Hairer's initial step for a method whose error estimate has order `order`.
pub fn initial_step<const N: usize, S: OdeSystem<N>>(
    system: &S,
    t0: f64,
    y0: &[f64; N],
    f0: &[f64; N],
    direction_span: f64,
    order: u32,
    options: &SolverOptions,
    stats: &mut Stats,
) -> f64 {
    let scale = |i: usize| options.atol + options.rtol * y0[i].abs();
    let rms =
        |v: &dyn Fn(usize) -> f64| ((0..N).map(|i| v(i) * v(i)).sum::<f64>() / N as f64).sqrt();
    let d0 = rms(&|i| y0[i] / scale(i));
    let d1 = rms(&|i| f0[i] / scale(i));
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(direction_span).min(options.max_step);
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
    (100.0 * h0)
        .min(h1)
        .min(direction_span)
        .min(options.max_step)
}

/// The guards every adaptive loop runs before an attempt: the end reached, the step budget used
/// up, the step too small. Otherwise the step to try [s] (clipped to `max_step`, and stretched
/// or shrunk to land on `t_end`) and whether it is the last.
pub(crate) fn next_attempt(
    t: f64,
    h: f64,
    t_end: f64,
    attempts: u64,
    options: &SolverOptions,
) -> Result<(f64, bool), Termination> {
    if t >= t_end {
        return Err(Termination::Finished);
    }
    if attempts >= options.max_steps {
        return Err(Termination::MaxSteps { t, steps: attempts });
    }
    if h < options.min_step.max(16.0 * f64::EPSILON * t.abs()) {
        return Err(Termination::StepTooSmall { t, h });
    }
    let h = h.min(options.max_step);
    if t + h * 1.0001 >= t_end {
        Ok((t_end - t, true))
    } else {
        Ok((h, false))
    }
}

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

/// Hairer's stiffness detection of `dopri5`: stiff once 15 accepted steps had
/// `h |lambda| > 3.25` without 6 consecutive non-stiff steps in between.
#[derive(Clone, Copy, Debug, Default)]
pub struct StiffnessTest {
    stiff_steps: u32,
    non_stiff_steps: u32,
}

impl StiffnessTest {
    /// Feeds one accepted step; returns true when the problem is judged stiff.
    pub fn update<const N: usize>(&mut self, step: &DopriStep<N>) -> bool {
        if step.stiffness() > 3.25 {
            self.non_stiff_steps = 0;
            self.stiff_steps += 1;
        } else {
            self.non_stiff_steps += 1;
            if self.non_stiff_steps == 6 {
                self.stiff_steps = 0;
            }
        }
        self.stiff_steps >= 15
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

/// Integrates `system` from `(t0, y0)` to `t_end > t0` with Dormand–Prince 5(4).
///
/// `observer` sees every accepted step (with dense output) and may stop the run.
/// `options` must already be valid ([`SolverOptions::validate`]).
pub fn integrate<const N: usize, S, F>(
    system: &S,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    options: &SolverOptions,
    mut observer: F,
) -> Outcome<N>
where
    S: OdeSystem<N>,
    F: FnMut(&DopriStep<N>) -> Control,
{
    let mut stats = Stats::default();
    let mut t = t0;
    let mut y = y0;
    let mut f = system.rhs(t, &y);
    stats.nfev += 1;
    let mut h = match options.first_step {
        Some(h) => h.min(t_end - t0),
        None => initial_step(system, t0, &y, &f, t_end - t0, 4, options, &mut stats),
    };
    let mut err_old: f64 = 1e-4;
    let mut last_rejected = false;
    let mut attempts: u64 = 0;

    loop {
        let last;
        (h, last) = match next_attempt(t, h, t_end, attempts, options) {
            Ok(attempt) => attempt,
            Err(termination) => {
                return Outcome {
                    termination,
                    stats,
                    t,
                    y,
                }
            }
        };
        attempts += 1;

        let k1 = f;
        let k2 = system.rhs(t + C2 * h, &combine(&y, h, &[(A21, &k1)]));
        let k3 = system.rhs(t + C3 * h, &combine(&y, h, &[(A31, &k1), (A32, &k2)]));
        let k4 = system.rhs(
            t + C4 * h,
            &combine(&y, h, &[(A41, &k1), (A42, &k2), (A43, &k3)]),
        );
        let k5 = system.rhs(
            t + C5 * h,
            &combine(&y, h, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]),
        );
        let k6 = system.rhs(
            t + h,
            &combine(
                &y,
                h,
                &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
            ),
        );
        let y_new = combine(
            &y,
            h,
            &[(A71, &k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)],
        );
        let t_new = if last { t_end } else { t + h };
        let k7 = system.rhs(t_new, &y_new);
        stats.nfev += 6;

        let mut err = [0.0; N];
        for i in 0..N {
            err[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        let err_norm = error_norm(&err, &y, &y_new, options.rtol, options.atol);

        if err_norm <= 1.0 {
            stats.naccept += 1;
            let step = DopriStep {
                t_old: t,
                h,
                y_old: y,
                y_new,
                k: [k1, k2, k3, k4, k5, k6, k7],
            };
            let control = observer(&step);
            t = t_new;
            y = y_new;
            f = k7;
            if control == Control::Stop {
                return Outcome {
                    termination: Termination::Stopped { t },
                    stats,
                    t,
                    y,
                };
            }
            let err_c = err_norm.max(1e-10);
            let mut factor = SAFETY * err_c.powf(-(0.2 - 0.75 * PI_BETA)) * err_old.powf(PI_BETA);
            factor = factor.clamp(MIN_FACTOR, MAX_FACTOR);
            if last_rejected {
                factor = factor.min(1.0);
            }
            err_old = err_norm.max(1e-4);
            last_rejected = false;
            h *= factor;
        } else {
            stats.nreject += 1;
            last_rejected = true;
            let factor = if err_norm.is_finite() {
                (SAFETY * err_norm.powf(-0.2)).max(MIN_FACTOR)
            } else {
                MIN_FACTOR
            };
            h *= factor;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Oscillator;
    impl OdeSystem<2> for Oscillator {
        fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
            [y[1], -y[0]]
        }
    }

    /// y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2).
    struct Rational;
    impl OdeSystem<1> for Rational {
        fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
            [-2.0 * t * y[0] * y[0]]
        }
    }

    fn opts(rtol: f64, atol: f64) -> SolverOptions {
        SolverOptions {
            rtol,
            atol,
            ..Default::default()
        }
    }

    #[test]
    fn harmonic_oscillator_matches_cos_sin_and_dense_output() {
        let mut worst: f64 = 0.0;
        let out = integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            20.0,
            &opts(1e-10, 1e-12),
            |s| {
                for j in 0..10 {
                    let t = s.t_old() + (s.t_new() - s.t_old()) * j as f64 / 10.0;
                    let y = s.interpolate(t);
                    worst = worst
                        .max((y[0] - t.cos()).abs())
                        .max((y[1] + t.sin()).abs());
                }
                Control::Continue
            },
        );
        assert_eq!(out.termination, Termination::Finished);
        assert_eq!(out.t, 20.0);
        assert!((out.y[0] - 20f64.cos()).abs() < 1e-8, "{:?}", out.y);
        assert!(worst < 1e-8, "dense output error {worst}");
    }

    #[test]
    fn global_error_shrinks_like_fifth_order() {
        // Fixed steps via tight max_step and loose tolerance: error ratio for h and h/2 ~ 32.
        let run = |h: f64| {
            let o = SolverOptions {
                rtol: 0.5,
                atol: 1.0,
                first_step: Some(h),
                max_step: h,
                ..Default::default()
            };
            let out = integrate(&Rational, 0.0, [1.0], 2.0, &o, |_| Control::Continue);
            (out.y[0] - 0.2).abs()
        };
        let ratio = run(0.1) / run(0.05);
        assert!(ratio > 20.0 && ratio < 50.0, "ratio {ratio}");
    }

    #[test]
    fn tolerance_controls_error() {
        for &tol in &[1e-4, 1e-7, 1e-10] {
            let out = integrate(&Rational, 0.0, [1.0], 3.0, &opts(tol, tol), |_| {
                Control::Continue
            });
            let err = (out.y[0] - 0.1).abs();
            assert!(err < 50.0 * tol, "tol {tol} err {err}");
        }
    }

    #[test]
    fn fsal_counts_six_evaluations_per_step() {
        let out = integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            5.0,
            &opts(1e-8, 1e-10),
            |_| Control::Continue,
        );
        let s = out.stats;
        // 1 initial + 1 for the initial-step guess + 6 per attempt.
        assert_eq!(s.nfev, 2 + 6 * (s.naccept + s.nreject));
    }

    #[test]
    fn max_steps_and_observer_stop_end_the_run() {
        let o = SolverOptions {
            max_steps: 3,
            ..opts(1e-10, 1e-12)
        };
        let out = integrate(&Oscillator, 0.0, [1.0, 0.0], 100.0, &o, |_| {
            Control::Continue
        });
        assert!(matches!(
            out.termination,
            Termination::MaxSteps { steps: 3, .. }
        ));
        let out = integrate(
            &Oscillator,
            0.0,
            [1.0, 0.0],
            100.0,
            &opts(1e-6, 1e-9),
            |s| {
                if s.t_new() > 1.0 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
        );
        assert!(matches!(out.termination, Termination::Stopped { t } if t > 1.0 && t < 3.0));
    }

    #[test]
    fn stiffness_test_fires_on_stiff_and_not_on_smooth_problems() {
        /// y' = lambda (y - cos t) - sin t: y = cos t, stiff for large |lambda|.
        struct Stiff(f64);
        impl OdeSystem<1> for Stiff {
            fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
                [self.0 * (y[0] - t.cos()) - t.sin()]
            }
        }
        let detect = |system: &dyn Fn(f64, &[f64; 1]) -> [f64; 1]| {
            struct Wrap<'a>(&'a dyn Fn(f64, &[f64; 1]) -> [f64; 1]);
            impl OdeSystem<1> for Wrap<'_> {
                fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
                    (self.0)(t, y)
                }
            }
            let mut test = StiffnessTest::default();
            let mut fired = false;
            integrate(&Wrap(system), 0.0, [1.0], 20.0, &opts(1e-6, 1e-9), |s| {
                fired |= test.update(s);
                Control::Continue
            });
            fired
        };
        assert!(detect(&|t, y| Stiff(-1e4).rhs(t, y)));
        assert!(!detect(&|t, y| Stiff(-0.1).rhs(t, y)));
        assert!(!detect(&|t, y| Rational.rhs(t, y)));
    }

    #[test]
    fn method_names_round_trip_and_bad_names_are_rejected() {
        for m in [Method::Rk45, Method::Rodas5P, Method::Auto] {
            assert_eq!(Method::from_name(m.name()), Ok(m));
        }
        let e = Method::from_name("lsoda").unwrap_err();
        assert_eq!(e.name, "method");
        assert!(e.allowed.contains("rodas5p"));
    }

    #[test]
    fn step_too_small_is_reported() {
        struct Blowup;
        impl OdeSystem<1> for Blowup {
            fn rhs(&self, _t: f64, y: &[f64; 1]) -> [f64; 1] {
                [y[0] * y[0]]
            }
        }
        // y = 1 / (1 - t) blows up at t = 1.
        let out = integrate(&Blowup, 0.0, [1.0], 2.0, &opts(1e-8, 1e-8), |_| {
            Control::Continue
        });
        match out.termination {
            Termination::StepTooSmall { t, .. } | Termination::MaxSteps { t, .. } => {
                assert!((t - 1.0).abs() < 1e-3)
            }
            other => panic!("unexpected {other:?}"),
        }
    }
}
