//! Regression tests for statuses that lied (the fault probe's items 9, 15–18): `ok` means every
//! measure finite, the point inside the model's valid range, plausible, and the same status and
//! values from the scalar path, the batch and every SIMD width.

use drivesweep_model::batch::{simulate_batch, simulate_validated, validate_batch, BatchOptions};
use drivesweep_model::integrate::{run_periodic, run_scalar};
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::measures::{classify, Plausibility};
use drivesweep_model::rk4::state_is_sound;
use drivesweep_model::{
    initial_state, simulate, Case, Derived, Kind, ModelError, Outcome, Params, Period, Simulation,
    Status, SteadyOptions, N_STATE, PARAMS,
};

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

fn refused_naming(case: &Case, name: &str) -> String {
    let e = case.validate().expect_err("must be refused").to_string();
    assert!(e.contains(name), "error should name `{name}`: {e}");
    e
}

/// Every SIMD width this CPU runs (the 8-lane form on AVX2 too), named once in the output.
fn widths() -> Vec<SimdWidth> {
    static ONCE: std::sync::Once = std::sync::Once::new();
    let widths = SimdWidth::all_here();
    ONCE.call_once(|| {
        use std::io::Write;
        // straight to stderr, past libtest's capture: shown for passing tests too
        let _ = writeln!(
            std::io::stderr().lock(),
            "status tests, batch at every width: {}",
            SimdWidth::report(&widths)
        );
    });
    widths
}

/// The scalar run of `case` and its batch runs at every width agree in status and to 1e-9 in
/// every measure; returns the scalar outcome.
fn same_on_every_path(case: &Case) -> Outcome {
    let scalar = simulate(&case.params, &case.simulation).unwrap();
    for simd in widths() {
        let options = BatchOptions {
            chunk_sets: 8,
            simd: Some(simd),
            ..BatchOptions::default()
        };
        let b = simulate_batch(&[case.params], &case.simulation, &options).unwrap()[0];
        assert_eq!(b.status, scalar.status, "{simd:?}");
        assert_eq!(b.measures.is_some(), scalar.measures.is_some(), "{simd:?}");
        if let (Some(a), Some(b)) = (scalar.measures, b.measures) {
            for (k, (x, y)) in a.to_array().iter().zip(b.to_array()).enumerate() {
                assert!(rel(*x, y) < 1e-9, "{simd:?} measure {k}: {x} vs {y}");
            }
        }
    }
    scalar
}

// --- item 15: modal overflow ------------------------------------------------------------------

#[test]
fn a_stiffness_of_1e308_is_refused_not_called_stable() {
    for name in [
        "k1_nm_per_rad",
        "mesh_stiffness_n_per_m",
        "pinion_bearing_ky_n_per_m",
    ] {
        let mut case = Case::default();
        let spec = PARAMS.iter().find(|s| s.name == name).unwrap();
        spec.set_unchecked(&mut case, 1e308);
        refused_naming(&case, name);
    }
}

#[test]
fn an_overflowing_modal_analysis_is_an_error_never_an_infinite_bound() {
    // Past the parameter ranges (fields set directly): the analysis itself must refuse.
    let mut p = Params::default();
    p.k3_nm_per_rad = 1e308;
    let e = drivesweep_model::modes(&p).unwrap_err();
    assert!(matches!(e, ModelError::Modes(_)), "{e}");
    assert!(e.to_string().contains("overflowed"), "{e}");
    let mut p = Params::default();
    p.support_mass_kg = 1e-320;
    assert!(drivesweep_model::modes(&p).is_err());
    // The two-inertia solver: ω² = 2e308 overflows.
    let r = drivesweep_model::modes::solve(&[1.0, 1.0], &[[1e308, -1e308], [-1e308, 1e308]]);
    assert!(r.is_err());
}

#[test]
fn every_parameter_has_a_finite_range() {
    for s in PARAMS {
        if s.kind == Kind::Flag {
            continue;
        }
        assert!(s.max.value.is_finite(), "{} has no upper bound", s.name);
        assert!(s.min.value.is_finite(), "{} has no lower bound", s.name);
        // the default lies inside
        if !s.default.is_nan() {
            s.check(s.default).unwrap();
        }
    }
}

#[test]
fn extreme_corners_of_the_ranges_never_give_a_non_finite_modal_analysis() {
    // Each parameter at either end of its range (others default): validation either refuses
    // with an error or accepts a set whose frequencies and bound are finite.
    for s in PARAMS {
        if s.kind == Kind::Flag {
            continue;
        }
        for v in [s.min.value, s.max.value] {
            let mut case = Case::default();
            let v = if s.kind == Kind::Integer {
                v.floor()
            } else {
                v
            };
            s.set_unchecked(&mut case, v);
            if case.validate().is_ok() {
                let m = drivesweep_model::modes(&case.params).unwrap();
                assert!(m.frequencies_hz.iter().all(|f| f.is_finite()), "{}", s.name);
                let (bound, _) = m.stability_bound_s();
                assert!(bound.is_finite() && bound > 0.0, "{} = {v}", s.name);
            }
        }
    }
}

