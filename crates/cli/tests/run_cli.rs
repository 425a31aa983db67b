//! `sweep run` and `sweep plan` as a user runs them: the dataset written, its agreement with
//! `sweep simulate`, determinism, shards, resume after a kill, and clear errors.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use arrow::array::{Array, Float64Array, StringArray, UInt32Array, UInt64Array};
use common::{
    assert_clear_error, ok, parquet_parts, read_json, read_table, s, stderr, sweep, sweep_command,
    sweep_out, u64_column, unit, write, SMALL,
};
use drivesweep_model::MEASURE_NAMES;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// Every row of a dataset folder, keyed by point_id: (column name → value as a string of
/// bits, so comparisons are bitwise).
type Rows = BTreeMap<u64, Vec<(String, String)>>;

fn read_dataset(dir: &Path) -> (Rows, Vec<arrow::datatypes::FieldRef>) {
    let mut rows = Rows::new();
    let mut fields = Vec::new();
    let parts = parquet_parts(dir);
    for p in parts {
        let batch = read_table(&p);
        fields = batch.schema().fields().iter().cloned().collect();
        assert_eq!(batch.schema_ref().field(0).name(), "point_id");
        let ids = u64_column(&batch, "point_id");
        for r in 0..batch.num_rows() {
            let mut row = Vec::new();
            for (c, f) in batch.schema().fields().iter().enumerate() {
                let col = batch.column(c);
                let v = if let Some(a) = col.as_any().downcast_ref::<Float64Array>() {
                    if a.is_null(r) {
                        "null".to_string()
                    } else {
                        format!("{:016x}", a.value(r).to_bits())
                    }
                } else if let Some(a) = col.as_any().downcast_ref::<StringArray>() {
                    a.value(r).to_string()
                } else if let Some(a) = col.as_any().downcast_ref::<UInt64Array>() {
                    if a.is_null(r) {
                        "null".to_string()
                    } else {
                        a.value(r).to_string()
                    }
                } else if let Some(a) = col.as_any().downcast_ref::<UInt32Array>() {
                    if a.is_null(r) {
                        "null".to_string()
                    } else {
                        a.value(r).to_string()
                    }
                } else if matches!(
                    f.data_type(),
                    arrow::datatypes::DataType::List(_) | arrow::datatypes::DataType::Boolean
                ) {
                    if col.is_null(r) {
                        "null".to_string()
                    } else {
                        arrow::util::display::array_value_to_string(col.as_ref(), r).unwrap()
                    }
                } else {
                    panic!("unexpected column type {:?}", f.data_type())
                };
                row.push((f.name().clone(), v));
            }
            assert!(
                rows.insert(ids.value(r), row).is_none(),
                "duplicate point_id"
            );
        }
    }
    (rows, fields)
}

fn f64_of(row: &[(String, String)], name: &str) -> f64 {
    let v = &row.iter().find(|(n, _)| n == name).unwrap().1;
    f64::from_bits(u64::from_str_radix(v, 16).unwrap())
}

/// A column's value as written by [`read_dataset`] (`null`, a uint64 or uint32, a status, or
/// float bits).
fn raw_of<'a>(row: &'a [(String, String)], name: &str) -> &'a str {
    &row.iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .1
}

fn u64_of(row: &[(String, String)], name: &str) -> u64 {
    raw_of(row, name).parse().unwrap()
}

/// The columns after the measures, with their Arrow types and units.
const INFO_COLUMNS: [(&str, arrow::datatypes::DataType, &str); 5] = [
    ("steady_error", arrow::datatypes::DataType::Float64, "-"),
    ("settle_periods", arrow::datatypes::DataType::UInt64, "-"),
    ("period_multiple", arrow::datatypes::DataType::UInt32, "-"),
    ("dt_used_s", arrow::datatypes::DataType::Float64, "s"),
    ("set_steps", arrow::datatypes::DataType::UInt64, "-"),
];

