//! What the `sweep` program says of inputs taken for something else (issue 27's second fault
//! probe): booleans for real parameters, order tokens, numbers too long to print.

mod common;

use common::{assert_clear_error, stderr, sweep};

/// `true` is a switch's value; for a real or whole parameter it is refused, naming it.
#[test]
fn booleans_for_real_parameters_are_refused() {
    for set in [
        "torque_nm=true",
        "governor_bandwidth_hz=false",
        "pinion_teeth=TRUE",
    ] {
        let o = sweep(&["simulate", "--set", set]);
        let name = set.split('=').next().unwrap();
        assert_clear_error(&o, &[name, "is a number, not"]);
    }
}

/// A number far from its range is shown in a few characters, not its 301 digits.
#[test]
fn huge_numbers_are_shown_short() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("base: {torque_nm: 1e300}\ndesign:\n  full_factorial:\n    backlash_mm: {values: [0.1]}\n", "1e300"),
        ("design:\n  full_factorial:\n    backlash_mm: {values: [0.1, 1e300]}\n", "reaches 1e300"),
        (
            "design:\n  monte_carlo:\n    samples: 10\n    variables:\n      \
             backlash_mm: {uniform: {min: 0.1, max: 1e300}}\n",
            "1e300",
        ),
    ];
    for (body, needle) in cases {
        let f = dir.path().join("big.yaml");
        std::fs::write(&f, format!("name: big\n{body}")).unwrap();
        let o = sweep(&["plan", f.to_str().unwrap()]);
        assert_clear_error(&o, &[needle]);
        let e = stderr(&o);
        assert!(!e.contains("0000000000000000"), "{e}");
        assert!(e.len() < 600, "{e}");
    }
}

/// `--orders -1` is an order refused by the grammar, not an unknown option.
#[test]
fn a_negative_order_is_refused_as_an_order() {
    for cmd in [
        &["simulate"][..],
        &["campbell", "--out", "/nonexistent/never"][..],
    ] {
        let mut args = cmd.to_vec();
        args.extend(["--orders", "-1"]);
        let o = sweep(&args);
        assert_clear_error(
            &o,
            &["--orders", "`-1` is not an order", "from 0.001 to 5000"],
        );
    }
}
