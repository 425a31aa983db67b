//! The number type the physics is written over.
//!
//! The right-hand side, the integrator step and the response measures are written once,
//! generic over [`Real`]. `f64` is the scalar reference; the batch integrator instantiates the
//! same code for SIMD lane vectors, where every comparison yields a lane mask and every branch
//! becomes a blend ([`Real::select`]).

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number, or a vector of real numbers operated on lane by lane.
///
/// Implementations must compute every operation to within a few units in the last place of the
/// correctly rounded `f64` result, over the argument ranges the model produces (angles grow to
/// thousands of radians).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Lane mask: `bool` for scalars.
    type Mask: Copy;

    /// Every lane set to `v`.
    fn splat(v: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// `(sin x, cos x)`, x in radians, any magnitude.
    fn sin_cos(self) -> (Self, Self);
    /// `sin x`, x in radians, any magnitude.
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    /// Arc tangent, result in (−π/2, π/2).
    fn atan(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Lane-wise minimum (no NaN semantics are relied upon).
    fn min(self, other: Self) -> Self;
    /// Lane-wise maximum (no NaN semantics are relied upon).
    fn max(self, other: Self) -> Self;
    /// Fused or unfused `self * a + b` (implementations choose; both paths must agree to 1e-9).
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    /// Mask of lanes where `self > other`.
    fn gt(self, other: Self) -> Self::Mask;
    /// Mask of lanes where `self < other`.
    fn lt(self, other: Self) -> Self::Mask;
    /// Mask of lanes where `self <= other`.
    fn le(self, other: Self) -> Self::Mask;
    /// Per lane: `a` where `mask` is set, `b` elsewhere.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Mask of lanes whose value is finite (not NaN, not infinite).
    fn is_finite(self) -> Self::Mask;
    /// Lane-wise `and` of two masks.
    fn mask_and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `true` when every lane of the mask is set.
    fn mask_all(m: Self::Mask) -> bool;
}

impl Real for f64 {
    type Mask = bool;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        // The lanes' own kernels, not libm: a scalar run is then bitwise the run of the same
        // point in a batch lane, so both paths make the same decisions (docs/model.md §7b).
        crate::lanes::sin_cos_kernel(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        crate::lanes::sin_kernel(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        crate::lanes::atan_kernel(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn mask_and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn mask_all(m: bool) -> bool {
        m
    }
}