#[test]
fn the_issue_example_writes_a_dataset_that_agrees_with_simulate() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    let (rows, fields) = read_dataset(&out);
    assert_eq!(rows.len(), 6);
    assert_eq!(
        rows.keys().copied().collect::<Vec<_>>(),
        (0..6).collect::<Vec<_>>()
    );
    let names: Vec<&str> = fields.iter().map(|f| f.name().as_str()).collect();
    let mut want = vec!["point_id", "flywheel_inertia_kgm2", "backlash_mm"];
    want.extend(MEASURE_NAMES);
    // the default orders (docs/model.md §10c), then the joint-angle rule (§11)
    let order_cols: Vec<String> = drivesweep_model::OrderList::default()
        .columns()
        .into_iter()
        .map(|c| c.0)
        .collect();
    want.extend(order_cols.iter().map(String::as_str));
    want.extend(drivesweep_model::joints::JOINT_MEASURE_NAMES);
    want.extend(INFO_COLUMNS.iter().map(|c| c.0));
    want.extend([
        "floquet_max_abs",
        "floquet_kind",
        "poincare_dtheta_p_rad_s",
        "status",
        "branch",
        "path",
        "jump",
    ]);
    assert_eq!(names, want);
    // an order column names its signal, its order and the order's value in its metadata
    let mesh = fields
        .iter()
        .find(|f| f.name() == "mesh_force_omesh_n")
        .unwrap();
    let meta = |k: &str| mesh.metadata().get(k).map(String::as_str);
    assert_eq!(meta("unit"), Some("N"));
    assert_eq!(meta("signal"), Some("mesh_force"));
    assert_eq!(meta("order"), Some("mesh"));
    assert_eq!(meta("order_value"), Some("10"));
    // How each answer was reached: types and units in the field metadata.
    for (name, data_type, u) in INFO_COLUMNS {
        let f = fields.iter().find(|f| f.name() == name).unwrap();
        assert_eq!(f.data_type(), &data_type, "{name}");
        assert_eq!(unit(f), Some(u), "{name}");
    }
    for row in rows.values() {
        assert_eq!(raw_of(row, "status"), "ok");
        assert!(f64_of(row, "steady_error") <= 1e-6);
        // smooth points: an ordinary orbit of one period
        assert_eq!(u64_of(row, "period_multiple"), 1);
        let periods = u64_of(row, "settle_periods");
        // 1500 rpm: 4000 steps per period, settling and a one-period window
        assert_eq!(u64_of(row, "set_steps"), (periods + 1) * 4000);
        assert_eq!(f64_of(row, "dt_used_s"), 1e-5);
    }
    // Units on every float column.
    for f in &fields {
        if f.data_type() == &arrow::datatypes::DataType::Float64 {
            assert!(unit(f).is_some(), "{} has no unit", f.name());
        }
    }
    assert_eq!(unit(&fields[1]), Some("kg·m²"));
    assert_eq!(unit(&fields[2]), Some("mm"));
    // Companion files.
    assert!(out.join("sweep.yaml").exists());
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["points"], 6);
    assert_eq!(summary["ok"], 6);
    assert_eq!(summary["mode"], "periodic_steady_state");
    assert_eq!(
        summary["status_counts"],
        serde_json::json!({"ok": 6, "unstable": 0, "not_settled": 0, "quasi_periodic": 0, "chaotic": 0,
            "transient": 0, "implausible": 0, "diverged": 0, "invalid": 0})
    );
    // the cost from the points' own set_steps
    let steps: Vec<u64> = rows.values().map(|r| u64_of(r, "set_steps")).collect();
    let total: u64 = steps.iter().sum();
    assert_eq!(summary["set_steps"], total);
    assert_eq!(
        summary["max_set_steps_per_point"],
        *steps.iter().max().unwrap()
    );
    let mean = summary["mean_set_steps_per_point"].as_f64().unwrap();
    assert!((mean - total as f64 / 6.0).abs() < 1e-9, "{mean}");
    assert_eq!(summary["steps_per_point"].as_f64().unwrap(), mean);
    let rate = summary["set_steps_per_s"].as_f64().unwrap();
    let wall = summary["wall_time_s"].as_f64().unwrap();
    assert!(
        (rate * wall - total as f64).abs() <= 1e-6 * total as f64,
        "{rate} × {wall}"
    );
    // Point 5 = (0.3, 0.2): the batch row equals the scalar reference within 1e-9.
    let row = &rows[&5];
    assert_eq!(f64_of(row, "flywheel_inertia_kgm2"), 0.3);
    assert_eq!(f64_of(row, "backlash_mm"), 0.2);
    let o = sweep(&[
        "simulate",
        "--json",
        "--set",
        "torque_nm=50",
        "--set",
        "speed_rpm=1500",
        "--set",
        "flywheel_inertia_kgm2=0.3",
        "--set",
        "backlash_mm=0.2",
        // the sweep's setting: no stability verdict (simulate takes one by default)
        "--set",
        "floquet=false",
    ]);
    ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["set_steps"], u64_of(row, "set_steps"));
    assert_eq!(j["settle_periods"], u64_of(row, "settle_periods"));
    assert_eq!(j["period_multiple"], u64_of(row, "period_multiple"));
    for m in MEASURE_NAMES {
        let (a, b) = (f64_of(row, m), j[m].as_f64().unwrap());
        let scale = a.abs().max(b.abs());
        assert!(
            (a - b).abs() <= 1e-9 * scale || scale < 1e-300,
            "{m}: sweep {a} vs simulate {b}"
        );
    }
    // File metadata: the resolved configuration, the engine version, the seed.
    let f = std::fs::File::open(out.join("points/part-00000-of-00001.parquet")).unwrap();
    let b = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let kv: BTreeMap<String, String> = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
        .collect();
    assert_eq!(kv["drivesweep.seed"], "7");
    assert_eq!(kv["drivesweep.engine_version"], env!("CARGO_PKG_VERSION"));
    assert!(kv["drivesweep.config"].contains("full_factorial"));
}

