//! Limb kinematics: where the feet are and how fast they move relative to the centre of mass,
//! and the normal forces that hold the body up on them.
//!
//! The contact point of limb `i` is `r_i = x + Rot(xi) h_i + l_i e(xi + beta_i + phi_i)` with
//! `h_i = R e(beta_i) - c` the hinge in the body frame relative to the centre of mass (`c` the
//! centre-of-mass offset, zero on the paper's robot) and `e(a) = (cos a, sin a)`.
//!
//! The normal forces balance the weight with no torque about the centre of mass,
//! `A N = b`, `A = [1 ... 1; dx_1 ... dx_N; dy_1 ... dy_N]`, `b = [M g, 0, 0]`, `d_i = r_i - x`
//! ([`support_of`]). With three feet on the ground that is the paper's 3x3 system; with more it
//! is statically indeterminate and the feet stand on vertical springs of relative stiffness
//! `k_i`: the weighted minimum norm `N = K A^T (A K A^T)^-1 b`. A foot whose force would be
//! negative lifts off (active set), and with three feet left and one of them still pulling
//! the robot tips.
//!
//! The kernels run on arrays of the exact limb count `N`; the public types hold [`Limbs`].

use crate::dual::Scalar;
use crate::params::{Gait, Limbs, Robot, MIN_LIMBS};
use crate::sensitivity::{Perturb, Plain};
use std::f64::consts::PI;

/// The parts of the limbs that do not move: fixed for a robot, computed once per run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Hinges relative to the centre of mass in the body frame `h_i` [m], shape (N, 2).
    pub hinges: Limbs<[f64; 2]>,
    /// Hinge angles `beta_i` [rad], shape (N,).
    pub hinge_angles: Limbs<f64>,
    /// Limb lengths `l_i` [m], shape (N,).
    pub limb_lengths: Limbs<f64>,
    /// Relative support stiffnesses `k_i` [-], shape (N,).
    pub stiffness: Limbs<f64>,
    /// Weight `M g` [N].
    pub weight: f64,
}

impl Body {
    /// The body of `robot`.
    pub fn of(robot: &Robot) -> Self {
        Self {
            hinges: robot.hinges_body(),
            hinge_angles: robot.hinge_angles,
            limb_lengths: robot.limb_lengths,
            stiffness: robot.support_stiffness,
            weight: robot.mass * robot.gravity,
        }
    }

    /// The number of limbs `N`.
    #[inline(always)]
    pub fn n_limbs(&self) -> usize {
        self.hinges.len()
    }
}

/// Contact geometry at one instant, `N` limbs (over `f64` unless differentiated).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactsOf<S, const N: usize> {
    /// Contact points relative to the centre of mass `r_i - x` [m], shape (N, 2).
    pub offset: [[S; 2]; N],
    /// Contact velocities relative to the centre-of-mass velocity `rdot_i - v` [m/s], (N, 2).
    pub relative_velocity: [[S; 2]; N],
}

/// Contact geometry at one instant for any number of limbs [m, m/s], each shape (N, 2): the
/// fields of [`ContactsOf`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contacts {
    pub offset: Limbs<[f64; 2]>,
    pub relative_velocity: Limbs<[f64; 2]>,
}

impl<const N: usize> From<ContactsOf<f64, N>> for Contacts {
    fn from(c: ContactsOf<f64, N>) -> Self {
        Self {
            offset: Limbs::from(c.offset),
            relative_velocity: Limbs::from(c.relative_velocity),
        }
    }
}

/// Contact kinematics for heading `xi` [rad], yaw rate `omega` [rad/s] at time `t` [s].
pub fn contacts(robot: &Robot, gait: &Gait, t: f64, xi: f64, omega: f64) -> Contacts {
    let body = Body::of(robot);
    assert_eq!(
        gait.n_limbs(),
        body.n_limbs(),
        "one gait limb per robot limb"
    );
    crate::with_limb_count!(body.n_limbs(), N => {
        contacts_in::<f64, N>(&body, &limb_frame_of(&body, gait, t), xi, omega).into()
    })
}

