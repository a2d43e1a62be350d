//! What watches a run's accepted steps: the contact checks, the output-row budget, the energy
//! bound and the recorder of the output rows.

use super::events::{EventWatch, SteadyTracker, EVENT_TIME_TOL};
use super::{max_mu, Problem, Status, Trajectory, OUTPUT_ROW_BUDGET};
use crate::dynamics::Dynamics;
use crate::params::{Limbs, State, STATE_DIM};
use crate::solver::{Control, DenseStep, Tolerance};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Normal-force level below which a contact counts as lifted [N per N of weight].
pub(super) const TIP_TOLERANCE: f64 = 1e-9;
/// Fewest normal-force checks per actuation cycle within long steps.
pub(super) const CHECKS_PER_CYCLE: f64 = 64.0;
/// Most interior checks in one step, so that an absurd frequency cannot stall a step.
pub(super) const MAX_CHECKS_PER_STEP: f64 = 4096.0;

/// Rows a run claims from the shared [`OUTPUT_ROW_BUDGET`] at a time (so that runs in parallel
/// rarely touch the shared counter); what a run leaves unused goes back when it ends.
pub(super) const ROW_BLOCK: usize = 1024;

/// The every-step rows of one call's runs, counted against [`OUTPUT_ROW_BUDGET`].
pub(super) struct RowBudget<'a> {
    pub(super) used: &'a AtomicUsize,
    /// Rows claimed from `used` and not output yet.
    pub(super) claimed: usize,
}