/// A Monte Carlo sweep of 40 points in parts of 7, on the periodic steady state.
fn mc(extra: &str) -> String {
    format!(
        "name: mc
seed: 11
simulation: {{dt_s: 1.0e-5}}
output: {{part_points: 7}}
design:
  monte_carlo:
    samples: 40
    variables:
      flywheel_inertia_kgm2: {{uniform: {{min: 0.1, max: 0.3}}}}
      mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.02, min: 0.03, max: 0.17}}}}
      speed_rpm: {{triangular: {{min: 500, mode: 1500, max: 4000}}}}
{extra}"
    )
}

#[test]
fn same_file_same_numbers_whatever_threads_and_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(""));
    let run = |out: &Path, extra: &[&str]| {
        let mut a = vec!["run", s(&cfg), "--out", s(out), "--quiet"];
        a.extend(extra);
        ok(&sweep(&a));
    };
    let one = tmp.path().join("one");
    run(&one, &["--threads", "1"]);
    let two = tmp.path().join("two");
    run(&two, &["--threads", "2"]);
    let (a, _) = read_dataset(&one);
    let (b, _) = read_dataset(&two);
    assert_eq!(a.len(), 40);
    assert_eq!(a, b, "1 thread and 2 threads differ");
    // Three shards into one folder: the union equals the unsharded run row for row, in the
    // same part files.
    let sharded = tmp.path().join("sharded");
    for i in 0..3 {
        // `_SUCCESS` appears with the last part, not before
        assert!(
            !sharded.join("points/_SUCCESS").exists(),
            "before shard {i}"
        );
        run(&sharded, &["--shard", &format!("{i}/3"), "--resume"]);
    }
    let success = sharded.join("points/_SUCCESS");
    assert_eq!(std::fs::read(&success).unwrap(), b"", "_SUCCESS is empty");
    let (c, _) = read_dataset(&sharded);
    assert_eq!(a, c, "shards differ from the unsharded run");
    for k in 0..6 {
        let name = format!("part-{k:05}-of-00006.parquet");
        assert!(sharded.join("points").join(&name).exists(), "{name}");
    }
    for i in 0..3 {
        assert!(sharded
            .join(format!("summary-shard-{i:05}-of-00003.json"))
            .exists());
    }
    // A different seed gives different points.
    let cfg2 = write(
        tmp.path(),
        "mc2.yaml",
        &mc("").replace("seed: 11", "seed: 12"),
    );
    let other = tmp.path().join("other");
    ok(&sweep_out("run", &cfg2, &other, &["--quiet"]));
    let (d, _) = read_dataset(&other);
    assert_ne!(a[&0], d[&0]);
}

