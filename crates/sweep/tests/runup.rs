//! A transient run-up, order-tracked, against the steady state at each speed: at a slow ramp
//! the two agree away from the resonance; through it the ramp's sweep rate lags and smooths
//! the peak.

use drivesweep_model::driveline::idx::{THETA1, YM};
use drivesweep_model::integrate::simulate_with;
use drivesweep_model::orders::{signal_index, Order, OrderList};
use drivesweep_model::{simulate, Params, Simulation, Status, N_DOF};
use drivesweep_sweep::track;

/// The baseline design run up from 1000 to 2000 rpm at `rate` rpm/s after 0.5 s at 1000 rpm,
/// the window the whole ramp.
fn runup(rate: f64) -> (Params, Simulation) {
    let p = Params {
        runup_start_rpm: 1000.0,
        runup_end_rpm: 2000.0,
        runup_rate_rpm_per_s: rate,
        ..Params::default()
    };
    let sim = Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.5,
        window_s: 1000.0 / rate,
        ..Simulation::default()
    };
    (p, sim)
}

/// Order 2 of the support acceleration y'' and of the mesh force, tracked through a run-up of
/// `rate` rpm/s from 1000 to 2000 rpm: (block rpm, support, mesh force).
fn runup_order_two(rate: f64) -> Vec<(f64, f64, f64)> {
    let (p, sim) = runup(rate);
    let (mut t, mut angle, mut accel, mut force) = (vec![], vec![], vec![], vec![]);
    let out = simulate_with(
        &p,
        &sim,
        &OrderList::none(),
        Some(&mut |s: &drivesweep_model::Sample<'_>| {
            if s.step.is_multiple_of(10) && s.t >= sim.settle_s {
                t.push(s.t);
                angle.push(s.y[THETA1]);
                accel.push(s.dy[YM + N_DOF]);
                force.push(s.aux.mesh_force);
            }
        }),
    )
    .unwrap();
    assert_ne!(out.status, Status::Diverged);
    let a = track(&t, &angle, &accel, 8, 4.0).unwrap();
    let f = track(&t, &angle, &force, 8, 4.0).unwrap();
    let (ca, cf) = (a.cut(2.0), f.cut(2.0));
    (0..a.rpm.len()).map(|b| (a.rpm[b], ca[b], cf[b])).collect()
}

/// Order 2 of the same two signals on the periodic steady state at `rpm`.
fn steady_order_two(rpm: f64, torque_nm: f64) -> (f64, f64) {
    let o = simulate(
        &Params {
            speed_rpm: rpm,
            torque_nm,
            ..Params::default()
        },
        &Simulation::default(),
    )
    .unwrap()
    .orders
    .unwrap();
    let j = OrderList::default()
        .orders()
        .iter()
        .position(|o| *o == Order::Shaft(2.0))
        .unwrap();
    let s = |name| o.amplitude[signal_index(name).unwrap()][j];
    (s("support_accel_y"), s("mesh_force"))
}

/// The torque a ramp of `rate` rpm/s adds in the intermediate shaft, where the support sits:
/// the angular acceleration of everything downstream of joint 2, J4 + J5 + J6 + (J7 + J8 +
/// J9)/i², at the ramp's rate \[N·m\] (2.10 N·m at 100 rpm/s: the brakes hold their torque, so
/// the motor's extra torque accelerates the wheels through the shafts).
fn ramp_torque_nm(rate: f64) -> f64 {
    let p = Params::default();
    let i = p.gear_teeth / p.pinion_teeth;
    let j = p.j4_kgm2 + p.j5_kgm2 + p.j6_kgm2 + (p.j7_kgm2 + p.j8_kgm2 + p.j9_kgm2) / (i * i);
    j * rate * std::f64::consts::TAU / 60.0
}

/// At 100 rpm/s (10 s from 1000 to 2000 rpm) the run-up's order-2 cuts of the support
/// acceleration and of the mesh force agree with the steady state at each block's speed to
/// 2 % away from the resonance (below 1150 and above 1650 rpm), once the steady state carries
/// the torque the ramp adds (`ramp_torque_nm`): the support to 0.1 % after the first block, the
/// mesh force to about 1 % (the governor lags the ramp by a constant angle, which shifts the
/// motor ripple's phase against the joints', both at order 2). Without the ramp torque the
/// support's order 2, whose secondary couples grow with the transmitted torque, reads 4.3 %
/// high all along.
#[test]
fn a_slow_runup_reads_the_steady_orders_away_from_the_resonance() {
    let rate = 100.0;
    let blocks = runup_order_two(rate);
    let torque = Params::default().torque_nm;
    let extra = ramp_torque_nm(rate);
    let (mut worst_away, mut worst_near, mut uncorrected) = (0.0f64, 0.0f64, 0.0f64);
    for (rpm, a, f) in blocks.iter().step_by(4) {
        let (sa, sf) = steady_order_two(*rpm, torque + extra);
        let (da, df) = ((a - sa).abs() / sa, (f - sf).abs() / sf);
        let near = (1150.0..=1650.0).contains(rpm);
        eprintln!(
            "{rpm:7.1} rpm  support {a:.4e} vs {sa:.4e} ({:+.2} %)  mesh force {f:.4e} vs {sf:.4e} ({:+.2} %){}",
            100.0 * (a - sa) / sa,
            100.0 * (f - sf) / sf,
            if near { "  near the resonance" } else { "" }
        );
        if near {
            worst_near = worst_near.max(da.max(df));
        } else {
            worst_away = worst_away.max(da.max(df));
            let (sa0, _) = steady_order_two(*rpm, torque);
            uncorrected = uncorrected.max((a - sa0) / sa0);
        }
    }
    eprintln!(
        "ramp torque {extra:.3} N·m; worst away {worst_away:.4}, near {worst_near:.4}; support without the ramp torque {uncorrected:+.4}"
    );
    assert!(worst_away < 0.02, "away from the resonance: {worst_away}");
    assert!(uncorrected > 0.03, "the ramp torque shows: {uncorrected}");
}

