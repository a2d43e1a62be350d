//! Runs of the model: one problem, or a batch in parallel (rayon).

use crate::error::{require_finite, require_positive, InvalidParameter};
use crate::model::{contact_determinant, Dynamics, Gait, Robot, State, Wind, N_LIMBS, STATE_DIM};
use crate::solver::{
    drive, Control, DenseStep, Method, SolverOptions, Stats, Termination, AUTO_STIFF_METHOD,
};
use crate::surface::Surface;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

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
}

/// A terminal event, located in time to [`EVENT_TIME_TOL`] on the method's continuous
/// extension. An event already true at `t = 0` does not count until it has become false.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The centre of mass comes within `radius` [m] (> 0) of `point` [m].
    Reach { point: [f64; 2], radius: f64 },
    /// The heading `xi` crosses `heading` [rad] (either way).
    Heading { heading: f64 },
    /// The time reaches `time` [s].
    Time { time: f64 },
}

/// How exactly an event's time is located [s].
pub const EVENT_TIME_TOL: f64 = 1e-12;

impl Event {
    /// The event function at `(t, z)`: the event happens where it changes sign (for
    /// [`Event::Reach`], where it falls to zero or below).
    fn value(&self, t: f64, z: &State) -> f64 {
        match self {
            Event::Reach { point, radius } => (z[0] - point[0]).hypot(z[1] - point[1]) - radius,
            Event::Heading { heading } => z[4] - heading,
            Event::Time { time } => t - time,
        }
    }

    /// The API's name of the kind of event.
    pub fn kind(&self) -> &'static str {
        match self {
            Event::Reach { .. } => "reach",
            Event::Heading { .. } => "heading",
            Event::Time { .. } => "time",
        }
    }

    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self, k: usize) -> Result<(), InvalidParameter> {
        match self {
            Event::Reach { point, radius } => {
                require_finite(&format!("events[{k}].point[0]"), point[0], "m")?;
                require_finite(&format!("events[{k}].point[1]"), point[1], "m")?;
                require_positive(&format!("events[{k}].radius"), *radius, "m")
            }
            Event::Heading { heading } => {
                require_finite(&format!("events[{k}].heading"), *heading, "rad")
            }
            Event::Time { time } => require_finite(&format!("events[{k}].time"), *time, "s"),
        }
    }
}

/// An event that happened: which (index into [`Problem::events`]), when [s] and the state.
#[derive(Clone, Debug, PartialEq)]
pub struct EventHit {
    pub index: usize,
    pub t: f64,
    pub state: State,
}

/// Watches the events over accepted steps.
struct EventWatch {
    events: Vec<Event>,
    /// Each event function's value at the last step end (NaN: not armed yet, it was already
    /// true at the start).
    last: Vec<f64>,
}

impl EventWatch {
    fn new(events: &[Event], t0: f64, z0: &State) -> Self {
        let last = events
            .iter()
            .map(|e| {
                let g = e.value(t0, z0);
                if matches!(e, Event::Reach { .. }) && g <= 0.0 {
                    f64::NAN
                } else {
                    g
                }
            })
            .collect();
        Self {
            events: events.to_vec(),
            last,
        }
    }

