//! `sweep run`: every point of a sweep file's design, streamed to a Parquet dataset.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use drivesweep_sweep::run::shard_env::shard_from_env;
use drivesweep_sweep::run::{self, Interrupted, RunOptions, Summary};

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
    /// Take the shard from a job array's environment: SLURM_ARRAY_TASK_ID (with
    /// SLURM_ARRAY_TASK_COUNT, less SLURM_ARRAY_TASK_MIN), AWS_BATCH_JOB_ARRAY_INDEX,
    /// JOB_COMPLETION_INDEX (Kubernetes), HQ_TASK_ID (HyperQueue) or DRIVESWEEP_SHARD_INDEX
    /// with DRIVESWEEP_SHARD_COUNT (any other, e.g. HTCondor).
    #[arg(long, conflicts_with = "shard")]
    pub shard_from_env: bool,
    /// Number of shards, for --shard-from-env where the scheduler sets only the index (AWS
    /// Batch, Kubernetes, HyperQueue); must agree with a count variable that is set.
    #[arg(long, value_name = "N", requires = "shard_from_env")]
    pub shard_count: Option<u64>,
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
    #[arg(long, value_parser = crate::threads_parser())]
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

/// Exit code of a run stopped by SIGINT or SIGTERM (128 + SIGINT, the shell's convention).
const INTERRUPTED_EXIT: i32 = 130;

/// A flag set by the first SIGINT or SIGTERM (Slurm sends SIGTERM before it kills a job);
/// a second signal ends the process at once.
fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let installed = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(INTERRUPTED_EXIT);
        }
        eprintln!("stopping at the end of the current chunk (signal again to stop now)");
    });
    if let Err(e) = installed {
        eprintln!("warning: cannot handle SIGINT and SIGTERM ({e}); a signal ends the run at once");
    }
    stop
}

/// `sweep run`: runs the sweep, then prints its counts on stderr (unless quiet). A run
/// stopped by SIGINT or SIGTERM removes the part it was writing, says so and exits with 130.
pub fn run(sweep: &std::path::Path, args: &RunArgs) -> anyhow::Result<()> {
    let shard = if args.shard_from_env {
        let lookup = |name: &str| std::env::var_os(name).map(|v| v.to_string_lossy().into_owned());
        let s = shard_from_env(lookup, args.shard_count)?;
        if !args.quiet {
            eprintln!("shard {}/{} from {}", s.index, s.count, s.source);
        }
        Some((s.index, s.count))
    } else {
        args.shard
    };
    let options = RunOptions {
        out: args.out.clone(),
        shard,
        resume: args.resume,
        overwrite: args.overwrite,
        force: args.force,
        threads: args.threads,
        stop: Some(stop_flag()),
    };
    let s: Summary = match run::run(sweep, &options, &mut Terminal::new(args.quiet)) {
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            eprintln!("{e}");
            std::process::exit(INTERRUPTED_EXIT);
        }
        r => r?,
    };
    if !args.quiet {
        // a fixed-mode run's points are all `transient` (never `ok`): name what the run has
        let mut counts = if s.ok == 0 && s.transient > 0 {
            format!("{} transient", s.transient)
        } else {
            let mut c = format!("{} ok", s.ok);
            if s.transient > 0 {
                c.push_str(&format!(", {} transient", s.transient));
            }
            c
        };
        for (n, label) in [
            (s.unstable, "unstable"),
            (s.not_settled, "not settled"),
            (s.quasi_periodic, "quasi-periodic"),
            (s.chaotic, "chaotic"),
        ] {
            if n > 0 {
                counts.push_str(&format!(", {n} {label}"));
            }
        }
        if s.implausible > 0 {
            counts.push_str(&format!(", {} implausible", s.implausible));
        }
        counts.push_str(&format!(", {} diverged", s.diverged));
        if s.jumps > 0 {
            counts.push_str(&format!(", {} jumps", s.jumps));
        }
        if s.invalid > 0 {
            counts.push_str(&format!(", {} invalid", s.invalid));
        }
        // an up_down continuation writes each point once per branch: the counts are of rows
        let (what, size) = if s.rows > s.points {
            ("row", format!("{} points, {} rows", s.points, s.rows))
        } else {
            ("point", format!("{} points", s.points))
        };
        let steps = s.mean_set_steps_per_point.map_or(String::new(), |m| {
            format!(", {m:.0} RK4 steps per {what} on average")
        });
        eprintln!("{}", summary_line(&s, &size, &counts, &steps));
    }
    Ok(())
}

/// The closing line of a run: `size` points (`counts`) in T s, the rate, `steps`, the parts.
/// A run that kept parts of an earlier one (`--resume`) says how many points it kept and how
/// many it simulated, and its rate is of the simulated ones (`points/s simulated`).
fn summary_line(s: &Summary, size: &str, counts: &str, steps: &str) -> String {
    let parts = format!(
        "{} part{} written, {} kept",
        s.parts_written,
        if s.parts_written == 1 { "" } else { "s" },
        s.parts_kept
    );
    if s.points_kept == 0 {
        return format!(
            "{size} ({counts}) in {:.1} s, {:.0} points/s{steps}; {parts}",
            s.wall_time_s, s.points_per_s
        );
    }
    let rate = if s.points_simulated == 0 {
        "nothing simulated".to_string()
    } else {
        format!("{:.0} points/s simulated", s.points_per_s)
    };
    format!(
        "{size} ({} kept from an earlier run, {} simulated; {counts}) in {:.1} s, {rate}{steps}; \
         {parts}",
        s.points_kept, s.points_simulated, s.wall_time_s
    )
}
