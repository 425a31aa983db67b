//! The convergence study of the README: the error of each measure against the true orbit
//! (the periodic steady state at dt_s = 1.25e-6, settled to 1e-11) for dt_s of 1e-5, 2e-5 and
//! 4e-5 s and for windows of 1, 2, 5 and 10 periods.
//!
//! `cargo run --release --example convergence_study`
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{simulate, Params, Simulation, MEASURE_NAMES};

fn run(p: &Params, dt: f64, windows: f64) -> [f64; 12] {
    let sim = Simulation {
        dt_s: dt,
        window_periods: windows,
        steady_tol: 1e-11,
        max_settle_periods: 200.0,
        ..Simulation::default()
    };
    simulate(p, &sim).unwrap().measures.unwrap().to_array()
}

/// The largest relative error over the measures steady_error covers, and which measure.
fn worst(m: &[f64; 12], truth: &[f64; 12]) -> (f64, &'static str) {
    STEADY_MEASURES
        .iter()
        .map(|&i| ((m[i] - truth[i]).abs() / truth[i].abs(), MEASURE_NAMES[i]))
        .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a })
}

fn main() {
    let cases: Vec<(&str, Vec<(&str, f64)>)> = vec![
        ("defaults (1500 rpm)", vec![]),
        (
            "shaft 0.005, mesh 0.03",
            vec![("shaft_damping_ratio", 0.005), ("mesh_damping_ratio", 0.03)],
        ),
        ("3000 rpm", vec![("speed_rpm", 3000.0)]),
    ];
    println!("| case | dt_s = 1e-5 | 2e-5 | 4e-5 | 1e-5, 2 periods | 5 periods | 10 periods |");
    println!("|---|---|---|---|---|---|---|");
    for (name, settings) in cases {
        let mut p = Params::default();
        for (k, v) in settings {
            p.set(k, v).unwrap();
        }
        let truth = run(&p, 1.25e-6, 1.0);
        let mut row = format!("| {name} |");
        for dt in [1e-5, 2e-5, 4e-5] {
            let (e, m) = worst(&run(&p, dt, 1.0), &truth);
            row += &format!(" {e:.1e} ({m}) |");
        }
        let one = run(&p, 1e-5, 1.0);
        for w in [2.0, 5.0, 10.0] {
            let (e, _) = worst(&run(&p, 1e-5, w), &one);
            row += &format!(" {e:.0e} |");
        }
        println!("{row}");
    }
}
