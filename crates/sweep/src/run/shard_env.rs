//! `sweep run --shard-from-env [--shard-count N]`: the shard of a job-array task, from the
//! variables its scheduler sets.
//!
//! A job array starts the same command N times; each task finds its index in its environment.
//! [`shard_from_env`] reads, from a lookup of the environment (a closure, so that it can be
//! tested without touching the process's own):
//!
//! | scheduler | index | count |
//! | --- | --- | --- |
//! | Slurm (`sbatch --array`) | `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` (÷ `SLURM_ARRAY_TASK_STEP`) | `SLURM_ARRAY_TASK_COUNT` |
//! | AWS Batch (array job) | `AWS_BATCH_JOB_ARRAY_INDEX` | `AWS_BATCH_JOB_ARRAY_SIZE` if the job sets it (AWS Batch does not), else `--shard-count` |
//! | Kubernetes Indexed Job | `JOB_COMPLETION_INDEX` | `--shard-count` |
//! | HyperQueue (`hq submit --array`) | `HQ_TASK_ID` | `--shard-count` |
//! | any other (HTCondor's `environment = "DRIVESWEEP_SHARD_INDEX=$(Process) DRIVESWEEP_SHARD_COUNT=$(N)"`) | `DRIVESWEEP_SHARD_INDEX` | `DRIVESWEEP_SHARD_COUNT`, else `--shard-count` |
//!
//! Refused, with every variable named: none of the index variables set; several set that give
//! different shards; an index or count that is not a whole number; a count of 0; an index not
//! below its count; a `--shard-count` that differs from the count a variable gives; no count
//! at all.

use std::fmt::Write as _;

/// One scheduler's variables.
struct Scheduler {
    /// Its name, for messages.
    name: &'static str,
    /// The variable of the task's index.
    index: &'static str,
    /// The variable of the number of tasks, if the scheduler (or the user, by convention) sets
    /// one.
    count: Option<&'static str>,
    /// Slurm's first task id and step (ids may start at any number, step by any number).
    first_and_step: Option<(&'static str, &'static str)>,
    /// What to do when no count is set, for the error.
    count_hint: &'static str,
}

/// The schedulers whose variables are read, in this order.
const SCHEDULERS: [Scheduler; 5] = [
    Scheduler {
        name: "Slurm",
        index: "SLURM_ARRAY_TASK_ID",
        count: Some("SLURM_ARRAY_TASK_COUNT"),
        first_and_step: Some(("SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_STEP")),
        count_hint: "Slurm sets it for a job array; pass --shard-count N",
    },
    Scheduler {
        name: "AWS Batch",
        index: "AWS_BATCH_JOB_ARRAY_INDEX",
        count: Some("AWS_BATCH_JOB_ARRAY_SIZE"),
        first_and_step: None,
        count_hint: "AWS Batch sets no size variable itself: pass --shard-count N (the array \
                     size), or set AWS_BATCH_JOB_ARRAY_SIZE in the job's environment",
    },
    Scheduler {
        name: "Kubernetes Indexed Job",
        index: "JOB_COMPLETION_INDEX",
        count: None,
        first_and_step: None,
        count_hint: "Kubernetes sets no count variable: pass --shard-count N (the Job's \
                     completions)",
    },
    Scheduler {
        name: "HyperQueue",
        index: "HQ_TASK_ID",
        count: None,
        first_and_step: None,
        count_hint: "HyperQueue sets no count variable: pass --shard-count N (the array's size)",
    },
    Scheduler {
        name: "generic (e.g. HTCondor)",
        index: "DRIVESWEEP_SHARD_INDEX",
        count: Some("DRIVESWEEP_SHARD_COUNT"),
        first_and_step: None,
        count_hint: "set DRIVESWEEP_SHARD_COUNT too, or pass --shard-count N",
    },
];

/// The variables of every scheduler that give a task's index, in the order they are read.
pub const INDEX_VARIABLES: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "AWS_BATCH_JOB_ARRAY_INDEX",
    "JOB_COMPLETION_INDEX",
    "HQ_TASK_ID",
    "DRIVESWEEP_SHARD_INDEX",
];

/// A shard found in the environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnvShard {
    /// Index of the shard, 0 ≤ index < count.
    pub index: u64,
    /// Number of shards, at least 1.
    pub count: u64,
    /// Which variables (and flag) gave it, e.g. `SLURM_ARRAY_TASK_ID=3 minus
    /// SLURM_ARRAY_TASK_MIN=1, SLURM_ARRAY_TASK_COUNT=4 (Slurm)`.
    pub source: String,
}

