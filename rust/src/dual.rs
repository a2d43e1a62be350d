//! Forward-mode automatic differentiation for the exact Jacobian of the model.
//!
//! The right-hand side in [`crate::model`] is written once over a [`Scalar`]: with `f64` it is
//! the plain (fast) evaluation, with [`Dual<D>`] it carries `D` directional derivatives along,
//! so one evaluation with `Dual<7>` seeded on the six states and on `t` yields `f`, the 6x6
//! Jacobian `df/dz` and `df/dt` exactly (to rounding), with no finite-difference step to tune.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the model needs: `f64` and [`Dual`] implement it.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant (zero derivatives).
    fn cst(v: f64) -> Self;
    /// The value without derivatives.
    fn value(self) -> f64;
    fn sin_cos(self) -> (Self, Self);
    fn sqrt(self) -> Self;
    /// `sqrt(self^2 + other^2)`. Its derivative at the origin is taken as zero, which is exact
    /// for the only use, `|u| u` (quadratic drag), whose derivative vanishes there.
    fn hypot(self, other: Self) -> Self;
}

impl Scalar for f64 {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn hypot(self, other: Self) -> Self {
        f64::hypot(self, other)
    }
}

/// A value with `D` partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const D: usize> {
    pub v: f64,
    pub d: [f64; D],
}

impl<const D: usize> Dual<D> {
    /// The independent variable number `k` with value `v` (derivative 1 along `k`).
    #[inline]
    pub fn variable(v: f64, k: usize) -> Self {
        let mut d = [0.0; D];
        d[k] = 1.0;
        Self { v, d }
    }

    /// `a * self + b * other` on the derivative parts, value `v`.
    #[inline(always)]
    fn chain(v: f64, a: f64, x: &[f64; D], b: f64, y: &[f64; D]) -> Self {
        let mut d = [0.0; D];
        for k in 0..D {
            d[k] = a * x[k] + b * y[k];
        }
        Self { v, d }
    }

    #[inline(always)]
    fn scale(v: f64, a: f64, x: &[f64; D]) -> Self {
        let mut d = [0.0; D];
        for k in 0..D {
            d[k] = a * x[k];
        }
        Self { v, d }
    }
}

impl<const D: usize> Add for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::chain(self.v + o.v, 1.0, &self.d, 1.0, &o.d)
    }
}

impl<const D: usize> Sub for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::chain(self.v - o.v, 1.0, &self.d, -1.0, &o.d)
    }
}

impl<const D: usize> Mul for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self::chain(self.v * o.v, o.v, &self.d, self.v, &o.d)
    }
}

impl<const D: usize> Div for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        Self::chain(q, 1.0 / o.v, &self.d, -q / o.v, &o.d)
    }
}

impl<const D: usize> Neg for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::scale(-self.v, -1.0, &self.d)
    }
}

impl<const D: usize> Add<f64> for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Self {
            v: self.v + o,
            d: self.d,
        }
    }
}

impl<const D: usize> Sub<f64> for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: f64) -> Self {
        Self {
            v: self.v - o,
            d: self.d,
        }
    }
}

impl<const D: usize> Mul<f64> for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        Self::scale(self.v * o, o, &self.d)
    }
}

impl<const D: usize> Div<f64> for Dual<D> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        Self::scale(self.v / o, 1.0 / o, &self.d)
    }
}

impl<const D: usize> Scalar for Dual<D> {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        Self { v, d: [0.0; D] }
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (Self::scale(s, c, &self.d), Self::scale(c, -s, &self.d))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        Self::scale(r, 0.5 / r, &self.d)
    }
    #[inline(always)]
    fn hypot(self, o: Self) -> Self {
        let r = self.v.hypot(o.v);
        if r == 0.0 {
            return Self::cst(0.0);
        }
        Self::chain(r, self.v / r, &self.d, o.v / r, &o.d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<S: Scalar>(x: S, y: S) -> S {
        let (s, c) = (x * y).sin_cos();
        (s + c * x) / (y * y + 1.0).sqrt() - x.hypot(y) * 2.0
    }

    #[test]
    fn derivatives_match_central_differences() {
        let (x, y) = (0.7, -1.3);
        let d = f(Dual::<2>::variable(x, 0), Dual::<2>::variable(y, 1));
        assert_eq!(d.v, f(x, y));
        let h = 1e-6;
        let fx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
        let fy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
        assert!((d.d[0] - fx).abs() < 1e-8, "{} vs {fx}", d.d[0]);
        assert!((d.d[1] - fy).abs() < 1e-8, "{} vs {fy}", d.d[1]);
    }

    #[test]
    fn hypot_at_origin_has_zero_derivative() {
        let z = Dual::<1>::variable(0.0, 0);
        let r = z.hypot(Dual::cst(0.0));
        assert_eq!((r.v, r.d[0]), (0.0, 0.0));
    }
}
