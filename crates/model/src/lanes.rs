//! SIMD lane vectors of `f64` and their branch-free elementary functions.
//!
//! `F64x<N>` (crate-private) holds `N` doubles on which every [`Real`] operation acts lane by
//! lane: for `N = 8` through AVX-512 intrinsics, for `N = 4` through AVX2 ones, otherwise as a
//! plain loop. `Pair<V>` (crate-private, no intrinsics of its own) is two vectors as one of
//! twice the width: `Pair<F64x<4>>` is the 8-lane group on AVX2 ([`SimdWidth::Avx2x8`]), so the
//! batch kernels' 8-lane form runs, and is tested, on machines without AVX-512. The trait
//! `Lanes` is what the batch kernels need of a lane vector beyond [`Real`]: its width and
//! access to single lanes. Every method is `#[inline(always)]`, so when the physics is instantiated for
//! `F64x<8>` inside a function compiled with
//! `#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]` (or `F64x<4>` under
//! `#[target_feature(enable = "avx2,fma")]`) each operation is one packed zmm (ymm)
//! instruction. Writing the operations as intrinsics rather than lane loops keeps LLVM's loop
//! vectoriser from re-vectorising the 31-state loops of the integrator across states (with
//! gathers and scatters), which it otherwise does. Comparisons yield a lane mask;
//! [`Real::select`] becomes a blend.
//!
//! The transcendental functions are written once, generic over [`Real`], using only lane
//! arithmetic, comparisons and selects (no per-lane calls into libm, no data-dependent table
//! lookups, no per-lane branches):
//!
//! - [`sin_cos_kernel`]: Cody–Waite reduction by π/2 with fused multiply–adds (a three-part
//!   split of π/2; `x − k·π/2_hi` is exact in one fused operation), carried in double-double
//!   form, then the fdlibm minimax polynomials on [−π/4, π/4] with a first-order correction
//!   for the low word, and quadrant selection by blends.
//! - [`atan_kernel`] and [`atan_ratio_kernel`] (atan(u/v), one division): the Cephes reduction
//!   (thresholds tan(3π/8) and 0.66) and its degree-4/5 rational approximation.
//! - [`atan_small_kernel`]: the division-free series the Cardan joints use (|t| ≤ 0.12).
//!
//! The same generic code instantiated for `f64` gives the scalar kernels [`sin_cos_poly`],
//! [`sin_poly`] and [`atan_poly`]; a lane of `F64x<N>` is bitwise equal to the scalar kernel
//! evaluated on that lane: every [`Real::mul_add`] is one correctly rounded fused
//! multiply–add on every path (`vfmadd…pd` in the lanes, `f64::mul_add` in the scalar code),
//! and LLVM does not contract a separate `a * b + c` without fast-math flags.
//!
//! [`SimdWidth`] chooses the lane width at run time.

#![allow(clippy::excessive_precision)] // coefficients quoted as published (fdlibm, Cephes)

use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::real::Real;
// The elementary-function kernels live beside `Real` (which the scalar `f64` implements with
// them); their lane instances are these same functions.
pub use crate::real::{
    atan_kernel, atan_poly, atan_ratio_kernel, atan_small_kernel, sin_cos_kernel, sin_cos_poly,
    sin_kernel, sin_poly, SIN_COS_MAX_ARG,
};

// ---------------------------------------------------------------------------------------------
// Lane vector and mask
// ---------------------------------------------------------------------------------------------

/// `N` doubles operated on lane by lane; aligned to 64 bytes (one zmm register, one cache line).
///
/// # Soundness
///
/// For `N = 8` every operation is an AVX-512 intrinsic, for `N = 4` an AVX2/FMA one; other
/// widths are plain loops. Operating on an `F64x<8>` (`F64x<4>`) is therefore only valid on a
/// CPU with avx512f and avx512dq (avx2 and fma). The type is private to this crate and is
/// only instantiated at those widths inside the `#[target_feature]` kernels of
/// [`crate::batch`] and `crate::bench_support`, which are reached only after
/// [`SimdWidth::detect_hardware`] found the features, and in tests that check the same first.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct F64x<const N: usize>(pub(crate) [f64; N]);

/// Lane mask of an [`F64x<N>`] comparison: all bits set in a lane where the predicate holds,
/// none elsewhere (the layout of AVX2 compare results).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(64))]
pub(crate) struct Mask<const N: usize>(pub(crate) [u64; N]);

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The intrinsic forms of the lane operations, by width. Each function is `unsafe`: the
    //! caller guarantees the CPU has the features (see [`super::F64x`]) and that `N` is the
    //! width named by the module (8 for `z`, 4 for `y`), so the arrays are one register wide.
    use super::{F64x, Mask};
    use core::arch::x86_64::*;

    pub(super) mod z {
        //! 8 lanes, avx512f + avx512dq.
        use super::*;

        #[inline(always)]
        pub unsafe fn ld<const N: usize>(a: &F64x<N>) -> __m512d {
            // SAFETY: N = 8 and F64x is 64-byte aligned (caller's contract).
            unsafe { _mm512_load_pd(a.0.as_ptr()) }
        }
        #[inline(always)]
        pub unsafe fn st<const N: usize>(v: __m512d) -> F64x<N> {
            let mut out = F64x([0.0; N]);
            // SAFETY: as for `ld`.
            unsafe { _mm512_store_pd(out.0.as_mut_ptr(), v) };
            out
        }
        #[inline(always)]
        pub unsafe fn mask<const N: usize>(k: __mmask8) -> Mask<N> {
            let mut out = Mask([0; N]);
            // SAFETY: as for `ld`; avx512dq.
            unsafe { _mm512_store_si512(out.0.as_mut_ptr().cast(), _mm512_movm_epi64(k)) };
            out
        }
        #[inline(always)]
        pub unsafe fn kmask<const N: usize>(m: &Mask<N>) -> __mmask8 {
            // SAFETY: as for `ld`; avx512dq.
            unsafe { _mm512_movepi64_mask(_mm512_load_si512(m.0.as_ptr().cast())) }
        }
    }

    pub(super) mod y {
        //! 4 lanes, avx2 + fma.
        use super::*;

        #[inline(always)]
        pub unsafe fn ld<const N: usize>(a: &F64x<N>) -> __m256d {
            // SAFETY: N = 4 and F64x is 64-byte aligned (caller's contract).
            unsafe { _mm256_load_pd(a.0.as_ptr()) }
        }
        #[inline(always)]
        pub unsafe fn st<const N: usize>(v: __m256d) -> F64x<N> {
            let mut out = F64x([0.0; N]);
            // SAFETY: as for `ld`.
            unsafe { _mm256_store_pd(out.0.as_mut_ptr(), v) };
            out
        }
        #[inline(always)]
        pub unsafe fn mask<const N: usize>(v: __m256d) -> Mask<N> {
            let mut out = Mask([0; N]);
            // SAFETY: as for `ld`.
            unsafe { _mm256_store_pd(out.0.as_mut_ptr().cast(), v) };
            out
        }
        #[inline(always)]
        pub unsafe fn vmask<const N: usize>(m: &Mask<N>) -> __m256d {
            // SAFETY: as for `ld`.
            unsafe { _mm256_load_pd(m.0.as_ptr().cast()) }
        }
    }
}

/// Lane width served by intrinsics: 8 (AVX-512), 4 (AVX2) or 0 (plain loops).
#[inline(always)]
const fn isa(n: usize) -> usize {
    if cfg!(target_arch = "x86_64") && (n == 8 || n == 4) {
        n
    } else {
        0
    }
}

/// `$body8` for 8 lanes, `$body4` for 4, `$generic` otherwise; the bodies run in `unsafe`
/// under the [`F64x`] soundness contract.
macro_rules! by_width {
    ($n:expr, z => $body8:expr, y => $body4:expr, _ => $generic:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[allow(unused_imports)]
            use core::arch::x86_64::*;
            #[allow(unused_imports)]
            use x86::{y, z};
            match isa($n) {
                // SAFETY: see the `F64x` soundness contract: 8-lane vectors exist only where
                // the CPU has avx512f/dq, 4-lane ones only where it has avx2/fma.
                8 => unsafe { $body8 },
                // SAFETY: as above.
                4 => unsafe { $body4 },
                _ => $generic,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $generic
        }
    }};
}

