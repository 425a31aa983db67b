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

/// A failed run: non-zero exit, a message containing every `needle`, and no panic.
fn assert_clear_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

const SHORT: [&str; 4] = ["--set", "settle_s=0.02", "--set", "window_s=0.01"];

#[test]
fn simulate_json_has_exactly_the_section_10_keys() {
    let mut args = vec!["simulate", "--json"];
    args.extend(SHORT);
    let o = sweep(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    let obj = v.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut expected: Vec<&str> = MEASURE_NAMES.to_vec();
    expected.push("status");
    keys.sort();
    expected.sort();
    assert_eq!(keys, expected);
    assert_eq!(obj["status"], "ok");
    for name in MEASURE_NAMES {
        assert!(obj[name].is_f64(), "{name}");
    }
}

#[test]
fn simulate_out_writes_measures_and_timeseries_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case");
    let mut args = vec!["simulate", "--out", out.to_str().unwrap(), "--every", "5"];
    args.extend(SHORT);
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
    let o = sweep(&["simulate", "--set", "settle_s=0.1000005"]);
    assert_clear_error(&o, &["settle_s", "whole multiple"]);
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
        "torque_nm: 80\nalpha2_deg: 1.0\nsettle_s: 0.02\nwindow_s: 0.01\n",
    )
    .unwrap();
    let a = sweep(&["simulate", "--json", case.to_str().unwrap()]);
    let mut args = vec![
        "simulate",
        "--json",
        "--set",
        "torque_nm=80",
        "--set",
        "alpha2_deg=1",
    ];
    args.extend(SHORT);
    let b = sweep(&args);
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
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
    ] {
        assert!(text.contains(n), "{n}");
    }
}
