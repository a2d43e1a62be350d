//! Terminal events located on the continuous extension, and the steady-state test.

use crate::error::{require_finite, require_positive, InvalidParameter};
use crate::params::{State, STATE_DIM};
use crate::solver::DenseStep;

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
    pub(super) fn value(&self, t: f64, z: &State) -> f64 {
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
pub(super) struct EventWatch {
    pub(super) events: Vec<Event>,
    /// Each event function's value at the last step end (NaN: not armed yet, it was already
    /// true at the start).
    pub(super) last: Vec<f64>,
}

impl EventWatch {
    pub(super) fn new(events: &[Event], t0: f64, z0: &State) -> Self {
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
    pub(super) fn check(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Option<EventHit> {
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
pub(super) struct SteadyTracker {
    pub(super) settings: SteadyState,
    /// Start of the run [s]: cycles are counted from it.
    pub(super) t0: f64,
    pub(super) period: f64,
    /// Index of the next cycle boundary.
    pub(super) next: u32,
    pub(super) last_boundary: State,
    /// Body-frame displacement [m] and heading change [rad] of the last cycle.
    pub(super) last_motion: Option<([f64; 2], f64)>,
}

impl SteadyTracker {
    /// Feeds the accepted step; the index of the cycle boundary where the motion repeats.
    pub(super) fn update(&mut self, step: &dyn DenseStep<STATE_DIM>) -> Option<u32> {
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
