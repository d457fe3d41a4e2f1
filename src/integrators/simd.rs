//! The vector types the CPU kernel is written in: one [`Vector`] holds [`Vector::LANES`] lanes
//! of the scalar `T`, and every operation is one instruction of the target (or a plain lane
//! loop). The kernel (`super::kernel`) is generic over the vector, so it is written once for
//! every instruction set:
//!
//! - [`F64x4`] and [`F32x8`]: AVX2 registers (`core::arch` intrinsics). They are used only inside
//!   functions compiled with `#[target_feature(enable = "avx2")]` (`cpu.rs` checks the CPU
//!   first); the wrappers are `#[inline(always)]`, so each intrinsic inlines into that function.
//! - [`Lanes`]: `[T; N]` with lane loops, for every other target (AVX-512 compiles the loops to
//!   zmm instructions, the baseline to SSE2) and for single-lane use (trajectories).
//!
//! Every operation has the semantics of the scalar code in [`Real`]: `max(a, b)` is
//! `if a > b { a } else { b }` (what `maxpd a, b` does, NaN and signed zeros included), `min`
//! likewise, and no operation is contracted into an FMA, so a lane's arithmetic is the same
//! whichever vector carries it (the tests compare the vector types bit for bit).

// The lane loops index several arrays at once and spell out `a = a op b` (T has no `-=`, `*=`).
#![allow(clippy::needless_range_loop, clippy::assign_op_pattern)]

use super::real::Real;
use std::ops::{Add, Mul, Sub};

/// A vector of lanes of scalar `T` with the operations the kernel needs.
pub trait Vector: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// The scalar.
    type T: Real;
    /// A lane mask (result of a comparison).
    type Mask: Copy;
    /// Lanes per vector.
    const LANES: usize;
    /// Every lane `x`.
    fn splat(x: Self::T) -> Self;
    /// Lane `l` from `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> Self::T) -> Self;
    /// Lane `l`.
    fn lane(self, l: usize) -> Self::T;
    /// `if a > b { a } else { b }` per lane.
    fn max(self, o: Self) -> Self;
    /// `if a < b { a } else { b }` per lane.
    fn min(self, o: Self) -> Self;
    /// `a > b` per lane (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// `a < b` per lane (false for NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// `a != b` per lane, for the exact small integers of contact codes.
    fn ne(self, o: Self) -> Self::Mask;
    /// `a == b` per lane, for the exact small integers of contact codes.
    fn eq(self, o: Self) -> Self::Mask;
    /// Lane-wise and of masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise or of masks.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The all-false mask.
    fn none() -> Self::Mask;
    /// `if m { a } else { b }` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// 1 where `m`, else 0 (for counters).
    fn ones(m: Self::Mask) -> Self;
}

/// `N` lanes of `T` as an array with lane loops (every target; see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<T, const N: usize>(pub [T; N]);

impl<T: Real, const N: usize> Add for Lanes<T, N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        for l in 0..N {
            self.0[l] = self.0[l] + o.0[l];
        }
        self
    }
}

impl<T: Real, const N: usize> Sub for Lanes<T, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        for l in 0..N {
            self.0[l] = self.0[l] - o.0[l];
        }
        self
    }
}

impl<T: Real, const N: usize> Mul for Lanes<T, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, o: Self) -> Self {
        for l in 0..N {
            self.0[l] = self.0[l] * o.0[l];
        }
        self
    }
}

