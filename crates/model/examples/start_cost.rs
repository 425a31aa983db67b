//! The cost of the steady-state search's start per point (docs/model.md §7b, *The start*): the
//! preconditioner with the harmonic-balance start (8-phase Ā, the start, the balanced
//! exponential) against the preconditioner alone (32-phase Ā), over 162 points of the main
//! job's ranges at 50 N·m, 1500 rpm, on one thread.
//!
//! `cargo run --release --example start_cost`
use drivesweep_model::precondition::Preconditioner;
use drivesweep_model::steady::Period;
use drivesweep_model::{initial_state, Case, Derived};
use std::time::Instant;

fn main() {
    let (mut points, mut started) = (0usize, 0usize);
    let (mut with_start, mut without) = (0.0, 0.0);
    for flywheel in [0.1, 0.2, 0.3] {
        for span in [40.0, 80.0, 120.0] {
            for offset in [20.0, 40.0, 60.0] {
                for backlash in [0.1, 0.2] {
                    for damping in [0.005, 0.04, 0.075] {
                        let mut case = Case::default();
                        for (name, value) in [
                            ("torque_nm", 50.0),
                            ("speed_rpm", 1500.0),
                            ("flywheel_inertia_kgm2", flywheel),
                            ("support_span_mm", span),
                            ("axis_offset_mm", offset),
                            ("backlash_mm", backlash),
                            ("shaft_damping_ratio", damping),
                        ] {
                            case.set(name, value).expect("a parameter in range");
                        }
                        let d = Derived::new(&case.params);
                        let period = Period::of(&case.params, 1e-5).expect("a period");
                        let y0 = initial_state(&d);
                        let t = Instant::now();
                        let (_, start) = Preconditioner::with_start(&d, &period, &y0);
                        with_start += t.elapsed().as_secs_f64();
                        started += usize::from(start.is_some());
                        let t = Instant::now();
                        let _ = Preconditioner::new(&d, &period, &y0);
                        without += t.elapsed().as_secs_f64();
                        points += 1;
                    }
                }
            }
        }
    }
    let per_point = |s: f64| s / points as f64 * 1e3;
    println!(
        "{points} points, {started} started: preconditioner with the start {:.3} ms a point, \
         without {:.3} ms",
        per_point(with_start),
        per_point(without)
    );
}