    /// The earliest event inside the step, located by bisection on the dense output.
    fn check(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Option<EventHit> {
        let (t_old, t_new, z_new) = (step.t_old(), step.t_new(), *step.y_new());
        let mut first: Option<EventHit> = None;
        for (index, event) in self.events.iter().enumerate() {
            let g_old = self.last[index];
            let g_new = event.value(t_new, &z_new);
            let happened = match event {
                Event::Reach { .. } => g_new <= 0.0 && g_old > 0.0,
                _ => !g_old.is_nan() && g_old != 0.0 && g_new * g_old.signum() <= 0.0,
            };
            // A reach event armed only once the robot is outside the circle.
            self.last[index] =
                if matches!(event, Event::Reach { .. }) && g_old.is_nan() && g_new <= 0.0 {
                    f64::NAN
                } else {
                    g_new
                };
            if !happened || first.as_ref().is_some_and(|f| f.t <= t_old) {
                continue;
            }
            let sign_old = g_old.signum();
            let (mut lo, mut hi) = (t_old, t_new);
            for _ in 0..200 {
                if hi - lo <= EVENT_TIME_TOL {
                    break;
                }
                let mid = 0.5 * (lo + hi);
                let g = event.value(mid, &step.interpolate(mid));
                let crossed = match event {
                    Event::Reach { .. } => g <= 0.0,
                    _ => g * sign_old <= 0.0,
                };
                if crossed {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let state = if hi == t_new {
                z_new
            } else {
                step.interpolate(hi)
            };
            if first.as_ref().is_none_or(|f| hi < f.t) {
                first = Some(EventHit {
                    index,
                    t: hi,
                    state,
                });
            }
        }
        first
    }
}

/// Periodic steady state: from the second cycle on, the gait's motion per cycle, seen in the
/// body frame at the cycle's start, repeats. A run with this setting ends with
/// [`Status::Success`] at the first cycle boundary `k / f` (`k >= min_cycles`) where the
/// per-cycle displacement (body frame) and heading change both differ from the previous
/// cycle's by at most the tolerances; the trajectory then says how many cycles it simulated,
/// and every later cycle repeats the last one.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct SteadyState {
    /// Largest change of the per-cycle displacement between consecutive cycles [m], > 0.
    pub distance_tol: f64,
    /// Largest change of the per-cycle heading change between consecutive cycles [rad], > 0.
    pub angle_tol: f64,
    /// Fewest cycles simulated before the run may end, >= 2.
    pub min_cycles: u32,
}

impl SteadyState {
    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("steady_state.distance_tol", self.distance_tol, "m")?;
        require_positive("steady_state.angle_tol", self.angle_tol, "rad")?;
        if self.min_cycles < 2 {
            return Err(InvalidParameter::new(
                "steady_state.min_cycles",
                self.min_cycles,
                "an integer >= 2 (two cycles to compare)",
            ));
        }
        Ok(())
    }
}

/// The steady-state test's memory: the last cycle boundary and the last cycle's motion.
struct SteadyTracker {
    settings: SteadyState,
    /// Start of the run [s]: cycles are counted from it.
    t0: f64,
    period: f64,
    /// Index of the next cycle boundary.
    next: u32,
    last_boundary: State,
    /// Body-frame displacement [m] and heading change [rad] of the last cycle.
    last_motion: Option<([f64; 2], f64)>,
}

impl SteadyTracker {
    /// Feeds the accepted step; the index of the cycle boundary where the motion repeats.
    fn update(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Option<u32> {
        loop {
            let t_k = self.t0 + self.next as f64 * self.period;
            if t_k > step.t_new() {
                return None;
            }
            let z = if t_k == step.t_new() {
                *step.y_new()
            } else {
                step.interpolate(t_k)
            };
            let prev = self.last_boundary;
            let (s, c) = prev[4].sin_cos();
            let (dx, dy) = (z[0] - prev[0], z[1] - prev[1]);
            let motion = ([c * dx + s * dy, -s * dx + c * dy], z[4] - prev[4]);
            let repeats = self.last_motion.is_some_and(|(d, turn)| {
                (d[0] - motion.0[0]).hypot(d[1] - motion.0[1]) <= self.settings.distance_tol
                    && (turn - motion.1).abs() <= self.settings.angle_tol
            });
            self.last_boundary = z;
            self.last_motion = Some(motion);
            let k = self.next;
            self.next += 1;
            if repeats && k >= self.settings.min_cycles {
                return Some(k);
            }
        }
    }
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
        }
    }

    /// Checks every input; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        self.robot.validate()?;
        self.gait.validate()?;
        if let Some(w) = &self.wind {
            w.validate()?;
        }
        if let Some(s) = &self.surface {
            s.validate()?;
        }
        for (i, &z) in self.state0.iter().enumerate() {
            require_finite(&format!("state0[{i}]"), z, "SI")?;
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

/// How a simulation ended. The integer codes are the Python `status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Reached `t_end` (0).
    Success = 0,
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
}

/// A simulated trajectory. Row `k` of every array belongs to time `t[k]`.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Output times [s], shape (n,).
    pub t: Vec<f64>,
    /// States `[x, y, vx, vy, xi, omega]`, shape (n, 6).
    pub state: Vec<State>,
    /// Normal forces `N_i` [N], shape (n, 3).
    pub normal_forces: Vec<[f64; N_LIMBS]>,
    /// Contact points `r_i` in the world frame [m], shape (n, 3, 2).
    pub contacts: Vec<[[f64; 2]; N_LIMBS]>,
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

/// Normal-force level below which a contact counts as lifted [N per N of weight].
const TIP_TOLERANCE: f64 = 1e-9;
/// Fewest normal-force checks per actuation cycle within long steps.
const CHECKS_PER_CYCLE: f64 = 64.0;
/// Most interior checks in one step, so that an absurd frequency cannot stall a step.
const MAX_CHECKS_PER_STEP: f64 = 4096.0;

struct Recorder<'a> {
    /// Shared with the integrator, so the check at a step's end reuses its limb frame.
    dynamics: &'a Dynamics<'a>,
    t_eval: Option<&'a [f64]>,
    next: usize,
    steady: Option<SteadyTracker>,
    events: Option<EventWatch>,
    traj: Trajectory,
}