impl RowBudget<'_> {
    /// Takes one row; false when the call's runs have output the budget between them.
    pub(super) fn take(&mut self) -> bool {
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
pub(super) struct EnergyBound {
    pub(super) mass: f64,
    pub(super) inertia: f64,
    /// Bound on the limbs' power [W].
    pub(super) limb_power: f64,
    /// `1/2 rho C_d A` [kg/m], the largest wind speed at the origin [m/s] and the gradient
    /// [1/m] of the wind, if any.
    pub(super) wind: Option<(f64, f64, [f64; 2])>,
    /// The magnitude of the constant external force [N].
    pub(super) external_force: f64,
    pub(super) tol: Tolerance<STATE_DIM>,
    /// The last accepted point: time [s], state and its energy [J].
    pub(super) last: (f64, State, f64),
}

/// Margin on the numerical error of the energy at the two ends of a step, in error scales.
pub(super) const ENERGY_SLACK: f64 = 10.0;

impl EnergyBound {
    pub(super) fn new(problem: &Problem, tol: Tolerance<STATE_DIM>) -> Self {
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
            external_force: problem.external_force[0].hypot(problem.external_force[1]),
            tol,
            last: (
                problem.t0,
                z,
                Self::energy_of(robot.mass, robot.inertia, &z),
            ),
        }
    }

    pub(super) fn energy_of(mass: f64, inertia: f64, z: &State) -> f64 {
        0.5 * mass * (z[2] * z[2] + z[3] * z[3]) + 0.5 * inertia * z[5] * z[5]
    }

    /// How far the energy could be off at `z` from the integration error [J].
    pub(super) fn slack(&self, z: &State) -> f64 {
        let s = |i: usize| z[i].abs() * self.tol.scale(i, z[i].abs());
        ENERGY_SLACK * (self.mass * (s(2) + s(3)) + self.inertia * s(5))
    }

    /// The most power [W] limbs, wind and the external force `F` can put into the energy while
    /// the body moves from `a` to `b` (the wind's gradient scales it by position: its larger
    /// value at the two ends; `F . v` is taken as at most `|F| (|v_a| + |v_b|)`, which covers
    /// a speed inside the step up to the sum of those at its ends).
    pub(super) fn power_bound(&self, a: &State, b: &State) -> f64 {
        let wind_power = self.wind.map_or(0.0, |(k, speed, g)| {
            let scale = |p: &State| (1.0 + g[0] * p[0] + g[1] * p[1]).max(0.0);
            let v = speed * scale(a).max(scale(b));
            4.0 / 27.0 * k * v * v * v
        });
        let speed = |z: &State| z[2].hypot(z[3]);
        let force_power = self.external_force * (speed(a) + speed(b));
        self.limb_power + wind_power + force_power
    }

    /// Moves to the accepted point `(t, z)`; `Some((gain, bound))` [J] when the energy grew by
    /// more than the limbs and the wind can supply since the last one.
    pub(super) fn step(&mut self, t: f64, z: &State) -> Option<(f64, f64)> {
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

pub(super) struct Recorder<'a> {
    /// Shared with the integrator, so the check at a step's end reuses its limb frame.
    pub(super) dynamics: &'a Dynamics<'a>,
    pub(super) t_eval: Option<&'a [f64]>,
    pub(super) next: usize,
    pub(super) steady: Option<SteadyTracker>,
    pub(super) events: Option<EventWatch>,
    pub(super) energy: EnergyBound,
    /// The row budget of every-step output (`t_eval` `None`).
    pub(super) rows: Option<RowBudget<'a>>,
    /// The feet on the ground at the last accepted point, watched for lift-off and
    /// touch-down on robots of more than three limbs (`None` on three, whose feet never lift
    /// without tipping).
    pub(super) feet: Option<Limbs<bool>>,
    /// Where the run is to restart after a step was cut at a located switch of the feet:
    /// time [s], state, and the length [s] of the step that was cut (the first step tried
    /// after the switch; Hairer's automatic guess from a state just past a start at rest can
    /// fall below `min_step`).
    pub(super) restart: Option<(f64, State, f64)>,
    /// The sensitivities (shape (k, 6)) of the row being pushed, and after a cut those at the
    /// restart.
    pub(super) sensitivities: Vec<State>,
    /// Switches of the feet located so far.
    pub(super) switches: u64,
    pub(super) traj: Trajectory,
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
    fn interpolate_sensitivities(&self, t: f64, out: &mut [State]) {
        self.step.interpolate_sensitivities(t, out);
    }
}

impl Recorder<'_> {
    /// Records the point; false (and the run's status set) when its row cannot be stored.
    pub(super) fn push(&mut self, t: f64, z: State) -> bool {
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
            && traj.limb_rates.try_reserve(1).is_ok()
            && traj
                .sensitivities
                .try_reserve(STATE_DIM * self.sensitivities.len())
                .is_ok();
        if !room {
            let n = self.traj.t.len();
            self.fail(
                Status::OutputTooLarge,
                format!("the memory for output row {n} (t = {t:.6} s) could not be allocated"),
            );
            return false;
        }
        // What Dynamics::snapshot holds at (t, z), without its parts a row does not keep.
        let traj = &mut self.traj;
        traj.t.push(t);
        traj.state.push(z);
        self.dynamics
            .output_row(t, &z, |normal, contacts, angles, rates| {
                traj.normal_forces.push(normal);
                traj.contacts.push(contacts);
                traj.limb_angles.push(angles);
                traj.limb_rates.push(rates);
            });
        for i in 0..STATE_DIM {
            traj.sensitivities
                .extend(self.sensitivities.iter().map(|s| s[i]));
        }
        true
    }

    /// [`Recorder::push`] of the point `(t, z)` of `step`, with its sensitivities.
    fn push_from(&mut self, step: &dyn DenseStep<STATE_DIM>, t: f64, z: State) -> bool {
        if !self.sensitivities.is_empty() {
            step.interpolate_sensitivities(t, &mut self.sensitivities);
        }
        self.push(t, z)
    }

    pub(super) fn fail(&mut self, status: Status, message: String) {
        self.traj.status = status;
        self.traj.message = message;
    }

    /// Sees an accepted step. A step across a lift-off or touch-down is cut at the located
    /// switch, and the run restarts there (the right-hand side's Jacobian jumps at a switch,
    /// so no step of the methods spans one once it is known).
    pub(super) fn observe(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Control {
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
                    self.restart = Some((t, z, step.t_new() - step.t_old()));
                    cut.interpolate_sensitivities(t, &mut self.sensitivities);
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

    /// Records output points of the step; returns a stop status if the step ended badly.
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
                if !self.push_from(step, t, y) {
                    return Control::Stop;
                }
                self.next += 1;
            }
        } else if hit.is_none() && !self.push_from(step, t_new, z) {
            return Control::Stop;
        }
        if let Some(hit) = hit {
            if self.traj.t.last() != Some(&hit.t) && !self.push_from(step, hit.t, hit.state) {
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

    pub(super) fn check(&self, t: f64, z: &State, t_old: f64) -> Option<(Status, String)> {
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
