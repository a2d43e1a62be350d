//! Wind acting on the body: a velocity field over time and position, and its quadratic drag
//! `1/2 rho C_d A_d |u| u` with `u = v_wind - v_body`.

use crate::dual::Scalar;
use crate::error::{require_finite, require_non_negative, InvalidParameter};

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

    /// [`Wind::force_of`] per unit of `C_d A_d`, `1/2 rho |u| u` [N/m^2], shape (2,): its
    /// derivative along the drag coefficient-area.
    #[inline]
    pub fn drag_per_cd_area_of<S: Scalar>(&self, t: S, p: [S; 2], v_body: [S; 2]) -> [S; 2] {
        let w = self.velocity_of(t, p);
        let u = [w[0] - v_body[0], w[1] - v_body[1]];
        let k = u[0].hypot(u[1]) * (0.5 * self.density);
        [k * u[0], k * u[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_parameter() {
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
