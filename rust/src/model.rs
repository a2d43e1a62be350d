//! The paper's dynamical model of the friction-driven tripedal robot.
//!
//! State `z = [x, y, vx, vy, xi, omega]` (m, m, m/s, m/s, rad, rad/s) in the world frame, z up,
//! angles counter-clockwise. `(x, y)` is the centre of mass. Limb `i` (0-based here, 1-based in
//! the paper) is hinged at body angle `beta_i = i * 120 deg`; its angle `phi_i` is measured CCW
//! from the radial direction, so the contact point is
//! `r_i = x + Rot(xi) h_i + l e(xi + beta_i + phi_i)` with `h_i = R e(beta_i) - c` the hinge in
//! the body frame relative to the centre of mass (`c` the centre-of-mass offset, zero on the
//! paper's robot) and `e(a) = (cos a, sin a)`.
//!
//! Forces: regularised Coulomb friction `F_i = -mu_i N_i v_i / sqrt(|v_i|^2 + eps^2)`, normal
//! forces from the paper's 3x3 balance (vertical force, no torque about the centre of mass),
//! quadratic wind drag `1/2 rho C_d A_d |u| u` with `u = v_wind - v_body`.
//! Equations of motion: `M xdd = sum F_i + F_wind`, `J xidd = sum (r_i - x) x F_i`.

use crate::dual::{Dual, Scalar};
use crate::error::{require_finite, require_non_negative, require_positive, InvalidParameter};
use crate::surface::Surface;
use std::cell::Cell;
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
    /// Not used when the run has a [`Surface`], which then gives every contact its coefficient.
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

/// Wind acting on the body: `w(t, p) = (velocity + gust(t)) * max(0, 1 + gradient . p)`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "python", derive(pyo3::FromPyObject), pyo3(from_item_all))]
pub struct Wind {
    /// Mean wind velocity at the world origin [m/s], shape (2,).
    pub velocity: [f64; 2],
    /// Air density `rho` [kg/m^3]. Default 1.204.
    pub density: f64,
    /// Drag coefficient `C_d` [-]. Default 1.
    pub drag_coefficient: f64,
    /// Frontal area `A_d` [m^2]. Default 0.02.
    pub area: f64,
    /// Relative change of wind speed per metre of position [1/m], shape (2,). Default (0, 0).
    pub gradient: [f64; 2],
    /// Sample times of the gust table [s], shape (n,), strictly increasing (may be empty).
    pub gust_times: Vec<f64>,
    /// Gust velocity added to `velocity` at each sample time [m/s], shape (n, 2); linear in
    /// between, held constant outside the table.
    pub gust_velocity: Vec<[f64; 2]>,
}

impl Default for Wind {
    fn default() -> Self {
        Self {
            velocity: [0.0, 0.0],
            density: 1.204,
            drag_coefficient: 1.0,
            area: 0.02,
            gradient: [0.0, 0.0],
            gust_times: Vec::new(),
            gust_velocity: Vec::new(),
        }
    }
}

impl Wind {
    /// Uniform wind of `speed` [m/s] blowing towards `direction` [rad, CCW from +x].
    pub fn uniform(speed: f64, direction: f64) -> Self {
        Self {
            velocity: [speed * direction.cos(), speed * direction.sin()],
            ..Self::default()
        }
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        require_finite("wind.velocity[0]", self.velocity[0], "m/s")?;
        require_finite("wind.velocity[1]", self.velocity[1], "m/s")?;
        require_non_negative("wind.density", self.density, "kg/m^3")?;
        require_non_negative("wind.drag_coefficient", self.drag_coefficient, "-")?;
        require_non_negative("wind.area", self.area, "m^2")?;
        require_finite("wind.gradient[0]", self.gradient[0], "1/m")?;
        require_finite("wind.gradient[1]", self.gradient[1], "1/m")?;
        if self.gust_times.len() != self.gust_velocity.len() {
            return Err(InvalidParameter::new(
                "wind.gust_velocity",
                format!("{} rows", self.gust_velocity.len()),
                format!("one row per gust time ({})", self.gust_times.len()),
            ));
        }
        for (k, t) in self.gust_times.iter().enumerate() {
            require_finite("wind.gust_times", *t, "s")?;
            if k > 0 && *t <= self.gust_times[k - 1] {
                return Err(InvalidParameter::new(
                    "wind.gust_times",
                    format!("{t} after {}", self.gust_times[k - 1]),
                    "strictly increasing times [s]",
                ));
            }
        }
        for g in &self.gust_velocity {
            require_finite("wind.gust_velocity", g[0], "m/s")?;
            require_finite("wind.gust_velocity", g[1], "m/s")?;
        }
        Ok(())
    }

