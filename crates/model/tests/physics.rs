//! Physics checks of the driveline model, each against an independent expectation: energy
//! conservation, the ideal driveline's static solution, convergence in dt, and the RK4
//! stability bound of the linearised modes.

use drivesweep_model::integrate::run_scalar;
use drivesweep_model::rk4::Driveline;
use drivesweep_model::{
    initial_state, mechanical_energy, modes, rhs, rk4_step, simulate, Derived, ModelError, Params,
    Simulation, Status, N_DOF, N_STATE,
};

/// A driveline with nothing that adds or removes energy: no damping anywhere, no governor, no
/// motor or brake torque, constant mesh stiffness, no transmission error, no backlash.
fn conservative(alpha_deg: [f64; 3], phases_deg: [f64; 3]) -> Params {
    let mut p = Params::default();
    for name in [
        "c1_nms_per_rad",
        "c2_nms_per_rad",
        "c3_nms_per_rad",
        "c4_nms_per_rad",
        "c5_nms_per_rad",
        "pinion_bearing_cx_ns_per_m",
        "pinion_bearing_cy_ns_per_m",
        "pinion_bearing_cz_ns_per_m",
        "gear_bearing_cx_ns_per_m",
        "gear_bearing_cy_ns_per_m",
        "gear_bearing_cz_ns_per_m",
        "mesh_damping_ratio",
        "governor_bandwidth_hz",
        "torque_nm",
        "fluct_torque_nm",
        "mesh_ripple_amp_1",
        "te_amp_1_um",
        "backlash_mm",
    ] {
        p.set(name, 0.0).unwrap();
    }
    p.alpha1_deg = alpha_deg[0];
    p.alpha2_deg = alpha_deg[1];
    p.alpha3_deg = alpha_deg[2];
    p.joint1_phase_deg = phases_deg[0];
    p.joint2_phase_deg = phases_deg[1];
    p.joint3_phase_deg = phases_deg[2];
    p.validate(&Simulation::default()).unwrap();
    p
}

/// Largest relative energy change over `steps` RK4 steps of the default dt_s.
fn energy_drift(p: &Params, d: &Derived<f64>, steps: u64) -> f64 {
    let dt = Simulation::default().dt_s;
    let mut y = initial_state(d);
    let e0 = mechanical_energy(p, &y);
    let mut k1 = [0.0; N_STATE];
    let sys = Driveline(d);
    let mut worst: f64 = 0.0;
    for n in 0..steps {
        rk4_step(&sys, n as f64 * dt, dt, &mut y, &mut k1);
        worst = worst.max(((mechanical_energy(p, &y) - e0) / e0).abs());
    }
    worst
}

#[test]
fn rk4_conserves_energy_with_bent_joints() {
    // Lagrange's equations with θ2 = g1(θ1) etc. conserve energy exactly; RK4 at dt = 1e-5 s
    // must hold it to 1e-8 over 0.1 s, whatever the joint angles and phases.
    for (alpha, phases) in [
        ([5.0, 5.0, 5.0], [0.0, 0.0, 0.0]),
        ([10.0, 3.0, 12.0], [0.0, 30.0, 60.0]),
        ([20.0, 20.0, 20.0], [0.0, 0.0, 0.0]),
        ([20.0, 15.0, 8.0], [45.0, -20.0, 90.0]),
    ] {
        let p = conservative(alpha, phases);
        let d = Derived::new(&p);
        let drift = energy_drift(&p, &d, 10_000);
        assert!(
            drift < 1e-8,
            "α = {alpha:?}, φ = {phases:?}: drift {drift:e}"
        );
    }
}

#[test]
fn energy_check_detects_missing_cardan_velocity_terms() {
    // Deleting J·g'·g''·θ'² from the three joint equations breaks the energy balance: the test
    // above would fail on such a model.
    let p = conservative([20.0, 20.0, 20.0], [0.0, 0.0, 0.0]);
    let mut d = Derived::new(&p);
    d.cardan_velocity_terms = 0.0;
    let drift = energy_drift(&p, &d, 10_000);
    assert!(drift > 1e-6, "drift without the g'g'' terms only {drift:e}");
}

fn ideal(torque: f64, speed: f64) -> Params {
    let mut p = Params::default();
    p.alpha1_deg = 0.0;
    p.alpha2_deg = 0.0;
    p.alpha3_deg = 0.0;
    p.mesh_ripple_amp_1 = 0.0;
    p.te_amp_1_um = 0.0;
    p.fluct_torque_nm = 0.0;
    p.torque_nm = torque;
    p.speed_rpm = speed;
    p
}

/// The fixed mode the [`ideal`] driveline is run in: 0.05 s of settling, a 0.05 s window.
fn ideal_sim() -> Simulation {
    Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.05,
        window_s: 0.05,
        ..Simulation::default()
    }
}

/// λP from Table 2 alone: at the reference offset β1 = β1_ref and R1 = R1_ref, so
/// λP = R1_ref·cos αn·cos β1_ref.
fn table2_lambda_p() -> f64 {
    18.8e-3 * 21.25f64.to_radians().cos() * 47.97f64.to_radians().cos()
}

