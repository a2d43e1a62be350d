//! Runs of the model: one problem, or a batch in parallel (rayon).

use crate::dynamics::{world_contacts, Dynamics};
use crate::error::{require_finite, require_positive, InvalidParameter};
use crate::params::{Gait, Limbs, Robot, State, MIN_LIMBS, STATE_DIM};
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
    pub normal_forces: Vec<Limbs<f64>>,
    /// Contact points `r_i` in the world frame [m], shape (n, N, 2).
    pub contacts: Vec<Limbs<[f64; 2]>>,
    /// Limb angles `phi_i` of the gait (harmonics and offsets included) [rad], shape (n, N).
    pub limb_angles: Vec<Limbs<f64>>,
    /// Limb rates `dphi_i/dt` [rad/s], shape (n, N).
    pub limb_rates: Vec<Limbs<f64>>,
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
        let n = robot.n_limbs();
        let mut rate = Limbs::from_fn(n, |i| gait.amplitudes[i].abs() * w);
        for h in &gait.harmonics {
            rate[h.limb] += h.amplitude.abs() * w * h.order as f64;
        }
        // Each limb's share scaled by its length relative to the longest (1 on a robot of
        // equal limbs).
        let longest = robot.limb_lengths.iter().fold(0.0f64, |m, &l| m.max(l));
        let worst = (0..n).fold(0.0f64, |m, i| {
            m.max(max_mu(problem, i) * rate[i] * (robot.limb_lengths[i] / longest))
        });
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
            limb_power: robot.mass * robot.gravity * longest * worst,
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
    /// The feet on the ground at the last accepted point, watched for lift-off and
    /// touch-down on robots of more than three limbs (`None` on three, whose feet never lift
    /// without tipping).
    feet: Option<Limbs<bool>>,
    /// Where the run is to restart after a step was cut at a located switch of the feet.
    restart: Option<(f64, State)>,
    /// Switches of the feet located so far.
    switches: u64,
    traj: Trajectory,
}

/// An accepted step cut short at `t_new` [s] (a located switch of the feet on the ground):
/// the method's continuous extension up to there.
struct Truncated<'s> {
    step: &'s dyn DenseStep<STATE_DIM>,
    t_new: f64,
    y_new: State,
}

