//! Directed fuzz of the study-file loaders (the random one is `fuzz_inputs.rs`): the inputs the
//! second fault probe found taken for something else, generated over every parameter, every
//! shape of order token and every design at and past its size limits, each checked against a
//! rule stated independently of the engine:
//!
//! - a boolean is a switch's value only: `true`/`false` for any other parameter, in `--set`, a
//!   case file or a sweep's `base`, is refused naming the parameter;
//! - an order token is accepted exactly when the grammar of docs/model.md §10c allows it (a
//!   number from 0.001 to 5000 with at most three decimals, `fluct`, `mesh`, `<m>mesh` with m
//!   a whole number from 2 to 100 without sign or leading zero), and then names a short column;
//! - a design at its point limit plans, one past it is refused, and neither takes long: each
//!   plan runs on its own thread, and one that takes more than [`PLAN_HANG`] fails the test.

use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use drivesweep_model::orders::{column_name, Order, SIGNALS};
use drivesweep_model::{Kind, PARAMS};
use drivesweep_sweep::case::{parse_set, CaseFile};
use drivesweep_sweep::plan::{Plan, ABSOLUTE_MAX_POINTS};
use drivesweep_sweep::SweepFile;

/// Longest a plan of any design at its limits may take (`sweep plan` answers in under a
/// second; this bound is generous for a loaded 2-core machine).
const PLAN_HANG: Duration = Duration::from_secs(10);

/// The default `limits.max_points` (docs: the README's *Limits*).
const DEFAULT_MAX_POINTS: u64 = 100_000_000;

/// A sweep file read and resolved as `sweep plan` does before its calibration: `Ok` with the
/// points and the refusal limits' verdict (`Plan::check_limits`, from the sizes alone), or the
/// refusal. Fails the test when it takes longer than [`PLAN_HANG`].
fn plan(text: &str, dir: &Path) -> Result<(u64, Result<(), String>), String> {
    let path = dir.join("directed.yaml");
    std::fs::write(&path, text).unwrap();
    let (tx, rx) = mpsc::channel();
    let shown = path.display().to_string();
    std::thread::spawn(move || {
        let r = SweepFile::read(&path)
            .map_err(|e| e.to_string())
            .and_then(|f| Plan::resolve(&f, &shown, None).map_err(|e| e.to_string()))
            .map(|p| {
                let _ = (p.base_period(), p.steps_per_point(), p.parts());
                let _ = drivesweep_sweep::run::resolved_yaml(&p);
                (p.points, p.check_limits(false))
            });
        let _ = tx.send(r);
    });
    let start = Instant::now();
    match rx.recv_timeout(PLAN_HANG) {
        Ok(r) => r,
        Err(_) => panic!(
            "planning took more than {PLAN_HANG:?} ({:?} so far):\n{text}",
            start.elapsed()
        ),
    }
}

#[test]
fn booleans_are_refused_for_every_parameter_but_a_switch() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    for spec in PARAMS.iter() {
        let name = spec.name;
        let switch = spec.kind == Kind::Flag;
        for word in ["true", "false", "True", "FALSE"] {
            let r = parse_set(&format!("{name}={word}"));
            if switch {
                assert!(r.is_ok(), "--set {name}={word}: {r:?}");
            } else {
                let e = r.unwrap_err().to_string();
                assert!(e.contains(name) && e.contains("allowed"), "{e}");
            }
        }
        let simulation = drivesweep_model::params::SIMULATION_NAMES.contains(&name);
        for word in ["true", "false"] {
            let case = CaseFile::parse(&format!("{name}: {word}\n"), "case.yaml");
            if switch {
                assert!(case.is_ok(), "{name}: {word}: {case:?}");
                continue;
            }
            let e = case.unwrap_err().to_string();
            assert!(e.contains(name) && e.contains("line 1"), "{e}");
            // a setting is written in `simulation:`, a parameter in `base:`
            let section = if simulation { "simulation" } else { "base" };
            let text = format!(
                "name: b\n{section}: {{{name}: {word}}}\ndesign:\n  full_factorial:\n    \
                 torque_nm: {{values: [50]}}\n"
            );
            let e = plan(&text, dir.path()).unwrap_err();
            assert!(e.contains(name), "{section} {name}: {word}: {e}");
        }
        checked += 1;
    }
    assert_eq!(checked, PARAMS.len());
}

/// The grammar of docs/model.md §10c, written from its words.
fn order_allowed(token: &str) -> bool {
    let t = token.trim();
    if t == "fluct" || t == "mesh" {
        return true;
    }
    if let Some(m) = t.strip_suffix("mesh") {
        let whole = !m.is_empty() && m.bytes().all(|b| b.is_ascii_digit()) && !m.starts_with('0');
        return whole && m.parse::<u32>().is_ok_and(|m| (2..=100).contains(&m));
    }
    let Ok(v) = t.parse::<f64>() else {
        return false;
    };
    // three decimals: v is the nearest double of a whole number of thousandths
    let thousandths = (v * 1000.0).round();
    (0.001..=5000.0).contains(&v) && thousandths / 1000.0 == v
}

