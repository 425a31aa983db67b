//! Entry points for the criterion benchmarks (`crates/model/benches/batch.rs`) and `sweep
//! bench` into kernels that are otherwise crate-private. Hidden from the docs; not a stable API.
//!
//! - [`rhs_lane_evals`]: the right-hand side [`rhs`] on packed SIMD lanes (`F64x<N>`, or
//!   `Pair<F64x<4>>` for [`SimdWidth::Avx2x8`]), the
//!   very instantiation the batch integrator steps, dispatched under the same
//!   `#[target_feature]` sets as [`crate::batch`] and only after
//!   [`SimdWidth::detect_hardware`] found the features (the `F64x` soundness contract).
//! - [`fma_peak`]: the machine's floating-point peak, [`PEAK_CHAINS`] independent chains of
//!   fused multiply–adds at a width's registers, dispatched the same way.
//! - [`Counted`], [`count`], [`flops_per_set_step`]: the flops of the code as written, by
//!   running the generic physics over a number type that counts every lane operation.

use std::cell::Cell;
use std::hint::black_box;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::driveline::{initial_state, rhs, rhs_from, Derived, Phases, State, N_STATE};
use crate::lanes::{atan_kernel, sin_cos_kernel, sin_kernel, F64x, Lanes, Pair, SimdWidth};
use crate::measures::MeasureAccumulator;
use crate::orders::{OrderAccumulator, OrderList, Rotation};
use crate::params::{Params, Simulation};
use crate::real::Real;
use crate::rk4::{rk4_step, state_is_sound, Driveline};

/// Time between successive evaluations of [`rhs_lane_evals`] \[s\] (the default `dt_s`).
pub const EVAL_DT_S: f64 = 1.0e-5;

