//! Speed sweeps as continuation (docs/model.md §7e), end to end through `sweep run`: the up
//! and down branches of a light-load rattle range land on two coexisting orbits, as a rig
//! shows; the rows of a path stay in the order followed, jumps are flagged and printed, a
//! resumed run keeps whole parts, and a study that cannot be continued is refused by name.

mod common;

use arrow::array::{Array, BooleanArray, UInt64Array};
use common::{assert_clear_error, ok, read_table, s, str_column, sweep, sweep_out, write};

/// The rattle range of sweeps/rattle-hysteresis.yaml, five speeds about its jump.
const HYSTERESIS: &str = "name: hysteresis
base:
  torque_nm: 20
  shaft_damping_ratio: 0.01
  backlash_mm: 0.2
  te_phase_1_deg: 180
  mesh_ripple_phase_1_deg: 180
simulation: {continuation: up_down}
design:
  full_factorial:
    speed_rpm: {values: [2850, 2900, 2950, 2975, 3000]}
";

fn part(dir: &std::path::Path) -> std::path::PathBuf {
    let points = dir.join("points");
    let mut files: Vec<_> = std::fs::read_dir(&points)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 1, "{files:?}");
    files.remove(0)
}

#[test]
fn up_and_down_branches_show_the_hysteresis_of_rattle() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "h.yaml", HYSTERESIS);
    let out = tmp.path().join("out");
    let run = sweep_out("run", &cfg, &out, &[]);
    ok(&run);
    let stderr = common::stderr(&run);
    let t = read_table(&part(&out));
    // every point once per branch, each branch in the order it was followed
    let ids = common::u64_column(&t, "point_id");
    let ids: Vec<u64> = (0..ids.len()).map(|i| ids.value(i)).collect();
    assert_eq!(ids, [0, 1, 2, 3, 4, 4, 3, 2, 1, 0]);
    let branch = str_column(&t, "branch");
    let branches: Vec<&str> = (0..10).map(|i| branch.value(i)).collect();
    assert_eq!(branches[..5], ["up"; 5]);
    assert_eq!(branches[5..], ["down"; 5]);
    let path = t
        .column_by_name("path")
        .unwrap()
        .as_any()
        .downcast_ref::<UInt64Array>()
        .unwrap();
    assert!((0..10).all(|i| path.value(i) == 0));
    let status = str_column(&t, "status");
    let loss = common::f64_column(&t, "contact_loss_frac");
    let force = common::f64_column(&t, "mesh_force_amp_n");
    let err = common::f64_column(&t, "steady_error");
    // 2950 and 2975 rpm: the up branch keeps the teeth in contact, the down branch rattles;
    // both verified orbits, far apart against their error estimates
    for (up, down) in [(2, 7), (3, 6)] {
        assert_eq!(status.value(up), "ok");
        assert_eq!(status.value(down), "ok");
        assert_eq!(loss.value(up), 0.0, "up row {up}");
        assert!(
            loss.value(down) > 0.3,
            "down row {down}: {}",
            loss.value(down)
        );
        let ratio = force.value(down) / force.value(up);
        assert!(ratio > 1.3, "{ratio}");
        assert!(err.value(up) <= 1e-6 && err.value(down) <= 1e-6);
    }
    // 3000 rpm is one orbit whichever way it is reached
    assert!(loss.value(4) > 0.3 && loss.value(5) > 0.3);
    assert!((force.value(4) - force.value(5)).abs() <= 1e-5 * force.value(4));
    // the up branch jumps onto the rattling orbit between 2975 and 3000 rpm
    let jump = t
        .column_by_name("jump")
        .unwrap()
        .as_any()
        .downcast_ref::<BooleanArray>()
        .unwrap();
    assert!((0..4).all(|i| !jump.value(i)) && jump.value(4));
    assert!(
        stderr.contains("jump on path 0 (up) at speed_rpm = 3000"),
        "{stderr}"
    );
    assert!(stderr.contains("jumps"), "{stderr}");
    let summary = common::read_json(&out.join("summary.json"));
    assert_eq!(summary["continuation"], "up_down");
    assert!(summary["jumps"].as_u64().unwrap() >= 1);

    // without continuation every speed starts cold: no branch, no coexisting orbit at 2950
    let cold_cfg = write(
        tmp.path(),
        "cold.yaml",
        &HYSTERESIS.replace("simulation: {continuation: up_down}\n", ""),
    );
    let cold = tmp.path().join("cold");
    ok(&sweep_out("run", &cold_cfg, &cold, &["--quiet"]));
    let c = read_table(&part(&cold));
    assert_eq!(c.num_rows(), 5);
    assert!(c.column_by_name("branch").unwrap().is_null(0));
    let cold_force = common::f64_column(&c, "mesh_force_amp_n");
    // the cold start at 2950 rpm lands on the rattling orbit, which only the down branch keeps
    assert!((cold_force.value(2) - force.value(7)).abs() <= 1e-5 * force.value(7));

    // a resumed run keeps the complete part (its rows checked in path order)
    let again = sweep_out("run", &cfg, &out, &["--resume"]);
    ok(&again);
    let text = common::stderr(&again);
    assert!(text.contains("0 parts written, 1 kept"), "{text}");
}

#[test]
fn a_study_that_cannot_be_continued_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let speed_first = "name: x
simulation: {continuation: up}
design:
  full_factorial:
    speed_rpm: {values: [1000, 1500]}
    torque_nm: {values: [20, 50]}
";
    let cfg = write(tmp.path(), "a.yaml", speed_first);
    assert_clear_error(
        &sweep(&["plan", s(&cfg)]),
        &[
            "simulation.continuation",
            "speed_rpm must be the last variable",
        ],
    );
    let random = "name: x
simulation: {continuation: down}
design:
  monte_carlo:
    samples: 4
    variables:
      speed_rpm: {uniform: {min: 1000, max: 2000}}
";
    let cfg = write(tmp.path(), "b.yaml", random);
    assert_clear_error(
        &sweep(&["plan", s(&cfg)]),
        &["simulation.continuation", "full_factorial"],
    );
    let fixed = "name: x
simulation: {continuation: up_down, periodic_steady_state: false}
design:
  full_factorial:
    speed_rpm: {values: [1000, 2000]}
";
    let cfg = write(tmp.path(), "c.yaml", fixed);
    assert_clear_error(
        &sweep(&["plan", s(&cfg)]),
        &["simulation.continuation", "periodic mode"],
    );
    let wrong = "name: x
simulation: {continuation: sideways}
design:
  full_factorial:
    speed_rpm: {values: [1000, 2000]}
";
    let cfg = write(tmp.path(), "d.yaml", wrong);
    assert_clear_error(&sweep(&["plan", s(&cfg)]), &["sideways", "up_down"]);
}
