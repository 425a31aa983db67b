//! `sweep sensitivity`, `sweep plot` and `sweep report` as a user runs them, on small, short
//! runs of `sweep simulate --out`, `sweep run` and `sweep optimize`: the files exist, PNGs have
//! the PNG signature, SVGs look like SVG, the report is self-contained, and a folder that is
//! none of the three is a clear error (exit code 2).

mod common;

use std::path::{Path, PathBuf};

use common::{
    assert_clear_error, f64_column, ok, read_table, s, stderr, str_column, sweep, sweep_out,
    u64_column, write, SMALL,
};

/// A PNG file: the signature and a non-empty image header.
fn assert_png(p: &Path) {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(bytes.len() > 100, "{} is tiny", p.display());
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        p.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert!(w > 0 && h > 0, "{}: {w}×{h}", p.display());
}

/// An SVG file: an `<svg` root, closed, with balanced `<text>` elements.
fn assert_svg(p: &Path) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(text.contains("<svg"), "{}: no <svg", p.display());
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{}: not closed",
        p.display()
    );
    assert_eq!(
        text.matches("<text").count(),
        text.matches("</text>").count(),
        "{}",
        p.display()
    );
}

/// Both files of each stem exist and look right.
fn assert_figures(dir: &Path, stems: &[&str]) {
    for stem in stems {
        assert_png(&dir.join(format!("{stem}.png")));
        assert_svg(&dir.join(format!("{stem}.svg")));
    }
}

/// The report: one page, no external reference, every image a data: URI.
fn assert_report(dir: &Path, needles: &[&str]) {
    ok(&sweep(&["report", s(dir)]));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    let imgs = html.matches("<img ").count();
    assert!(imgs > 0, "no figure embedded");
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), imgs);
    for bad in ["http://", "https://", "<link", "<script"] {
        assert!(!html.contains(bad), "external reference {bad}");
    }
    for n in needles {
        assert!(html.contains(n), "`{n}` missing from the report");
    }
}

#[test]
fn simulate_folder_gets_time_histories_and_spectra() {
    let tmp = tempfile::tempdir().unwrap();
    // the periodic mode (its window, one period, from t = 0) and the fixed mode (every step,
    // the settling cut off by the plot)
    let fixed = [
        "--set",
        "periodic_steady_state=false",
        "--set",
        "settle_s=0.02",
        "--set",
        "window_s=0.04",
    ];
    for (name, mode) in [("periodic", &[][..]), ("fixed", &fixed[..])] {
        let out = tmp.path().join(name);
        let mut args = vec!["simulate", "--every", "2", "--out", s(&out)];
        args.extend(mode);
        ok(&sweep(&args));
        let stdout = ok(&sweep(&["plot", s(&out)]));
        assert!(stdout.contains("spectra.png"), "{name}: {stdout}");
        assert_figures(
            &out.join("figures"),
            &["support-acceleration", "torsion-mesh-force", "spectra"],
        );
        let svg = std::fs::read_to_string(out.join("figures/spectra.svg")).unwrap();
        assert!(svg.contains("frequency [Hz]"), "{name}: axis label missing");
        assert!(svg.contains("10×"), "{name}: mesh order not marked");
        assert_report(&out, &["measures.json", "spectra", "set_steps"]);
    }
}

/// A Sobol/Saltelli sweep of three variables, short windows.
fn saltelli_sweep(tmp: &Path) -> PathBuf {
    let out = tmp.join("sobol");
    let file = write(
        tmp,
        "sobol.yaml",
        "name: sobol\nseed: 0\nsimulation: {dt_s: 1.0e-5}\n\
         design:\n  sobol:\n    samples: 32\n    saltelli: true\n    variables:\n      \
         flywheel_inertia_kgm2: {min: 0.1, max: 0.3}\n      support_span_mm: {min: 40, max: 120}\n      \
         backlash_mm: {min: 0.1, max: 0.2}\n\
         output: {part_points: 50}\n",
    );
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    out
}

#[test]
fn sensitivity_of_a_saltelli_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let out = saltelli_sweep(tmp.path());
    let stdout = ok(&sweep(&["sensitivity", s(&out), "--resamples", "200"]));
    assert!(stdout.contains("support_span_mm"), "{stdout}");
    assert_figures(&out, &["sensitivity"]);
    let t = read_table(&out.join("sensitivity.parquet"));
    let measure = str_column(&t, "measure");
    let variable = str_column(&t, "variable");
    let st = f64_column(&t, "ST");
    let blocks = u64_column(&t, "blocks");
    for n in ["S1", "S1_lo", "S1_hi", "ST_lo", "ST_hi"] {
        assert!(t.column_by_name(n).is_some(), "column {n}");
    }
    let rows = t.num_rows();
    let mut support = None;
    for r in 0..rows {
        assert_eq!(blocks.value(r), 32);
        if measure.value(r) == "support_accel_rms_ms2" && variable.value(r) == "support_span_mm" {
            support = Some(st.value(r));
        }
    }
    assert_eq!(rows, 12 * 3);
    // the support span drives the support's acceleration (docs/model.md §6)
    let st = support.expect("row present");
    assert!(st > 0.5, "ST = {st}");
    // the same seed gives the same file
    let first = std::fs::read(out.join("sensitivity.parquet")).unwrap();
    ok(&sweep(&["sensitivity", s(&out), "--resamples", "200"]));
    assert_eq!(
        first,
        std::fs::read(out.join("sensitivity.parquet")).unwrap()
    );
}

