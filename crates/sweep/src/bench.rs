//! Throughput of the batch path against the scalar reference, in
//! parameter-set-steps per second (one step = one RK4 step of one parameter set).

use std::time::Instant;

use drivesweep_model::batch::{simulate_batch, BatchOptions};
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
}

impl BenchFigures {
    /// The figures as `sweep bench --json` prints them (rates in set-steps/s; `speedup` is
    /// batch over scalar).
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
/// [`MAX_STEPS`]) and the scalar path on a subset, on `threads` threads (at least 1).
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
    let set_steps = |n: usize| n as f64 * steps as f64;
    Ok(BenchFigures {
        simd_width: simd.lanes(),
        threads,
        sets,
        steps,
        batch_set_steps_per_s: set_steps(sets) / batch_s,
        scalar_set_steps_per_s: set_steps(scalar_sets) / scalar_s,
        scalar_sets,
    })
}