#[test]
fn killed_run_resumes_to_the_uninterrupted_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    // Longer points so the kill lands mid-run: 120 points × 20,000 steps (the fixed mode, so
    // that every point costs the same), parts of 7.
    let text = mc("")
        .replace(
            "{dt_s: 1.0e-5}",
            "{dt_s: 1.0e-5, periodic_steady_state: false, settle_s: 0.15, window_s: 0.05}",
        )
        .replace("samples: 40", "samples: 120");
    let cfg = write(tmp.path(), "mc.yaml", &text);
    let whole = tmp.path().join("whole");
    ok(&sweep_out(
        "run",
        &cfg,
        &whole,
        &["--quiet", "--threads", "1"],
    ));
    let killed = tmp.path().join("killed");
    let mut child = sweep_command(&[
        "run",
        s(&cfg),
        "--out",
        s(&killed),
        "--quiet",
        "--threads",
        "1",
    ])
    .spawn()
    .unwrap();
    // Wait for the first complete part, then SIGKILL.
    let first = killed.join("points/part-00000-of-00018.parquet");
    let t0 = Instant::now();
    while !first.exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    let in_points: Vec<_> = std::fs::read_dir(killed.join("points"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    // the points folder only ever holds whole parts: the one being written lay beside it
    let complete: Vec<_> = in_points
        .iter()
        .filter(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        .collect();
    assert_eq!(complete.len(), in_points.len(), "{in_points:?}");
    assert!(!killed.join("points/_SUCCESS").exists());
    eprintln!("killed ({status:?}) with {} complete parts", complete.len());
    assert!(!complete.is_empty());
    assert!(
        complete.len() < 18,
        "the run finished before the kill; the test needs longer points"
    );
    // Without --resume the folder is refused.
    assert_clear_error(
        &sweep_out("run", &cfg, &killed, &["--quiet"]),
        &["already exists", "--resume", "--overwrite"],
    );
    ok(&sweep_out("run", &cfg, &killed, &["--quiet", "--resume"]));
    let (a, _) = read_dataset(&whole);
    let (b, _) = read_dataset(&killed);
    assert_eq!(a, b);
    // The resumed run's summary counts the kept parts' rows and steps as well.
    let (s1, s2) = (
        read_json(&whole.join("summary.json")),
        read_json(&killed.join("summary.json")),
    );
    assert_eq!(s1["status_counts"], s2["status_counts"]);
    for s in [&s1, &s2] {
        assert_eq!(s["mode"], "fixed");
        assert_eq!(s["mean_set_steps_per_point"], 20_000.0);
        assert_eq!(s["max_set_steps_per_point"], 20_000);
        assert_eq!(s["steps_per_point"], 20_000);
    }
    assert!(s2["parts_kept"].as_u64().unwrap() >= 1);
    assert!(s2["set_steps"].as_u64().unwrap() < s1["set_steps"].as_u64().unwrap());
    // No partial file is left once the run completes.
    assert!(std::fs::read_dir(&killed).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".partial")));
    // --overwrite starts afresh.
    ok(&sweep_out(
        "run",
        &cfg,
        &killed,
        &["--quiet", "--overwrite"],
    ));
    assert_eq!(read_dataset(&killed).0, a);
}

#[test]
fn an_implausible_point_is_a_row_with_its_measures_and_the_sweep_goes_on() {
    // The model's ranges now refuse the inputs that used to diverge (a torque ripple of
    // 1e300 N·m); the largest ripple allowed, 1e6 N·m, drives the mesh far past its own
    // deflection scale: a finite answer the model does not describe. (A diverged row, with
    // null measures, is covered on the batch path by the model's own tests.)
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "imp.yaml",
        "name: imp
simulation: {dt_s: 1.0e-5}
design:
  full_factorial:
    fluct_torque_nm: {values: [0.0, 1.0e6, 10.0]}
",
    );
    let out = tmp.path().join("out");
    let o = sweep_out("run", &cfg, &out, &[]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("1 of 3 points reached responses beyond the model's physical scales")
            && err.contains("1 implausible"),
        "{err}"
    );
    let (rows, _) = read_dataset(&out);
    let status = |i: u64| status_of(&rows[&i]);
    assert_eq!(status(0), "ok");
    assert_eq!(status(1), "implausible");
    assert_eq!(status(2), "ok");
    for m in MEASURE_NAMES {
        assert!(f64_of(&rows[&1], m).is_finite(), "{m}");
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["implausible"], 1);
    assert_eq!(summary["status_counts"]["implausible"], 1);
    assert_eq!(summary["status_counts"]["ok"], 2);
}