#[test]
fn sweep_dataset_gets_main_effects_and_scatter_matrix() {
    let tmp = tempfile::tempdir().unwrap();
    let out = saltelli_sweep(tmp.path());
    ok(&sweep(&[
        "plot",
        s(&out),
        "--measure",
        "support_accel_rms_ms2",
    ]));
    let figs = out.join("figures");
    assert_figures(
        &figs,
        &[
            "main-effects-reducer_torsion_deg",
            "main-effects-support_accel_rms_ms2",
            "scatter-matrix",
        ],
    );
    let svg = std::fs::read_to_string(figs.join("main-effects-reducer_torsion_deg.svg")).unwrap();
    assert!(
        svg.contains("support_span_mm [mm]"),
        "axis with unit missing"
    );
    assert_report(&out, &["sweep.yaml", "Best designs", "point_id"]);

    // an unknown measure is a clear error
    let o = sweep(&["plot", s(&out), "--measure", "torsion"]);
    assert_clear_error(&o, &["reducer_torsion_deg"]);
}

/// The cells of the report's best-designs table, row by row (header first), as text.
fn best_designs_table(html: &str) -> Vec<Vec<String>> {
    let start = html
        .find("<h2>Best designs")
        .expect("no best-designs table");
    let table = &html[start..start + html[start..].find("</table>").unwrap()];
    table
        .split("<tr>")
        .skip(1)
        .map(|row| {
            row.split("</td>")
                .flat_map(|c| c.split("</th>"))
                .filter_map(|c| c.rsplit_once('>').map(|(_, text)| text.to_string()))
                .filter(|c| !c.trim().is_empty())
                .collect()
        })
        .collect()
}

/// Regression: the table printed `4.000000e1` for 40 mm and did not say that its rows tied
/// on the ranking measure (the six-point sweep's backlash pairs give the same torsion).
#[test]
fn best_designs_table_shows_units_four_figures_and_ties() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("small");
    let file = write(tmp.path(), "small.yaml", SMALL);
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    assert_report(
        &out,
        &["Ranked by <code>reducer_torsion_deg</code>, smallest first, then by <code>reducer_planar_m</code>"],
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let rows = best_designs_table(&html);
    let header = &rows[0];
    assert_eq!(
        header[..4],
        [
            "rank",
            "point_id",
            "flywheel_inertia_kgm2 [kg·m²]",
            "backlash_mm [mm]"
        ]
    );
    assert!(
        header.contains(&"reducer_torsion_deg [°]".to_string()),
        "{header:?}"
    );
    assert_eq!(rows.len(), 7, "{rows:?}");
    for r in &rows[1..] {
        assert_eq!(r.len(), header.len(), "{r:?}");
        // plain numbers in the usual range, never a six-decimal mantissa
        assert!(["0.1", "0.2", "0.3"].contains(&r[2].as_str()), "{r:?}");
        assert!(["0.1", "0.2"].contains(&r[3].as_str()), "{r:?}");
        for c in &r[2..] {
            assert!(!c.contains("00000"), "{c} in {r:?}");
            let mantissa = c
                .split('e')
                .next()
                .unwrap()
                .trim_start_matches('-')
                .replace('.', "");
            let figures = mantissa.trim_start_matches('0').trim_end_matches('0');
            assert!(
                figures.len() <= 4,
                "{c} has more than 4 significant figures"
            );
        }
    }
    // backlash leaves the torsion unchanged: pairs of equal ranks, the larger inertia first
    let ranks: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(ranks, ["=1", "=1", "=3", "=3", "=5", "=5"]);
    assert_eq!(rows[1][2], "0.3");
    assert_eq!(rows[1][4], rows[2][4]);
    assert!(html.contains("A rank marked <code>=</code> ties"));
}

#[test]
fn speed_sweep_gets_a_run_up_curve() {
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
    assert_figures(
        &out.join("figures"),
        &["run-up", "main-effects-mesh_force_amp_n"],
    );
    // a factorial sweep is not a Saltelli design
    assert_clear_error(&sweep(&["sensitivity", s(&out)]), &["saltelli"]);
}

