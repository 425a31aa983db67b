//! The harmonic-balance start (docs/model.md §7b, *The start*; the `harmonic_start` setting).
//! On the corners of the main job's design (`sweeps/paper-factorial.yaml`) at two speeds a
//! started point settles in at most 3 periods, its measures lie within the two estimates of
//! the orbit the default search reaches from the initial condition of §7, and the batch lanes
//! give the scalar run's bits. A rattling point gets no start and takes the default path bit
//! for bit.

use drivesweep_model::batch::{simulate_batch, BatchOptions};
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{simulate, Params, Period, Simulation, Status};

fn corner(shaft: f64, mesh: f64, span: f64, rpm: f64) -> Params {
    Params {
        torque_nm: 50.0,
        speed_rpm: rpm,
        shaft_damping_ratio: shaft,
        mesh_damping_ratio: mesh,
        support_span_mm: span,
        ..Params::default()
    }
}

fn started() -> Simulation {
    Simulation {
        harmonic_start: 1.0,
        ..Simulation::default()
    }
}

#[test]
fn started_points_settle_in_three_periods_on_the_default_orbit() {
    let mut sets = Vec::new();
    for shaft in [0.005, 0.075] {
        for mesh in [0.03, 0.17] {
            for (span, rpm) in [(40.0, 1500.0), (120.0, 3000.0)] {
                sets.push(corner(shaft, mesh, span, rpm));
            }
        }
    }
    let sim = started();
    let batch = simulate_batch(&sets, &sim, &BatchOptions::default()).unwrap();
    for (p, b) in sets.iter().zip(&batch) {
        let name = format!(
            "shaft {} mesh {} {} rpm",
            p.shaft_damping_ratio, p.mesh_damping_ratio, p.speed_rpm
        );
        let s = simulate(p, &sim).unwrap();
        let d = simulate(p, &Simulation::default()).unwrap();
        assert_eq!(s.status, Status::Ok, "{name}");
        assert_eq!(d.status, Status::Ok, "{name}");
        // the lanes run the same search on the same bits
        let (ms, mb) = (s.measures.unwrap(), b.measures.unwrap());
        assert_eq!(
            ms.to_array().map(f64::to_bits),
            mb.to_array().map(f64::to_bits),
            "{name}"
        );
        assert_eq!(s.info.set_steps, b.info.set_steps, "{name}");
        let period = Period::of(p, sim.dt_s).unwrap();
        assert!(
            s.info.set_steps <= 3 * period.steps,
            "{name}: {} steps, {} a period",
            s.info.set_steps,
            period.steps
        );
        let (es, ed) = (s.info.steady_error.unwrap(), d.info.steady_error.unwrap());
        let md = d.measures.unwrap().to_array();
        let ms = ms.to_array();
        for i in STEADY_MEASURES {
            let rel = (ms[i] - md[i]).abs() / md[i].abs();
            assert!(
                rel <= es + ed,
                "{name}: measure {i} differs by {rel:e} ({es:e} + {ed:e})"
            );
        }
    }
}

#[test]
fn a_rattling_point_gets_no_start_and_the_default_path() {
    let p = Params {
        torque_nm: 5.0,
        fluct_torque_nm: 34.0,
        backlash_mm: 0.2,
        shaft_damping_ratio: 0.005,
        mesh_damping_in_backlash: 0.0,
        ..Params::default()
    };
    let short = |s: Simulation| Simulation {
        max_settle_periods: 60.0,
        ..s
    };
    let a = simulate(&p, &short(started())).unwrap();
    let b = simulate(&p, &short(Simulation::default())).unwrap();
    assert_eq!(a.status, b.status);
    assert_eq!(a.info.set_steps, b.info.set_steps);
    let bits = |o: &drivesweep_model::Outcome| o.measures.map(|m| m.to_array().map(f64::to_bits));
    assert_eq!(bits(&a), bits(&b));
}
