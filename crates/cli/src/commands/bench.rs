//! `sweep bench`: throughput of the batch integrator against the scalar reference and
//! against the machine's measured FMA peak.

use std::io::Write;

use drivesweep_model::lanes::SimdWidth;
use drivesweep_sweep::bench;

/// Options of `sweep bench` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Parameter sets on the batch path (1 to 1048576).
    #[arg(long, default_value_t = 4096)]
    pub sets: usize,
    /// RK4 steps per set (1 to 100000000).
    // (all inside the measurement window: every measure accumulates)
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = crate::threads_parser())]
    pub threads: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `sweep bench`.
pub fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let f = bench::measure(args.sets, args.steps, threads)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        let j = f.to_json();
        writeln!(out, "{}", serde_json::to_string(&j)?)?;
    } else {
        writeln!(
            out,
            "default model, {} steps per set, {} thread(s), SIMD {} ({} lanes)",
            f.steps,
            f.threads,
            SimdWidth::detect().name(),
            f.simd_width
        )?;
        writeln!(
            out,
            "  batch  path: {:>6} sets  {:>12.0} set-steps/s  {:>8.1} GFLOP/s",
            f.sets, f.batch_set_steps_per_s, f.batch_gflop_s
        )?;
        writeln!(
            out,
            "  scalar path: {:>6} sets  {:>12.0} set-steps/s",
            f.scalar_sets, f.scalar_set_steps_per_s
        )?;
        writeln!(
            out,
            "  speed-up {:.1}×",
            f.batch_set_steps_per_s / f.scalar_set_steps_per_s
        )?;
        writeln!(
            out,
            "  peak: {:.1} GFLOP/s measured (fused multiply-adds, 2 flops each, on the same {} thread(s) at the same SIMD width)",
            f.peak_gflop_s, f.threads
        )?;
        writeln!(
            out,
            "  batch path at {:.1} % of peak ({} flops per set-step, counted from the code, an FMA as 2)",
            100.0 * f.fraction_of_peak,
            f.flops_per_set_step
        )?;
    }
    Ok(())
}
