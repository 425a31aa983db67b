//! Planning costs nothing per point: every design at its size limits resolves and passes its
//! limits' check (what `sweep plan` does before its calibration) having generated at most
//! [`CHECKED_POINTS`] points, whatever its size.

use std::cell::Cell;

use super::tests::{plan, HEAD};
use super::{Plan, ABSOLUTE_MAX_POINTS, CHECKED_POINTS};

thread_local! {
    /// Points generated on this thread ([`Plan::point`] counts them in tests).
    pub(super) static POINTS_MADE: Cell<u64> = const { Cell::new(0) };
}

/// Resolves `text` and checks its limits as `sweep plan` does; returns the plan and the
/// points it generated.
fn planned(text: &str) -> (Plan, u64) {
    POINTS_MADE.with(|n| n.set(0));
    let p = plan(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let _ = p.check_limits(false);
    (p, POINTS_MADE.with(|n| n.get()))
}

#[test]
fn every_design_at_its_size_limits_plans_without_per_point_work() {
    let vars = "      backlash_mm: {min: 0.1, max: 0.2}\n      torque_nm: {min: 20, max: 150}\n";
    let random = |kind: &str, n: u64, limit: u64| {
        format!(
            "{HEAD}limits: {{max_points: {limit}}}\ndesign:\n  {kind}:\n    samples: {n}\n    variables:\n{vars}"
        )
    };
    let default_limit = crate::study::sweep_file::DEFAULT_MAX_POINTS;
    let mut cases = Vec::new();
    for (n, limit) in [
        (default_limit, default_limit),
        (ABSOLUTE_MAX_POINTS, default_limit),
        (ABSOLUTE_MAX_POINTS, ABSOLUTE_MAX_POINTS),
    ] {
        cases.push(random("latin_hypercube", n, limit));
        cases.push(format!(
            "{HEAD}limits: {{max_points: {limit}}}\ndesign:\n  monte_carlo:\n    samples: {n}\n    variables:\n      \
             mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.01}}}}\n      torque_nm: {{uniform: {{min: 20, max: 150}}}}\n"
        ));
        let side = (n as f64).sqrt() as u64;
        cases.push(format!(
            "{HEAD}limits: {{max_points: {limit}}}\ndesign:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: {side}}}\n    \
             speed_rpm: {{min: 1000, max: 3000, levels: {side}}}\n"
        ));
        // a continuation sweep: the speed levels of each path checked rising
        cases.push(format!(
            "{HEAD}limits: {{max_points: {limit}}}\nsimulation: {{continuation: up}}\ndesign:\n  full_factorial:\n    \
             backlash_mm: {{min: 0.1, max: 0.2, levels: {side}}}\n    speed_rpm: {{min: 1000, max: 3000, levels: {side}}}\n"
        ));
    }
    let sobol = (1u64 << 31) - 1;
    cases.push(format!(
        "{HEAD}design:\n  sobol:\n    samples: {sobol}\n    variables:\n{vars}"
    ));
    cases.push(format!(
        "{HEAD}limits: {{max_points: {ABSOLUTE_MAX_POINTS}}}\ndesign:\n  sobol:\n    samples: {sobol}\n    saltelli: true\n    variables:\n{vars}"
    ));
    for text in &cases {
        let text = text.replace(
            "simulation: {dt_s: 1.0e-5, settle_s: 0.01, window_s: 0.01}\n",
            "",
        );
        let text = if text.contains("continuation") {
            text
        } else {
            format!("simulation: {{dt_s: 1.0e-5}}\n{text}")
        };
        let (p, made) = planned(&text);
        assert!(p.points >= 100_000_000, "{}", p.points);
        assert!(
            made <= CHECKED_POINTS,
            "{} points of {}: {made} generated\n{text}",
            p.design_kind,
            p.points
        );
    }
}
