//! `sweep`: batch parameter sweeps of the drivesweep driveline vibration model.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use drivesweep::commands;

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
    Simulate {
        /// Case file: a YAML mapping of parameter names to values.
        case: Option<PathBuf>,
        /// Override a parameter, NAME=VALUE (repeatable; see `sweep params`).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        sets: Vec<String>,
        /// Print one JSON object of the measures and nothing else.
        #[arg(long)]
        json: bool,
        /// Also write DIR/measures.json and DIR/timeseries.parquet.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Keep every N-th RK4 step in timeseries.parquet.
        #[arg(long, value_name = "N", default_value_t = 10)]
        every: u64,
    },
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
    /// Run a sweep: every point of a sweep file's design, streamed to a Parquet dataset.
    Run {
        /// Sweep file (YAML).
        sweep: PathBuf,
        /// Output folder (overrides `output.dir`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run only the I-th of N slices of the parts (0 ≤ I < N), e.g. `--shard 2/8`.
        #[arg(long, value_name = "I/N", value_parser = drivesweep::run::parse_shard)]
        shard: Option<(u64, u64)>,
        /// Keep complete parts of an earlier run of the same sweep and redo the rest.
        #[arg(long, conflicts_with = "overwrite")]
        resume: bool,
        /// Replace an earlier run's dataset in the output folder.
        #[arg(long)]
        overwrite: bool,
        /// Run a design larger than `limits.max_points`.
        #[arg(long)]
        force: bool,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
        /// Worker threads (default: every core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Write a Slurm job-array script that runs a sweep as N shards into one dataset folder.
    Slurm {
        /// Sweep file (YAML).
        sweep: PathBuf,
        /// Array tasks (shards).
        #[arg(long)]
        shards: u64,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task, in Slurm's format (e.g. 02:00:00).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per task (and threads per shard).
        #[arg(long, default_value_t = 2)]
        cpus_per_task: u32,
        /// Output folder (overrides `output.dir`); the script goes there as sweep.sbatch.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Submit the script with sbatch.
        #[arg(long)]
        submit: bool,
    },
    /// Check a sweep file and estimate its run: points, variables, time, output size.
    Plan {
        /// Sweep file (YAML).
        sweep: PathBuf,
        /// Output folder (overrides `output.dir`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads for the estimate (default: every core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Optimise design variables with a genetic algorithm (the paper's GA or NSGA-II).
    Optimize {
        /// GA configuration file (YAML; see `drivesweep::optimize`).
        config: PathBuf,
        /// Output folder (default: `results/<name>/`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Replace the files of an earlier run in a non-empty output folder.
        #[arg(long, visible_alias = "overwrite")]
        force: bool,
        /// No progress on stderr.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Throughput of the batch integrator against the scalar reference [set-steps/s].
    Bench {
        /// Parameter sets on the batch path.
        #[arg(long, default_value_t = 4096)]
        sets: usize,
        /// RK4 steps per set.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Worker threads (default: every core).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Sobol indices (first order, total) with bootstrap intervals of a Saltelli sweep dataset.
    Sensitivity {
        /// Dataset folder of a `sobol` sweep run with `saltelli: true`.
        dir: PathBuf,
        /// Bootstrap resamples.
        #[arg(long, default_value_t = drivesweep::sensitivity::DEFAULT_RESAMPLES)]
        resamples: usize,
        /// Confidence level of the intervals.
        #[arg(long, default_value_t = 0.95)]
        level: f64,
        /// Seed of the bootstrap.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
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
    /// List every parameter: name, unit, default, allowed range, source.
    Params {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate {
            case,
            sets,
            json,
            out,
            every,
        } => commands::simulate(&commands::SimulateArgs {
            case,
            sets,
            json,
            out,
            every,
        }),
        Command::Modes { case, sets, json } => commands::modes(case.as_deref(), &sets, json),
        Command::Sensitivity {
            dir,
            resamples,
            level,
            seed,
        } => drivesweep::sensitivity::run(&drivesweep::sensitivity::SensitivityArgs {
            dir,
            resamples,
            level,
            seed,
        }),
        Command::Plot { dir, measure } => drivesweep::plot::run(&dir, measure.as_deref()),
        Command::Report { dir, measure } => drivesweep::report::run(&dir, measure.as_deref()),
        Command::Params { json } => commands::params(json),
        Command::Run {
            sweep,
            out,
            shard,
            resume,
            overwrite,
            force,
            quiet,
            threads,
        } => drivesweep::run::run(
            &sweep,
            &drivesweep::run::RunOptions {
                out,
                shard,
                resume,
                overwrite,
                force,
                quiet,
                threads,
            },
        )
        .map(|s| {
            if !quiet {
                eprintln!(
                    "{} points ({} ok, {} diverged) in {:.1} s, {:.0} points/s; {} parts written, {} kept",
                    s.points, s.ok, s.diverged, s.wall_time_s, s.points_per_s, s.parts_written, s.parts_kept
                );
            }
        }),
        Command::Slurm {
            sweep,
            shards,
            partition,
            time,
            cpus_per_task,
            out,
            submit,
        } => drivesweep::slurm::slurm(
            &sweep,
            &drivesweep::slurm::SlurmOptions {
                shards,
                partition,
                time,
                cpus_per_task,
                out,
                submit,
            },
        )
        .map(|_| ()),
        Command::Plan {
            sweep,
            out,
            threads,
        } => drivesweep::run::print_plan(&sweep, out.as_deref(), threads),
        Command::Optimize {
            config,
            out,
            force,
            quiet,
        } => drivesweep::optimize::optimize(&drivesweep::optimize::OptimizeArgs {
            config,
            out,
            force,
            quiet,
        }),
        Command::Bench {
            sets,
            steps,
            threads,
            json,
        } => drivesweep::bench::bench(&drivesweep::bench::BenchArgs {
            sets,
            steps,
            threads,
            json,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
