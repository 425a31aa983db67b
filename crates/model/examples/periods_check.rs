//! The steady-state search on the hard points of `crates/model/tests/data/hard_points.json`
//! and on early stops: per point its status, periods, steady_error and true error, to compare
//! one solver against another (issue 26: fewer periods per answer).
//!
//! `cargo run --release -p drivesweep-model --example periods_check -- hard [MAX_PERIODS]`
//! `cargo run --release -p drivesweep-model --example periods_check -- early`
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{simulate, Case, MEASURE_NAMES};
use rayon::prelude::*;
use serde_json::Value;

fn error(m: &[f64; 12], truth: &[f64; 12]) -> f64 {
    STEADY_MEASURES
        .iter()
        .filter(|&&i| truth[i] != 0.0)
        .map(|&i| ((m[i] - truth[i]) / truth[i]).abs())
        .fold(0.0, f64::max)
}

fn case(settings: &[(&str, f64)]) -> Case {
    let mut c = Case::default();
    for (name, value) in settings {
        c.set(name, *value).unwrap();
    }
    c.validate().unwrap();
    c
}

fn hard(max: Option<f64>) {
    let text = include_str!("../tests/data/hard_points.json");
    let list: Vec<Value> = serde_json::from_str(text).unwrap();
    let rows: Vec<String> = list
        .par_iter()
        .map(|v| {
            let mut c = Case::default();
            for (k, x) in v["overrides"].as_object().unwrap() {
                c.set(k, x.as_f64().unwrap()).unwrap();
            }
            if let Some(max) = max {
                c.simulation.max_settle_periods = max;
            }
            let truth: Option<[f64; 12]> = v["truth"]
                .as_object()
                .map(|t| std::array::from_fn(|i| t[MEASURE_NAMES[i]].as_f64().unwrap()));
            let o = simulate(&c.params, &c.simulation).unwrap();
            let err = match (truth, o.measures) {
                (Some(t), Some(m)) => error(&m.to_array(), &t),
                _ => f64::NAN,
            };
            let e = o.info.steady_error.unwrap_or(f64::NAN);
            format!(
                "{:28} {:>6} n={:<3} {:>14} n={:<4} periods {:5} est {:9.2e} true {:9.2e}{}",
                v["name"].as_str().unwrap(),
                v["label"].as_str().unwrap(),
                v["period_multiple"].as_u64().unwrap_or(0),
                o.status.as_str(),
                o.info.period_multiple.unwrap_or(0),
                o.info.set_steps
                    / drivesweep_model::Period::of(&c.params, c.simulation.dt_s)
                        .unwrap()
                        .steps,
                e,
                err,
                if o.status.as_str() == "ok" && err > e.max(1e-8) {
                    "  BELOW"
                } else {
                    ""
                }
            )
        })
        .collect();
    for r in rows {
        println!("{r}");
    }
}

/// Early stops (max_settle_periods 1…8 at a tolerance never reached) on damping corners and
/// speeds: the estimate against the error to a tightly settled orbit.
fn early() {
    let corners = [
        (0.005, 0.03, 1500.0),
        (0.005, 0.17, 2500.0),
        (0.02, 0.07, 1100.0),
        (0.075, 0.03, 1500.0),
        (0.075, 0.17, 3000.0),
        (0.04, 0.1, 1500.0),
        (0.005, 0.03, 1000.0),
        (0.005, 0.03, 4000.0),
        (0.04, 0.1, 4000.0),
    ];
    let rows: Vec<String> = corners
        .par_iter()
        .map(|&(shaft, mesh, rpm)| {
            let c = case(&[
                ("shaft_damping_ratio", shaft),
                ("mesh_damping_ratio", mesh),
                ("speed_rpm", rpm),
            ]);
            let mut q = c.simulation;
            q.steady_tol = 1e-13;
            q.max_settle_periods = 200.0;
            let truth = simulate(&c.params, &q)
                .unwrap()
                .measures
                .unwrap()
                .to_array();
            let mut out = format!("shaft {shaft} mesh {mesh} {rpm} rpm:");
            for max in 1..=8 {
                q.steady_tol = 1e-14;
                q.max_settle_periods = f64::from(max);
                let o = simulate(&c.params, &q).unwrap();
                let err = error(&o.measures.unwrap().to_array(), &truth);
                let est = o.info.steady_error.unwrap();
                out += &format!(
                    "\n  {max}: est {est:9.2e} true {err:9.2e} ratio {:8.2}{}",
                    est / err,
                    if est < err - 1e-12 { "  BELOW" } else { "" }
                );
            }
            let normal = simulate(&c.params, &c.simulation).unwrap();
            out += &format!(
                "\n  default tol: {} periods, est {:.2e}, true {:.2e}",
                normal.info.settle_periods.unwrap() + 1,
                normal.info.steady_error.unwrap(),
                error(&normal.measures.unwrap().to_array(), &truth)
            );
            out
        })
        .collect();
    for r in rows {
        println!("{r}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("hard") => hard(args.get(1).map(|v| v.parse().unwrap())),
        Some("early") => early(),
        _ => eprintln!("usage: periods_check hard [MAX_PERIODS] | early"),
    }
}