#[test]
fn order_tokens_are_accepted_exactly_as_the_grammar_says() {
    const PIECES: &[&str] = &[
        "0", "1", "2", "5", "9", ".", "e", "-", "+", "mesh", "fluct", " ", "00", "5000", "0.001",
        "1e3", "inf", "nan", "x", "100", "101", "e-3", "_",
    ];
    let mut tokens: Vec<String> = [
        "5e-324", "1mesh", "01mesh", "+2mesh", "2mesh", "100mesh", "101mesh", "0.0005", "1.2345",
        "4999.999", "fluct", "-1", "1e300", "0", "0.001", "5000", "5000.001", "1e-3", "2.",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut state = 0x2701_0DE5u64;
    for _ in 0..3000 {
        let mut t = String::new();
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        for k in 0..1 + (state >> 60) % 4 {
            let i = (state >> (8 * k + 8)) as usize % PIECES.len();
            t.push_str(PIECES[i]);
        }
        tokens.push(t);
    }
    let mut accepted = 0;
    for t in &tokens {
        let got = Order::parse(t);
        assert_eq!(got.is_ok(), order_allowed(t), "`{t}`: {got:?}");
        match got {
            Ok(o) => {
                accepted += 1;
                for sig in &SIGNALS {
                    let c = column_name(sig, &o);
                    assert!(c.len() <= 40, "`{t}` makes column {c}");
                }
            }
            Err(e) => assert!(e.contains("is not an order") && e.contains("5000"), "{e}"),
        }
    }
    assert!(
        accepted > 100,
        "only {accepted} of {} accepted",
        tokens.len()
    );
}

#[test]
fn designs_at_and_past_their_point_limits_plan_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let monte_carlo =
        "monte_carlo:\n    samples: N\n    variables:\n      torque_nm: {uniform: {min: 50, max: 60}}";
    let latin =
        "latin_hypercube:\n    samples: N\n    variables:\n      torque_nm: {min: 50, max: 60}";
    let sobol = "sobol:\n    samples: N\n    variables:\n      torque_nm: {min: 50, max: 60}";
    let (m, a) = (Some(ABSOLUTE_MAX_POINTS), ABSOLUTE_MAX_POINTS);
    // the points limit (limits.max_points, default 10⁸), the absolute one (10¹², even forced),
    // and the Sobol sequence's own (2³¹ − 1 base samples)
    let sobol_max = (1u64 << 31) - 1;
    let cases = [
        (monte_carlo, DEFAULT_MAX_POINTS, None, "runs"),
        (monte_carlo, DEFAULT_MAX_POINTS + 1, None, "needs --force"),
        (monte_carlo, a, None, "needs --force"),
        (monte_carlo, a, m, "runs"),
        (monte_carlo, a + 1, m, "refused"),
        (latin, DEFAULT_MAX_POINTS, None, "runs"),
        (latin, DEFAULT_MAX_POINTS + 1, None, "needs --force"),
        (latin, a, m, "runs"),
        (latin, a + 1, m, "refused"),
        (sobol, DEFAULT_MAX_POINTS, None, "runs"),
        (sobol, sobol_max, None, "needs --force"),
        (sobol, sobol_max, m, "runs"),
        (sobol, sobol_max + 1, m, "refused"),
    ];
    for (design, n, max_points, verdict) in cases {
        let limits = max_points.map_or(String::new(), |m| format!("limits: {{max_points: {m}}}\n"));
        let text = format!(
            "name: big\nseed: 3\n{limits}design:\n  {}\n",
            design.replace("samples: N", &format!("samples: {n}"))
        );
        let r = plan(&text, dir.path());
        match verdict {
            "runs" => assert_eq!(
                r.as_ref().map(|(p, s)| (*p, s.is_ok())),
                Ok((n, true)),
                "{text}"
            ),
            "needs --force" => {
                let (points, size) = r.unwrap_or_else(|e| panic!("{text}: {e}"));
                assert_eq!(points, n);
                assert!(size.unwrap_err().contains("--force"), "{text}");
            }
            _ => {
                let e = r.unwrap_err();
                assert!(e.contains("samples") || e.contains("points"), "{text}: {e}");
            }
        }
    }
    // a factorial at the limits: 10⁴ levels of each of two variables is 10⁸ points, 10⁶ of
    // each 10¹², one more level past it
    for (levels, verdict) in [
        (10_000u64, "runs"),
        (10_001, "needs --force"),
        (1_000_001, "refused"),
    ] {
        let text = format!(
            "name: big\nlimits: {{max_points: {DEFAULT_MAX_POINTS}}}\ndesign:\n  full_factorial:\n    \
             torque_nm: {{min: 50, max: 60, levels: {levels}}}\n    \
             backlash_mm: {{min: 0.1, max: 0.2, levels: {levels}}}\n"
        );
        let r = plan(&text, dir.path());
        match verdict {
            "runs" => assert!(r.as_ref().is_ok_and(|(_, s)| s.is_ok()), "{r:?}"),
            "needs --force" => assert!(r.unwrap().1.unwrap_err().contains("--force")),
            _ => assert!(r.unwrap_err().contains("points")),
        }
    }
}
