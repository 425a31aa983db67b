//! The `sweep` program as a user runs it: output shapes, files written, and clear errors.

use std::fs::File;
use std::process::{Command, Output};

use drivesweep_model::MEASURE_NAMES;
use parquet::file::reader::{FileReader, SerializedFileReader};

fn sweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sweep"))
        .args(args)
        .output()
        .expect("run sweep")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failed run: exit code 2, a message containing every `needle`, and no panic.
fn assert_clear_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected exit code 2, stderr: {err}"
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

/// The fixed mode with a short settling and window: 3000 steps.
const FIXED: [&str; 6] = [
    "--set",
    "periodic_steady_state=false",
    "--set",
    "settle_s=0.02",
    "--set",
    "window_s=0.01",
];

/// The keys after the measures that say how the answer was reached.
const INFO_KEYS: [&str; 4] = ["steady_error", "settle_periods", "dt_used_s", "set_steps"];

fn simulate_json(args: &[&str]) -> serde_json::Map<String, serde_json::Value> {
    let mut all = vec!["simulate", "--json"];
    all.extend(args);
    let o = sweep(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    v.as_object().unwrap().clone()
}

#[test]
fn simulate_json_has_the_section_10_keys_and_how_they_were_reached() {
    // the periodic steady state (the default)
    let obj = simulate_json(&[]);
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut expected: Vec<&str> = MEASURE_NAMES.to_vec();
    expected.extend(INFO_KEYS);
    expected.push("status");
    keys.sort();
    expected.sort();
    assert_eq!(keys, expected);
    assert_eq!(obj["status"], "ok");
    for name in MEASURE_NAMES {
        assert!(obj[name].is_f64(), "{name}");
    }
    let error = obj["steady_error"].as_f64().unwrap();
    assert!((0.0..=1e-6).contains(&error), "{error}");
    let periods = obj["settle_periods"].as_u64().unwrap();
    assert!((1..=50).contains(&periods), "{periods}");
    assert_eq!(obj["dt_used_s"].as_f64().unwrap(), 1e-5);
    // 1500 rpm: T_p = 0.04 s, 4000 steps per period; the window is one more period
    assert_eq!(obj["set_steps"].as_u64().unwrap(), (periods + 1) * 4000);

    // the fixed mode: no steady-state error or periods, (settle_s + window_s)/dt_s steps
    let obj = simulate_json(&FIXED);
    assert_eq!(obj["status"], "ok");
    assert!(obj["steady_error"].is_null() && obj["settle_periods"].is_null());
    assert_eq!(obj["dt_used_s"].as_f64().unwrap(), 1e-5);
    assert_eq!(obj["set_steps"].as_u64().unwrap(), 3000);

    // a point that has no time to settle: its measures, an honest error, `not_settled`
    let obj = simulate_json(&["--set", "max_settle_periods=2"]);
    assert_eq!(obj["status"], "not_settled");
    for name in MEASURE_NAMES {
        assert!(obj[name].is_f64(), "{name}");
    }
    assert!(obj["steady_error"].as_f64().unwrap() > 1e-6);
    assert_eq!(obj["settle_periods"], 2);
    // after one period no estimate exists: +inf, written as null (JSON has no infinity)
    let obj = simulate_json(&["--set", "max_settle_periods=1"]);
    assert_eq!(obj["status"], "not_settled");
    assert!(obj["steady_error"].is_null());
}

#[test]
fn simulate_text_describes_the_mode_and_the_cost() {
    let o = sweep(&["simulate"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("periodic steady state (T_p = 0.04 s, dt 1e-5 s, 4000 steps per period)"),
        "{text}"
    );
    for key in INFO_KEYS.iter().chain(&["status"]) {
        assert!(text.contains(key), "{key} missing: {text}");
    }
    let mut args = vec!["simulate"];
    args.extend(FIXED);
    let o = sweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("settle 0.02 s, window 0.01 s (3000 steps)"),
        "{text}"
    );
    assert!(
        text.contains("set_steps") && !text.contains("steady_error"),
        "{text}"
    );
    let o = sweep(&["simulate", "--set", "max_settle_periods=2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("not_settled") && text.contains("warning"),
        "{text}"
    );
}

/// The `time_s` column of a time series.
fn times(path: &std::path::Path) -> Vec<f64> {
    use arrow::array::Float64Array;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
        File::open(path).unwrap(),
    )
    .unwrap()
    .build()
    .unwrap();
    let mut t = Vec::new();
    for b in reader {
        let b = b.unwrap();
        let c = b
            .column_by_name("time_s")
            .unwrap()
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .clone();
        t.extend(c.values().iter().copied());
    }
    t
}

#[test]
fn simulate_out_in_the_periodic_mode_writes_the_window_only() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case");
    let o = sweep(&["simulate", "--out", out.to_str().unwrap(), "--every", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_reader(File::open(out.join("measures.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "ok");
    for key in INFO_KEYS {
        assert!(m.get(key).is_some(), "measures.json lacks {key}");
    }
    // one period of 4000 steps, every 5th kept, from t = 0
    let t = times(&out.join("timeseries.parquet"));
    assert_eq!(t.len(), 800);
    assert_eq!(t[0], 0.0);
    assert!((t[799] - 0.04 + 5e-5).abs() < 1e-12, "{}", t[799]);
}

#[test]
fn simulate_out_writes_measures_and_timeseries_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case");
    let mut args = vec!["simulate", "--out", out.to_str().unwrap(), "--every", "5"];
    args.extend(FIXED);
    let o = sweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_reader(File::open(out.join("measures.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "ok");
    let reader =
        SerializedFileReader::new(File::open(out.join("timeseries.parquet")).unwrap()).unwrap();
    let meta = reader.metadata();
    // (0.02 + 0.01 s)/1e-5 = 3000 steps, every 5th kept.
    assert_eq!(meta.file_metadata().num_rows(), 600);
    let schema = meta.file_metadata().schema_descr();
    let names: Vec<String> = (0..schema.num_columns())
        .map(|i| schema.column(i).name().to_string())
        .collect();
    assert_eq!(names.len(), 1 + 31 + 4);
    for n in [
        "time_s",
        "theta_p_rad",
        "eta_rad",
        "support_accel_y_ms2",
        "mesh_disp_m",
        "mesh_force_n",
    ] {
        assert!(names.iter().any(|c| c == n), "{n} missing: {names:?}");
    }
    assert!(!out.join("timeseries.parquet.partial").exists());
    // the Arrow schema stored in the file carries a unit on every field
    let kv = meta.file_metadata().key_value_metadata().unwrap();
    assert!(kv.iter().any(|e| e.key == "drivesweep.version"));
    let arrow_schema = parquet::arrow::parquet_to_arrow_schema(schema, Some(kv)).unwrap();
    for f in arrow_schema.fields() {
        assert!(
            f.metadata().contains_key("unit"),
            "{} has no unit",
            f.name()
        );
    }
}

#[test]
fn unknown_set_name_suggests_the_closest() {
    let o = sweep(&["simulate", "--set", "flywheel_inertia=0.25"]);
    assert_clear_error(&o, &["flywheel_inertia", "flywheel_inertia_kgm2"]);
}

#[test]
fn value_out_of_range_names_the_parameter_and_range() {
    let o = sweep(&["simulate", "--set", "alpha1_deg=35"]);
    assert_clear_error(&o, &["alpha1_deg", "[0, 30)"]);
    let o = sweep(&["simulate", "--set", "support_span_mm=700"]);
    assert_clear_error(&o, &["support_span_mm", "intermediate_shaft_length_mm"]);
    let o = sweep(&["simulate", "--set", "dt_s=1e-4"]);
    assert_clear_error(&o, &["dt_s", "stability bound"]);
    let o = sweep(&[
        "simulate",
        "--set",
        "periodic_steady_state=false",
        "--set",
        "settle_s=0.1000005",
    ]);
    assert_clear_error(&o, &["settle_s", "whole multiple"]);
    // the periodic mode does not use settle_s
    assert!(sweep(&["simulate", "--set", "settle_s=0.1000005"])
        .status
        .success());
    let o = sweep(&["simulate", "--set", "torque_nm=abc"]);
    assert_clear_error(&o, &["torque_nm", "not a number"]);
}

#[test]
fn malformed_or_unknown_yaml_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "torque_nm: [1, 2\nspeed_rpm: 100\n").unwrap();
    let o = sweep(&["simulate", bad.to_str().unwrap()]);
    assert_clear_error(&o, &["bad.yaml", "line"]);
    let unknown = dir.path().join("unknown.yaml");
    std::fs::write(&unknown, "torque_nm: 80\nbacklash: 0.1\n").unwrap();
    let o = sweep(&["simulate", unknown.to_str().unwrap()]);
    assert_clear_error(&o, &["unknown.yaml", "line 2", "backlash_mm"]);
    let o = sweep(&[
        "simulate",
        dir.path().join("missing.yaml").to_str().unwrap(),
    ]);
    assert_clear_error(&o, &["missing.yaml"]);
}

#[test]
fn case_file_and_set_agree() {
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case.yaml");
    std::fs::write(
        &case,
        "torque_nm: 80\nalpha2_deg: 1.0\nsteady_tol: 1.0e-8\nwindow_periods: 2\n",
    )
    .unwrap();
    let a = sweep(&["simulate", "--json", case.to_str().unwrap()]);
    let b = sweep(&[
        "simulate",
        "--json",
        "--set",
        "torque_nm=80",
        "--set",
        "alpha2_deg=1",
        "--set",
        "steady_tol=1e-8",
        "--set",
        "window_periods=2",
    ]);
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
    let j: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert!(j["steady_error"].as_f64().unwrap() <= 1e-8, "{j}");
    let periods = j["settle_periods"].as_u64().unwrap();
    assert_eq!(j["set_steps"].as_u64().unwrap(), (periods + 2) * 4000);
}

/// Bad settings of the periodic steady state: (case-file line, `--set` argument, the words
/// the message must hold).
const BAD_PERIODIC: [(&str, &str, &[&str]); 7] = [
    ("steady_tol: 0", "steady_tol=0", &["steady_tol", "(0, 1)"]),
    ("steady_tol: 1", "steady_tol=1", &["steady_tol", "(0, 1)"]),
    (
        "steady_tol: -1.0e-6",
        "steady_tol=-1e-6",
        &["steady_tol", "(0, 1)"],
    ),
    (
        "window_periods: 0",
        "window_periods=0",
        &["window_periods", "whole number [1, "],
    ),
    (
        "max_settle_periods: 0",
        "max_settle_periods=0",
        &["max_settle_periods", "whole number [1, "],
    ),
    (
        "max_settle_periods: 2.5",
        "max_settle_periods=2.5",
        &["max_settle_periods", "whole number"],
    ),
    (
        "fluct_order: 0.3",
        "fluct_order=0.3",
        &[
            "fluct_order",
            "common period",
            "periodic_steady_state: false",
        ],
    ),
];

#[test]
fn bad_periodic_settings_are_clear_errors_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o_arg = out.to_str().unwrap();
    for (line, set, needles) in BAD_PERIODIC {
        let case = dir.path().join("case.yaml");
        std::fs::write(&case, format!("torque_nm: 50\n{line}\n")).unwrap();
        let o = sweep(&["simulate", case.to_str().unwrap(), "--out", o_arg]);
        assert_clear_error(&o, needles);
        assert!(!out.exists(), "{line}: output written");
        let o = sweep(&["simulate", "--set", set, "--out", o_arg]);
        assert_clear_error(&o, needles);
        assert!(!out.exists(), "{set}: output written");
        let o = sweep(&["simulate", "--json", "--set", set]);
        assert_clear_error(&o, needles);
        assert!(o.stdout.is_empty(), "{set}: printed {:?}", o.stdout);
    }
    // an order without a common period is fine in the fixed mode
    let o = sweep(&[
        "simulate",
        "--json",
        "--set",
        "fluct_order=0.3",
        "--set",
        "periodic_steady_state=0",
        "--set",
        "settle_s=0.01",
        "--set",
        "window_s=0.01",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn modes_and_params_run() {
    let o = sweep(&["modes", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frequencies_hz"].as_array().unwrap().len(), 15);
    assert_eq!(v["dt_stable"], true);
    let o = sweep(&["params"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for n in [
        "flywheel_inertia_kgm2",
        "support_span_mm",
        "window_s",
        "paper Table 5",
        "periodic_steady_state",
        "steady_tol",
        "max_settle_periods",
        "window_periods",
        "settle_s and window_s are not used",
    ] {
        assert!(text.contains(n), "{n}");
    }
}
