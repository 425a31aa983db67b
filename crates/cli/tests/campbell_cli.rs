//! `sweep campbell`: the critical speeds against the modes, the files, the errors, `--with`.

mod common;

use std::collections::HashMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use common::*;
use parquet::arrow::ArrowWriter;

/// The rows of `critical_speeds.parquet`: (mode, label, f, order, k, rpm).
fn rows(t: &RecordBatch) -> Vec<(u64, String, f64, String, f64, f64)> {
    let (m, l, f) = (
        u64_column(t, "mode"),
        str_column(t, "label"),
        f64_column(t, "frequency_hz"),
    );
    let (o, k, r) = (
        str_column(t, "order"),
        f64_column(t, "order_value"),
        f64_column(t, "rpm"),
    );
    (0..t.num_rows())
        .map(|i| {
            (
                m.value(i),
                l.value(i).to_string(),
                f.value(i),
                o.value(i).to_string(),
                k.value(i),
                r.value(i),
            )
        })
        .collect()
}

/// The elastic natural frequencies of the default case, from `sweep modes --json`.
fn default_modes() -> Vec<(u64, f64)> {
    let j: serde_json::Value = serde_json::from_str(&ok(&sweep(&["modes", "--json"]))).unwrap();
    j["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["index"].as_u64().unwrap(),
                m["frequency_hz"].as_f64().unwrap(),
            )
        })
        .filter(|(_, f)| *f >= 0.5)
        .collect()
}

#[test]
fn critical_speeds_are_the_crossings_of_orders_and_modes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c");
    let text = ok(&sweep(&["campbell", "--out", s(&out)]));
    assert!(text.contains("computed once"), "{text}");
    assert!(
        text.contains("speed [rpm]") && text.contains("f [Hz]"),
        "{text}"
    );
    let t = read_table(&out.join("critical_speeds.parquet"));
    for (name, u) in [
        ("mode", "-"),
        ("label", "-"),
        ("frequency_hz", "Hz"),
        ("order", "-"),
        ("order_value", "-"),
        ("rpm", "rpm"),
    ] {
        assert_eq!(unit_of(&t, name), Some(u), "{name}");
    }
    let got = rows(&t);
    // rpm·k/60 is the mode's frequency, sorted by speed, inside 500–4000 rpm
    for (_, _, f, _, k, rpm) in &got {
        assert!((rpm * k / 60.0 / f - 1.0).abs() < 1e-12);
        assert!((500.0..=4000.0).contains(rpm));
    }
    assert!(got.windows(2).all(|w| w[0].5 <= w[1].5));
    // brute force: every (mode, order) pair whose line changes sign between two speeds of a
    // fine grid, against the table (default orders: 1, 2, 4, fluct = 2, mesh = 10, 2mesh = 20)
    let orders = [
        ("1", 1.0),
        ("2", 2.0),
        ("4", 4.0),
        ("fluct", 2.0),
        ("mesh", 10.0),
        ("2mesh", 20.0),
    ];
    let modes = default_modes();
    let mut expected = Vec::new();
    for (idx, f) in &modes {
        for (name, k) in orders {
            let g = |rpm: f64| k * rpm / 60.0 - f;
            let crosses = (0..3500).any(|i| {
                let (a, b) = (500.0 + i as f64, 501.0 + i as f64);
                g(a) <= 0.0 && g(b) >= 0.0
            });
            if crosses {
                expected.push((*idx, name.to_string()));
            }
        }
    }
    let mut found: Vec<(u64, String)> = got.iter().map(|r| (r.0, r.3.clone())).collect();
    expected.sort();
    found.sort();
    assert_eq!(found, expected);
    // the ≈47 Hz torsion mode meets order 2 near 1400 rpm, inside the ±10 % band of 1500 rpm
    let (idx, f) = *modes
        .iter()
        .find(|(_, f)| (40.0..55.0).contains(f))
        .expect("a mode near 47 Hz");
    let row = got
        .iter()
        .find(|r| r.0 == idx && r.3 == "2")
        .expect("order 2 crosses the 47 Hz mode");
    assert_eq!(row.1, "driveline torsion 1");
    assert!((row.5 - 60.0 * f / 2.0).abs() < 1e-9);
    assert!((1350.0..1450.0).contains(&row.5), "{}", row.5);
    let line = text
        .lines()
        .find(|l| l.contains("driveline torsion 1") && l.contains(" 2 "))
        .unwrap();
    assert!(
        line.contains(&format!("{:.1}", row.5)) && line.ends_with('*'),
        "{line}"
    );
    // the figure, both files
    let png = std::fs::read(out.join("campbell.png")).unwrap();
    assert!(png.len() > 10_000 && png.starts_with(b"\x89PNG"));
    let svg = std::fs::read_to_string(out.join("campbell.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("shaft speed [rpm]"));
}

#[test]
fn a_case_and_overrides_change_the_orders_and_range() {
    let tmp = tempfile::tempdir().unwrap();
    let case = write(
        tmp.path(),
        "case.yaml",
        "speed_rpm: 2000\nfluct_order: 1.5\n",
    );
    let out = tmp.path().join("c");
    let text = ok(&sweep(&[
        "campbell",
        s(&case),
        "--set",
        "pinion_teeth=12",
        "--speeds",
        "1000:2000:5",
        "--orders",
        "fluct,mesh,2.5",
        "--out",
        s(&out),
    ]));
    assert!(text.contains("operating speed 2000 rpm"), "{text}");
    let got = rows(&read_table(&out.join("critical_speeds.parquet")));
    assert!(!got.is_empty());
    for r in &got {
        assert!((1000.0..=2000.0).contains(&r.5));
        let k = match r.3.as_str() {
            "fluct" => 1.5,
            "mesh" => 12.0,
            "2.5" => 2.5,
            o => panic!("order {o}"),
        };
        assert_eq!(r.4, k);
    }
}

#[test]
fn bad_speeds_and_orders_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c");
    for bad in [
        "0:4000:10",
        "4000:500:10",
        "500:4000:0",
        "500:4000",
        "a:b:c",
        "1:1000000:1",
    ] {
        let o = sweep(&["campbell", "--speeds", bad, "--out", s(&out)]);
        assert_clear_error(&o, &["--speeds", "LO:HI:STEP", "LO > 0"]);
    }
    for (bad, needle) in [
        ("2,x", "`x` is not an order"),
        ("0", "`0` is not an order"),
        ("2,2.0", "listed twice"),
        ("101mesh", "is not an order"),
        ("-1", "`-1` is not an order"),
        ("1mesh", "write `mesh`"),
        ("5e-324", "from 0.001 to 5000"),
        ("1.2345", "at most three"),
    ] {
        let o = sweep(&["campbell", "--orders", bad, "--out", s(&out)]);
        assert_clear_error(&o, &["--orders", needle]);
    }
    // `fluct` without a ripple would be order 0; the default orders then leave it out
    let o = sweep(&[
        "campbell",
        "--orders",
        "2,fluct",
        "--set",
        "fluct_order=0",
        "--out",
        s(&out),
    ]);
    assert_clear_error(&o, &["--orders", "fluct_order", "0 here"]);
    let o = sweep(&["campbell", "--set", "speed_rpm=-3", "--out", s(&out)]);
    assert_clear_error(&o, &["speed_rpm"]);
    assert!(!out.exists(), "nothing written on an error");
}

