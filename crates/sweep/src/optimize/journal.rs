//! `optuna.journal`: an optimisation as an Optuna study, for `optuna-dashboard optuna.journal`.
//!
//! The file is in the format of Optuna's `JournalFileBackend` (`optuna.storages.journal`): one
//! JSON object per line, one per storage operation, each with its `op_code` (Optuna's
//! `JournalOperation`) and a `worker_id`. It is written from the rows of
//! `points/generations.parquet`, one trial per row, in row order (trial number = row index):
//!
//! - one study (`study_id` 0), named after the run (`name:`, default the file's stem), with one
//!   direction per value, all `minimize` (the GAs minimise); its system attribute
//!   `study:metric_names` names the values, its user attributes hold the algorithm, the engine
//!   version and the unit of every variable and objective measure;
//! - per trial: its design variables as params (a `FloatDistribution` with the variable's
//!   bounds, in the variable's unit); its values: the paper GA's `fitness` (one value), or
//!   NSGA-II's relative objectives J (`<measure>_rel`, one value each, the vector it
//!   minimises); its user attributes `generation`, `candidate`, `status`, `origin`, `fitness`,
//!   the J of every objective (`<measure>_rel`), NSGA-II's `rank` and `crowding`, and a failed
//!   candidate's `message`; state `COMPLETE`, or `FAIL` without values for a failed candidate
//!   (fitness +∞: Optuna never counts it as a best trial);
//! - a trial starts when the generation before it was evaluated (the first when the run
//!   started) and completes when its own generation was, in UTC to the microsecond.
//!
//! So `study.best_value` (paper GA) is the lowest fitness of every generation, and
//! `study.best_trials` (NSGA-II) the non-dominated designs over every generation.

use std::io::Write;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::Context;
use serde_json::{json, Map, Value};

use super::tables::Row;
use super::{CandidateStatus, Plan};
use crate::study::optimization_file::Algorithm;

/// The journal's file name, in the run's output folder beside `best.json`.
pub(crate) const JOURNAL_FILE: &str = "optuna.journal";

/// Optuna's `JournalOperation` codes used here.
mod op {
    pub const CREATE_STUDY: u8 = 0;
    pub const SET_STUDY_USER_ATTR: u8 = 2;
    pub const SET_STUDY_SYSTEM_ATTR: u8 = 3;
    pub const CREATE_TRIAL: u8 = 4;
    pub const SET_TRIAL_PARAM: u8 = 5;
    pub const SET_TRIAL_STATE_VALUES: u8 = 6;
    pub const SET_TRIAL_USER_ATTR: u8 = 8;
}

/// Optuna's `StudyDirection.MINIMIZE`.
const MINIMIZE: u8 = 1;
/// Optuna's `TrialState.COMPLETE`.
const COMPLETE: u8 = 1;
/// Optuna's `TrialState.FAIL`.
const FAIL: u8 = 3;

/// A float as JSON: a number, or null when not finite (JSON has no infinity).
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// `t` as ISO 8601 in UTC with microseconds, `2026-01-31T12:00:00.000000+00:00` (the form
/// Optuna writes and Python's `datetime.fromisoformat` reads).
pub(crate) fn iso_utc(t: SystemTime) -> String {
    let d = t.duration_since(UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs();
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // days since 1970-01-01 to a civil date (H. Hinnant's algorithm)
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:06}+00:00",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        d.subsec_micros()
    )
}

/// Whether a row is a trial Optuna may rank: evaluated, with finite values.
fn completed(row: &Row) -> bool {
    matches!(
        row.evaluation.status,
        CandidateStatus::Ok | CandidateStatus::Transient
    ) && row.evaluation.fitness.is_finite()
        && row.evaluation.relative.iter().all(|j| j.is_finite())
}

