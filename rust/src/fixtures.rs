//! The paper's reference problems, shared by the tests and the benchmarks.

use crate::params::{Gait, Robot};
use crate::simulate::Problem;

/// Degrees to radians for three amplitudes or phases.
pub fn deg3(a: [f64; 3]) -> [f64; 3] {
    a.map(f64::to_radians)
}

/// Translation gait `(0, 30, -30)` deg at 1 Hz on the default robot, from rest, for `cycles` s.
pub fn translation(cycles: usize) -> Problem {
    Problem::new(
        Robot::default(),
        Gait::new(deg3([0.0, 30.0, -30.0]), 1.0),
        cycles as f64,
    )
}

/// Rotation gait `(30, 30, 30)` deg with phases `(0, 120, 240)` deg at 1 Hz, for `cycles` s.
pub fn rotation(cycles: usize) -> Problem {
    let mut gait = Gait::new(deg3([30.0, 30.0, 30.0]), 1.0);
    gait.phases = deg3([0.0, 120.0, 240.0]).into();
    Problem::new(Robot::default(), gait, cycles as f64)
}

/// Omnidirectional gait `(alpha, 30, -30)` deg at 1 Hz on the default robot, for `cycles` s.
pub fn omnidirectional(alpha_deg: f64, cycles: usize) -> Problem {
    Problem::new(
        Robot::default(),
        Gait::new(deg3([alpha_deg, 30.0, -30.0]), 1.0),
        cycles as f64,
    )
}

/// [`omnidirectional`] with friction regularisation `eps` [m/s]: the stiff regime for small eps.
pub fn omnidirectional_eps(alpha_deg: f64, eps: f64, cycles: usize) -> Problem {
    let mut p = omnidirectional(alpha_deg, cycles);
    p.robot.friction_eps = eps;
    p
}

/// Output times at every cycle boundary `0, 1/f, ..., cycles/f` [s].
pub fn cycle_times(cycles: usize, frequency: f64) -> Vec<f64> {
    (0..=cycles).map(|k| k as f64 / frequency).collect()
}

/// Every parameter a three-limb run can be differentiated by
/// ([`crate::sensitivity::Parameter::from_name`]), those a fit of a robot's imperfections
/// needs first: one mu, the servo gains and offsets, the external force.
pub const THREE_LIMB_PARAMETERS: [&str; 18] = [
    "mu",
    "gain_0",
    "gain_1",
    "gain_2",
    "offset_0",
    "offset_1",
    "offset_2",
    "force_x",
    "force_y",
    "mu_0",
    "mu_1",
    "mu_2",
    "friction_eps",
    "mass",
    "inertia",
    "com_offset_x",
    "com_offset_y",
    "cd_area_m2",
];
