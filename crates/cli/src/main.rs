//! `sweep`: batch parameter sweeps of the drivesweep driveline vibration model.
//!
//! A thin front end: `main` parses the arguments (clap) and hands each subcommand to its file in
//! `commands/` (one per subcommand), which turns its options into the engine's
//! (`drivesweep-sweep`), calls the engine or the figures (`drivesweep-figures`), and prints
//! the result; `progress.rs` shows long work on stderr. An error is printed with its chain and
//! exits with code 2.
//!
//! Standard output is written through a locked handle with `writeln!` and its errors are
//! propagated, never `println!` (which panics on a write error: Rust ignores SIGPIPE, so a
//! closed pipe is an `EPIPE` error). Every command does its work (files written, jobs
//! submitted) before it prints, so a reader that stops early (`sweep params | head`) can only
//! cut the printout: a broken pipe anywhere in the error chain ends the program quietly with
//! code 0; any other write error (a full disk) is an error like any other.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::builder::RangedU64ValueParser;
use clap::{Parser, Subcommand};

mod commands;
mod progress;

/// Coupled vibration of a Cardan propeller shaft and hypoid main reducer (Liu et al., Machines
/// 2022, 10, 428): simulate, analyse and sweep designs.
#[derive(Parser)]
#[command(name = "sweep", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate one case (default: the paper's validation case) and print its response measures.
    Simulate(commands::simulate::SimulateArgs),
    /// Linearised natural frequencies and the RK4 stability bound of a case.
    Modes {
        /// Case file: a YAML mapping of parameter names to values.
        case: Option<PathBuf>,
        /// Override a parameter, NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Campbell diagram: natural frequencies against speed, order lines, critical speeds.
    Campbell(commands::campbell::CampbellArgs),
    /// Run a sweep: every point of a sweep file's design, streamed to a Parquet dataset.
    Run {
        /// Sweep file (YAML).
        sweep: PathBuf,
        #[command(flatten)]
        options: commands::run::RunArgs,
    },
    /// Write a Slurm job-array script that runs a sweep as N shards into one dataset folder.
    Slurm {
        /// Sweep file (YAML).
        sweep: PathBuf,
        #[command(flatten)]
        options: commands::slurm::SlurmArgs,
    },
    /// Check a sweep file and estimate its run: points, variables, time, output size.
    Plan {
        /// Sweep file (YAML).
        sweep: PathBuf,
        /// Output folder (overrides `output.dir`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads for the estimate (default: every core).
        #[arg(long, value_parser = threads_parser())]
        threads: Option<usize>,
    },
    /// Optimise design variables with a genetic algorithm (the paper's GA or NSGA-II).
    Optimize(commands::optimize::OptimizeArgs),
    /// Throughput of the batch integrator against the scalar reference [set-steps/s] and the
    /// machine's measured FMA peak [GFLOP/s].
    Bench(commands::bench::BenchArgs),
    /// Sobol indices (first order, total) with bootstrap intervals of a Saltelli sweep dataset.
    Sensitivity(commands::sensitivity::SensitivityArgs),
    /// Figures (PNG and SVG, in DIR/figures/) of a simulate, sweep or optimize result folder.
    Plot {
        /// Result folder.
        dir: PathBuf,
        /// Measure that colours the scatter-matrix of a sweep.
        #[arg(long, value_name = "NAME")]
        measure: Option<String>,
    },
    /// One self-contained HTML page (DIR/report.html) of a result folder.
    Report {
        /// Result folder.
        dir: PathBuf,
        /// Measure that ranks a sweep's best designs (and colours its scatter-matrix).
        #[arg(long, value_name = "NAME")]
        measure: Option<String>,
    },
    /// One interactive, self-contained HTML page (DIR/explore.html) of a sweep dataset:
    /// parallel coordinates with brushes, a linked scatter plot, the selected rows.
    Explore {
        /// Sweep dataset folder.
        dir: PathBuf,
        /// Measure that ranks the best designs the page highlights (as `sweep report`).
        #[arg(long, value_name = "NAME")]
        measure: Option<String>,
        /// Most rows the page embeds; a larger dataset is subsampled evenly (the best designs
        /// always kept), and the page says so.
        #[arg(long, value_name = "N", default_value_t = drivesweep_explore::MAX_ROWS as u64,
              value_parser = RangedU64ValueParser::<u64>::new().range(1..))]
        max_rows: u64,
    },
    /// List every parameter: name, unit, default, allowed range, source.
    Params {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Most worker threads a `--threads` option accepts: the engine's bound, as the Python
/// package applies it.
pub(crate) const MAX_THREADS: u64 = drivesweep_sweep::MAX_THREADS as u64;

/// The value parser of every `--threads` option: 1 to [`MAX_THREADS`] (0 would leave a
/// command with no worker, or rayon's "every core" in disguise).
pub(crate) fn threads_parser() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(1..=MAX_THREADS)
}

/// Whether `e` is, or was caused by, a write to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Ignores SIGXFSZ, the signal of a write past the file-size limit (`ulimit -f`), whose
/// default action ends the process at once, with no message and its partial file left: the
/// write fails with EFBIG ("File too large") instead, and that error is reported, and its
/// partial file removed, as a full disk's is.
fn ignore_file_size_signal() {
    #[cfg(unix)]
    // SAFETY: sets the disposition of one signal to SIG_IGN (no handler runs), before any
    // other thread of the process is started.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

fn main() -> ExitCode {
    ignore_file_size_signal();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => commands::simulate::simulate(&args),
        Command::Modes { case, sets, json } => commands::modes::modes(case.as_deref(), &sets, json),
        Command::Campbell(args) => commands::campbell::run(&args),
        Command::Sensitivity(args) => commands::sensitivity::run(&args),
        Command::Plot { dir, measure } => commands::plot::plot(&dir, measure.as_deref()),
        Command::Report { dir, measure } => commands::report::report(&dir, measure.as_deref()),
        Command::Explore {
            dir,
            measure,
            max_rows,
        } => commands::explore::explore(&dir, measure.as_deref(), max_rows as usize),
        Command::Params { json } => commands::params::params(json),
        Command::Run { sweep, options } => commands::run::run(&sweep, &options),
        Command::Slurm { sweep, options } => commands::slurm::slurm(&sweep, &options),
        Command::Plan {
            sweep,
            out,
            threads,
        } => commands::plan::plan(&sweep, out.as_deref(), threads),
        Command::Optimize(args) => commands::optimize::optimize(&args),
        Command::Bench(args) => commands::bench::bench(&args),
    };
    // what is still buffered reaches stdout (or fails) here, not unseen at exit
    let result = result.and_then(|()| {
        std::io::stdout()
            .lock()
            .flush()
            .map_err(anyhow::Error::from)
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // the reader stopped early: the work is done, only the printout was cut
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // (a closed stderr must not turn the error into a panic)
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            ExitCode::from(2)
        }
    }
}
