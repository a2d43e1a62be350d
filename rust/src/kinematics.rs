//! Limb kinematics: where the feet are and how fast they move relative to the centre of mass,
//! and the normal forces that hold the body up on them.
//!
//! The contact point of limb `i` is `r_i = x + Rot(xi) h_i + l e(xi + beta_i + phi_i)` with
//! `h_i = R e(beta_i) - c` the hinge in the body frame relative to the centre of mass (`c` the
//! centre-of-mass offset, zero on the paper's robot) and `e(a) = (cos a, sin a)`. The normal
//! forces solve the paper's 3x3 balance (vertical force, no torque about the centre of mass).

use crate::dual::Scalar;
use crate::params::{Gait, Robot, HINGE_ANGLES, N_LIMBS};
use std::f64::consts::PI;

/// Contact geometry at one instant (over `f64` unless differentiated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contacts<S = f64> {
    /// Contact points relative to the centre of mass `r_i - x` [m], shape (3, 2).
    pub offset: [[S; 2]; N_LIMBS],
    /// Contact velocities relative to the centre-of-mass velocity `rdot_i - v` [m/s], (3, 2).
    pub relative_velocity: [[S; 2]; N_LIMBS],
}

/// Contact kinematics for heading `xi` [rad], yaw rate `omega` [rad/s] at time `t` [s].
#[inline]
pub fn contacts(robot: &Robot, gait: &Gait, t: f64, xi: f64, omega: f64) -> Contacts {
    contacts_of(robot, gait, t, xi, omega)
}

/// [`contacts`] over any [`Scalar`].
#[inline(always)]
pub fn contacts_of<S: Scalar>(robot: &Robot, gait: &Gait, t: S, xi: S, omega: S) -> Contacts<S> {
    contacts_in(robot, &limb_frame_of(gait, t), xi, omega)
}

/// What the contact kinematics needs from the gait at one instant; it depends on time only, so
/// the Newton iterations of an implicit step (all at one time) compute it once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbFrame<S = f64> {
    /// Limb directions in the body frame `e(beta_i + phi_i)` [-], shape (3, 2).
    pub direction: [[S; 2]; N_LIMBS],
    /// Limb rates `phidot_i` [rad/s], shape (3,).
    pub rate: [S; N_LIMBS],
}

impl<S: Scalar> LimbFrame<S> {
    /// The frame of limb angles `phi` [rad] and rates `rate` [rad/s], each shape (3,).
    #[inline(always)]
    pub fn new(phi: [S; N_LIMBS], rate: [S; N_LIMBS]) -> Self {
        let direction = std::array::from_fn(|i| {
            let (s, c) = (phi[i] + HINGE_ANGLES[i]).sin_cos();
            [c, s]
        });
        LimbFrame { direction, rate }
    }
}

/// The [`LimbFrame`] of `gait` at time `t` [s].
#[inline(always)]
pub fn limb_frame_of<S: Scalar>(gait: &Gait, t: S) -> LimbFrame<S> {
    let (phi, rate) = gait.angles_of(t);
    LimbFrame::new(phi, rate)
}

