//! Test problems with known solutions, shared by every method's tests.

use super::{JacobianSystem, OdeSystem};

/// y'' = -y as a first-order system: y = (cos t, -sin t) from (1, 0).
pub struct Oscillator;
impl OdeSystem<2> for Oscillator {
    fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], -y[0]]
    }
}
impl JacobianSystem<2> for Oscillator {
    fn jacobian(&self, t: f64, y: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2], [f64; 2]) {
        (self.rhs(t, y), [[0.0, 1.0], [-1.0, 0.0]], [0.0; 2])
    }
}

/// y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2) (nonlinear, non-autonomous).
pub struct Rational;
impl OdeSystem<1> for Rational {
    fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
        [-2.0 * t * y[0] * y[0]]
    }
}
impl JacobianSystem<1> for Rational {
    fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
        (self.rhs(t, y), [[-4.0 * t * y[0]]], [-2.0 * y[0] * y[0]])
    }
}

/// Prothero–Robinson: y' = lambda (y - sin t) + cos t; y = sin t from y(0) = 0. Stiff for
/// large |lambda|, non-autonomous.
pub struct ProtheroRobinson(pub f64);
impl OdeSystem<1> for ProtheroRobinson {
    fn rhs(&self, t: f64, y: &[f64; 1]) -> [f64; 1] {
        [self.0 * (y[0] - t.sin()) + t.cos()]
    }
}
impl JacobianSystem<1> for ProtheroRobinson {
    fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
        (self.rhs(t, y), [[self.0]], [-self.0 * t.cos() - t.sin()])
    }
}

/// Van der Pol in Hairer's scaling `y2' = ((1 - y1^2) y2 - y1) / mu`.
pub struct VanDerPol(pub f64);
impl OdeSystem<2> for VanDerPol {
    fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.0]
    }
}
impl JacobianSystem<2> for VanDerPol {
    fn jacobian(&self, t: f64, y: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2], [f64; 2]) {
        let e = self.0;
        (
            self.rhs(t, y),
            [
                [0.0, 1.0],
                [(-2.0 * y[0] * y[1] - 1.0) / e, (1.0 - y[0] * y[0]) / e],
            ],
            [0.0, 0.0],
        )
    }
}
/// Hairer & Wanner's reference at t = 2 for mu = 1e-6 from (2, -0.66) (the "vdpol" test set).
pub const VAN_DER_POL_AT_2: [f64; 2] = [1.706167732170469, -0.8928097010248125];

/// Robertson's chemical kinetics (stiff; conserves y1 + y2 + y3 = 1).
pub struct Robertson;
impl OdeSystem<3> for Robertson {
    fn rhs(&self, _t: f64, y: &[f64; 3]) -> [f64; 3] {
        let a = -0.04 * y[0] + 1e4 * y[1] * y[2];
        let c = 3e7 * y[1] * y[1];
        [a, -a - c, c]
    }
}
impl JacobianSystem<3> for Robertson {
    fn jacobian(&self, t: f64, y: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3], [f64; 3]) {
        let j = [
            [-0.04, 1e4 * y[2], 1e4 * y[1]],
            [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
            [0.0, 6e7 * y[1], 0.0],
        ];
        (self.rhs(t, y), j, [0.0; 3])
    }
}
/// Robertson's y1, y2 at t = 40 from (1, 0, 0) (Hairer & Wanner, Section IV.10).
pub const ROBERTSON_AT_40: [f64; 2] = [0.715_827_068_719_394, 9.185_534_764_557_763e-6];

/// y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1.
pub struct Blowup;
impl OdeSystem<1> for Blowup {
    fn rhs(&self, _t: f64, y: &[f64; 1]) -> [f64; 1] {
        [y[0] * y[0]]
    }
}
impl JacobianSystem<1> for Blowup {
    fn jacobian(&self, t: f64, y: &[f64; 1]) -> ([f64; 1], [[f64; 1]; 1], [f64; 1]) {
        (self.rhs(t, y), [[2.0 * y[0]]], [0.0])
    }
}

/// `y1' = -p y1`, `y2' = y1` from `(1, 0)`: `y1 = e^{-pt}`, `y2 = (1 - e^{-pt}) / p`, with
/// the sensitivities `dy1/dp = -t e^{-pt}`, `dy2/dp = t e^{-pt} / p - (1 - e^{-pt}) / p^2`
/// (stiff for large `p`).
pub struct LinearDecay(pub f64);
impl LinearDecay {
    pub fn exact_sensitivity(&self, t: f64) -> [f64; 2] {
        let (p, e) = (self.0, (-self.0 * t).exp());
        [-t * e, t * e / p - (1.0 - e) / (p * p)]
    }
}
impl OdeSystem<2> for LinearDecay {
    fn rhs(&self, _t: f64, y: &[f64; 2]) -> [f64; 2] {
        [-self.0 * y[0], y[0]]
    }
}
impl JacobianSystem<2> for LinearDecay {
    fn jacobian(&self, t: f64, y: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2], [f64; 2]) {
        (self.rhs(t, y), [[-self.0, 0.0], [1.0, 0.0]], [0.0; 2])
    }
    fn parameter_count(&self) -> usize {
        1
    }
    fn sensitivity_terms(&self, t: f64, y: &[f64; 2], dfdp: &mut [[f64; 2]]) -> [[f64; 2]; 2] {
        dfdp[0] = [-y[0], 0.0];
        self.jacobian(t, y).1
    }
}
