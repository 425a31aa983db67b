//! `sweep optimize` as a user runs it: the files a run writes, determinism, NSGA-II's Pareto
//! front, and clear errors (exit code 2, the field named, nothing written) for bad files.

mod common;

use std::path::Path;
use std::process::Output;

use common::{
    assert_clear_error, f64_column, ok, read_json, read_table, s, stderr, str_column, sweep,
    sweep_out, u64_column, unit_of, write,
};

/// The periodic steady state with its defaults: a point costs a few periods, so a whole run
/// takes a fraction of a second.
const SHORT: &str = "simulation: {dt_s: 1.0e-5}\n";

/// Writes `text` to `dir/name` and runs `sweep optimize` on it with `--out dir/out` and `extra`.
fn optimize(dir: &Path, name: &str, text: &str, out: &str, extra: &[&str]) -> Output {
    sweep_out("optimize", &write(dir, name, text), &dir.join(out), extra)
}

/// A failed run: exit code 2, every needle in the message, no panic, nothing written.
fn assert_config_error(o: &Output, out: &Path, needles: &[&str]) {
    assert_clear_error(o, needles);
    assert!(!out.exists(), "{} was written", out.display());
}

#[test]
fn small_paper_run_writes_generations_and_best_and_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("algorithm: paper\npopulation: 8\ngenerations: 3\nseed: 11\n{SHORT}");
    let o = optimize(dir.path(), "small.yaml", &text, "a", &["--quiet"]);
    ok(&o);
    assert!(
        !stderr(&o).contains("generation "),
        "--quiet prints no progress"
    );

    // points/generations.parquet, alone in its folder: population × generations rows.
    let t = read_table(&dir.path().join("a/points/generations.parquet"));
    assert_eq!(
        std::fs::read_dir(dir.path().join("a/points"))
            .unwrap()
            .count(),
        1
    );
    assert_eq!(t.num_rows(), 8 * 3);
    let generation = u64_column(&t, "generation");
    assert_eq!(generation.value(0), 0);
    assert_eq!(generation.value(23), 2);
    for name in [
        "candidate",
        "flywheel_inertia_kgm2",
        "support_span_mm",
        "axis_offset_mm",
        "backlash_mm",
        "reducer_torsion_deg",
        "reducer_planar_m",
        "support_accel_rms_ms2",
        "reducer_torsion_deg_rel",
        "fitness",
        "status",
        "origin",
    ] {
        assert!(t.column_by_name(name).is_some(), "column {name}");
    }
    assert_eq!(unit_of(&t, "flywheel_inertia_kgm2"), Some("kg·m²"));
    assert_eq!(unit_of(&t, "reducer_planar_m"), Some("m"));
    let span = f64_column(&t, "support_span_mm");
    assert!((0..span.len()).all(|i| (40.0..=120.0).contains(&span.value(i))));
    let origin = str_column(&t, "origin");
    assert_eq!(origin.value(0), "initial");
    assert_eq!(origin.value(8), "elite");

    // best.json: the best at most the baseline, whose fitness is 1 by construction.
    let best = read_json(&dir.path().join("a/best.json"));
    for key in ["baseline", "best"] {
        for sub in ["variables", "measures", "fitness"] {
            assert!(!best[key][sub].is_null(), "{key}.{sub}");
        }
    }
    for key in [
        "reduction_percent",
        "generations",
        "converged_at_generation",
        "wall_time_s",
        "stop_reason",
        "config",
        "engine_version",
    ] {
        assert!(!best[key].is_null(), "{key}");
    }
    let baseline_fitness = best["baseline"]["fitness"].as_f64().unwrap();
    assert!((baseline_fitness - 1.0).abs() < 1e-12);
    let best_fitness = best["best"]["fitness"].as_f64().unwrap();
    assert!(best_fitness <= baseline_fitness, "{best_fitness}");
    assert_eq!(best["generations"], 3);
    assert_eq!(best["baseline"]["variables"]["support_span_mm"], 82.5);
    assert!(best["best"]["measures"][0]["reducer_torsion_deg"].is_f64());
    let fitness = f64_column(&t, "fitness");
    let min = (0..fitness.len())
        .map(|i| fitness.value(i))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(min, best_fitness);

    // Same seed, same result.
    let o = optimize(dir.path(), "small.yaml", &text, "b", &["--quiet"]);
    ok(&o);
    let again = read_json(&dir.path().join("b/best.json"));
    assert_eq!(best["best"]["variables"], again["best"]["variables"]);
    assert_eq!(best["best"]["fitness"], again["best"]["fitness"]);

    // An existing non-empty output directory is refused without --force.
    let o = optimize(dir.path(), "small.yaml", &text, "a", &["--quiet"]);
    assert_clear_error(&o, &["--force"]);
    ok(&optimize(
        dir.path(),
        "small.yaml",
        &text,
        "a",
        &["--quiet", "--force"],
    ));
}