    /// Wind velocity at time `t` [s] and position `p` [m]: [m/s], shape (2,).
    #[inline]
    pub fn velocity_at(&self, t: f64, p: [f64; 2]) -> [f64; 2] {
        self.velocity_of(t, p)
    }

    /// [`Wind::velocity_at`] over any [`Scalar`].
    #[inline]
    pub fn velocity_of<S: Scalar>(&self, t: S, p: [S; 2]) -> [S; 2] {
        let gust = self.gust(t);
        let scale = p[0] * self.gradient[0] + 1.0 + p[1] * self.gradient[1];
        // max(0, scale) without a branch on derivatives: below zero it is the constant 0.
        let scale = if scale.value() > 0.0 {
            scale
        } else {
            S::cst(0.0)
        };
        [
            (gust[0] + self.velocity[0]) * scale,
            (gust[1] + self.velocity[1]) * scale,
        ]
    }

    fn gust<S: Scalar>(&self, t: S) -> [S; 2] {
        let times = &self.gust_times;
        let tv = t.value();
        let held = |g: [f64; 2]| [S::cst(g[0]), S::cst(g[1])];
        match times.len() {
            0 => held([0.0, 0.0]),
            _ if tv <= times[0] => held(self.gust_velocity[0]),
            n if tv >= times[n - 1] => held(self.gust_velocity[n - 1]),
            _ => {
                let k = times.partition_point(|&s| s <= tv);
                let (t0, t1) = (times[k - 1], times[k]);
                let (g0, g1) = (self.gust_velocity[k - 1], self.gust_velocity[k]);
                let w = (t - t0) / (t1 - t0);
                [w * (g1[0] - g0[0]) + g0[0], w * (g1[1] - g0[1]) + g0[1]]
            }
        }
    }

    /// Drag force [N], shape (2,), on a body moving at `v_body` [m/s] at time `t` [s] and
    /// position `p` [m], over any [`Scalar`].
    #[inline]
    pub fn force_of<S: Scalar>(&self, t: S, p: [S; 2], v_body: [S; 2]) -> [S; 2] {
        let w = self.velocity_of(t, p);
        let u = [w[0] - v_body[0], w[1] - v_body[1]];
        let k = u[0].hypot(u[1]) * (0.5 * self.density * self.drag_coefficient * self.area);
        [k * u[0], k * u[1]]
    }
}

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

/// The [`LimbFrame`] of `gait` at time `t` [s].
#[inline(always)]
pub fn limb_frame_of<S: Scalar>(gait: &Gait, t: S) -> LimbFrame<S> {
    let (phi, rate) = gait.angles_of(t);
    let direction = std::array::from_fn(|i| {
        let (s, c) = (phi[i] + HINGE_ANGLES[i]).sin_cos();
        [c, s]
    });
    LimbFrame { direction, rate }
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
        let h = [
            c * hinges[i][0] - s * hinges[i][1],
            s * hinges[i][0] + c * hinges[i][1],
        ];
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

/// The 6x6 Jacobian `df/dz` of the equations of motion, row-major: `[i][k] = d f_i / d z_k`.
pub type Jacobian = [[f64; STATE_DIM]; STATE_DIM];

/// Everything the equations of motion need about one run: robot, gait, optional wind and
/// optional surface.
#[derive(Clone, Debug)]
pub struct Dynamics<'a> {
    pub robot: &'a Robot,
    pub gait: &'a Gait,
    pub wind: Option<&'a Wind>,
    /// Friction coefficients by position; `None`: contact `i` has `robot.mu[i]`.
    pub surface: Option<&'a Surface>,
    /// The last time the limb frame was evaluated at (NaN: none yet) and that frame.
    frame_time: Cell<f64>,
    frame: Cell<LimbFrame>,
}

