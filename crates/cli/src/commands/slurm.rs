//! `sweep slurm`: a Slurm job-array script that runs a sweep as N shards into one dataset.

use std::io::Write;
use std::path::{Path, PathBuf};

use drivesweep_sweep::slurm::{self, SlurmOptions};

/// Options of `sweep slurm` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmArgs {
    /// Array tasks (shards), 1 to the sweep's number of part files (`output.part_points`
    /// sets how many there are).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub shards: u64,
    /// Slurm partition (letters, digits, `_`, `-`, `.`; a comma-separated list).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit per task, in Slurm's format: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or
    /// D-HH:MM:SS (e.g. 02:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task (and threads per shard), at least 1.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub cpus_per_task: u32,
    /// Output folder (overrides `output.dir`); the script goes there as sweep.sbatch.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Submit the script with sbatch.
    #[arg(long)]
    pub submit: bool,
}

/// `sweep slurm`: writes the script, submits it with `--submit`, then prints what it did
/// (all the work first, so a reader that stops early cannot cancel a submission).
pub fn slurm(sweep: &Path, args: &SlurmArgs) -> anyhow::Result<()> {
    let options = SlurmOptions {
        shards: args.shards,
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        out: args.out.clone(),
    };
    let script = slurm::slurm(sweep, &options)?;
    let submitted = if args.submit {
        Some(
            slurm::submit(&script)
                .map_err(|e| e.context(format!("wrote {}, not submitted", script.display())))?,
        )
    } else {
        None
    };
    let mut out = std::io::stdout().lock();
    writeln!(out, "wrote {}", script.display())?;
    match submitted {
        Some(sbatch_said) => write!(out, "{sbatch_said}")?,
        None => writeln!(
            out,
            "submit with: sbatch {}   (or pass --submit)",
            script.display()
        )?,
    }
    Ok(())
}
