//! Runs of the model: one problem, or a batch in parallel (rayon).

use crate::dynamics::{world_contacts, Dynamics};
use crate::error::{require_finite, require_positive, InvalidParameter};
use crate::kinematics::{contact_determinant, normal_forces};
use crate::params::{Gait, Robot, State, N_LIMBS, STATE_DIM};
use crate::solver::{
    drive, Control, DenseStep, Method, SolverOptions, Stats, StiffnessTest, Termination, Tolerance,
    AUTO_STIFF_METHOD, DEFAULT_MIN_STEP,
};
use crate::surface::Surface;
use crate::wind::Wind;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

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
    /// Normal forces `N_i` [N], shape (n, 3).
    pub normal_forces: Vec<[f64; N_LIMBS]>,
    /// Contact points `r_i` in the world frame [m], shape (n, 3, 2).
    pub contacts: Vec<[[f64; 2]; N_LIMBS]>,
    /// Limb angles `phi_i` of the gait (harmonics and offsets included) [rad], shape (n, 3).
    pub limb_angles: Vec<[f64; N_LIMBS]>,
    /// Limb rates `dphi_i/dt` [rad/s], shape (n, 3).
    pub limb_rates: Vec<[f64; N_LIMBS]>,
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

/// Rows a run claims from the shared [`OUTPUT_ROW_BUDGET`] at a time (so that runs in parallel
/// rarely touch the shared counter); what a run leaves unused goes back when it ends.
const ROW_BLOCK: usize = 1024;

/// The every-step rows of one call's runs, counted against [`OUTPUT_ROW_BUDGET`].
struct RowBudget<'a> {
    used: &'a AtomicUsize,
    /// Rows claimed from `used` and not output yet.
    claimed: usize,
}

impl RowBudget<'_> {
    /// Takes one row; false when the call's runs have output the budget between them.
    fn take(&mut self) -> bool {
        if self.claimed == 0 {
            let claim = |used: usize| ROW_BLOCK.min(OUTPUT_ROW_BUDGET.saturating_sub(used));
            let got = self
                .used
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |used| {
                    (claim(used) > 0).then(|| used + claim(used))
                });
            match got {
                Ok(before) => self.claimed = claim(before),
                Err(_) => return false,
            }
        }
        self.claimed -= 1;
        true
    }
}

impl Drop for RowBudget<'_> {
    fn drop(&mut self) {
        self.used.fetch_sub(self.claimed, Ordering::Relaxed);
    }
}

/// What friction and wind can do to the body's kinetic energy `E = M |v|^2 / 2 + J omega^2 / 2`.
/// Friction opposes each contact's slip `v_i = p_i + w_i` (`p_i` the body's velocity at the
/// contact, `w_i` the limb's own motion), so its power into `E`, `F_i . p_i = F_i . v_i - F_i .
/// w_i`, is at most `mu_i N_i |w_i|` (`F_i . v_i <= 0`); summed with `sum N_i = M g`, at most
/// `M g l max_i(mu_i max|dphi_i/dt|)`. The wind's power `k |u| u . v` (`u = v_wind - v`) is at
/// most `4/27 k |v_wind|^3`. A step that gains more is not a solution of the model.
struct EnergyBound {
    mass: f64,
    inertia: f64,
    /// Bound on the limbs' power [W].
    limb_power: f64,
    /// `1/2 rho C_d A` [kg/m], the largest wind speed at the origin [m/s] and the gradient
    /// [1/m] of the wind, if any.
    wind: Option<(f64, f64, [f64; 2])>,
    tol: Tolerance<STATE_DIM>,
    /// The last accepted point: time [s], state and its energy [J].
    last: (f64, State, f64),
}

/// Margin on the numerical error of the energy at the two ends of a step, in error scales.
const ENERGY_SLACK: f64 = 10.0;

