//! Entry points for the criterion benchmarks (`crates/model/benches/batch.rs`) into kernels
//! that are otherwise crate-private. Hidden from the docs; not a stable API.
//!
//! - [`rhs_lane_evals`]: the right-hand side [`rhs`] on packed SIMD lanes (`F64x<N>`, or
//!   `Pair<F64x<4>>` for [`SimdWidth::Avx2x8`]), the
//!   very instantiation the batch integrator steps, dispatched under the same
//!   `#[target_feature]` sets as [`crate::batch`] and only after
//!   [`SimdWidth::detect_hardware`] found the features (the `F64x` soundness contract).

use std::hint::black_box;

#[cfg(test)]
use crate::driveline::initial_state;
use crate::driveline::{rhs, Derived, State, N_STATE};
use crate::lanes::{F64x, Lanes, Pair, SimdWidth};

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
}
