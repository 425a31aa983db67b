//! `sweep slurm`: a Slurm job-array script that runs a sweep as N shards into one dataset.

use std::path::{Path, PathBuf};

use drivesweep_sweep::run::slurm::{self, SlurmOptions};

/// Options of `sweep slurm` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SlurmArgs {
    /// Array tasks (shards).
    #[arg(long)]
    pub shards: u64,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit per task, in Slurm's format (e.g. 02:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task (and threads per shard).
    #[arg(long, default_value_t = 2)]
    pub cpus_per_task: u32,
    /// Output folder (overrides `output.dir`); the script goes there as sweep.sbatch.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Submit the script with sbatch.
    #[arg(long)]
    pub submit: bool,
}

/// `sweep slurm`: writes the script, prints the `sbatch` command, and runs it with `--submit`.
pub fn slurm(sweep: &Path, args: &SlurmArgs) -> anyhow::Result<()> {
    let options = SlurmOptions {
        shards: args.shards,
        partition: args.partition.clone(),
        time: args.time.clone(),
        cpus_per_task: args.cpus_per_task,
        out: args.out.clone(),
    };
    let script = slurm::slurm(sweep, &options)?;
    println!("wrote {}", script.display());
    println!("submit with: sbatch {}", script.display());
    if args.submit {
        print!("{}", slurm::submit(&script)?);
    }
    Ok(())
}