impl EnergyBound {
    fn new(problem: &Problem, tol: Tolerance<STATE_DIM>) -> Self {
        let (robot, gait) = (&problem.robot, &problem.gait);
        let w = 2.0 * std::f64::consts::PI * gait.frequency;
        let mut rate: [f64; N_LIMBS] = std::array::from_fn(|i| gait.amplitudes[i].abs() * w);
        for h in &gait.harmonics {
            rate[h.limb] += h.amplitude.abs() * w * h.order as f64;
        }
        let worst = (0..N_LIMBS).fold(0.0f64, |m, i| m.max(max_mu(problem, i) * rate[i]));
        let wind = problem.wind.as_ref().map(|w| {
            let speed = |g: [f64; 2]| (w.velocity[0] + g[0]).hypot(w.velocity[1] + g[1]);
            let fastest = w
                .gust_velocity
                .iter()
                .fold(speed([0.0, 0.0]), |m, &g| m.max(speed(g)));
            (
                0.5 * w.density * w.drag_coefficient * w.area,
                fastest,
                w.gradient,
            )
        });
        let z = problem.state0;
        Self {
            mass: robot.mass,
            inertia: robot.inertia,
            limb_power: robot.mass * robot.gravity * robot.limb_length * worst,
            wind,
            tol,
            last: (
                problem.t0,
                z,
                Self::energy_of(robot.mass, robot.inertia, &z),
            ),
        }
    }

    fn energy_of(mass: f64, inertia: f64, z: &State) -> f64 {
        0.5 * mass * (z[2] * z[2] + z[3] * z[3]) + 0.5 * inertia * z[5] * z[5]
    }

    /// How far the energy could be off at `z` from the integration error [J].
    fn slack(&self, z: &State) -> f64 {
        let s = |i: usize| z[i].abs() * self.tol.scale(i, z[i].abs());
        ENERGY_SLACK * (self.mass * (s(2) + s(3)) + self.inertia * s(5))
    }

    /// The most power [W] limbs and wind can put into the energy while the body moves from `a`
    /// to `b` (the wind's gradient scales it by position: its larger value at the two ends).
    fn power_bound(&self, a: &State, b: &State) -> f64 {
        let wind_power = self.wind.map_or(0.0, |(k, speed, g)| {
            let scale = |p: &State| (1.0 + g[0] * p[0] + g[1] * p[1]).max(0.0);
            let v = speed * scale(a).max(scale(b));
            4.0 / 27.0 * k * v * v * v
        });
        self.limb_power + wind_power
    }

    /// Moves to the accepted point `(t, z)`; `Some((gain, bound))` [J] when the energy grew by
    /// more than the limbs and the wind can supply since the last one.
    fn step(&mut self, t: f64, z: &State) -> Option<(f64, f64)> {
        let (t_old, z_old, e_old) = self.last;
        let e = Self::energy_of(self.mass, self.inertia, z);
        self.last = (t, *z, e);
        let gain = e - e_old;
        // Most steps gain less than the limbs alone could supply: no need for the rest.
        if gain <= self.limb_power * (t - t_old) {
            return None;
        }
        let bound = self.power_bound(&z_old, z) * (t - t_old) + self.slack(&z_old) + self.slack(z);
        (gain > bound).then_some((gain, bound))
    }
}

struct Recorder<'a> {
    /// Shared with the integrator, so the check at a step's end reuses its limb frame.
    dynamics: &'a Dynamics<'a>,
    t_eval: Option<&'a [f64]>,
    next: usize,
    steady: Option<SteadyTracker>,
    events: Option<EventWatch>,
    energy: EnergyBound,
    /// The row budget of every-step output (`t_eval` `None`).
    rows: Option<RowBudget<'a>>,
    traj: Trajectory,
}

