//! `sweep plan`'s time estimate: a calibration on points spread over the plan's own design.
//!
//! The run time is points × (build + RK4 steps per point / rate). Each factor is measured on
//! this machine, on the plan's own points (evenly spaced over the design, not its first ones,
//! which in a factorial all share one corner):
//!
//! - steps per point: exact in the fixed mode; in the periodic mode the points' own cost,
//!   counted (not timed) on a sample run in the periodic mode with the settling capped at
//!   [`CALIBRATION_SETTLE_PERIODS`] periods (a point still unsettled there is charged all of
//!   `max_settle_periods`, as the run will). A point's period follows its own speed, and its
//!   settling its damping: the expected cost at the base speed (`Plan::steps_per_point`,
//!   seven settling periods) was up to 1.6 times the real one, and more in speed sweeps;
//! - the rate: raw RK4 set-steps per second on the batch path in the fixed mode, timed after
//!   the sample run above has warmed the threads, on enough sets to fill every thread.
//!
//! The calibration costs about 0.1 s on two cores for a typical plan, at most about 1 s: the
//! periodic sample is cut to [`CALIBRATION_STEPS`] expected set-steps at the design's slowest
//! point ([`Plan::slowest`]), and a design whose slowest point is expected to take more than
//! a sixteenth of them (below about 190 rpm at dt_s = 10⁻⁵ s) is estimated at
//! [`EXPECTED_SETTLE_PERIODS`] settling periods a point instead, at each sampled point's own
//! period (`sampled_points` 0).

use std::time::Instant;

use drivesweep_model::batch::{simulate_validated, BatchOptions, Setting};
use drivesweep_model::{Params, Period, Simulation, Status};
use rayon::prelude::*;

use crate::plan::{Plan, EXPECTED_SETTLE_PERIODS};

/// Settling periods the periodic calibration allows a point (a point settles in 4–7).
pub(super) const CALIBRATION_SETTLE_PERIODS: u32 = 24;

/// Points of the periodic calibration per thread.
const PERIODIC_POINTS_PER_THREAD: u64 = 16;

/// The most set-steps the periodic calibration is expected to take (4·10⁶, about 0.5 s on two
/// cores), counted at the slowest point's expected cost: 41 points at 500 rpm, 125 at 1500.
pub const CALIBRATION_STEPS: u64 = 4_000_000;

/// Sets of the rate calibration per thread (a whole number of rayon chunks of 64).
const RATE_SETS_PER_THREAD: u64 = 64;

/// Raw RK4 steps of each set of the rate calibration.
const RATE_STEPS: u64 = 4000;

/// `sweep plan`'s estimate of a run and how it was reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Wall time of the whole run on the calibration's threads \[s\].
    pub seconds: f64,
    /// Raw RK4 throughput measured on the batch path [set-steps/s].
    pub set_steps_per_s: f64,
    /// Expected RK4 steps per point (fixed mode: exact).
    pub steps_per_point: f64,
    /// Points of the design the steps were counted on (0 in the fixed mode, and in the
    /// periodic mode when its points are too slow to count within [`CALIBRATION_STEPS`]:
    /// then [`EXPECTED_SETTLE_PERIODS`] settling periods and the window at each point's own
    /// period).
    pub sampled_points: u64,
}

/// `n` point indices evenly spread over `0..points` (all of them when `n ≥ points`).
fn spread(points: u64, n: u64) -> Vec<u64> {
    let n = n.min(points);
    (0..n)
        .map(|k| (u128::from(k) * u128::from(points) / u128::from(n)) as u64)
        .collect()
}