impl<const N: usize> F64x<N> {
    /// Every lane set to `v`.
    #[inline(always)]
    pub(crate) fn splat(v: f64) -> Self {
        by_width!(N, z => z::st(_mm512_set1_pd(v)), y => y::st(_mm256_set1_pd(v)), _ => F64x([v; N]))
    }

    /// Lane `i` set to `f(i)`.
    #[inline(always)]
    pub(crate) fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(i);
        }
        F64x(out)
    }

    /// `f` applied lane by lane to `self` and `other`.
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i], other.0[i]);
        }
        F64x(out)
    }

    /// Lane-wise predicate, generic form.
    #[inline(always)]
    fn cmp(self, other: Self, f: impl Fn(f64, f64) -> bool) -> Mask<N> {
        let mut out = [0; N];
        for i in 0..N {
            out[i] = if f(self.0[i], other.0[i]) {
                u64::MAX
            } else {
                0
            };
        }
        Mask(out)
    }
}

impl<const N: usize> Default for F64x<N> {
    /// All lanes zero.
    #[inline(always)]
    fn default() -> Self {
        Self::splat(0.0)
    }
}

#[cfg_attr(not(test), allow(dead_code))]
impl<const N: usize> Mask<N> {
    /// Every lane set to `v`.
    #[inline(always)]
    pub(crate) fn splat(v: bool) -> Self {
        Mask([if v { u64::MAX } else { 0 }; N])
    }

    /// Lane `i` set to `f(i)`.
    #[inline(always)]
    pub(crate) fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        let mut out = [0; N];
        for i in 0..N {
            out[i] = if f(i) { u64::MAX } else { 0 };
        }
        Mask(out)
    }

    /// The value of lane `i` (panics if `i >= N`).
    #[inline(always)]
    pub(crate) fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }

    /// Lane-wise `and`.
    #[inline(always)]
    pub(crate) fn and(self, other: Self) -> Self {
        by_width!(N,
            z => z::mask(z::kmask(&self) & z::kmask(&other)),
            y => y::mask(_mm256_and_pd(y::vmask(&self), y::vmask(&other))),
            _ => Mask(core::array::from_fn(|i| self.0[i] & other.0[i])))
    }

    /// Lane-wise `or`.
    #[inline(always)]
    pub(crate) fn or(self, other: Self) -> Self {
        by_width!(N,
            z => z::mask(z::kmask(&self) | z::kmask(&other)),
            y => y::mask(_mm256_or_pd(y::vmask(&self), y::vmask(&other))),
            _ => Mask(core::array::from_fn(|i| self.0[i] | other.0[i])))
    }

    /// Lane-wise complement.
    #[inline(always)]
    pub(crate) fn negate(self) -> Self {
        Mask(core::array::from_fn(|i| !self.0[i]))
    }

    /// `true` when every lane is set.
    #[inline(always)]
    pub(crate) fn all(self) -> bool {
        by_width!(N,
            z => z::kmask(&self) == 0xFF,
            y => _mm256_movemask_pd(y::vmask(&self)) == 0xF,
            _ => self.0.iter().all(|&m| m != 0))
    }

    /// `true` when at least one lane is set.
    #[inline(always)]
    pub(crate) fn any(self) -> bool {
        by_width!(N,
            z => z::kmask(&self) != 0,
            y => _mm256_movemask_pd(y::vmask(&self)) != 0,
            _ => self.0.iter().any(|&m| m != 0))
    }
}

macro_rules! lane_binop {
    ($trait:ident, $method:ident, $assign_trait:ident, $assign_method:ident, $op:tt, $z:ident, $y:ident) => {
        impl<const N: usize> $trait for F64x<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                by_width!(N,
                    z => z::st($z(z::ld(&self), z::ld(&rhs))),
                    y => y::st($y(y::ld(&self), y::ld(&rhs))),
                    _ => self.zip(rhs, |a, b| a $op b))
            }
        }
        impl<const N: usize> $assign_trait for F64x<N> {
            #[inline(always)]
            fn $assign_method(&mut self, rhs: Self) {
                *self = *self $op rhs;
            }
        }
    };
}

lane_binop!(Add, add, AddAssign, add_assign, +, _mm512_add_pd, _mm256_add_pd);
lane_binop!(Sub, sub, SubAssign, sub_assign, -, _mm512_sub_pd, _mm256_sub_pd);
lane_binop!(Mul, mul, MulAssign, mul_assign, *, _mm512_mul_pd, _mm256_mul_pd);
lane_binop!(Div, div, DivAssign, div_assign, /, _mm512_div_pd, _mm256_div_pd);

impl<const N: usize> Neg for F64x<N> {
    type Output = Self;
    /// Flips the sign bit of every lane, exactly as `-x` does for `f64`.
    #[inline(always)]
    fn neg(self) -> Self {
        by_width!(N,
            z => z::st(_mm512_xor_pd(z::ld(&self), _mm512_set1_pd(-0.0))),
            y => y::st(_mm256_xor_pd(y::ld(&self), _mm256_set1_pd(-0.0))),
            _ => F64x(core::array::from_fn(|i| -self.0[i])))
    }
}

/// A comparison by width: AVX-512 predicate mask, AVX2 vector compare, or the generic loop.
macro_rules! lane_cmp {
    ($a:expr, $b:expr, $pred:ident, $op:tt) => {
        by_width!(N,
            z => z::mask(_mm512_cmp_pd_mask::<$pred>(z::ld(&$a), z::ld(&$b))),
            y => y::mask(_mm256_cmp_pd::<$pred>(y::ld(&$a), y::ld(&$b))),
            _ => $a.cmp($b, |x, y| x $op y))
    };
}