impl Recorder<'_> {
    /// Records the point; false (and the run's status set) when its row cannot be stored.
    fn push(&mut self, t: f64, z: State) -> bool {
        if !self.rows.as_mut().is_none_or(RowBudget::take) {
            self.fail(
                Status::OutputTooLarge,
                format!(
                    "the output at every step (t_eval = None) reached {OUTPUT_ROW_BUDGET} rows, the most that the runs of one call may output, at t = {t:.6} s: give t_eval"
                ),
            );
            return false;
        }
        let traj = &mut self.traj;
        let room = traj.t.try_reserve(1).is_ok()
            && traj.state.try_reserve(1).is_ok()
            && traj.normal_forces.try_reserve(1).is_ok()
            && traj.contacts.try_reserve(1).is_ok()
            && traj.limb_angles.try_reserve(1).is_ok()
            && traj.limb_rates.try_reserve(1).is_ok();
        if !room {
            let n = self.traj.t.len();
            self.fail(
                Status::OutputTooLarge,
                format!("the memory for output row {n} (t = {t:.6} s) could not be allocated"),
            );
            return false;
        }
        // What Dynamics::snapshot holds at (t, z), without its parts a row does not keep.
        let (_, normal, geometry) = self.dynamics.contact_forces(t, &z);
        let (angles, rates) = self.dynamics.gait.angles(t);
        let traj = &mut self.traj;
        traj.t.push(t);
        traj.state.push(z);
        traj.normal_forces.push(normal);
        traj.contacts.push(world_contacts(&z, &geometry));
        traj.limb_angles.push(angles);
        traj.limb_rates.push(rates);
        true
    }

    fn fail(&mut self, status: Status, message: String) {
        self.traj.status = status;
        self.traj.message = message;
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
            self.fail(status, message);
            return Control::Stop;
        }
        if let Some((gain, bound)) = self.energy.step(t_new, &z) {
            self.fail(
                Status::EnergyGain,
                format!(
                    "between t = {t_old:.6} s and t = {t_new:.6} s the body gained {gain:.3e} J of kinetic energy, more than its limbs and the wind can supply ({bound:.3e} J): the integrator did not resolve the friction law; tighten rtol or use method \"bdf\""
                ),
            );
            return Control::Stop;
        }
        let hit = self.events.as_mut().and_then(|e| e.check(step));
        let until = hit.as_ref().map_or(t_new, |h| h.t);
        if let Some(te) = self.t_eval {
            while self.next < te.len() && te[self.next] <= until {
                let t = te[self.next];
                let y = if t == t_new { z } else { step.interpolate(t) };
                if !self.push(t, y) {
                    return Control::Stop;
                }
                self.next += 1;
            }
        } else if hit.is_none() && !self.push(t_new, z) {
            return Control::Stop;
        }
        if let Some(hit) = hit {
            if self.traj.t.last() != Some(&hit.t) && !self.push(hit.t, hit.state) {
                return Control::Stop;
            }
            let kind = self
                .events
                .as_ref()
                .map_or("", |e| e.events[hit.index].kind());
            self.traj.status = Status::Event;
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
        let normal = normal_forces(self.dynamics.robot, &geometry.offset);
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
    let mu = (0..N_LIMBS).fold(0.0f64, |m, i| m.max(max_mu(problem, i)));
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

fn run(
    problem: &Problem,
    options: &SolverOptions,
    cancel: Option<&AtomicBool>,
    rows: &AtomicUsize,
) -> Trajectory {
    let dynamics = Dynamics::new(&problem.robot, &problem.gait, problem.wind.as_ref())
        .with_surface(problem.surface.as_ref());
    let stiff_from_start = options.method == Method::Auto && friction_is_stiff(problem);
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
        traj: Trajectory {
            t: with_room(capacity),
            state: with_room(capacity),
            normal_forces: with_room(capacity),
            contacts: with_room(capacity),
            limb_angles: with_room(capacity),
            limb_rates: with_room(capacity),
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
    let outcome = drive(
        &dynamics,
        t0,
        problem.state0,
        problem.t_end,
        &options,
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
    friction_rate(problem) > AUTO_STIFF_RATE * problem.gait.frequency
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

    /// A converged reference: BDF at tight tolerances and a step floor below the friction
    /// law's time scale.
    fn converged() -> SolverOptions {
        SolverOptions {
            method: Method::Bdf,
            rtol: 1e-11,
            atol: 1e-15,
            min_step: Some(1e-16),
            ..Default::default()
        }
    }

    #[test]
    fn small_friction_eps_gives_the_converged_answer_or_says_why() {
        // At eps 1e-10 the default tolerances once returned status 0 with x = 3.9 m, the body
        // at 3.5 m/s (the converged answer is 3.434 cm); at 1e-9, 0.62 cm (stuck after a cycle).
        for eps in [1e-9, 1e-10, 1e-12] {
            let mut p = fixtures::translation(3);
            p.robot.friction_eps = eps;
            p.t_eval = Some(vec![3.0]);
            let x_ref = simulate(&p, &converged()).unwrap().state[0][0];
            assert!((x_ref - 0.03434).abs() < 1e-5, "{eps}: {x_ref}");
            for method in [Method::Auto, Method::Bdf, Method::Rodas5P] {
                let options = SolverOptions {
                    method,
                    ..Default::default()
                };
                let traj = simulate(&p, &options).unwrap();
                assert_eq!(
                    traj.status,
                    Status::Success,
                    "{eps} {method:?}: {}",
                    traj.message
                );
                let x = traj.state[0][0];
                assert!(
                    (x - x_ref).abs() <= 1e-4 * x_ref,
                    "{eps} {method:?}: {x} against {x_ref}"
                );
            }
            // An explicit method would need ~1e9 steps: refused before the first.
            let options = SolverOptions {
                method: Method::Rk45,
                ..Default::default()
            };
            let traj = simulate(&p, &options).unwrap();
            assert_eq!(traj.status, Status::MaxSteps);
            assert!(
                traj.message.contains("rk45 is explicit"),
                "{}",
                traj.message
            );
            assert_eq!(traj.stats.attempts(), 0);
        }
    }

    #[test]
    fn a_friction_law_faster_than_the_time_resolution_is_reported_as_such() {
        let mut p = fixtures::translation(1);
        p.robot.friction_eps = 1e-16;
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        assert_eq!(traj.status, Status::StepTooSmall);
        assert!(
            traj.message.contains("friction_eps = 1e-16"),
            "{}",
            traj.message
        );
        // An explicit min_step is kept: at eps 1e-12 it is too long.
        p.robot.friction_eps = 1e-12;
        let options = SolverOptions {
            min_step: Some(1e-12),
            ..Default::default()
        };
        let traj = simulate(&p, &options).unwrap();
        assert_eq!(traj.status, Status::StepTooSmall, "{}", traj.message);
        assert!(traj.message.contains("below min_step"), "{}", traj.message);
    }

    /// `dE/dt` of `E = M |v|^2 / 2 + J omega^2 / 2` from the equations of motion [W].
    fn power(d: &Dynamics, t: f64, z: &State) -> f64 {
        let f = d.derivative(t, z);
        d.robot.mass * (z[2] * f[2] + z[3] * f[3]) + d.robot.inertia * z[5] * f[5]
    }

    #[test]
    fn friction_and_wind_put_no_more_power_into_the_body_than_the_bound() {
        let mut problems = vec![fixtures::translation(1), fixtures::rotation(1)];
        let mut p = fixtures::omnidirectional(10.0, 1);
        p.robot.com_offset = [0.004, -0.002];
        p.robot.mu = [0.3, 0.85, 0.6];
        p.gait.offsets = [0.05, -0.03, 0.0];
        p.gait.harmonics = vec![crate::params::Harmonic {
            limb: 1,
            order: 3,
            amplitude: 0.1,
            phase: 0.5,
        }];
        p.wind = Some(Wind {
            velocity: [4.0, -2.0],
            gradient: [-0.3, 0.2],
            gust_times: vec![0.0, 0.5],
            gust_velocity: vec![[1.0, 0.5], [-2.0, 1.0]],
            ..Wind::default()
        });
        problems.push(p.clone());
        p.wind = None;
        p.surface = Some(Surface::new(crate::surface::SurfaceKind::Boundary {
            point: [0.01, 0.0],
            normal: [1.0, 0.0],
            mu_before: 0.33,
            mu_after: 0.88,
            width: 0.005,
        }));
        p.robot.mu = [0.85; 3];
        problems.push(p);
        // States well beyond any gait's: every kind of slip, fast spins, headings all round.
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = |lo: f64, hi: f64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            lo + (hi - lo) * (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for problem in &problems {
            let d = Dynamics::new(&problem.robot, &problem.gait, problem.wind.as_ref())
                .with_surface(problem.surface.as_ref());
            let bound = EnergyBound::new(problem, Tolerance::new(&SolverOptions::default(), &d));
            let mut highest: f64 = 0.0;
            for k in 0..40_000 {
                let t = uniform(0.0, 1.0);
                let mut z = [
                    uniform(-0.1, 0.1),
                    uniform(-0.1, 0.1),
                    uniform(-1.0, 1.0) * 10f64.powf(uniform(-9.0, 0.5)),
                    uniform(-1.0, 1.0) * 10f64.powf(uniform(-9.0, 0.5)),
                    uniform(-7.0, 7.0),
                    uniform(-1.0, 1.0) * 10f64.powf(uniform(-7.0, 1.5)),
                ];
                if k % 2 == 0 {
                    // Near the most power: the most loaded foot barely slips along its limb's
                    // motion while the body moves against it (walking, at its best).
                    z[5] = 0.0;
                    let (_, normal, g) = d.contact_forces(t, &z);
                    let j = (0..3).fold(0, |j, i| if normal[i] > normal[j] { i } else { j });
                    let w = g.relative_velocity[j];
                    let slip = 1e3 * d.robot.friction_eps / w[0].hypot(w[1]).max(1e-300);
                    z[2] = -w[0] * (1.0 - slip);
                    z[3] = -w[1] * (1.0 - slip);
                }
                if d.contact_forces(t, &z).1.iter().any(|&n| n < 0.0) {
                    continue; // tipped: the run stops there
                }
                let (p, b) = (power(&d, t, &z), bound.power_bound(&z, &z));
                assert!(p <= b * (1.0 + 1e-12), "{t} {z:?}: {p} W > {b} W");
                highest = highest.max(p / b);
            }
            // A bound that could not fail would prove nothing: it is approached within a factor
            // of about 5 (the bound loads one foot with the whole weight at its fastest).
            assert!(highest > 0.15, "{highest}");
        }
    }

    #[test]
    fn an_energy_gain_beyond_what_limbs_and_wind_supply_stops_the_run() {
        let p = fixtures::translation(1);
        let d = Dynamics::new(&p.robot, &p.gait, None);
        let mut bound = EnergyBound::new(&p, Tolerance::new(&SolverOptions::default(), &d));
        // The limbs' bound: M g l max(mu a 2 pi f) = 0.888 9.81 0.075 0.85 (pi/6) 2 pi [W].
        let limbs = 0.888 * 9.81 * 0.075 * 0.85 * (30f64.to_radians() * 2.0 * std::f64::consts::PI);
        assert!((bound.power_bound(&[0.0; 6], &[0.0; 6]) - limbs).abs() < 1e-12);
        // 0.1 m/s within a millisecond from rest needs 4.4 W: more than the 1.5 W of the limbs.
        assert!(bound.step(1e-3, &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]).is_some());
        // The same speed reached over 0.1 s is possible.
        let mut bound = EnergyBound::new(&p, Tolerance::new(&SolverOptions::default(), &d));
        assert!(bound.step(0.1, &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn every_step_output_stops_at_the_row_budget_shared_by_the_call() {
        let p = fixtures::translation(1);
        let used = AtomicUsize::new(OUTPUT_ROW_BUDGET - 10);
        let traj = run(&p, &SolverOptions::default(), None, &used);
        assert_eq!(traj.status, Status::OutputTooLarge, "{}", traj.message);
        assert!(traj.message.contains("give t_eval"), "{}", traj.message);
        assert_eq!(traj.t.len(), 10);
        assert_eq!(used.load(Ordering::Relaxed), OUTPUT_ROW_BUDGET);
        // A run within the budget gives back what it claimed and did not use.
        let used = AtomicUsize::new(0);
        let traj = run(&p, &SolverOptions::default(), None, &used);
        assert_eq!(traj.status, Status::Success);
        assert_eq!(used.load(Ordering::Relaxed), traj.t.len());
        // Output times do not count.
        let mut timed = p.clone();
        timed.t_eval = Some(vec![0.0, 1.0]);
        let used = AtomicUsize::new(OUTPUT_ROW_BUDGET);
        assert_eq!(
            run(&timed, &SolverOptions::default(), None, &used).status,
            Status::Success
        );
    }

    #[test]
    fn the_output_holds_the_gaits_own_limb_angles_and_rates() {
        let mut p = fixtures::rotation(1);
        p.gait.offsets = [0.02, 0.0, -0.04];
        p.gait.harmonics = vec![crate::params::Harmonic {
            limb: 2,
            order: 2,
            amplitude: 0.1,
            phase: 1.0,
        }];
        p.t_eval = Some((0..=20).map(|k| k as f64 * 0.05).collect());
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        assert_eq!(traj.limb_angles.len(), 21);
        for (k, &t) in traj.t.iter().enumerate() {
            let (phi, rate) = p.gait.angles(t);
            assert_eq!((traj.limb_angles[k], traj.limb_rates[k]), (phi, rate));
        }
    }

    #[test]
    fn uniform_surface_reproduces_the_robots_trajectory_bit_for_bit() {
        use crate::surface::SurfaceKind;
        let plain = fixtures::omnidirectional(10.0, 2);
        let mut on = plain.clone();
        on.surface = Some(Surface::new(SurfaceKind::Uniform {
            mu: plain.robot.mu[0],
        }));
        let options = SolverOptions::default();
        let (a, b) = (
            simulate(&plain, &options).unwrap(),
            simulate(&on, &options).unwrap(),
        );
        assert_eq!(a.t, b.t);
        assert_eq!(a.state, b.state);
    }

    #[test]
    fn every_output_row_is_the_models_snapshot_at_its_time_and_state() {
        let mut p = fixtures::omnidirectional(12.0, 1);
        p.robot.com_offset = [0.003, -0.002];
        p.wind = Some(Wind::uniform(2.0, 0.4));
        p.t_eval = Some((0..=10).map(|k| k as f64 * 0.1).collect());
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        let d = Dynamics::new(&p.robot, &p.gait, p.wind.as_ref());
        for (k, (&t, z)) in traj.t.iter().zip(&traj.state).enumerate() {
            let s = d.snapshot(t, z);
            assert_eq!(traj.contacts[k], s.contacts);
            assert_eq!(traj.normal_forces[k], s.normal_forces);
            assert_eq!((traj.limb_angles[k], traj.limb_rates[k]), p.gait.angles(t));
        }
    }

    #[test]
    fn a_terminal_event_ends_the_run_with_status_event() {
        let mut p = fixtures::translation(3);
        p.events = vec![Event::Time { time: 1.5 }];
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        assert_eq!(traj.status, Status::Event);
        assert!(traj.status.is_success() && Status::Success.is_success());
        assert!(!Status::EnergyGain.is_success());
    }

    #[test]
    fn invalid_problem_is_rejected_with_its_index() {
        let mut problems = vec![fixtures::translation(1), fixtures::translation(1)];
        problems[1].t_end = -1.0;
        let (k, e) = simulate_batch(&problems, &SolverOptions::default(), None).unwrap_err();
        assert_eq!((k, e.name.as_str()), (1, "t_end"));
    }
}