/// The journal's operations, one JSON object each, in order: the study, then every row of
/// `rows` as one trial. `generation_ends` holds the time each generation finished (index =
/// generation), `start` the run's start.
pub(crate) fn journal_operations(
    plan: &Plan,
    rows: &[Row],
    start: SystemTime,
    generation_ends: &[SystemTime],
) -> Vec<Value> {
    let worker = format!("drivesweep-{}", std::process::id());
    let nsga2 = plan.optimiser.algorithm() == Algorithm::Nsga2;
    let rel_names: Vec<String> = plan
        .objectives
        .iter()
        .map(|o| format!("{}_rel", o.measure))
        .collect();
    let metric_names = if nsga2 {
        rel_names.clone()
    } else {
        vec!["fitness".to_string()]
    };
    let mut ops = Vec::new();
    let mut push = |code: u8, fields: Value| {
        let mut line = Map::new();
        line.insert("op_code".into(), json!(code));
        line.insert("worker_id".into(), json!(worker));
        if let Value::Object(f) = fields {
            line.extend(f);
        }
        ops.push(Value::Object(line));
    };
    push(
        op::CREATE_STUDY,
        json!({"study_name": plan.name, "directions": vec![MINIMIZE; metric_names.len()]}),
    );
    push(
        op::SET_STUDY_SYSTEM_ATTR,
        json!({"study_id": 0, "system_attr": {"study:metric_names": metric_names}}),
    );
    let units: Map<String, Value> = plan
        .variables
        .iter()
        .map(|v| (v.spec.name.to_string(), json!(v.spec.unit)))
        .chain(
            plan.objectives
                .iter()
                .map(|o| (o.measure.to_string(), json!(o.unit))),
        )
        .collect();
    for (key, value) in [
        ("algorithm", json!(plan.optimiser.algorithm().as_str())),
        ("engine_version", json!(env!("CARGO_PKG_VERSION"))),
        ("units", Value::Object(units)),
    ] {
        push(
            op::SET_STUDY_USER_ATTR,
            json!({"study_id": 0, "user_attr": {key: value}}),
        );
    }
    let at = |g: usize| generation_ends.get(g).copied();
    for (trial_id, row) in rows.iter().enumerate() {
        let g = row.generation as usize;
        let begun = if g == 0 { Some(start) } else { at(g - 1) };
        push(
            op::CREATE_TRIAL,
            json!({"study_id": 0, "datetime_start": iso_utc(begun.unwrap_or(start))}),
        );
        for (v, x) in plan.variables.iter().zip(row.variables) {
            let distribution = json!({
                "name": "FloatDistribution",
                "attributes": {"low": v.min, "high": v.max, "log": false, "step": null},
            });
            push(
                op::SET_TRIAL_PARAM,
                json!({
                    "trial_id": trial_id,
                    "param_name": v.spec.name,
                    "param_value_internal": x,
                    "distribution": distribution.to_string(),
                }),
            );
        }
        let e = row.evaluation;
        let mut attrs: Vec<(String, Value)> = vec![
            ("generation".into(), json!(row.generation)),
            ("candidate".into(), json!(row.candidate)),
            ("status".into(), json!(e.status.as_str())),
            ("origin".into(), json!(row.origin)),
            ("fitness".into(), finite(e.fitness)),
        ];
        attrs.extend(
            rel_names
                .iter()
                .zip(&e.relative)
                .map(|(n, j)| (n.clone(), finite(*j))),
        );
        if let Some((rank, crowding)) = row.rank_crowding {
            attrs.push(("rank".into(), json!(rank)));
            attrs.push(("crowding".into(), finite(crowding)));
        }
        if let Some(m) = &e.message {
            attrs.push(("message".into(), json!(m)));
        }
        for (key, value) in attrs {
            push(
                op::SET_TRIAL_USER_ATTR,
                json!({"trial_id": trial_id, "user_attr": {key: value}}),
            );
        }
        let (state, values) = match completed(row) {
            true if nsga2 => (COMPLETE, json!(e.relative)),
            true => (COMPLETE, json!([e.fitness])),
            false => (FAIL, Value::Null),
        };
        push(
            op::SET_TRIAL_STATE_VALUES,
            json!({
                "trial_id": trial_id,
                "state": state,
                "values": values,
                "datetime_complete": iso_utc(at(g).unwrap_or(start)),
            }),
        );
    }
    ops
}