impl<const N: usize> Real for F64x<N> {
    type Mask = Mask<N>;
    const STAGES_WRITTEN_OUT: bool = N >= 4;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x::splat(v)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        by_width!(N,
            z => z::st(_mm512_sqrt_pd(z::ld(&self))),
            y => y::st(_mm256_sqrt_pd(y::ld(&self))),
            _ => F64x(core::array::from_fn(|i| self.0[i].sqrt())))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        sin_cos_kernel(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        sin_kernel(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        atan_kernel(self)
    }
    /// One fused multiply–add per lane: `vfmadd` at 8 and 4 lanes, `f64::mul_add` otherwise
    /// (bitwise the same, each correctly rounded).
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        by_width!(N,
            z => z::st(_mm512_fmadd_pd(z::ld(&self), z::ld(&a), z::ld(&b))),
            y => y::st(_mm256_fmadd_pd(y::ld(&self), y::ld(&a), y::ld(&b))),
            _ => F64x(core::array::from_fn(|i| self.0[i].mul_add(a.0[i], b.0[i]))))
    }
    /// [`Real::quadrant`] by the bits of `k_biased` (as `f64` does): bit 0 of k blends sin
    /// and cos, bit 1 of k (of k + 1), shifted to the sign bit, flips the sign of sin (of cos).
    #[inline(always)]
    fn quadrant(k_biased: Self, s: Self, c: Self) -> (Self, Self) {
        by_width!(N,
        z => {
            let k = _mm512_castpd_si512(z::ld(&k_biased));
            let odd = _mm512_test_epi64_mask(k, _mm512_set1_epi64(1));
            let (s, c) = (z::ld(&s), z::ld(&c));
            let sv = _mm512_mask_blend_pd(odd, s, c);
            let cv = _mm512_mask_blend_pd(odd, c, s);
            let sign = _mm512_set1_epi64(i64::MIN);
            let sin_sign = _mm512_and_si512(_mm512_slli_epi64::<62>(k), sign);
            let k1 = _mm512_add_epi64(k, _mm512_set1_epi64(1));
            let cos_sign = _mm512_and_si512(_mm512_slli_epi64::<62>(k1), sign);
            (
                z::st(_mm512_xor_pd(sv, _mm512_castsi512_pd(sin_sign))),
                z::st(_mm512_xor_pd(cv, _mm512_castsi512_pd(cos_sign))),
            )
        },
        y => {
            let k = _mm256_castpd_si256(y::ld(&k_biased));
            // blendv reads the sign bit: bit 0 of k moved there
            let odd = _mm256_castsi256_pd(_mm256_slli_epi64::<63>(k));
            let (s, c) = (y::ld(&s), y::ld(&c));
            let sv = _mm256_blendv_pd(s, c, odd);
            let cv = _mm256_blendv_pd(c, s, odd);
            let sign = _mm256_set1_epi64x(i64::MIN);
            let sin_sign = _mm256_and_si256(_mm256_slli_epi64::<62>(k), sign);
            let k1 = _mm256_add_epi64(k, _mm256_set1_epi64x(1));
            let cos_sign = _mm256_and_si256(_mm256_slli_epi64::<62>(k1), sign);
            (
                y::st(_mm256_xor_pd(sv, _mm256_castsi256_pd(sin_sign))),
                y::st(_mm256_xor_pd(cv, _mm256_castsi256_pd(cos_sign))),
            )
        },
        _ => {
            let mut out = (F64x::splat(0.0), F64x::splat(0.0));
            for i in 0..N {
                let (si, ci) = crate::real::quadrant_by_bits(k_biased.0[i], s.0[i], c.0[i]);
                out.0 .0[i] = si;
                out.1 .0[i] = ci;
            }
            out
        })
    }
    /// Clears the sign bit of every lane, as `f64::abs`.
    #[inline(always)]
    fn abs(self) -> Self {
        by_width!(N,
            z => z::st(_mm512_andnot_pd(_mm512_set1_pd(-0.0), z::ld(&self))),
            y => y::st(_mm256_andnot_pd(_mm256_set1_pd(-0.0), y::ld(&self))),
            _ => F64x(core::array::from_fn(|i| self.0[i].abs())))
    }
    /// Same per-lane semantics as the `f64` implementation: `other` where `other < self`, else
    /// `self` (this is exactly x86 `minpd(other, self)`).
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        by_width!(N,
            z => z::st(_mm512_min_pd(z::ld(&other), z::ld(&self))),
            y => y::st(_mm256_min_pd(y::ld(&other), y::ld(&self))),
            _ => self.zip(other, |a, b| if b < a { b } else { a }))
    }
    /// Same per-lane semantics as the `f64` implementation: `other` where `other > self`, else
    /// `self` (this is exactly x86 `maxpd(other, self)`).
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        by_width!(N,
            z => z::st(_mm512_max_pd(z::ld(&other), z::ld(&self))),
            y => y::st(_mm256_max_pd(y::ld(&other), y::ld(&self))),
            _ => self.zip(other, |a, b| if b > a { b } else { a }))
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Mask<N> {
        lane_cmp!(self, other, _CMP_GT_OQ, >)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> Mask<N> {
        lane_cmp!(self, other, _CMP_LT_OQ, <)
    }
    #[inline(always)]
    fn le(self, other: Self) -> Mask<N> {
        lane_cmp!(self, other, _CMP_LE_OQ, <=)
    }
    #[inline(always)]
    fn select(mask: Mask<N>, a: Self, b: Self) -> Self {
        by_width!(N,
            z => z::st(_mm512_mask_blend_pd(z::kmask(&mask), z::ld(&b), z::ld(&a))),
            y => y::st(_mm256_blendv_pd(y::ld(&b), y::ld(&a), y::vmask(&mask))),
            _ => F64x(core::array::from_fn(|i| if mask.0[i] != 0 { a.0[i] } else { b.0[i] })))
    }
    /// |x| < inf is false exactly for ±inf and NaN (an ordered compare).
    #[inline(always)]
    fn is_finite(self) -> Mask<N> {
        Real::abs(self).lt(F64x::splat(f64::INFINITY))
    }
    #[inline(always)]
    fn mask_and(a: Mask<N>, b: Mask<N>) -> Mask<N> {
        a.and(b)
    }
    #[inline(always)]
    fn mask_all(m: Mask<N>) -> bool {
        m.all()
    }
}
// ---------------------------------------------------------------------------------------------
// Lane groups: the vector types the batch kernels pack sets into
// ---------------------------------------------------------------------------------------------

/// A lane vector the batch integrator packs parameter sets into: `LANES` doubles, each lane
/// one set, with access to single lanes and to single lanes of its masks.
pub(crate) trait Lanes: Real {
    /// Doubles per vector.
    const LANES: usize;
    /// Lane `i` set to `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// The value of lane `i` (panics if `i >= LANES`).
    fn lane(self, i: usize) -> f64;
    /// Sets lane `i` to `v` (panics if `i >= LANES`).
    fn set_lane(&mut self, i: usize, v: f64);
    /// A mask with every lane set to `v`.
    fn mask_splat(v: bool) -> Self::Mask;
    /// Lane `i` of a mask.
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    /// Sets lane `i` of a mask to `v`.
    fn mask_set_lane(m: &mut Self::Mask, i: usize, v: bool);
}

impl<const N: usize> Lanes for F64x<N> {
    const LANES: usize = N;
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F64x::from_fn(f)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        self.0[i] = v;
    }
    #[inline(always)]
    fn mask_splat(v: bool) -> Mask<N> {
        Mask::splat(v)
    }
    #[inline(always)]
    fn mask_lane(m: Mask<N>, i: usize) -> bool {
        m.lane(i)
    }
    #[inline(always)]
    fn mask_set_lane(m: &mut Mask<N>, i: usize, v: bool) {
        m.0[i] = if v { u64::MAX } else { 0 };
    }
}

/// Two lane vectors as one of twice the width: lanes `0..V::LANES` in the first half, the
/// rest in the second. Every operation is the half's operation on each half, so a lane
/// computes exactly what it computes in `V` (and, through `V`, what the scalar kernels
/// compute). `Pair<F64x<4>>` is the 8-lane group on an AVX2 machine: the 8-lane form of the
/// batch kernels, run where AVX-512 is absent. No intrinsic and no `unsafe` of its own: it
/// inherits the soundness contract of `V` (for `F64x<4>`, a CPU with avx2 and fma).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pair<V>(pub(crate) V, pub(crate) V);

macro_rules! pair_binop {
    ($trait:ident, $method:ident, $assign_trait:ident, $assign_method:ident) => {
        impl<V: Real> $trait for Pair<V> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                Pair(self.0.$method(rhs.0), self.1.$method(rhs.1))
            }
        }
        impl<V: Real> $assign_trait for Pair<V> {
            #[inline(always)]
            fn $assign_method(&mut self, rhs: Self) {
                *self = (*self).$method(rhs);
            }
        }
    };
}

pair_binop!(Add, add, AddAssign, add_assign);
pair_binop!(Sub, sub, SubAssign, sub_assign);
pair_binop!(Mul, mul, MulAssign, mul_assign);
pair_binop!(Div, div, DivAssign, div_assign);

impl<V: Real> Neg for Pair<V> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

