//! `sweep plan`'s time estimate: a calibration on the plan's own first points.

use std::time::Instant;

use drivesweep_model::batch::{simulate_validated, BatchOptions, Setting};
use drivesweep_model::Params;
use rayon::prelude::*;

use crate::plan::Plan;

/// Calibrates on the plan's own first points: the time to build and validate them, and to
/// integrate them for a short run (fixed mode, raw RK4 steps); scaled to the whole design by
/// [`Plan::steps_per_point`] (in the periodic mode an expected number of periods). Returns
/// (seconds, set-steps/s).
pub fn estimate_seconds(plan: &Plan, threads: usize) -> anyhow::Result<(f64, f64)> {
    const STEPS: u64 = 2000;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let n = plan.points.min(64 * threads as u64);
    pool.install(|| {
        let t0 = Instant::now();
        let sets: Vec<Params> = (0..n)
            .into_par_iter()
            .map(|i| plan.params_at(i))
            .filter(|p| p.validate().is_ok())
            .collect();
        let t_build = t0.elapsed().as_secs_f64();
        anyhow::ensure!(
            !sets.is_empty(),
            "none of the first {n} points passes the model's validation"
        );
        // the raw RK4 rate: fixed mode, every step in the window
        let mut short = sets.clone();
        for p in &mut short {
            p.periodic_steady_state = 0.0;
            p.settle_s = 0.0;
            p.window_s = STEPS as f64 * p.dt_s;
        }
        let setting = Setting::of(&short[0]);
        let t1 = Instant::now();
        std::hint::black_box(simulate_validated(
            &short,
            &setting,
            &BatchOptions::default(),
        ));
        let t_sim = t1.elapsed().as_secs_f64();
        let rate = short.len() as f64 * STEPS as f64 / t_sim.max(1e-9);
        let per_point = t_build / n as f64 + plan.steps_per_point() as f64 / rate;
        Ok((per_point * plan.points as f64, rate))
    })
}