#[test]
fn bad_files_are_clear_errors_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let cases: [(&str, String, &[&str]); 5] = [
        (
            "unknown key",
            SMALL.replace("seed: 7", "sede: 7"),
            &["sede", "`seed`", "line 2"],
        ),
        (
            "unknown variable",
            SMALL.replace("backlash_mm: {values", "backlash: {values"),
            &["backlash_mm", "line 8"],
        ),
        (
            "out of range",
            SMALL.replace("{values: [0.1, 0.2]}", "{values: [-0.1, 0.2]}"),
            &["backlash_mm", "-0.1"],
        ),
        (
            "unstable dt",
            SMALL.replace("dt_s: 1.0e-5", "dt_s: 1.0e-3"),
            &["dt_s", "bound"],
        ),
        (
            "too large",
            format!("{SMALL}limits: {{max_points: 5}}\n"),
            &["6 points", "--force"],
        ),
    ];
    for (what, text, needles) in cases {
        let cfg = write(tmp.path(), "bad.yaml", &text);
        let o = sweep_out("run", &cfg, &out, &[]);
        assert_clear_error(&o, needles);
        assert!(!out.exists(), "{what}: output written");
        if what != "too large" {
            assert_clear_error(&sweep(&["plan", s(&cfg)]), needles);
        }
    }
}

#[test]
fn plan_prints_size_variables_estimate_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let out = tmp.path().join("out");
    let text = ok(&sweep(&["plan", s(&cfg), "--out", s(&out)]));
    assert!(text.contains("points: 6"), "{text}");
    assert!(text.contains("flywheel_inertia_kgm2") && text.contains("backlash_mm"));
    assert!(text.contains("estimated run time"), "{text}");
    assert!(!out.exists());
}

#[test]
fn a_run_that_replaces_or_extends_a_dataset_removes_its_figures_and_report() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "small.yaml", SMALL);
    let out = tmp.path().join("out");
    let o = s(&out);
    ok(&sweep(&["run", s(&file), "--out", o, "--quiet"]));
    // a file of the user's in figures/ stays, and so does the folder
    let derived = |name: &str| out.join(name).exists();
    for args in [
        vec!["--overwrite"],
        // --resume of a complete run redoes nothing, but what it keeps is a dataset that
        // may be extended, so the figures go as well
        vec!["--resume"],
    ] {
        ok(&sweep(&["report", o]));
        std::fs::write(out.join("sensitivity.parquet"), b"stale").unwrap();
        std::fs::write(out.join("figures/notes.txt"), b"mine").unwrap();
        assert!(derived("report.html") && derived("figures/scatter-matrix.png"));
        let mut run = vec!["run", s(&file), "--out", o, "--quiet"];
        run.extend(&args);
        ok(&sweep(&run));
        for gone in [
            "report.html",
            "sensitivity.parquet",
            "figures/scatter-matrix.png",
            "figures/scatter-matrix.svg",
            "figures/main-effects-reducer_torsion_deg.png",
        ] {
            assert!(!derived(gone), "{args:?}: {gone} left behind");
        }
        assert!(
            derived("figures/notes.txt"),
            "{args:?}: a user's file was removed"
        );
        assert!(derived("points/part-00000-of-00001.parquet"));
    }
    // a refused run touches nothing
    ok(&sweep(&["report", o]));
    let o2 = sweep(&["run", s(&file), "--out", o, "--quiet"]);
    assert_clear_error(&o2, &["--overwrite"]);
    assert!(derived("report.html") && derived("figures/scatter-matrix.png"));
}

fn status_of(row: &[(String, String)]) -> &str {
    raw_of(row, "status")
}

#[test]
fn points_without_time_to_settle_are_not_settled_rows_with_their_measures() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "ns.yaml",
        // from the initial condition: started at their harmonic-balance orbits (the default)
        // even these lightly damped points settle in one period
        "name: ns
