//! The `sweep` program as a user runs it: output shapes, files written, and clear errors.

mod common;

use std::fs::File;

use common::{assert_clear_error, f64_column, ok, read_json, read_table, s, sweep, unit, write};
use drivesweep_model::MEASURE_NAMES;
use parquet::file::reader::{FileReader, SerializedFileReader};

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
const INFO_KEYS: [&str; 8] = [
    "steady_error",
    "settle_periods",
    "period_multiple",
    "floquet_max_abs",
    "floquet_kind",
    "poincare_dtheta_p_rad_s",
    "dt_used_s",
    "set_steps",
];

fn simulate_json(args: &[&str]) -> serde_json::Map<String, serde_json::Value> {
    let mut all = vec!["simulate", "--json"];
    all.extend(args);
    let stdout = ok(&sweep(&all));
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is one JSON object");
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
    // the order amplitudes and phases (docs/model.md §10c) and the joint-angle rule (§11)
    expected.extend(["orders", "order_phases_deg", "joint_rule_ok"]);
    expected.extend(drivesweep_model::joints::JOINT_MEASURE_NAMES);
    keys.sort();
    expected.sort();
    assert_eq!(keys, expected);
    assert_eq!(obj["status"], "ok");
    // one amplitude and one phase per signal and default order, named as the dataset's columns
    let orders = obj["orders"].as_object().unwrap();
    assert_eq!(orders.len(), 7 * 6);
    assert!(orders["support_accel_y_o2_ms2"].as_f64().unwrap() > 0.1);
    assert!(obj["order_phases_deg"]["mesh_force_omesh_n"].is_f64());
    assert_eq!(obj["joint_rule_ok"], true);
    for name in MEASURE_NAMES {
        assert!(obj[name].is_f64(), "{name}");
    }
    let error = obj["steady_error"].as_f64().unwrap();
    assert!((0.0..=1e-6).contains(&error), "{error}");
    // settling, then the stability verdict simulate takes by default: 62 probe periods and
    // the orbit's window again (docs/model.md §7d)
    let periods = obj["settle_periods"].as_u64().unwrap();
    assert!((63..=113).contains(&periods), "{periods}");
    let mu = obj["floquet_max_abs"].as_f64().unwrap();
    assert!(mu > 0.0 && mu < 1.0, "{mu}");
    assert!(["fold", "period_doubling", "neimark_sacker"]
        .contains(&obj["floquet_kind"].as_str().unwrap()));
    assert_eq!(obj["poincare_dtheta_p_rad_s"].as_array().unwrap().len(), 1);
    let plain = simulate_json(&["--set", "floquet=false"]);
    assert_eq!(plain["settle_periods"].as_u64().unwrap(), periods - 63);
    assert!(plain["floquet_max_abs"].is_null() && plain["floquet_kind"].is_null());
    for name in MEASURE_NAMES {
        // the verdict measures the same window again: the same numbers
        assert_eq!(plain[name], obj[name], "{name}");
    }
    // an ordinary orbit of one shaft period T_p
    assert_eq!(obj["period_multiple"], 1);
    assert_eq!(obj["dt_used_s"].as_f64().unwrap(), 1e-5);
    // 1500 rpm: T_p = 0.04 s, 4000 steps per period; the window is one more period
    assert_eq!(obj["set_steps"].as_u64().unwrap(), (periods + 1) * 4000);

    // the fixed mode: a transient, never `ok`; no steady-state error (null: not applicable),
    // periods or orbit; (settle_s + window_s)/dt_s steps
    let obj = simulate_json(&FIXED);
    assert_eq!(obj["status"], "transient");
    assert!(obj["steady_error"].is_null() && obj["settle_periods"].is_null());
    assert!(obj["period_multiple"].is_null());
    assert_eq!(obj["dt_used_s"].as_f64().unwrap(), 1e-5);
    assert_eq!(obj["set_steps"].as_u64().unwrap(), 3000);

    // a point that has no time to settle: its measures, an honest error, `not_settled` (the
    // search from the initial condition: from the harmonic-balance start, the default, this
    // point settles in one period)
    let obj = simulate_json(&["--set", "max_settle_periods=2", "--set", "harmonic_start=0"]);
    assert_eq!(obj["status"], "not_settled");
    for name in MEASURE_NAMES {
        assert!(obj[name].is_f64(), "{name}");
    }
    assert!(obj["steady_error"].as_f64().unwrap() > 1e-6);
    assert_eq!(obj["settle_periods"], 2);
    assert!(obj["period_multiple"].is_null());
    // after one period no estimate exists: infinite, written "infinite" (JSON has no
    // infinity, and null means "not applicable", as in the fixed mode)
    let obj = simulate_json(&["--set", "max_settle_periods=1", "--set", "harmonic_start=0"]);
    assert_eq!(obj["status"], "not_settled");
    assert_eq!(obj["steady_error"], "infinite");
}

#[test]
fn simulate_text_describes_the_mode_and_the_cost() {
    let text = ok(&sweep(&["simulate"]));
    assert!(
        text.contains("periodic steady state (T_p = 0.04 s, dt 1e-5 s, 4000 steps per period)"),
        "{text}"
    );
    // the text names the verdict's kind and leaves the Poincaré samples to --json
    let listed = INFO_KEYS
        .iter()
        .filter(|k| !matches!(**k, "floquet_kind" | "poincare_dtheta_p_rad_s"));
    for key in listed.chain(&["status"]) {
        assert!(text.contains(key), "{key} missing: {text}");
    }
    let mut args = vec!["simulate"];
    args.extend(FIXED);
    let text = ok(&sweep(&args));
    assert!(
        text.contains("settle 0.02 s, window 0.01 s (3000 steps)"),
        "{text}"
    );
    assert!(
        text.contains("set_steps") && !text.contains("steady_error"),
        "{text}"
    );
    let text = ok(&sweep(&[
        "simulate",
        "--set",
        "max_settle_periods=2",
        "--set",
        "harmonic_start=0",
    ]));
    assert!(
        text.contains("not_settled") && text.contains("warning"),
        "{text}"
    );
}

