//! The number type the physics is written over.
//!
//! The right-hand side, the integrator step and the response measures are written once,
//! generic over [`Real`]. `f64` is the scalar reference; the batch integrator instantiates the
//! same code for SIMD lane vectors, where every comparison yields a lane mask and every branch
//! becomes a blend ([`Real::select`]).

#![allow(clippy::excessive_precision)] // coefficients quoted as published (fdlibm, Cephes)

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

    /// Whether RK4's later stages are written out, each with its own inlined right-hand side
    /// ([`crate::rk4::rk4_later_stages`]), rather than one loop around one evaluation. Written
    /// out, the compiler keeps no loop-invariant copies of the constants a stage reads (it
    /// hoisted them out of the stage loop into stack slots, about a hundred copies a step):
    /// the batch step measured 4–7 % faster on AVX2 and AVX-512, at a longer compile. True
    /// for the lane vectors of 4 and 8 lanes (the AVX2 and AVX-512 kernels); the scalar path
    /// and the other widths keep the loop. The arithmetic is the same either way, bitwise.
    const STAGES_WRITTEN_OUT: bool = false;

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
    /// `self * a + b` rounded once (a fused multiply–add), in every implementation, so that
    /// the scalar path and every lane width give the same bits.
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// `(sin x, cos x)` from `(s, c) = (sin r, cos r)` of the reduced argument r = x − k·π/2,
    /// given `k_biased` = k + 1.5·2⁵² exactly (|k| < 2⁵¹): the quadrant k mod 4 chooses and
    /// signs them. The default does it with lane arithmetic and blends; `f64` and the lane
    /// vectors read k mod 4 from the low mantissa bits of `k_biased` (the same values).
    #[inline(always)]
    fn quadrant(k_biased: Self, s: Self, c: Self) -> (Self, Self) {
        quadrant_by_arithmetic(k_biased, s, c)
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
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    /// `f64::mul_add`: one `vfmadd` where the caller is compiled with FMA (the scalar hot
    /// loops are, see [`has_fma`]), else the runtime's correctly rounded `fma`: the same bits.
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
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
    fn quadrant(k_biased: Self, s: Self, c: Self) -> (Self, Self) {
        quadrant_by_bits(k_biased, s, c)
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

/// Whether this CPU does fused multiply–adds in hardware: the scalar hot loops then run in
/// functions compiled with the `fma` target feature ([`crate::rk4::rk4_step_f64`],
/// [`crate::rk4::rhs_f64`]), where each `f64` [`Real::mul_add`] is one `vfmadd`; elsewhere
/// it is a call into the runtime's correctly rounded `fma`, the same bits far slower.
#[inline(always)]
pub fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

// ---------------------------------------------------------------------------------------------
// Elementary-function kernels, generic over `Real`
// ---------------------------------------------------------------------------------------------

/// 1.5·2⁵²: adding and subtracting it rounds any |v| < 2⁵¹ to the nearest integer (ties to even).
const TO_INT: f64 = 6_755_399_441_055_744.0;

/// 2/π rounded to nearest.
const FRAC_2_PI: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
/// π/2 = PIO2_HI + PIO2_MID + PIO2_TAIL (+ 5.6e-50), each part the rounded remainder of the
/// one before.
const PIO2_HI: f64 = f64::from_bits(0x3FF9_21FB_5444_2D18);
const PIO2_MID: f64 = f64::from_bits(0x3C91_A626_3314_5C07);
const PIO2_TAIL: f64 = f64::from_bits(0xB91F_1976_B7ED_8FBC);

/// Above this |x| the quadrant rounding (`TO_INT`) is no longer valid; `sin`/`cos` return NaN.
pub const SIN_COS_MAX_ARG: f64 = 1_125_899_906_842_624.0; // 2^50

/// fdlibm minimax coefficients: sin x ≈ x + x³·(S1 + x²·(S2 + … + x²·S6)) on [−π/4, π/4].
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

/// fdlibm minimax coefficients: cos x ≈ 1 − x²/2 + x⁴·(C1 + x²·(C2 + … + x²·C6)) on [−π/4, π/4].
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// Cephes `atan`: atan t ≈ t + t·z·P(z)/Q(z), z = t², |t| ≤ 0.66.
const ATAN_P: [f64; 5] = [
    -8.750_608_600_031_904_122_785e-1,
    -1.615_753_718_733_365_076_637e1,
    -7.500_855_792_314_704_667_340e1,
    -1.228_866_684_490_136_173_410e2,
    -6.485_021_904_942_025_371_773e1,
];
/// Cephes `atan` denominator, leading coefficient 1 implied.
const ATAN_Q: [f64; 5] = [
    2.485_846_490_142_306_297_962e1,
    1.650_270_098_316_988_542_046e2,
    4.328_810_604_912_902_668_951e2,
    4.853_903_996_359_136_964_868e2,
    1.945_506_571_482_613_964_425e2,
];
/// tan(3π/8) = 1 + √2.
pub(crate) const T3P8: f64 = 2.414_213_562_373_095_048_80;
/// Lower reduction threshold of Cephes `atan` (its polynomial is accurate up to 0.66).
pub(crate) const ATAN_MID: f64 = 0.66;
/// π/2 and π/4 rounded, and π/2 − fl(π/2).
pub(crate) const FRAC_PI_2: f64 = core::f64::consts::FRAC_PI_2;
pub(crate) const FRAC_PI_4: f64 = core::f64::consts::FRAC_PI_4;
pub(crate) const PIO2_LO: f64 = 6.123_233_995_736_765_886_130e-17;

/// Nearest integer to `v` (ties to even), valid for |v| < 2⁵¹.
#[inline(always)]
fn round_to_int<T: Real>(v: T) -> T {
    (v + T::splat(TO_INT)) - T::splat(TO_INT)
}

/// Knuth's TwoSum: `s = fl(a + b)` and the exact error `e`, `s + e = a + b`.
#[inline(always)]
fn two_sum<T: Real>(a: T, b: T) -> (T, T) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// Dekker's FastTwoSum (requires |a| ≥ |b| or a = 0): `s = fl(a + b)`, `s + e = a + b`.
#[inline(always)]
fn fast_two_sum<T: Real>(a: T, b: T) -> (T, T) {
    let s = a + b;
    let e = b - (s - a);
    (s, e)
}

/// Horner evaluation of `c[0]·z^(n−1) + … + c[n−1]`.
#[inline(always)]
fn horner<T: Real, const M: usize>(z: T, c: [f64; M]) -> T {
    let mut acc = T::splat(c[0]);
    for &ci in &c[1..] {
        acc = acc.mul_add(z, T::splat(ci));
    }
    acc
}

/// Horner evaluation of the monic `z^M + c[0]·z^(M−1) + … + c[M−1]`.
#[inline(always)]
fn horner_monic<T: Real, const M: usize>(z: T, c: [f64; M]) -> T {
    let mut acc = z + T::splat(c[0]);
    for &ci in &c[1..] {
        acc = acc.mul_add(z, T::splat(ci));
    }
    acc
}

/// `sin(hi + lo)` for |hi| ≤ π/4, |lo| ≤ ulp(hi)/2.
#[inline(always)]
fn sin_reduced<T: Real>(hi: T, lo: T, z: T) -> T {
    // sin(h + l) = h + h³·S(h²) + l·(1 − h²/2) + O(l·h³ + l²): the leading term h is added last.
    let v = z * hi;
    let r = horner(z, [S6, S5, S4, S3, S2]);
    let half_z = T::splat(0.5) * z;
    let low = (-half_z).mul_add(lo, lo);
    hi + v.mul_add(z.mul_add(r, T::splat(S1)), low)
}

/// `cos(hi + lo)` for |hi| ≤ π/4, |lo| ≤ ulp(hi)/2.
#[inline(always)]
fn cos_reduced<T: Real>(hi: T, lo: T, z: T) -> T {
    // cos(h + l) = 1 − h²/2 + h⁴·C(h²) − h·l + O(l·h³ + l²). w = fl(1 − h²/2); its rounding
    // error (1 − w) − h²/2 is exact (1 − w is exact by Sterbenz, and the remainder of a rounded
    // difference is representable), and is carried into the small terms.
    let half_z = T::splat(0.5) * z;
    let one = T::splat(1.0);
    let w = one - half_z;
    let r = horner(z, [C6, C5, C4, C3, C2, C1]);
    let small = (-hi).mul_add(lo, z * (z * r));
    w + (((one - w) - half_z) + small)
}

/// Cody–Waite reduction with fused multiply–adds: `x = k·π/2 + (hi + lo)` with `k` an
/// integer and |hi| ≤ π/4 (slightly more where the rounding of `k` is inexact). Returns
/// `(k + 1.5·2⁵², hi, lo)`: the biased `k` carries k mod 4 in its low mantissa bits.
///
/// `x − k·PIO2_HI` is exact in one fused multiply–add for every |k| the kernel accepts: both
/// terms are multiples of 2⁻⁵² (of 2⁻⁵³ when |x| < 1, where |k| ≤ 1), and the difference is
/// below 1 in magnitude, so it fits in 53 bits. The product `k·PIO2_MID` is carried with its
/// exact error (a second fused multiply–add), the difference in double-double; what is left
/// out, |k|·5.6e-50 and the rounding of the tail, is below 2⁻¹⁰⁰·|hi| for |x| < 2⁵⁰.
#[inline(always)]
fn reduce_pio2<T: Real>(x: T) -> (T, T, T) {
    let k_biased = x.mul_add(T::splat(FRAC_2_PI), T::splat(TO_INT));
    let k = k_biased - T::splat(TO_INT);
    let r0 = (-k).mul_add(T::splat(PIO2_HI), x);
    let p = k * T::splat(PIO2_MID);
    let p_err = k.mul_add(T::splat(PIO2_MID), -p);
    let (s, e) = two_sum(r0, -p);
    let tail = (-k).mul_add(T::splat(PIO2_TAIL), e - p_err);
    let (hi, lo) = fast_two_sum(s, tail);
    (k_biased, hi, lo)
}

/// [`Real::quadrant`] with lane arithmetic: q = k mod 4 ∈ {0, 1, 2, 3} exactly
/// ((k − 1.5)/4 is never a half-integer), then sin: q = 0 → s, 1 → c, 2 → −s, 3 → −c;
/// cos: q = 0 → c, 1 → −s, 2 → −c, 3 → s.
#[inline(always)]
pub fn quadrant_by_arithmetic<T: Real>(k_biased: T, s: T, c: T) -> (T, T) {
    let k = k_biased - T::splat(TO_INT);
    let q = k - T::splat(4.0) * round_to_int((k - T::splat(1.5)) * T::splat(0.25));
    let d = (q - T::splat(2.0)).abs(); // 2, 1, 0, 1
    let swap = T::mask_and(d.gt(T::splat(0.5)), d.lt(T::splat(1.5)));
    let sin_neg = q.gt(T::splat(1.5));
    let cos_neg = T::mask_and(q.gt(T::splat(0.5)), q.lt(T::splat(2.5)));
    let sv = T::select(swap, c, s);
    let cv = T::select(swap, s, c);
    (T::select(sin_neg, -sv, sv), T::select(cos_neg, -cv, cv))
}

/// [`Real::quadrant`] of one `f64` by the bits of `k_biased`, whose mantissa holds
/// 2⁵¹ + k, so its two low bits are k mod 4: bit 0 swaps sin and cos, bit 1 of k (of k + 1)
/// is the sign of sin (of cos).
#[inline(always)]
pub fn quadrant_by_bits(k_biased: f64, s: f64, c: f64) -> (f64, f64) {
    let k = k_biased.to_bits();
    let (sv, cv) = if k & 1 != 0 { (c, s) } else { (s, c) };
    let sin_sign = (k << 62) & (1 << 63);
    let cos_sign = (k.wrapping_add(1) << 62) & (1 << 63);
    (
        f64::from_bits(sv.to_bits() ^ sin_sign),
        f64::from_bits(cv.to_bits() ^ cos_sign),
    )
}

/// `(sin x, cos x)` by a branch-free algorithm written only with [`Real`] lane operations.
///
/// Accuracy (measured against std, see the tests): ≤ 1 ulp; the reduction
/// (`reduce_pio2`) is exact to far below an ulp of the reduced argument up to 2⁵⁰. Returns NaN for
/// |x| ≥ [`SIN_COS_MAX_ARG`] (2⁵⁰) and for non-finite x. `sin(±0) = ±0`.
#[inline(always)]
pub fn sin_cos_kernel<T: Real>(x: T) -> (T, T) {
    let valid = x.abs().lt(T::splat(SIN_COS_MAX_ARG)); // false for NaN and ±inf
    let xv = T::select(valid, x, T::splat(f64::NAN));
    let (k_biased, hi, lo) = reduce_pio2(xv);
    let z = hi * hi;
    let s = sin_reduced(hi, lo, z);
    let c = cos_reduced(hi, lo, z);

    let (sin, cos) = T::quadrant(k_biased, s, c);
    // The reduction loses the sign of a zero argument; sin(±0) = ±0.
    let sin = T::select(x.abs().le(T::splat(0.0)), x, sin);
    (sin, cos)
}

/// `sin x`; the same algorithm and result as `sin_cos_kernel(x).0`.
#[inline(always)]
pub fn sin_kernel<T: Real>(x: T) -> T {
    sin_cos_kernel(x).0
}

/// Arc tangent by a branch-free algorithm written only with [`Real`] lane operations:
/// [`atan_ratio_kernel`]`(x, 1)`. Valid for every f64: atan(±0) = ±0, atan(±inf) = ±fl(π/2),
/// NaN → NaN.
#[inline(always)]
pub fn atan_kernel<T: Real>(x: T) -> T {
    atan_ratio_kernel(x, T::splat(1.0))
}

/// atan(u/v) for v > 0, with one division: the Cephes reduction applied to the ratio.
///
/// |u| > tan(3π/8)·v → π/2 + atan(−v/|u|); 0.66·v < |u| ≤ tan(3π/8)·v →
/// π/4 + atan((|u| − v)/(|u| + v)); otherwise atan(u/v) directly, with the rational
/// approximation t + t·z·P(z)/Q(z). atan(±0/v) = ±0.
#[inline(always)]
pub fn atan_ratio_kernel<T: Real>(u: T, v: T) -> T {
    let au = u.abs();
    let big = au.gt(T::splat(T3P8) * v);
    // `mid` includes `big`. One division serves the three reductions; the small-argument
    // branch keeps the sign of u.
    let mid = au.gt(T::splat(ATAN_MID) * v);
    let num = T::select(big, -v, T::select(mid, au - v, u));
    let den = T::select(big, au, T::select(mid, au + v, v));
    let t = num / den;
    let base = T::select(
        big,
        T::splat(FRAC_PI_2),
        T::select(mid, T::splat(FRAC_PI_4), T::splat(0.0)),
    );
    let more = T::select(
        big,
        T::splat(PIO2_LO),
        T::select(mid, T::splat(0.5 * PIO2_LO), T::splat(0.0)),
    );
    let z = t * t;
    let q = horner_monic(z, ATAN_Q);
    let p = horner(z, ATAN_P);
    let r = t.mul_add(z * p / q, t);
    let reduced = base + (r + more);
    let magnitude = T::select(mid, reduced, r);
    let signed = T::select(T::mask_and(mid, u.lt(T::splat(0.0))), -magnitude, magnitude);
    // t + t·(…) turns t = −0 into +0; atan(±0) = ±0.
    T::select(au.le(T::splat(0.0)), u, signed)
}

/// Largest |t| for which [`atan_small_kernel`] is accurate to rounding (its first omitted term
/// is below 2⁻⁶⁰·|t| there).
pub const ATAN_SMALL_MAX: f64 = 0.12;

/// (−1)ᵏ/(2k + 1), k = 8 … 1: the Taylor coefficients of (atan t − t)/t³ in powers of t²,
/// highest first.
const ATAN_SERIES: [f64; 8] = [
    1.0 / 17.0,
    -1.0 / 15.0,
    1.0 / 13.0,
    -1.0 / 11.0,
    1.0 / 9.0,
    -1.0 / 7.0,
    1.0 / 5.0,
    -1.0 / 3.0,
];

/// atan t for |t| ≤ [`ATAN_SMALL_MAX`]: t + t³·Σ (−1)ᵏ t²⁽ᵏ⁻¹⁾/(2k + 1), k = 1…8, no
/// division and no reduction. The first omitted term, t¹⁹/19, is below 2⁻⁶⁰·|t| for
/// |t| ≤ 0.12. The Cardan joints' argument stays below 0.0721 for every joint angle the
/// model accepts (below 30°; [`crate::driveline::CardanJoint::eval`]). atan(−0) is +0 (the
/// joints add the result to θ).
#[inline(always)]
pub fn atan_small_kernel<T: Real>(t: T) -> T {
    let z = t * t;
    t.mul_add(z * horner(z, ATAN_SERIES), t)
}

/// Scalar instance of [`sin_cos_kernel`]: bitwise what each lane of `F64x::sin_cos` returns.
#[inline]
pub fn sin_cos_poly(x: f64) -> (f64, f64) {
    sin_cos_kernel(x)
}

/// Scalar instance of [`sin_kernel`]: bitwise what each lane of `F64x::sin` returns.
#[inline]
pub fn sin_poly(x: f64) -> f64 {
    sin_kernel(x)
}

/// Scalar instance of [`atan_kernel`]: bitwise what each lane of `F64x::atan` returns.
#[inline]
pub fn atan_poly(x: f64) -> f64 {
    atan_kernel(x)
}