simulation: {max_settle_periods: 2, harmonic_start: 0}
design:
  full_factorial:
    shaft_damping_ratio: {values: [0.001, 0.002]}
    backlash_mm: {values: [0.1, 0.2]}
",
    );
    let out = tmp.path().join("out");
    let o = sweep_out("run", &cfg, &out, &[]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("warning: 4 of 4 points did not settle") && err.contains("not_settled"),
        "{err}"
    );
    assert!(err.contains("4 not settled"), "{err}");
    let (rows, _) = read_dataset(&out);
    assert_eq!(rows.len(), 4);
    for row in rows.values() {
        assert_eq!(status_of(row), "not_settled");
        for m in MEASURE_NAMES {
            assert_ne!(raw_of(row, m), "null", "{m}");
            assert!(f64_of(row, m).is_finite(), "{m}");
        }
        // steady_tol is the default 1e-6
        assert!(f64_of(row, "steady_error") > 1e-6);
        assert_eq!(u64_of(row, "settle_periods"), 2);
        // no orbit reached
        assert_eq!(raw_of(row, "period_multiple"), "null");
        assert_eq!(u64_of(row, "set_steps"), 3 * 4000);
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["not_settled"], 4);
    assert_eq!(
        summary["status_counts"],
        serde_json::json!({"ok": 0, "unstable": 0, "not_settled": 4, "quasi_periodic": 0, "chaotic": 0,
            "transient": 0, "implausible": 0, "diverged": 0, "invalid": 0})
    );
    assert_eq!(summary["mean_set_steps_per_point"], 12_000.0);
    assert_eq!(summary["max_set_steps_per_point"], 12_000);
}

#[test]
fn not_settled_rows_stay_out_of_figures_report_and_best_designs() {
    // three settling periods and steady_tol 1e-4, from the initial condition (the default
    // start settles all six in one period): a lightly damped shaft does not settle in that
    // time, a well-damped one does
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "mix.yaml",
        "name: mix
simulation: {max_settle_periods: 3, steady_tol: 1.0e-4, harmonic_start: 0}
design:
  full_factorial:
    shaft_damping_ratio: {values: [0.001, 0.05, 0.1]}
    backlash_mm: {values: [0.1, 0.2]}
",
    );
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    let (rows, _) = read_dataset(&out);
    let unsettled: Vec<u64> = rows
        .iter()
        .filter(|(_, r)| status_of(r) == "not_settled")
        .map(|(id, _)| *id)
        .collect();
    let settled = rows.values().filter(|r| status_of(r) == "ok").count() as u64;
    assert!(
        !unsettled.is_empty() && settled > 0,
        "the test needs both kinds: {} not settled, {settled} ok",
        unsettled.len()
    );
    for id in &unsettled {
        assert!(f64_of(&rows[id], "steady_error") > 1e-4);
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["not_settled"], unsettled.len());
    assert_eq!(summary["ok"], settled);
    // the figures' aggregation takes the measures of ok rows only
    let mi = drivesweep_sweep::check_measure("reducer_torsion_deg").unwrap();
    let agg = drivesweep_sweep::aggregate_sweep(&out, 100, mi).unwrap();
    assert_eq!((agg.rows, agg.analysed), (6, settled));
    assert_eq!(agg.not_settled, unsettled.len() as u64);
    for s in &agg.sample {
        let is_unsettled = unsettled.contains(&s.point_id);
        assert_eq!(
            s.measures[mi].is_nan(),
            is_unsettled,
            "point {}",
            s.point_id
        );
    }
    let o = sweep(&["plot", s(&out)]);
    ok(&o);
    assert!(stderr(&o).contains("not_settled"), "{}", stderr(&o));
    ok(&sweep(&["report", s(&out)]));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains(&format!("{} of 6 points did not settle", unsettled.len())),
        "report does not mention the not-settled points"
    );
    // the best-designs table lists the ok points only
    for id in &unsettled {
        assert!(
            !html.contains(&format!("<tr><td>{id}</td>")),
            "point {id} is in the table"
        );
    }
}

