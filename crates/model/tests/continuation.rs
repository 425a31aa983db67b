//! Continuation along a speed path (crate::continuation, batch::simulate_validated_from):
//! hysteresis of gear rattle. At light load (20 N·m) the mesh resonance near 3450 rpm (the
//! 576 Hz mode at mesh order 10) is bent towards lower speeds by the backlash (a softening
//! nonlinearity), so between about 2825 and 2975 rpm two stable period-1 orbits coexist: one
//! with the teeth always in contact, and a rattling one with the teeth apart for about 46 %
//! of the period and a mesh force amplitude about 50 % larger. A speed path followed up from
//! 2850 rpm stays on the first until it jumps between 2975 and 3000 rpm; followed down from
//! 3000 rpm it stays on the second down to 2950 rpm (it loses stability at about 2925 rpm).
//! A search started plainly (the initial condition of docs/model.md §7) at 2950 rpm lands on
//! the rattling orbit, so the contact orbit is reached only by continuation.
//!
//! The mesh excitation phases are 180° (te_phase_1_deg, mesh_ripple_phase_1_deg) so that each
//! orbit's state at t = 0 has the teeth in contact: the averaged preconditioner of the search
//! is built along the rigid rotation from its start (steady::Preconditioner::new), and from a
//! start with the teeth apart it has no mesh stiffness, which makes the first quasi-Newton
//! step huge and the point diverge. The measures hardly depend on this phase (the cold point
//! at 3000 rpm gives the same mesh force amplitude, 2527.6 N, at phases 0° to 315°).

use drivesweep_model::batch::{simulate_validated_from, validate_batch, BatchOptions, SetOutcome};
use drivesweep_model::continuation::continued_start;
use drivesweep_model::steady::STEADY_MEASURES;
use drivesweep_model::{Case, Derived, Params, State, Status};

/// Light load, light shaft damping, 0.2 mm backlash; Floquet verdicts on.
fn case() -> Case {
    let mut case = Case::default();
    for (name, value) in [
        ("torque_nm", 20.0),
        ("shaft_damping_ratio", 0.01),
        ("backlash_mm", 0.2),
        ("te_phase_1_deg", 180.0),
        ("mesh_ripple_phase_1_deg", 180.0),
        ("floquet", 1.0),
    ] {
        case.set(name, value).unwrap();
    }
    case
}

fn at(rpm: f64) -> Params {
    let mut case = case();
    case.set("speed_rpm", rpm).unwrap();
    case.params
}

/// One batch: each point's search from its start (None: the §7 initial condition).
fn run(points: &[(f64, Option<State<f64>>)]) -> Vec<SetOutcome> {
    let sets: Vec<Params> = points.iter().map(|&(rpm, _)| at(rpm)).collect();
    let starts: Vec<Option<State<f64>>> = points.iter().map(|p| p.1).collect();
    let setting = validate_batch(&sets, &case().simulation).unwrap();
    let options = BatchOptions {
        chunk_sets: 1,
        ..BatchOptions::default()
    };
    simulate_validated_from(&sets, &starts, &setting, &options)
}

/// The start at `to` rpm continued from the outcome `o` at `from` rpm.
fn continued(o: &SetOutcome, from: f64, to: f64) -> Option<State<f64>> {
    let orbit = o.orbit.expect("an orbit to continue from");
    Some(continued_start(
        &orbit,
        &Derived::new(&at(from)),
        &Derived::new(&at(to)),
    ))
}

/// The largest relative difference of the measures steady_error covers.
fn difference(a: &SetOutcome, b: &SetOutcome) -> f64 {
    let (a, b) = (
        a.measures.unwrap().to_array(),
        b.measures.unwrap().to_array(),
    );
    STEADY_MEASURES
        .iter()
        .map(|&i| (a[i] - b[i]).abs() / a[i].abs().max(b[i].abs()))
        .fold(0.0, f64::max)
}

fn amp(o: &SetOutcome) -> f64 {
    o.measures.unwrap().mesh_force_amp_n
}

fn loss(o: &SetOutcome) -> f64 {
    o.measures.unwrap().contact_loss_frac
}