#[test]
fn optimisations_get_fitness_comparison_and_pareto_figures() {
    let tmp = tempfile::tempdir().unwrap();
    for (algo, extra) in [("paper", ""), ("nsga2", "")] {
        let out = tmp.path().join(algo);
        let file = write(
            tmp.path(),
            &format!("{algo}.yaml"),
            &format!(
                "algorithm: {algo}\npopulation: 4\ngenerations: 2\nseed: 5\n{extra}\
                 simulation: {{steady_tol: 1.0e-6}}\n"
            ),
        );
        ok(&sweep_out("optimize", &file, &out, &["--quiet"]));
        ok(&sweep(&["plot", s(&out)]));
        assert_figures(&out.join("figures"), &["fitness", "baseline-vs-optimum"]);
        if algo == "nsga2" {
            assert_figures(&out.join("figures"), &["pareto"]);
        }
        assert_report(
            &out,
            &[
                "Best design against the baseline",
                "fitness",
                "support_span_mm [mm]",
            ],
        );
    }
    // The paper GA run again over the NSGA-II folder: no Pareto front, figure or report of
    // the NSGA-II run is left to pass for the new one.
    let out = tmp.path().join("nsga2");
    ok(&sweep_out(
        "optimize",
        &tmp.path().join("paper.yaml"),
        &out,
        &["--force", "--quiet"],
    ));
    for gone in [
        "pareto.parquet",
        "report.html",
        "figures/pareto.png",
        "figures/fitness.png",
    ] {
        assert!(!out.join(gone).exists(), "{gone} left behind");
    }
}

#[test]
fn a_folder_that_is_no_result_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("notes.txt"), "hello").unwrap();
    for cmd in ["plot", "report", "sensitivity"] {
        let o = sweep(&[cmd, s(tmp.path())]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains("not a"), "{cmd}: {err}");
    }
    assert!(!tmp.path().join("figures").exists());
    let o = sweep(&["plot", s(&tmp.path().join("missing"))]);
    assert_eq!(o.status.code(), Some(2));
}

/// Every row of a dataset's parts: (variables' values, measure `m`), read directly.
fn rows(dir: &Path, vars: &[&str], m: &str) -> Vec<(Vec<f64>, f64)> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(dir.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("part-") && n.ends_with(".parquet")
        })
        .collect();
    parts.sort();
    let mut out = Vec::new();
    for p in parts {
        let t = read_table(&p);
        let xs: Vec<&arrow::array::Float64Array> = vars.iter().map(|v| f64_column(&t, v)).collect();
        let y = f64_column(&t, m);
        for r in 0..t.num_rows() {
            out.push((xs.iter().map(|c| c.value(r)).collect(), y.value(r)));
        }
    }
    out
}

#[test]
fn factorial_two_way_means_equal_a_direct_group_by() {
    // 3 × 2 × 2 levels over three parts of 5 points: the streaming aggregation of
    // `sweep plot` against means computed here from every row.
    let tmp = tempfile::tempdir().unwrap();
    let file = write(
        tmp.path(),
        "f.yaml",
        "name: f\nseed: 1\nsimulation: {dt_s: 1.0e-5}\n\
         design:\n  full_factorial:\n    \
         flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}\n    \
         backlash_mm: {values: [0.1, 0.2]}\n    \
         shaft_damping_ratio: {min: 0.01, max: 0.05, levels: 2}\n\
         output: {part_points: 5}\n",
    );
    let out = tmp.path().join("f");
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    let vars = [
        "flywheel_inertia_kgm2",
        "backlash_mm",
        "shaft_damping_ratio",
    ];
    let m = "reducer_torsion_deg";
    let mi = drivesweep_sweep::check_measure(m).unwrap();
    let agg = drivesweep_sweep::aggregate_sweep(&out, 1000, mi).unwrap();
    let data = rows(&out, &vars, m);
    assert_eq!(data.len(), 12);
    assert_eq!(agg.rows, 12);
    assert_eq!(agg.pair_sums.len(), 3, "every pair of three variables");
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
    for p in &agg.pair_sums {
        let (i, j) = p.vars;
        let cells = p.means(&agg.effects);
        let levels = agg.effects[i].x.len() * agg.effects[j].x.len();
        assert_eq!(cells.len(), levels, "{:?}", p.vars);
        for (xi, xj, mean) in cells {
            let hits: Vec<f64> = data
                .iter()
                .filter(|(x, _)| x[i] == xi && x[j] == xj)
                .map(|(_, y)| *y)
                .collect();
            // the other variable's levels: 12 points / (levels of i × levels of j)
            assert_eq!(hits.len(), 12 / levels);
            let direct = hits.iter().sum::<f64>() / hits.len() as f64;
            assert!(
                close(mean, direct),
                "{:?} ({xi}, {xj}): {mean} vs {direct}",
                p.vars
            );
        }
    }
    for (k, e) in agg.effects.iter().enumerate() {
        for (x, mean) in e.means(mi) {
            let hits: Vec<f64> = data
                .iter()
                .filter(|(v, _)| v[k] == x)
                .map(|(_, y)| *y)
                .collect();
            let direct = hits.iter().sum::<f64>() / hits.len() as f64;
            assert!(close(mean, direct), "{}: {mean} vs {direct}", vars[k]);
        }
    }
    // the scatter-matrix of a factorial is drawn from these cells
    ok(&sweep(&["plot", s(&out)]));
    assert_figures(&out.join("figures"), &["scatter-matrix"]);
}
