//! `sweep sensitivity`: Sobol indices of a Saltelli sweep dataset, written, drawn and printed.

use std::io::Write;
use std::path::PathBuf;

use drivesweep_sweep::measure_unit;
use drivesweep_sweep::{sensitivity, MeasureSensitivity, SensitivityOptions, DEFAULT_RESAMPLES};

/// Options of `sweep sensitivity` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SensitivityArgs {
    /// Dataset folder of a `sobol` sweep run with `saltelli: true`.
    pub dir: PathBuf,
    /// Bootstrap resamples (100 to 1000000).
    #[arg(long, default_value_t = DEFAULT_RESAMPLES)]
    pub resamples: usize,
    /// Confidence level of the intervals, in the open interval (0, 1).
    #[arg(long, default_value_t = 0.95, allow_negative_numbers = true)]
    pub level: f64,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Prints the table of indices.
fn print(
    out: &mut impl Write,
    results: &[MeasureSensitivity],
    vars: &[(String, String)],
    level: f64,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{:<26} {:<24} {:>24} {:>24}",
        "measure",
        "variable",
        format!("S1 [{:.0} % CI]", 100.0 * level),
        format!("ST [{:.0} % CI]", 100.0 * level)
    )?;
    for r in results {
        let unit = measure_unit(&r.measure);
        match &r.indices {
            None => writeln!(
                out,
                "{:<26} (constant or no complete block: no indices; {} blocks, {} dropped) [{unit}]",
                r.measure, r.blocks, r.dropped
            )?,
            Some(ix) => {
                for (x, (v, _)) in ix.iter().zip(vars) {
                    writeln!(
                        out,
                        "{:<26} {:<24} {:>7.3} [{:>6.3}, {:>6.3}] {:>7.3} [{:>6.3}, {:>6.3}]",
                        r.measure, v, x.value.s1, x.lo.s1, x.hi.s1, x.value.st, x.lo.st, x.hi.st
                    )?;
                }
                if r.dropped > 0 {
                    writeln!(
                        out,
                        "{:<26} {} of {} blocks dropped (a diverged, not settled or missing point)",
                        r.measure,
                        r.dropped,
                        r.dropped + r.blocks
                    )?;
                }
            }
        }
    }
    Ok(())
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
    let mut out = std::io::stdout().lock();
    print(&mut out, &s.measures, &s.variables, args.level)?;
    writeln!(
        out,
        "wrote {} and {}",
        args.dir.join("sensitivity.parquet").display(),
        args.dir.join("sensitivity.png").display()
    )?;
    Ok(())
}
