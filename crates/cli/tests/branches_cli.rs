//! The figures of a speed sweep's stability and continuation columns, as a user gets them from
//! `sweep plot` and `sweep report`: the response curve (`response-curve`), the Poincaré
//! bifurcation diagram (`bifurcation`) and the instability chart (`stability-map`), on small
//! synthetic datasets written here (the columns `status` = `unstable`, `floquet_max_abs`,
//! `floquet_kind`, `branch`, `path`, `jump`, `poincare_dtheta_p_rad_s`), on datasets without
//! those columns (no such figure, no error), and on a real `sweep run` speed sweep.

mod common;

use std::path::Path;
use std::sync::Arc;

use arrow::array::{Array, Float64Builder, RecordBatch};
use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, ListBuilder, StringArray, UInt32Array, UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema};
use common::{ok, read_table, s, sweep, sweep_out, write};

/// One synthetic row: the varied values, the measure every measure column gets, and the
/// optional columns (None: null).
struct Synth {
    speed: f64,
    alpha: f64,
    value: f64,
    status: &'static str,
    mu: Option<f64>,
    kind: Option<&'static str>,
    branch: Option<&'static str>,
    path: Option<u32>,
    jump: bool,
    sections: Vec<f64>,
}

/// Which optional columns a synthetic dataset has.
#[derive(Clone, Copy)]
struct Columns {
    /// `floquet_max_abs`, `floquet_kind`, `period_multiple`.
    floquet: bool,
    /// `branch`, `path`, `jump`.
    continuation: bool,
    /// `poincare_dtheta_p_rad_s`.
    poincare: bool,
}

const ALL: Columns = Columns {
    floquet: true,
    continuation: true,
    poincare: true,
};

const NONE: Columns = Columns {
    floquet: false,
    continuation: false,
    poincare: false,
};

