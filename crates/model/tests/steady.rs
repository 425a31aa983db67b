//! The periodic steady state (docs of MODEL §7b) against a second, independent route: plain
//! settling in the fixed mode for tens of seconds, with the same step, window and sampling
//! phase. The fixed mode itself is checked against the independent Python implementation
//! (`tests/reference_check.py`); here it is the long-settled reference.

use drivesweep_model::rk4::Driveline;
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{
    rk4_step, simulate, Case, Derived, MeasureAccumulator, Params, Period, Simulation, Status,
    N_STATE,
};
use rayon::prelude::*;

/// The measures after `seconds` of plain settling in the fixed mode, at the periodic mode's
/// step, over the periodic mode's window (whole periods from a whole number of periods).
fn long_settled(c: &Case, seconds: f64) -> [f64; 12] {
    let period = Period::of(&c.params, c.simulation.dt_s).unwrap();
    let mut q = c.simulation;
    q.periodic_steady_state = 0.0;
    q.dt_s = period.dt_s;
    q.settle_s = (seconds / period.period_s).ceil() * period.period_s;
    q.window_s = period.period_s * c.simulation.window_periods;
    let o = simulate(&c.params, &q).unwrap();
    assert_eq!(o.status, Status::Transient);
    o.measures.unwrap().to_array()
}

/// The measures after `seconds` of plain settling on the Poincaré map: period after period
/// from the initial condition with the rigid rotation removed, no extrapolation. Free of the
/// rounding that absolute angles of thousands of radians bring into the fixed mode (which
/// wanders by a few 1e-8 from one long settle to the next), so it resolves small errors.
fn plain_settled(c: &Case, seconds: f64) -> [f64; 12] {
    let d = Derived::new(&c.params);
    let period = Period::of(&c.params, c.simulation.dt_s).unwrap();
    let sys = Driveline(&d);
    let mut y = drivesweep_model::initial_state(&d);
    let mut k1 = [0.0; N_STATE];
    let periods = (seconds / period.period_s).ceil() as u64;
    let mut acc = MeasureAccumulator::<f64>::new();
    for n in 0..=periods {
        acc = MeasureAccumulator::<f64>::new();
        for k in 0..period.steps {
            let t = k as f64 * period.dt_s;
            let y_k = y;
            let aux = rk4_step(&sys, t, period.dt_s, &mut y, &mut k1);
            if n == periods {
                acc.add(t, &y_k, &k1, &aux, d.omega, d.half_backlash);
            }
        }
        period.unwind(&mut y);
    }
    acc.finish().to_array()
}

fn case(settings: &[(&str, f64)]) -> Case {
    let mut c = Case::default();
    for (name, value) in settings {
        c.set(name, *value).unwrap();
    }
    c.validate().unwrap();
    c
}

/// The error of `m` against `reference`: relative for the measures `steady_error` covers,
/// and the contact fractions in samples (a sample flipping sides is 1/N).
fn errors(m: &[f64; 12], reference: &[f64; 12]) -> (f64, f64) {
    let rel = STEADY_MEASURES
        .iter()
        .map(|&i| {
            let (a, b) = (m[i], reference[i]);
            if a == b {
                0.0
            } else {
                (a - b).abs() / b.abs()
            }
        })
        .fold(0.0, f64::max);
    let fractions = (m[9] - reference[9])
        .abs()
        .max((m[10] - reference[10]).abs());
    (rel, fractions)
}

/// Cases across the damping corners, 800–3000 rpm, large joint angles, a ripple order of 1.5,
/// a rattle with tooth separation that still settles, and coast torque; with the settling
/// time each reference needs (the slowest mode at shaft damping ratio 0.005 decays at 0.3 /s).
fn cases() -> Vec<(&'static str, Case, f64)> {
    vec![
        ("defaults", case(&[]), 20.0),
        (
            "shaft 0.005, mesh 0.03 (paper-factorial corner)",
            case(&[("shaft_damping_ratio", 0.005), ("mesh_damping_ratio", 0.03)]),
            60.0,
        ),
        (
            "shaft 0.005, mesh 0.17, 3000 rpm",
            case(&[
                ("shaft_damping_ratio", 0.005),
                ("mesh_damping_ratio", 0.17),
                ("speed_rpm", 3000.0),
            ]),
            60.0,
        ),
        (
            "shaft 0.075, mesh 0.03, 800 rpm",
            case(&[
                ("shaft_damping_ratio", 0.075),
                ("mesh_damping_ratio", 0.03),
                ("speed_rpm", 800.0),
            ]),
            20.0,
        ),
        (
            "shaft 0.075, mesh 0.17, 2000 rpm, light flywheel",
            case(&[
                ("shaft_damping_ratio", 0.075),
                ("mesh_damping_ratio", 0.17),
                ("speed_rpm", 2000.0),
                ("flywheel_inertia_kgm2", 0.1),
            ]),
            20.0,
        ),
        (
            "joints bent 8°, 6°, 8°, shaft 0.005",
            case(&[
                ("alpha1_deg", 8.0),
                ("alpha2_deg", 6.0),
                ("alpha3_deg", 8.0),
                ("shaft_damping_ratio", 0.005),
            ]),
            60.0,
        ),
        (
            "ripple order 1.5 (two revolutions a period), 800 rpm",
            case(&[("fluct_order", 1.5), ("speed_rpm", 800.0)]),
            20.0,
        ),
        (
            "2200 rpm, shaft 0.01, joint and ripple phases, design corner",
            case(&[
                ("speed_rpm", 2200.0),
                ("shaft_damping_ratio", 0.01),
                ("joint2_phase_deg", 40.0),
                ("joint3_phase_deg", -25.0),
                ("fluct_phase_deg", 70.0),
                ("axis_offset_mm", 60.0),
                ("support_span_mm", 119.0),
            ]),
            40.0,
        ),
        (
            "light load, large ripple: teeth separate every period",
            case(&[
                ("torque_nm", 5.0),
                ("fluct_torque_nm", 30.0),
                ("backlash_mm", 0.2),
                ("mesh_damping_in_backlash", 0.0),
            ]),
            20.0,
        ),
        (
            "coast torque on the back flank, 900 rpm",
            case(&[("torque_nm", -40.0), ("speed_rpm", 900.0)]),
            20.0,
        ),
    ]
}