/// The steady torsion (`reducer_torsion_deg`) and speed fluctuation (`pinion_speed_fluct_rpm`)
/// on the periodic steady state at `rpm`.
fn steady_torsion_and_speed(rpm: f64) -> (f64, f64) {
    let o = simulate(
        &Params {
            speed_rpm: rpm,
            ..Params::default()
        },
        &Simulation::default(),
    )
    .unwrap();
    assert_eq!(o.status, Status::Ok, "{rpm} rpm");
    let m = o.measures.unwrap();
    (m.reducer_torsion_deg, m.pinion_speed_fluct_rpm)
}

/// A run-up's summary measures are defined on the ramp (docs/model.md §10): its torsion is
/// the pinion's departure from the ramp's quasi-static rotation, its speed fluctuation the
/// pinion speed's about the ramp's, so they are of the size of the steady responses the ramp
/// passes through (measured 2.2× and 1.2× the largest at 50 rpm/s), not the ramp's own
/// rotation (θP − Ω·t, thousands of degrees) nor the governor's lag behind the reference (about
/// a/ω_c² = 1.9° at this rate, against a steady torsion of 0.022°).
#[test]
fn a_runups_torsion_is_of_the_size_of_the_steady_responses_it_passes() {
    let rate = 50.0;
    let (p, sim) = runup(rate);
    let o = simulate(&p, &sim).unwrap();
    assert_eq!(o.status, Status::Transient);
    assert_eq!(o.info.steady_error, None);
    assert_eq!(o.info.period_multiple, None);
    let m = o.measures.unwrap();
    let (mut torsion, mut speed) = (0.0f64, 0.0f64);
    for rpm in [1000.0, 1200.0, 1300.0, 1400.0, 1500.0, 1750.0, 2000.0] {
        let (t, s) = steady_torsion_and_speed(rpm);
        torsion = torsion.max(t);
        speed = speed.max(s);
    }
    let (rt, rs) = (
        m.reducer_torsion_deg / torsion,
        m.pinion_speed_fluct_rpm / speed,
    );
    eprintln!(
        "run-up at {rate} rpm/s: torsion {:.4}° ({rt:.2}× the largest steady, {torsion:.4}°), \
         speed fluctuation {:.3} rpm ({rs:.2}×, {speed:.3} rpm)",
        m.reducer_torsion_deg, m.pinion_speed_fluct_rpm
    );
    assert!((0.3..=3.0).contains(&rt), "torsion {rt}× the steady");
    assert!(
        (0.3..=3.0).contains(&rs),
        "speed fluctuation {rs}× the steady"
    );
}

/// `sweeps/run-up.yaml` (1000 → 2000 rpm at 250 rpm/s) is a transient whose torsion is a
/// fraction of a degree, no longer the 5,995° of θP − Ω·t over the ramp, and whose speed
/// fluctuation is a few rpm, not the ramp's 500 rpm.
#[test]
fn the_example_runup_is_a_transient_of_plausible_size() {
    let p = Params {
        runup_start_rpm: 1000.0,
        runup_end_rpm: 2000.0,
        runup_rate_rpm_per_s: 250.0,
        torque_nm: 50.0,
        ..Params::default()
    };
    let sim = Simulation {
        periodic_steady_state: 0.0,
        settle_s: 0.5,
        window_s: 4.0,
        ..Simulation::default()
    };
    let o = simulate(&p, &sim).unwrap();
    assert_eq!(o.status, Status::Transient);
    let m = o.measures.unwrap();
    eprintln!(
        "run-up at 250 rpm/s: torsion {:.4}°, speed fluctuation {:.3} rpm",
        m.reducer_torsion_deg, m.pinion_speed_fluct_rpm
    );
    assert!(m.reducer_torsion_deg < 1.0, "{}", m.reducer_torsion_deg);
    assert!(
        m.pinion_speed_fluct_rpm < 10.0,
        "{}",
        m.pinion_speed_fluct_rpm
    );
}