impl<V: Real> Real for Pair<V> {
    type Mask = (V::Mask, V::Mask);

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Pair(V::splat(v), V::splat(v))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s0, c0) = self.0.sin_cos();
        let (s1, c1) = self.1.sin_cos();
        (Pair(s0, s1), Pair(c0, c1))
    }
    #[inline(always)]
    fn sin(self) -> Self {
        Pair(self.0.sin(), self.1.sin())
    }
    #[inline(always)]
    fn atan(self) -> Self {
        Pair(self.0.atan(), self.1.atan())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        Pair(self.0.min(other.0), self.1.min(other.1))
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        Pair(self.0.max(other.0), self.1.max(other.1))
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        Pair(self.0.mul_add(a.0, b.0), self.1.mul_add(a.1, b.1))
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Self::Mask {
        (self.0.gt(other.0), self.1.gt(other.1))
    }
    #[inline(always)]
    fn lt(self, other: Self) -> Self::Mask {
        (self.0.lt(other.0), self.1.lt(other.1))
    }
    #[inline(always)]
    fn le(self, other: Self) -> Self::Mask {
        (self.0.le(other.0), self.1.le(other.1))
    }
    #[inline(always)]
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self {
        Pair(V::select(mask.0, a.0, b.0), V::select(mask.1, a.1, b.1))
    }
    #[inline(always)]
    fn is_finite(self) -> Self::Mask {
        (self.0.is_finite(), self.1.is_finite())
    }
    #[inline(always)]
    fn mask_and(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        (V::mask_and(a.0, b.0), V::mask_and(a.1, b.1))
    }
    #[inline(always)]
    fn mask_all(m: Self::Mask) -> bool {
        V::mask_all(m.0) && V::mask_all(m.1)
    }
    #[inline(always)]
    fn quadrant(k_biased: Self, s: Self, c: Self) -> (Self, Self) {
        let (s0, c0) = V::quadrant(k_biased.0, s.0, c.0);
        let (s1, c1) = V::quadrant(k_biased.1, s.1, c.1);
        (Pair(s0, s1), Pair(c0, c1))
    }
}

impl<V: Lanes> Lanes for Pair<V> {
    const LANES: usize = 2 * V::LANES;
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let lo = V::from_fn(&mut f);
        Pair(lo, V::from_fn(|i| f(V::LANES + i)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        if i < V::LANES {
            self.0.lane(i)
        } else {
            self.1.lane(i - V::LANES)
        }
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        if i < V::LANES {
            self.0.set_lane(i, v)
        } else {
            self.1.set_lane(i - V::LANES, v)
        }
    }
    #[inline(always)]
    fn mask_splat(v: bool) -> Self::Mask {
        (V::mask_splat(v), V::mask_splat(v))
    }
    #[inline(always)]
    fn mask_lane(m: Self::Mask, i: usize) -> bool {
        if i < V::LANES {
            V::mask_lane(m.0, i)
        } else {
            V::mask_lane(m.1, i - V::LANES)
        }
    }
    #[inline(always)]
    fn mask_set_lane(m: &mut Self::Mask, i: usize, v: bool) {
        if i < V::LANES {
            V::mask_set_lane(&mut m.0, i, v)
        } else {
            V::mask_set_lane(&mut m.1, i - V::LANES, v)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Run-time width dispatch
// ---------------------------------------------------------------------------------------------

/// The lane width a batch kernel should use on this machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimdWidth {
    /// One lane, plain `f64` code.
    Scalar,
    /// Four lanes (`F64x<4>`) under `#[target_feature(enable = "avx2,fma")]`.
    Avx2,
    /// Eight lanes as two AVX2 halves (`Pair<F64x<4>>`) under
    /// `#[target_feature(enable = "avx2,fma")]`: the 8-lane form of every batch kernel (lane
    /// groups of 8, their packing, padding and queue) on any AVX2 machine. Never chosen by
    /// [`SimdWidth::detect`] (it is no faster than [`SimdWidth::Avx2`]); asked for by name
    /// (`DRIVESWEEP_SIMD=avx2x8`) and by the tests, which hold it bitwise to the other widths.
    Avx2x8,
    /// Eight lanes (`F64x<8>`) under `#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]`.
    Avx512,
}

/// Environment variable that chooses another width than the detected one: `scalar`, `avx2`,
/// `avx2x8` or `avx512`.
pub const SIMD_ENV_VAR: &str = "DRIVESWEEP_SIMD";

impl SimdWidth {
    /// Every width, narrowest first.
    pub const ALL: [SimdWidth; 4] = [
        SimdWidth::Scalar,
        SimdWidth::Avx2,
        SimdWidth::Avx2x8,
        SimdWidth::Avx512,
    ];

    /// The width to use: [`SimdWidth::detect_hardware`], or the width the environment
    /// variable `DRIVESWEEP_SIMD` names (`scalar`, `avx2`, `avx2x8` or `avx512`,
    /// case-insensitive) when this CPU runs it. An unrecognised value, or a width the CPU
    /// cannot run, is ignored and the detected width is used.
    pub fn detect() -> SimdWidth {
        let requested = std::env::var(SIMD_ENV_VAR).ok();
        Self::resolve(requested.as_deref(), Self::detect_hardware())
    }

    /// The widest width the CPU supports, ignoring the environment: `Avx512`, `Avx2` or
    /// `Scalar` (never `Avx2x8`, which runs wherever `Avx2` does).
    ///
    /// `Avx512` requires avx512f, avx512dq, avx512vl, avx2 and fma (every feature the 8-lane
    /// kernels are compiled with); `Avx2` requires avx2 and fma. Non-x86 targets get `Scalar`.
    pub fn detect_hardware() -> SimdWidth {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        {
            let avx2 =
                std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
            let avx512 = avx2
                && std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512dq")
                && std::is_x86_feature_detected!("avx512vl");
            if avx512 {
                return SimdWidth::Avx512;
            }
            if avx2 {
                return SimdWidth::Avx2;
            }
        }
        SimdWidth::Scalar
    }

    /// Whether a CPU whose widest width is `hardware` (a value of
    /// [`SimdWidth::detect_hardware`]) runs this width's kernels: every width needs the
    /// instructions of its own intrinsics, `Avx2x8` those of `Avx2`.
    pub fn runs_on(self, hardware: SimdWidth) -> bool {
        let level = |w: SimdWidth| match w {
            SimdWidth::Scalar => 0,
            SimdWidth::Avx2 | SimdWidth::Avx2x8 => 1,
            SimdWidth::Avx512 => 2,
        };
        level(self) <= level(hardware)
    }

    /// Whether this CPU runs this width's kernels.
    pub fn runs_here(self) -> bool {
        self.runs_on(Self::detect_hardware())
    }

    /// This width where `hardware` runs it, else `hardware` itself (the widest it has).
    pub fn on(self, hardware: SimdWidth) -> SimdWidth {
        if self.runs_on(hardware) {
            self
        } else {
            hardware
        }
    }

    /// The width chosen for a `requested` name (the environment value, if any) on hardware
    /// whose widest supported width is `hardware`: the request when it is recognised and
    /// `hardware` runs it, else `hardware`.
    pub fn resolve(requested: Option<&str>, hardware: SimdWidth) -> SimdWidth {
        match requested.and_then(SimdWidth::parse) {
            Some(w) => w.on(hardware),
            None => hardware,
        }
    }

    /// Parses `scalar`, `avx2`, `avx2x8` or `avx512` (case-insensitive, surrounding blanks
    /// ignored).
    pub fn parse(name: &str) -> Option<SimdWidth> {
        let name = name.trim();
        Self::ALL
            .into_iter()
            .find(|w| w.name().eq_ignore_ascii_case(name))
    }

    /// Lanes per lane group: 8, 8, 4 or 1.
    pub fn lanes(self) -> usize {
        match self {
            SimdWidth::Avx512 | SimdWidth::Avx2x8 => 8,
            SimdWidth::Avx2 => 4,
            SimdWidth::Scalar => 1,
        }
    }

    /// `"avx512"`, `"avx2x8"`, `"avx2"` or `"scalar"` (the names `DRIVESWEEP_SIMD` accepts).
    pub fn name(self) -> &'static str {
        match self {
            SimdWidth::Avx512 => "avx512",
            SimdWidth::Avx2x8 => "avx2x8",
            SimdWidth::Avx2 => "avx2",
            SimdWidth::Scalar => "scalar",
        }
    }

    /// The widths this CPU runs and those it does not, in words, for a test's output:
    /// `"ran: scalar, avx2 (4 lanes), avx2x8 (8 lanes); not on this CPU: avx512"`.
    pub fn report(ran: &[SimdWidth]) -> String {
        let named = |w: &SimdWidth| match w.lanes() {
            1 => w.name().to_string(),
            n => format!("{} ({n} lanes)", w.name()),
        };
        let ran_text: Vec<String> = ran.iter().map(named).collect();
        let missing: Vec<&str> = Self::ALL
            .iter()
            .filter(|w| !ran.contains(w))
            .map(|w| w.name())
            .collect();
        if missing.is_empty() {
            format!("ran: {}", ran_text.join(", "))
        } else {
            format!(
                "ran: {}; not on this CPU: {}",
                ran_text.join(", "),
                missing.join(", ")
            )
        }
    }

    /// Every width this CPU runs, narrowest first.
    pub fn all_here() -> Vec<SimdWidth> {
        Self::ALL.into_iter().filter(|w| w.runs_here()).collect()
    }
}

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

/// Writes a line straight to this process's stderr, past libtest's output capture, so that
/// `cargo test` shows it for a passing test too (which SIMD widths really ran).
#[cfg(test)]
pub(crate) fn announce(text: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::{ATAN_MID, FRAC_PI_2, FRAC_PI_4, PIO2_LO, T3P8};

    /// SplitMix64.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
        /// Sign-symmetric, log-uniform magnitude in [10^lo, 10^hi).
        fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
            let m = 10f64.powf(self.uniform(lo, hi));
            if self.next_u64() & 1 == 0 {
                m
            } else {
                -m
            }
        }
    }