/// Writes `dir/sweep.yaml` (design `kind`, variables `vars`, name and unit) and
/// `dir/points/part-*.parquet`.
fn write_dataset(dir: &Path, kind: &str, vars: &[(&str, &str)], rows: &[Synth], cols: Columns) {
    std::fs::create_dir_all(dir.join("points")).unwrap();
    let mut yaml = format!(
        "name: synthetic\nseed: 0\ndesign_kind: {kind}\n\
         simulation: {{periodic_steady_state: true}}\nvariables:\n",
    );
    for (name, unit) in vars {
        let values: Vec<f64> = rows
            .iter()
            .map(|r| {
                if *name == "speed_rpm" {
                    r.speed
                } else {
                    r.alpha
                }
            })
            .collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        yaml.push_str(&format!(
            "- {{name: {name}, unit: '{unit}', min: {lo}, max: {hi}}}\n"
        ));
    }
    std::fs::write(dir.join("sweep.yaml"), yaml).unwrap();
    let n = rows.len();
    let mut fields = vec![Field::new("point_id", DataType::UInt64, false)];
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(0..n as u64))];
    for (name, _) in vars {
        fields.push(Field::new(*name, DataType::Float64, false));
        arrays.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(
            |r| {
                if *name == "speed_rpm" {
                    r.speed
                } else {
                    r.alpha
                }
            },
        ))));
    }
    for m in drivesweep_model::MEASURE_NAMES {
        fields.push(Field::new(m, DataType::Float64, true));
        arrays.push(Arc::new(Float64Array::from_iter(
            rows.iter()
                .map(|r| (r.status != "diverged").then_some(r.value)),
        )));
    }
    fields.push(Field::new("status", DataType::Utf8, false));
    arrays.push(Arc::new(StringArray::from_iter_values(
        rows.iter().map(|r| r.status),
    )));
    if cols.floquet {
        fields.push(Field::new("period_multiple", DataType::UInt32, true));
        arrays.push(Arc::new(UInt32Array::from_iter(rows.iter().map(|r| {
            matches!(r.status, "ok" | "unstable").then_some(r.sections.len().max(1) as u32)
        }))));
        fields.push(Field::new("floquet_max_abs", DataType::Float64, true));
        arrays.push(Arc::new(Float64Array::from_iter(rows.iter().map(|r| r.mu))));
        fields.push(Field::new("floquet_kind", DataType::Utf8, true));
        arrays.push(Arc::new(StringArray::from_iter(
            rows.iter().map(|r| r.kind),
        )));
    }
    if cols.continuation {
        fields.push(Field::new("branch", DataType::Utf8, true));
        arrays.push(Arc::new(StringArray::from_iter(
            rows.iter().map(|r| r.branch),
        )));
        fields.push(Field::new("path", DataType::UInt32, true));
        arrays.push(Arc::new(UInt32Array::from_iter(
            rows.iter().map(|r| r.path),
        )));
        fields.push(Field::new("jump", DataType::Boolean, true));
        arrays.push(Arc::new(BooleanArray::from_iter(
            rows.iter().map(|r| Some(r.jump)),
        )));
    }
    if cols.poincare {
        let mut b = ListBuilder::new(Float64Builder::new());
        for r in rows {
            for v in &r.sections {
                b.values().append_value(*v);
            }
            b.append(true);
        }
        let list = b.finish();
        fields.push(Field::new(
            "poincare_dtheta_p_rad_s",
            list.data_type().clone(),
            true,
        ));
        arrays.push(Arc::new(list));
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).unwrap();
    let file = std::fs::File::create(dir.join("points/part-00000-of-00001.parquet")).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(file, schema, None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

/// The speeds of the synthetic sweeps: 1000 to 3000 rpm in steps of 200.
fn speeds() -> Vec<f64> {
    (0..11).map(|k| 1000.0 + 200.0 * k as f64).collect()
}

/// A continuation over speed at two joint angles (paths 0 and 1), followed up and down: a
/// hysteretic resonance (the up branch stays on the high orbit to 2200 rpm and jumps down at
/// 2400, the down branch jumps up at 1600); on path 1 the up branch loses stability by period
/// doubling at 2000–2200 rpm (two sections per point) and is quasi-periodic at 2800 rpm (32
/// sections); 3000 rpm of path 1 followed down diverged.
fn continuation_rows() -> Vec<Synth> {
    let mut rows = Vec::new();
    for (path, alpha) in [(0u32, 0.5), (1, 3.0)] {
        for (branch, high_until, jump_at) in [("up", 2200.0, 2400.0), ("down", 1800.0, 1600.0)] {
            for s in speeds() {
                let high = if branch == "up" {
                    s <= high_until
                } else {
                    s <= high_until - 200.0
                };
                let value = if high {
                    1.0 + (s - 1000.0) / 1200.0
                } else {
                    0.3
                };
                let mut r = Synth {
                    speed: s,
                    alpha,
                    value,
                    status: "ok",
                    mu: Some(if s == high_until { 0.98 } else { 0.6 }),
                    kind: Some(if s == high_until {
                        "fold"
                    } else {
                        "neimark_sacker"
                    }),
                    branch: Some(branch),
                    path: Some(path),
                    jump: s == jump_at,
                    sections: vec![0.1 * value],
                };
                if path == 1 && branch == "up" && (2000.0..=2200.0).contains(&s) {
                    r.status = "unstable";
                    r.mu = Some(1.3);
                    r.kind = Some("period_doubling");
                    r.sections = vec![0.1 * value, -0.1 * value];
                }
                if path == 1 && branch == "up" && s == 2800.0 {
                    r.status = "quasi_periodic";
                    r.mu = None;
                    r.kind = None;
                    r.sections = (0..32).map(|k| 0.05 * (k as f64 * 0.7).sin()).collect();
                }
                if path == 1 && branch == "down" && s == 3000.0 {
                    r.status = "diverged";
                    r.mu = None;
                    r.kind = None;
                    r.sections = Vec::new();
                }
                rows.push(r);
            }
        }
    }
    rows
}

/// A plain factorial of speed and `levels` joint angles, every point `ok`.
fn factorial_rows(levels: usize) -> Vec<Synth> {
    let mut rows = Vec::new();
    for s in speeds() {
        for k in 0..levels {
            rows.push(Synth {
                speed: s,
                alpha: 0.5 + k as f64,
                value: 1.0 + 1e-4 * s + k as f64,
                status: "ok",
                mu: None,
                kind: None,
                branch: None,
                path: None,
                jump: false,
                sections: Vec::new(),
            });
        }
    }
    rows
}

/// Both files of a figure exist, the PNG with its signature, the SVG closed; returns the SVG.
fn figure(figs: &Path, stem: &str) -> String {
    let png = std::fs::read(figs.join(format!("{stem}.png")))
        .unwrap_or_else(|e| panic!("{stem}.png: {e}"));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is not a PNG");
    let svg = std::fs::read_to_string(figs.join(format!("{stem}.svg")))
        .unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
    assert!(
        svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
        "{stem}.svg"
    );
    svg
}

/// Neither file of a figure exists.
fn no_figure(figs: &Path, stem: &str) {
    for ext in ["png", "svg"] {
        assert!(
            !figs.join(format!("{stem}.{ext}")).exists(),
            "{stem}.{ext} drawn"
        );
    }
}

const STEMS: [&str; 3] = ["response-curve", "bifurcation", "stability-map"];

#[test]
fn a_continuation_gets_its_response_curve_bifurcation_diagram_and_instability_chart() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("cont");
    // a design kind the figures do not know: the `path` column makes the paths
    write_dataset(
        &dir,
        "continuation",
        &[("speed_rpm", "rpm"), ("alpha1_deg", "°")],
        &continuation_rows(),
        ALL,
    );
    let stdout = ok(&sweep(&["plot", s(&dir), "--measure", "mesh_force_amp_n"]));
    let figs = dir.join("figures");
    for stem in STEMS {
        assert!(stdout.contains(&format!("{stem}.png")), "{stem}: {stdout}");
        assert!(stdout.contains(&format!("{stem}.svg")), "{stem}: {stdout}");
    }
    let curve = figure(&figs, "response-curve");
    for text in [
        "mesh_force_amp_n [N]",
        "path 0: alpha1_deg = 0.5 °",
        "path 1: alpha1_deg = 3 °",
        "speed followed up",
        "speed followed down",
        "unstable orbit (|μ|max &gt; 1)",
        "quasi-periodic",
        "discontinuity",
    ] {
        assert!(curve.contains(text), "response curve: `{text}` missing");
    }
    // a triangle at each row with `jump` (each path jumps once each way), and the legend's
    assert_eq!(
        curve.matches("<polygon").count(),
        4 + 1,
        "one triangle per jump"
    );
    let bif = figure(&figs, "bifurcation");
    assert!(bif.contains("θP' − Ω [rad/s]") || bif.contains("θP&apos; − Ω [rad/s]"));
    assert!(bif.contains("unstable orbit"));
    // 2 paths × 2 branches × 11 speeds = 44 points: one diverged (no section), two period-2
    // (2 sections each), one quasi-periodic (32), 40 with one section: 76 dots, and the
    // legend's 3
    assert_eq!(
        bif.matches("<circle").count(),
        76 + 3,
        "one dot per section"
    );
    let map = figure(&figs, "stability-map");
    for text in [
        "speed followed up",
        "speed followed down",
        "alpha1_deg [°]",
        "PD",
    ] {
        assert!(map.contains(text), "instability chart: `{text}` missing");
    }
    // the report embeds all three, each with its caption
    ok(&sweep(&[
        "report",
        s(&dir),
        "--measure",
        "mesh_force_amp_n",
    ]));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for stem in STEMS {
        assert!(
            html.contains(&format!("alt=\"{stem}.png\" src=\"data:image/png;base64,")),
            "{stem} not embedded"
        );
    }
    for caption in [
        "Response curve: mesh_force_amp_n [N] of the steady motion",
        "Poincaré bifurcation diagram: θP&#39; − Ω",
        "over shaft speed and alpha1_deg",
        "PD period doubling",
    ] {
        assert!(html.contains(caption), "caption `{caption}` missing");
    }
}

