//! The scalar type the integrators are generic over: f64 (the reference) or f32 (the GPU's
//! precision). A tiny trait instead of `num_traits::Float` so that `max`/`min` compile to plain
//! compare-and-select (vectorisable, and what WGSL's `max`/`min` do for non-NaN inputs).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A floating-point scalar usable by the RK4 kernels.
pub trait Real:
    Copy
    + PartialOrd
    + Default
    + Send
    + Sync
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Conversion from f64 (rounding for f32).
    fn from_f64(x: f64) -> Self;
    /// Conversion to f64.
    fn to_f64(self) -> f64;
    /// Larger of two (no NaN handling).
    #[inline(always)]
    fn max2(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    /// Smaller of two (no NaN handling).
    #[inline(always)]
    fn min2(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    /// True for a finite value (not ±∞, not NaN).
    fn is_finite2(self) -> bool;
    /// Absolute value.
    #[inline(always)]
    fn abs2(self) -> Self {
        if self < Self::ZERO {
            -self
        } else {
            self
        }
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_finite2(self) -> bool {
        self.is_finite()
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn is_finite2(self) -> bool {
        self.is_finite()
    }
}
