//! The robot's parameters and its gait: the inputs of the model, with their validation.
//!
//! State `z = [x, y, vx, vy, xi, omega]` (m, m, m/s, m/s, rad, rad/s) in the world frame, z up,
//! angles counter-clockwise. `(x, y)` is the centre of mass. Limb `i` (0-based here, 1-based in
//! the paper) is hinged at body angle `beta_i = i * 120 deg` at the hinge radius `R`; its angle
//! `phi_i` is measured CCW from the radial direction.

use crate::dual::Scalar;
use crate::error::{require_finite, require_non_negative, require_positive, InvalidParameter};
use std::f64::consts::{FRAC_PI_2, PI};

/// Number of limbs.
pub const N_LIMBS: usize = 3;
/// Dimension of the state vector.
pub const STATE_DIM: usize = 6;
/// The state `[x, y, vx, vy, xi, omega]` (m, m, m/s, m/s, rad, rad/s).
pub type State = [f64; STATE_DIM];
/// Body angles of the hinges `beta_i` [rad], shape (3,).
pub const HINGE_ANGLES: [f64; N_LIMBS] = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];
/// `cos(beta_i)` and `sin(beta_i)` as exact constants (LLVM does not fold `cos(2 pi / 3)`).
const HINGE_COS: [f64; N_LIMBS] = [1.0, -0.5, -0.5];
const HINGE_SIN: [f64; N_LIMBS] = [0.0, 0.866_025_403_784_438_6, -0.866_025_403_784_438_6];

/// Highest harmonic number a gait may use (the servo follows a few times 1 Hz at most).
pub const MAX_HARMONIC: u32 = 64;

/// Physical parameters of the robot (SI units). Defaults are the paper's robot.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Robot {
    /// Total mass `M` [kg]. Default 0.888.
    pub mass: f64,
    /// Rotational inertia `J` about the vertical axis through the centre of mass [kg m^2].
    /// Default 1.0e-3: the 0.8 kg central structure as a uniform disc of radius `R`
    /// (`0.5 * 0.8 * 0.05^2`); the 88 g of limbs are neglected, as in the paper.
    pub inertia: f64,
    /// Hinge radius `R` [m]. Default 0.05.
    pub hinge_radius: f64,
    /// Limb length `l` [m]. Default 0.075.
    pub limb_length: f64,
    /// Kinetic friction coefficient of each contact `mu_i` [-], shape (3,). Default 0.85 each.
    /// Not used when the run has a [`crate::surface::Surface`], which then gives every contact its
    /// coefficient.
    pub mu: [f64; N_LIMBS],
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
        Self {
            mass: 0.888,
            inertia: 1.0e-3,
            hinge_radius: 0.05,
            limb_length: 0.075,
            mu: [0.85; N_LIMBS],
            friction_eps: 1e-6,
            gravity: 9.81,
            com_offset: [0.0, 0.0],
        }
    }
}

impl Robot {
    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("mass", self.mass, "kg")?;
        require_positive("inertia", self.inertia, "kg m^2")?;
        require_positive("hinge_radius", self.hinge_radius, "m")?;
        require_positive("limb_length", self.limb_length, "m")?;
        for (i, &mu) in self.mu.iter().enumerate() {
            require_non_negative(&format!("mu[{i}]"), mu, "-")?;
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

    /// Hinge positions relative to the centre of mass in the body frame [m], shape (3, 2).
    #[inline]
    pub fn hinges_body(&self) -> [[f64; 2]; N_LIMBS] {
        let mut h = [[0.0; 2]; N_LIMBS];
        for (i, hi) in h.iter_mut().enumerate() {
            *hi = [
                self.hinge_radius * HINGE_COS[i] - self.com_offset[0],
                self.hinge_radius * HINGE_SIN[i] - self.com_offset[1],
            ];
        }
        h
    }

    /// Farthest a contact point can be from the centre of mass [m]: `R + |c| + l`.
    pub fn reach(&self) -> f64 {
        self.hinge_radius + self.com_offset[0].hypot(self.com_offset[1]) + self.limb_length
    }
}

/// Periodic actuation `phi_i(t) = offset_i + a_i sin(2 pi f t + psi_i)` plus any higher
/// harmonics `a_h sin(2 pi k_h f t + psi_h)` on limb `i_h` (a Fourier series; radians inside).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Gait {
    /// Amplitudes `a_i` [rad], shape (3,). `|a_i| + |offset_i| <= pi/2` (the servo's reach).
    pub amplitudes: [f64; N_LIMBS],
    /// Actuation frequency `f` [Hz]. The paper uses 1.
    pub frequency: f64,
    /// Phases `psi_i` [rad], shape (3,).
    pub phases: [f64; N_LIMBS],
    /// Constant angle offsets (servo trim errors) [rad], shape (3,). Zero on a perfect robot.
    pub offsets: [f64; N_LIMBS],
    /// Higher harmonics added to the sinusoids. Default none.
    #[cfg_attr(feature = "python", pyo3(default))]
    pub harmonics: Vec<Harmonic>,
}

/// One term `amplitude sin(2 pi k f t + phase)` of a limb's Fourier series.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Harmonic {
    /// The limb, 0-based (0..3).
    pub limb: usize,
    /// The harmonic number `k` >= 1 (1 adds to the fundamental).
    pub order: u32,
    /// Amplitude [rad].
    pub amplitude: f64,
    /// Phase [rad].
    pub phase: f64,
}

impl Gait {
    /// A gait with zero phases and offsets; amplitudes [rad], frequency [Hz].
    pub fn new(amplitudes: [f64; N_LIMBS], frequency: f64) -> Self {
        Self {
            amplitudes,
            frequency,
            phases: [0.0; N_LIMBS],
            offsets: [0.0; N_LIMBS],
            harmonics: Vec::new(),
        }
    }

    /// Checks every field; the error names the first field out of range. The servo's reach
    /// bounds every limb's `|offset| + |a| + sum |a_h|` by 90 deg.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_positive("frequency", self.frequency, "Hz")?;
        let mut harmonic_reach = [0.0; N_LIMBS];
        for (k, h) in self.harmonics.iter().enumerate() {
            if h.limb >= N_LIMBS {
                return Err(InvalidParameter::new(
                    format!("harmonics[{k}].limb"),
                    h.limb + 1,
                    "a limb 1..3",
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
        for i in 0..N_LIMBS {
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

    /// Limb angles and rates at time `t` [s]: `(phi [rad], phidot [rad/s])`, each shape (3,).
    #[inline]
    pub fn angles(&self, t: f64) -> ([f64; N_LIMBS], [f64; N_LIMBS]) {
        self.angles_of(t)
    }

    /// [`Gait::angles`] over any [`Scalar`] (for derivatives with respect to `t`).
    #[inline(always)]
    pub fn angles_of<S: Scalar>(&self, t: S) -> ([S; N_LIMBS], [S; N_LIMBS]) {
        let w = 2.0 * PI * self.frequency;
        let mut phi = [S::cst(0.0); N_LIMBS];
        let mut phidot = [S::cst(0.0); N_LIMBS];
        let mut sc = (t * w + self.phases[0]).sin_cos();
        for i in 0..N_LIMBS {
            // Most gaits share one phase: reuse the sine (bit-identical, saves two sin_cos).
            if i > 0 && self.phases[i] != self.phases[i - 1] {
                sc = (t * w + self.phases[i]).sin_cos();
            }
            let (s, c) = sc;
            phi[i] = s * self.amplitudes[i] + self.offsets[i];
            phidot[i] = c * (self.amplitudes[i] * w);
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
        gait.phases = [0.4, 0.4, 0.4];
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