#[test]
fn the_fixed_mode_is_transient_without_steady_state_columns_and_at_a_fixed_cost() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "fixed.yaml",
        "name: fixed
simulation: {dt_s: 1.0e-5, periodic_steady_state: false, settle_s: 0.01, window_s: 0.01}
design:
  full_factorial:
    backlash_mm: {values: [0.1, 0.2]}
    fluct_order: {values: [0.3, 2.0]}
",
    );
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    let (rows, _) = read_dataset(&out);
    assert_eq!(rows.len(), 4);
    for row in rows.values() {
        // a time history of fixed length, not a steady state: `transient`, never `ok`
        assert_eq!(status_of(row), "transient");
        // not applicable (null), where an infinite estimate would be +inf
        assert_eq!(raw_of(row, "steady_error"), "null");
        assert_eq!(raw_of(row, "settle_periods"), "null");
        assert_eq!(raw_of(row, "period_multiple"), "null");
        assert_eq!(f64_of(row, "dt_used_s"), 1e-5);
        // (settle_s + window_s)/dt_s
        assert_eq!(u64_of(row, "set_steps"), 2000);
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["mode"], "fixed");
    assert_eq!(
        (&summary["ok"], &summary["transient"]),
        (&serde_json::json!(0), &serde_json::json!(4))
    );
    assert_eq!(summary["status_counts"]["transient"], 4);
    // and the analyses read its transient rows as a periodic study's ok ones
    let mi = drivesweep_sweep::check_measure("reducer_torsion_deg").unwrap();
    let agg = drivesweep_sweep::aggregate_sweep(&out, 100, mi).unwrap();
    assert_eq!((agg.rows, agg.analysed, agg.unsettled()), (4, 4, 0));
    assert!(agg.sample.iter().all(|s| s.measures[mi].is_finite()));
    assert_eq!(summary["steps_per_point"], 2000);
    assert_eq!(summary["mean_set_steps_per_point"], 2000.0);
    assert_eq!(summary["set_steps"], 8000);
    let yaml = std::fs::read_to_string(out.join("sweep.yaml")).unwrap();
    assert!(yaml.contains("periodic_steady_state: false"), "{yaml}");
    // `sweep plan` describes the fixed mode as before
    let text = ok(&sweep(&["plan", s(&cfg)]));
    assert!(
        text.contains("settle_s = 0.01 s, window_s = 0.01 s (2000 RK4 steps per point)"),
        "{text}"
    );
}

#[test]
fn plan_in_the_periodic_mode_describes_periods_and_an_estimate() {
    let tmp = tempfile::tempdir().unwrap();
    // settle_s and window_s given: not used, and said so
    let cfg = write(
        tmp.path(),
        "small.yaml",
        &SMALL.replace(
            "{dt_s: 1.0e-5}",
            "{dt_s: 1.0e-5, settle_s: 0.02, window_s: 0.01}",
        ),
    );
    let text = ok(&sweep(&["plan", s(&cfg)]));
    for needle in [
        "periodic steady state (T_p = 0.04 s at the base speed 1500 rpm",
        "4000 steps per period",
        "RK4 steps per point on average",
        "an estimate",
        "settle_s and window_s not used in the periodic mode",
        "estimated run time",
    ] {
        assert!(text.contains(needle), "`{needle}` missing: {text}");
    }
    assert!(!text.contains("settle_s = "), "{text}");
}