// --- item 16: non-finite measures ---------------------------------------------------------------

#[test]
fn a_support_span_of_1e_300_mm_is_refused() {
    let mut c = Case::default();
    c.params.support_span_mm = 1e-300;
    refused_naming(&c, "support_span_mm");
    c.params.support_span_mm = 0.5;
    refused_naming(&c, "support_span_mm");
    c.params.support_span_mm = c.params.intermediate_shaft_length_mm - 0.5;
    refused_naming(&c, "support_span_mm");
    c.params.support_span_mm = 1.0;
    c.validate().unwrap();
}

#[test]
fn a_non_finite_measure_makes_the_point_diverged() {
    let p = Params::default();
    let d = Derived::new(&p);
    let m = simulate(&p, &Simulation::default())
        .unwrap()
        .measures
        .unwrap();
    for bad in [f64::INFINITY, f64::NAN] {
        let mut m = m;
        m.support_accel_rms_ms2 = bad;
        for status in [Status::Ok, Status::NotSettled] {
            assert_eq!(classify(&d, status, m), (Status::Diverged, None));
        }
    }
    assert_eq!(classify(&d, Status::Ok, m), (Status::Ok, Some(m)));
}

#[test]
fn a_tiny_support_span_past_validation_is_diverged_on_both_paths_never_ok() {
    // support_span_mm = 1e-300 with validation bypassed: the forces M/L overflow the
    // accelerations. Whatever happens, no path may call it ok with a non-finite measure.
    let mut p = Params::default();
    let sim = Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.01,
        window_s: 0.01,
        ..Simulation::default()
    };
    let setting = validate_batch(&[p], &sim).unwrap();
    p.support_span_mm = 1e-300;
    let d = Derived::new(&p);
    let scalar = run_scalar(&d, &sim, |_| {});
    assert_eq!(scalar.status, Status::Diverged);
    for simd in widths() {
        let options = BatchOptions {
            chunk_sets: 8,
            simd: Some(simd),
            ..BatchOptions::default()
        };
        let b = simulate_validated(&[p], &setting, &options)[0];
        assert_eq!(b.status, scalar.status, "{simd:?}");
        assert!(b.measures.is_none());
    }
}

// --- item 17: the paths disagreed -----------------------------------------------------------------

#[test]
fn a_k3_of_1e_100_is_refused_by_its_static_twist() {
    let mut c = Case::default();
    c.params.k3_nm_per_rad = 1e-100; // below the range [1e-3, 1e10]
    refused_naming(&c, "k3_nm_per_rad");
    c.params.k3_nm_per_rad = 1.0; // in the range, but 50 rad of static twist at 50 N·m
    let e = refused_naming(&c, "k3_nm_per_rad");
    assert!(e.contains("twist"), "{e}");
    // at zero torque there is no twist, and the set is valid (and ok on every path)
    c.params.torque_nm = 0.0;
    c.params.k3_nm_per_rad = 1e-3;
    c.validate().unwrap();
}

#[test]
fn a_k3_of_1e_100_past_validation_diverges_on_every_path() {
    // The batch's sin/cos return NaN beyond 2^50 rad where libm does not: the initial twist
    // T0/k3 = 5e101 rad made the scalar path `ok` and the batch `diverged`. The shared
    // soundness test stops both at the first step.
    for periodic in [false, true] {
        let mut p = Params::default();
        let mut sim = Simulation::default();
        if !periodic {
            sim.periodic_steady_state = 0.0;
            sim.settle_s = 0.01;
            sim.window_s = 0.01;
        }
        let setting = validate_batch(&[p], &sim).unwrap();
        p.k3_nm_per_rad = 1e-100;
        let d = Derived::new(&p);
        let scalar = if periodic {
            let period = Period::of(&p, sim.dt_s).unwrap();
            run_periodic(
                &d,
                &period,
                &SteadyOptions::of(&sim),
                &drivesweep_model::OrderList::default(),
                None,
            )
        } else {
            run_scalar(&d, &sim, |_| {})
        };
        assert_eq!(scalar.status, Status::Diverged, "periodic {periodic}");
        for simd in widths() {
            let options = BatchOptions {
                chunk_sets: 8,
                simd: Some(simd),
                ..BatchOptions::default()
            };
            let b = simulate_validated(&[p], &setting, &options)[0];
            assert_eq!(b.status, Status::Diverged, "{simd:?} periodic {periodic}");
        }
    }
}

#[test]
fn the_soundness_test_is_value_by_value_not_a_sum() {
    // Finite values whose sum overflows are sound on every path (the batch used to sum them).
    let d = Derived::new(&Params::default());
    let mut y = initial_state(&d);
    let mut dy = [0.0; N_STATE];
    for v in dy.iter_mut().skip(15) {
        *v = 1e308;
    }
    assert!(state_is_sound(&d, &y, &dy));
    dy[20] = f64::INFINITY;
    assert!(!state_is_sound(&d, &y, &dy));
    dy[20] = 0.0;
    y[3] = 2e6; // the mesh phase N1·θP beyond MAX_ANGLE_RAD
    assert!(!state_is_sound(&d, &y, &dy));
}