impl<'a> Dynamics<'a> {
    pub fn new(robot: &'a Robot, gait: &'a Gait, wind: Option<&'a Wind>) -> Self {
        let none = LimbFrame {
            direction: [[0.0; 2]; N_LIMBS],
            rate: [0.0; N_LIMBS],
        };
        Self {
            robot,
            gait,
            wind,
            surface: None,
            frame_time: Cell::new(f64::NAN),
            frame: Cell::new(none),
        }
    }

    /// The same dynamics on `surface` (`None`: the robot's own `mu`).
    pub fn with_surface(mut self, surface: Option<&'a Surface>) -> Self {
        self.surface = surface;
        self
    }
}

impl Dynamics<'_> {
    /// The limb frame at `t` [s], from the cache when `t` is the last time asked for.
    #[inline]
    fn frame_at(&self, t: f64) -> LimbFrame {
        if self.frame_time.get() == t {
            return self.frame.get();
        }
        let frame = limb_frame_of(self.gait, t);
        self.frame_time.set(t);
        self.frame.set(frame);
        frame
    }

    /// Contact geometry at time `t` [s] in state `z`.
    #[inline]
    pub fn contacts(&self, t: f64, z: &State) -> Contacts {
        contacts_in(self.robot, &self.frame_at(t), z[4], z[5])
    }

    /// Friction forces `F_i` [N], shape (3, 2), and normal forces `N_i` [N], shape (3,), at
    /// time `t` [s] in state `z`, with the contact geometry they were computed from.
    #[inline]
    pub fn contact_forces(
        &self,
        t: f64,
        z: &State,
    ) -> ([[f64; 2]; N_LIMBS], [f64; N_LIMBS], Contacts) {
        self.forces_in(&self.frame_at(t), z)
    }

    /// [`Dynamics::contact_forces`] from a limb frame, over any [`Scalar`].
    #[inline(always)]
    fn forces_in<S: Scalar>(
        &self,
        frame: &LimbFrame<S>,
        z: &[S; STATE_DIM],
    ) -> ([[S; 2]; N_LIMBS], [S; N_LIMBS], Contacts<S>) {
        let geometry = contacts_in(self.robot, frame, z[4], z[5]);
        let normal = normal_forces_of(self.robot, &geometry.offset);
        let eps2 = self.robot.friction_eps * self.robot.friction_eps;
        let mut friction = [[S::cst(0.0); 2]; N_LIMBS];
        for i in 0..N_LIMBS {
            let rv = geometry.relative_velocity[i];
            let v = [z[2] + rv[0], z[3] + rv[1]];
            let load = match self.surface {
                Some(surface) => {
                    let d = geometry.offset[i];
                    normal[i] * surface.coefficient_of(i, [z[0] + d[0], z[1] + d[1]])
                }
                None => normal[i] * self.robot.mu[i],
            };
            let k = -load / (v[0] * v[0] + v[1] * v[1] + eps2).sqrt();
            friction[i] = [k * v[0], k * v[1]];
        }
        (friction, normal, geometry)
    }

    /// Time derivative of the state, `dz/dt`, at time `t` [s].
    #[inline]
    pub fn derivative(&self, t: f64, z: &State) -> State {
        self.derivative_in(&self.frame_at(t), t, z)
    }

    /// [`Dynamics::derivative`] over any [`Scalar`].
    #[inline(always)]
    pub fn derivative_of<S: Scalar>(&self, t: S, z: &[S; STATE_DIM]) -> [S; STATE_DIM] {
        self.derivative_in(&limb_frame_of(self.gait, t), t, z)
    }

    #[inline(always)]
    fn derivative_in<S: Scalar>(
        &self,
        frame: &LimbFrame<S>,
        t: S,
        z: &[S; STATE_DIM],
    ) -> [S; STATE_DIM] {
        let (friction, _, geometry) = self.forces_in(frame, z);
        let mut force = [S::cst(0.0); 2];
        let mut torque = S::cst(0.0);
        for i in 0..N_LIMBS {
            let (d, f) = (geometry.offset[i], friction[i]);
            force[0] = force[0] + f[0];
            force[1] = force[1] + f[1];
            torque = torque + (d[0] * f[1] - d[1] * f[0]);
        }
        if let Some(wind) = self.wind {
            let drag = wind.force_of(t, [z[0], z[1]], [z[2], z[3]]);
            force[0] = force[0] + drag[0];
            force[1] = force[1] + drag[1];
        }
        [
            z[2],
            z[3],
            force[0] / self.robot.mass,
            force[1] / self.robot.mass,
            z[5],
            torque / self.robot.inertia,
        ]
    }

    /// `dz/dt`, its exact Jacobian `df/dz` (row-major) and `df/dt` (the gait makes the system
    /// non-autonomous) at time `t` [s], from one forward-mode dual-number evaluation.
    pub fn jacobian(&self, t: f64, z: &State) -> (State, Jacobian, State) {
        // Positions enter only through a wind gradient or a varying surface; without either,
        // 5 directions suffice.
        if self.wind.is_some_and(|w| w.gradient != [0.0, 0.0])
            || self.surface.is_some_and(Surface::varies)
        {
            self.jacobian_seeded::<7>(
                t,
                z,
                [
                    Some(0),
                    Some(1),
                    Some(2),
                    Some(3),
                    Some(4),
                    Some(5),
                    Some(6),
                ],
            )
        } else {
            self.jacobian_seeded::<5>(
                t,
                z,
                [None, None, Some(0), Some(1), Some(2), Some(3), Some(4)],
            )
        }
    }

    /// `seed[k]`: the dual direction of state `k` (`k = 6`: of `t`), `None` for a constant.
    fn jacobian_seeded<const D: usize>(
        &self,
        t: f64,
        z: &State,
        seed: [Option<usize>; STATE_DIM + 1],
    ) -> (State, Jacobian, State) {
        let var = |v: f64, k: usize| seed[k].map_or(Dual::cst(v), |d| Dual::<D>::variable(v, d));
        let zd: [Dual<D>; STATE_DIM] = std::array::from_fn(|k| var(z[k], k));
        let f = self.derivative_of(var(t, STATE_DIM), &zd);
        let mut value = [0.0; STATE_DIM];
        let mut jac = [[0.0; STATE_DIM]; STATE_DIM];
        let mut dfdt = [0.0; STATE_DIM];
        for i in 0..STATE_DIM {
            value[i] = f[i].v;
            for k in 0..STATE_DIM {
                if let Some(d) = seed[k] {
                    jac[i][k] = f[i].d[d];
                }
            }
            dfdt[i] = seed[STATE_DIM].map_or(0.0, |d| f[i].d[d]);
        }
        (value, jac, dfdt)
    }
}