/// Evaluates the right-hand side [`rhs`] `evals` times for every set of `sets`, with
/// `simd.lanes()` sets side by side (one lane vector per quantity, as the batch integrator
/// packs them), and returns a checksum of the last derivatives and mesh forces, so that the
/// work cannot be optimised away.
///
/// Evaluation n of a set is at its initial state ([`initial_state`](crate::initial_state)) and t = n·[`EVAL_DT_S`];
/// the state is passed through [`black_box`] each time, so nothing that depends on it is
/// hoisted out of the loop. A short last group is padded with copies of its last set; the
/// padding lanes are computed but left out of the checksum (and are not part of the
/// `sets.len() × evals` set-evaluations done).
///
/// Returns `None`, doing nothing, when this CPU cannot run `simd`
/// (`!simd.runs_here()`).
pub fn rhs_lane_evals(sets: &[Derived<f64>], evals: usize, simd: SimdWidth) -> Option<f64> {
    if !simd.runs_here() {
        return None;
    }
    let mut checksum = 0.0;
    for group in sets.chunks(simd.lanes()) {
        checksum += match simd {
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx512 => {
                // SAFETY: `Avx512.runs_here()` was checked above: the CPU has avx512f,
                // avx512dq, avx512vl, avx2 and fma, every feature `evals_avx512` enables.
                unsafe { evals_avx512(group, evals) }
            }
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx2x8 => {
                // SAFETY: `Avx2x8.runs_here()` was checked above: the CPU has avx2 and fma,
                // the features `evals_avx2x8` enables.
                unsafe { evals_avx2x8(group, evals) }
            }
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            SimdWidth::Avx2 => {
                // SAFETY: `Avx2.runs_here()` was checked above: the CPU has avx2 and fma, the
                // features `evals_avx2` enables.
                unsafe { evals_avx2(group, evals) }
            }
            _ => evals_group::<F64x<1>>(group, evals),
        };
    }
    Some(checksum)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,fma")]
unsafe fn evals_avx512(sets: &[Derived<f64>], evals: usize) -> f64 {
    evals_group::<F64x<8>>(sets, evals)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn evals_avx2x8(sets: &[Derived<f64>], evals: usize) -> f64 {
    evals_group::<Pair<F64x<4>>>(sets, evals)
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,fma")]
unsafe fn evals_avx2(sets: &[Derived<f64>], evals: usize) -> f64 {
    evals_group::<F64x<4>>(sets, evals)
}

/// `evals` evaluations of up to `V::LANES` sets side by side; the checksum of the real lanes.
#[inline(always)]
fn evals_group<V: Lanes>(sets: &[Derived<f64>], evals: usize) -> f64 {
    debug_assert!(!sets.is_empty() && sets.len() <= V::LANES);
    let (d, mut y) = crate::batch::pack_group::<V>(sets);
    let mut dy = [V::splat(0.0); N_STATE];
    let mut mesh_force = V::splat(0.0);
    for n in 0..evals {
        let t = V::splat(n as f64 * EVAL_DT_S);
        // Opaque and possibly written: nothing computed from the state is loop-invariant.
        let y_opaque: &mut State<V> = black_box(&mut y);
        mesh_force = rhs(&d, t, y_opaque, &mut dy).mesh_force;
        black_box(&mut dy);
    }
    (0..sets.len())
        .map(|l| mesh_force.lane(l) + dy.iter().map(|v| v.lane(l)).sum::<f64>())
        .sum()
}

// ---------------------------------------------------------------------------------------------
// The machine's FMA peak
// ---------------------------------------------------------------------------------------------

/// Independent multiply–add chains of [`fma_peak`]. A chain's next FMA waits for its last
/// (latency 4 cycles on Zen 4/5 and on Intel since Skylake), and a core issues up to 2 a
/// cycle, so at least 8 chains keep both pipes busy; 12 leave room for a latency of 6. Twelve
/// accumulators and the two constants fit in the 16 ymm registers of AVX2.
pub const PEAK_CHAINS: usize = 12;

/// Multiplier of every chain step x ← x·[`PEAK_A`] + [`PEAK_B`] of [`fma_peak`] \[-\]. The
/// step contracts towards its fixed point [`PEAK_B`]/(1 − [`PEAK_A`]) ≈ 1, so the values stay
/// finite and normal (no subnormal slow path) however many steps run.
pub const PEAK_A: f64 = 0.999;

/// Addend of every chain step of [`fma_peak`] \[-\] (see [`PEAK_A`]).
pub const PEAK_B: f64 = 0.001;

/// What one call of [`fma_peak`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakRun {
    /// Floating-point operations done: iterations × [`PEAK_CHAINS`] × [`PeakRun::lanes`] × 2
    /// (a fused multiply–add is two flops per lane) \[flop\].
    pub flops: u64,
    /// `f64` lanes each multiply–add acts on: 8 (`Avx512`, one zmm), 4 (`Avx2` and `Avx2x8`,
    /// one ymm: the 8-lane AVX2 form is two ymm operations, the same peak), 1 (`Scalar`).
    pub lanes: usize,
    /// Sum of the final values, chain by chain and within a chain lane by lane \[-\].
    pub checksum: f64,
}

/// Start value of chain `chain`, lane `lane` of [`fma_peak`]: 1 + (8·chain + lane + 1)/128, a
/// different value in every lane, so the checksum depends on every chain's every step. None
/// is 1, the step's fixed point in floating point (fma(1, A, B) = 1): the compiler would see
/// a chain that starts there as a constant and drop it.
pub fn peak_start(chain: usize, lane: usize) -> f64 {
    1.0 + (8 * chain + lane + 1) as f64 / 128.0
}

/// Runs `iters` steps of [`PEAK_CHAINS`] independent fused multiply–add chains at the width
/// `simd` and returns the flops done and a checksum of the final values (passed through
/// [`black_box`], so the loop cannot be optimised away). Time the call to get this thread's
/// FMA throughput; run it on every worker at once for the machine's.
///
/// Per chain and lane the step is x ← x·[`PEAK_A`] + [`PEAK_B`], from [`peak_start`]:
/// `_mm512_fmadd_pd` under `avx512f` for [`SimdWidth::Avx512`], `_mm256_fmadd_pd` under
/// `avx2,fma` for [`SimdWidth::Avx2`] and [`SimdWidth::Avx2x8`], and `f64::mul_add` for
/// [`SimdWidth::Scalar`]: under `fma` where the CPU has it (one scalar `vfmadd` each), else
/// compiled for the baseline, where x86-64 makes it a call into the C library's `fma`
/// (measured 15× slower than the instruction, no peak of anything).
///
/// Returns `None`, doing nothing, when this CPU cannot run `simd` (`!simd.runs_here()`).
pub fn fma_peak(iters: u64, simd: SimdWidth) -> Option<PeakRun> {
    if !simd.runs_here() {
        return None;
    }
    let (lanes, checksum) = match simd {
        #[cfg(target_arch = "x86_64")]
        SimdWidth::Avx512 => {
            // SAFETY: `Avx512.runs_here()` was checked above: the CPU has avx512f, the one
            // feature `peak_avx512` enables.
            (8, unsafe { peak_avx512(iters) })
        }
        #[cfg(target_arch = "x86_64")]
        SimdWidth::Avx2 | SimdWidth::Avx2x8 => {
            // SAFETY: `Avx2.runs_here()` (or `Avx2x8`'s, the same features) was checked
            // above: the CPU has avx2 and fma, the features `peak_avx2` enables.
            (4, unsafe { peak_avx2(iters) })
        }
        #[cfg(target_arch = "x86_64")]
        SimdWidth::Scalar if std::is_x86_feature_detected!("fma") => {
            // SAFETY: the CPU has fma (detected just above), the feature `peak_scalar_fma`
            // enables.
            (1, unsafe { peak_scalar_fma(iters) })
        }
        _ => (1, peak_scalar(iters)),
    };
    let fmas = iters.saturating_mul((PEAK_CHAINS * lanes) as u64);
    Some(PeakRun {
        flops: fmas.saturating_mul(2),
        lanes,
        checksum: black_box(checksum),
    })
}

/// [`fma_peak`]'s chains in plain `f64` (inlined into [`peak_scalar_fma`], so compiled there
/// with its features).
#[inline(always)]
fn peak_scalar(iters: u64) -> f64 {
    let mut x: [f64; PEAK_CHAINS] = std::array::from_fn(|c| peak_start(c, 0));
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = v.mul_add(PEAK_A, PEAK_B);
        }
    }
    x.iter().sum()
}

