//! Runs of the model: one problem, or a batch in parallel (rayon).
//!
//! `events` holds the terminal events and the steady-state test, `record` what watches a run's
//! accepted steps (contact checks, the output-row budget, the energy bound, the recorder).

use crate::dynamics::Dynamics;
use crate::error::{require_finite, InvalidParameter};
use crate::params::{Gait, LimbRows, Robot, State, MIN_LIMBS, STATE_DIM};
use crate::sensitivity::{Sensitivities, PARAMETER_NAMES};
use crate::solver::{
    drive_with, Method, SolverOptions, Stats, StiffnessTest, Termination, Tolerance,
    AUTO_STIFF_METHOD, DEFAULT_MIN_STEP,
};
use crate::surface::Surface;
use crate::wind::Wind;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

mod events;
#[cfg(test)]
mod n_limb_tests;
mod record;
#[cfg(test)]
mod sensitivity_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod three_limb_reference;

pub use events::{Event, EventHit, SteadyState, EVENT_TIME_TOL};
use events::{EventWatch, SteadyTracker};
use record::{EnergyBound, Recorder, RowBudget};

/// One simulation: robot, gait, optional wind, initial state, end time and output times.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Problem {
    pub robot: Robot,
    pub gait: Gait,
    pub wind: Option<Wind>,
    /// Initial state `[x, y, vx, vy, xi, omega]` at `t0`. Default zeros.
    pub state0: State,
    /// Start time [s], finite; the gait's phase is that of `t0` (`phi(t0)`). Default 0.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub t0: f64,
    /// End time [s], > `t0`.
    pub t_end: f64,
    /// Output times [s], non-decreasing, within `[t0, t_end]`; `None` outputs every accepted step.
    pub t_eval: Option<Vec<f64>>,
    /// End the run early once its motion per actuation cycle repeats. Default `None`.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub steady_state: Option<SteadyState>,
    /// Terminal events: the run ends at the first time one of them happens. Default none.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub events: Vec<Event>,
    /// Friction by position; when set, `robot.mu` is not used. Default `None`.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub surface: Option<Surface>,
    /// A constant force on the body in the world frame [N], shape (2,) (a tether, a fan, a
    /// slope). Default (0, 0).
    #[cfg_attr(feature = "python", pyo3(default))]
    pub external_force: [f64; 2],
    /// The parameters whose forward sensitivities the run carries (none: a plain run, whose
    /// results do not depend on this field). Default none.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub sensitivities: Sensitivities,
}

impl Problem {
    /// A problem from rest at the origin with outputs at every step.
    pub fn new(robot: Robot, gait: Gait, t_end: f64) -> Self {
        Self {
            robot,
            gait,
            wind: None,
            state0: [0.0; STATE_DIM],
            t0: 0.0,
            t_end,
            t_eval: None,
            steady_state: None,
            events: Vec::new(),
            surface: None,
            external_force: [0.0, 0.0],
            sensitivities: Sensitivities::default(),
        }
    }

    /// Checks that `options` can carry this problem's sensitivities: only the BDF integrates
    /// them (`auto` runs the BDF throughout when sensitivities are asked for).
    pub fn check_method(&self, options: &SolverOptions) -> Result<(), InvalidParameter> {
        if self.sensitivities.parameters.is_empty()
            || matches!(options.method, Method::Bdf | Method::Auto)
        {
            return Ok(());
        }
        Err(InvalidParameter::new(
            "method",
            format!("{:?}", options.method.name()),
            "\"bdf\" or \"auto\" when sensitivities are asked for (the BDF integrates them with the state)",
        ))
    }

