//! `sweep run --shard-from-env` as each scheduler's array tasks run it: three tasks per
//! scheduler, with the variables that scheduler sets, write parts whose union is the unsharded
//! dataset; a task whose environment names no shard, or a bad one, is refused before anything
//! is written.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

use arrow::array::{Array, Float64Array};
use arrow::util::display::array_value_to_string;
use common::{
    assert_clear_error, ok, parquet_parts, quick_monte_carlo, read_table, s, stderr, sweep_command,
};

/// Every variable `--shard-from-env` reads: removed from each task's environment before its
/// own are set, whatever the test runner's environment holds.
const SHARD_VARIABLES: [&str; 9] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT",
    "AWS_BATCH_JOB_ARRAY_INDEX",
    "AWS_BATCH_JOB_ARRAY_SIZE",
    "JOB_COMPLETION_INDEX",
    "HQ_TASK_ID",
    "DRIVESWEEP_SHARD_INDEX",
];

/// Shards per scheduler.
const TASKS: u64 = 3;

/// `sweep run SWEEP --out OUT extra…` with exactly the shard variables `vars` set.
fn run_with(sweep: &Path, out: &Path, vars: &[(&str, String)], extra: &[&str]) -> Output {
    let mut c = sweep_command(&["run", s(sweep), "--out", s(out)]);
    c.args(extra);
    for v in SHARD_VARIABLES.iter().chain(&["DRIVESWEEP_SHARD_COUNT"]) {
        c.env_remove(v);
    }
    for (k, v) in vars {
        c.env(k, v);
    }
    c.output().expect("run sweep")
}

/// Every row of the dataset in `dir`, by point_id: each column's value as text (a float as its
/// bits, so equal means identical).
fn rows(dir: &Path) -> BTreeMap<u64, Vec<String>> {
    let parts = parquet_parts(dir);
    let mut out = BTreeMap::new();
    for p in parts {
        let t = read_table(&p);
        let ids = common::u64_column(&t, "point_id");
        for r in 0..t.num_rows() {
            let row = t
                .columns()
                .iter()
                .map(|col| match col.as_any().downcast_ref::<Float64Array>() {
                    Some(a) if !a.is_null(r) => format!("{:016x}", a.value(r).to_bits()),
                    _ => array_value_to_string(col, r).unwrap(),
                })
                .collect();
            assert!(
                out.insert(ids.value(r), row).is_none(),
                "point {} twice",
                ids.value(r)
            );
        }
    }
    out
}

/// Task `i`'s variables (and flags) under each scheduler, as that scheduler sets them.
type Task = fn(u64) -> (Vec<(&'static str, String)>, Vec<&'static str>);

const SCHEDULERS: [(&str, &str, Task); 5] = [
    // `sbatch --array=1-3`: ids from 1, count set by Slurm
    ("slurm", "SLURM_ARRAY_TASK_ID", |i| {
        (
            vec![
                ("SLURM_ARRAY_TASK_ID", (i + 1).to_string()),
                ("SLURM_ARRAY_TASK_MIN", "1".into()),
                ("SLURM_ARRAY_TASK_STEP", "1".into()),
                ("SLURM_ARRAY_TASK_COUNT", TASKS.to_string()),
            ],
            vec![],
        )
    }),
    // `aws batch submit-job --array-properties size=3`: the index only
    ("aws-batch", "AWS_BATCH_JOB_ARRAY_INDEX", |i| {
        (
            vec![("AWS_BATCH_JOB_ARRAY_INDEX", i.to_string())],
            vec!["--shard-count", "3"],
        )
    }),
    // an Indexed Job of 3 completions
    ("kubernetes", "JOB_COMPLETION_INDEX", |i| {
        (
            vec![("JOB_COMPLETION_INDEX", i.to_string())],
            vec!["--shard-count", "3"],
        )
    }),
    // `hq submit --array 0-2`
    ("hyperqueue", "HQ_TASK_ID", |i| {
        (
            vec![("HQ_TASK_ID", i.to_string())],
            vec!["--shard-count", "3"],
        )
    }),
    // HTCondor's `environment = "DRIVESWEEP_SHARD_INDEX=$(Process) DRIVESWEEP_SHARD_COUNT=3"`
    ("htcondor", "DRIVESWEEP_SHARD_INDEX", |i| {
        (
            vec![
                ("DRIVESWEEP_SHARD_INDEX", i.to_string()),
                ("DRIVESWEEP_SHARD_COUNT", TASKS.to_string()),
            ],
            vec![],
        )
    }),
];

#[test]
fn each_schedulers_array_tasks_write_the_unsharded_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    // 30 points in 6 parts of 5: two parts per task
    let sweep = common::write(tmp.path(), "mc.yaml", &quick_monte_carlo("mc", 5, 30, 5));
    let whole = tmp.path().join("whole");
    ok(&run_with(&sweep, &whole, &[], &["--quiet"]));
    let expected = rows(&whole);
    assert_eq!(
        expected.keys().copied().collect::<Vec<_>>(),
        (0..30).collect::<Vec<u64>>()
    );
    for (name, index_variable, task) in SCHEDULERS {
        let out = tmp.path().join(name);
        for i in 0..TASKS {
            let (vars, mut flags) = task(i);
            flags.push("--shard-from-env");
            let o = run_with(&sweep, &out, &vars, &flags);
            ok(&o);
            // the run's first line says which shard, from which variable
            let first = stderr(&o).lines().next().unwrap_or_default().to_string();
            assert!(
                first.starts_with(&format!("shard {i}/{TASKS} from {index_variable}=")),
                "{name}, task {i}: {first}"
            );
            let summary = out.join(format!("summary-shard-{i:05}-of-{TASKS:05}.json"));
            assert!(summary.is_file(), "{name}: {}", summary.display());
        }
        assert!(out.join("points/_SUCCESS").is_file(), "{name}: _SUCCESS");
        assert!(
            rows(&out) == expected,
            "{name}: the shards' union is not the unsharded dataset"
        );
    }
}