/// [`peak_scalar`] with `f64::mul_add` one scalar FMA instruction.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn peak_scalar_fma(iters: u64) -> f64 {
    peak_scalar(iters)
}

/// The start values of [`fma_peak`]'s chains, `LANES` lanes each, chain after chain.
fn peak_starts<const LANES: usize>() -> [[f64; LANES]; PEAK_CHAINS] {
    std::array::from_fn(|c| std::array::from_fn(|l| peak_start(c, l)))
}

/// The checksum of [`PeakRun`]: chain by chain, lane by lane.
fn peak_sum<const LANES: usize>(x: &[[f64; LANES]; PEAK_CHAINS]) -> f64 {
    x.iter().flatten().sum()
}

/// [`fma_peak`]'s chains in ymm registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn peak_avx2(iters: u64) -> f64 {
    use core::arch::x86_64::*;
    let mut out = peak_starts::<4>();
    let a = _mm256_set1_pd(PEAK_A);
    let b = _mm256_set1_pd(PEAK_B);
    let mut x = [_mm256_setzero_pd(); PEAK_CHAINS];
    for (v, start) in x.iter_mut().zip(&out) {
        // SAFETY: `start` is an array of 4 f64, the 32 bytes an unaligned load reads.
        *v = unsafe { _mm256_loadu_pd(start.as_ptr()) };
    }
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = _mm256_fmadd_pd(*v, a, b);
        }
    }
    for (v, end) in x.iter().zip(out.iter_mut()) {
        // SAFETY: `end` is an array of 4 f64, the 32 bytes an unaligned store writes.
        unsafe { _mm256_storeu_pd(end.as_mut_ptr(), *v) };
    }
    peak_sum(&out)
}

/// [`fma_peak`]'s chains in zmm registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn peak_avx512(iters: u64) -> f64 {
    use core::arch::x86_64::*;
    let mut out = peak_starts::<8>();
    let a = _mm512_set1_pd(PEAK_A);
    let b = _mm512_set1_pd(PEAK_B);
    let mut x = [_mm512_setzero_pd(); PEAK_CHAINS];
    for (v, start) in x.iter_mut().zip(&out) {
        // SAFETY: `start` is an array of 8 f64, the 64 bytes an unaligned load reads.
        *v = unsafe { _mm512_loadu_pd(start.as_ptr()) };
    }
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = _mm512_fmadd_pd(*v, a, b);
        }
    }
    for (v, end) in x.iter().zip(out.iter_mut()) {
        // SAFETY: `end` is an array of 8 f64, the 64 bytes an unaligned store writes.
        unsafe { _mm512_storeu_pd(end.as_mut_ptr(), *v) };
    }
    peak_sum(&out)
}