/// Why no shard could be taken from the environment; the message names the variables and
/// their values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard-from-env: {0}")]
pub struct ShardEnvError(pub String);

/// `NAME=value` of a variable as found (the value quoted when empty or not plain).
fn shown(name: &str, value: &str) -> String {
    if !value.is_empty() && value.chars().all(|c| c.is_ascii_graphic()) {
        format!("{name}={value}")
    } else {
        format!("{name}={value:?}")
    }
}

/// The whole number `value` of `name`.
fn whole(name: &str, value: &str) -> Result<u64, ShardEnvError> {
    value.trim().parse::<u64>().map_err(|_| {
        ShardEnvError(format!(
            "{}: not a whole number (expected 0, 1, 2, …)",
            shown(name, value)
        ))
    })
}

/// The shard one scheduler's variables give, its index variable being set to `raw`.
fn from_scheduler(
    s: &Scheduler,
    raw: &str,
    lookup: &dyn Fn(&str) -> Option<String>,
    shard_count: Option<u64>,
) -> Result<EnvShard, ShardEnvError> {
    let id = whole(s.index, raw)?;
    let mut source = shown(s.index, raw);
    let mut index = id;
    if let Some((min_var, step_var)) = s.first_and_step {
        if let Some(min_raw) = lookup(min_var) {
            let min = whole(min_var, &min_raw)?;
            let step = match lookup(step_var) {
                Some(step_raw) => whole(step_var, &step_raw)?.max(1),
                None => 1,
            };
            if id < min || (id - min) % step != 0 {
                return Err(ShardEnvError(format!(
                    "{source} is not a task of the array that starts at {} in steps of {step}",
                    shown(min_var, &min_raw)
                )));
            }
            index = (id - min) / step;
            let _ = write!(source, " minus {}", shown(min_var, &min_raw));
            if step > 1 {
                let _ = write!(source, " over SLURM_ARRAY_TASK_STEP={step}");
            }
        }
    }
    let from_var = match s.count.and_then(|c| lookup(c).map(|v| (c, v))) {
        Some((c, v)) => Some((c, whole(c, &v)?, v)),
        None => None,
    };
    let count = match (from_var, shard_count) {
        (Some((c, n, v)), Some(flag)) if n != flag => {
            return Err(ShardEnvError(format!(
                "--shard-count {flag} disagrees with {} ({})",
                shown(c, &v),
                s.name
            )))
        }
        (Some((c, n, v)), _) => {
            let _ = write!(source, ", {}", shown(c, &v));
            n
        }
        (None, Some(flag)) => {
            let _ = write!(source, ", --shard-count {flag}");
            flag
        }
        (None, None) => {
            return Err(ShardEnvError(format!(
                "{source} ({}) gives the shard's index but not the number of shards: {}",
                s.name, s.count_hint
            )))
        }
    };
    if count == 0 {
        return Err(ShardEnvError(format!(
            "{source}: the number of shards is 0; it must be at least 1"
        )));
    }
    if index >= count {
        return Err(ShardEnvError(format!(
            "{source}: shard index {index} is not below the number of shards {count} \
             (0 ≤ index < count)"
        )));
    }
    let _ = write!(source, " ({})", s.name);
    Ok(EnvShard {
        index,
        count,
        source,
    })
}