#[test]
fn a_huge_torque_ripple_is_refused_and_the_largest_allowed_is_the_same_on_every_path() {
    let mut c = Case::default();
    c.params.fluct_torque_nm = 1e10;
    refused_naming(&c, "fluct_torque_nm");
    for periodic in [false, true] {
        let mut c = Case::default();
        c.params.fluct_torque_nm = 1e6;
        if !periodic {
            c.simulation.periodic_steady_state = 0.0;
            c.simulation.settle_s = 0.1;
            c.simulation.window_s = 0.04;
        }
        c.simulation.max_settle_periods = 20.0;
        let o = same_on_every_path(&c);
        // within 20 periods the periodic search may also end unsettled, which keeps its label
        assert!(
            matches!(o.status, Status::Implausible | Status::Diverged)
                || (periodic && o.status == Status::NotSettled),
            "{:?}",
            o.status
        );
    }
}

// --- item 18: implausible responses -------------------------------------------------------------

#[test]
fn the_default_set_is_ok_and_plausible_with_a_wide_margin() {
    let c = Case::default();
    let o = same_on_every_path(&c);
    assert_eq!(o.status, Status::Ok);
    let ratios = Plausibility::of(&Derived::new(&c.params)).ratios(&o.measures.unwrap());
    assert!(ratios.iter().all(|r| *r < 0.05), "{ratios:?}");
}

#[test]
fn an_absurd_finite_response_is_implausible_with_its_measures() {
    // A torque ripple of 1e5 N·m on a 50 N·m driveline: finite, absurd.
    let mut c = Case::default();
    c.params.fluct_torque_nm = 1e5;
    c.simulation.periodic_steady_state = 0.0;
    c.simulation.settle_s = 0.1;
    c.simulation.window_s = 0.04;
    let o = same_on_every_path(&c);
    assert_eq!(o.status, Status::Implausible);
    let m = o.measures.expect("an implausible point keeps its measures");
    assert!(m.to_array().iter().all(|v| v.is_finite()));
    let ratios = Plausibility::of(&Derived::new(&c.params)).ratios(&m);
    assert!(ratios.iter().any(|r| *r > 1.0), "{ratios:?}");
}

#[test]
fn classify_marks_a_response_beyond_each_limit() {
    let p = Params::default();
    let d = Derived::new(&p);
    let limits = Plausibility::of(&d);
    let m = simulate(&p, &Simulation::default())
        .unwrap()
        .measures
        .unwrap();
    let mut far = m;
    far.reducer_planar_m = 15.0; // the probe's 15 m
    assert_eq!(classify(&d, Status::Ok, far).0, Status::Implausible);
    let mut fast = m;
    fast.pinion_speed_fluct_rpm = 1.01 * limits.speed_fluct_rpm;
    assert_eq!(classify(&d, Status::Transient, fast).0, Status::Implausible);
    // a motion that did not settle keeps its own label (its measures are no steady state's)
    for status in [Status::NotSettled, Status::QuasiPeriodic, Status::Chaotic] {
        assert_eq!(classify(&d, status, fast).0, status);
    }
    let mut force = m;
    force.mesh_force_amp_n = 1.01 * limits.length_m * limits.mesh_stiffness_n_per_m;
    assert_eq!(classify(&d, Status::Ok, force).0, Status::Implausible);
    assert_eq!(Status::Implausible.as_str(), "implausible");
}

// --- item 9: step counts --------------------------------------------------------------------------

#[test]
fn a_settle_time_of_1e30_s_is_refused_naming_the_field() {
    let mut c = Case::default();
    c.simulation.periodic_steady_state = 0.0;
    c.simulation.settle_s = 1.0e30;
    let e = c.validate().unwrap_err();
    assert!(
        matches!(&e, ModelError::InvalidParameter { name, .. } if name == "settle_s"),
        "{e}"
    );
    let mut c = Case::default();
    c.simulation.periodic_steady_state = 0.0;
    c.simulation.window_s = 1.0e30;
    refused_naming(&c, "window_s");
    // within the range but more than 1e12 steps
    let mut c = Case::default();
    c.simulation.periodic_steady_state = 0.0;
    c.simulation.dt_s = 1e-6;
    c.simulation.settle_s = 2e6;
    c.params.speed_rpm = 0.0;
    refused_naming(&c, "settle_s");
    // a long fixed-mode run whose mesh phase leaves the kernels' exact range
    let mut c = Case::default();
    c.simulation.periodic_steady_state = 0.0;
    c.simulation.settle_s = 1000.0;
    let e = refused_naming(&c, "settle_s");
    assert!(e.contains("phase"), "{e}");
}

#[test]
fn a_periodic_point_of_absurdly_many_steps_is_refused() {
    let mut c = Case::default();
    c.params.speed_rpm = 1e-9; // a period of 6e10 s
    refused_naming(&c, "speed_rpm");
    let mut c = Case::default();
    c.params.speed_rpm = 1.0; // 60 s periods of 6e6 steps
    c.simulation.max_settle_periods = 1e7;
    refused_naming(&c, "max_settle_periods");
}