// ---------------------------------------------------------------------------------------------
// Flops of the code as written
// ---------------------------------------------------------------------------------------------

/// Lane operations counted by [`count`], by kind. One count is one operation on one lane (one
/// parameter set).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FlopCount {
    /// Additions `a + b`, `a += b` \[flop\].
    pub adds: u64,
    /// Subtractions `a − b`, `a −= b` \[flop\].
    pub subs: u64,
    /// Multiplications `a · b`, `a ·= b` \[flop\].
    pub muls: u64,
    /// Divisions `a / b` \[flop\].
    pub divs: u64,
    /// Square roots \[flop\].
    pub sqrts: u64,
    /// Fused multiply–adds ([`Real::mul_add`]), two flops each \[operations\].
    pub fmas: u64,
    /// Lane operations that are not arithmetic: negation, abs, min, max, comparisons, selects
    /// and finiteness tests \[operations\].
    pub other: u64,
}

impl FlopCount {
    /// Floating-point operations: +, −, ×, ÷ and √ one each, a fused multiply–add two \[flop\].
    pub fn flops(&self) -> u64 {
        self.adds + self.subs + self.muls + self.divs + self.sqrts + 2 * self.fmas
    }

    fn zip(self, o: FlopCount, f: impl Fn(u64, u64) -> u64) -> FlopCount {
        FlopCount {
            adds: f(self.adds, o.adds),
            subs: f(self.subs, o.subs),
            muls: f(self.muls, o.muls),
            divs: f(self.divs, o.divs),
            sqrts: f(self.sqrts, o.sqrts),
            fmas: f(self.fmas, o.fmas),
            other: f(self.other, o.other),
        }
    }
}

impl Add for FlopCount {
    type Output = FlopCount;
    fn add(self, o: FlopCount) -> FlopCount {
        self.zip(o, |a, b| a + b)
    }
}

impl Sub for FlopCount {
    type Output = FlopCount;
    /// The counts of `self` less those of `o`, each at least 0.
    fn sub(self, o: FlopCount) -> FlopCount {
        self.zip(o, u64::saturating_sub)
    }
}

impl std::fmt::Display for FlopCount {
    /// `"N flops (+ a, − s, × m, ÷ d, √ q, fma f), o other lane operations"`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} flops (+ {}, − {}, × {}, ÷ {}, √ {}, fma {}), {} other lane operations",
            self.flops(),
            self.adds,
            self.subs,
            self.muls,
            self.divs,
            self.sqrts,
            self.fmas,
            self.other
        )
    }
}

thread_local! {
    /// What the [`Counted`] values of this thread have done so far.
    static COUNTS: Cell<FlopCount> = const {
        Cell::new(FlopCount { adds: 0, subs: 0, muls: 0, divs: 0, sqrts: 0, fmas: 0, other: 0 })
    };
}

/// Adds one operation of the kind `kind` picks to this thread's counts.
#[inline]
fn tally(kind: impl FnOnce(&mut FlopCount) -> &mut u64) {
    COUNTS.with(|c| {
        let mut n = c.get();
        *kind(&mut n) += 1;
        c.set(n);
    });
}

/// Runs `f` and returns its result with the lane operations the [`Counted`] values did during
/// it (on this thread).
pub fn count<R>(f: impl FnOnce() -> R) -> (R, FlopCount) {
    let before = COUNTS.with(Cell::get);
    let r = f();
    (r, COUNTS.with(Cell::get) - before)
}

/// An `f64` that counts what is done with it: every [`Real`] operation computes the `f64`
/// result and adds one to its kind in [`FlopCount`] (`mask_and` and `mask_all`, on `bool`
/// masks, are not counted). Running the generic physics over it counts the lane operations
/// of the code as written; [`count`] reads the counts.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Counted(pub f64);