/// What the contact kinematics needs from the gait at one instant; it depends on time only, so
/// the Newton iterations of an implicit step (all at one time) compute it once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbFrame<S, const N: usize> {
    /// Limb directions in the body frame `e(beta_i + phi_i)` [-], shape (N, 2).
    pub direction: [[S; 2]; N],
    /// Limb rates `phidot_i` [rad/s], shape (N,).
    pub rate: [S; N],
}

impl<S: Scalar, const N: usize> LimbFrame<S, N> {
    /// The frame of limb angles `phi` [rad] and rates `rate` [rad/s], each shape (N,).
    #[inline(always)]
    pub fn new(body: &Body, phi: [S; N], rate: [S; N]) -> Self {
        let beta = body.hinge_angles.array::<N>();
        // A loop rather than `array::from_fn`, whose closure stays out of line here.
        let mut direction = [[S::cst(0.0); 2]; N];
        for i in 0..N {
            let (s, c) = (phi[i] + beta[i]).sin_cos();
            direction[i] = [c, s];
        }
        LimbFrame { direction, rate }
    }
}

/// The [`LimbFrame`] of `gait` at time `t` [s].
#[inline(always)]
pub fn limb_frame_of<S: Scalar, const N: usize>(body: &Body, gait: &Gait, t: S) -> LimbFrame<S, N> {
    let (phi, rate) = gait.angles_of::<S, N>(t);
    LimbFrame::new(body, phi, rate)
}

