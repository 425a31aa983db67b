//! `sweep optimize`: design variables optimised by a genetic algorithm; a short summary on
//! stdout, a line per generation on stderr.

use std::io::Write;
use std::path::PathBuf;

use drivesweep_sweep::label;
use drivesweep_sweep::optimize::{self, Optimization, OptimizeOptions};

use crate::progress::Terminal;

/// Options of `sweep optimize` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct OptimizeArgs {
    /// GA configuration file (YAML; see `drivesweep::optimize`).
    pub config: PathBuf,
    /// Output folder (default: `results/<name>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the files of an earlier run in a non-empty output folder.
    #[arg(long, visible_alias = "overwrite")]
    pub force: bool,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `sweep optimize`: runs the optimisation and prints what it found.
pub fn optimize(args: &OptimizeArgs) -> anyhow::Result<()> {
    let options = OptimizeOptions {
        out: args.out.clone(),
        force: args.force,
    };
    let r: Optimization =
        optimize::optimize(&args.config, &options, &mut Terminal::new(args.quiet))?;
    let plan = &r.plan;
    let mut stdout = std::io::stdout().lock();
    writeln!(
        stdout,
        "{} ({}): {} generations, {} evaluations, stop: {}, wall time {:.1} s",
        plan.name,
        plan.optimiser.algorithm().as_str(),
        r.generations,
        r.evaluations,
        r.stop_reason,
        r.wall_time_s
    )?;
    match &r.best {
        None => writeln!(stdout, "  no candidate could be evaluated (all failed)")?,
        Some((x, e)) => {
            writeln!(
                stdout,
                "  converged (within {} of the best) at generation {}; best found at generation {}",
                plan.convergence_tolerance,
                r.converged_at.unwrap_or(0),
                r.best_found_at.unwrap_or(0)
            )?;
            let labelled = label;
            writeln!(
                stdout,
                "  {:<32} {:>14} {:>14}",
                "variable", "baseline", "best"
            )?;
            for ((v, b), x) in plan.variables.iter().zip(&r.baseline_design).zip(x) {
                writeln!(
                    stdout,
                    "  {:<32} {:>14.6} {:>14.6}",
                    labelled(v.spec.name, v.spec.unit),
                    b,
                    x
                )?;
            }
            writeln!(
                stdout,
                "  {:<32} {:>14} {:>14} {:>10}",
                "objective (k = 0)", "baseline", "best", "reduction"
            )?;
            for o in &plan.objectives {
                let b = r.baseline.outcomes[0]
                    .1
                    .map_or(f64::NAN, |m| m.to_array()[o.index]);
                let v = e.outcomes[0].1.map_or(f64::NAN, |m| m.to_array()[o.index]);
                writeln!(
                    stdout,
                    "  {:<32} {:>14.6e} {:>14.6e} {:>8.2} %",
                    labelled(o.measure, o.unit),
                    b,
                    v,
                    100.0 * (1.0 - v / b)
                )?;
            }
            writeln!(
                stdout,
                "  {:<32} {:>14.6} {:>14.6} {:>8.2} %",
                "fitness",
                r.baseline.fitness,
                e.fitness,
                100.0 * (1.0 - e.fitness / r.baseline.fitness)
            )?;
        }
    }
    let f = r.failures;
    let failed =
        f.not_settled + f.quasi_periodic + f.chaotic + f.diverged + f.implausible + f.invalid;
    if failed + f.unstable > 0 {
        let mut implausible = String::new();
        for (n, label) in [
            (f.quasi_periodic, "quasi-periodic"),
            (f.chaotic, "chaotic"),
            (f.unstable, "unstable"),
            (f.implausible, "implausible"),
        ] {
            if n > 0 {
                implausible.push_str(&format!(", {n} {label}"));
            }
        }
        writeln!(
            stdout,
            "  failed candidates (fitness +inf, listed in best.json): {} not settled, {} diverged, {} invalid{implausible}",
            f.not_settled,
            f.diverged,
            f.invalid
        )?;
    }
    writeln!(
        stdout,
        "wrote {}",
        r.files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    Ok(())
}