macro_rules! counted_op {
    ($tr:ident, $m:ident, $atr:ident, $am:ident, $op:tt, $field:ident) => {
        impl $tr for Counted {
            type Output = Counted;
            #[inline]
            fn $m(self, o: Counted) -> Counted {
                tally(|n| &mut n.$field);
                Counted(self.0 $op o.0)
            }
        }
        impl $atr for Counted {
            #[inline]
            fn $am(&mut self, o: Counted) {
                *self = *self $op o;
            }
        }
    };
}
counted_op!(Add, add, AddAssign, add_assign, +, adds);
counted_op!(Sub, sub, SubAssign, sub_assign, -, subs);
counted_op!(Mul, mul, MulAssign, mul_assign, *, muls);

impl Div for Counted {
    type Output = Counted;
    #[inline]
    fn div(self, o: Counted) -> Counted {
        tally(|n| &mut n.divs);
        Counted(self.0 / o.0)
    }
}

impl Neg for Counted {
    type Output = Counted;
    #[inline]
    fn neg(self) -> Counted {
        tally(|n| &mut n.other);
        Counted(-self.0)
    }
}

/// A lane operation that is not arithmetic: counted as `other`, then `v`.
#[inline]
fn other<V>(v: V) -> V {
    tally(|n| &mut n.other);
    v
}

impl Real for Counted {
    type Mask = bool;

    fn splat(v: f64) -> Self {
        Counted(v)
    }
    fn sqrt(self) -> Self {
        tally(|n| &mut n.sqrts);
        Counted(self.0.sqrt())
    }
    fn sin_cos(self) -> (Self, Self) {
        // the lanes' own kernel, counted operation by operation
        sin_cos_kernel(self)
    }
    fn sin(self) -> Self {
        // as the lanes write it: the sin half of `sin_cos_kernel` (the compiler drops the
        // unused cos half, which the count keeps)
        sin_kernel(self)
    }
    fn atan(self) -> Self {
        atan_kernel(self)
    }
    fn abs(self) -> Self {
        other(Counted(self.0.abs()))
    }
    fn min(self, o: Self) -> Self {
        other(if o.0 < self.0 { o } else { self })
    }
    fn max(self, o: Self) -> Self {
        other(if o.0 > self.0 { o } else { self })
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        tally(|n| &mut n.fmas);
        Counted(self.0.mul_add(a.0, b.0))
    }
    fn gt(self, o: Self) -> bool {
        other(self.0 > o.0)
    }
    fn lt(self, o: Self) -> bool {
        other(self.0 < o.0)
    }
    fn le(self, o: Self) -> bool {
        other(self.0 <= o.0)
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        other(if m { a } else { b })
    }
    fn is_finite(self) -> bool {
        other(self.0.is_finite())
    }
    fn mask_and(a: bool, b: bool) -> bool {
        a && b
    }
    fn mask_all(m: bool) -> bool {
        m
    }
}

/// The lane operations of one set-step of `sweep bench`'s batch work (the default parameter
/// set, the fixed mode, every step in the window, the default orders), part by part, counted
/// over [`Counted`] in the code the batch kernels run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SetStepFlops {
    /// One right-hand side [`rhs`] on its own, its sines and cosines by the kernel (for
    /// reference: a step holds one base and four stages instead).
    pub rhs: FlopCount,
    /// The step's [`Phases`]: the sines and cosines at its start, by the kernel.
    pub base: FlopCount,
    /// One later stage's right-hand side ([`rhs_from`]), its sines and cosines turned from
    /// the base.
    pub stage: FlopCount,
    /// One RK4 step ([`rk4_step`]): four right-hand sides and their combination.
    pub rk4_step: FlopCount,
    /// The measure accumulation of one sample ([`MeasureAccumulator::add`], docs/model.md §10).
    pub measures: FlopCount,
    /// The order accumulation of one sample at the default orders
    /// ([`OrderAccumulator::add`], docs/model.md §10c).
    pub orders: FlopCount,
    /// The divergence test after the step ([`state_is_sound`]).
    pub divergence_test: FlopCount,
}

impl SetStepFlops {
    /// One whole set-step: the RK4 step, the measures, the orders and the divergence test.
    pub fn total(&self) -> FlopCount {
        self.rk4_step + self.measures + self.orders + self.divergence_test
    }
}