/// The shard (index, count) of this task from the environment `lookup` reads (`std::env::var`
/// in the CLI), with `shard_count` the `--shard-count` flag: every scheduler's variables are
/// read (the table of the module docs); the one set decides, and several set must agree.
pub fn shard_from_env(
    lookup: impl Fn(&str) -> Option<String>,
    shard_count: Option<u64>,
) -> Result<EnvShard, ShardEnvError> {
    if shard_count == Some(0) {
        return Err(ShardEnvError(
            "--shard-count 0: the number of shards must be at least 1".to_string(),
        ));
    }
    let mut found: Vec<EnvShard> = Vec::new();
    for s in &SCHEDULERS {
        if let Some(raw) = lookup(s.index) {
            found.push(from_scheduler(s, &raw, &lookup, shard_count)?);
        }
    }
    match found.as_slice() {
        [] => Err(ShardEnvError(format!(
            "no job-array index in the environment: looked for {} (Slurm, AWS Batch, \
             Kubernetes Indexed Job, HyperQueue, and DRIVESWEEP_SHARD_INDEX with \
             DRIVESWEEP_SHARD_COUNT for any other scheduler, e.g. HTCondor's $(Process))",
            INDEX_VARIABLES.join(", ")
        ))),
        [one] => Ok(one.clone()),
        [first, rest @ ..] => {
            if rest
                .iter()
                .all(|o| (o.index, o.count) == (first.index, first.count))
            {
                let mut agreed = first.clone();
                for o in rest {
                    let _ = write!(agreed.source, "; and {}", o.source);
                }
                return Ok(agreed);
            }
            let each: Vec<String> = found
                .iter()
                .map(|o| format!("{} gives shard {}/{}", o.source, o.index, o.count))
                .collect();
            Err(ShardEnvError(format!(
                "the environment gives different shards: {}; unset the variables of the \
                 scheduler that does not run this task",
                each.join("; ")
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lookup of exactly `vars`.
    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone())
    }

    fn shard(vars: &[(&str, &str)], count: Option<u64>) -> (u64, u64, String) {
        let s = shard_from_env(env(vars), count).unwrap_or_else(|e| panic!("{vars:?}: {e}"));
        (s.index, s.count, s.source)
    }

    fn error(vars: &[(&str, &str)], count: Option<u64>) -> String {
        match shard_from_env(env(vars), count) {
            Ok(s) => panic!("{vars:?} gave {s:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn slurm_gives_index_and_count_from_its_first_task_and_step() {
        let (i, n, source) = shard(
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "8"),
            ],
            None,
        );
        assert_eq!((i, n), (3, 8));
        assert!(source.contains("SLURM_ARRAY_TASK_ID=3") && source.contains("Slurm"));
        // `--array=1-8`: task ids 1 to 8 are shards 0 to 7
        let (i, n, source) = shard(
            &[
                ("SLURM_ARRAY_TASK_ID", "8"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "8"),
            ],
            None,
        );
        assert_eq!((i, n), (7, 8));
        assert!(source.contains("minus SLURM_ARRAY_TASK_MIN=1"), "{source}");
        // `--array=10-24:2`: 8 tasks 10, 12, …, 24; task 14 is shard 2
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "14"),
            ("SLURM_ARRAY_TASK_MIN", "10"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert_eq!(shard(&vars, None).0, 2);
        let e = error(
            &[
                ("SLURM_ARRAY_TASK_ID", "15"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "8"),
            ],
            None,
        );
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID=15") && e.contains("steps of 2"),
            "{e}"
        );
        // a count from the flag that agrees is accepted, one that disagrees refused
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard(&vars, Some(4)).1, 4);
        let e = error(&vars, Some(5));
        assert!(
            e.contains("--shard-count 5") && e.contains("SLURM_ARRAY_TASK_COUNT=4"),
            "{e}"
        );
    }

    #[test]
    fn aws_batch_needs_a_size_it_does_not_set_itself() {
        let (i, n, source) = shard(&[("AWS_BATCH_JOB_ARRAY_INDEX", "5")], Some(8));
        assert_eq!((i, n), (5, 8));
        assert!(
            source.contains("AWS_BATCH_JOB_ARRAY_INDEX=5") && source.contains("--shard-count 8")
        );
        let vars = [
            ("AWS_BATCH_JOB_ARRAY_INDEX", "5"),
            ("AWS_BATCH_JOB_ARRAY_SIZE", "6"),
        ];
        assert_eq!(shard(&vars, None).1, 6);
        let e = error(&[("AWS_BATCH_JOB_ARRAY_INDEX", "5")], None);
        assert!(
            e.contains("AWS Batch sets no size variable")
                && e.contains("--shard-count")
                && e.contains("AWS_BATCH_JOB_ARRAY_SIZE"),
            "{e}"
        );
    }

    #[test]
    fn kubernetes_hyperqueue_and_the_generic_pair() {
        assert_eq!(shard(&[("JOB_COMPLETION_INDEX", "2")], Some(3)).0, 2);
        let e = error(&[("JOB_COMPLETION_INDEX", "2")], None);
        assert!(
            e.contains("JOB_COMPLETION_INDEX=2") && e.contains("--shard-count N"),
            "{e}"
        );
        assert_eq!(shard(&[("HQ_TASK_ID", "1")], Some(3)).0, 1);
        let e = error(&[("HQ_TASK_ID", "1")], None);
        assert!(
            e.contains("HyperQueue") && e.contains("--shard-count"),
            "{e}"
        );
        // HTCondor: `environment = "DRIVESWEEP_SHARD_INDEX=$(Process) DRIVESWEEP_SHARD_COUNT=3"`
        let vars = [
            ("DRIVESWEEP_SHARD_INDEX", "0"),
            ("DRIVESWEEP_SHARD_COUNT", "3"),
        ];
        let (i, n, source) = shard(&vars, None);
        assert_eq!((i, n), (0, 3));
        assert!(source.contains("DRIVESWEEP_SHARD_INDEX=0, DRIVESWEEP_SHARD_COUNT=3"));
        assert_eq!(shard(&[("DRIVESWEEP_SHARD_INDEX", "2")], Some(3)).0, 2);
    }

    #[test]
    fn no_index_names_every_variable_looked_for() {
        let e = error(
            &[("SLURM_ARRAY_TASK_COUNT", "4"), ("HOME", "/root")],
            Some(4),
        );
        for v in INDEX_VARIABLES {
            assert!(e.contains(v), "{v}: {e}");
        }
        assert!(e.contains("DRIVESWEEP_SHARD_COUNT"), "{e}");
    }

    #[test]
    fn several_schedulers_must_agree() {
        let vars = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("DRIVESWEEP_SHARD_INDEX", "1"),
            ("DRIVESWEEP_SHARD_COUNT", "4"),
        ];
        let (i, n, source) = shard(&vars, None);
        assert_eq!((i, n), (1, 4));
        assert!(
            source.contains("SLURM_ARRAY_TASK_ID=1") && source.contains("DRIVESWEEP_SHARD_INDEX=1")
        );
        let e = error(
            &[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("HQ_TASK_ID", "3"),
            ],
            Some(4),
        );
        assert!(
            e.contains("different shards")
                && e.contains("SLURM_ARRAY_TASK_ID=1")
                && e.contains("HQ_TASK_ID=3")
                && e.contains("1/4")
                && e.contains("3/4"),
            "{e}"
        );
        // same index, different counts
        let e = error(
            &[
                ("AWS_BATCH_JOB_ARRAY_INDEX", "0"),
                ("AWS_BATCH_JOB_ARRAY_SIZE", "2"),
                ("DRIVESWEEP_SHARD_INDEX", "0"),
                ("DRIVESWEEP_SHARD_COUNT", "3"),
            ],
            None,
        );
        assert!(e.contains("0/2") && e.contains("0/3"), "{e}");
    }

    #[test]
    fn bad_numbers_are_named_with_their_values() {
        for (bad, shown) in [
            ("two", "=two"),
            ("-1", "=-1"),
            ("1.5", "=1.5"),
            ("", "=\"\""),
        ] {
            let e = error(&[("DRIVESWEEP_SHARD_INDEX", bad)], Some(4));
            assert!(
                e.contains(&format!("DRIVESWEEP_SHARD_INDEX{shown}")) && e.contains("whole number"),
                "{bad:?}: {e}"
            );
        }
        let e = error(
            &[("JOB_COMPLETION_INDEX", "0"), ("HQ_TASK_ID", "x")],
            Some(2),
        );
        assert!(e.contains("HQ_TASK_ID=x"), "{e}");
        let e = error(
            &[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "lots"),
            ],
            None,
        );
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT=lots"), "{e}");
        let e = error(
            &[("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "2")],
            Some(4),
        );
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID=1") && e.contains("starts at SLURM_ARRAY_TASK_MIN=2"),
            "{e}"
        );
    }

    #[test]
    fn the_index_must_lie_below_a_count_of_at_least_one() {
        let e = error(
            &[
                ("DRIVESWEEP_SHARD_INDEX", "3"),
                ("DRIVESWEEP_SHARD_COUNT", "3"),
            ],
            None,
        );
        assert!(
            e.contains("index 3 is not below the number of shards 3"),
            "{e}"
        );
        let e = error(&[("JOB_COMPLETION_INDEX", "8")], Some(8));
        assert!(
            e.contains("JOB_COMPLETION_INDEX=8") && e.contains("not below"),
            "{e}"
        );
        let e = error(
            &[
                ("DRIVESWEEP_SHARD_INDEX", "0"),
                ("DRIVESWEEP_SHARD_COUNT", "0"),
            ],
            None,
        );
        assert!(
            e.contains("DRIVESWEEP_SHARD_COUNT=0") && e.contains("at least 1"),
            "{e}"
        );
        let e = error(&[("JOB_COMPLETION_INDEX", "0")], Some(0));
        assert!(
            e.contains("--shard-count 0") && e.contains("at least 1"),
            "{e}"
        );
    }
}
