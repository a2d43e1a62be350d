//! The robot's parameters and its gait: the inputs of the model, with their validation.
//!
//! State `z = [x, y, vx, vy, xi, omega]` (m, m, m/s, m/s, rad, rad/s) in the world frame, z up,
//! angles counter-clockwise. `(x, y)` is the centre of mass. A robot has `N` limbs
//! (`MIN_LIMBS..=MAX_LIMBS`, the paper's has 3); limb `i` (0-based here, 1-based in the paper)
//! is hinged at body angle `beta_i` (default `i * 360 / N` deg) at the hinge radius `R`; its
//! angle `phi_i` is measured CCW from the radial direction.

use crate::dual::Scalar;
use crate::error::{require_finite, require_non_negative, require_positive, InvalidParameter};
pub use crate::limbs::{LimbRows, Limbs, MAX_LIMBS, MIN_LIMBS};
use std::f64::consts::{FRAC_PI_2, PI};

/// Number of limbs of the paper's robot.
pub const N_LIMBS: usize = 3;
/// Dimension of the state vector.
pub const STATE_DIM: usize = 6;
/// The state `[x, y, vx, vy, xi, omega]` (m, m, m/s, m/s, rad, rad/s).
pub type State = [f64; STATE_DIM];

/// Highest harmonic number a gait may use (the servo follows a few times 1 Hz at most).
pub const MAX_HARMONIC: u32 = 64;

/// The body angle [rad] of hinge `i` of `n` equally spaced hinges, `2 pi i / n`.
pub fn symmetric_hinge_angle(i: usize, n: usize) -> f64 {
    2.0 * PI * i as f64 / n as f64
}

/// `(cos a, sin a)` of a hinge angle `a` [rad], exact at the multiples of 30 and 45 deg (where
/// the library's values are a rounding off: `cos(2 pi / 3) = -0.4999999999999998`), so that
/// symmetric hinges are placed exactly symmetrically.
pub fn hinge_direction(a: f64) -> [f64; 2] {
    const HALF_SQRT_3: f64 = 0.866_025_403_784_438_6;
    const HALF_SQRT_2: f64 = std::f64::consts::FRAC_1_SQRT_2;
    let twelfths = a / (PI / 6.0);
    let k = twelfths.round();
    let eighths = a / (PI / 4.0);
    let j = eighths.round();
    let exact = |x: f64, r: f64| (x - r).abs() <= 8.0 * f64::EPSILON * (1.0 + r.abs());
    if exact(twelfths, k) {
        const TABLE: [[f64; 2]; 12] = [
            [1.0, 0.0],
            [HALF_SQRT_3, 0.5],
            [0.5, HALF_SQRT_3],
            [0.0, 1.0],
            [-0.5, HALF_SQRT_3],
            [-HALF_SQRT_3, 0.5],
            [-1.0, 0.0],
            [-HALF_SQRT_3, -0.5],
            [-0.5, -HALF_SQRT_3],
            [0.0, -1.0],
            [0.5, -HALF_SQRT_3],
            [HALF_SQRT_3, -0.5],
        ];
        return TABLE[(k as i64).rem_euclid(12) as usize];
    }
    if exact(eighths, j) {
        const SIGNS: [[f64; 2]; 4] = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
        // j is odd here (the even multiples of 45 deg are multiples of 90 deg, above).
        let s = SIGNS[((j as i64 - 1) / 2).rem_euclid(4) as usize];
        return [s[0] * HALF_SQRT_2, s[1] * HALF_SQRT_2];
    }
    let (s, c) = a.sin_cos();
    [c, s]
}

