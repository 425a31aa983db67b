//! `sweep sensitivity`: Sobol indices of a Saltelli sweep dataset, written, drawn and printed.

use std::path::PathBuf;

use drivesweep_sweep::analysis::sobol::{
    sensitivity, MeasureSensitivity, SensitivityOptions, DEFAULT_RESAMPLES,
};
use drivesweep_sweep::dataset::layout::measure_unit;

/// Options of `sweep sensitivity` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SensitivityArgs {
    /// Dataset folder of a `sobol` sweep run with `saltelli: true`.
    pub dir: PathBuf,
    /// Bootstrap resamples.
    #[arg(long, default_value_t = DEFAULT_RESAMPLES)]
    pub resamples: usize,
    /// Confidence level of the intervals.
    #[arg(long, default_value_t = 0.95)]
    pub level: f64,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Prints the table of indices.
fn print(results: &[MeasureSensitivity], vars: &[(String, String)], level: f64) {
    println!(
        "{:<26} {:<24} {:>24} {:>24}",
        "measure",
        "variable",
        format!("S1 [{:.0} % CI]", 100.0 * level),
        format!("ST [{:.0} % CI]", 100.0 * level)
    );
    for r in results {
        let unit = measure_unit(&r.measure);
        match &r.indices {
            None => println!(
                "{:<26} (constant or no complete block: no indices; {} blocks, {} dropped) [{unit}]",
                r.measure, r.blocks, r.dropped
            ),
            Some(ix) => {
                for (x, (v, _)) in ix.iter().zip(vars) {
                    println!(
                        "{:<26} {:<24} {:>7.3} [{:>6.3}, {:>6.3}] {:>7.3} [{:>6.3}, {:>6.3}]",
                        r.measure, v, x.value.s1, x.lo.s1, x.hi.s1, x.value.st, x.lo.st, x.hi.st
                    );
                }
                if r.dropped > 0 {
                    println!(
                        "{:<26} {} of {} blocks dropped (a diverged, not settled or missing point)",
                        r.measure,
                        r.dropped,
                        r.dropped + r.blocks
                    );
                }
            }
        }
    }
}

/// `sweep sensitivity`: estimate, write, print.
pub fn run(args: &SensitivityArgs) -> anyhow::Result<()> {
    let options = SensitivityOptions {
        dir: args.dir.clone(),
        resamples: args.resamples,
        level: args.level,
        seed: args.seed,
    };
    let s = sensitivity(&options)?;
    drivesweep_figures::sensitivity::chart(&args.dir, &s.measures, &s.variables, args.level)?;
    print(&s.measures, &s.variables, args.level);
    println!(
        "wrote {} and {}",
        args.dir.join("sensitivity.parquet").display(),
        args.dir.join("sensitivity.png").display()
    );
    Ok(())
}
