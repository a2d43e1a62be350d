//! Forward-mode automatic differentiation for the exact Jacobian of the model.
//!
//! The right-hand side in [`crate::dynamics`] is written once over a [`Scalar`]: with `f64` it is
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
    fn tanh(self) -> Self;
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
        sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn hypot(self, other: Self) -> Self {
        f64::hypot(self, other)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
}

// fdlibm's kernel polynomials for sin and cos on [-pi/4, pi/4] and its three-part pi/2
// (33 significant bits each, so q * PIO2_k is exact for |q| < 2^20).
const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_006_8e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
const ROUNDING: f64 = 6_755_399_441_055_744.0;
/// Beyond this |x| the three-part reduction loses accuracy: use the library routine.
const FAST_RANGE: f64 = 1.0e5;

/// `(sin x, cos x)` to within a few ulp: Cody–Waite reduction by pi/2 and fdlibm's kernel
/// polynomials, about four times cheaper than the C library's `sincos`, which the right-hand
/// side calls five times. Falls back to the library outside `|x| < 1e5` (and for NaN).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < FAST_RANGE) {
        return x.sin_cos();
    }
    // Round to nearest by the 1.5 * 2^52 trick: f64::round is a library call on baseline x86-64.
    let q = (x * std::f64::consts::FRAC_2_PI + ROUNDING) - ROUNDING;
    let r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
    let z = r * r;
    let s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let c = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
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
        let (s, c) = sin_cos(self.v);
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
    #[inline(always)]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        Self::scale(t, 1.0 - t * t, &self.d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f<S: Scalar>(x: S, y: S) -> S {
        let (s, c) = (x * y).sin_cos();
        (s + c * x) / (y * y + 1.0).sqrt() - x.hypot(y) * 2.0 + (x - y * 0.5).tanh()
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
    fn fast_sin_cos_matches_the_library_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        let mut x = -2.0e4;
        while x < 2.0e4 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            x += 0.37;
        }
        for k in -1000..1000 {
            // Near multiples of pi/2, where the reduction matters most.
            let x = k as f64 * std::f64::consts::FRAC_PI_2 + 1e-9 * k as f64;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst absolute error {worst:e}");
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
    }

    #[test]
    fn hypot_at_origin_has_zero_derivative() {
        let z = Dual::<1>::variable(0.0, 0);
        let r = z.hypot(Dual::cst(0.0));
        assert_eq!((r.v, r.d[0]), (0.0, 0.0));
    }
}