/// Physical parameters of the robot (SI units). Defaults are the paper's robot
/// ([`Robot::symmetric`] gives it any number of limbs). Every per-limb field has one value per
/// limb, the same number `N` (`MIN_LIMBS..=MAX_LIMBS`) in each.
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// Total mass `M` [kg]. Default 0.888.
    pub mass: f64,
    /// Rotational inertia `J` about the vertical axis through the centre of mass [kg m^2].
    /// Default 1.0e-3: the 0.8 kg central structure as a uniform disc of radius `R`
    /// (`0.5 * 0.8 * 0.05^2`); the 88 g of limbs are neglected, as in the paper.
    pub inertia: f64,
    /// Hinge radius `R` [m]. Default 0.05.
    pub hinge_radius: f64,
    /// Body angles of the hinges `beta_i` [rad], shape (N,): their number is the number of
    /// limbs. Default `2 pi i / N` ([`symmetric_hinge_angle`]).
    pub hinge_angles: Limbs<f64>,
    /// Limb lengths `l_i` [m], shape (N,). Default 0.075 each.
    pub limb_lengths: Limbs<f64>,
    /// Kinetic friction coefficient of each contact `mu_i` [-], shape (N,). Default 0.85 each.
    /// Not used when the run has a [`crate::surface::Surface`], which then gives every contact its
    /// coefficient.
    pub mu: Limbs<f64>,
    /// Relative stiffness `k_i` [-] (> 0) of each foot's vertical support, shape (N,). With
    /// more than three feet on the ground the normal forces are those of a rigid body on
    /// springs of these stiffnesses (the weighted minimum norm `K A^T (A K A^T)^-1 b`); with
    /// three they do not matter. Default 1 each.
    pub support_stiffness: Limbs<f64>,
    /// Friction regularisation speed `eps` [m/s]. Default 1e-6 (the default gait map is then
    /// within 0.03 deg of its Coulomb limit `eps -> 0`). Below `|v| ~ eps` the friction
    /// force grows linearly with slip speed (slope `mu N / eps`), so a smaller `eps` is closer to
    /// Coulomb's law but makes the equations stiffer.
    pub friction_eps: f64,
    /// Gravitational acceleration `g` [m/s^2]. Default 9.81.
    pub gravity: f64,
    /// Offset of the centre of mass from the geometric centre, body frame [m], shape (2,).
    /// Default (0, 0).
    pub com_offset: [f64; 2],
}

impl Default for Robot {
    fn default() -> Self {
        Self::symmetric(N_LIMBS)
    }
}

/// The paper's limb length [m].
pub const PAPER_LIMB_LENGTH: f64 = 0.075;

impl Robot {
    /// The paper's robot with `n` limbs (`MIN_LIMBS..=MAX_LIMBS`, panics otherwise) equally
    /// spaced round the body; mass, inertia, radius, limb length and `mu` are the paper's
    /// whatever `n` is.
    pub fn symmetric(n: usize) -> Self {
        assert!(
            (MIN_LIMBS..=MAX_LIMBS).contains(&n),
            "{n} limbs: {MIN_LIMBS}..={MAX_LIMBS}"
        );
        Self {
            mass: 0.888,
            inertia: 1.0e-3,
            hinge_radius: 0.05,
            hinge_angles: Limbs::from_fn(n, |i| symmetric_hinge_angle(i, n)),
            limb_lengths: Limbs::filled(n, PAPER_LIMB_LENGTH),
            mu: Limbs::filled(n, 0.85),
            support_stiffness: Limbs::filled(n, 1.0),
            friction_eps: 1e-6,
            gravity: 9.81,
            com_offset: [0.0, 0.0],
        }
    }

    /// The number of limbs `N`.
    #[inline]
    pub fn n_limbs(&self) -> usize {
        self.hinge_angles.len()
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("mass", self.mass, "kg")?;
        require_positive("inertia", self.inertia, "kg m^2")?;
        require_positive("hinge_radius", self.hinge_radius, "m")?;
        let n = self.n_limbs();
        if !(MIN_LIMBS..=MAX_LIMBS).contains(&n) {
            return Err(InvalidParameter::new(
                "n_limbs",
                n,
                format!("an integer {MIN_LIMBS}..={MAX_LIMBS}"),
            ));
        }
        let per_limb = [
            ("limb_lengths", &self.limb_lengths),
            ("mu", &self.mu),
            ("support_stiffness", &self.support_stiffness),
        ];
        for (name, values) in per_limb {
            if values.len() != n {
                return Err(InvalidParameter::new(
                    name,
                    format!("{} values", values.len()),
                    format!("one per limb ({n})"),
                ));
            }
        }
        for i in 0..n {
            require_finite(
                &format!("hinge_angles_deg[{i}]"),
                self.hinge_angles[i],
                "rad",
            )?;
            require_positive(&format!("limb_lengths[{i}]"), self.limb_lengths[i], "m")?;
            require_non_negative(&format!("mu[{i}]"), self.mu[i], "-")?;
            require_positive(
                &format!("support_stiffness[{i}]"),
                self.support_stiffness[i],
                "-",
            )?;
        }
        require_positive("friction_eps", self.friction_eps, "m/s")?;
        require_positive("gravity", self.gravity, "m/s^2")?;
        for (i, &c) in self.com_offset.iter().enumerate() {
            require_finite(&format!("com_offset[{i}]"), c, "m")?;
        }
        let offset = self.com_offset[0].hypot(self.com_offset[1]);
        if offset >= self.hinge_radius {
            return Err(InvalidParameter::new(
                "com_offset",
                format!("{offset} m from the centre"),
                "less than hinge_radius from the geometric centre",
            ));
        }
        Ok(())
    }

