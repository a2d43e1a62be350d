//! Forward sensitivities: the model parameters a run can be differentiated by, and how the
//! kernels of [`crate::dynamics`] and [`crate::kinematics`] let dual numbers through them.
//!
//! The state's sensitivity `s = dz/dp` [state units per parameter unit], shape (6,) per
//! parameter, obeys the variational equation `s' = J s + f_p` with `J = df/dz` and
//! `f_p = df/dp`, integrated with the state by the BDF ([`crate::solver::bdf`]). `f_p` comes
//! from the same kernels as `f`: they take a [`Perturb`] that applies the parameters, which is
//! [`Plain`] (the expressions exactly as they were, so plain runs are unchanged bit for bit)
//! everywhere but in [`crate::Dynamics::parameter_derivatives`], where [`Seeded`] carries a
//! dual direction per parameter.

use crate::dual::{Dual, Scalar};
use crate::error::InvalidParameter;
use crate::params::MAX_LIMBS;
use crate::wind::Wind;

/// A parameter of the model that a run's sensitivities can be taken with respect to. Limb
/// indices count from 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    /// Every limb's friction coefficient together (`mu_i = mu` for all `i`) [-].
    Mu,
    /// Limb `i`'s friction coefficient `mu_i` [-].
    MuLimb(usize),
    /// The friction law's regularisation speed `eps` [m/s].
    FrictionEps,
    /// The body's mass `M` [kg] (its weight `M g` and its inertia to translation).
    Mass,
    /// The body's moment of inertia `J` [kg m^2].
    Inertia,
    /// The centre-of-mass offset in the body frame, x and y [m].
    ComOffsetX,
    ComOffsetY,
    /// Limb `i`'s amplitude gain `g` [-]: its angle about its offset multiplied by `1 + g`
    /// (harmonics included), the derivative taken at `g = 0`.
    Gain(usize),
    /// Limb `i`'s angle offset [rad], added to its angle.
    Offset(usize),
    /// The constant external force on the body, world x and y [N].
    ForceX,
    ForceY,
    /// The drag coefficient-area `C_d A_d` [m^2] of the wind's drag law (zero sensitivity
    /// without wind: there is no drag then).
    CdArea,
}

/// The names [`Parameter::from_name`] takes, as an error message lists them.
pub const PARAMETER_NAMES: &str = "mu, mu_<i>, friction_eps, mass, inertia, com_offset_x, com_offset_y, gain_<i>, offset_<i>, force_x, force_y, cd_area_m2 (i the limb, from 0)";

impl Parameter {
    /// The name of the Python API (`mu_0`, `gain_2`, `cd_area_m2`, ...).
    pub fn name(self) -> String {
        match self {
            Parameter::Mu => "mu".into(),
            Parameter::MuLimb(i) => format!("mu_{i}"),
            Parameter::FrictionEps => "friction_eps".into(),
            Parameter::Mass => "mass".into(),
            Parameter::Inertia => "inertia".into(),
            Parameter::ComOffsetX => "com_offset_x".into(),
            Parameter::ComOffsetY => "com_offset_y".into(),
            Parameter::Gain(i) => format!("gain_{i}"),
            Parameter::Offset(i) => format!("offset_{i}"),
            Parameter::ForceX => "force_x".into(),
            Parameter::ForceY => "force_y".into(),
            Parameter::CdArea => "cd_area_m2".into(),
        }
    }

    /// Parses a [`Parameter::name`]; the limb index is checked against the robot later
    /// ([`crate::simulate::Problem::validate`]).
    pub fn from_name(name: &str) -> Result<Self, InvalidParameter> {
        let unknown =
            || InvalidParameter::new("sensitivities", format!("{name:?}"), PARAMETER_NAMES);
        let limb = |rest: &str| -> Result<usize, InvalidParameter> {
            // Digits only, no sign or leading zeros: one spelling per parameter.
            let ok = !rest.is_empty()
                && rest.bytes().all(|b| b.is_ascii_digit())
                && (rest == "0" || !rest.starts_with('0'));
            ok.then(|| rest.parse().ok()).flatten().ok_or_else(unknown)
        };
        Ok(match name {
            "mu" => Parameter::Mu,
            "friction_eps" => Parameter::FrictionEps,
            "mass" => Parameter::Mass,
            "inertia" => Parameter::Inertia,
            "com_offset_x" => Parameter::ComOffsetX,
            "com_offset_y" => Parameter::ComOffsetY,
            "force_x" => Parameter::ForceX,
            "force_y" => Parameter::ForceY,
            "cd_area_m2" => Parameter::CdArea,
            _ => {
                if let Some(rest) = name.strip_prefix("mu_") {
                    Parameter::MuLimb(limb(rest)?)
                } else if let Some(rest) = name.strip_prefix("gain_") {
                    Parameter::Gain(limb(rest)?)
                } else if let Some(rest) = name.strip_prefix("offset_") {
                    Parameter::Offset(limb(rest)?)
                } else {
                    return Err(unknown());
                }
            }
        })
    }