/// The `time_s` column of a time series.
fn times(path: &std::path::Path) -> Vec<f64> {
    f64_column(&read_table(path), "time_s").values().to_vec()
}

#[test]
fn simulate_out_in_the_periodic_mode_writes_the_window_only() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("case");
    ok(&sweep(&["simulate", "--out", s(&out), "--every", "5"]));
    let m = read_json(&out.join("measures.json"));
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
    let mut args = vec!["simulate", "--out", s(&out), "--every", "5"];
    args.extend(FIXED);
    ok(&sweep(&args));
    let m = read_json(&out.join("measures.json"));
    assert_eq!(m["status"], "transient");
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
        assert!(unit(f).is_some(), "{} has no unit", f.name());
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
    assert_clear_error(&o, &["torque_nm", "not a finite number"]);
}

#[test]
fn malformed_or_unknown_yaml_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.yaml", "torque_nm: [1, 2\nspeed_rpm: 100\n");
    let o = sweep(&["simulate", s(&bad)]);
    assert_clear_error(&o, &["bad.yaml", "line"]);
    let unknown = write(dir.path(), "unknown.yaml", "torque_nm: 80\nbacklash: 0.1\n");
    let o = sweep(&["simulate", s(&unknown)]);
    assert_clear_error(&o, &["unknown.yaml", "line 2", "backlash_mm"]);
    let o = sweep(&["simulate", s(&dir.path().join("missing.yaml"))]);
    assert_clear_error(&o, &["missing.yaml"]);
}

#[test]
fn case_file_and_set_agree() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(
        dir.path(),
        "case.yaml",
        "torque_nm: 80\nalpha2_deg: 1.0\nsteady_tol: 1.0e-8\nwindow_periods: 2\n",
    );
    let a = sweep(&["simulate", "--json", s(&case)]);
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
    ok(&a);
    ok(&b);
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
    let o_arg = s(&out);
    for (line, set, needles) in BAD_PERIODIC {
        let case = write(dir.path(), "case.yaml", &format!("torque_nm: 50\n{line}\n"));
        let o = sweep(&["simulate", s(&case), "--out", o_arg]);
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
    ok(&o);
}

#[test]
fn modes_and_params_run() {
    let v: serde_json::Value = serde_json::from_str(&ok(&sweep(&["modes", "--json"]))).unwrap();
    assert_eq!(v["frequencies_hz"].as_array().unwrap().len(), 15);
    assert_eq!(v["dt_stable"], true);
    let text = ok(&sweep(&["params"]));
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

#[test]
fn a_runup_says_its_ramp_and_checks_the_joints_at_its_highest_speed() {
    // One joint at 6°: the torsional excitation ω²·θ² is 270.6 rad/s² at 1500 rpm (passes
    // the 300 rad/s² limit) and 481.0 rad/s² at 2000 rpm (fails); speed_rpm (1000), which a
    // run-up ignores, would pass with 120 rad/s².
    let args = [
        "--set",
        "periodic_steady_state=false",
        "--set",
        "speed_rpm=1000",
        "--set",
        "runup_start_rpm=1500",
        "--set",
        "runup_end_rpm=2000",
        "--set",
        "runup_rate_rpm_per_s=1000",
        "--set",
        "settle_s=0.05",
        "--set",
        "window_s=0.5",
        "--set",
        "alpha1_deg=6",
        "--set",
        "alpha2_deg=0",
        "--set",
        "alpha3_deg=0",
        "--orders",
        "2",
    ];
    let mut all = vec!["simulate"];
    all.extend(args);
    let text = ok(&sweep(&all));
    assert!(
        text.contains("run-up 1500 → 2000 rpm at 1000 rpm/s"),
        "{text}"
    );
    // order 2: 50 Hz at the start speed, 66.7 Hz at the top
    let line = |start: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(start))
            .unwrap_or_else(|| panic!("no line `{start}`: {text}"))
            .to_string()
    };
    assert!(line("frequency at 1500 rpm").contains("50.0Hz"), "{text}");
    assert!(line("frequency at 2000 rpm").contains("66.7Hz"), "{text}");
    assert!(!text.contains("frequency at this speed"), "{text}");
    let rule = line("torsional excitation");
    assert!(rule.contains("481.") && rule.contains("FAIL"), "{rule}");
    assert!(text.contains("highest speed 2000 rpm"), "{text}");
    assert!(text.contains("transient"), "{text}");
    let obj = simulate_json(&args);
    assert_eq!(obj["status"], "transient");
    assert_eq!(obj["joint_rule_ok"], false);
    let t = obj["joint_torsional_accel_rad_s2"].as_f64().unwrap();
    assert!((t - 481.03).abs() < 0.01, "{t}");
    // the same joints at the start speed alone pass
    let obj = simulate_json(&[
        "--set",
        "periodic_steady_state=false",
        "--set",
        "speed_rpm=1500",
        "--set",
        "settle_s=0.05",
        "--set",
        "window_s=0.05",
        "--set",
        "alpha1_deg=6",
        "--set",
        "alpha2_deg=0",
        "--set",
        "alpha3_deg=0",
    ]);
    assert_eq!(obj["joint_rule_ok"], true);
}