/// Counts [`SetStepFlops`]: the lane operations of one step of the batch path's time loop, as
/// written (an operation the compiler removes as dead or duplicate is still counted, the one
/// `sin`'s unused cos half for instance; none is left out).
pub fn set_step_flops() -> SetStepFlops {
    let d64 = Derived::new(&Params::default());
    let dt = Simulation::default().dt_s;
    let d: Derived<Counted> = Derived::pack(&[d64], |v| Counted(v.next().unwrap_or(0.0)));
    let y0 = initial_state(&d64);
    let mut y: State<Counted> = std::array::from_fn(|i| Counted(y0[i]));
    let y_n = y;
    let mut k1 = [Counted(0.0); N_STATE];
    let t = Counted(0.0);
    let orders = OrderList::default();
    let r = orders.rotation(&d64, dt);
    let rot = Rotation {
        cos: r.cos.map(Counted),
        sin: r.sin.map(Counted),
        n: r.n,
    };
    let sys = Driveline(&d);
    let (_, rhs_count) = count(|| rhs(&d, t, &y, &mut [Counted(0.0); N_STATE]));
    let (mut phases, base) = count(|| Phases::of(&d, t, &y));
    phases.at_base = false;
    // a stage's state: the step's start moved by (h/2)·f, as RK4's second stage
    let mut dy = [Counted(0.0); N_STATE];
    rhs(&d, t, &y, &mut dy);
    let y_half: State<Counted> = std::array::from_fn(|i| Counted(y[i].0 + 0.5 * dt * dy[i].0));
    let t_half = Counted(0.5 * dt);
    let (_, stage) = count(|| rhs_from(&d, &phases, t_half, &y_half, &mut [Counted(0.0); N_STATE]));
    let (aux, rk4_step_count) = count(|| rk4_step(&sys, t, Counted(dt), &mut y, &mut k1));
    let mut acc = MeasureAccumulator::<Counted>::new();
    let (_, measures) = count(|| acc.add(t, &y_n, &k1, &aux, d.omega, d.half_backlash));
    let mut oacc = OrderAccumulator::<Counted>::new();
    let (_, orders) = count(|| oacc.add(&rot, t, &y_n, &k1, &aux, d.omega));
    let (_, divergence_test) = count(|| state_is_sound(&d, &y, &k1));
    SetStepFlops {
        rhs: rhs_count,
        base,
        stage,
        rk4_step: rk4_step_count,
        measures,
        orders,
        divergence_test,
    }
}