    /// The limb the parameter belongs to, if it is a per-limb one.
    pub fn limb(self) -> Option<usize> {
        match self {
            Parameter::MuLimb(i) | Parameter::Gain(i) | Parameter::Offset(i) => Some(i),
            _ => None,
        }
    }

    /// Whether it is a friction coefficient of the robot (which a surface replaces).
    pub fn is_mu(self) -> bool {
        matches!(self, Parameter::Mu | Parameter::MuLimb(_))
    }
}

/// What the sensitivities of a run are taken for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sensitivities {
    /// The parameters, in the order of the output's last axis (none: a plain run).
    pub parameters: Vec<Parameter>,
    /// Whether the sensitivities enter the BDF's local error test (as CVODES' `errconS`):
    /// a step is accepted only if each parameter's sensitivity error, in the mixed RMS norm
    /// with `atol + rtol |s|`, is within tolerance too. The order is chosen on the state
    /// alone. Default false (the state's steps, bit for bit those of a plain run).
    pub error_control: bool,
}

/// How the kernels apply the parameters that sensitivities are taken for: every method gets
/// the plain value the kernel computed before and returns it with the parameter applied.
pub trait Perturb<S: Scalar> {
    /// The friction load `N_i mu_i` [N] of foot `i` from its normal force and the robot's
    /// coefficient.
    fn load(&self, i: usize, normal: S, mu: f64) -> S;
    /// The friction load of a foot on a surface, `N_i mu(r_i)` [N].
    fn surface_load(&self, load: S) -> S;
    /// The regularised slip `|v|^2 + eps^2` [m^2/s^2] from `|v|^2` and `eps^2`.
    fn slip_norm2(&self, v2: S, eps2: f64) -> S;
    /// Hinge `h` relative to the centre of mass in the world frame [m] at a heading of sine
    /// `s` and cosine `c`.
    fn hinge(&self, h: [S; 2], s: S, c: S) -> [S; 2];
    /// The wind's drag [N] on a body at time `t` [s], position `p` [m], velocity `v` [m/s].
    fn drag(&self, wind: &Wind, t: S, p: [S; 2], v: [S; 2]) -> [S; 2];
    /// The total force on the body [N] (the constant external force is already in it).
    fn force(&self, force: [S; 2]) -> [S; 2];
    /// `[ax, ay, alpha]` from the force [N], the torque [N m], the mass [kg] and the moment
    /// of inertia [kg m^2].
    fn accelerations(&self, force: [S; 2], torque: S, mass: f64, inertia: f64) -> [S; 3];
}

/// The model as written: no parameter is differentiated.
pub struct Plain;

impl<S: Scalar> Perturb<S> for Plain {
    #[inline(always)]
    fn load(&self, _i: usize, normal: S, mu: f64) -> S {
        normal * mu
    }
    #[inline(always)]
    fn surface_load(&self, load: S) -> S {
        load
    }
    #[inline(always)]
    fn slip_norm2(&self, v2: S, eps2: f64) -> S {
        v2 + eps2
    }
    #[inline(always)]
    fn hinge(&self, h: [S; 2], _s: S, _c: S) -> [S; 2] {
        h
    }
    #[inline(always)]
    fn drag(&self, wind: &Wind, t: S, p: [S; 2], v: [S; 2]) -> [S; 2] {
        wind.force_of(t, p, v)
    }
    #[inline(always)]
    fn force(&self, force: [S; 2]) -> [S; 2] {
        force
    }
    #[inline(always)]
    fn accelerations(&self, force: [S; 2], torque: S, mass: f64, inertia: f64) -> [S; 3] {
        [force[0] / mass, force[1] / mass, torque / inertia]
    }
}