/// Error scale of the velocity components as a fraction of `friction_eps` [-]. A foot's friction
/// force turns over slip speeds of about `eps`, so a velocity known only to `rtol |v| >> eps`
/// leaves the force of a sticking foot undetermined: at rtol 1e-6 and eps 1e-10 the error
/// control accepted steps whose forces exceeded Coulomb's bound and sped the robot up to
/// 3.5 m/s. 0.03 is measured (0.1 and 0.3 still left errors of 1e-4 over three cycles below
/// eps 1e-7); it binds at the default eps only above 0.03 m/s and costs about 1 % more steps
/// there, while at eps 1e-9 and below it makes the implicit methods faster (their predictor
/// then starts Newton close enough to the friction law's narrow turn).
pub const SLIP_ERROR_FRACTION: f64 = 0.03;

impl Robot {
    /// Farthest a contact point can be from the centre of mass [m]: `R + |c| + l`.
    pub fn reach(&self) -> f64 {
        self.hinge_radius + self.com_offset[0].hypot(self.com_offset[1]) + self.limb_length
    }
}

impl crate::solver::OdeSystem<STATE_DIM> for Dynamics<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &State) -> State {
        self.derivative(t, y)
    }

    /// `vx`, `vy` [m/s] to [`SLIP_ERROR_FRACTION`] `eps`, `omega` [rad/s] to that over
    /// [`Robot::reach`] (a contact's slip speed moves by `|omega| |r_i - x|`); positions and
    /// the heading unbounded.
    fn error_scale_bound(&self) -> State {
        let v = SLIP_ERROR_FRACTION * self.robot.friction_eps;
        let inf = f64::INFINITY;
        [inf, inf, v, v, inf, v / self.robot.reach()]
    }
}

