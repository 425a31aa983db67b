//! The hard points of issue 24 against truths settled independently (crates/model/tests/data/
//! hard_points.json: 90 s or more of plain settling on the Poincaré map, with the period-n
//! test, the 0-1 test and Lyapunov exponents of crates/model/examples/hard_points.rs): rattle
//! with tooth separation, subharmonics and chaos. Every `ok` point must lie within its
//! steady_error of the orbit, subharmonics must carry their n, and the batch must make the
//! scalar run's decisions.

use drivesweep_model::batch::{simulate_batch, BatchOptions};
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{simulate, Case, Status, MEASURE_NAMES};
use rayon::prelude::*;
use serde_json::Value;

/// One kept case: its name, label, period multiple, case and truth (periodic ones).
struct Hard {
    name: String,
    label: String,
    n: Option<u32>,
    case: Case,
    truth: Option<[f64; 12]>,
}

fn hard_points() -> Vec<Hard> {
    let text = include_str!("data/hard_points.json");
    let list: Vec<Value> = serde_json::from_str(text).unwrap();
    list.iter()
        .map(|v| {
            let mut case = Case::default();
            for (k, x) in v["overrides"].as_object().unwrap() {
                case.set(k, x.as_f64().unwrap()).unwrap();
            }
            let truth = v["truth"]
                .as_object()
                .map(|t| std::array::from_fn(|i| t[MEASURE_NAMES[i]].as_f64().unwrap()));
            Hard {
                name: v["name"].as_str().unwrap().to_string(),
                label: v["label"].as_str().unwrap().to_string(),
                n: v["period_multiple"].as_u64().map(|n| n as u32),
                case,
                truth,
            }
        })
        .collect()
}

/// The largest relative error of the steady measures against the truth.
fn error(m: &[f64; 12], truth: &[f64; 12]) -> f64 {
    STEADY_MEASURES
        .iter()
        .filter(|&&i| truth[i] != 0.0)
        .map(|&i| ((m[i] - truth[i]) / truth[i]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn every_settled_hard_point_is_within_its_steady_error_of_its_orbit() {
    let cases: Vec<Hard> = hard_points()
        .into_iter()
        .filter(|h| h.label == "period")
        .collect();
    assert!(cases.len() >= 12, "{}", cases.len());
    // (name, true n, status, reported n, steady_error, true error)
    type Row = (String, Option<u32>, Status, Option<u32>, f64, f64);
    let results: Vec<Row> = cases
        .par_iter()
        .map(|h| {
            let o = simulate(&h.case.params, &h.case.simulation).unwrap();
            let m = o.measures.unwrap().to_array();
            let err = error(&m, h.truth.as_ref().unwrap());
            (
                h.name.clone(),
                h.n,
                o.status,
                o.info.period_multiple,
                o.info.steady_error.unwrap(),
                err,
            )
        })
        .collect();
    let mut settled = 0;
    for (name, n, status, multiple, estimate, err) in &results {
        if *status != Status::Ok {
            // an undecided point is allowed; a wrong motion label is not
            assert!(
                matches!(status, Status::NotSettled | Status::Chaotic),
                "{name}: {status:?}"
            );
            continue;
        }
        settled += 1;
        assert_eq!(multiple, n, "{name}: the orbit's period multiple");
        assert!(
            *err <= estimate.max(1e-8),
            "{name}: steady_error {estimate:e} below the true error {err:e}"
        );
    }
    let periodic1 = results.iter().filter(|r| r.1 == Some(1)).count();
    let settled1 = results
        .iter()
        .filter(|r| r.1 == Some(1) && r.2 == Status::Ok)
        .count();
    assert!(
        settled1 * 8 >= periodic1 * 6,
        "{settled1} of {periodic1} period-1 rattle points settle"
    );
    let subharmonics = results.iter().filter(|r| r.1 > Some(1)).count();
    assert!(
        (settled - settled1) * 2 >= subharmonics,
        "{} of {subharmonics} subharmonics settle",
        settled - settled1
    );
}

#[test]
fn chaotic_and_quasi_periodic_hard_points_get_their_labels() {
    // qp_z005_t5_ta34_3000 is left out: from the engine's path it reaches a stable period-7
    // orbit (it repeats to rounding for 2000 more periods), which coexists with the invariant
    // circle plain settling from the start reaches.
    let cases: Vec<Hard> = hard_points()
        .into_iter()
        .filter(|h| h.label == "chaotic" || h.name == "qp_z005_t5_ta20_4000")
        .collect();
    assert!(cases.len() >= 6);
    let labels: Vec<(String, Status, Option<u32>)> = cases
        .par_iter()
        .map(|h| {
            let o = simulate(&h.case.params, &h.case.simulation).unwrap();
            (h.name.clone(), o.status, o.info.settle_periods)
        })
        .collect();
    for (name, status, periods) in labels {
        let want = if name.starts_with("qp") {
            Status::QuasiPeriodic
        } else {
            Status::Chaotic
        };
        assert_eq!(status, want, "{name}");
        // decided well before max_settle_periods (2000)
        assert!(periods.unwrap() < 1000, "{name}: {periods:?}");
    }
}

#[test]
fn the_batch_makes_the_scalar_runs_decisions_on_hard_points() {
    let all = hard_points();
    // every case within 300 periods; the whole search on the quicker ones
    let quick = [
        "issue_example",
        "rattle_z005_t10_ta10_4000",
        "sweep_t5_ta20_b01_4000",
    ];
    for max in [300.0, 2000.0] {
        let cases: Vec<&Hard> = all
            .iter()
            .filter(|h| max < 1000.0 || quick.contains(&h.name.as_str()))
            .collect();
        let mut sim = cases[0].case.simulation;
        sim.max_settle_periods = max;
        let sets: Vec<_> = cases.iter().map(|h| h.case.params).collect();
        let batch = simulate_batch(&sets, &sim, &BatchOptions::default()).unwrap();
        let scalar: Vec<_> = sets
            .par_iter()
            .map(|p| simulate(p, &sim).unwrap())
            .collect();
        for ((h, b), s) in cases.iter().zip(&batch).zip(&scalar) {
            assert_eq!(b.status, s.status, "{} at {max}", h.name);
            assert_eq!(b.info, s.info, "{} at {max}", h.name);
            // bitwise: the scalar path runs the lanes' own elementary functions
            assert_eq!(b.measures, s.measures, "{} at {max}", h.name);
        }
    }
}