/// The body-frame vector `v` rotated into the world frame by a heading of sine `s`, cosine `c`.
#[inline(always)]
fn rotated<S: Scalar>(s: S, c: S, v: [f64; 2]) -> [S; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Hinges relative to the centre of mass in the world frame, `Rot(xi) h_i` [m], shape (3, 2),
/// at heading `xi` [rad]: the hinges [`contacts_in`] places the limbs at.
pub fn hinge_offsets(robot: &Robot, xi: f64) -> [[f64; 2]; N_LIMBS] {
    let (s, c) = Scalar::sin_cos(xi);
    robot.hinges_body().map(|h| rotated(s, c, h))
}

/// Contact kinematics from the limb frame, heading `xi` [rad] and yaw rate `omega` [rad/s].
#[inline(always)]
pub fn contacts_in<S: Scalar>(robot: &Robot, frame: &LimbFrame<S>, xi: S, omega: S) -> Contacts<S> {
    let hinges = robot.hinges_body();
    let (s, c) = xi.sin_cos();
    let l = robot.limb_length;
    let zero = S::cst(0.0);
    let mut offset = [[zero; 2]; N_LIMBS];
    let mut relative_velocity = [[zero; 2]; N_LIMBS];
    for i in 0..N_LIMBS {
        let h = rotated(s, c, hinges[i]);
        let u = frame.direction[i];
        let limb = [(c * u[0] - s * u[1]) * l, (s * u[0] + c * u[1]) * l];
        offset[i] = [h[0] + limb[0], h[1] + limb[1]];
        let limb_rate = omega + frame.rate[i];
        relative_velocity[i] = [
            -(omega * h[1]) - limb_rate * limb[1],
            omega * h[0] + limb_rate * limb[0],
        ];
    }
    Contacts {
        offset,
        relative_velocity,
    }
}

/// The limb angles `phi_i` [rad], in [-pi, pi), and rates `dphi_i/dt` [rad/s], each shape (3,),
/// that put the feet at `geometry` for heading `xi` [rad] and yaw rate `omega` [rad/s]: the
/// inverse of [`contacts_in`], for measured feet. A foot off its limb's circle gives the
/// direction from its hinge and the rate of its velocity across that direction.
pub fn limbs_from_contacts(
    robot: &Robot,
    xi: f64,
    omega: f64,
    geometry: &Contacts,
) -> ([f64; N_LIMBS], [f64; N_LIMBS]) {
    let hinges = hinge_offsets(robot, xi);
    let mut phi = [0.0; N_LIMBS];
    let mut rate = [0.0; N_LIMBS];
    for i in 0..N_LIMBS {
        let (h, d, v) = (hinges[i], geometry.offset[i], geometry.relative_velocity[i]);
        let limb = [d[0] - h[0], d[1] - h[1]];
        let angle = limb[1].atan2(limb[0]) - xi - HINGE_ANGLES[i];
        phi[i] = (angle + PI).rem_euclid(2.0 * PI) - PI;
        // The foot's velocity less the body's rotation at the hinge is the limb's swing,
        // (omega + dphi/dt) times the limb turned by 90 deg.
        let swing = [v[0] + omega * h[1], v[1] - omega * h[0]];
        rate[i] = cross(limb, swing) / (limb[0] * limb[0] + limb[1] * limb[1]) - omega;
    }
    (phi, rate)
}

#[inline(always)]
fn cross<S: Scalar>(a: [S; 2], b: [S; 2]) -> S {
    a[0] * b[1] - a[1] * b[0]
}

/// Twice the signed area of the contact triangle: the determinant of the paper's 3x3 system
/// [m^2]. Zero when the contacts are collinear and the normal forces are undetermined.
#[inline]
pub fn contact_determinant(offset: &[[f64; 2]; N_LIMBS]) -> f64 {
    contact_determinant_of(offset)
}

#[inline(always)]
fn contact_determinant_of<S: Scalar>(offset: &[[S; 2]; N_LIMBS]) -> S {
    cross(offset[0], offset[1]) + cross(offset[1], offset[2]) + cross(offset[2], offset[0])
}

/// Normal forces `N_i` [N], shape (3,), from the paper's system
/// `[1 1 1; dx_1 dx_2 dx_3; dy_1 dy_2 dy_3] N = [M g, 0, 0]` with `d_i = r_i - x`,
/// solved in closed form (Cramer's rule): `N_i = M g (d_j x d_k) / det`, `(i, j, k)` cyclic,
/// i.e. `M g` times the barycentric coordinates of the centre of mass in the contact triangle.
/// Returns non-finite values when the system is singular; see [`contact_determinant`].
#[inline]
pub fn normal_forces(robot: &Robot, offset: &[[f64; 2]; N_LIMBS]) -> [f64; N_LIMBS] {
    normal_forces_of(robot, offset)
}

/// [`normal_forces`] over any [`Scalar`].
#[inline(always)]
pub fn normal_forces_of<S: Scalar>(robot: &Robot, offset: &[[S; 2]; N_LIMBS]) -> [S; N_LIMBS] {
    let weight_over_det = S::cst(robot.mass * robot.gravity) / contact_determinant_of(offset);
    [
        weight_over_det * cross(offset[1], offset[2]),
        weight_over_det * cross(offset[2], offset[0]),
        weight_over_det * cross(offset[0], offset[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    fn lu_normal_forces(robot: &Robot, d: &[[f64; 2]; N_LIMBS]) -> [f64; N_LIMBS] {
        let a = Matrix3::new(
            1.0, 1.0, 1.0, d[0][0], d[1][0], d[2][0], d[0][1], d[1][1], d[2][1],
        );
        let b = Vector3::new(robot.mass * robot.gravity, 0.0, 0.0);
        let n = a.lu().solve(&b).expect("regular");
        [n[0], n[1], n[2]]
    }

    /// A robot with its centre of mass off the centre and a gait of three amplitudes and phases.
    fn off_centre() -> (Robot, Gait) {
        let robot = Robot {
            com_offset: [0.01, -0.007],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.3, -0.5, 0.9], 1.0);
        gait.phases = [0.0, 1.0, 2.0];
        (robot, gait)
    }

    #[test]
    fn closed_form_normal_forces_match_lu_solve_and_balance() {
        let (robot, gait) = off_centre();
        for k in 0..100 {
            let t = k as f64 * 0.0137;
            let xi = k as f64 * 0.31;
            let c = contacts(&robot, &gait, t, xi, 0.2);
            let n = normal_forces(&robot, &c.offset);
            let lu = lu_normal_forces(&robot, &c.offset);
            let weight = robot.mass * robot.gravity;
            let mut torque = [0.0, 0.0];
            for i in 0..N_LIMBS {
                assert!((n[i] - lu[i]).abs() < 1e-12 * weight, "{n:?} {lu:?}");
                torque[0] += n[i] * c.offset[i][0];
                torque[1] += n[i] * c.offset[i][1];
            }
            assert!((n.iter().sum::<f64>() - weight).abs() < 1e-12 * weight);
            assert!(torque[0].abs() < 1e-12 && torque[1].abs() < 1e-12);
        }
    }

    #[test]
    fn straight_limbs_share_the_weight_equally() {
        let robot = Robot::default();
        let c = contacts(&robot, &Gait::new([0.0; 3], 1.0), 0.0, 0.7, 0.0);
        for n in normal_forces(&robot, &c.offset) {
            assert!((n - robot.mass * robot.gravity / 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn contact_velocity_is_the_time_derivative_of_contact_position() {
        let robot = Robot {
            com_offset: [0.004, 0.002],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.4, -0.2, 0.5], 1.3);
        gait.phases = [0.1, 0.2, 0.3];
        let (t, xi, omega, h) = (0.21, 0.8, 1.7, 1e-6);
        let at = |s: f64| contacts(&robot, &gait, t + s, xi + omega * s, omega).offset;
        let (plus, minus) = (at(h), at(-h));
        let c = contacts(&robot, &gait, t, xi, omega);
        for i in 0..N_LIMBS {
            for j in 0..2 {
                let fd = (plus[i][j] - minus[i][j]) / (2.0 * h);
                assert!(
                    (fd - c.relative_velocity[i][j]).abs() < 1e-7,
                    "limb {i} axis {j}"
                );
            }
        }
    }

    #[test]
    fn limbs_from_contacts_inverts_the_contact_kinematics() {
        let (robot, gait) = off_centre();
        for k in 0..50 {
            let (t, xi, omega) = (
                k as f64 * 0.037,
                k as f64 * 0.9 - 20.0,
                2.0 - k as f64 * 0.1,
            );
            let c = contacts(&robot, &gait, t, xi, omega);
            let (phi, rate) = limbs_from_contacts(&robot, xi, omega, &c);
            let (phi_gait, rate_gait) = gait.angles(t);
            for i in 0..N_LIMBS {
                assert!((phi[i] - phi_gait[i]).abs() < 1e-12, "t {t} limb {i}");
                assert!((rate[i] - rate_gait[i]).abs() < 1e-10, "t {t} limb {i}");
            }
            // The hinges are where the limbs start: a limb length from each foot.
            let hinges = hinge_offsets(&robot, xi);
            for i in 0..N_LIMBS {
                let d = [c.offset[i][0] - hinges[i][0], c.offset[i][1] - hinges[i][1]];
                assert!((d[0].hypot(d[1]) - robot.limb_length).abs() < 1e-15);
            }
        }
    }
}