#[test]
fn ideal_driveline_is_static_and_carries_t0_over_lambda_p() {
    for (torque, speed) in [(50.0, 1500.0), (200.0, 3000.0), (-30.0, 800.0)] {
        let p = ideal(torque, speed);
        let out = simulate(&p, &ideal_sim()).unwrap();
        assert_eq!(out.status, Status::Transient);
        let m = out.measures.unwrap();
        let f0 = torque / table2_lambda_p();
        assert!(
            (m.mesh_force_mean_n / f0 - 1.0).abs() < 1e-9,
            "T0 = {torque}: mean mesh force {} vs T0/λP = {f0}",
            m.mesh_force_mean_n
        );
        // Vibration measures: rounding level only.
        assert!(m.reducer_torsion_deg < 1e-9, "{}", m.reducer_torsion_deg);
        assert!(m.reducer_planar_m < 1e-15 && m.gear_planar_m < 1e-15);
        assert_eq!(m.support_accel_y_peak_ms2, 0.0);
        assert_eq!(m.support_accel_z_peak_ms2, 0.0);
        assert_eq!(m.support_accel_rms_ms2, 0.0);
        assert!(
            m.mesh_force_amp_n < 1e-6 * f0.abs(),
            "{}",
            m.mesh_force_amp_n
        );
        assert!(m.dte_rms_m < 1e-15, "{}", m.dte_rms_m);
        assert!(
            m.pinion_speed_fluct_rpm < 1e-9,
            "{}",
            m.pinion_speed_fluct_rpm
        );
        assert_eq!(m.contact_loss_frac, 0.0);
        // A negative (coast) torque is carried on the back flank throughout.
        let backside = if torque < 0.0 { 1.0 } else { 0.0 };
        assert_eq!(m.backside_contact_frac, backside);
    }
}

#[test]
fn straight_joints_without_excitation_start_at_rest_relative_to_the_rotation() {
    // The initial condition is the static solution: every acceleration is zero at t = 0,
    // to rounding (accelerations of order T0/J6 ≈ 3e3 rad/s² and F0/mP ≈ 4e3 m/s² cancel).
    for torque in [0.0, 50.0, -120.0, 400.0] {
        let p = ideal(torque, 2500.0);
        let d = Derived::new(&p);
        let y = initial_state(&d);
        let mut dy = [0.0; N_STATE];
        rhs(&d, 0.0, &y, &mut dy);
        for i in N_DOF..2 * N_DOF {
            assert!(
                dy[i].abs() < 1e-8,
                "T0 = {torque}: acceleration {i} = {:e}",
                dy[i]
            );
        }
        assert!(dy[N_STATE - 1].abs() < 1e-12);
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn default_measures_converge_in_dt() {
    let p = Params::default();
    let sim = Simulation::default();
    let mut half = sim;
    half.dt_s = sim.dt_s / 2.0;
    let a = simulate(&p, &sim).unwrap().measures.unwrap().to_array();
    let b = simulate(&p, &half).unwrap().measures.unwrap().to_array();
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(rel(*x, *y) < 1e-4, "measure {i}: {x} at dt vs {y} at dt/2");
    }
}

#[test]
fn stability_bound_is_the_real_rk4_limit() {
    let m = modes(&Params::default()).unwrap();
    let (bound, stiffest) = m.stability_bound_s();
    assert_eq!(stiffest, m.omega_rad_s.len() - 1);
    assert!((bound * m.omega_rad_s[stiffest] - 2.78).abs() < 1e-12);
    // Validation enforces it, naming the bound and the mode.
    let p = Params::default();
    let mut sim = Simulation::default();
    sim.periodic_steady_state = 0.0;
    sim.dt_s = bound * 1.05;
    sim.settle_s = 200.0 * sim.dt_s;
    sim.window_s = 100.0 * sim.dt_s;
    match p.validate(&sim) {
        Err(ModelError::UnstableStep {
            bound_s,
            mode_index,
            ..
        }) => {
            assert_eq!(bound_s, bound);
            assert_eq!(mode_index, stiffest + 1);
        }
        other => panic!("expected UnstableStep, got {other:?}"),
    }
    let msg = p.validate(&sim).unwrap_err().to_string();
    assert!(
        msg.contains("dt_s") && msg.contains("stability bound"),
        "{msg}"
    );
    // And it is the real limit: just above it the integration blows up, just below it does not.
    let run = |dt: f64| {
        let q = Params::default();
        let s = Simulation {
            dt_s: dt,
            periodic_steady_state: 0.0,
            settle_s: 2000.0 * dt,
            window_s: 1000.0 * dt,
            ..Simulation::default()
        };
        run_scalar(&Derived::new(&q), &s, |_| {}).status
    };
    assert_eq!(run(bound * 1.1), Status::Diverged);
    assert_eq!(run(bound * 0.9), Status::Transient);
    sim.dt_s = bound * 0.9;
    sim.settle_s = 200.0 * sim.dt_s;
    sim.window_s = 100.0 * sim.dt_s;
    p.validate(&sim).unwrap();
}

#[test]
fn zero_torque_centres_the_teeth_in_the_backlash() {
    let mut p = ideal(0.0, 1500.0);
    p.backlash_mm = 0.2;
    let d = Derived::new(&p);
    let y = initial_state(&d);
    let mut dy = [0.0; N_STATE];
    let aux = rhs(&d, 0.0, &y, &mut dy);
    assert!(aux.mesh_disp.abs() < 1e-15);
    let m = simulate(&p, &ideal_sim()).unwrap().measures.unwrap();
    assert_eq!(m.contact_loss_frac, 1.0);
    assert_eq!(m.mesh_force_mean_n, 0.0);
}