#[test]
fn periodic_measures_match_long_settled_references() {
    let results: Vec<String> = cases()
        .par_iter()
        .map(|(name, c, seconds)| {
            let reference = long_settled(c, *seconds);
            let o = simulate(&c.params, &c.simulation).unwrap();
            assert_eq!(o.status, Status::Ok, "{name}");
            let e = o.info.steady_error.unwrap();
            assert!(e <= c.simulation.steady_tol, "{name}: steady_error {e:e}");
            let period = Period::of(&c.params, c.simulation.dt_s).unwrap();
            let (rel, fractions) = errors(&o.measures.unwrap().to_array(), &reference);
            assert!(
                rel < 1e-5,
                "{name}: relative error {rel:e} against the reference"
            );
            assert!(
                fractions <= 1.0 / period.steps as f64,
                "{name}: {fractions}"
            );
            format!(
                "{name}: error {rel:.1e}, steady_error {e:.1e}, {} periods, {} steps",
                o.info.settle_periods.unwrap(),
                o.info.set_steps
            )
        })
        .collect();
    for r in results {
        eprintln!("{r}");
    }
}

#[test]
fn steady_error_is_never_below_the_true_error() {
    // Points stopped early on purpose (max_settle_periods 1…7, a tolerance they cannot
    // reach), across the damping range: the estimate must cover the error to a plainly
    // settled reference every time.
    let corners = [
        (0.005, 0.03, 1500.0),
        (0.005, 0.17, 2500.0),
        (0.02, 0.07, 1100.0),
        (0.075, 0.03, 1500.0),
        (0.075, 0.17, 3000.0),
    ];
    let checked: usize = corners
        .par_iter()
        .map(|&(shaft, mesh, rpm)| {
            let c = case(&[
                ("shaft_damping_ratio", shaft),
                ("mesh_damping_ratio", mesh),
                ("speed_rpm", rpm),
            ]);
            let reference = plain_settled(&c, if shaft < 0.01 { 60.0 } else { 20.0 });
            let mut checked = 0;
            for max in 1..=7 {
                let mut q = c.simulation;
                q.steady_tol = 1e-14;
                q.max_settle_periods = f64::from(max);
                let o = simulate(&c.params, &q).unwrap();
                assert_eq!(o.status, Status::NotSettled);
                assert_eq!(o.info.settle_periods, Some(max));
                let (rel, _) = errors(&o.measures.unwrap().to_array(), &reference);
                let estimate = o.info.steady_error.unwrap();
                // The reference itself is settled to about 1e-10 (20 s at shaft damping
                // 0.02, 60 s at 0.005): errors below 1e-9 cannot be resolved against it.
                assert!(
                    estimate >= rel - 1e-9,
                    "shaft {shaft}, mesh {mesh}, {rpm} rpm, {max} periods: \
                     steady_error {estimate:e} below the true error {rel:e}"
                );
                checked += usize::from(estimate.is_finite());
            }
            checked
        })
        .sum();
    // the estimate is finite (informative) from the third window on
    assert!(checked >= corners.len() * 5, "{checked}");
}