/// The lane operations of one set-step of `sweep bench`'s batch work ([`set_step_flops`]'s
/// total); its [`FlopCount::flops`] is the flops per set-step.
pub fn flops_per_set_step() -> FlopCount {
    set_step_flops().total()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    /// Every width this CPU has agrees with the `rhs::<f64>` reference at the last evaluation
    /// time (to rounding: the lanes use the crate's sin/cos/atan kernels, `f64` uses std's),
    /// and a width it lacks is refused.
    #[test]
    fn lane_checksums_match_the_f64_reference() {
        let sets: Vec<Derived<f64>> = (0..11)
            .map(|i| {
                let mut p = Params::default();
                p.speed_rpm = 1000.0 + 250.0 * i as f64;
                Derived::new(&p)
            })
            .collect();
        let evals = 7;
        let t = (evals - 1) as f64 * EVAL_DT_S;
        let (mut reference, mut magnitude) = (0.0, 0.0);
        for d in &sets {
            let mut dy = [0.0; N_STATE];
            let f = rhs(d, t, &initial_state(d), &mut dy).mesh_force;
            reference += f + dy.iter().sum::<f64>();
            magnitude += f.abs() + dy.iter().map(|v| v.abs()).sum::<f64>();
        }
        let mut ran = Vec::new();
        for simd in SimdWidth::ALL {
            match rhs_lane_evals(&sets, evals, simd) {
                None => assert!(
                    !simd.runs_here(),
                    "{} refused on a CPU that has it",
                    simd.name()
                ),
                Some(got) => {
                    assert!(simd.runs_here(), "{} run on a CPU without it", simd.name());
                    ran.push(simd);
                    let err = (got - reference).abs();
                    assert!(
                        err <= 1e-12 * magnitude,
                        "{}: {got} vs {reference} (err {err:e}, scale {magnitude:e})",
                        simd.name()
                    );
                }
            }
        }
        crate::lanes::announce(&format!("rhs lane checksums: {}", SimdWidth::report(&ran)));
        // the 8-lane form runs wherever AVX2 does
        assert_eq!(
            ran.contains(&SimdWidth::Avx2x8),
            SimdWidth::Avx2.runs_here()
        );
        assert_eq!(rhs_lane_evals(&[], evals, SimdWidth::Scalar), Some(0.0));
    }

    /// Every width this CPU runs does the flops it reports (iterations × chains × register
    /// lanes × 2) and ends where the same chains stepped one `f64::mul_add` at a time end, so
    /// the loop really ran its iterations; a width it lacks is refused.
    #[test]
    fn fma_peak_does_the_flops_it_reports() {
        let iters = 37;
        let mut ran = Vec::new();
        for simd in SimdWidth::ALL {
            let Some(run) = fma_peak(iters, simd) else {
                assert!(
                    !simd.runs_here(),
                    "{} refused on a CPU that has it",
                    simd.name()
                );
                continue;
            };
            assert!(simd.runs_here(), "{} run on a CPU without it", simd.name());
            ran.push(simd);
            // doubles per register: zmm 8, ymm 4 (the 8-lane AVX2 form is two ymm operations)
            let lanes = match simd {
                _ if !cfg!(target_arch = "x86_64") => 1,
                SimdWidth::Avx512 => 8,
                SimdWidth::Avx2 | SimdWidth::Avx2x8 => 4,
                SimdWidth::Scalar => 1,
            };
            assert_eq!(run.lanes, lanes, "{}", simd.name());
            assert_eq!(run.flops, iters * (PEAK_CHAINS * lanes * 2) as u64);
            let (mut reference, mut start) = (0.0, 0.0);
            for c in 0..PEAK_CHAINS {
                for l in 0..lanes {
                    let mut x = 1.0 + (8 * c + l + 1) as f64 / 128.0;
                    start += x;
                    for _ in 0..iters {
                        x = x.mul_add(PEAK_A, PEAK_B);
                    }
                    reference += x;
                }
            }
            // the steps move the sum by about 1e-4 of it: far more than the tolerance
            assert!(
                (reference - start).abs() > 1e-6 * start,
                "{reference} {start}"
            );
            let err = (run.checksum - reference).abs();
            assert!(
                err <= 1e-14 * reference,
                "{}: {} vs {reference} (err {err:e})",
                simd.name(),
                run.checksum
            );
        }
        crate::lanes::announce(&format!("fma peak kernels: {}", SimdWidth::report(&ran)));
        let none = fma_peak(0, SimdWidth::Scalar).expect("scalar runs everywhere");
        assert_eq!(none.flops, 0);
        let starts: f64 = (0..PEAK_CHAINS)
            .map(|c| 1.0 + (8 * c + 1) as f64 / 128.0)
            .sum();
        assert_eq!(none.checksum, starts);
        // the baseline scalar form (the one of CPUs without fma) does the same steps
        let plain = peak_scalar(iters);
        let fused = fma_peak(iters, SimdWidth::Scalar).expect("scalar runs everywhere");
        assert_eq!(plain, fused.checksum);
        // a long run stays finite (the chains contract towards 1)
        let long = fma_peak(1 << 16, SimdWidth::detect()).expect("the detected width runs");
        let per_value = long.checksum / (PEAK_CHAINS * long.lanes) as f64;
        assert!((per_value - 1.0).abs() < 1e-9, "{per_value}");
    }

    /// `Counted` does each operation's `f64` arithmetic and counts it under its own kind; a
    /// fused multiply–add is one FMA, two flops.
    #[test]
    fn counted_counts_each_kind_once() {
        let (a, b, c) = (Counted(3.0), Counted(-2.0), Counted(0.5));
        let (v, n) = count(|| {
            let mut x = a * b + c;
            x -= a / b;
            x = x.abs().sqrt();
            x = x.mul_add(b, c);
            Counted::select(x.gt(c), -x, x)
        });
        let mut x = 3.0f64 * -2.0 + 0.5;
        x -= 3.0 / -2.0;
        x = x.abs().sqrt();
        x = x.mul_add(-2.0, 0.5);
        let expected = if x > 0.5 { -x } else { x };
        assert_eq!(v.0, expected);
        let want = FlopCount {
            adds: 1,
            subs: 1,
            muls: 1,
            divs: 1,
            sqrts: 1,
            fmas: 1,
            other: 4, // abs, gt, neg, select
        };
        assert_eq!(n, want);
        assert_eq!(n.flops(), 7);
        assert_eq!((n + n).flops(), 14);
        assert_eq!(n - n, FlopCount::default());
        // nested counts see their own operations only
        let ((_, inner), outer) = count(|| {
            let _ = a + b;
            count(|| a * b)
        });
        assert_eq!(
            (inner.muls, inner.adds, outer.adds, outer.muls),
            (1, 0, 1, 1)
        );
    }

    /// The parts of a set-step cost what their formulas do: the measures' running sums, one
    /// DFT bin per order and signal by a rotating phasor, the step's stage states, the
    /// divergence test's value-by-value checks; the right-hand side holds its transcendental
    /// functions (5 sin_cos, 3 atan), a later stage turns the five angles instead; the whole
    /// is the sum of its parts.
    #[test]
    fn set_step_parts_are_their_formulas_work() {
        let f = set_step_flops();
        // θP − Ω·t (×, −), θP' − 0 (−), Σ(ay² + az²) (2 ×, 2 +), ΣF (+), dx = x_n − x_ref
        // (−), Σdx and Σdx² (×, 2 +), the two contact counts and the sample count (3 +)
        assert_eq!(f.measures.flops(), 15, "{}", f.measures);
        // per order: re and im of 7 signals (2 × and 2 + each), the phasor's rotation (4 ×,
        // 2 ±); once: θP − Ω·t (×, −) and the sample count (+)
        let n_orders = OrderList::default().len() as u64;
        let signals = crate::orders::N_SIGNALS as u64;
        assert_eq!(
            f.orders.flops(),
            n_orders * (4 * signals + 6) + 3,
            "{}",
            f.orders
        );
        // ψ = N1·θP; |ψ|, |θ1|, |θ3|, |θ5| against the limit; every value and derivative finite
        assert_eq!(f.divergence_test.flops(), 1);
        assert_eq!(f.divergence_test.other, 8 + 2 * N_STATE as u64);
        // the combination of the four stages: y + (h/2)·k twice and y + h·k once (2 flops a
        // value each), the two doubled stages added (2 each), y + (h/6)·(Σ) (3): 13 a value,
        // and a few operations on the time and the step; the first stage is the plain
        // right-hand side (its base's values as they are), the other three turn theirs
        let combination = f.rk4_step.flops() - f.rhs.flops() - 3 * f.stage.flops();
        let per_value = 13 * N_STATE as u64;
        assert!(
            (per_value..=per_value + 8).contains(&combination),
            "{combination} ({})",
            f.rk4_step
        );
        let (_, sin_cos) = count(|| sin_cos_kernel(Counted(123.4)));
        let (_, atan) = count(|| atan_kernel(Counted(0.3)));
        assert!(
            f.rhs.flops() > 5 * sin_cos.flops() + 3 * atan.flops(),
            "{}",
            f.rhs
        );
        // the base is the five angles (θ + φ thrice, N1·θP, n_e·Ω·t + φ_f: 6 flops) and their
        // kernels; a stage turns the five angles instead of reading the base's values (the
        // series of sin δ and cos δ − 1, and the turn itself)
        assert_eq!(f.base.flops(), 6 + 5 * sin_cos.flops(), "{}", f.base);
        let d = Derived::pack(&[Derived::new(&Params::default())], |v| {
            Counted(v.next().unwrap_or(0.0))
        });
        let y = initial_state(&Derived::new(&Params::default())).map(Counted);
        let mut phases = Phases::of(&d, Counted(0.0), &y);
        phases.at_base = false;
        let (_, turn) = count(|| phases.at(0, Counted(phases.angle[0].0 + 1e-3)));
        // δ (−), δ² (×), sin δ (4 fma, ×), cos δ − 1 (3 fma, ×), the turn (2 fma, 2 ×, 2 +)
        assert_eq!(turn.flops(), 26, "{turn}");
        assert_eq!(
            f.stage.flops(),
            f.rhs.flops() - f.base.flops() + 5 * turn.flops(),
            "{} {} {}",
            f.stage,
            f.rhs,
            f.base
        );
        let total = f.total();
        assert_eq!(
            total.flops(),
            f.rk4_step.flops() + f.measures.flops() + f.orders.flops() + 1
        );
        assert_eq!(flops_per_set_step(), total);
    }
}