/// Writes `ops` to `path`, one JSON object per line, through `path.partial` renamed when
/// complete (removed on error: the journal is whole or absent).
pub(crate) fn write_journal(path: &Path, ops: &[Value]) -> anyhow::Result<()> {
    let partial = crate::dataset::sink::partial_path(path);
    let written = (|| -> anyhow::Result<()> {
        let file = std::fs::File::create(&partial)?;
        let mut w = std::io::BufWriter::new(file);
        for op in ops {
            serde_json::to_writer(&mut w, op)?;
            w.write_all(b"\n")?;
        }
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        Ok(())
    })()
    .with_context(|| format!("cannot write {}", partial.display()));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&partial);
        return Err(e);
    }
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), path.display()))
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::optimize::Evaluation;

    fn plan(text: &str) -> Plan {
        Plan::parse(text, "t.yaml", "study-t").expect("a valid configuration")
    }

    /// An evaluation of `status` with relative objectives `relative` and fitness `fitness`.
    fn evaluation(status: CandidateStatus, relative: Vec<f64>, fitness: f64) -> Evaluation {
        Evaluation {
            status,
            outcomes: vec![(None, None)],
            relative,
            fitness,
            message: (status == CandidateStatus::Diverged).then(|| "diverged at 0.1 s".into()),
        }
    }

    fn at(secs: u64, micros: u32) -> SystemTime {
        UNIX_EPOCH + Duration::new(secs, micros * 1000)
    }

    /// The journal's lines as written to a file, each parsed back.
    fn written(ops: &[Value]) -> Vec<Value> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(JOURNAL_FILE);
        write_journal(&path, ops).unwrap();
        assert!(!crate::dataset::sink::partial_path(&path).exists());
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.ends_with('\n'));
        text.lines()
            .map(|l| serde_json::from_str(l).expect("each line one JSON object"))
            .collect()
    }

    fn with_code(lines: &[Value], code: u8) -> Vec<&Value> {
        lines
            .iter()
            .filter(|l| l["op_code"] == json!(code))
            .collect()
    }

    #[test]
    fn times_are_utc_to_the_microsecond() {
        assert_eq!(iso_utc(at(0, 0)), "1970-01-01T00:00:00.000000+00:00");
        // a leap day of a year divisible by 400, the last second before 2100's 1 March, and
        // a time of day (checked with `date -ud @SECONDS`)
        assert_eq!(
            iso_utc(at(951_782_400, 7)),
            "2000-02-29T00:00:00.000007+00:00"
        );
        assert_eq!(
            iso_utc(at(4_107_542_399, 999_999)),
            "2100-02-28T23:59:59.999999+00:00"
        );
        assert_eq!(
            iso_utc(at(1_798_115_718, 500_000)),
            "2026-12-24T12:35:18.500000+00:00"
        );
    }

    #[test]
    fn a_paper_run_is_one_minimised_value_and_a_failed_candidate_a_failed_trial() {
        let plan = plan("seed: 3\n");
        let (good, bad) = (
            evaluation(CandidateStatus::Ok, vec![0.8, 0.9, 1.0], 0.9),
            evaluation(
                CandidateStatus::Diverged,
                vec![f64::INFINITY; 3],
                f64::INFINITY,
            ),
        );
        let x = [0.15, 50.0, 30.0, 0.12];
        let rows = [
            Row {
                generation: 0,
                candidate: 0,
                variables: &x,
                evaluation: &good,
                rank_crowding: None,
                origin: "initial",
            },
            Row {
                generation: 1,
                candidate: 1,
                variables: &x,
                evaluation: &bad,
                rank_crowding: None,
                origin: "mutated",
            },
        ];
        let ends = [at(100, 0), at(160, 250)];
        let ops = journal_operations(&plan, &rows, at(40, 0), &ends);
        let lines = written(&ops);
        // a study, its metric names, three user attributes; per trial: one creation, four
        // params, its user attributes (5 + 3 J, and the failed one's message), its state
        assert_eq!(lines.len(), 1 + 1 + 3 + (1 + 4 + 8 + 1) + (1 + 4 + 9 + 1));
        assert!(lines.iter().all(|l| l["worker_id"].is_string()));
        assert_eq!(
            lines[0],
            json!({"op_code": 0, "worker_id": lines[0]["worker_id"], "study_name": "study-t",
                   "directions": [1]})
        );
        assert_eq!(
            lines[1]["system_attr"],
            json!({"study:metric_names": ["fitness"]})
        );
        let created = with_code(&lines, op::CREATE_TRIAL);
        assert_eq!(created.len(), 2);
        assert_eq!(
            created[0]["datetime_start"],
            "1970-01-01T00:00:40.000000+00:00"
        );
        assert_eq!(
            created[1]["datetime_start"],
            "1970-01-01T00:01:40.000000+00:00"
        );
        let params = with_code(&lines, op::SET_TRIAL_PARAM);
        assert_eq!(params.len(), 8);
        // the paper's Table 5 range of the support span, 40 to 120 mm
        let span = params
            .iter()
            .find(|p| p["trial_id"] == 1 && p["param_name"] == "support_span_mm")
            .unwrap();
        assert_eq!(span["param_value_internal"], 50.0);
        let distribution: Value =
            serde_json::from_str(span["distribution"].as_str().unwrap()).unwrap();
        assert_eq!(
            distribution,
            json!({"name": "FloatDistribution",
                   "attributes": {"low": 40.0, "high": 120.0, "log": false, "step": null}})
        );
        let states = with_code(&lines, op::SET_TRIAL_STATE_VALUES);
        assert_eq!(
            (states[0]["state"].clone(), states[0]["values"].clone()),
            (json!(1), json!([0.9]))
        );
        assert_eq!(
            (states[1]["state"].clone(), states[1]["values"].clone()),
            (json!(3), Value::Null)
        );
        assert_eq!(
            states[1]["datetime_complete"],
            "1970-01-01T00:02:40.000250+00:00"
        );
        let attrs: Vec<&Value> = with_code(&lines, op::SET_TRIAL_USER_ATTR)
            .into_iter()
            .filter(|l| l["trial_id"] == 1)
            .map(|l| &l["user_attr"])
            .collect();
        assert!(attrs.contains(&&json!({"status": "diverged"})));
        assert!(attrs.contains(&&json!({"fitness": null})));
        assert!(attrs.contains(&&json!({"message": "diverged at 0.1 s"})));
        assert!(attrs.iter().all(|a| a.as_object().unwrap().len() == 1));
    }

    #[test]
    fn an_nsga2_run_minimises_every_relative_objective() {
        let plan = plan(
            "algorithm: nsga2\npopulation: 8\nobjectives:\n  reducer_planar_m: 1\n  \
             mesh_force_amp_n: 3\n",
        );
        let e = evaluation(CandidateStatus::Ok, vec![0.7, 1.1], 1.0);
        let x = [0.2, 82.5, 38.0, 0.15];
        let rows = [Row {
            generation: 0,
            candidate: 0,
            variables: &x,
            evaluation: &e,
            rank_crowding: Some((0, f64::INFINITY)),
            origin: "initial",
        }];
        let lines = written(&journal_operations(&plan, &rows, at(0, 0), &[at(1, 0)]));
        assert_eq!(lines[0]["directions"], json!([1, 1]));
        assert_eq!(
            lines[1]["system_attr"]["study:metric_names"],
            json!(["reducer_planar_m_rel", "mesh_force_amp_n_rel"])
        );
        let state = with_code(&lines, op::SET_TRIAL_STATE_VALUES)[0];
        assert_eq!(state["values"], json!([0.7, 1.1]));
        let attrs: Vec<&Value> = with_code(&lines, op::SET_TRIAL_USER_ATTR)
            .into_iter()
            .map(|l| &l["user_attr"])
            .collect();
        assert!(attrs.contains(&&json!({"rank": 0})));
        assert!(attrs.contains(&&json!({"crowding": null})));
    }

    #[test]
    fn a_journal_that_cannot_be_written_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing-folder").join(JOURNAL_FILE);
        let e = write_journal(&path, &[json!({"op_code": 0})]).unwrap_err();
        assert!(format!("{e:#}").contains("optuna.journal.partial"), "{e:#}");
        assert!(!path.exists() && !crate::dataset::sink::partial_path(&path).exists());
    }
}