impl crate::solver::JacobianSystem<STATE_DIM> for Dynamics<'_> {
    #[inline]
    fn jacobian(&self, t: f64, y: &State) -> (State, Jacobian, State) {
        Dynamics::jacobian(self, t, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_against_differences(d: &Dynamics, t: f64, z: &State) {
        let (f, jac, dfdt) = d.jacobian(t, z);
        assert_eq!(f, d.derivative(t, z), "value part equals the f64 path");
        let scale = f.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for k in 0..=STATE_DIM {
            // Central differences with a step relative to the variable's size.
            let base = if k < STATE_DIM { z[k] } else { t };
            let h = 1e-7 * (1.0 + base.abs());
            let eval = |delta: f64| {
                let mut zz = *z;
                let mut tt = t;
                if k < STATE_DIM {
                    zz[k] += delta;
                } else {
                    tt += delta;
                }
                d.derivative(tt, &zz)
            };
            let (fp, fm) = (eval(h), eval(-h));
            for i in 0..STATE_DIM {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let exact = if k < STATE_DIM { jac[i][k] } else { dfdt[i] };
                let tol = 1e-6 * (scale + exact.abs() + fd.abs());
                assert!(
                    (exact - fd).abs() < tol,
                    "d f{i} / d var{k}: dual {exact} vs difference {fd}"
                );
            }
        }
    }

    #[test]
    fn jacobian_matches_central_differences_while_slipping() {
        let robot = Robot {
            friction_eps: 1e-2,
            com_offset: [0.004, -0.003],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.2, 0.5, -0.5], 1.0);
        gait.phases = [0.0, 0.4, 1.1];
        let mut wind = Wind::uniform(3.0, 0.7);
        wind.gradient = [0.5, -0.2];
        wind.gust_times = vec![0.0, 1.0];
        wind.gust_velocity = vec![[0.0, 0.0], [1.0, -2.0]];
        let d = Dynamics::new(&robot, &gait, Some(&wind));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
    }

    #[test]
    fn harmonics_add_to_the_angles_with_their_exact_rates() {
        let mut gait = Gait::new([0.3, 0.4, -0.2], 1.3);
        gait.harmonics = vec![
            Harmonic {
                limb: 1,
                order: 3,
                amplitude: 0.1,
                phase: 0.7,
            },
            Harmonic {
                limb: 1,
                order: 2,
                amplitude: -0.05,
                phase: 0.0,
            },
        ];
        gait.validate().unwrap();
        let w = 2.0 * PI * 1.3;
        let t = 0.41;
        let (phi, rate) = gait.angles(t);
        let expected =
            0.4 * (w * t).sin() + 0.1 * (3.0 * w * t + 0.7).sin() - 0.05 * (2.0 * w * t).sin();
        assert!((phi[1] - expected).abs() < 1e-15, "{} {expected}", phi[1]);
        assert_eq!(phi[0], 0.3 * (w * t).sin());
        let h = 1e-6;
        let numeric = (gait.angles(t + h).0[1] - gait.angles(t - h).0[1]) / (2.0 * h);
        assert!((rate[1] - numeric).abs() < 1e-7, "{} {numeric}", rate[1]);
        // The model's exact Jacobian (df/dt included) follows the harmonics too.
        let robot = Robot::default();
        let d = Dynamics::new(&robot, &gait, None);
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.003, 0.001, 0.3, 0.05]);
        // The servo's reach counts the harmonics.
        gait.harmonics[0].amplitude = 1.3;
        assert_eq!(gait.validate().unwrap_err().name, "amplitudes_deg[1]");
        gait.harmonics[0].amplitude = 0.1;
        gait.harmonics[0].limb = 3;
        assert_eq!(gait.validate().unwrap_err().name, "harmonics[0].limb");
    }

    #[test]
    fn jacobian_includes_the_slope_of_friction_across_a_boundary() {
        use crate::surface::{Surface, SurfaceKind};
        let robot = Robot {
            friction_eps: 1e-2,
            ..Robot::default()
        };
        let mut gait = Gait::new([0.2, 0.5, -0.5], 1.0);
        gait.phases = [0.0, 0.4, 1.1];
        // The boundary runs through the contact triangle, a few widths from the feet.
        let mut surface = Surface::new(SurfaceKind::Boundary {
            point: [0.02, 0.0],
            normal: [0.8, 0.6],
            mu_before: 0.33,
            mu_after: 0.88,
            width: 0.05,
        });
        surface.material = [1.0, 0.9, 1.1];
        let d = Dynamics::new(&robot, &gait, None).with_surface(Some(&surface));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
        let grid = Surface::new(SurfaceKind::Grid {
            mu: vec![0.3, 0.9, 0.5, 0.6, 0.2, 0.8],
            nx: 3,
            ny: 2,
            extent: [-0.2, 0.2, -0.2, 0.2],
        });
        let d = Dynamics::new(&robot, &gait, None).with_surface(Some(&grid));
        check_against_differences(&d, 0.37, &[0.01, -0.02, 0.03, 0.01, 0.3, 0.5]);
    }

    #[test]
    fn uniform_surface_gives_the_robots_forces_bit_for_bit() {
        use crate::surface::{Surface, SurfaceKind};
        let robot = Robot::default();
        let gait = Gait::new([0.17, 0.52, -0.52], 1.0);
        let surface = Surface::new(SurfaceKind::Uniform { mu: robot.mu[0] });
        let plain = Dynamics::new(&robot, &gait, None);
        let on = Dynamics::new(&robot, &gait, None).with_surface(Some(&surface));
        let z = [0.01, -0.02, 0.03, 0.01, 0.3, 0.5];
        assert_eq!(plain.derivative(0.37, &z), on.derivative(0.37, &z));
        assert_eq!(plain.jacobian(0.37, &z), on.jacobian(0.37, &z));
    }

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
    fn jacobian_matches_central_differences_near_sticking() {
        // Small slip speeds against eps: the steep part of the friction law.
        let robot = Robot {
            friction_eps: 1e-3,
            ..Robot::default()
        };
        let gait = Gait::new([0.17, 0.52, -0.52], 1.0);
        let d = Dynamics::new(&robot, &gait, None);
        check_against_differences(&d, 0.0, &[0.0, 0.0, 1e-4, -2e-4, 0.1, 1e-3]);
    }
}