impl<T: Real, const N: usize> Vector for Lanes<T, N> {
    type T = T;
    type Mask = [bool; N];
    const LANES: usize = N;
    #[inline(always)]
    fn splat(x: T) -> Self {
        Self([x; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> T) -> Self {
        Self(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, l: usize) -> T {
        self.0[l]
    }
    #[inline(always)]
    fn max(mut self, o: Self) -> Self {
        for l in 0..N {
            self.0[l] = self.0[l].max2(o.0[l]);
        }
        self
    }
    #[inline(always)]
    fn min(mut self, o: Self) -> Self {
        for l in 0..N {
            self.0[l] = self.0[l].min2(o.0[l]);
        }
        self
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [bool; N] {
        let mut m = [false; N];
        for l in 0..N {
            m[l] = self.0[l] > o.0[l];
        }
        m
    }
    #[inline(always)]
    fn lt(self, o: Self) -> [bool; N] {
        let mut m = [false; N];
        for l in 0..N {
            m[l] = self.0[l] < o.0[l];
        }
        m
    }
    #[inline(always)]
    fn ne(self, o: Self) -> [bool; N] {
        let mut m = [false; N];
        for l in 0..N {
            m[l] = self.0[l] != o.0[l];
        }
        m
    }
    #[inline(always)]
    fn eq(self, o: Self) -> [bool; N] {
        let mut m = [false; N];
        for l in 0..N {
            m[l] = self.0[l] == o.0[l];
        }
        m
    }
    #[inline(always)]
    fn and(mut a: [bool; N], b: [bool; N]) -> [bool; N] {
        for l in 0..N {
            a[l] &= b[l];
        }
        a
    }
    #[inline(always)]
    fn or(mut a: [bool; N], b: [bool; N]) -> [bool; N] {
        for l in 0..N {
            a[l] |= b[l];
        }
        a
    }
    #[inline(always)]
    fn none() -> [bool; N] {
        [false; N]
    }
    #[inline(always)]
    fn select(m: [bool; N], a: Self, mut b: Self) -> Self {
        for l in 0..N {
            if m[l] {
                b.0[l] = a.0[l];
            }
        }
        b
    }
    #[inline(always)]
    fn ones(m: [bool; N]) -> Self {
        let mut o = [T::ZERO; N];
        for l in 0..N {
            if m[l] {
                o[l] = T::ONE;
            }
        }
        Self(o)
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx2::{F32x8, F64x4};

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! AVX2 vectors. SAFETY (every `unsafe` block below): the intrinsics need AVX (AVX2 for
    //! none of these, but the types are only ever used inside `#[target_feature(enable =
    //! "avx2")]` functions, which `cpu.rs` calls only after detecting AVX2); loads and stores
    //! go through arrays of exactly the vector's length.
    use super::Vector;
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    macro_rules! avx_vector {
        ($name:ident, $t:ty, $n:literal, $reg:ty, $doc:literal,
         $set1:ident, $loadu:ident, $storeu:ident, $add:ident, $sub:ident, $mul:ident,
         $max:ident, $min:ident, $cmp:ident, $and:ident, $or:ident, $blendv:ident, $zero:ident) => {
            #[doc = $doc]
            #[derive(Clone, Copy, Debug)]
            pub struct $name($reg);

            impl Add for $name {
                type Output = Self;
                #[inline(always)]
                fn add(self, o: Self) -> Self {
                    Self(unsafe { $add(self.0, o.0) })
                }
            }
            impl Sub for $name {
                type Output = Self;
                #[inline(always)]
                fn sub(self, o: Self) -> Self {
                    Self(unsafe { $sub(self.0, o.0) })
                }
            }
            impl Mul for $name {
                type Output = Self;
                #[inline(always)]
                fn mul(self, o: Self) -> Self {
                    Self(unsafe { $mul(self.0, o.0) })
                }
            }

            impl Vector for $name {
                type T = $t;
                type Mask = $reg;
                const LANES: usize = $n;
                #[inline(always)]
                fn splat(x: $t) -> Self {
                    Self(unsafe { $set1(x) })
                }
                #[inline(always)]
                fn from_fn(f: impl FnMut(usize) -> $t) -> Self {
                    let a: [$t; $n] = std::array::from_fn(f);
                    Self(unsafe { $loadu(a.as_ptr()) })
                }
                #[inline(always)]
                fn lane(self, l: usize) -> $t {
                    let mut a = [0.0 as $t; $n];
                    unsafe { $storeu(a.as_mut_ptr(), self.0) };
                    a[l]
                }
                #[inline(always)]
                fn max(self, o: Self) -> Self {
                    // maxp(a, b) = a > b ? a : b, exactly `Real::max2`.
                    Self(unsafe { $max(self.0, o.0) })
                }
                #[inline(always)]
                fn min(self, o: Self) -> Self {
                    Self(unsafe { $min(self.0, o.0) })
                }
                #[inline(always)]
                fn gt(self, o: Self) -> $reg {
                    unsafe { $cmp::<_CMP_GT_OQ>(self.0, o.0) }
                }
                #[inline(always)]
                fn lt(self, o: Self) -> $reg {
                    unsafe { $cmp::<_CMP_LT_OQ>(self.0, o.0) }
                }
                #[inline(always)]
                fn ne(self, o: Self) -> $reg {
                    unsafe { $cmp::<_CMP_NEQ_OQ>(self.0, o.0) }
                }
                #[inline(always)]
                fn eq(self, o: Self) -> $reg {
                    unsafe { $cmp::<_CMP_EQ_OQ>(self.0, o.0) }
                }
                #[inline(always)]
                fn and(a: $reg, b: $reg) -> $reg {
                    unsafe { $and(a, b) }
                }
                #[inline(always)]
                fn or(a: $reg, b: $reg) -> $reg {
                    unsafe { $or(a, b) }
                }
                #[inline(always)]
                fn none() -> $reg {
                    unsafe { $zero() }
                }
                #[inline(always)]
                fn select(m: $reg, a: Self, b: Self) -> Self {
                    // blendv(b, a, m) takes a where m is set.
                    Self(unsafe { $blendv(b.0, a.0, m) })
                }
                #[inline(always)]
                fn ones(m: $reg) -> Self {
                    Self(unsafe { $and(m, $set1(1.0)) })
                }
            }
        };
    }

    avx_vector!(
        F64x4,
        f64,
        4,
        __m256d,
        "Four f64 lanes in one AVX2 register.",
        _mm256_set1_pd,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_max_pd,
        _mm256_min_pd,
        _mm256_cmp_pd,
        _mm256_and_pd,
        _mm256_or_pd,
        _mm256_blendv_pd,
        _mm256_setzero_pd
    );
    avx_vector!(
        F32x8,
        f32,
        8,
        __m256,
        "Eight f32 lanes in one AVX2 register.",
        _mm256_set1_ps,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_add_ps,
        _mm256_sub_ps,
        _mm256_mul_ps,
        _mm256_max_ps,
        _mm256_min_ps,
        _mm256_cmp_ps,
        _mm256_and_ps,
        _mm256_or_ps,
        _mm256_blendv_ps,
        _mm256_setzero_ps
    );
}

/// A scalar is a one-lane vector (single-lane trajectories, tests).
macro_rules! scalar_vector {
    ($t:ty) => {
        impl Vector for $t {
            type T = $t;
            type Mask = bool;
            const LANES: usize = 1;
            #[inline(always)]
            fn splat(x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> $t) -> Self {
                f(0)
            }
            #[inline(always)]
            fn lane(self, _: usize) -> $t {
                self
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                self.max2(o)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                self.min2(o)
            }
            #[inline(always)]
            fn gt(self, o: Self) -> bool {
                self > o
            }
            #[inline(always)]
            fn lt(self, o: Self) -> bool {
                self < o
            }
            #[inline(always)]
            fn ne(self, o: Self) -> bool {
                self != o
            }
            #[inline(always)]
            fn eq(self, o: Self) -> bool {
                self == o
            }
            #[inline(always)]
            fn and(a: bool, b: bool) -> bool {
                a & b
            }
            #[inline(always)]
            fn or(a: bool, b: bool) -> bool {
                a | b
            }
            #[inline(always)]
            fn none() -> bool {
                false
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m {
                    a
                } else {
                    b
                }
            }
            #[inline(always)]
            fn ones(m: bool) -> Self {
                if m {
                    1.0
                } else {
                    0.0
                }
            }
        }
    };
}
scalar_vector!(f64);
scalar_vector!(f32);
