//! [`Limbs`]: one value per limb for a robot of 3 to [`MAX_LIMBS`] limbs, stored inline (no
//! heap allocation) with its length, so that the model's public types have one layout for every
//! number of limbs. The equations of motion run on plain arrays `[S; N]` of the exact length
//! ([`Limbs::array`], [`with_limb_count!`](crate::with_limb_count)).

use std::fmt;
use std::ops::{Deref, DerefMut};

/// Fewest limbs a robot may have: three feet hold a rigid body up.
pub const MIN_LIMBS: usize = 3;
/// Most limbs a robot may have.
pub const MAX_LIMBS: usize = 12;

/// One value per limb, shape (n,) with `n <= MAX_LIMBS`; reads as a slice of length `n`.
#[derive(Clone, Copy)]
pub struct Limbs<T> {
    len: usize,
    data: [T; MAX_LIMBS],
}

impl<T: Copy> Limbs<T> {
    /// `n` copies of `value`. Panics if `n > MAX_LIMBS`.
    #[inline]
    pub fn filled(n: usize, value: T) -> Self {
        assert!(n <= MAX_LIMBS, "{n} limbs: at most {MAX_LIMBS}");
        Self {
            len: n,
            data: [value; MAX_LIMBS],
        }
    }

    /// `f(0), ..., f(n - 1)`. Panics unless `1 <= n <= MAX_LIMBS`.
    #[inline]
    pub fn from_fn(n: usize, mut f: impl FnMut(usize) -> T) -> Self {
        assert!(n >= 1, "a Limbs holds at least one value");
        let mut out = Self::filled(n, f(0));
        for i in 1..n {
            out.data[i] = f(i);
        }
        out
    }

    /// The values of `values`, or `None` if there are more than [`MAX_LIMBS`].
    pub fn from_slice(values: &[T]) -> Option<Self> {
        (values.len() <= MAX_LIMBS && !values.is_empty())
            .then(|| Self::from_fn(values.len(), |i| values[i]))
    }

    /// The values as an array of the exact length `N`, which must be `self.len()`: checked in
    /// debug builds only, as the model's kernels ask it on every evaluation of the right-hand
    /// side, of counts checked once when the run is set up ([`crate::dynamics::Dynamics::new`]).
    /// In release builds a longer `N` reads the fill values beyond the length (no undefined
    /// behaviour). `N > MAX_LIMBS` does not compile into a result: it panics.
    #[inline(always)]
    pub fn array<const N: usize>(&self) -> &[T; N] {
        debug_assert!(N == self.len, "{N} limbs asked of {}", self.len);
        self.data.first_chunk::<N>().expect("N <= MAX_LIMBS")
    }

    /// `f` applied to every value.
    #[inline]
    pub fn map<U: Copy>(&self, mut f: impl FnMut(T) -> U) -> Limbs<U> {
        Limbs::from_fn(self.len, |i| f(self.data[i]))
    }
}

impl<T: Copy, const K: usize> From<[T; K]> for Limbs<T> {
    /// Panics if `K` is 0 or more than [`MAX_LIMBS`].
    fn from(values: [T; K]) -> Self {
        Self::from_slice(&values).expect("1..=MAX_LIMBS values")
    }
}

impl<T: Copy, const K: usize> From<&[T; K]> for Limbs<T> {
    fn from(values: &[T; K]) -> Self {
        Self::from(*values)
    }
}

impl<T> Deref for Limbs<T> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        &self.data[..self.len]
    }
}

impl<T> DerefMut for Limbs<T> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.data[..self.len]
    }
}

impl<T: PartialEq> PartialEq for Limbs<T> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl<T: PartialEq, const K: usize> PartialEq<[T; K]> for Limbs<T> {
    fn eq(&self, other: &[T; K]) -> bool {
        **self == other[..]
    }
}

impl<T: fmt::Debug> fmt::Debug for Limbs<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        (**self).fmt(f)
    }
}

/// A run's output of one value per limb at every row, stored flat (row `k` is
/// `n_limbs` values from `k * n_limbs`): the bytes of a row are those of its limbs, whatever
/// [`MAX_LIMBS`] is, and the whole moves into an array of shape (rows, n_limbs) without a copy.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LimbRows<T> {
    n_limbs: usize,
    data: Vec<T>,
}

impl<T: Copy> LimbRows<T> {
    /// No rows yet, of `n_limbs` values each.
    pub fn new(n_limbs: usize) -> Self {
        Self {
            n_limbs,
            data: Vec::new(),
        }
    }

    /// Values per row.
    pub fn n_limbs(&self) -> usize {
        self.n_limbs
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.n_limbs).unwrap_or(0)
    }

    /// True when there is no row.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Room for `rows` more rows, or the allocation's error.
    pub fn try_reserve(&mut self, rows: usize) -> Result<(), std::collections::TryReserveError> {
        self.data.try_reserve(rows.saturating_mul(self.n_limbs))
    }

    /// Room for exactly `rows` more rows if the allocator grants it (else none reserved).
    pub fn reserve_if_possible(&mut self, rows: usize) {
        let _ = self
            .data
            .try_reserve_exact(rows.saturating_mul(self.n_limbs));
    }

    /// Appends one row. Panics unless it has `n_limbs` values.
    #[inline]
    pub fn push(&mut self, row: &[T]) {
        assert_eq!(row.len(), self.n_limbs, "a row of {} values", self.n_limbs);
        self.data.extend_from_slice(row);
    }

    /// The rows in order, each `n_limbs` values.
    pub fn iter(&self) -> std::slice::ChunksExact<'_, T> {
        self.data.chunks_exact(self.n_limbs.max(1))
    }

    /// All values, row after row: shape (rows * n_limbs,).
    pub fn into_flat(self) -> Vec<T> {
        self.data
    }
}

impl<T> std::ops::Index<usize> for LimbRows<T> {
    type Output = [T];
    /// Row `k`. Panics if there is no such row.
    fn index(&self, k: usize) -> &[T] {
        &self.data[k * self.n_limbs..(k + 1) * self.n_limbs]
    }
}

/// Runs `$body` with the const `$n: usize` equal to the runtime limb count `$count`
/// (`MIN_LIMBS..=MAX_LIMBS`), so that the model's kernels run on arrays of the exact length:
/// one generic code path, compiled once per count.
#[macro_export]
macro_rules! with_limb_count {
    ($count:expr, $n:ident => $body:expr) => {
        match $count {
            3 => {
                const $n: usize = 3;
                $body
            }
            4 => {
                const $n: usize = 4;
                $body
            }
            5 => {
                const $n: usize = 5;
                $body
            }
            6 => {
                const $n: usize = 6;
                $body
            }
            7 => {
                const $n: usize = 7;
                $body
            }
            8 => {
                const $n: usize = 8;
                $body
            }
            9 => {
                const $n: usize = 9;
                $body
            }
            10 => {
                const $n: usize = 10;
                $body
            }
            11 => {
                const $n: usize = 11;
                $body
            }
            12 => {
                const $n: usize = 12;
                $body
            }
            other => unreachable!("{other} limbs: validation allows 3..=12"),
        }
    };
}