/// A speed-sweep dataset by hand: `sweep.yaml` and one part with point_id, speed_rpm, the
/// order-2 amplitude of the horizontal support acceleration (= speed/1000 m/s²), status.
fn hand_made_dataset(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("sweep.yaml"), "name: hand-made\n").unwrap();
    let speeds: Vec<f64> = (0..71).map(|i| 500.0 + 50.0 * i as f64).collect();
    let unit = |u: &str| HashMap::from([("unit".to_string(), u.to_string())]);
    let schema = Arc::new(Schema::new(vec![
        Field::new("point_id", DataType::UInt64, false),
        Field::new("speed_rpm", DataType::Float64, true).with_metadata(unit("rpm")),
        Field::new("support_accel_y_o2_ms2", DataType::Float64, true).with_metadata(unit("m/s²")),
        Field::new("status", DataType::Utf8, false),
    ]));
    let status: Vec<&str> = speeds
        .iter()
        .map(|s| if *s == 600.0 { "diverged" } else { "ok" })
        .collect();
    let cols: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from_iter_values(0..speeds.len() as u64)),
        Arc::new(Float64Array::from(speeds.clone())),
        Arc::new(Float64Array::from_iter_values(
            speeds.iter().map(|s| s / 1000.0),
        )),
        Arc::new(StringArray::from(status)),
    ];
    let batch = RecordBatch::try_new(schema.clone(), cols).unwrap();
    std::fs::create_dir_all(dir.join("points")).unwrap();
    let f = File::create(dir.join("points/part-00000.parquet")).unwrap();
    let mut w = ArrowWriter::try_new(f, schema, None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

#[test]
fn with_a_dataset_each_crossing_takes_the_nearest_rows_amplitude() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("speed-sweep");
    hand_made_dataset(&data);
    let out = tmp.path().join("c");
    let text = ok(&sweep(&[
        "campbell",
        "--orders",
        "2",
        "--with",
        s(&data),
        "--out",
        s(&out),
    ]));
    assert!(text.contains("response [m/s²]"), "{text}");
    let t = read_table(&out.join("critical_speeds.parquet"));
    assert_eq!(unit_of(&t, "response"), Some("m/s²"));
    let resp = f64_column(&t, "response");
    let got = rows(&t);
    for (i, r) in got.iter().enumerate() {
        // the ok row nearest in speed: the grid's nearest 50 rpm, 600 rpm being diverged
        let mut nearest = (r.5 / 50.0).round() * 50.0;
        if nearest == 600.0 {
            nearest = if r.5 < 600.0 { 550.0 } else { 650.0 };
        }
        assert!((resp.value(i) - nearest / 1000.0).abs() < 1e-12, "{r:?}");
    }
    // the 47 Hz crossing at 1400.8 rpm reads the 1400 rpm row
    let i = got
        .iter()
        .position(|r| r.1 == "driveline torsion 1")
        .unwrap();
    assert!((resp.value(i) - 1.4).abs() < 1e-12);
    let svg = std::fs::read_to_string(out.join("campbell.svg")).unwrap();
    assert!(svg.contains("support_accel_y"));

    // orders the dataset was written without: named, with the orders it has
    let o = sweep(&["campbell", "--with", s(&data), "--out", s(&out)]);
    assert_clear_error(
        &o,
        &[
            "support_accel_y_o1_ms2",
            "written without that order",
            "its orders: 2",
        ],
    );
    let o = sweep(&[
        "campbell",
        "--orders",
        "2",
        "--with",
        s(&data),
        "--signal",
        "nope",
    ]);
    assert_clear_error(&o, &["unknown signal `nope`", "support_accel_y"]);
    let o = sweep(&[
        "campbell",
        "--orders",
        "2",
        "--with",
        s(&data),
        "--signal",
        "mesh_force",
        "--out",
        s(&out),
    ]);
    assert_clear_error(&o, &["mesh_force_o2_n"]);
}