    /// Checks every input; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        self.robot.validate()?;
        self.gait.validate()?;
        let n = self.robot.n_limbs();
        if self.gait.n_limbs() != n {
            return Err(InvalidParameter::new(
                "amplitudes_deg",
                format!("{} values", self.gait.n_limbs()),
                format!("one per limb of the robot ({n})"),
            ));
        }
        if let Some(s) = &self.surface {
            if !(s.material.is_empty() || s.material.len() == n) {
                return Err(InvalidParameter::new(
                    "surface.material",
                    format!("{} values", s.material.len()),
                    format!("one per limb of the robot ({n}), or none"),
                ));
            }
        }
        if let Some(w) = &self.wind {
            w.validate()?;
        }
        if let Some(s) = &self.surface {
            s.validate()?;
        }
        for (i, &z) in self.state0.iter().enumerate() {
            require_finite(&format!("state0[{i}]"), z, "SI")?;
        }
        require_finite("external_force[0]", self.external_force[0], "N")?;
        require_finite("external_force[1]", self.external_force[1], "N")?;
        let parameters = &self.sensitivities.parameters;
        for (k, p) in parameters.iter().enumerate() {
            let invalid = |allowed: String| {
                InvalidParameter::new("sensitivities", format!("{:?}", p.name()), allowed)
            };
            if p.limb().is_some_and(|i| i >= n) {
                return Err(invalid(format!(
                    "{PARAMETER_NAMES}; this robot's limbs are 0..={}",
                    n - 1
                )));
            }
            if parameters[..k].contains(p) {
                return Err(invalid("each parameter once".into()));
            }
            if p.is_mu() && self.surface.is_some() {
                return Err(invalid(
                    "a parameter other than mu, mu_<i>: with a surface, friction comes from the surface, not from the robot's mu".into(),
                ));
            }
        }
        require_finite("t0", self.t0, "s")?;
        require_finite("t_end", self.t_end, "s")?;
        if !(self.t_end > self.t0) {
            return Err(InvalidParameter::new(
                "t_end",
                self.t_end,
                format!("a finite time > t0 = {} [s]", self.t0),
            ));
        }
        if let Some(steady) = &self.steady_state {
            steady.validate()?;
        }
        for (k, event) in self.events.iter().enumerate() {
            event.validate(k)?;
        }
        if let Some(te) = &self.t_eval {
            for (k, &t) in te.iter().enumerate() {
                if !(t.is_finite() && (self.t0..=self.t_end).contains(&t)) {
                    return Err(InvalidParameter::new(
                        format!("t_eval[{k}]"),
                        t,
                        format!(
                            "a time within [t0, t_end] = [{}, {}] [s]",
                            self.t0, self.t_end
                        ),
                    ));
                }
                if k > 0 && t < te[k - 1] {
                    return Err(InvalidParameter::new(
                        format!("t_eval[{k}]"),
                        format!("{t} after {}", te[k - 1]),
                        "non-decreasing times [s]",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// How a simulation ended. The integer codes are the Python `status`, numbered as SciPy's
/// `solve_ivp` numbers its own: 0 and 1 are successes, negative codes failures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Reached `t_end`, or its steady state ended it early (0).
    Success = 0,
    /// A terminal event ended the run (1).
    Event = 1,
    /// The step size fell below `min_step` (-1).
    StepTooSmall = -1,
    /// `max_steps` were used up (-2).
    MaxSteps = -2,
    /// A normal force became negative: the robot would tip (-3).
    Tipped = -3,
    /// The contacts became collinear: the normal-force system is singular (-4).
    SingularNormalForces = -4,
    /// The state became NaN or infinite (-5).
    NonFinite = -5,
    /// Cancelled from outside (Ctrl-C) (-6).
    Interrupted = -6,
    /// Over one step the body gained more kinetic energy than its limbs and the wind can
    /// supply: the integrator did not resolve the friction law (-7).
    EnergyGain = -7,
    /// The rows output at every step (`t_eval` `None`) outgrew [`OUTPUT_ROW_BUDGET`] or could
    /// not be allocated (-8).
    OutputTooLarge = -8,
}

impl Status {
    /// Whether the run is a success (0 or 1, as `solve_ivp`'s `success` is `status >= 0`).
    pub fn is_success(self) -> bool {
        self as i32 >= 0
    }
}

/// Most rows (output times) that the runs of one call ([`simulate`], [`simulate_batch`]) may
/// output at every step (`t_eval` `None`) between them: 3,125,000 rows of the 22 floats of a
/// row are 550 MB. A run that would pass it stops with [`Status::OutputTooLarge`].
pub const OUTPUT_ROW_BUDGET: usize = 3_125_000;

/// A simulated trajectory. Row `k` of every array belongs to time `t[k]`.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Output times [s], shape (n,).
    pub t: Vec<f64>,
    /// States `[x, y, vx, vy, xi, omega]`, shape (n, 6).
    pub state: Vec<State>,
    /// Normal forces `N_i` [N], shape (n, N) for a robot of `N` limbs (zero on a lifted foot).
    pub normal_forces: LimbRows<f64>,
    /// Contact points `r_i` in the world frame [m], shape (n, N, 2).
    pub contacts: LimbRows<[f64; 2]>,
    /// Limb angles `phi_i` of the gait (harmonics and offsets included) [rad], shape (n, N).
    pub limb_angles: LimbRows<f64>,
    /// Limb rates `dphi_i/dt` [rad/s], shape (n, N).
    pub limb_rates: LimbRows<f64>,
    /// Sensitivities `dz/dp` of the state to the problem's parameters
    /// ([`Problem::sensitivities`]) [state units per parameter unit], flat in the order of
    /// shape (n, 6, k) (`[row][state][parameter]`); empty without parameters. At an event or a
    /// steady-state end they are those at that time (the end time's own dependence on the
    /// parameters is not included).
    pub sensitivities: Vec<f64>,
    /// Work counters.
    pub stats: Stats,
    pub status: Status,
    /// A sentence on how the run ended.
    pub message: String,
    /// Time the integration reached [s] (`t_end` on success, unless a steady state ended it).
    pub t_final: f64,
    /// Cycles simulated when [`Problem::steady_state`] ended the run early, else `None`.
    pub steady_cycles: Option<u32>,
    /// The terminal event that ended the run, if one did (its state is also the last row).
    pub event: Option<EventHit>,
}

/// Simulates one problem with the integrator `options.method` picks. Inputs are validated
/// first.
pub fn simulate(
    problem: &Problem,
    options: &SolverOptions,
) -> Result<Trajectory, InvalidParameter> {
    problem.validate()?;
    options.validate()?;
    problem.check_method(options)?;
    Ok(run(problem, options, None, &AtomicUsize::new(0)))
}

/// Simulates every problem in parallel. Every input is validated before any work starts; the
/// error carries the index of the first invalid problem. When `cancel` is raised (from another
/// thread), runs still going end with [`Status::Interrupted`] within a few hundred steps and
/// runs not started yet return at once with that status. The runs output at every step
/// (`t_eval` `None`) share one [`OUTPUT_ROW_BUDGET`].
pub fn simulate_batch(
    problems: &[Problem],
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Trajectory>, (usize, InvalidParameter)> {
    options.validate().map_err(|e| (0, e))?;
    for (k, p) in problems.iter().enumerate() {
        p.validate().map_err(|e| (k, e))?;
        p.check_method(options).map_err(|e| (k, e))?;
    }
    let rows = AtomicUsize::new(0);
    Ok(problems
        .par_iter()
        .map(|p| run(p, options, cancel, &rows))
        .collect())
}

/// The largest friction coefficient contact `limb` can meet [-].
fn max_mu(problem: &Problem, limb: usize) -> f64 {
    match &problem.surface {
        Some(surface) => surface.max_coefficient(limb),
        None => problem.robot.mu[limb],
    }
}

/// Decay rate of a sticking contact's slip under the friction law, `max mu g / eps` [1/s].
fn friction_rate(problem: &Problem) -> f64 {
    let mu = (0..problem.robot.n_limbs()).fold(0.0f64, |m, i| m.max(max_mu(problem, i)));
    mu * problem.robot.gravity / problem.robot.friction_eps
}

/// The smallest step [s] when the options leave it open: [`DEFAULT_MIN_STEP`], or a thousandth
/// of the friction law's time scale `eps / (mu g)` if that is shorter. Across a stick-slip
/// transition Newton's iteration (and Rodas5P's linearisation) hold only over slip speeds of
/// about `eps`, which the predictor meets only on steps of about that time scale; at eps 1e-12
/// m/s it is 1.2e-13 s, and steps of 1e-13 s were measured to be too long.
const FRICTION_MIN_STEP_FRACTION: f64 = 1e-3;

/// An empty vector with room for `n` rows when that much memory is there (output times are
/// bounded before the run; a row that does not fit later stops it with `OutputTooLarge`).
fn with_room<T>(n: usize) -> Vec<T> {
    let mut v = Vec::new();
    let _ = v.try_reserve_exact(n);
    v
}

/// Rows of `n_limbs` values with room for `rows` if the allocator grants it.
fn limb_rows_with_room<T: Copy>(n_limbs: usize, rows: usize) -> LimbRows<T> {
    let mut v = LimbRows::new(n_limbs);
    v.reserve_if_possible(rows);
    v
}

/// The work counters of two stretches of one run together.
fn add_stats(a: Stats, b: Stats) -> Stats {
    Stats {
        nfev: a.nfev + b.nfev,
        njev: a.njev + b.njev,
        nlu: a.nlu + b.nlu,
        naccept: a.naccept + b.naccept,
        nsens: a.nsens + b.nsens,
        nreject: a.nreject + b.nreject,
    }
}

fn run(
    problem: &Problem,
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
    rows: &AtomicUsize,
) -> Trajectory {
    let dynamics = Dynamics::new(&problem.robot, &problem.gait, problem.wind.as_ref())
        .with_surface(problem.surface.as_ref())
        .with_external_force(problem.external_force)
        .with_sensitivities(&problem.sensitivities);
    let k = problem.sensitivities.parameters.len();
    // Only the BDF carries sensitivities: `auto` runs it throughout then.
    let stiff_from_start = options.method == Method::Auto && (k > 0 || friction_is_stiff(problem));
    let rate = friction_rate(problem);
    let options = SolverOptions {
        method: if stiff_from_start {
            AUTO_STIFF_METHOD
        } else {
            options.method
        },
        min_step: Some(
            options
                .min_step
                .unwrap_or_else(|| DEFAULT_MIN_STEP.min(FRICTION_MIN_STEP_FRACTION / rate)),
        ),
        ..options.clone()
    };
    let capacity = problem.t_eval.as_ref().map_or(0, Vec::len);
    let n_limbs = problem.robot.n_limbs();
    let mut rec = Recorder {
        dynamics: &dynamics,
        t_eval: problem.t_eval.as_deref(),
        next: 0,
        events: (!problem.events.is_empty())
            .then(|| EventWatch::new(&problem.events, problem.t0, &problem.state0)),
        steady: problem.steady_state.clone().map(|settings| SteadyTracker {
            settings,
            t0: problem.t0,
            period: 1.0 / problem.gait.frequency,
            next: 1,
            last_boundary: problem.state0,
            last_motion: None,
        }),
        energy: EnergyBound::new(problem, Tolerance::new(&options, &dynamics)),
        rows: problem.t_eval.is_none().then_some(RowBudget {
            used: rows,
            claimed: 0,
        }),
        feet: (problem.robot.n_limbs() > MIN_LIMBS)
            .then(|| dynamics.support_at(problem.t0, &problem.state0).on_ground),
        restart: None,
        sensitivities: vec![[0.0; STATE_DIM]; k],
        switches: 0,
        traj: Trajectory {
            t: with_room(capacity),
            state: with_room(capacity),
            normal_forces: limb_rows_with_room(n_limbs, capacity),
            contacts: limb_rows_with_room(n_limbs, capacity),
            limb_angles: limb_rows_with_room(n_limbs, capacity),
            limb_rates: limb_rows_with_room(n_limbs, capacity),
            sensitivities: with_room(capacity * STATE_DIM * k),
            stats: Stats::default(),
            status: Status::Success,
            message: String::new(),
            t_final: problem.t0,
            steady_cycles: None,
            event: None,
        },
    };
    let t0 = problem.t0;
    if let Some(status) = rec.check(t0, &problem.state0, t0) {
        rec.fail(status.0, status.1);
        return rec.traj;
    }
    match rec.t_eval {
        Some(te) => {
            while rec.next < te.len() && te[rec.next] <= t0 {
                if !rec.push(t0, problem.state0) {
                    return rec.traj;
                }
                rec.next += 1;
            }
        }
        None => {
            if !rec.push(t0, problem.state0) {
                return rec.traj;
            }
        }
    }
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        rec.fail(Status::Interrupted, "interrupted before it started".into());
        return rec.traj;
    }
    // An explicit method's step is held near the stability limit of the sticking mode: refuse
    // at once a run that would need more steps than allowed, rather than after taking them.
    if options.method == Method::Rk45 {
        let steps = (problem.t_end - t0) * rate / StiffnessTest::STABILITY_BOUNDARY;
        if steps > options.max_steps as f64 {
            let h = StiffnessTest::STABILITY_BOUNDARY / rate;
            rec.fail(
                Status::MaxSteps,
                format!(
                    "not started: rk45 is explicit, and with friction_eps = {:e} m/s its steps are held near {h:.1e} s while a foot sticks, about {steps:.2e} steps for this run, more than max_steps = {}; use method \"bdf\" (or \"auto\")",
                    problem.robot.friction_eps, options.max_steps
                ),
            );
            return rec.traj;
        }
    }
    // One drive per stretch between located switches of the feet, sharing one step budget.
    // A restart tries first the step that was cut (the step size control knew the scale).
    let (mut start, mut stats, mut switched_at) = ((t0, problem.state0), Stats::default(), None);
    let mut first_step = options.first_step;
    let mut start_sensitivities = Vec::new();
    let outcome = loop {
        let stretch = SolverOptions {
            method: if switched_at.is_some() {
                AUTO_STIFF_METHOD
            } else {
                options.method
            },
            max_steps: options.max_steps.saturating_sub(stats.attempts()),
            first_step,
            ..options.clone()
        };
        let outcome = drive_with(
            &dynamics,
            start.0,
            (start.1, &start_sensitivities),
            problem.t_end,
            &stretch,
            cancel,
            |s| rec.observe(s),
        );
        stats = add_stats(stats, outcome.stats);
        switched_at = switched_at.or(outcome.switched_at);
        match rec.restart.take() {
            Some((t, z, step)) if matches!(outcome.termination, Termination::Stopped { .. }) => {
                start = (t, z);
                first_step = Some(step);
                // The state is continuous at a switch, and so is the right-hand side (the
                // lifting foot's force passes through zero): the sensitivities carry over
                // unchanged.
                start_sensitivities.clone_from(&rec.sensitivities);
            }
            _ => break outcome,
        }
    };
    let mut traj = rec.traj;
    traj.stats = stats;
    traj.t_final = outcome.t;
    match outcome.termination {
        Termination::Finished => {
            traj.message = format!("reached t_end = {} s", problem.t_end);
        }
        Termination::Stopped { .. } => {}
        Termination::StepTooSmall { t, h } => {
            traj.status = Status::StepTooSmall;
            let min_step = options.min_step_or_default();
            let resolution = 16.0 * f64::EPSILON * t.abs();
            traj.message = if h < min_step {
                format!(
                    "step size {h:.3e} s fell below min_step = {min_step:.3e} s at t = {t:.6} s"
                )
            } else {
                format!("step size {h:.3e} s fell below what t = {t:.6} s resolves ({resolution:.3e} s)")
            };
            // The friction law's time scale, when it is what the steps could not follow.
            let scale = 1.0 / rate;
            if FRICTION_MIN_STEP_FRACTION * scale < min_step.max(resolution) {
                traj.message += &format!(
                    ": friction_eps = {:e} m/s makes the friction law's time scale eps / (mu g) = {scale:.1e} s shorter than the steps this run can take: use a larger friction_eps (or a smaller min_step)",
                    problem.robot.friction_eps
                );
            }
        }
        Termination::MaxSteps { t, steps } => {
            traj.status = Status::MaxSteps;
            traj.message = format!("max_steps = {steps} step attempts used up at t = {t:.6} s");
        }
        Termination::Interrupted { t } => {
            traj.status = Status::Interrupted;
            traj.message = format!("interrupted at t = {t:.6} s");
        }
    }
    if stiff_from_start && friction_is_stiff(problem) {
        traj.message += &format!(
            " (auto: {} throughout, the friction law is stiff: mu g / eps > {AUTO_STIFF_RATE:e} f)",
            AUTO_STIFF_METHOD.name()
        );
    } else if stiff_from_start {
        traj.message += &format!(
            " (auto: {} throughout, which integrates the sensitivities)",
            AUTO_STIFF_METHOD.name()
        );
    }
    if rec.switches > 0 {
        traj.message += &format!(
            " ({} lift-off and touch-down switches located)",
            rec.switches
        );
    }
    if let Some(t) = switched_at {
        traj.message += &format!(
            " (auto: stiff, switched from rk45 to {} at t = {t:.6} s)",
            AUTO_STIFF_METHOD.name()
        );
    }
    traj
}

/// Rate of the friction law's sticking mode per actuation frequency above which
/// [`Method::Auto`] starts with its implicit method: `mu g / eps` [1/s] is the decay rate of a
/// slip near zero, and an explicit method needs about that many steps per second.
const AUTO_STIFF_RATE: f64 = 1e4;

/// Whether an explicit method would be held at its stability limit through most of the run.
/// Hairer's test finds it too, but only after the explicit steps were taken, and at small `eps`
/// each of them is tiny.
fn friction_is_stiff(problem: &Problem) -> bool {
    friction_rate(problem) > AUTO_STIFF_RATE * problem.gait.frequency
}
