//! Throughput of the batch path against the scalar reference, in
//! parameter-set-steps per second (one step = one RK4 step of one parameter set), and against
//! the machine's own floating-point peak: the fused multiply–add throughput measured on the
//! same threads, beside the flops of one set-step counted from the code as written.

use std::time::Instant;

use drivesweep_model::batch::{simulate_batch, BatchOptions};
use drivesweep_model::bench_support::{flops_per_set_step, fma_peak};
use drivesweep_model::integrate::run_scalar;
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{Derived, Params, Simulation};
use rayon::prelude::*;

/// The measured figures.
#[derive(Debug, Clone, Copy)]
pub struct BenchFigures {
    /// Lanes per SIMD vector on the batch path.
    pub simd_width: usize,
    /// Worker threads.
    pub threads: usize,
    /// Sets on the batch path.
    pub sets: usize,
    /// Steps per set.
    pub steps: u64,
    /// Batch path throughput [set-steps/s].
    pub batch_set_steps_per_s: f64,
    /// Scalar reference throughput on the same threads [set-steps/s].
    pub scalar_set_steps_per_s: f64,
    /// Sets run on the scalar path (a subset, to keep the run short).
    pub scalar_sets: usize,
    /// The machine's measured peak on the same threads at the batch path's SIMD width: fused
    /// multiply–adds, two flops each, of independent chains on every worker at once, the best
    /// of [`PEAK_ROUNDS`] rounds \[GFLOP/s\].
    pub peak_gflop_s: f64,
    /// Floating-point operations of one set-step (RK4 step, measures, orders, divergence
    /// test), counted from the code as written; a fused multiply–add counts two \[flop\].
    pub flops_per_set_step: u64,
    /// The batch path's achieved rate: `flops_per_set_step` × `batch_set_steps_per_s`
    /// \[GFLOP/s\].
    pub batch_gflop_s: f64,
    /// `batch_gflop_s` / `peak_gflop_s` \[-\].
    pub fraction_of_peak: f64,
}

impl BenchFigures {
    /// The figures as `sweep bench --json` prints them (rates in set-steps/s; `speedup` is
    /// batch over scalar; `peak_gflop_s` and `batch_gflop_s` in GFLOP/s, `flops_per_set_step`
    /// in flops, `fraction_of_peak` their ratio).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "simd_width": self.simd_width,
            "simd": SimdWidth::detect().name(),
            "threads": self.threads,
            "sets": self.sets,
            "steps": self.steps,
            "batch_set_steps_per_s": self.batch_set_steps_per_s,
            "scalar_set_steps_per_s": self.scalar_set_steps_per_s,
            "scalar_sets": self.scalar_sets,
            "speedup": self.batch_set_steps_per_s / self.scalar_set_steps_per_s,
            "peak_gflop_s": self.peak_gflop_s,
            "flops_per_set_step": self.flops_per_set_step,
            "batch_gflop_s": self.batch_gflop_s,
            "fraction_of_peak": self.fraction_of_peak,
        })
    }
}

/// The benchmark's simulation setting: the fixed mode (raw RK4 throughput, no steady-state
/// search) at the default step, `steps` steps, all measured. The benchmark runs the default
/// parameter set with it.
pub fn bench_simulation(steps: u64) -> Simulation {
    let sim = Simulation::default();
    Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.0,
        window_s: steps as f64 * sim.dt_s,
        ..sim
    }
}

/// Most parameter sets a benchmark runs (the sets are held in memory at once).
pub const MAX_SETS: usize = 1 << 20;

/// Most RK4 steps per set a benchmark runs.
pub const MAX_STEPS: u64 = 100_000_000;

/// Runs the batch path on `sets` sets (1 to [`MAX_SETS`]) of `steps` steps (1 to
/// [`MAX_STEPS`]) and the scalar path on a subset, on `threads` threads (at least 1), then
/// the peak kernel on the same threads ([`measure_peak`], about a second).
pub fn measure(sets: usize, steps: u64, threads: usize) -> anyhow::Result<BenchFigures> {
    anyhow::ensure!(
        (1..=MAX_SETS).contains(&sets),
        "--sets {sets}: must be 1 to {MAX_SETS}"
    );
    anyhow::ensure!(
        (1..=MAX_STEPS).contains(&steps),
        "--steps {steps}: must be 1 to {MAX_STEPS}"
    );
    // 0 would be rayon's "every core" while the figures said 0 threads, and no scalar set
    anyhow::ensure!(threads >= 1, "--threads {threads}: must be at least 1");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let p = Params::default();
    let sim = bench_simulation(steps);
    let batch_sets = vec![p; sets];
    let simd = SimdWidth::detect();
    let options = BatchOptions::default();
    let (batch_s, out) = pool.install(|| {
        let start = Instant::now();
        let out = simulate_batch(&batch_sets, &sim, &options)
            .map_err(|(i, e)| anyhow::anyhow!("set {i}: {e}"));
        (start.elapsed().as_secs_f64(), out)
    });
    out?;
    let scalar_sets = sets.min(8 * threads);
    let d = Derived::new(&p);
    let scalar_s = pool.install(|| {
        let start = Instant::now();
        (0..scalar_sets).into_par_iter().for_each(|_| {
            std::hint::black_box(run_scalar(&d, &sim, |_| {}));
        });
        start.elapsed().as_secs_f64()
    });
    let peak_gflop_s = measure_peak(&pool, simd)?;
    let flops_per_set_step = flops_per_set_step().flops();
    let set_steps = |n: usize| n as f64 * steps as f64;
    let batch_set_steps_per_s = set_steps(sets) / batch_s;
    let batch_gflop_s = flops_per_set_step as f64 * batch_set_steps_per_s / 1e9;
    Ok(BenchFigures {
        simd_width: simd.lanes(),
        threads,
        sets,
        steps,
        batch_set_steps_per_s,
        scalar_set_steps_per_s: set_steps(scalar_sets) / scalar_s,
        scalar_sets,
        peak_gflop_s,
        flops_per_set_step,
        batch_gflop_s,
        fraction_of_peak: batch_gflop_s / peak_gflop_s,
    })
}