fn describe(name: &str, o: &SetOutcome) -> String {
    format!(
        "{name}: {} n {:?} floquet {:?} F_amp {:.1} N loss {:.3} steady_error {:.1e} steps {}",
        o.status.as_str(),
        o.info.period_multiple,
        o.info.floquet.map(|f| f.max_abs),
        o.measures.map_or(f64::NAN, |m| m.mesh_force_amp_n),
        o.measures.map_or(f64::NAN, |m| m.contact_loss_frac),
        o.info.steady_error.unwrap_or(f64::NAN),
        o.info.set_steps
    )
}

/// A stable period-1 steady state.
fn assert_stable_orbit(name: &str, o: &SetOutcome) {
    let text = describe(name, o);
    assert_eq!(o.status, Status::Ok, "{text}");
    assert_eq!(o.info.period_multiple, Some(1), "{text}");
    assert!(o.info.floquet.is_some_and(|f| f.stable()), "{text}");
    assert!(o.info.steady_error.unwrap() <= 1e-6, "{text}");
}

#[test]
fn up_and_down_speed_paths_end_on_two_coexisting_orbits_at_2950_rpm() {
    let t0 = std::time::Instant::now();
    // wave 1: both paths' first points and the plain search at 2950 rpm
    let w1 = run(&[(2850.0, None), (3000.0, None), (2950.0, None)]);
    let (up_2850, down_3000, cold) = (w1[0], w1[1], w1[2]);
    // wave 2: one step along each path
    let w2 = run(&[
        (2900.0, continued(&up_2850, 2850.0, 2900.0)),
        (2950.0, continued(&down_3000, 3000.0, 2950.0)),
    ]);
    let (up_2900, down) = (w2[0], w2[1]);
    // wave 3: the up path reaches 2950 rpm; the down answer restarted from its own orbit
    let w3 = run(&[
        (2950.0, continued(&up_2900, 2900.0, 2950.0)),
        (2950.0, continued(&down, 2950.0, 2950.0)),
    ]);
    let (up, down_again) = (w3[0], w3[1]);
    // wave 4: the up answer restarted from its own orbit
    let up_again = run(&[(2950.0, continued(&up, 2950.0, 2950.0))])[0];
    let all = [
        ("up 2850 (cold)", &up_2850),
        ("up 2900", &up_2900),
        ("up 2950", &up),
        ("up 2950 again", &up_again),
        ("down 3000 (cold)", &down_3000),
        ("down 2950", &down),
        ("down 2950 again", &down_again),
        ("cold 2950", &cold),
    ];
    let report: Vec<String> = all.iter().map(|(n, o)| describe(n, o)).collect();
    let report = report.join("\n");
    eprintln!("{report}\n{:.1} s", t0.elapsed().as_secs_f64());

    // The up path: the teeth never separate.
    for (name, o) in &all[..4] {
        assert_stable_orbit(name, o);
        assert_eq!(loss(o), 0.0, "{report}");
    }
    // The down path: rattle, the teeth apart for a large part of the period.
    for (name, o) in &all[4..7] {
        assert_stable_orbit(name, o);
        assert!(loss(o) > 0.3, "{report}");
    }
    // Two orbits at 2950 rpm, their measures far apart (mesh force amplitude: 1675 N
    // against 2571 N) and much farther than their steady errors.
    let error = up.info.steady_error.unwrap() + down.info.steady_error.unwrap();
    assert!(amp(&down) > 1.3 * amp(&up), "{report}");
    assert!(difference(&up, &down) > 1e4 * error, "{report}");
    // Each is a steady state: restarted from its own orbit, it comes back.
    for (a, b) in [(&up, &up_again), (&down, &down_again)] {
        assert!(difference(a, b) <= 1e-6, "{report}");
    }
    // The plain search lands on the rattling orbit: without continuation, the up path's
    // last point would give the down path's answer.
    assert_eq!(cold.status, Status::Ok, "{report}");
    assert!(difference(&cold, &down) <= 1e-6, "{report}");
    assert!(difference(&cold, &up) > 0.1, "{report}");
}