#[cfg(test)]
mod physics_tests {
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

    #[test]
    fn closed_form_normal_forces_match_lu_solve_and_balance() {
        let robot = Robot {
            com_offset: [0.01, -0.007],
            ..Robot::default()
        };
        let mut gait = Gait::new([0.3, -0.5, 0.9], 1.0);
        gait.phases = [0.0, 1.0, 2.0];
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
    fn friction_opposes_slip_with_magnitude_mu_n() {
        let robot = Robot::default();
        let gait = Gait::new([0.0; 3], 1.0);
        let d = Dynamics::new(&robot, &gait, None);
        let z = [0.0, 0.0, 0.3, -0.4, 0.0, 0.0];
        let (f, n, _) = d.contact_forces(0.0, &z);
        for i in 0..N_LIMBS {
            let mag = f[i][0].hypot(f[i][1]);
            assert!((mag - robot.mu[i] * n[i]).abs() < 1e-6 * mag);
            assert!(f[i][0] * z[2] + f[i][1] * z[3] < 0.0);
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
        let bad = Wind {
            density: f64::NAN,
            ..Wind::default()
        };
        assert_eq!(bad.validate().unwrap_err().name, "wind.density");
    }

    #[test]
    fn wind_gusts_interpolate_and_gradient_scales() {
        let w = Wind {
            velocity: [1.0, 0.0],
            gradient: [0.5, 0.0],
            gust_times: vec![0.0, 2.0],
            gust_velocity: vec![[0.0, 0.0], [2.0, 4.0]],
            ..Wind::default()
        };
        assert_eq!(w.velocity_at(1.0, [0.0, 0.0]), [2.0, 2.0]);
        assert_eq!(w.velocity_at(5.0, [0.0, 0.0]), [3.0, 4.0]);
        assert_eq!(w.velocity_at(-1.0, [2.0, 0.0]), [2.0, 0.0]);
    }
}