/// Seconds each round of [`measure_peak`] lasts, about \[s\].
pub const PEAK_ROUND_S: f64 = 0.25;

/// Rounds of [`measure_peak`]; the best one counts.
pub const PEAK_ROUNDS: usize = 3;

/// The FMA peak of `pool`'s workers at the width `simd` \[GFLOP/s\]: the peak kernel
/// ([`fma_peak`]) on every worker at once, for about [`PEAK_ROUND_S`] each (its iteration
/// count calibrated on one worker first), the flops of all workers over the wall time of the
/// round, best of [`PEAK_ROUNDS`] rounds. An error when this CPU cannot run `simd`.
pub fn measure_peak(pool: &rayon::ThreadPool, simd: SimdWidth) -> anyhow::Result<f64> {
    let run = |iters: u64| {
        fma_peak(iters, simd)
            .ok_or_else(|| anyhow::anyhow!("this CPU cannot run SIMD width {}", simd.name()))
    };
    // calibration: grow the run until it lasts 20 ms, then scale to a round
    let mut iters: u64 = 1 << 12;
    let per_iter_s = loop {
        let start = Instant::now();
        pool.install(|| run(iters))?;
        let s = start.elapsed().as_secs_f64();
        if s >= 0.02 || iters >= 1 << 40 {
            break s / iters as f64;
        }
        iters *= 4;
    };
    let iters = ((PEAK_ROUND_S / per_iter_s.max(1e-15)) as u64).clamp(1, 1 << 40);
    let mut best: f64 = 0.0;
    for _ in 0..PEAK_ROUNDS {
        let start = Instant::now();
        let flops: Vec<anyhow::Result<u64>> = pool.broadcast(|_| run(iters).map(|r| r.flops));
        let s = start.elapsed().as_secs_f64();
        let mut total = 0.0;
        for f in flops {
            total += f? as f64;
        }
        best = best.max(total / s / 1e9);
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The new figures follow from the measured ones and the count (each computed here from
    /// its definition), the JSON keeps every key of before beside the new ones, and the peak
    /// is a real rate: positive, and above the scalar width's wherever wider registers run.
    #[test]
    fn figures_hold_together_and_the_json_keeps_its_keys() {
        let f = measure(16, 20, 1).expect("a valid benchmark");
        assert!(f.peak_gflop_s.is_finite() && f.peak_gflop_s > 0.0, "{f:?}");
        assert_eq!(f.flops_per_set_step, flops_per_set_step().flops());
        let achieved = f.flops_per_set_step as f64 * f.batch_set_steps_per_s / 1e9;
        assert!(
            (f.batch_gflop_s - achieved).abs() <= 1e-12 * achieved,
            "{f:?}"
        );
        let fraction = achieved / f.peak_gflop_s;
        assert!(
            (f.fraction_of_peak - fraction).abs() <= 1e-12 * fraction,
            "{f:?}"
        );
        let j = f.to_json();
        let keys: Vec<&str> = j
            .as_object()
            .expect("an object")
            .keys()
            .map(|k| k.as_str())
            .collect();
        let before = [
            "simd_width",
            "simd",
            "threads",
            "sets",
            "steps",
            "batch_set_steps_per_s",
            "scalar_set_steps_per_s",
            "scalar_sets",
            "speedup",
        ];
        let new = [
            "peak_gflop_s",
            "flops_per_set_step",
            "batch_gflop_s",
            "fraction_of_peak",
        ];
        assert_eq!(keys, [&before[..], &new[..]].concat());
        assert_eq!(j["flops_per_set_step"], f.flops_per_set_step);

        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a pool");
        let scalar = measure_peak(&pool, SimdWidth::Scalar).expect("scalar runs everywhere");
        let widest = SimdWidth::detect_hardware();
        if widest != SimdWidth::Scalar {
            // 4 or 8 lanes an FMA against 1: a margin no load on the machine closes
            let wide = measure_peak(&pool, widest).expect("the hardware's width runs");
            assert!(
                wide > 1.5 * scalar,
                "{}: {wide} vs scalar {scalar}",
                widest.name()
            );
        }
    }
}