impl Recorder<'_> {
    fn push(&mut self, t: f64, z: State) {
        let (_, normal, geometry) = self.dynamics.contact_forces(t, &z);
        let mut contacts = [[0.0; 2]; N_LIMBS];
        for i in 0..N_LIMBS {
            contacts[i] = [z[0] + geometry.offset[i][0], z[1] + geometry.offset[i][1]];
        }
        self.traj.t.push(t);
        self.traj.state.push(z);
        self.traj.normal_forces.push(normal);
        self.traj.contacts.push(contacts);
    }

    /// Records output points of the step; returns a stop status if the step ended badly.
    fn observe(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Control {
        let (t_old, t_new, z) = (step.t_old(), step.t_new(), *step.y_new());
        // The contact geometry moves with the gait: a long step is also checked inside, at
        // least every 1/CHECKS_PER_CYCLE of a cycle, so a brief lift-off is not stepped over.
        let interior = ((t_new - t_old) * self.dynamics.gait.frequency * CHECKS_PER_CYCLE)
            .ceil()
            .min(MAX_CHECKS_PER_STEP) as usize;
        let failure = (1..interior)
            .map(|j| t_old + (t_new - t_old) * j as f64 / interior as f64)
            .find_map(|t| self.check(t, &step.interpolate(t), t_old))
            .or_else(|| self.check(t_new, &z, t_old));
        if let Some((status, message)) = failure {
            self.traj.status = status;
            self.traj.message = message;
            return Control::Stop;
        }
        let hit = self.events.as_mut().and_then(|e| e.check(step));
        let until = hit.as_ref().map_or(t_new, |h| h.t);
        match self.t_eval {
            Some(te) => {
                while self.next < te.len() && te[self.next] <= until {
                    let t = te[self.next];
                    let y = if t == t_new { z } else { step.interpolate(t) };
                    self.push(t, y);
                    self.next += 1;
                }
            }
            None if hit.is_none() => self.push(t_new, z),
            None => {}
        }
        if let Some(hit) = hit {
            if self.traj.t.last() != Some(&hit.t) {
                self.push(hit.t, hit.state);
            }
            let kind = self
                .events
                .as_ref()
                .map_or("", |e| e.events[hit.index].kind());
            self.traj.message = format!("event {} ({kind}) at t = {:.9} s", hit.index, hit.t);
            self.traj.event = Some(hit);
            return Control::Stop;
        }
        if let Some(k) = self.steady.as_mut().and_then(|s| s.update(step)) {
            self.traj.steady_cycles = Some(k);
            self.traj.message = format!(
                "steady state after {k} cycles (t = {:.6} s): later cycles repeat the last one",
                self.steady
                    .as_ref()
                    .map_or(0.0, |s| s.t0 + k as f64 * s.period)
            );
            return Control::Stop;
        }
        Control::Continue
    }

    fn check(&self, t: f64, z: &State, t_old: f64) -> Option<(Status, String)> {
        if z.iter().any(|v| !v.is_finite()) {
            return Some((
                Status::NonFinite,
                format!("the state became non-finite between t = {t_old:.6} s and t = {t:.6} s"),
            ));
        }
        let geometry = self.dynamics.contacts(t, z);
        let det = contact_determinant(&geometry.offset);
        if det.abs() < 1e-12 {
            return Some((
                Status::SingularNormalForces,
                format!(
                    "the contacts became collinear (singular normal-force system) at t = {t:.6} s"
                ),
            ));
        }
        let normal = crate::model::normal_forces(self.dynamics.robot, &geometry.offset);
        let weight = self.dynamics.robot.mass * self.dynamics.robot.gravity;
        for (i, &n) in normal.iter().enumerate() {
            if n < -TIP_TOLERANCE * weight {
                return Some((
                    Status::Tipped,
                    format!(
                        "limb {} normal force became negative ({n:.4} N) between t = {t_old:.6} s and t = {t:.6} s: the robot would tip",
                        i + 1
                    ),
                ));
            }
        }
        None
    }
}