    /// Hinge positions relative to the centre of mass in the body frame [m], shape (N, 2).
    #[inline]
    pub fn hinges_body(&self) -> Limbs<[f64; 2]> {
        self.hinge_angles.map(|a| {
            let e = hinge_direction(a);
            [
                self.hinge_radius * e[0] - self.com_offset[0],
                self.hinge_radius * e[1] - self.com_offset[1],
            ]
        })
    }

    /// Farthest a contact point can be from the centre of mass [m]: `R + |c| + max l_i`.
    pub fn reach(&self) -> f64 {
        let l = self.limb_lengths.iter().fold(0.0f64, |m, &l| m.max(l));
        self.hinge_radius + self.com_offset[0].hypot(self.com_offset[1]) + l
    }
}

/// Periodic actuation `phi_i(t) = offset_i + a_i sin(2 pi f t + psi_i)` plus any higher
/// harmonics `a_h sin(2 pi k_h f t + psi_h)` on limb `i_h` (a Fourier series; radians inside).
/// Every per-limb field has one value per limb of the robot it drives.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Gait {
    /// Amplitudes `a_i` [rad], shape (N,). `|a_i| + |offset_i| <= pi/2` (the servo's reach).
    pub amplitudes: Limbs<f64>,
    /// Actuation frequency `f` [Hz]. The paper uses 1.
    pub frequency: f64,
    /// Phases `psi_i` [rad], shape (N,).
    pub phases: Limbs<f64>,
    /// Constant angle offsets (servo trim errors) [rad], shape (N,). Zero on a perfect robot.
    pub offsets: Limbs<f64>,
    /// Higher harmonics added to the sinusoids. Default none.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub harmonics: Vec<Harmonic>,
}

/// One term `amplitude sin(2 pi k f t + phase)` of a limb's Fourier series.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Harmonic {
    /// The limb, 0-based (0..N).
    pub limb: usize,
    /// The harmonic number `k` >= 1 (1 adds to the fundamental).
    pub order: u32,
    /// Amplitude [rad].
    pub amplitude: f64,
    /// Phase [rad].
    pub phase: f64,
}

impl Gait {
    /// A gait with zero phases and offsets; amplitudes [rad], shape (N,), frequency [Hz].
    pub fn new(amplitudes: impl Into<Limbs<f64>>, frequency: f64) -> Self {
        let amplitudes = amplitudes.into();
        let n = amplitudes.len();
        Self {
            amplitudes,
            frequency,
            phases: Limbs::filled(n, 0.0),
            offsets: Limbs::filled(n, 0.0),
            harmonics: Vec::new(),
        }
    }

    /// The number of limbs the gait drives.
    #[inline]
    pub fn n_limbs(&self) -> usize {
        self.amplitudes.len()
    }

