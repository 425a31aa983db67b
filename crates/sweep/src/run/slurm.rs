//! A sweep as a Slurm job array, one shard per array task.
//!
//! The script runs `sweep run --shard $SLURM_ARRAY_TASK_ID/N --resume` on a copy of the sweep
//! file kept in the output folder, so every task writes its parts into the one dataset folder,
//! and a re-submitted array (or a re-run of only the failed task indices) redoes only the
//! parts that are missing.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;

use crate::dataset::write::write_atomically;
use crate::run::load_plan;

/// Options of a Slurm job array.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// Array tasks (shards), at least 1.
    pub shards: u64,
    /// Slurm partition: letters, digits, `_`, `-`, `.` (a comma-separated list allowed).
    pub partition: Option<String>,
    /// Time limit per task, in Slurm's format: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or
    /// D-HH:MM:SS (e.g. 02:00:00).
    pub time: Option<String>,
    /// CPUs per task (and threads per shard), at least 1.
    pub cpus_per_task: u32,
    /// Output folder (overrides `output.dir`); the script goes there as sweep.sbatch.
    pub out: Option<PathBuf>,
}

/// Single-quotes `s` for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Whether `t` is a Slurm time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or
/// `D-HH:MM:SS`, every field digits, and not zero; or `UNLIMITED` / `infinite` (Slurm's
/// words for no limit).
fn is_slurm_time(t: &str) -> bool {
    if t == "UNLIMITED" || t == "infinite" {
        return true;
    }
    let digits = |f: &str| !f.is_empty() && f.len() <= 6 && f.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let fields: Vec<&str> = rest.split(':').collect();
    let shape_ok = match days {
        None => (1..=3).contains(&fields.len()),
        Some(d) => digits(d) && (1..=3).contains(&fields.len()),
    };
    let nonzero = t.bytes().any(|b| (b'1'..=b'9').contains(&b));
    shape_ok && fields.iter().all(|f| digits(f)) && nonzero
}

/// Whether `p` is a Slurm partition name or comma-separated list of names (nothing that
/// could end the `#SBATCH` line or start another).
fn is_partition(p: &str) -> bool {
    p.split(',').all(|name| {
        !name.is_empty()
            && name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
    })
}

/// Checks the options against what each allows, before anything is read or written: at
/// least one shard and one CPU per task, a partition name, a Slurm time limit.
fn check_options(opts: &SlurmOptions) -> anyhow::Result<()> {
    anyhow::ensure!(opts.shards >= 1, "--shards 0: must be at least 1");
    anyhow::ensure!(
        opts.cpus_per_task >= 1,
        "--cpus-per-task 0: must be at least 1"
    );
    if let Some(p) = &opts.partition {
        anyhow::ensure!(
            is_partition(p),
            "--partition {p:?}: a Slurm partition name is letters, digits, `_`, `-` and `.` \
             (several separated by commas)"
        );
    }
    if let Some(t) = &opts.time {
        anyhow::ensure!(
            is_slurm_time(t),
            "--time {t:?}: a Slurm time limit is MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or \
             D-HH:MM:SS (e.g. 02:00:00), or UNLIMITED"
        );
    }
    Ok(())
}

/// Writes `<output>/sweep.sbatch` (and `<output>/sweep-input.yaml`, the sweep file it runs).
/// Returns the script's path.
pub fn slurm(grid: &Path, opts: &SlurmOptions) -> anyhow::Result<PathBuf> {
    check_options(opts)?;
    let plan = load_plan(grid, opts.out.as_deref())?;
    plan.check_size(false).map_err(|e| anyhow::anyhow!(e))?;
    let parts = plan.parts();
    if opts.shards > parts {
        let files = if parts == 1 {
            "part file"
        } else {
            "part files"
        };
        let more = if plan.points >= opts.shards {
            format!(
                ", or set `output: {{part_points: {}}}` (or fewer) in the sweep file for at least \
                 {} parts",
                plan.points / opts.shards,
                opts.shards
            )
        } else {
            format!(" (the design has only {} points)", plan.points)
        };
        anyhow::bail!(
            "--shards {}: {} has {parts} {files} of up to {} points (output.part_points; {} \
             points), and every task needs a part to write: use --shards {parts} or fewer{more}",
            opts.shards,
            grid.display(),
            plan.part_points,
            plan.points
        );
    }
    let out = std::path::absolute(&plan.output_dir)
        .with_context(|| format!("cannot resolve {}", plan.output_dir.display()))?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let input = out.join("sweep-input.yaml");
    let text =
        std::fs::read_to_string(grid).with_context(|| format!("cannot read {}", grid.display()))?;
    write_atomically(&input, text.as_bytes())?;
    let exe = std::env::current_exe().context("cannot locate the sweep program")?;
    let n = opts.shards;
    let mut s = String::new();
    s.push_str("#!/usr/bin/env bash\n");
    s.push_str(&format!(
        "# Written by `sweep slurm` (drivesweep {}): sweep `{}`, {} points in {} parts, as {n} array tasks.\n",
        env!("CARGO_PKG_VERSION"),
        plan.name,
        plan.points,
        plan.parts()
    ));
    s.push_str("# Submit: sbatch sweep.sbatch   Rerun only tasks 3 and 5: sbatch --array=3,5 sweep.sbatch\n");
    s.push_str("# (a task keeps the parts already complete, so resubmitting redoes only what is missing)\n");
    s.push_str(&format!("#SBATCH --job-name=sweep-{}\n", plan.name));
    s.push_str(&format!("#SBATCH --array=0-{}\n", n - 1));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.cpus_per_task));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!(
        "#SBATCH --output={}/slurm-%A_%a.out\n",
        out.display()
    ));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "SWEEP_BIN=\"${{SWEEP_BIN:-{}}}\"\n",
        exe.display()
    ));
    s.push_str(&format!(
        "exec \"$SWEEP_BIN\" run {} --out {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --resume --quiet \\\n    --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\"\n",
        quote(&input.display().to_string()),
        quote(&out.display().to_string()),
        opts.cpus_per_task
    ));
    let script = out.join("sweep.sbatch");
    write_atomically(&script, s.as_bytes())?;
    Ok(script)
}

/// Submits a script with `sbatch`; returns what sbatch printed on stdout (the job id).
pub fn submit(script: &Path) -> anyhow::Result<String> {
    let o = Command::new("sbatch")
        .arg(script)
        .output()
        .context("cannot run sbatch (is Slurm installed and SLURM_CONF set?)")?;
    anyhow::ensure!(
        o.status.success(),
        "sbatch failed: {}",
        String::from_utf8_lossy(&o.stderr).trim()
    );
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slurm_time_limits_in_slurms_formats_only() {
        for t in [
            "30",
            "30:00",
            "02:00:00",
            "1-00",
            "1-12:30",
            "2-00:00:00",
            "120",
            "UNLIMITED",
        ] {
            assert!(is_slurm_time(t), "{t}");
        }
        for t in [
            "",
            "0",
            "00:00:00",
            "2h",
            "1:2:3:4",
            "-1",
            "1-",
            "02:00:00\n#SBATCH x",
            "1:",
        ] {
            assert!(!is_slurm_time(t), "{t:?}");
        }
    }

    #[test]
    fn partitions_cannot_break_the_sbatch_line() {
        assert!(is_partition("compute"));
        assert!(is_partition("gpu-a100,cpu_long.q"));
        for p in ["", "a b", "a\n#SBATCH --x", "a,,b", "a;rm"] {
            assert!(!is_partition(p), "{p:?}");
        }
    }

    #[test]
    fn quoting_survives_spaces_and_quotes() {
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