    /// Spacing of doubles at |v|: 2^(e−52) for |v| in [2^e, 2^(e+1)), 2^−1074 when subnormal.
    fn ulp_of(v: f64) -> f64 {
        let a = v.abs();
        if a < f64::MIN_POSITIVE {
            f64::from_bits(1)
        } else {
            f64::from_bits(a.to_bits() + 1) - a
        }
    }

    /// Error of `got` in units of the last place of `want` (0 when both NaN).
    fn ulp_err(got: f64, want: f64) -> f64 {
        if got.is_nan() && want.is_nan() {
            return 0.0;
        }
        if got.is_nan() || want.is_nan() {
            return f64::INFINITY;
        }
        if got == want {
            return 0.0;
        }
        (got - want).abs() / ulp_of(want)
    }

    #[derive(Default)]
    struct Worst {
        ulp: f64,
        at: f64,
        count: usize,
        differ: usize,
    }
    impl Worst {
        fn add(&mut self, x: f64, got: f64, want: f64) {
            let e = ulp_err(got, want);
            self.count += 1;
            if e > 0.0 {
                self.differ += 1;
            }
            if e > self.ulp || (e.is_nan() && !self.ulp.is_nan()) {
                self.ulp = e;
                self.at = x;
            }
        }
        fn report(&self, what: &str) {
            eprintln!(
                "{what}: max error {:.3} ulp at x = {:e} ({:#018x}); {} of {} points differ from std",
                self.ulp,
                self.at,
                self.at.to_bits(),
                self.differ,
                self.count
            );
        }
    }

    /// Nearest double to k·π/2 (double-double product with a fused multiply–add).
    fn near_multiple_of_pio2(k: f64) -> f64 {
        let p = k * FRAC_PI_2;
        let e = k.mul_add(FRAC_PI_2, -p);
        p + (e + k * PIO2_LO)
    }

    /// Doubles in (0, 1e5] closest to a multiple of π/2 (|x − kπ/2| down to 6.2e-19), found
    /// offline from the continued fraction of 2^(e−51)/π for each binade e.
    const HARD_PIO2: [u64; 30] = [
        0x4046c6cbc45dc8de, // 45.553093477052, residual 6.19e-19
        0x4056c6cbc45dc8de, // 91.106186954104, residual 1.24e-18
        0x4066c6cbc45dc8de, // 182.212373908208, residual 2.48e-18
        0x4076c6cbc45dc8de, // 364.424747816416, residual 4.95e-18
        0x4086c6cbc45dc8de, // 728.849495632832, residual 9.90e-18
        0x4096c6cbc45dc8de, // 1457.698991265664, residual 1.98e-17
        0x40a6c6cbc45dc8de, // 2915.397982531328, residual 3.96e-17
        0x3ff921fb54442d18, // 1.5707963267948966, residual 6.12e-17
        0x40b6c6cbc45dc8de, // 5830.795965062656, residual 7.92e-17
        0x400921fb54442d18, // 3.141592653589793, residual 1.22e-16
        0x40e67e57cdd4dc54, // 46066.74387591393, residual 1.36e-16
        0x40c6c6cbc45dc8de, // 11661.591930125313, residual 1.58e-16
        0x3ff921fb54442d19, // 1.5707963267948968, residual 1.61e-16
        0x40d635e3d74befca, // 22743.560015663308, residual 1.81e-16
        0x4012d97c7f3321d2, // 4.71238898038469, residual 1.84e-16
        0x40f65a1dd290660f, // 91553.86390724055, residual 2.26e-16
        0x4049eb0b2ee64e81, // 51.83627878423159, residual 2.44e-16
        0x401921fb54442d18, // 6.283185307179586, residual 2.45e-16
        0x4043a28c59d5433b, // 39.269908169872416, residual 2.46e-16
        0x40f67e57cdd4dc54, // 92133.48775182787, residual 2.72e-16
        0x3ff921fb54442d17, // 1.5707963267948963, residual 2.83e-16
        0x401f6a7a2955385e, // 7.853981633974483, residual 3.06e-16
        0x40d6c6cbc45dc8de, // 23323.183860250625, residual 3.17e-16
        0x400921fb54442d19, // 3.1415926535897936, residual 3.22e-16
        0x40c5a4fbea3a16b6, // 11081.968085537996, residual 3.39e-16
        0x40e635e3d74befca, // 45487.120031326616, residual 3.62e-16
        0x4022d97c7f3321d2, // 9.42477796076938, residual 3.67e-16
        0x40bfe691f24548fd, // 8166.5701030066675, residual 3.79e-16
        0x40b4832c1016648e, // 5251.172120475339, residual 4.19e-16
        0x4025fdbbe9bba775, // 10.995574287564276, residual 4.29e-16
    ];

    fn sin_cos_points() -> Vec<f64> {
        let mut xs = Vec::new();
        // Dense grid over [-1e5, 1e5], step 0.1 (offset so the grid is not on round decimals).
        for i in 0..=2_000_000 {
            xs.push(-1e5 + 0.1 * i as f64 + 0.012_345_678_9);
        }
        // Fine grid over [-8, 8].
        for i in 0..=1_600_000 {
            xs.push(-8.0 + 1e-5 * i as f64);
        }
        // Small magnitudes, log spaced, both signs, and the zeros and smallest numbers.
        for i in 0..=3_200 {
            let m = 10f64.powf(-320.0 + 0.1 * i as f64);
            xs.push(m);
            xs.push(-m);
        }
        xs.extend([
            0.0,
            -0.0,
            f64::from_bits(1),
            -f64::from_bits(1),
            f64::MIN_POSITIVE,
        ]);
        // Random points: uniform on [-1e5, 1e5] and log-uniform magnitudes up to 1e5.
        let mut rng = Rng(0x5EED_0001);
        for _ in 0..1_000_000 {
            xs.push(rng.uniform(-1e5, 1e5));
            xs.push(rng.log_uniform(-12.0, 5.0));
        }
        // The doubles nearest k·π/2 and their neighbours, for every k with |kπ/2| ≤ 1e5.
        for k in -63_662i64..=63_662 {
            let x = near_multiple_of_pio2(k as f64);
            for d in -4i64..=4 {
                xs.push(f64::from_bits((x.to_bits() as i64 + d) as u64));
            }
            // Odd multiples of π/4 (quadrant boundaries of the reduction).
            xs.push(near_multiple_of_pio2(k as f64 + 0.5));
        }
        for bits in HARD_PIO2 {
            for d in -2i64..=2 {
                let x = f64::from_bits((bits as i64 + d) as u64);
                xs.push(x);
                xs.push(-x);
            }
        }
        xs.retain(|x| x.abs() <= 1e5);
        xs
    }