/// The parameters as dual numbers of `D` directions: each carries the model's value (so the
/// value part of every result is the plain one) and a unit derivative along the directions
/// of the parameters it stands for. The perturbations of the centre of mass, the external
/// force and `C_d A` are added with value 0; the weight enters as the factor `1 + dM / M`.
pub struct Seeded<const D: usize> {
    /// `mu_i` with derivatives along `mu` and `mu_i`.
    pub mu: [Dual<D>; MAX_LIMBS],
    /// The factor of the weight, value 1 (derivative `1 / M` along the mass).
    pub weight: Dual<D>,
    /// `eps^2` (derivative `2 eps` along `eps`).
    pub eps2: Dual<D>,
    pub mass: Dual<D>,
    pub inertia: Dual<D>,
    /// Body-frame shift of the centre of mass [m], value 0.
    pub com: [Dual<D>; 2],
    /// External force added [N], value 0.
    pub force: [Dual<D>; 2],
    /// `C_d A` added [m^2], value 0.
    pub cd_area: Dual<D>,
}

impl<const D: usize> Seeded<D> {
    /// The parameters of a robot of coefficients `mu`, `eps` [m/s], mass [kg] and inertia
    /// [kg m^2], with no direction seeded yet.
    pub fn new(mu: &[f64], eps: f64, mass: f64, inertia: f64) -> Self {
        Self {
            mu: std::array::from_fn(|i| Dual::cst(mu.get(i).copied().unwrap_or(0.0))),
            weight: Dual::cst(1.0),
            eps2: Dual::cst(eps * eps),
            mass: Dual::cst(mass),
            inertia: Dual::cst(inertia),
            com: [Dual::cst(0.0); 2],
            force: [Dual::cst(0.0); 2],
            cd_area: Dual::cst(0.0),
        }
    }
}

impl<const D: usize> Perturb<Dual<D>> for Seeded<D> {
    #[inline(always)]
    fn load(&self, i: usize, normal: Dual<D>, _mu: f64) -> Dual<D> {
        normal * self.weight * self.mu[i]
    }
    #[inline(always)]
    fn surface_load(&self, load: Dual<D>) -> Dual<D> {
        load * self.weight
    }
    #[inline(always)]
    fn slip_norm2(&self, v2: Dual<D>, _eps2: f64) -> Dual<D> {
        v2 + self.eps2
    }
    #[inline(always)]
    fn hinge(&self, h: [Dual<D>; 2], s: Dual<D>, c: Dual<D>) -> [Dual<D>; 2] {
        // h_i = R e(beta_i) - c: a shift of the centre of mass moves every hinge back.
        let dc = self.com;
        [
            h[0] - (c * dc[0] - s * dc[1]),
            h[1] - (s * dc[0] + c * dc[1]),
        ]
    }
    #[inline(always)]
    fn drag(&self, wind: &Wind, t: Dual<D>, p: [Dual<D>; 2], v: [Dual<D>; 2]) -> [Dual<D>; 2] {
        let drag = wind.force_of(t, p, v);
        let per_area = wind.drag_per_cd_area_of(t, p, v);
        [
            drag[0] + per_area[0] * self.cd_area,
            drag[1] + per_area[1] * self.cd_area,
        ]
    }
    #[inline(always)]
    fn force(&self, force: [Dual<D>; 2]) -> [Dual<D>; 2] {
        [force[0] + self.force[0], force[1] + self.force[1]]
    }
    #[inline(always)]
    fn accelerations(
        &self,
        force: [Dual<D>; 2],
        torque: Dual<D>,
        _mass: f64,
        _inertia: f64,
    ) -> [Dual<D>; 3] {
        [
            force[0] / self.mass,
            force[1] / self.mass,
            torque / self.inertia,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_allowed_ones() {
        let all = [
            Parameter::Mu,
            Parameter::MuLimb(2),
            Parameter::FrictionEps,
            Parameter::Mass,
            Parameter::Inertia,
            Parameter::ComOffsetX,
            Parameter::ComOffsetY,
            Parameter::Gain(0),
            Parameter::Offset(11),
            Parameter::ForceX,
            Parameter::ForceY,
            Parameter::CdArea,
        ];
        for p in all {
            assert_eq!(Parameter::from_name(&p.name()).unwrap(), p);
        }
        for bad in ["mu_", "mu_01", "gain_-1", "gain_x", "drag", "Mu", ""] {
            let e = Parameter::from_name(bad).unwrap_err();
            assert_eq!(e.name, "sensitivities");
            assert!(e.allowed.contains("cd_area_m2"), "{e}");
        }
    }
}