#[test]
fn bad_periodic_settings_in_a_sweep_file_are_clear_errors_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let with_sim = |sim: &str| SMALL.replace("{dt_s: 1.0e-5}", sim);
    let with_base = |base: &str| {
        SMALL.replace(
            "base: {torque_nm: 50, speed_rpm: 1500}",
            &format!("base: {{torque_nm: 50, speed_rpm: 1500, {base}}}"),
        )
    };
    let cases: Vec<(String, &[&str])> = vec![
        (with_sim("{steady_tol: 0}"), &["simulation.steady_tol", "(0, 1)"]),
        (with_sim("{steady_tol: 1.0}"), &["simulation.steady_tol", "(0, 1)"]),
        (with_sim("{window_periods: 0}"), &["simulation.window_periods", "whole number [1, "]),
        (
            with_sim("{max_settle_periods: 0}"),
            &["simulation.max_settle_periods", "whole number [1, "],
        ),
        (
            with_sim("{periodic_steady_state: 2}"),
            &["simulation.periodic_steady_state", "false/true"],
        ),
        (with_base("steady_tol: 0"), &["steady_tol", "(0, 1)", "line 3"]),
        (with_base("window_periods: 0"), &["window_periods", "whole number [1, ", "line 3"]),
        (
            with_base("max_settle_periods: 0"),
            &["max_settle_periods", "whole number [1, ", "line 3"],
        ),
        (
            with_base("fluct_order: 0.3"),
            &["base parameter set", "fluct_order", "common period", "periodic_steady_state: false"],
        ),
        (
            SMALL.replace("backlash_mm: {values: [0.1, 0.2]}", "fluct_order: {values: [2.0, 0.3]}"),
            &["fluct_order", "0.3", "common period"],
        ),
        (
            SMALL.replace(
                "  full_factorial:\n    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}\n    backlash_mm: {values: [0.1, 0.2]}\n",
                "  latin_hypercube:\n    samples: 10\n    variables:\n      fluct_order: {min: 1.0, max: 3.0}\n",
            ),
            &["fluct_order", "full_factorial", "periodic_steady_state: false"],
        ),
        (
            SMALL.replace("backlash_mm: {values: [0.1, 0.2]}", "steady_tol: {values: [1.0e-6, 1.0e-4]}"),
            &["design variable `steady_tol`", "simulation"],
        ),
    ];
    for (text, needles) in cases {
        let cfg = write(tmp.path(), "bad.yaml", &text);
        let o = sweep_out("run", &cfg, &out, &[]);
        assert_clear_error(&o, needles);
        assert!(!out.exists(), "output written for:\n{text}");
        assert_clear_error(&sweep(&["plan", s(&cfg)]), needles);
    }
}

/// A dataset folder of the flat layout (drivesweep 0.1: the parts beside `sweep.yaml`) is
/// refused by every command that reads or extends it, with the commands that convert it;
/// after them the folder is whole again.
#[test]
fn a_flat_layout_folder_is_refused_with_how_to_convert_it() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "mc.yaml", &mc(""));
    let out = tmp.path().join("flat");
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    let (before, _) = read_dataset(&out);
    // the 0.1 layout: the parts moved up beside sweep.yaml
    let parts: Vec<PathBuf> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    for p in &parts {
        let name = p.file_name().unwrap();
        if name != "_SUCCESS" {
            std::fs::rename(p, out.join(name)).unwrap();
        }
    }
    std::fs::remove_dir_all(out.join("points")).unwrap();
    let o = s(&out);
    let convert = ["flat layout", "mkdir", "points", "mv", "part-*.parquet"];
    for args in [
        vec!["plot", o],
        vec!["report", o],
        vec!["sensitivity", o],
        vec!["campbell", "--with", o, "--out", s(&tmp.path().join("c"))],
        vec!["run", s(&file), "--out", o, "--resume", "--quiet"],
    ] {
        assert_clear_error(&sweep(&args), &convert);
    }
    // nothing was written or moved by the refused commands
    assert!(!out.join("points").exists() && !out.join("figures").exists());
    // `--overwrite` replaces a flat folder as it replaces any: no flat part is left behind
    let copy = tmp.path().join("flat-copy");
    std::fs::create_dir(&copy).unwrap();
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
        }
    }
    ok(&sweep_out("run", &file, &copy, &["--overwrite", "--quiet"]));
    assert_eq!(read_dataset(&copy).0, before);
    assert!(std::fs::read_dir(&copy).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".parquet")));
    // the conversion the message gives, done by hand
    std::fs::create_dir(out.join("points")).unwrap();
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        let n = p.file_name().unwrap().to_string_lossy().into_owned();
        if n.starts_with("part-") && n.ends_with(".parquet") {
            std::fs::rename(&p, out.join("points").join(&n)).unwrap();
        }
    }
    let (after, _) = read_dataset(&out);
    assert_eq!(before, after);
    ok(&sweep(&[
        "run",
        s(&file),
        "--out",
        o,
        "--resume",
        "--quiet",
    ]));
    ok(&sweep(&["plot", o]));
}