    #[test]
    fn sin_cos_max_ulp_error_vs_std() {
        let mut ws = Worst::default();
        let mut wc = Worst::default();
        for x in sin_cos_points() {
            let (s, c) = sin_cos_poly(x);
            ws.add(x, s, x.sin());
            wc.add(x, c, x.cos());
            assert!(
                s.to_bits() == x.sin().to_bits() || x != 0.0,
                "sin(±0) must be ±0"
            );
        }
        ws.report("sin, |x| <= 1e5");
        wc.report("cos, |x| <= 1e5");
        assert!(ws.ulp <= 2.0, "sin error {} ulp at {:e}", ws.ulp, ws.at);
        assert!(wc.ulp <= 2.0, "cos error {} ulp at {:e}", wc.ulp, wc.at);
    }

    /// Beyond the model's range but inside the exact-reduction range |k| < 2^20.
    #[test]
    fn sin_cos_extended_range() {
        let mut ws = Worst::default();
        let mut wc = Worst::default();
        let mut rng = Rng(0x5EED_0002);
        let mut xs: Vec<f64> = (0..500_000).map(|_| rng.uniform(-1.6e6, 1.6e6)).collect();
        for _ in 0..20_000 {
            let k = (rng.next_u64() % (1 << 20)) as f64 - 1.0;
            let x = near_multiple_of_pio2(k);
            for d in -2i64..=2 {
                xs.push(f64::from_bits((x.to_bits() as i64 + d) as u64));
            }
        }
        for x in xs {
            let (s, c) = sin_cos_poly(x);
            ws.add(x, s, x.sin());
            wc.add(x, c, x.cos());
        }
        ws.report("sin, |x| <= 1.6e6");
        wc.report("cos, |x| <= 1.6e6");
        assert!(ws.ulp <= 2.0 && wc.ulp <= 2.0);
    }

    #[test]
    fn sin_cos_special_values() {
        for x in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -2e50,
            SIN_COS_MAX_ARG,
        ] {
            let (s, c) = sin_cos_poly(x);
            assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
        }
        assert_eq!(sin_cos_poly(0.0).0.to_bits(), 0.0f64.to_bits());
        assert_eq!(sin_cos_poly(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sin_cos_poly(0.0).1, 1.0);
        assert_eq!(sin_cos_poly(-0.0).1, 1.0);
        // Bounded and roughly right just below the NaN cut-off.
        let x = SIN_COS_MAX_ARG * 0.99;
        let (s, c) = sin_cos_poly(x);
        assert!(s.abs() <= 1.0 && c.abs() <= 1.0);
        // Odd/even symmetry is exact.
        let mut rng = Rng(0x5EED_0003);
        for _ in 0..100_000 {
            let x = rng.log_uniform(-8.0, 6.0);
            let (s, c) = sin_cos_poly(x);
            let (sn, cn) = sin_cos_poly(-x);
            assert_eq!(s.to_bits(), (-sn).to_bits());
            assert_eq!(c.to_bits(), cn.to_bits());
        }
    }