#[test]
fn nsga2_writes_the_pareto_front_over_two_operating_points() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "algorithm: nsga2\npopulation: 8\ngenerations: 3\nseed: 3\ncombine: worst\n\
         objectives:\n  reducer_torsion_deg: 1\n  support_accel_rms_ms2: 1\n\
         operating_points:\n  - {{torque_nm: 50, speed_rpm: 1500}}\n  - {{torque_nm: 30, speed_rpm: 1500}}\n{SHORT}"
    );
    let o = optimize(dir.path(), "nsga.yaml", &text, "n", &[]);
    ok(&o);
    assert!(stderr(&o).contains("generation    2"), "{}", stderr(&o));

    let t = read_table(&dir.path().join("n/points/generations.parquet"));
    assert_eq!(t.num_rows(), 8 * 3);
    for name in [
        "reducer_torsion_deg_op0",
        "reducer_torsion_deg_op1",
        "support_accel_rms_ms2_op1",
        "support_accel_rms_ms2_rel",
        "rank",
        "crowding",
    ] {
        assert!(t.column_by_name(name).is_some(), "column {name}");
    }
    let pareto = read_table(&dir.path().join("n/pareto.parquet"));
    assert!(pareto.num_rows() >= 1);
    assert!(pareto.column_by_name("point").is_some());

    let best = read_json(&dir.path().join("n/best.json"));
    assert_eq!(best["algorithm"], "nsga2");
    assert_eq!(best["best"]["measures"].as_array().unwrap().len(), 2);
    assert_eq!(
        best["best"]["measures"][1]["operating_point"]["torque_nm"],
        30.0
    );
    assert!(best["best"]["fitness"].as_f64().unwrap() <= 1.0 + 1e-12);
    // The best is on the front.
    let fitness = f64_column(&pareto, "fitness");
    let min = (0..fitness.len())
        .map(|i| fitness.value(i))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(best["best"]["fitness"].as_f64().unwrap(), min);
}

#[test]
fn bad_files_fail_with_the_field_named_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 6] = [
        (
            "population: 8\npopulaton: 8\n",
            &["populaton", "did you mean `population`", "line 2"],
        ),
        (
            "variables:\n  flywheel_inertia: [0.1, 0.3]\n",
            &["flywheel_inertia", "flywheel_inertia_kgm2", "line 2"],
        ),
        (
            "variables:\n  backlash_mm: [-0.1, 0.2]\n",
            &["variables.backlash_mm", "lower bound", "line 2"],
        ),
        (
            "variables:\n  support_span_mm: [40, 700]\n",
            &[
                "variables.support_span_mm",
                "upper bound",
                "intermediate_shaft_length_mm",
            ],
        ),
        (
            "objectives:\n  reducer_torsion: 1\n",
            &["reducer_torsion_deg", "line 2"],
        ),
        (
            "simulation:\n  window: 0.1\n",
            &["simulation", "did you mean `window_s`", "line 2"],
        ),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("out{i}"));
        let o = optimize(dir.path(), "bad.yaml", text, &format!("out{i}"), &[]);
        assert_config_error(&o, &out, needles);
    }
    let o = sweep(&["optimize", s(&dir.path().join("missing.yaml"))]);
    assert_clear_error(&o, &["missing.yaml"]);
}

#[test]
fn a_baseline_that_does_not_settle_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ns");
    let o = optimize(
        dir.path(),
        "ns.yaml",
        // from the initial condition (the default start settles the baseline in one period)
        "simulation: {max_settle_periods: 2, harmonic_start: 0}\n",
        "ns",
        &[],
    );
    assert_config_error(
        &o,
        &out,
        &[
            "baseline design",
            "not settled",
            "max_settle_periods = 2",
            "raise",
        ],
    );
}

#[test]
fn bad_periodic_settings_fail_with_the_field_named_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 5] = [
        (
            "simulation: {steady_tol: 1.5}\n",
            &["simulation.steady_tol", "(0, 1)"],
        ),
        (
            "simulation:\n  window_periods: 0\n",
            &["simulation.window_periods", "line 2"],
        ),
        (
            "simulation: {max_settle_periods: 0}\n",
            &["simulation.max_settle_periods"],
        ),
        (
            "base: {fluct_order: 0.3}\n",
            &["fluct_order", "common period"],
        ),
        (
            "variables:\n  max_settle_periods: [1, 10]\n",
            &["variables.max_settle_periods"],
        ),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("p{i}"));
        let o = optimize(dir.path(), "bad.yaml", text, &format!("p{i}"), &[]);
        assert_config_error(&o, &out, needles);
    }
}

#[test]
fn an_objective_that_is_zero_at_the_baseline_is_a_clear_error() {
    // Normalisation divides by the baseline's value: no back-flank contact at the baseline.
    let dir = tempfile::tempdir().unwrap();
    let text = format!("objectives:\n  backside_contact_frac: 1\n{SHORT}");
    let out = dir.path().join("z");
    let o = optimize(dir.path(), "zero.yaml", &text, "z", &[]);
    assert_config_error(&o, &out, &["backside_contact_frac", "normalise"]);
}

/// An optimisation folder of the flat layout (drivesweep 0.1: `generations.parquet` beside
/// `best.json`) is refused by `plot` and `report` with how to convert it; `--force` replaces
/// it with the new layout and removes the flat table.
#[test]
fn a_flat_optimisation_folder_is_refused_with_how_to_convert_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("algorithm: paper\npopulation: 6\ngenerations: 2\nseed: 3\n{SHORT}");
    ok(&optimize(dir.path(), "o.yaml", &text, "o", &["--quiet"]));
    let out = dir.path().join("o");
    std::fs::rename(
        out.join("points/generations.parquet"),
        out.join("generations.parquet"),
    )
    .unwrap();
    std::fs::remove_dir(out.join("points")).unwrap();
    for cmd in ["plot", "report"] {
        assert_clear_error(
            &sweep(&[cmd, s(&out)]),
            &[
                "flat layout",
                "mkdir",
                "mv",
                "generations.parquet",
                "points",
            ],
        );
    }
    ok(&optimize(
        dir.path(),
        "o.yaml",
        &text,
        "o",
        &["--quiet", "--force"],
    ));
    assert!(!out.join("generations.parquet").exists());
    assert!(out.join("points/generations.parquet").is_file());
    ok(&sweep(&["plot", s(&out)]));
}