#[test]
fn a_rattling_point_ends_quasi_periodic_with_its_last_window() {
    // The mesh near its 575 Hz mode at 3293 rpm, lightly damped shafts: the teeth separate and
    // the response wanders from period to period on an invariant circle. Independently
    // (crates/model/examples/hard_points.rs, 108 s of plain settling, 1000 sections): the 0-1
    // test's K = -0.005, no period n <= 16 repeats, rotation number 0.1555 per period, largest
    // Lyapunov exponent -0.1 /s: quasi-periodic motion.
    let c = case(&[
        ("shaft_damping_ratio", 0.005),
        ("mesh_damping_ratio", 0.077),
        ("backlash_mm", 0.17),
        ("speed_rpm", 3293.0),
        ("flywheel_inertia_kgm2", 0.24),
    ]);
    let (p, sim) = (c.params, c.simulation);
    let o = simulate(&p, &sim).unwrap();
    assert_eq!(o.status, Status::QuasiPeriodic);
    // decided before max_settle_periods (2000)
    assert!(o.info.settle_periods.unwrap() < 1000, "{:?}", o.info);
    assert!(o.info.steady_error.unwrap() > sim.steady_tol);
    assert_eq!(o.info.period_multiple, None);
    let m = o
        .measures
        .expect("a point not settled still reports its last window");
    assert!(
        m.contact_loss_frac > 0.05,
        "teeth separate: {}",
        m.contact_loss_frac
    );
    // The last window is one window, not an average: the period after it differs from it by
    // far more than the tolerance.
    let d = Derived::new(&p);
    let period = Period::of(&p, sim.dt_s).unwrap();
    let sys = Driveline(&d);
    let mut y = o.final_state;
    let mut k1 = [0.0; N_STATE];
    let mut acc = MeasureAccumulator::<f64>::new();
    for k in 0..period.steps {
        let t = k as f64 * period.dt_s;
        let y_k = y;
        let aux = rk4_step(&sys, t, period.dt_s, &mut y, &mut k1);
        acc.add(t, &y_k, &k1, &aux, d.omega, d.half_backlash);
    }
    let (rel, _) = errors(&acc.finish().to_array(), &m.to_array());
    assert!(rel > 1e-3, "the next period differs by only {rel:e}");
}

#[test]
fn one_window_period_gives_the_measures_of_ten() {
    let c = case(&[("shaft_damping_ratio", 0.02)]);
    let (p, mut sim) = (c.params, c.simulation);
    sim.steady_tol = 1e-10;
    let one = simulate(&p, &sim).unwrap();
    sim.window_periods = 10.0;
    let ten = simulate(&p, &sim).unwrap();
    assert_eq!((one.status, ten.status), (Status::Ok, Status::Ok));
    let period = Period::of(&p, sim.dt_s).unwrap();
    assert_eq!(
        ten.info.set_steps - one.info.set_steps,
        9 * period.steps,
        "the window is the period that settled, continued for nine more"
    );
    let (rel, fractions) = errors(
        &one.measures.unwrap().to_array(),
        &ten.measures.unwrap().to_array(),
    );
    assert!(rel < 1e-9 && fractions == 0.0, "{rel:e}");
}

#[test]
fn the_periodic_mode_refuses_what_has_no_period() {
    let mut p = Params::default();
    let mut sim = Simulation::default();
    p.fluct_order = 0.3;
    let e = p.validate(&sim).unwrap_err().to_string();
    assert!(e.contains("fluct_order") && e.contains("periodic"), "{e}");
    sim.periodic_steady_state = 0.0;
    p.validate(&sim).unwrap();
    let mut p = Params::default();
    p.speed_rpm = 0.0;
    let e = p.validate(&Simulation::default()).unwrap_err().to_string();
    assert!(e.contains("speed_rpm"), "{e}");
    for (name, value) in [
        ("steady_tol", 0.0),
        ("steady_tol", 1.0),
        ("steady_tol", -1e-6),
        ("window_periods", 0.0),
        ("window_periods", 1.5),
        ("max_settle_periods", 0.0),
    ] {
        let e = Case::default().set(name, value).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

#[test]
fn an_observer_sees_the_window_continuous_in_time_and_angle() {
    let p = Params::default();
    let sim = Simulation {
        window_periods: 3.0,
        ..Simulation::default()
    };
    let period = Period::of(&p, sim.dt_s).unwrap();
    let omega = p.speed_rpm * std::f64::consts::TAU / 60.0;
    let mut samples = Vec::new();
    let o = drivesweep_model::simulate_observed(&p, &sim, |s| {
        samples.push((s.step, s.t, s.y[3] - omega * s.t))
    })
    .unwrap();
    assert_eq!(samples.len() as u64, 3 * period.steps);
    for (i, w) in samples.windows(2).enumerate() {
        assert_eq!(w[1].0, w[0].0 + 1, "steps count on at {i}");
        assert!((w[1].1 - w[0].1 - period.dt_s).abs() < 1e-12, "time at {i}");
        // θP − Ω·t moves by the torsional vibration only (≈ 1e-4 rad a step at most)
        assert!(
            (w[1].2 - w[0].2).abs() < 1e-3,
            "θP − Ω·t jumps at sample {i}"
        );
    }
    assert_eq!(o.status, Status::Ok);
}