/// The body-frame vector `v` rotated into the world frame by a heading of sine `s`, cosine `c`.
#[inline(always)]
fn rotated<S: Scalar>(s: S, c: S, v: [f64; 2]) -> [S; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Hinges relative to the centre of mass in the world frame, `Rot(xi) h_i` [m], shape (N, 2),
/// at heading `xi` [rad]: the hinges [`contacts_in`] places the limbs at.
pub fn hinge_offsets(body: &Body, xi: f64) -> Limbs<[f64; 2]> {
    let (s, c) = Scalar::sin_cos(xi);
    body.hinges.map(|h| rotated(s, c, h))
}

/// Contact kinematics from the limb frame, heading `xi` [rad] and yaw rate `omega` [rad/s].
#[inline(always)]
pub fn contacts_in<S: Scalar, const N: usize>(
    body: &Body,
    frame: &LimbFrame<S, N>,
    xi: S,
    omega: S,
) -> ContactsOf<S, N> {
    contacts_with(body, frame, xi, omega, &Plain)
}

/// [`contacts_in`] with the centre of mass as `params` places it.
#[inline(always)]
pub fn contacts_with<S: Scalar, const N: usize, P: Perturb<S>>(
    body: &Body,
    frame: &LimbFrame<S, N>,
    xi: S,
    omega: S,
    params: &P,
) -> ContactsOf<S, N> {
    let hinges = body.hinges.array::<N>();
    let lengths = body.limb_lengths.array::<N>();
    let (s, c) = xi.sin_cos();
    let zero = S::cst(0.0);
    let mut offset = [[zero; 2]; N];
    let mut relative_velocity = [[zero; 2]; N];
    for i in 0..N {
        let l = lengths[i];
        let h = params.hinge(rotated(s, c, hinges[i]), s, c);
        let u = frame.direction[i];
        let limb = [(c * u[0] - s * u[1]) * l, (s * u[0] + c * u[1]) * l];
        offset[i] = [h[0] + limb[0], h[1] + limb[1]];
        let limb_rate = omega + frame.rate[i];
        relative_velocity[i] = [
            -(omega * h[1]) - limb_rate * limb[1],
            omega * h[0] + limb_rate * limb[0],
        ];
    }
    ContactsOf {
        offset,
        relative_velocity,
    }
}

/// The limb angles `phi_i` [rad], in [-pi, pi), and rates `dphi_i/dt` [rad/s], each shape (N,),
/// that put the feet at `geometry` for heading `xi` [rad] and yaw rate `omega` [rad/s]: the
/// inverse of [`contacts_in`], for measured feet. A foot off its limb's circle gives the
/// direction from its hinge and the rate of its velocity across that direction.
pub fn limbs_from_contacts(
    robot: &Robot,
    xi: f64,
    omega: f64,
    geometry: &Contacts,
) -> (Limbs<f64>, Limbs<f64>) {
    let body = Body::of(robot);
    let hinges = hinge_offsets(&body, xi);
    let mut phi = Limbs::filled(body.n_limbs(), 0.0);
    let mut rate = phi;
    for i in 0..body.n_limbs() {
        let (h, d, v) = (hinges[i], geometry.offset[i], geometry.relative_velocity[i]);
        let limb = [d[0] - h[0], d[1] - h[1]];
        let angle = limb[1].atan2(limb[0]) - xi - body.hinge_angles[i];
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

/// The normal forces and which feet carry them, from [`support_of`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Support<S, const N: usize> {
    /// Normal forces `N_i` [N], shape (N,); zero on a lifted foot.
    pub normal: [S; N],
    /// Whether each foot is on the ground (the active set), shape (N,).
    pub on_ground: [bool; N],
    /// The robot tips: three feet are left and one of them would have to pull (the centre of
    /// mass is outside their triangle); `normal` then holds that three-foot solution, with its
    /// negative force.
    pub tipped: bool,
    /// Zero when the feet on the ground are collinear and the forces undetermined [m^2]: with
    /// three feet twice the signed area of their triangle (the paper's determinant), with more
    /// `2 sqrt(det S) / sum k` of their stiffness-weighted second moment `S` about their
    /// weighted centroid.
    pub determinant: f64,
}

/// How far past zero [N per N of weight] a foot's force (or a lifted foot's depth below the
/// support plane) goes before the foot lifts (or lands): a foot exactly at the switch, whose
/// force rounds to either side of zero, keeps its state instead of alternating.
const SWITCH_TOLERANCE: f64 = 1e-12;

/// Most active-set changes one solve makes before it gives up and keeps the last set (each
/// change moves one foot; a regular case needs at most a few).
const MAX_SUPPORT_CHANGES: usize = 64;

/// The normal forces [N] of a robot of weight `weight` [N] on feet at `d` [m] (relative to
/// the centre of mass, shape (N, 2)) on supports of relative stiffness `stiffness` [-], shape
/// (N,). The feet on the ground are found by an active-set iteration on the values (a foot
/// pulling lifts, the most negative first; a lifted foot that the tilt of the body would push
/// into the ground comes back), which ends at the solution of the convex problem
/// `min sum N_i^2 / k_i` with `A N = b`, `N >= 0` (unilateral springs); the forces are then
/// solved over `S` on that set, so dual numbers carry the exact derivative of the set's
/// smooth branch. Three feet: Cramer's rule, `N_a = M g (d_b x d_c) / det`, the barycentric
/// coordinates of the centre of mass in their triangle (independent of the stiffnesses).
/// More: `N_i = k_i M g (1 / K - (S^-1 c) . (d_i - c))` with `K = sum k`, `c` the weighted
/// centroid of the feet and `S` their weighted second moment about it.
#[inline(always)]
pub fn support_of<S: Scalar, const N: usize>(
    weight: f64,
    stiffness: &[f64; N],
    d: &[[S; 2]; N],
) -> Support<S, N> {
    if N == MIN_LIMBS {
        // Three feet: the square system, whose only alternative to all feet down is tipping.
        let (normal, determinant) = cramer(weight, d, [0, 1, 2]);
        let tipped = normal.iter().any(|n| n.value() < 0.0);
        return Support {
            normal,
            on_ground: [true; N],
            tipped,
            determinant,
        };
    }
    let mut on_ground = [true; N];
    let mut count = N;
    let mut changes = 0;
    loop {
        let (normal, determinant, plane) = solve_on(weight, stiffness, d, &on_ground, count);
        let mut pulling = None;
        let mut lowest = -SWITCH_TOLERANCE * weight;
        for i in 0..N {
            let n = normal[i].value();
            if on_ground[i] && n < lowest {
                (pulling, lowest) = (Some(i), n);
            }
        }
        let mut change = None;
        if let Some(i) = pulling {
            if count == MIN_LIMBS {
                return Support {
                    normal,
                    on_ground,
                    tipped: true,
                    determinant,
                };
            }
            change = Some((i, false));
        } else if count < N {
            let plane = plane.unwrap_or_else(|| cramer_plane(stiffness, d, &on_ground, &normal));
            let mut deepest = SWITCH_TOLERANCE * weight;
            for j in 0..N {
                let p = [d[j][0].value(), d[j][1].value()];
                let depth = plane[0] + plane[1] * p[0] + plane[2] * p[1];
                if !on_ground[j] && depth > deepest {
                    (change, deepest) = (Some((j, true)), depth);
                }
            }
        }
        match change {
            Some((i, on)) if changes < MAX_SUPPORT_CHANGES => {
                on_ground[i] = on;
                count = if on { count + 1 } else { count - 1 };
                changes += 1;
            }
            _ => {
                return Support {
                    normal,
                    on_ground,
                    tipped: false,
                    determinant,
                }
            }
        }
    }
}

/// The forces of the feet `on` (there are `count`, >= 3), their determinant, and for more than
/// three feet the support plane `[delta_0, g_x, g_y]` (values): foot `i` at `d_i` is pressed
/// `delta_0 + g . d_i` [N per unit stiffness] into the ground.
#[inline(always)]
fn solve_on<S: Scalar, const N: usize>(
    weight: f64,
    stiffness: &[f64; N],
    d: &[[S; 2]; N],
    on: &[bool; N],
    count: usize,
) -> ([S; N], f64, Option<[f64; 3]>) {
    let zero = S::cst(0.0);
    if count == 3 {
        let mut k = [0; 3];
        let mut m = 0;
        for i in 0..N {
            if on[i] {
                k[m] = i;
                m += 1;
            }
        }
        let (normal, det) = cramer(weight, d, k);
        return (normal, det, None);
    }
    let mut normal = [zero; N];
    let mut total = 0.0;
    let mut centroid = [zero; 2];
    for i in 0..N {
        if on[i] {
            total += stiffness[i];
            centroid[0] = centroid[0] + d[i][0] * stiffness[i];
            centroid[1] = centroid[1] + d[i][1] * stiffness[i];
        }
    }
    let c = [centroid[0] / total, centroid[1] / total];
    let (mut sxx, mut sxy, mut syy) = (zero, zero, zero);
    for i in 0..N {
        if on[i] {
            let e = [d[i][0] - c[0], d[i][1] - c[1]];
            sxx = sxx + e[0] * e[0] * stiffness[i];
            sxy = sxy + e[0] * e[1] * stiffness[i];
            syy = syy + e[1] * e[1] * stiffness[i];
        }
    }
    let det = sxx * syy - sxy * sxy;
    // u = S^-1 c, scaled by the weight.
    let u = [
        (syy * c[0] - sxy * c[1]) * weight / det,
        (sxx * c[1] - sxy * c[0]) * weight / det,
    ];
    let share = weight / total;
    for i in 0..N {
        if on[i] {
            let e = [d[i][0] - c[0], d[i][1] - c[1]];
            normal[i] = (-(u[0] * e[0] + u[1] * e[1]) + share) * stiffness[i];
        }
    }
    let (uv, cv) = ([u[0].value(), u[1].value()], [c[0].value(), c[1].value()]);
    let plane = [share + uv[0] * cv[0] + uv[1] * cv[1], -uv[0], -uv[1]];
    let determinant = 2.0 * det.value().max(0.0).sqrt() / total;
    (normal, determinant, Some(plane))
}

/// The paper's solve on the three feet `k` (the others carry nothing): Cramer's rule,
/// `N_a = M g (d_b x d_c) / det` with `det = d_a x d_b + d_b x d_c + d_c x d_a` [m^2], `(a, b, c)`
/// cyclic; the forces [N], shape (N,), and `det`.
#[inline(always)]
fn cramer<S: Scalar, const N: usize>(weight: f64, d: &[[S; 2]; N], k: [usize; 3]) -> ([S; N], f64) {
    let (a, b, c) = (d[k[0]], d[k[1]], d[k[2]]);
    let det = cross(a, b) + cross(b, c) + cross(c, a);
    let weight_over_det = S::cst(weight) / det;
    let mut normal = [S::cst(0.0); N];
    normal[k[0]] = weight_over_det * cross(b, c);
    normal[k[1]] = weight_over_det * cross(c, a);
    normal[k[2]] = weight_over_det * cross(a, b);
    (normal, det.value())
}

/// The support plane (as [`solve_on`]'s) through the three feet `on` pressed `N_a / k_a`.
fn cramer_plane<S: Scalar, const N: usize>(
    stiffness: &[f64; N],
    d: &[[S; 2]; N],
    on: &[bool; N],
    normal: &[S; N],
) -> [f64; 3] {
    let feet: Vec<usize> = (0..N).filter(|&i| on[i]).collect();
    let p = |i: usize| [d[i][0].value(), d[i][1].value()];
    let depth = |i: usize| normal[i].value() / stiffness[i];
    let (a, b, c) = (p(feet[0]), p(feet[1]), p(feet[2]));
    let (da, db, dc) = (depth(feet[0]), depth(feet[1]), depth(feet[2]));
    // delta(p) = sum of the barycentric coordinates of p times the corners' depths.
    let det = cross(a, b) + cross(b, c) + cross(c, a);
    let corner = |u: [f64; 2], v: [f64; 2], du: f64| {
        // The barycentric coordinate of the corner opposite u-v: (cross(u, v) + cross(p, u - v)) / det.
        [
            cross(u, v) * du / det,
            (u[1] - v[1]) * du / det,
            -(u[0] - v[0]) * du / det,
        ]
    };
    let (qa, qb, qc) = (corner(b, c, da), corner(c, a, db), corner(a, b, dc));
    [
        qa[0] + qb[0] + qc[0],
        qa[1] + qb[1] + qc[1],
        qa[2] + qb[2] + qc[2],
    ]
}

/// Normal forces `N_i` [N], shape (N,), of `robot` on contacts at `offset` (relative to the
/// centre of mass [m], shape (N, 2)), with the active set and the tipping test of
/// [`support_of`]. Non-finite when the feet on the ground are collinear.
pub fn normal_forces(robot: &Robot, offset: &Limbs<[f64; 2]>) -> Limbs<f64> {
    support(&Body::of(robot), offset).0
}

/// [`support_of`] for any number of limbs: the forces [N], shape (N,), whether the robot
/// tipped, and the determinant [m^2].
pub fn support(body: &Body, offset: &Limbs<[f64; 2]>) -> (Limbs<f64>, bool, f64) {
    assert_eq!(offset.len(), body.n_limbs(), "one contact per limb");
    crate::with_limb_count!(body.n_limbs(), N => {
        let s = support_of::<f64, N>(body.weight, body.stiffness.array::<N>(), offset.array::<N>());
        (Limbs::from(s.normal), s.tipped, s.determinant)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{hinge_direction, symmetric_hinge_angle, MAX_LIMBS};
    use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

    fn lu_normal_forces(robot: &Robot, d: &Limbs<[f64; 2]>) -> [f64; 3] {
        let a = Matrix3::new(
            1.0, 1.0, 1.0, d[0][0], d[1][0], d[2][0], d[0][1], d[1][1], d[2][1],
        );
        let b = Vector3::new(robot.mass * robot.gravity, 0.0, 0.0);
        let n = a.lu().solve(&b).expect("regular");
        [n[0], n[1], n[2]]
    }

    /// The weighted minimum-norm forces on the feet `feet` by nalgebra's SVD pseudo-inverse:
    /// `N = K^(1/2) pinv(A K^(1/2)) b`, and the multipliers `lambda` of the balance
    /// (`N = K A^T lambda`) from an LU solve of `A K A^T lambda = b`.
    fn pseudo_inverse_forces(
        weight: f64,
        k: &[f64],
        d: &[[f64; 2]],
        feet: &[usize],
    ) -> (Vec<f64>, Vector3<f64>) {
        let m = feet.len();
        let a = DMatrix::from_fn(3, m, |r, c| match r {
            0 => 1.0,
            r => d[feet[c]][r - 1],
        });
        let root_k = DMatrix::from_fn(m, m, |r, c| if r == c { k[feet[r]].sqrt() } else { 0.0 });
        let b = DVector::from_vec(vec![weight, 0.0, 0.0]);
        let pinv = (&a * &root_k).pseudo_inverse(1e-14).expect("svd");
        let n = &root_k * pinv * &b;
        let ak = DMatrix::from_fn(3, m, |r, c| a[(r, c)] * k[feet[c]]);
        let g = &ak * a.transpose();
        let g = Matrix3::from_fn(|r, c| g[(r, c)]);
        let lambda = g
            .lu()
            .solve(&Vector3::new(weight, 0.0, 0.0))
            .expect("regular");
        (n.iter().copied().collect(), lambda)
    }

    /// The unilateral-spring forces by enumeration: the set of feet whose minimum-norm forces
    /// are all >= 0 while every other foot stays above the tilted plane (the KKT conditions of
    /// `min sum N^2 / k`, `A N = b`, `N >= 0`), or `None` if no set of three or more has it.
    fn enumerated_support(weight: f64, k: &[f64], d: &[[f64; 2]]) -> Option<Vec<f64>> {
        let n = d.len();
        let mut found = None;
        for mask in 0u32..(1 << n) {
            let feet: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
            if feet.len() < 3 {
                continue;
            }
            let (forces, lambda) = pseudo_inverse_forces(weight, k, d, &feet);
            let tol = 1e-9 * weight;
            let pulls = forces.iter().any(|&f| f < -tol);
            let pressed = (0..n)
                .filter(|i| !feet.contains(i))
                .any(|j| lambda[0] + lambda[1] * d[j][0] + lambda[2] * d[j][1] > tol);
            if !pulls && !pressed {
                let mut all = vec![0.0; n];
                for (f, &i) in forces.iter().zip(&feet) {
                    all[i] = *f;
                }
                found = Some(all);
            }
        }
        found
    }

    /// A small xorshift generator of uniform numbers in [lo, hi).
    fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        lo + (hi - lo) * (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// `n` feet round the centre at angles jittered from equal spacing and radii 0.05..0.13 m,
    /// relative to a centre of mass at `com` [m].
    fn random_feet(seed: &mut u64, n: usize, com: [f64; 2]) -> Limbs<[f64; 2]> {
        Limbs::from_fn(n, |i| {
            let a = symmetric_hinge_angle(i, n) + uniform(seed, -0.3, 0.3) / n as f64;
            let r = uniform(seed, 0.05, 0.13);
            [r * a.cos() - com[0], r * a.sin() - com[1]]
        })
    }

    fn balance_error(weight: f64, normal: &[f64], d: &[[f64; 2]]) -> f64 {
        let mut sums = [-weight, 0.0, 0.0];
        for (n, d) in normal.iter().zip(d) {
            sums[0] += n;
            sums[1] += n * d[0];
            sums[2] += n * d[1];
        }
        sums[0].abs() / weight + sums[1].hypot(sums[2]) / weight
    }

    #[test]
    fn minimum_norm_forces_match_the_pseudo_inverse_and_balance_for_every_limb_count() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let weight = 0.888 * 9.81;
        for n in MIN_LIMBS..=MAX_LIMBS {
            for trial in 0..40 {
                let d = random_feet(&mut seed, n, [0.0, 0.0]);
                let k: Vec<f64> = (0..n)
                    .map(|_| {
                        if trial % 2 == 0 {
                            1.0
                        } else {
                            uniform(&mut seed, 0.5, 2.0)
                        }
                    })
                    .collect();
                let body_k = Limbs::from_slice(&k).unwrap();
                let body = Body {
                    hinges: d,
                    hinge_angles: Limbs::filled(n, 0.0),
                    limb_lengths: Limbs::filled(n, 0.075),
                    stiffness: body_k,
                    weight,
                };
                let (normal, tipped, det) = support(&body, &d);
                assert!(!tipped && det > 0.0, "n {n} trial {trial}");
                let all: Vec<usize> = (0..n).collect();
                let (reference, _) = pseudo_inverse_forces(weight, &k, &d, &all);
                if reference.iter().all(|&f| f > 0.0) {
                    for i in 0..n {
                        assert!(
                            (normal[i] - reference[i]).abs() < 1e-11 * weight,
                            "n {n} trial {trial} foot {i}: {} vs {}",
                            normal[i],
                            reference[i]
                        );
                    }
                }
                assert!(
                    balance_error(weight, &normal, &d) < 1e-12,
                    "n {n} trial {trial}"
                );
            }
        }
    }

    #[test]
    fn lift_off_gives_the_unilateral_spring_solution() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let weight = 0.888 * 9.81;
        let mut lifted_cases = 0;
        let mut tipped_cases = 0;
        for n in 4..=8 {
            for trial in 0..60 {
                // The centre of mass well off the centre: some feet lift, some robots tip.
                let r = uniform(&mut seed, 0.0, 0.11);
                let a = uniform(&mut seed, 0.0, 6.3);
                let d = random_feet(&mut seed, n, [r * a.cos(), r * a.sin()]);
                let k: Vec<f64> = (0..n).map(|_| uniform(&mut seed, 0.5, 2.0)).collect();
                let body = Body {
                    hinges: d,
                    hinge_angles: Limbs::filled(n, 0.0),
                    limb_lengths: Limbs::filled(n, 0.075),
                    stiffness: Limbs::from_slice(&k).unwrap(),
                    weight,
                };
                let (normal, tipped, _) = support(&body, &d);
                match enumerated_support(weight, &k, &d) {
                    Some(reference) => {
                        assert!(!tipped, "n {n} trial {trial}: tipped, {reference:?}");
                        for i in 0..n {
                            assert!(
                                (normal[i] - reference[i]).abs() < 1e-9 * weight,
                                "n {n} trial {trial} foot {i}: {normal:?} vs {reference:?}"
                            );
                        }
                        assert!(normal.iter().all(|&f| f >= -1e-12 * weight));
                        assert!(balance_error(weight, &normal, &d) < 1e-12);
                        if normal.contains(&0.0) {
                            lifted_cases += 1;
                        }
                    }
                    None => {
                        assert!(tipped, "n {n} trial {trial}: {normal:?}");
                        tipped_cases += 1;
                    }
                }
            }
        }
        // Both outcomes were exercised.
        assert!(
            lifted_cases > 30 && tipped_cases > 10,
            "{lifted_cases} {tipped_cases}"
        );
    }

    #[test]
    fn a_robot_leaning_over_one_foot_lifts_the_far_feet_and_keeps_its_balance() {
        // Six short limbs (feet 6 cm from the centre), straight, the centre of mass 4.5 cm
        // towards limb 1: past half the feet's radius, so the feet across from it lift.
        let robot = Robot {
            com_offset: [0.045, 0.0],
            limb_lengths: Limbs::filled(6, 0.01),
            ..Robot::symmetric(6)
        };
        let gait = Gait::new([0.0; 6], 1.0);
        let c = contacts(&robot, &gait, 0.0, 0.0, 0.0);
        let body = Body::of(&robot);
        let (normal, tipped, _) = support(&body, &c.offset);
        assert!(!tipped);
        let weight = robot.mass * robot.gravity;
        assert!(
            balance_error(weight, &normal, &c.offset) < 1e-12,
            "{normal:?}"
        );
        assert_eq!(normal[3], 0.0, "the foot across lifts: {normal:?}");
        assert!(normal[0] > normal[1] && normal[1] > 0.0, "{normal:?}");
        // Symmetric about the x axis.
        assert!((normal[1] - normal[5]).abs() < 1e-12 * weight);
        assert!((normal[2] - normal[4]).abs() < 1e-12 * weight);
        let k = [1.0; 6];
        let reference = enumerated_support(weight, &k, &c.offset).expect("stands");
        for i in 0..6 {
            assert!(
                (normal[i] - reference[i]).abs() < 1e-9 * weight,
                "{normal:?} {reference:?}"
            );
        }
        // All feet down with the centre of mass at the centre; tipped beyond the feet.
        let centred = contacts(&Robot::symmetric(6), &gait, 0.0, 0.0, 0.0);
        let (normal, _, _) = support(&Body::of(&Robot::symmetric(6)), &centred.offset);
        assert!(normal
            .iter()
            .all(|&f| (f - weight / 6.0).abs() < 1e-12 * weight));
        let far = Limbs::from_fn(6, |i| [c.offset[i][0] - 0.1, c.offset[i][1]]);
        assert!(support(&body, &far).1);
    }

    #[test]
    fn hinge_directions_are_exact_at_the_symmetric_angles() {
        for n in MIN_LIMBS..=MAX_LIMBS {
            let mut sum = [0.0f64; 2];
            for i in 0..n {
                let a = symmetric_hinge_angle(i, n);
                let e = hinge_direction(a);
                assert!((e[0] - a.cos()).abs() < 1e-15 && (e[1] - a.sin()).abs() < 1e-15);
                assert!((e[0].hypot(e[1]) - 1.0).abs() < 1e-15);
                sum = [sum[0] + e[0], sum[1] + e[1]];
            }
            assert!(sum[0].abs() + sum[1].abs() < 1e-15, "n {n}: {sum:?}");
            // Exact table values: the hinges of 3, 4 and 6 limbs sum to zero exactly.
            if [3, 4, 6].contains(&n) {
                assert_eq!(sum[0].abs() + sum[1].abs(), 0.0, "n {n}: {sum:?}");
            }
        }
        assert_eq!(
            hinge_direction(2.0 * PI / 3.0),
            [-0.5, 0.866_025_403_784_438_6]
        );
        assert_eq!(
            hinge_direction(-PI / 4.0)[1],
            -std::f64::consts::FRAC_1_SQRT_2
        );
        assert_eq!(hinge_direction(0.3), [0.3f64.cos(), 0.3f64.sin()]);
    }

    /// A robot with its centre of mass off the centre and a gait of three amplitudes and phases.
    fn off_centre() -> (Robot, Gait) {
        let robot = Robot {
            com_offset: [0.01, -0.007],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.3, -0.5, 0.9], 1.0);
        gait.phases = [0.0, 1.0, 2.0].into();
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
            for i in 0..3 {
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
        for &n in normal_forces(&robot, &c.offset).iter() {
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
        gait.phases = [0.1, 0.2, 0.3].into();
        let (t, xi, omega, h) = (0.21, 0.8, 1.7, 1e-6);
        let at = |s: f64| contacts(&robot, &gait, t + s, xi + omega * s, omega).offset;
        let (plus, minus) = (at(h), at(-h));
        let c = contacts(&robot, &gait, t, xi, omega);
        for i in 0..3 {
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
            for i in 0..3 {
                assert!((phi[i] - phi_gait[i]).abs() < 1e-12, "t {t} limb {i}");
                assert!((rate[i] - rate_gait[i]).abs() < 1e-10, "t {t} limb {i}");
            }
            // The hinges are where the limbs start: a limb length from each foot.
            let hinges = hinge_offsets(&Body::of(&robot), xi);
            for i in 0..3 {
                let d = [c.offset[i][0] - hinges[i][0], c.offset[i][1] - hinges[i][1]];
                assert!((d[0].hypot(d[1]) - robot.limb_lengths[i]).abs() < 1e-15);
            }
        }
    }
}