/// Simulates one problem with the integrator `options.method` picks. Inputs are validated
/// first.
pub fn simulate(
    problem: &Problem,
    options: &SolverOptions,
) -> Result<Trajectory, InvalidParameter> {
    problem.validate()?;
    options.validate()?;
    Ok(run(problem, options, None))
}

/// Simulates every problem in parallel. Every input is validated before any work starts; the
/// error carries the index of the first invalid problem. When `cancel` is raised (from another
/// thread), runs still going end with [`Status::Interrupted`] within a few hundred steps and
/// runs not started yet return at once with that status.
pub fn simulate_batch(
    problems: &[Problem],
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Trajectory>, (usize, InvalidParameter)> {
    options.validate().map_err(|e| (0, e))?;
    for (k, p) in problems.iter().enumerate() {
        p.validate().map_err(|e| (k, e))?;
    }
    Ok(problems
        .par_iter()
        .map(|p| run(p, options, cancel))
        .collect())
}

fn run(problem: &Problem, options: &SolverOptions, cancel: Option<&AtomicBool>) -> Trajectory {
    let dynamics = Dynamics::new(&problem.robot, &problem.gait, problem.wind.as_ref())
        .with_surface(problem.surface.as_ref());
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
        traj: Trajectory {
            t: Vec::new(),
            state: Vec::new(),
            normal_forces: Vec::new(),
            contacts: Vec::new(),
            stats: Stats::default(),
            status: Status::Success,
            message: String::new(),
            t_final: 0.0,
            steady_cycles: None,
            event: None,
        },
    };
    let t0 = problem.t0;
    if let Some(status) = rec.check(t0, &problem.state0, t0) {
        rec.traj.status = status.0;
        rec.traj.message = status.1;
        return rec.traj;
    }
    match rec.t_eval {
        Some(te) => {
            while rec.next < te.len() && te[rec.next] <= t0 {
                rec.push(t0, problem.state0);
                rec.next += 1;
            }
        }
        None => rec.push(t0, problem.state0),
    }
    if cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
        rec.traj.status = Status::Interrupted;
        rec.traj.message = "interrupted before it started".into();
        return rec.traj;
    }
    let stiff_from_start = options.method == Method::Auto && friction_is_stiff(problem);
    let chosen;
    let options = if stiff_from_start {
        chosen = SolverOptions {
            method: AUTO_STIFF_METHOD,
            ..options.clone()
        };
        &chosen
    } else {
        options
    };
    let outcome = drive(
        &dynamics,
        t0,
        problem.state0,
        problem.t_end,
        options,
        cancel,
        |s| rec.observe(s),
    );
    let mut traj = rec.traj;
    traj.stats = outcome.stats;
    traj.t_final = outcome.t;
    match outcome.termination {
        Termination::Finished => {
            traj.message = format!("reached t_end = {} s", problem.t_end);
        }
        Termination::Stopped { .. } => {}
        Termination::StepTooSmall { t, h } => {
            traj.status = Status::StepTooSmall;
            traj.message = format!("step size {h:.3e} s fell below min_step at t = {t:.6} s");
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
    if stiff_from_start {
        traj.message += &format!(
            " (auto: {} throughout, the friction law is stiff: mu g / eps > {AUTO_STIFF_RATE:e} f)",
            AUTO_STIFF_METHOD.name()
        );
    }
    if let Some(t) = outcome.switched_at {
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
    let mu = problem.robot.mu.iter().fold(0.0f64, |m, &v| m.max(v));
    mu * problem.robot.gravity / problem.robot.friction_eps
        > AUTO_STIFF_RATE * problem.gait.frequency
}

#[cfg(test)]
mod run_tests {
    use super::*;
    use crate::fixtures;

    fn tight() -> SolverOptions {
        SolverOptions {
            rtol: 1e-8,
            atol: 1e-10,
            ..Default::default()
        }
    }

    #[test]
    fn translation_gait_reference_steps() {
        let mut p = fixtures::translation(3);
        p.t_eval = Some(fixtures::cycle_times(3, 1.0));
        let traj = simulate(&p, &tight()).unwrap();
        assert_eq!(traj.status, Status::Success);
        let x: Vec<f64> = traj.state.iter().map(|z| z[0]).collect();
        assert!((x[1] - x[0] - 0.006234).abs() < 5e-6, "{x:?}");
        assert!((x[3] - x[2] - 0.014053).abs() < 5e-6, "{x:?}");
        assert!(traj
            .state
            .iter()
            .all(|z| z[1].abs() < 1e-9 && z[4].abs() < 1e-9));
    }

    #[test]
    fn rotation_gait_turns_clockwise() {
        let mut p = fixtures::rotation(2);
        p.t_eval = Some(fixtures::cycle_times(2, 1.0));
        let traj = simulate(&p, &tight()).unwrap();
        let turn = (traj.state[2][4] - traj.state[1][4]).to_degrees();
        assert!((turn + 45.20).abs() < 0.01, "{turn}");
    }

    #[test]
    fn batch_matches_serial_runs() {
        let problems: Vec<_> = (0..6)
            .map(|k| fixtures::omnidirectional(5.0 * k as f64, 1))
            .collect();
        let batch = simulate_batch(&problems, &SolverOptions::default(), None).unwrap();
        for (p, b) in problems.iter().zip(&batch) {
            let s = simulate(p, &SolverOptions::default()).unwrap();
            assert_eq!(s.state.last(), b.state.last());
        }
    }

    #[test]
    fn auto_shares_one_step_budget_between_its_methods() {
        // eps 1e-3: not stiff enough to start implicit, stiff enough for Hairer's test to fire.
        let mut p = fixtures::omnidirectional_eps(0.0, 1e-3, 3);
        p.t_eval = Some(fixtures::cycle_times(3, 1.0));
        let full = simulate(&p, &SolverOptions::default()).unwrap();
        assert!(full.message.contains("switched"), "{}", full.message);
        let budget = (full.stats.naccept + full.stats.nreject) / 2;
        let options = SolverOptions {
            max_steps: budget,
            ..Default::default()
        };
        let cut = simulate(&p, &options).unwrap();
        assert_eq!(cut.status, Status::MaxSteps, "{}", cut.message);
        assert!(
            cut.stats.naccept + cut.stats.nreject <= budget,
            "{:?}",
            cut.stats
        );
    }

    #[test]
    fn steady_state_ends_the_run_where_the_cycles_repeat() {
        let options = SolverOptions {
            method: crate::solver::Method::Bdf,
            rtol: 1e-9,
            atol: 1e-12,
            ..Default::default()
        };
        let mut full = fixtures::omnidirectional(10.0, 10);
        full.t_eval = Some(fixtures::cycle_times(10, 1.0));
        let mut short = full.clone();
        short.steady_state = Some(SteadyState {
            distance_tol: 1e-9,
            angle_tol: 1e-8,
            min_cycles: 2,
        });
        let (full, short) = (
            simulate(&full, &options).unwrap(),
            simulate(&short, &options).unwrap(),
        );
        let k = short.steady_cycles.expect("steady within 10 cycles") as usize;
        assert_eq!(short.status, Status::Success);
        assert!((2..10).contains(&k), "{k}");
        assert_eq!(short.t.len(), k + 1);
        assert!(short.stats.nfev < full.stats.nfev);
        // The cycles it skipped repeat its last one: the displacement per cycle in the body
        // frame of the full run stays within the tolerance (plus solver noise) of it.
        let motion = |z: &[State], j: usize| {
            let (s, c) = z[j - 1][4].sin_cos();
            let (dx, dy) = (z[j][0] - z[j - 1][0], z[j][1] - z[j - 1][1]);
            [c * dx + s * dy, -s * dx + c * dy, z[j][4] - z[j - 1][4]]
        };
        let last = motion(&short.state, k);
        for j in k..=10 {
            let m = motion(&full.state, j);
            assert!((m[0] - last[0]).hypot(m[1] - last[1]) < 1e-8, "cycle {j}");
            assert!((m[2] - last[2]).abs() < 1e-8, "cycle {j}");
        }
        let mut bad = fixtures::translation(2);
        bad.steady_state = Some(SteadyState {
            distance_tol: 1e-9,
            angle_tol: 1e-8,
            min_cycles: 1,
        });
        let e = simulate(&bad, &options).unwrap_err();
        assert_eq!(e.name, "steady_state.min_cycles");
    }

    #[test]
    fn auto_starts_implicit_when_the_friction_law_is_stiff() {
        let options = SolverOptions::default();
        let stiff = simulate(&fixtures::translation(1), &options).unwrap();
        assert!(
            stiff.message.contains("bdf throughout"),
            "{}",
            stiff.message
        );
        let soft = simulate(&fixtures::omnidirectional_eps(0.0, 0.2, 1), &options).unwrap();
        assert_eq!(soft.stats.njev, 0, "{}", soft.message);
    }

    #[test]
    fn terminal_events_stop_the_run_where_they_happen() {
        let options = SolverOptions {
            rtol: 1e-9,
            atol: 1e-12,
            ..Default::default()
        };
        // The translation gait moves along +x: it reaches x = 2 cm within 0.5 mm at some time
        // in the second cycle; the heading event never fires (no rotation); time 2.5 s ends it
        // otherwise.
        let mut p = fixtures::translation(5);
        p.t_eval = Some(fixtures::cycle_times(5, 1.0));
        p.events = vec![
            Event::Heading { heading: 0.5 },
            Event::Reach {
                point: [0.02, 0.0],
                radius: 5e-4,
            },
            Event::Time { time: 2.5 },
        ];
        let traj = simulate(&p, &options).unwrap();
        let hit = traj.event.clone().expect("an event");
        assert_eq!(hit.index, 1, "{}", traj.message);
        assert!((hit.state[0] - 0.0195).abs() < 1e-9, "{:?}", hit.state);
        assert!(hit.t > 1.0 && hit.t < 2.0, "{}", hit.t);
        assert_eq!(traj.t.last(), Some(&hit.t));
        assert!(traj.t.iter().all(|&t| t <= hit.t));
        // Located on the dense output: a tight run through that time agrees.
        let mut check = fixtures::translation(2);
        check.t_eval = Some(vec![hit.t]);
        let at = simulate(&check, &options).unwrap();
        assert!((at.state[0][0] - 0.0195).abs() < 1e-8);
        p.events = vec![Event::Time { time: 2.5 }];
        let timed = simulate(&p, &options).unwrap();
        assert!((timed.event.unwrap().t - 2.5).abs() <= EVENT_TIME_TOL * 2.0);
        // Already inside the circle at the start: not an event until it has left it (the body
        // swings back within the cycle).
        p.events = vec![Event::Reach {
            point: [0.0, 0.0],
            radius: 1e-3,
        }];
        let back = simulate(&p, &options).unwrap().event.expect("comes back");
        assert!(back.t > 0.05, "{}", back.t);
        p.events = vec![Event::Reach {
            point: [0.0, 0.0],
            radius: -1.0,
        }];
        assert_eq!(simulate(&p, &options).unwrap_err().name, "events[0].radius");
    }

    #[test]
    fn a_run_may_start_at_any_time_and_continues_where_another_stopped() {
        let options = SolverOptions {
            rtol: 1e-10,
            atol: 1e-13,
            ..Default::default()
        };
        let mut whole = fixtures::translation(3);
        whole.t_eval = Some(vec![0.0, 1.25, 3.0]);
        let whole = simulate(&whole, &options).unwrap();
        let mut first = fixtures::translation(3);
        first.t_end = 1.25;
        first.t_eval = Some(vec![1.25]);
        let first = simulate(&first, &options).unwrap();
        let mut rest = fixtures::translation(3);
        rest.t0 = 1.25;
        rest.state0 = first.state[0];
        rest.t_eval = Some(vec![1.25, 3.0]);
        let rest = simulate(&rest, &options).unwrap();
        assert_eq!(rest.t, vec![1.25, 3.0]);
        let gap =
            (rest.state[1][0] - whole.state[2][0]).hypot(rest.state[1][1] - whole.state[2][1]);
        assert!(gap < 1e-8, "{gap}");
        let mut bad = fixtures::translation(1);
        bad.t0 = 2.0;
        assert_eq!(simulate(&bad, &options).unwrap_err().name, "t_end");
    }

    #[test]
    fn an_absurd_frequency_ends_within_max_steps() {
        for method in crate::solver::Method::ALL {
            let mut p = fixtures::translation(1);
            p.gait.frequency = 1e300;
            let options = SolverOptions {
                method,
                max_steps: 1000,
                ..Default::default()
            };
            let traj = simulate(&p, &options).unwrap();
            assert!(traj.stats.attempts() <= 1000, "{method:?} {:?}", traj.stats);
        }
    }

    #[test]
    fn invalid_problem_is_rejected_with_its_index() {
        let mut problems = vec![fixtures::translation(1), fixtures::translation(1)];
        problems[1].t_end = -1.0;
        let (k, e) = simulate_batch(&problems, &SolverOptions::default(), None).unwrap_err();
        assert_eq!((k, e.name.as_str()), (1, "t_end"));
    }
}