impl DenseStep<STATE_DIM> for Truncated<'_> {
    fn t_old(&self) -> f64 {
        self.step.t_old()
    }
    fn t_new(&self) -> f64 {
        self.t_new
    }
    fn y_new(&self) -> &State {
        &self.y_new
    }
    fn interpolate(&self, t: f64) -> State {
        if t == self.t_new {
            self.y_new
        } else {
            self.step.interpolate(t)
        }
    }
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
    /// Sees an accepted step. A step across a lift-off or touch-down is cut at the located
    /// switch, and the run restarts there (the right-hand side's Jacobian jumps at a switch,
    /// so no step of the methods spans one once it is known).
    fn observe(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Control {
        match self.locate_switch(step) {
            None => self.observe_step(step),
            Some((t, z)) => {
                let cut = Truncated {
                    step,
                    t_new: t,
                    y_new: z,
                };
                let control = self.observe_step(&cut);
                if control == Control::Continue {
                    self.restart = Some((t, z));
                }
                Control::Stop
            }
        }
    }

    /// The number of checks inside a step from `t_old` to `t_new` [s] (plus its end).
    fn checks_in(&self, t_old: f64, t_new: f64) -> usize {
        ((t_new - t_old) * self.dynamics.gait.frequency * CHECKS_PER_CYCLE)
            .ceil()
            .clamp(1.0, MAX_CHECKS_PER_STEP) as usize
    }

    /// The first switch of the feet on the ground inside the step (before its end), located
    /// by bisection on the continuous extension to [`EVENT_TIME_TOL`]: its time [s] and state
    /// just past it (the new set of feet).
    fn locate_switch(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Option<(f64, State)> {
        let last = self.feet?;
        let (t_old, t_new) = (step.t_old(), step.t_new());
        let at = |t: f64| {
            if t == t_new {
                *step.y_new()
            } else {
                step.interpolate(t)
            }
        };
        let feet = |t: f64, z: &State| self.dynamics.support_at(t, z).on_ground;
        let checks = self.checks_in(t_old, t_new);
        let (mut lo, mut hi) = (t_old, None);
        for j in 1..=checks {
            let t = if j == checks {
                t_new
            } else {
                t_old + (t_new - t_old) * j as f64 / checks as f64
            };
            if feet(t, &at(t)) != last {
                hi = Some(t);
                break;
            }
            lo = t;
        }
        let mut hi = hi?;
        for _ in 0..200 {
            if hi - lo <= EVENT_TIME_TOL {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if feet(mid, &at(mid)) == last {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let z = at(hi);
        self.feet = Some(feet(hi, &z));
        self.switches += 1;
        (hi < t_new).then_some((hi, z))
    }

    fn observe_step(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Control {
        let (t_old, t_new, z) = (step.t_old(), step.t_new(), *step.y_new());
        // The contact geometry moves with the gait: a long step is also checked inside, at
        // least every 1/CHECKS_PER_CYCLE of a cycle, so a brief lift-off is not stepped over.
        let interior = self.checks_in(t_old, t_new);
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
        let support = self.dynamics.support_at(t, z);
        if support.determinant.abs() < 1e-12 {
            return Some((
                Status::SingularNormalForces,
                format!(
                    "the contacts became collinear (singular normal-force system) at t = {t:.6} s"
                ),
            ));
        }
        if !support.tipped {
            return None;
        }
        let weight = self.dynamics.robot.mass * self.dynamics.robot.gravity;
        let (i, n) = support
            .normal
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0), |low, (i, n)| if n < low.1 { (i, n) } else { low });
        (n < -TIP_TOLERANCE * weight).then(|| {
            let feet = support.on_ground.iter().filter(|&&on| on).count();
            let lifted = if feet < support.on_ground.len() {
                format!(" (the other {} feet lifted off)", support.on_ground.len() - feet)
            } else {
                String::new()
            };
            (
                Status::Tipped,
                format!(
                    "limb {} normal force became negative ({n:.4} N) between t = {t_old:.6} s and t = {t:.6} s with three feet on the ground{lifted}: the centre of mass left their support triangle, the robot would tip",
                    i + 1
                ),
            )
        })
    }
}

/// The work counters of two stretches of one run together.
fn add_stats(a: Stats, b: Stats) -> Stats {
    Stats {
        nfev: a.nfev + b.nfev,
        njev: a.njev + b.njev,
        nlu: a.nlu + b.nlu,
        naccept: a.naccept + b.naccept,
        nreject: a.nreject + b.nreject,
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
        feet: (problem.robot.n_limbs() > MIN_LIMBS)
            .then(|| dynamics.support_at(problem.t0, &problem.state0).on_ground),
        restart: None,
        switches: 0,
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
    // One drive per stretch between located switches of the feet, sharing one step budget.
    let (mut start, mut stats, mut switched_at) = ((t0, problem.state0), Stats::default(), None);
    let outcome = loop {
        let stretch = SolverOptions {
            method: if switched_at.is_some() {
                AUTO_STIFF_METHOD
            } else {
                options.method
            },
            max_steps: options.max_steps.saturating_sub(stats.attempts()),
            ..options.clone()
        };
        let outcome = drive(
            &dynamics,
            start.0,
            start.1,
            problem.t_end,
            &stretch,
            cancel,
            |s| rec.observe(s),
        );
        stats = add_stats(stats, outcome.stats);
        switched_at = switched_at.or(outcome.switched_at);
        match rec.restart.take() {
            Some(restart) if matches!(outcome.termination, Termination::Stopped { .. }) => {
                start = restart;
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
    if stiff_from_start {
        traj.message += &format!(
            " (auto: {} throughout, the friction law is stiff: mu g / eps > {AUTO_STIFF_RATE:e} f)",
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
        p.robot.mu = [0.3, 0.85, 0.6].into();
        p.gait.offsets = [0.05, -0.03, 0.0].into();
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
        p.robot.mu = [0.85; 3].into();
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
        p.gait.offsets = [0.02, 0.0, -0.04].into();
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

/// The main branch's three-limb trajectories before the model took any number of limbs (x, y
/// [m], heading [rad] and the normal forces [N] at nine output times of each problem of
/// [`reference_problems`], with the default options and with rk45 at eps 1e-3).
#[cfg(test)]
mod three_limb_reference {
    use super::*;
    use crate::fixtures;

    /// The translation gait (3 cycles), the rotation gait (2 cycles), and an omnidirectional
    /// gait with three phases on an off-centre robot with uneven mu in wind (2 cycles).
    fn reference_problems() -> Vec<Problem> {
        let mut problems = vec![fixtures::translation(3), fixtures::rotation(2)];
        let mut p = fixtures::omnidirectional(10.0, 2);
        p.robot.com_offset = [0.004, -0.002];
        p.robot.mu = [0.3, 0.85, 0.6].into();
        p.gait.phases = [0.0, 0.4, 1.1].into();
        p.wind = Some(Wind::uniform(2.0, 0.4));
        problems.push(p);
        for p in &mut problems {
            p.t_eval = Some((0..=8).map(|j| j as f64 * p.t_end / 8.0).collect());
        }
        problems
    }

    /// `(x, y, xi)` rows, then normal-force rows, per (problem, method).
    type Reference = (usize, &'static str, [[f64; 3]; 9], [[f64; 3]; 9]);

    const REFERENCE: [Reference; 6] = [
        (
            0,
            "auto",
            [
                [0e0, 0e0, 0e0],
                [
                    6.038136700207951e-3,
                    3.0964973485929996e-13,
                    -1.2339826302989611e-11,
                ],
                [
                    -2.69911576312653e-2,
                    1.599219027101037e-9,
                    -2.1862654831545996e-8,
                ],
                [
                    1.9308297076390705e-2,
                    5.868202081527453e-10,
                    -2.1858100008924103e-8,
                ],
                [
                    1.716836080492439e-2,
                    6.330807454415895e-10,
                    -2.1848517945484388e-8,
                ],
                [
                    -1.884828680945095e-3,
                    1.0438303006483909e-9,
                    -2.1762890923271024e-8,
                ],
                [
                    3.4143198207672865e-2,
                    2.594608028099242e-10,
                    -2.1757652807827746e-8,
                ],
                [
                    1.2488454462594657e-2,
                    9.986863212179911e-10,
                    -1.658834098555947e-8,
                ],
                [
                    3.433864058460352e-2,
                    8.585064109847979e-10,
                    -1.6754988609028282e-8,
                ],
            ],
            [
                [2.9037600000000006e0, 2.90376e0, 2.903760000000001e0],
                [
                    3.4877174013038332e0,
                    2.611781299348083e0,
                    2.611781299348084e0,
                ],
                [1.4518800000000005e0, 3.6297000000000006e0, 3.6297e0],
                [
                    3.4877174013038332e0,
                    2.611781299348083e0,
                    2.6117812993480842e0,
                ],
                [2.9037600000000006e0, 2.90376e0, 2.9037600000000006e0],
                [
                    1.9670015834257253e0,
                    3.3721392082871375e0,
                    3.3721392082871375e0,
                ],
                [
                    3.6454491176816948e0,
                    2.5329154411591523e0,
                    2.5329154411591537e0,
                ],
                [
                    1.9670015834257262e0,
                    3.3721392082871366e0,
                    3.372139208287137e0,
                ],
                [
                    2.9037599999999997e0,
                    2.9037599999999992e0,
                    2.9037600000000006e0,
                ],
            ],
        ),
        (
            0,
            "rk45",
            [
                [0e0, 0e0, 0e0],
                [
                    6.048311318001004e-3,
                    -8.429759175833649e-16,
                    -5.6382635933035025e-14,
                ],
                [
                    -2.7385649914487976e-2,
                    7.011357762440254e-14,
                    -2.959317135949837e-13,
                ],
                [
                    1.8894716922123224e-2,
                    1.7029111846737753e-13,
                    -1.4621122177669982e-12,
                ],
                [
                    1.6348191928717722e-2,
                    2.368022415403085e-13,
                    -2.0056476813133776e-12,
                ],
                [
                    -2.7841435132137005e-3,
                    3.424248635359426e-13,
                    -2.3201669683281252e-12,
                ],
                [
                    3.333228551999747e-2,
                    4.439118048953783e-13,
                    -3.4532791771407716e-12,
                ],
                [
                    1.1123099517550817e-2,
                    5.499979962173162e-13,
                    -4.28248941509096e-12,
                ],
                [
                    3.295316488769348e-2,
                    5.445790997616954e-13,
                    -5.243772970478463e-12,
                ],
            ],
            [
                [2.9037600000000006e0, 2.90376e0, 2.903760000000001e0],
                [
                    3.4877174013038332e0,
                    2.611781299348083e0,
                    2.611781299348084e0,
                ],
                [1.4518800000000005e0, 3.6297e0, 3.6297e0],
                [
                    3.4877174013038337e0,
                    2.611781299348083e0,
                    2.611781299348084e0,
                ],
                [2.9037600000000006e0, 2.9037599999999992e0, 2.90376e0],
                [
                    1.9670015834257253e0,
                    3.372139208287137e0,
                    3.372139208287138e0,
                ],
                [
                    3.6454491176816948e0,
                    2.5329154411591523e0,
                    2.532915441159154e0,
                ],
                [
                    1.9670015834257262e0,
                    3.3721392082871375e0,
                    3.3721392082871375e0,
                ],
                [2.90376e0, 2.9037599999999997e0, 2.903760000000001e0],
            ],
        ),
        (
            1,
            "auto",
            [
                [0e0, 0e0, 0e0],
                [
                    3.3791464925834536e-3,
                    -9.218861082952392e-3,
                    -1.880797822409435e-1,
                ],
                [
                    -2.045468664551784e-2,
                    9.980279370605935e-3,
                    -3.691199803495486e-1,
                ],
                [
                    9.63575546110902e-3,
                    8.081553772815303e-3,
                    -5.538940043380606e-1,
                ],
                [
                    -5.660554821843883e-4,
                    1.862395299517737e-3,
                    -7.695339411191304e-1,
                ],
                [
                    -7.404684665340632e-3,
                    -1.0139641864813803e-2,
                    -9.769776737929912e-1,
                ],
                [
                    -1.057540373209314e-2,
                    2.0300527410157792e-2,
                    -1.1580180381467964e0,
                ],
                [
                    9.27986753986142e-3,
                    -2.3888605401937704e-3,
                    -1.342792031596737e0,
                ],
                [
                    -2.321561695363084e-3,
                    4.6790846033694663e-4,
                    -1.5584318942653328e0,
                ],
            ],
            [
                [3.578875953477562e0, 2.566202023261219e0, 2.56620202326122e0],
                [
                    3.182945856623669e0,
                    1.9483574138031434e0,
                    3.579976729573188e0,
                ],
                [
                    1.6976766947281026e0,
                    3.5068016526359482e0,
                    3.5068016526359487e0,
                ],
                [
                    3.1829458566236686e0,
                    3.579976729573188e0,
                    1.9483574138031452e0,
                ],
                [
                    3.578875953477562e0,
                    2.5662020232612193e0,
                    2.566202023261219e0,
                ],
                [
                    3.182945856623669e0,
                    1.948357413803144e0,
                    3.5799767295731875e0,
                ],
                [
                    1.6976766947281028e0,
                    3.5068016526359487e0,
                    3.5068016526359482e0,
                ],
                [
                    3.182945856623668e0,
                    3.5799767295731875e0,
                    1.948357413803145e0,
                ],
                [
                    3.578875953477562e0,
                    2.5662020232612197e0,
                    2.566202023261219e0,
                ],
            ],
        ),
        (
            1,
            "rk45",
            [
                [0e0, 0e0, 0e0],
                [
                    3.4374028218626456e-3,
                    -9.215114377919503e-3,
                    -1.8773521734084153e-1,
                ],
                [
                    -2.033187923969763e-2,
                    9.951151592485656e-3,
                    -3.683459065537084e-1,
                ],
                [
                    9.652565809562134e-3,
                    8.003977676970994e-3,
                    -5.525108308442653e-1,
                ],
                [
                    -5.262570883711748e-4,
                    1.8828775556269082e-3,
                    -7.67648007995832e-1,
                ],
                [
                    -7.297086389275389e-3,
                    -1.0156157996963127e-2,
                    -9.746661394276315e-1,
                ],
                [
                    -1.0505371895781932e-2,
                    2.0208812365203634e-2,
                    -1.1552768286416926e0,
                ],
                [
                    9.285341116797366e-3,
                    -2.4006128731343707e-3,
                    -1.339441752918913e0,
                ],
                [
                    -2.2360335882441584e-3,
                    4.8629328999929937e-4,
                    -1.5545789300879682e0,
                ],
            ],
            [
                [3.578875953477562e0, 2.566202023261219e0, 2.56620202326122e0],
                [
                    3.182945856623668e0,
                    1.9483574138031434e0,
                    3.5799767295731884e0,
                ],
                [
                    1.6976766947281021e0,
                    3.5068016526359487e0,
                    3.5068016526359487e0,
                ],
                [
                    3.182945856623668e0,
                    3.579976729573188e0,
                    1.9483574138031452e0,
                ],
                [
                    3.5788759534775623e0,
                    2.5662020232612197e0,
                    2.5662020232612184e0,
                ],
                [
                    3.1829458566236686e0,
                    1.9483574138031434e0,
                    3.579976729573188e0,
                ],
                [
                    1.6976766947281023e0,
                    3.506801652635949e0,
                    3.5068016526359482e0,
                ],
                [
                    3.1829458566236686e0,
                    3.5799767295731875e0,
                    1.9483574138031443e0,
                ],
                [
                    3.5788759534775614e0,
                    2.56620202326122e0,
                    2.5662020232612184e0,
                ],
            ],
        ),
        (
            2,
            "auto",
            [
                [0e0, 0e0, 0e0],
                [
                    1.2637337385680066e-3,
                    1.2067318060822434e-3,
                    -1.1486812770638322e-1,
                ],
                [
                    -2.212568260892075e-2,
                    -1.5894224168106978e-2,
                    4.970192294529533e-2,
                ],
                [
                    -2.4685239073281025e-2,
                    -1.3418860048321806e-2,
                    2.03483679751532e-1,
                ],
                [
                    9.806075513031969e-3,
                    5.37781390060668e-3,
                    1.1559126801382955e-1,
                ],
                [
                    1.1354361939351673e-2,
                    1.1721820096197186e-2,
                    -2.537583170630157e-2,
                ],
                [
                    -1.0399737874432378e-2,
                    -7.443200921864076e-3,
                    1.393778220646196e-1,
                ],
                [
                    -1.3170967334837254e-2,
                    -5.20716932194258e-3,
                    2.931569386757239e-1,
                ],
                [
                    1.951345260297518e-2,
                    1.6572880299687322e-2,
                    2.0532587501195104e-1,
                ],
            ],
            [
                [
                    3.620459514396082e0,
                    2.2445273555235423e0,
                    2.846293130080377e0,
                ],
                [
                    3.643411866342944e0,
                    2.3737233402053626e0,
                    2.694144793451693e0,
                ],
                [
                    2.2781108828847607e0,
                    3.1925602836841214e0,
                    3.2406088334311187e0,
                ],
                [
                    2.224760492924765e0,
                    3.251278952569686e0,
                    3.235240554505551e0,
                ],
                [
                    3.620459514396082e0,
                    2.244527355523542e0,
                    2.846293130080376e0,
                ],
                [
                    3.6434118663429444e0,
                    2.3737233402053626e0,
                    2.694144793451693e0,
                ],
                [
                    2.2781108828847603e0,
                    3.1925602836841214e0,
                    3.240608833431119e0,
                ],
                [
                    2.224760492924765e0,
                    3.2512789525696855e0,
                    3.2352405545055505e0,
                ],
                [
                    3.620459514396081e0,
                    2.244527355523542e0,
                    2.846293130080377e0,
                ],
            ],
        ),
        (
            2,
            "rk45",
            [
                [0e0, 0e0, 0e0],
                [
                    1.244640037959105e-3,
                    1.1497390969557244e-3,
                    -1.1441790579069917e-1,
                ],
                [
                    -2.2201948882353037e-2,
                    -1.5840401457883763e-2,
                    4.929567636521713e-2,
                ],
                [
                    -2.474055275535951e-2,
                    -1.3395827187315294e-2,
                    2.035217667810281e-1,
                ],
                [
                    1.0119484833339222e-2,
                    4.6970356409955895e-3,
                    1.1821791345189436e-1,
                ],
                [
                    1.1867132156614706e-2,
                    1.0779489585471282e-2,
                    -2.0286177112718937e-2,
                ],
                [
                    -9.864816770163452e-3,
                    -8.38240018402421e-3,
                    1.4361143287073155e-1,
                ],
                [
                    -1.2622297360076843e-2,
                    -6.188769178233003e-3,
                    2.978354698522572e-1,
                ],
                [
                    2.0395240041698327e-2,
                    1.5073135225774841e-2,
                    2.1260106271112858e-1,
                ],
            ],
            [
                [
                    3.620459514396082e0,
                    2.2445273555235423e0,
                    2.846293130080377e0,
                ],
                [
                    3.643411866342945e0,
                    2.3737233402053626e0,
                    2.694144793451693e0,
                ],
                [
                    2.2781108828847607e0,
                    3.1925602836841214e0,
                    3.240608833431119e0,
                ],
                [
                    2.2247604929247644e0,
                    3.2512789525696855e0,
                    3.2352405545055505e0,
                ],
                [
                    3.620459514396082e0,
                    2.2445273555235423e0,
                    2.846293130080377e0,
                ],
                [
                    3.643411866342945e0,
                    2.373723340205362e0,
                    2.694144793451693e0,
                ],
                [2.27811088288476e0, 3.192560283684121e0, 3.240608833431119e0],
                [
                    2.224760492924764e0,
                    3.2512789525696855e0,
                    3.2352405545055496e0,
                ],
                [
                    3.620459514396082e0,
                    2.244527355523542e0,
                    2.846293130080377e0,
                ],
            ],
        ),
    ];

    #[test]
    fn three_limbs_reproduce_the_main_branch_trajectories_to_1e_12_m() {
        let problems = reference_problems();
        for (k, method, rows, forces) in REFERENCE {
            let mut p = problems[k].clone();
            let method = Method::from_name(method).unwrap();
            if method == Method::Rk45 {
                p.robot.friction_eps = 1e-3;
            }
            let options = SolverOptions {
                method,
                ..Default::default()
            };
            let traj = simulate(&p, &options).unwrap();
            assert_eq!(traj.status, Status::Success, "{}", traj.message);
            assert_eq!(traj.state.len(), 9);
            for j in 0..9 {
                let z = traj.state[j];
                let gap = (z[0] - rows[j][0]).hypot(z[1] - rows[j][1]);
                assert!(gap <= 1e-12, "problem {k} {method:?} row {j}: {gap:e} m");
                assert!(
                    (z[4] - rows[j][2]).abs() <= 1e-12,
                    "problem {k} row {j} heading"
                );
                for i in 0..3 {
                    let n = traj.normal_forces[j][i];
                    assert!((n - forces[j][i]).abs() <= 1e-12 * forces[j][i].abs());
                }
            }
        }
    }
}

#[cfg(test)]
mod n_limb_tests {
    use super::*;
    use crate::params::MAX_LIMBS;
    use std::f64::consts::PI;

    fn tight() -> SolverOptions {
        SolverOptions {
            rtol: 1e-10,
            atol: 1e-13,
            ..Default::default()
        }
    }

    /// A gait of `n` limbs with uneven amplitudes and phases [rad].
    fn uneven_gait(n: usize) -> Gait {
        let mut gait = Gait::new(
            Limbs::from_fn(n, |i| (30.0 - 11.0 * i as f64).to_radians()),
            1.0,
        );
        gait.phases = Limbs::from_fn(n, |i| 0.7 * i as f64);
        gait
    }

    /// The gait with every limb's actuation moved to the next limb (limb i + 1 does what limb
    /// i did).
    fn rotated_by_one_limb(gait: &Gait) -> Gait {
        let n = gait.n_limbs();
        let shift = |v: &Limbs<f64>| Limbs::from_fn(n, |i| v[(i + n - 1) % n]);
        Gait {
            amplitudes: shift(&gait.amplitudes),
            phases: shift(&gait.phases),
            offsets: shift(&gait.offsets),
            ..gait.clone()
        }
    }

    #[test]
    fn rotating_the_gait_by_one_limb_rotates_the_motion_by_360_over_n() {
        for n in [4, 5, 6] {
            let mut robot = Robot::symmetric(n);
            robot.friction_eps = 1e-3;
            let mut p = Problem::new(robot, uneven_gait(n), 2.0);
            p.t_eval = Some((0..=8).map(|k| k as f64 * 0.25).collect());
            let mut q = p.clone();
            q.gait = rotated_by_one_limb(&p.gait);
            let (a, b) = (
                simulate(&p, &tight()).unwrap(),
                simulate(&q, &tight()).unwrap(),
            );
            assert_eq!((a.status, b.status), (Status::Success, Status::Success));
            let (s, c) = (2.0 * PI / n as f64).sin_cos();
            let mut moved: f64 = 0.0;
            for k in 0..a.t.len() {
                let (za, zb) = (a.state[k], b.state[k]);
                let turned = [c * za[0] - s * za[1], s * za[0] + c * za[1]];
                let gap = (zb[0] - turned[0]).hypot(zb[1] - turned[1]);
                assert!(gap < 1e-9, "n {n} t {}: {gap:e} m", a.t[k]);
                assert!((zb[4] - za[4]).abs() < 1e-9, "n {n} heading");
                for i in 0..n {
                    let f = a.normal_forces[k][i] - b.normal_forces[k][(i + 1) % n];
                    assert!(f.abs() < 1e-6, "n {n} foot {i}: {f}");
                }
                moved = moved.max(za[0].hypot(za[1]));
            }
            // The gait moves the robot: the symmetry is not that of a robot at rest.
            assert!(moved > 5e-3, "n {n}: {moved}");
        }
    }

    #[test]
    fn the_mirror_gait_mirrors_the_motion() {
        // Mirroring about the x axis takes limb i (at beta_i) to limb (n - i) mod n (at
        // -beta_i) and turns every angle the other way: the motion mirrors, (x, y, xi) to
        // (x, -y, -xi).
        for n in [4, 5] {
            let mut robot = Robot::symmetric(n);
            robot.friction_eps = 1e-3;
            let mut p = Problem::new(robot, uneven_gait(n), 2.0);
            p.t_eval = Some((0..=8).map(|k| k as f64 * 0.25).collect());
            let mut q = p.clone();
            let mirror = |v: &Limbs<f64>, sign: f64| Limbs::from_fn(n, |i| sign * v[(n - i) % n]);
            q.gait.amplitudes = mirror(&p.gait.amplitudes, -1.0);
            q.gait.phases = mirror(&p.gait.phases, 1.0);
            let (a, b) = (
                simulate(&p, &tight()).unwrap(),
                simulate(&q, &tight()).unwrap(),
            );
            assert_eq!((a.status, b.status), (Status::Success, Status::Success));
            let mut turned: f64 = 0.0;
            for k in 0..a.t.len() {
                let (za, zb) = (a.state[k], b.state[k]);
                let gap = (zb[0] - za[0]).hypot(zb[1] + za[1]);
                assert!(gap < 1e-9, "n {n} t {}: {gap:e} m", a.t[k]);
                assert!((zb[4] + za[4]).abs() < 1e-9, "n {n} heading");
                turned = turned.max(za[4].abs()).max(za[1].abs() * 100.0);
            }
            // Not a motion that is its own mirror image.
            assert!(turned > 1e-3, "n {n}: {turned}");
        }
    }

    #[test]
    fn the_forces_balance_the_weight_at_every_output_time_and_feet_lift_off() {
        // Four short limbs (feet 6 cm out) with the centre of mass 3.3 cm towards limb 1: the
        // foot across from it lifts for part of each cycle.
        let mut robot = Robot::symmetric(4);
        robot.limb_lengths = Limbs::filled(4, 0.01);
        robot.com_offset = [0.033, 0.0];
        robot.friction_eps = 1e-3;
        let mut gait = Gait::new(
            Limbs::from_fn(4, |i| [0.0, 30.0, 0.0, -30.0][i] * PI / 180.0),
            1.0,
        );
        gait.phases = [0.0, 0.0, 0.0, 0.0].into();
        let mut p = Problem::new(robot, gait, 2.0);
        p.t_eval = Some((0..=400).map(|k| k as f64 * 0.005).collect());
        let traj = simulate(&p, &tight()).unwrap();
        assert_eq!(traj.status, Status::Success, "{}", traj.message);
        let weight = p.robot.mass * p.robot.gravity;
        let mut lifted = 0;
        for (k, z) in traj.state.iter().enumerate() {
            let (n, r) = (&traj.normal_forces[k], &traj.contacts[k]);
            let mut sums = [-weight, 0.0, 0.0];
            for i in 0..4 {
                assert!(n[i] >= -1e-12 * weight, "row {k}: {n:?}");
                sums[0] += n[i];
                sums[1] += n[i] * (r[i][0] - z[0]);
                sums[2] += n[i] * (r[i][1] - z[1]);
            }
            assert!(
                sums.iter().all(|s| s.abs() < 1e-12 * weight),
                "row {k}: {sums:?}"
            );
            lifted += n.iter().filter(|&&f| f == 0.0).count();
        }
        assert!(lifted > 20, "{lifted}");
    }

    #[test]
    fn lift_off_and_touch_down_are_located_and_the_run_restarts_there() {
        // Feet 8 cm out, the centre of mass 4.5 cm towards limb 1 (past the 4 cm where the foot
        // across lifts at rest); the side limbs swinging towards and away from it land and
        // lift it again each cycle.
        let mut robot = Robot::symmetric(4);
        robot.limb_lengths = Limbs::filled(4, 0.03);
        robot.com_offset = [0.045, 0.0];
        robot.friction_eps = 1e-3;
        let gait = Gait::new(
            Limbs::from_fn(4, |i| [0.0f64, 60.0, 0.0, -60.0][i].to_radians()),
            1.0,
        );
        let p = Problem::new(robot, gait, 2.0);
        let traj = simulate(&p, &tight()).unwrap();
        assert_eq!(traj.status, Status::Success, "{}", traj.message);
        assert!(
            traj.message.contains("switches located"),
            "{}",
            traj.message
        );
        let d = Dynamics::new(&p.robot, &p.gait, None);
        let weight = p.robot.mass * p.robot.gravity;
        let lifted =
            |k: usize| -> Vec<bool> { traj.normal_forces[k].iter().map(|&f| f == 0.0).collect() };
        let mut switches = 0;
        for k in 1..traj.t.len() {
            let (before, after) = (lifted(k - 1), lifted(k));
            if before == after {
                continue;
            }
            switches += 1;
            // The row is at the switch: just before and after it (same state) the foot that
            // changed carries next to nothing.
            let (t, z) = (traj.t[k], traj.state[k]);
            for i in (0..4).filter(|&i| before[i] != after[i]) {
                for dt in [-1e-7, 1e-7] {
                    let n = d.support_at(t + dt, &z).normal[i];
                    assert!(n.abs() < 1e-4 * weight, "t {t} foot {i}: {n} N");
                }
            }
        }
        assert!(switches >= 2, "{switches}: {}", traj.message);
    }

    #[test]
    fn a_robot_whose_centre_of_mass_leaves_its_feet_stops_tipped_naming_the_time() {
        // Four limbs at 0, 110, 200 and 270 deg; limbs 1 and 2 swing apart by 80 deg each until
        // the gap between their feet, seen from the centre of mass, opens past 180 deg.
        let mut robot = Robot::symmetric(4);
        robot.hinge_angles = Limbs::from_fn(4, |i| [0.0f64, 110.0, 200.0, 270.0][i].to_radians());
        robot.friction_eps = 1e-3;
        let gait = Gait::new(
            Limbs::from_fn(4, |i| [-80.0f64, 80.0, 0.0, 0.0][i].to_radians()),
            1.0,
        );
        let p = Problem::new(robot, gait, 1.0);
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        assert_eq!(traj.status, Status::Tipped, "{}", traj.message);
        assert!(traj.message.contains("between t = "), "{}", traj.message);
        assert!(traj.message.contains("would tip"), "{}", traj.message);
        let t = traj.t_final;
        assert!(t > 0.02 && t < 0.25, "{t}: {}", traj.message);
    }

    #[test]
    fn the_limb_count_must_match_and_lie_in_range() {
        let mut p = Problem::new(Robot::symmetric(5), Gait::new([0.1, 0.2, 0.3], 1.0), 1.0);
        assert_eq!(simulate(&p, &tight()).unwrap_err().name, "amplitudes_deg");
        p.gait = Gait::new([0.1; 5], 1.0);
        p.robot.mu = [0.8; 4].into();
        assert_eq!(simulate(&p, &tight()).unwrap_err().name, "mu");
        let mut robot = Robot::symmetric(MAX_LIMBS);
        robot.hinge_angles = [0.0, 1.0].into();
        assert_eq!(robot.validate().unwrap_err().name, "n_limbs");
    }
}
