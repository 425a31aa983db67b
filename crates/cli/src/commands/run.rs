//! `sweep run`: every point of a sweep file's design, streamed to a Parquet dataset.

use std::path::PathBuf;

use drivesweep_sweep::run::{self, RunOptions, Summary};

use crate::progress::Terminal;

/// Options of `sweep run` (the field docs are its `--help`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RunArgs {
    /// Output folder (overrides `output.dir`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run only the I-th of N slices of the parts (0 ≤ I < N), e.g. `--shard 2/8`.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Keep complete parts of an earlier run of the same sweep and redo the rest.
    #[arg(long, conflicts_with = "overwrite")]
    pub resume: bool,
    /// Replace an earlier run's dataset in the output folder.
    #[arg(long)]
    pub overwrite: bool,
    /// Run a design larger than `limits.max_points`.
    #[arg(long)]
    pub force: bool,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Parses `I/N` (0 ≤ I < N).
pub fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let bad = || format!("--shard {s}: expected I/N with 0 ≤ I < N, e.g. 0/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let i: u64 = i.trim().parse().map_err(|_| bad())?;
    let n: u64 = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// `sweep run`: runs the sweep, then prints its counts on stderr (unless quiet).
pub fn run(sweep: &std::path::Path, args: &RunArgs) -> anyhow::Result<()> {
    let options = RunOptions {
        out: args.out.clone(),
        shard: args.shard,
        resume: args.resume,
        overwrite: args.overwrite,
        force: args.force,
        threads: args.threads,
    };
    let s: Summary = run::run(sweep, &options, &mut Terminal::new(args.quiet))?;
    if !args.quiet {
        let mut counts = format!("{} ok", s.ok);
        if s.not_settled > 0 {
            counts.push_str(&format!(", {} not settled", s.not_settled));
        }
        counts.push_str(&format!(", {} diverged", s.diverged));
        if s.invalid > 0 {
            counts.push_str(&format!(", {} invalid", s.invalid));
        }
        let steps = s.mean_set_steps_per_point.map_or(String::new(), |m| {
            format!(", {m:.0} RK4 steps per point on average")
        });
        eprintln!(
            "{} points ({counts}) in {:.1} s, {:.0} points/s{steps}; {} parts written, {} kept",
            s.points, s.wall_time_s, s.points_per_s, s.parts_written, s.parts_kept
        );
    }
    Ok(())
}