/// Calibrates on the plan's own points and scales to the whole design (see the module
/// documentation). `threads` must be at least 1.
pub fn estimate_seconds(plan: &Plan, threads: usize) -> anyhow::Result<Estimate> {
    anyhow::ensure!(threads >= 1, "--threads {threads}: must be at least 1");
    anyhow::ensure!(plan.points >= 1, "the design has no points");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let t = threads as u64;
    let ids = spread(plan.points, RATE_SETS_PER_THREAD * t);
    pool.install(|| {
        let t0 = Instant::now();
        let sets: Vec<Params> = ids
            .par_iter()
            .map(|&i| plan.params_at(i))
            .filter(|p| p.validate(&plan.simulation).is_ok())
            .collect();
        let build_per_point = t0.elapsed().as_secs_f64() / ids.len() as f64;
        anyhow::ensure!(
            !sets.is_empty(),
            "none of the {} points sampled over the design passes the model's validation",
            ids.len()
        );
        let (steps_per_point, sampled_points) = if plan.periodic() {
            // the sample's expected set-steps within the budget, charged at the slowest point
            let slowest = plan.slowest.map_or(1, |c| c.steps.max(1));
            let count = (PERIODIC_POINTS_PER_THREAD * t).min(CALIBRATION_STEPS / slowest);
            if slowest > CALIBRATION_STEPS / PERIODIC_POINTS_PER_THREAD {
                (expected_steps(plan, &sets), 0)
            } else {
                let sample: Vec<Params> = spread(sets.len() as u64, count)
                    .into_iter()
                    .map(|k| sets[k as usize])
                    .collect();
                (periodic_steps(plan, &sample, threads), sample.len() as u64)
            }
        } else {
            (plan.steps_per_point() as f64, 0)
        };
        let rate = raw_rate(&sets, &plan.simulation);
        let per_point = build_per_point + steps_per_point / rate;
        Ok(Estimate {
            seconds: per_point * plan.points as f64,
            set_steps_per_s: rate,
            steps_per_point,
            sampled_points,
        })
    })
}

/// Mean RK4 steps per point of `sample` in the periodic mode, settling capped at
/// [`CALIBRATION_SETTLE_PERIODS`]; a point unsettled at the cap is charged the periods it
/// would still take up to `max_settle_periods`.
fn periodic_steps(plan: &Plan, sample: &[Params], threads: usize) -> f64 {
    let max_settle = plan.simulation.max_settle_periods;
    let cap = (CALIBRATION_SETTLE_PERIODS as f64).min(max_settle);
    let capped = Simulation {
        max_settle_periods: cap,
        ..plan.simulation
    };
    // one rayon task per thread, so the sample runs on every thread
    let options = BatchOptions {
        chunk_sets: sample.len().div_ceil(threads).max(1),
        ..BatchOptions::default()
    };
    let outcomes = simulate_validated(sample, &Setting::of(&capped), &options);
    let total: f64 = outcomes
        .iter()
        .zip(sample)
        .map(|(o, p)| {
            let mut steps = o.info.set_steps as f64;
            if o.status == Status::NotSettled && cap < max_settle {
                let per_period = Period::of(p, capped.dt_s).map_or(0, |x| x.steps) as f64;
                steps += (max_settle - cap) * per_period;
            }
            steps
        })
        .sum();
    total / sample.len() as f64
}

/// Mean expected RK4 steps per point of `sets` in the periodic mode, uncounted:
/// [`EXPECTED_SETTLE_PERIODS`] (at most `max_settle_periods`) settling periods and the window,
/// at each set's own period.
fn expected_steps(plan: &Plan, sets: &[Params]) -> f64 {
    let sim = &plan.simulation;
    let periods = (EXPECTED_SETTLE_PERIODS as f64).min(sim.max_settle_periods) + sim.window_periods;
    let total: f64 = sets
        .iter()
        .map(|p| periods * Period::of(p, sim.dt_s).map_or(0, |x| x.steps) as f64)
        .sum();
    total / sets.len() as f64
}

/// Raw RK4 set-steps per second of the batch path on `sets` at the step of `sim` (fixed mode,
/// every step in the window), on the current rayon pool.
fn raw_rate(sets: &[Params], sim: &Simulation) -> f64 {
    let short = Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.0,
        window_s: RATE_STEPS as f64 * sim.dt_s,
        ..*sim
    };
    let setting = Setting::of(&short);
    let t = Instant::now();
    let out = simulate_validated(sets, &setting, &BatchOptions::default());
    let seconds = t.elapsed().as_secs_f64();
    let steps: u64 = out.iter().map(|o| o.info.set_steps).sum();
    std::hint::black_box(out);
    steps as f64 / seconds.max(1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_covers_the_design_evenly() {
        assert_eq!(spread(10, 5), vec![0, 2, 4, 6, 8]);
        assert_eq!(spread(3, 8), vec![0, 1, 2]);
        assert_eq!(spread(u64::MAX, 2), vec![0, u64::MAX / 2]);
    }
}