#[test]
fn a_task_without_a_clear_shard_is_refused_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = common::write(tmp.path(), "mc.yaml", &quick_monte_carlo("mc", 5, 30, 5));
    let out = tmp.path().join("out");
    let refused = |vars: &[(&str, String)], flags: &[&str], needles: &[&str]| {
        let mut args = vec!["--shard-from-env"];
        args.extend(flags);
        let o = run_with(&sweep, &out, vars, &args);
        assert_clear_error(&o, needles);
        assert!(!out.exists(), "{} was written", out.display());
    };
    // none set: every variable looked for is named
    refused(
        &[],
        &[],
        &[
            "SLURM_ARRAY_TASK_ID",
            "AWS_BATCH_JOB_ARRAY_INDEX",
            "JOB_COMPLETION_INDEX",
            "HQ_TASK_ID",
            "DRIVESWEEP_SHARD_INDEX",
            "DRIVESWEEP_SHARD_COUNT",
        ],
    );
    // AWS Batch without a size
    refused(
        &[("AWS_BATCH_JOB_ARRAY_INDEX", "1".into())],
        &[],
        &["AWS_BATCH_JOB_ARRAY_INDEX=1", "--shard-count"],
    );
    // two schedulers that disagree
    refused(
        &[
            ("JOB_COMPLETION_INDEX", "0".into()),
            ("HQ_TASK_ID", "2".into()),
        ],
        &["--shard-count", "3"],
        &["JOB_COMPLETION_INDEX=0", "HQ_TASK_ID=2", "different shards"],
    );
    // not a number, too large, a count of 0, a flag that disagrees with the variable
    refused(
        &[("DRIVESWEEP_SHARD_INDEX", "one".into())],
        &["--shard-count", "3"],
        &["DRIVESWEEP_SHARD_INDEX=one", "whole number"],
    );
    refused(
        &[("JOB_COMPLETION_INDEX", "3".into())],
        &["--shard-count", "3"],
        &["JOB_COMPLETION_INDEX=3", "not below"],
    );
    refused(
        &[("HQ_TASK_ID", "0".into())],
        &["--shard-count", "0"],
        &["--shard-count 0", "at least 1"],
    );
    refused(
        &[
            ("SLURM_ARRAY_TASK_ID", "0".into()),
            ("SLURM_ARRAY_TASK_COUNT", "3".into()),
        ],
        &["--shard-count", "4"],
        &["--shard-count 4", "SLURM_ARRAY_TASK_COUNT=3"],
    );
    // more shards than the sweep has parts: the run's own message
    refused(
        &[
            ("DRIVESWEEP_SHARD_INDEX", "6".into()),
            ("DRIVESWEEP_SHARD_COUNT", "7".into()),
        ],
        &[],
        &["--shard 6/7", "6 parts"],
    );
    // with --shard, or --shard-count alone: clap's usage error
    let o = run_with(&sweep, &out, &[], &["--shard", "0/3", "--shard-from-env"]);
    assert_clear_error(&o, &["--shard", "--shard-from-env"]);
    let o = run_with(&sweep, &out, &[], &["--shard-count", "3"]);
    assert_clear_error(&o, &["--shard-from-env"]);
}