#[test]
fn datasets_without_the_columns_get_none_of_their_figures_and_no_error() {
    let tmp = tempfile::tempdir().unwrap();
    // speed × 8 joint angles, no stability or continuation column: the response curve only,
    // its paths the joint angles' levels, six of the eight drawn
    let plain = tmp.path().join("plain");
    write_dataset(
        &plain,
        "full_factorial",
        &[("speed_rpm", "rpm"), ("alpha1_deg", "°")],
        &factorial_rows(8),
        NONE,
    );
    let stdout = ok(&sweep(&["plot", s(&plain)]));
    let figs = plain.join("figures");
    let curve = figure(&figs, "response-curve");
    assert!(
        curve.contains("6 of 8 paths"),
        "the title says what is shown"
    );
    // levels 0.5, 1.5, …, 7.5: the 1st, 2nd, 4th, 5th, 7th and 8th, evenly spread
    for shown in ["0.5", "1.5", "3.5", "4.5", "6.5", "7.5"] {
        assert!(
            curve.contains(&format!("alpha1_deg = {shown} °")),
            "{shown} drawn"
        );
    }
    for left_out in ["2.5", "5.5"] {
        assert!(
            !curve.contains(&format!("alpha1_deg = {left_out} °")),
            "{left_out} left out"
        );
    }
    no_figure(&figs, "bifurcation");
    no_figure(&figs, "stability-map");
    assert!(!stdout.contains("bifurcation") && !stdout.contains("stability-map"));
    ok(&sweep(&["report", s(&plain)]));
    let html = std::fs::read_to_string(plain.join("report.html")).unwrap();
    assert!(html.contains("alt=\"response-curve.png\""));
    assert!(!html.contains("alt=\"bifurcation.png\"") && !html.contains("Instability chart"));

    // the floquet column without a full grid (one joint angle only has half the speeds): no
    // chart, a note, no error
    let mut rows = factorial_rows(2);
    for r in rows.iter_mut() {
        r.mu = Some(if r.speed > 2000.0 { 1.2 } else { 0.5 });
    }
    rows.retain(|r| r.alpha == 0.5 || r.speed <= 2000.0);
    let partial = tmp.path().join("partial");
    let cols = Columns {
        floquet: true,
        ..NONE
    };
    write_dataset(
        &partial,
        "full_factorial",
        &[("speed_rpm", "rpm"), ("alpha1_deg", "°")],
        &rows,
        cols,
    );
    let o = sweep(&["plot", s(&partial)]);
    ok(&o);
    assert!(common::stderr(&o).contains("no instability chart"));
    figure(&partial.join("figures"), "response-curve");
    no_figure(&partial.join("figures"), "stability-map");

    // no speed among the variables: none of the three, whatever the columns
    let angles = tmp.path().join("angles");
    let mut rows = continuation_rows();
    rows.retain(|r| r.speed == 1000.0 && r.branch == Some("up"));
    write_dataset(
        &angles,
        "full_factorial",
        &[("alpha1_deg", "°")],
        &rows,
        ALL,
    );
    ok(&sweep(&["plot", s(&angles)]));
    for stem in STEMS {
        no_figure(&angles.join("figures"), stem);
    }
    ok(&sweep(&["report", s(&angles)]));

    // a random design over speed and a joint angle: every row its own combination, no path
    // (unless a `path` column says so), so none of the three, even with the other columns
    let random = tmp.path().join("random");
    let mut rows = factorial_rows(1);
    for (k, r) in rows.iter_mut().enumerate() {
        r.alpha = 0.5 + 0.37 * k as f64;
        r.mu = Some(0.5);
        r.sections = vec![0.1];
    }
    let cols = Columns {
        continuation: false,
        ..ALL
    };
    write_dataset(
        &random,
        "monte_carlo",
        &[("speed_rpm", "rpm"), ("alpha1_deg", "°")],
        &rows,
        cols,
    );
    let o = sweep(&["plot", s(&random)]);
    ok(&o);
    assert!(!common::stderr(&o).contains("no instability chart"));
    for stem in STEMS {
        no_figure(&random.join("figures"), stem);
    }
}

#[test]
fn a_real_speed_sweep_gets_a_response_curve() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("speed");
    let file = write(
        tmp.path(),
        "speed.yaml",
        "name: speed\nsimulation: {dt_s: 1.0e-5}\n\
         design:\n  full_factorial:\n    speed_rpm: {min: 1000, max: 2000, levels: 3}\n",
    );
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    ok(&sweep(&["plot", s(&out)]));
    let figs = out.join("figures");
    let curve = figure(&figs, "response-curve");
    assert!(curve.contains("reducer_torsion_deg [°]"));
    // the engine's columns decide the other two
    let part = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "parquet"))
        .unwrap();
    let t = read_table(&part);
    let has = |c: &str| t.column_by_name(c).is_some();
    if !has("poincare_dtheta_p_rad_s") {
        no_figure(&figs, "bifurcation");
    }
    // one variable: never an instability chart
    no_figure(&figs, "stability-map");
}