    #[test]
    fn atan_max_ulp_error_vs_std() {
        let mut w = Worst::default();
        let mut check = |x: f64| w.add(x, atan_poly(x), x.atan());
        // Log spaced over (1e-300, 1e300), 200 points per decade, both signs.
        for i in 0..=120_000 {
            let m = 10f64.powf(-300.0 + 600.0 * i as f64 / 120_000.0);
            check(m);
            check(-m);
        }
        // Dense over [-10, 10] (covers both reduction thresholds).
        for i in 0..=2_000_000 {
            check(-10.0 + 1e-5 * i as f64);
        }
        // Doubles around the thresholds and 1.
        for c in [ATAN_MID, T3P8, 1.0, 0.5, 2.0] {
            for d in -1000i64..=1000 {
                let x = f64::from_bits((c.to_bits() as i64 + d) as u64);
                check(x);
                check(-x);
            }
        }
        let mut rng = Rng(0x5EED_0004);
        for _ in 0..1_000_000 {
            check(rng.log_uniform(-300.0, 300.0));
            check(rng.log_uniform(-2.0, 2.0));
        }
        for x in [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::from_bits(1),
            -f64::from_bits(1),
            f64::EPSILON,
            1e-8,
        ] {
            check(x);
            assert_eq!(atan_poly(x).to_bits(), x.atan().to_bits(), "atan({x:e})");
        }
        w.report("atan over all finite f64 and ±inf");
        assert!(w.ulp <= 2.0, "atan error {} ulp at {:e}", w.ulp, w.at);
        assert!(atan_poly(f64::NAN).is_nan());
        assert_eq!(atan_poly(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    /// Mixed inputs for the bitwise lane-versus-scalar comparisons.
    fn mixed_inputs(n: usize) -> Vec<f64> {
        let mut rng = Rng(0x5EED_0005);
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::from_bits(1),
            1e300,
            -3e15,
            T3P8,
            ATAN_MID,
            FRAC_PI_4,
        ];
        while xs.len() < n {
            xs.push(rng.uniform(-1e5, 1e5));
            xs.push(rng.log_uniform(-20.0, 20.0));
            xs.push(rng.uniform(-4.0, 4.0));
        }
        xs.truncate(n - n % 8);
        xs
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    fn lanes_equal_scalar<V: Lanes>() {
        let xs = mixed_inputs(400_000);
        for chunk in xs.chunks_exact(V::LANES) {
            let v = V::from_fn(|i| chunk[i]);
            let (s, c) = Real::sin_cos(v);
            let s_only = Real::sin(v);
            let a = Real::atan(v);
            for i in 0..V::LANES {
                let (ss, cc) = sin_cos_poly(chunk[i]);
                assert!(same(s.lane(i), ss), "sin lane {i} x={:e}", chunk[i]);
                assert!(same(c.lane(i), cc), "cos lane {i} x={:e}", chunk[i]);
                assert!(same(s_only.lane(i), sin_poly(chunk[i])));
                assert!(
                    same(a.lane(i), atan_poly(chunk[i])),
                    "atan x={:e}",
                    chunk[i]
                );
            }
        }
    }

    /// Runs `check` for every lane type of a width this CPU runs (the `F64x` soundness
    /// contract), the generic loop widths 1 and 2 always, and prints which ran.
    fn at_every_width(what: &str, check: &dyn Fn(SimdWidth)) {
        let ran = SimdWidth::all_here();
        for &w in &ran {
            check(w);
        }
        announce(&format!("{what}: {}", SimdWidth::report(&ran)));
        assert!(
            ran.contains(&SimdWidth::Avx2x8) || !SimdWidth::Avx2.runs_here(),
            "the 8-lane form runs wherever AVX2 does"
        );
    }

    /// Dispatches a generic check on the lane type of width `w`.
    macro_rules! on_lanes {
        ($w:expr, $f:ident) => {
            match $w {
                SimdWidth::Scalar => $f::<F64x<1>>(),
                SimdWidth::Avx2 => $f::<F64x<4>>(),
                SimdWidth::Avx2x8 => $f::<Pair<F64x<4>>>(),
                SimdWidth::Avx512 => $f::<F64x<8>>(),
            }
        };
    }

    /// The fused reduction is exact far beyond the model's angles: random arguments up to 2⁴⁰
    /// and the doubles nearest k·π/2 for |k| up to 2³⁸ stay within 2 ulp of std.
    #[test]
    fn sin_cos_far_range() {
        let mut ws = Worst::default();
        let mut wc = Worst::default();
        let mut rng = Rng(0x5EED_0005);
        let mut xs: Vec<f64> = (0..300_000).map(|_| rng.log_uniform(6.0, 12.0)).collect();
        for _ in 0..20_000 {
            let k = (rng.next_u64() % (1 << 38)) as f64;
            let x = near_multiple_of_pio2(k);
            for d in -2i64..=2 {
                xs.push(f64::from_bits((x.to_bits() as i64 + d) as u64));
            }
        }
        for x in xs {
            let (s, c) = sin_cos_poly(x);
            ws.add(x, s, x.sin());
            wc.add(x, c, x.cos());
            let (sn, cn) = sin_cos_poly(-x);
            ws.add(-x, sn, (-x).sin());
            wc.add(-x, cn, (-x).cos());
        }
        ws.report("sin, |x| <= 1e12");
        wc.report("cos, |x| <= 1e12");
        assert!(ws.ulp <= 2.0 && wc.ulp <= 2.0);
    }

    /// The quadrant read from the bits of k + 1.5·2⁵² is the one the lane arithmetic finds,
    /// bitwise, for negative and positive k, at every width this CPU runs.
    #[test]
    fn quadrant_by_bits_equals_quadrant_by_arithmetic() {
        use crate::real::{quadrant_by_arithmetic, quadrant_by_bits};
        const TO_INT: f64 = 6_755_399_441_055_744.0;
        let mut rng = Rng(0x5EED_0006);
        for i in 0..200_000u64 {
            let k = if i < 2_000 {
                i as f64 - 1_000.0
            } else {
                (rng.next_u64() % (1 << 50)) as f64 - (1u64 << 49) as f64
            };
            let (s, c) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
            let kb = k + TO_INT;
            let (ws, wc) = quadrant_by_arithmetic(kb, s, c);
            let (gs, gc) = quadrant_by_bits(kb, s, c);
            assert_eq!(
                (gs.to_bits(), gc.to_bits()),
                (ws.to_bits(), wc.to_bits()),
                "k = {k}"
            );
        }
        at_every_width("quadrant lanes = by arithmetic", &|w| {
            on_lanes!(w, quadrant_lanes)
        });
        quadrant_lanes::<F64x<2>>();
    }

    fn quadrant_lanes<V: Lanes>() {
        const TO_INT: f64 = 6_755_399_441_055_744.0;
        for k0 in -40i64..40 {
            let kb = V::from_fn(|i| (k0 + i as i64) as f64 + TO_INT);
            let s = V::from_fn(|i| 0.1 + i as f64 * 0.01);
            let c = V::from_fn(|i| -0.7 + i as f64 * 0.03);
            let (gs, gc) = V::quadrant(kb, s, c);
            for i in 0..V::LANES {
                let want = crate::real::quadrant_by_arithmetic(kb.lane(i), s.lane(i), c.lane(i));
                assert_eq!(
                    gs.lane(i).to_bits(),
                    want.0.to_bits(),
                    "k = {}",
                    k0 + i as i64
                );
                assert_eq!(
                    gc.lane(i).to_bits(),
                    want.1.to_bits(),
                    "k = {}",
                    k0 + i as i64
                );
            }
        }
    }

    /// The joints' series: within 1 ulp of std over |t| ≤ ATAN_SMALL_MAX; and the
    /// joint's argument (1 − c)·s·k/(c·k² + s²) stays below 0.0721 at every angle below 30°.
    #[test]
    fn atan_small_series() {
        use crate::real::ATAN_SMALL_MAX;
        let mut w = Worst::default();
        for i in 0..=1_000_000 {
            let t = ATAN_SMALL_MAX * (i as f64 / 1_000_000.0);
            w.add(t, atan_small_kernel(t), t.atan());
            w.add(-t, atan_small_kernel(-t), (-t).atan());
        }
        let mut rng = Rng(0x5EED_0007);
        for _ in 0..200_000 {
            let t = rng.log_uniform(-300.0, ATAN_SMALL_MAX.log10());
            w.add(t, atan_small_kernel(t), t.atan());
        }
        w.report("atan series, |t| <= 0.12");
        assert!(
            w.ulp <= 1.0,
            "atan series error {} ulp at {:e}",
            w.ulp,
            w.at
        );
        let c = 30f64.to_radians().cos();
        let mut largest = 0.0f64;
        for i in 0..100_000 {
            let x = i as f64 * 1e-4;
            let (s, k) = x.sin_cos();
            largest = largest.max(((1.0 - c) * s * k / (c * k * k + s * s)).abs());
        }
        assert!(
            largest <= 0.0721 && largest > 0.0719,
            "largest argument {largest}"
        );
    }

    #[test]
    fn lanes_equal_scalar_kernel_at_every_width() {
        at_every_width("sin/cos/atan lanes = scalar kernels", &|w| {
            on_lanes!(w, lanes_equal_scalar)
        });
    }

    /// The generic (loop) lane widths, and a pair of them.
    #[test]
    fn lanes_equal_scalar_kernel_generic_widths() {
        lanes_equal_scalar::<F64x<1>>();
        lanes_equal_scalar::<F64x<2>>();
        lanes_equal_scalar::<Pair<F64x<2>>>();
    }

    /// The kernels compiled for AVX-512 (8 lanes), two AVX2 halves (8 lanes) and AVX2
    /// (4 lanes), and the one-lane form, give the scalar bits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_equal_scalar_kernel_under_target_features() {
        fn eval<V: Lanes>(x: &[f64], out: &mut Vec<[f64; 3]>) {
            for chunk in x.chunks_exact(V::LANES) {
                let v = V::from_fn(|i| chunk[i]);
                let (s, c) = Real::sin_cos(v);
                let a = Real::atan(v);
                for i in 0..V::LANES {
                    out.push([s.lane(i), c.lane(i), a.lane(i)]);
                }
            }
        }
        #[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
        unsafe fn eval8(x: &[f64], out: &mut Vec<[f64; 3]>) {
            eval::<F64x<8>>(x, out)
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn eval2x4(x: &[f64], out: &mut Vec<[f64; 3]>) {
            eval::<Pair<F64x<4>>>(x, out)
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn eval4(x: &[f64], out: &mut Vec<[f64; 3]>) {
            eval::<F64x<4>>(x, out)
        }
        let xs = mixed_inputs(200_000);
        let mut outs = Vec::new();
        let mut ran = vec![];
        for w in SimdWidth::all_here() {
            let mut out = Vec::new();
            match w {
                // SAFETY: `runs_here()`: avx512f/dq/vl and fma are present.
                SimdWidth::Avx512 => unsafe { eval8(&xs, &mut out) },
                // SAFETY: `runs_here()`: avx2 and fma are present.
                SimdWidth::Avx2x8 => unsafe { eval2x4(&xs, &mut out) },
                // SAFETY: as above.
                SimdWidth::Avx2 => unsafe { eval4(&xs, &mut out) },
                SimdWidth::Scalar => eval::<F64x<1>>(&xs, &mut out),
            }
            outs.push(out);
            ran.push(w);
        }
        announce(&format!(
            "kernels under #[target_feature]: {}",
            SimdWidth::report(&ran)
        ));
        for out in &outs {
            assert_eq!(out.len(), xs.len());
            for (x, got) in xs.iter().zip(out) {
                let (s, c) = sin_cos_poly(*x);
                assert!(same(got[0], s) && same(got[1], c) && same(got[2], atan_poly(*x)));
            }
        }
    }

    /// Special lanes for the semantics tests.
    const SPECIAL: [f64; 8] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -0.0,
        0.0,
        -1.5,
        2.5,
        f64::MIN_POSITIVE,
    ];

    /// Pairs of lane vectors: every special value against every other (lanes cycled
    /// through `SPECIAL`), then random magnitudes over ten decades.
    fn special_pairs<V: Lanes>() -> Vec<(V, V)> {
        let mut rng = Rng(0x5EED_0006);
        let mut pairs = Vec::new();
        for rot in 0..8 {
            let a = V::from_fn(|i| SPECIAL[i % 8]);
            let b = V::from_fn(|i| SPECIAL[(i + rot) % 8]);
            pairs.push((a, b));
        }
        for _ in 0..1000 {
            let a = V::from_fn(|_| rng.log_uniform(-5.0, 5.0));
            let b = V::from_fn(|_| rng.log_uniform(-5.0, 5.0));
            pairs.push((a, b));
        }
        pairs
    }

    fn compare_select_semantics<V: Lanes>() {
        let n = V::LANES;
        for (a, b) in special_pairs::<V>() {
            let (gt, lt, le) = (a.gt(b), a.lt(b), a.le(b));
            let fin = Real::is_finite(a);
            let sel = V::select(lt, a, b);
            let (mn, mx, ab) = (Real::min(a, b), Real::max(a, b), Real::abs(a));
            for i in 0..n {
                let (x, y) = (a.lane(i), b.lane(i));
                assert_eq!(V::mask_lane(gt, i), Real::gt(x, y));
                assert_eq!(V::mask_lane(lt, i), Real::lt(x, y));
                assert_eq!(V::mask_lane(le, i), Real::le(x, y));
                assert_eq!(V::mask_lane(fin, i), Real::is_finite(x));
                assert!(same(sel.lane(i), f64::select(x < y, x, y)));
                assert!(same(mn.lane(i), Real::min(x, y)));
                assert!(same(mx.lane(i), Real::max(x, y)));
                assert!(same(ab.lane(i), x.abs()));
            }
        }
        // is_finite: NaN and both infinities are not finite, everything else is.
        let fin = Real::is_finite(V::from_fn(|i| SPECIAL[i % 8]));
        for i in 0..n {
            assert_eq!(V::mask_lane(fin, i), i % 8 >= 3, "NaN, ±inf are not finite");
        }
        // min/max follow the f64 implementation: the second argument only where it compares.
        let nan = V::splat(f64::NAN);
        let one = V::splat(1.0);
        for i in 0..n {
            assert!(Real::min(nan, one).lane(i).is_nan());
            assert_eq!(Real::min(one, nan).lane(i), 1.0);
            assert!(Real::max(nan, one).lane(i).is_nan());
            assert_eq!(Real::max(one, nan).lane(i), 1.0);
        }
        // Masks: built lane by lane, combined, read back.
        let mut m = V::mask_splat(false);
        let mut k = V::mask_splat(true);
        for i in 0..n {
            V::mask_set_lane(&mut m, i, i % 2 == 0);
            V::mask_set_lane(&mut k, i, i < n / 2);
        }
        let both = V::mask_and(m, k);
        for i in 0..n {
            assert_eq!(V::mask_lane(both, i), i % 2 == 0 && i < n / 2);
        }
        assert_eq!(V::mask_all(m), n == 1);
        assert!(V::mask_all(V::mask_splat(true)));
        assert!(!V::mask_all(V::mask_splat(false)));
        // set_lane and lane agree, and touch one lane only
        let mut v = V::splat(-1.0);
        v.set_lane(n - 1, 7.0);
        for i in 0..n {
            assert_eq!(v.lane(i), if i == n - 1 { 7.0 } else { -1.0 });
        }
    }

    #[test]
    fn compare_select_min_max_abs_is_finite_lane_semantics() {
        at_every_width("compare/select/min/max/abs/masks", &|w| {
            on_lanes!(w, compare_select_semantics)
        });
        compare_select_semantics::<F64x<2>>();
        compare_select_semantics::<Pair<F64x<2>>>();
        // the AVX-512 form's own mask type, where the CPU runs it
        if SimdWidth::Avx512.runs_here() {
            let m = Mask::<8>::from_fn(|i| i % 2 == 0);
            let n = Mask::<8>::from_fn(|i| i < 4);
            assert_eq!(m.or(n).0, Mask::from_fn(|i| i % 2 == 0 || i < 4).0);
            assert_eq!(m.negate().0, Mask::from_fn(|i| i % 2 == 1).0);
            assert!(m.any() && !Mask::<8>::splat(false).any());
        }
        let m = Mask::<4>::from_fn(|i| i % 2 == 0);
        assert_eq!(m.or(Mask::splat(false)).0, m.0);
        assert_eq!(m.negate().negate(), m);
        assert!(m.any() && !Mask::<4>::splat(false).any());
    }

    fn arithmetic_lane_by_lane<V: Lanes + DivAssign>() {
        for (a, b) in special_pairs::<V>() {
            let results = [
                (a + b, 0),
                (a - b, 1),
                (a * b, 2),
                (a / b, 3),
                (Real::sqrt(a), 4),
                (-a, 5),
                (Real::mul_add(a, b, a), 6),
            ];
            let mut acc = [a; 4];
            acc[0] += b;
            acc[1] -= b;
            acc[2] *= b;
            acc[3] /= b;
            for i in 0..V::LANES {
                let (x, y) = (a.lane(i), b.lane(i));
                let want = [x + y, x - y, x * y, x / y, x.sqrt(), -x, x.mul_add(y, x)];
                for (got, k) in results {
                    assert!(same(got.lane(i), want[k]), "op {k} lane {i}: {x} {y}");
                }
                for k in 0..4 {
                    assert!(same(acc[k].lane(i), want[k]), "assign op {k}");
                }
            }
        }
        let v = V::from_fn(|i| i as f64);
        for i in 0..V::LANES {
            assert_eq!(v.lane(i), i as f64);
        }
    }

    #[test]
    fn arithmetic_equals_f64_lane_by_lane() {
        at_every_width("arithmetic lanes = f64", &|w| {
            on_lanes!(w, arithmetic_lane_by_lane)
        });
        arithmetic_lane_by_lane::<F64x<2>>();
        assert_eq!(F64x::<4>::splat(2.5).0, [2.5; 4]);
        assert_eq!(<F64x<4> as Real>::splat(2.5).0, [2.5; 4]);
        assert_eq!(core::mem::align_of::<F64x<8>>(), 64);
        assert_eq!(core::mem::size_of::<F64x<8>>(), 64);
    }

    #[test]
    fn simd_width_resolution() {
        use SimdWidth::*;
        assert_eq!(
            (Avx512.lanes(), Avx2x8.lanes(), Avx2.lanes(), Scalar.lanes()),
            (8, 8, 4, 1)
        );
        for w in SimdWidth::ALL {
            assert_eq!(SimdWidth::parse(w.name()), Some(w));
            assert!(w.runs_on(w));
            assert!(w.runs_on(Avx512));
        }
        assert_eq!(SimdWidth::parse(" AVX2 "), Some(Avx2));
        assert_eq!(SimdWidth::parse("AVX2x8"), Some(Avx2x8));
        assert_eq!(SimdWidth::parse("sse"), None);
        assert_eq!(SimdWidth::resolve(None, Avx512), Avx512);
        assert_eq!(SimdWidth::resolve(Some("scalar"), Avx512), Scalar);
        assert_eq!(SimdWidth::resolve(Some("avx2"), Avx512), Avx2);
        assert_eq!(SimdWidth::resolve(Some("avx2x8"), Avx512), Avx2x8);
        assert_eq!(SimdWidth::resolve(Some("avx2x8"), Avx2), Avx2x8);
        assert_eq!(SimdWidth::resolve(Some("avx2x8"), Scalar), Scalar);
        assert_eq!(SimdWidth::resolve(Some("avx512"), Avx2), Avx2);
        assert_eq!(SimdWidth::resolve(Some("avx512"), Scalar), Scalar);
        assert_eq!(SimdWidth::resolve(Some("bogus"), Avx2), Avx2);
        assert!(!Avx512.runs_on(Avx2) && !Avx2.runs_on(Scalar) && !Avx2x8.runs_on(Scalar));
        assert_eq!(Avx512.on(Avx2), Avx2);
        assert_eq!(Avx2x8.on(Avx2), Avx2x8);
        assert_eq!(
            SimdWidth::report(&[Scalar, Avx2, Avx2x8]),
            "ran: scalar, avx2 (4 lanes), avx2x8 (8 lanes); not on this CPU: avx512"
        );
        let hw = SimdWidth::detect_hardware();
        assert!(SimdWidth::detect().runs_on(hw));
        assert_ne!(hw, Avx2x8, "never detected: it is asked for");
        eprintln!("detected: {} ({} lanes)", hw.name(), hw.lanes());
    }
}
