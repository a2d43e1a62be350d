//! Robots of more than three limbs: symmetry, force balance, located lift-off and tipping.

use super::*;
use crate::params::{Limbs, MAX_LIMBS};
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

/// Two cycles of a four-limb robot whose far foot lifts and lands: feet 8 cm out, the centre
/// of mass 4.5 cm towards limb 1 and `lateral` [m] aside (past the 4 cm where the foot across
/// lifts at rest); the side limbs swinging towards and away from it land and lift it again
/// each cycle.
pub(super) fn switching_four_limbs(lateral: f64) -> Problem {
    let mut robot = Robot::symmetric(4);
    robot.limb_lengths = Limbs::filled(4, 0.03);
    robot.com_offset = [0.045, lateral];
    robot.friction_eps = 1e-3;
    let gait = Gait::new(
        Limbs::from_fn(4, |i| [0.0f64, 60.0, 0.0, -60.0][i].to_radians()),
        1.0,
    );
    Problem::new(robot, gait, 2.0)
}

#[test]
fn lift_off_and_touch_down_are_located_and_the_run_restarts_there() {
    let p = switching_four_limbs(0.0);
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
fn a_run_that_starts_exactly_at_a_switch_of_the_feet_runs() {
    // The robot above; the run starts at rest at the instant, bisected to 1e-13 s, where a
    // foot lifts or lands (the far foot's force is zero there, to rounding).
    let mut robot = Robot::symmetric(4);
    robot.limb_lengths = Limbs::filled(4, 0.03);
    robot.com_offset = [0.045, 0.0];
    robot.friction_eps = 1e-3;
    let gait = Gait::new(
        Limbs::from_fn(4, |i| [0.0f64, 60.0, 0.0, -60.0][i].to_radians()),
        1.0,
    );
    let d = Dynamics::new(&robot, &gait, None);
    let rest = [0.0; STATE_DIM];
    let feet = |t: f64| d.support_at(t, &rest).on_ground;
    let first = feet(0.0);
    let mut hi = (1..=400)
        .map(|j| j as f64 * 0.0025)
        .find(|&t| feet(t) != first)
        .expect("a switch within one cycle");
    let mut lo = hi - 0.0025;
    while hi - lo > 1e-13 {
        let mid = 0.5 * (lo + hi);
        if feet(mid) == first {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    for t0 in [lo, hi] {
        let mut p = Problem::new(robot.clone(), gait.clone(), t0 + 1.0);
        p.t0 = t0;
        let traj = simulate(&p, &SolverOptions::default()).unwrap();
        assert_eq!(traj.status, Status::Success, "t0 {t0}: {}", traj.message);
        assert!((traj.t_final - (t0 + 1.0)).abs() < 1e-12);
    }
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