    /// Checks every field; the error names the first field out of range. The servo's reach
    /// bounds every limb's `|offset| + |a| + sum |a_h|` by 90 deg.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("frequency", self.frequency, "Hz")?;
        let n = self.n_limbs();
        for (name, values) in [("phases_deg", &self.phases), ("offsets_deg", &self.offsets)] {
            if values.len() != n {
                return Err(InvalidParameter::new(
                    name,
                    format!("{} values", values.len()),
                    format!("one per limb, as amplitudes_deg ({n})"),
                ));
            }
        }
        let mut harmonic_reach = [0.0; MAX_LIMBS];
        for (k, h) in self.harmonics.iter().enumerate() {
            if h.limb >= n {
                return Err(InvalidParameter::new(
                    format!("harmonics[{k}].limb"),
                    h.limb + 1,
                    format!("a limb 1..{n}"),
                ));
            }
            if !(1..=MAX_HARMONIC).contains(&h.order) {
                return Err(InvalidParameter::new(
                    format!("harmonics[{k}].order"),
                    h.order,
                    format!("an integer 1..{MAX_HARMONIC}"),
                ));
            }
            require_finite(&format!("harmonics[{k}].amplitude"), h.amplitude, "rad")?;
            require_finite(&format!("harmonics[{k}].phase"), h.phase, "rad")?;
            harmonic_reach[h.limb] += h.amplitude.abs();
        }
        for i in 0..n {
            require_finite(&format!("phases[{i}]"), self.phases[i], "rad")?;
            require_finite(&format!("offsets[{i}]"), self.offsets[i], "rad")?;
            let a = self.amplitudes[i];
            let reach = a.abs() + self.offsets[i].abs() + harmonic_reach[i];
            if !(a.is_finite() && reach <= FRAC_PI_2 + 1e-12) {
                return Err(InvalidParameter::new(
                    format!("amplitudes_deg[{i}]"),
                    format!("{} deg", a.to_degrees()),
                    "a finite amplitude with |amplitude| + |offset| + sum |harmonic amplitudes| <= 90 deg (the servo's reach)",
                ));
            }
        }
        Ok(())
    }

    /// Limb angles and rates at time `t` [s]: `(phi [rad], phidot [rad/s])`, each shape (N,).
    #[inline]
    pub fn angles(&self, t: f64) -> (Limbs<f64>, Limbs<f64>) {
        crate::with_limb_count!(self.n_limbs(), N => {
            let (phi, rate) = self.angles_of::<f64, N>(t);
            (Limbs::from(phi), Limbs::from(rate))
        })
    }

    /// [`Gait::angles`] over any [`Scalar`] (for derivatives with respect to `t`), for a gait of
    /// `N` limbs (panics otherwise).
    #[inline(always)]
    pub fn angles_of<S: Scalar, const N: usize>(&self, t: S) -> ([S; N], [S; N]) {
        let (amplitudes, phases, offsets) = (
            self.amplitudes.array::<N>(),
            self.phases.array::<N>(),
            self.offsets.array::<N>(),
        );
        let w = 2.0 * PI * self.frequency;
        let mut phi = [S::cst(0.0); N];
        let mut phidot = [S::cst(0.0); N];
        let mut sc = (t * w + phases[0]).sin_cos();
        for i in 0..N {
            // Most gaits share one phase: reuse the sine (bit-identical, saves two sin_cos).
            if i > 0 && phases[i] != phases[i - 1] {
                sc = (t * w + phases[i]).sin_cos();
            }
            let (s, c) = sc;
            phi[i] = s * amplitudes[i] + offsets[i];
            phidot[i] = c * (amplitudes[i] * w);
        }
        for h in &self.harmonics {
            let wk = w * h.order as f64;
            let (s, c) = (t * wk + h.phase).sin_cos();
            phi[h.limb] = phi[h.limb] + s * h.amplitude;
            phidot[h.limb] = phidot[h.limb] + c * (h.amplitude * wk);
        }
        (phi, phidot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_phase_shortcut_matches_separate_evaluation() {
        let mut gait = Gait::new([0.2, 0.5, -0.5], 1.3);
        gait.phases = [0.4, 0.4, 0.4].into();
        let (phi, phidot) = gait.angles(0.77);
        let w = 2.0 * PI * 1.3;
        for i in 0..N_LIMBS {
            let arg = w * 0.77 + 0.4;
            assert_eq!(phi[i], gait.amplitudes[i] * arg.sin());
            assert_eq!(phidot[i], gait.amplitudes[i] * w * arg.cos());
        }
    }

    #[test]
    fn validation_names_the_parameter() {
        let bad = Robot {
            mass: -1.0,
            ..Robot::default()
        };
        assert_eq!(bad.validate().unwrap_err().name, "mass");
        let bad = Gait::new([0.0, 1.6, 0.0], 1.0);
        assert_eq!(bad.validate().unwrap_err().name, "amplitudes_deg[1]");
    }
}
