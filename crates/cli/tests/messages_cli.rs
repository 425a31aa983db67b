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

/// No order is 0: a sweep reaching `fluct_order: 0` leaves `fluct` out of its default orders,
/// and refuses a listed one; `sweep simulate` the same for one case.
#[test]
fn fluct_is_no_order_without_a_ripple() {
    let dir = tempfile::tempdir().unwrap();
    let body = "simulation: {periodic_steady_state: false, settle_s: 0.002, window_s: 0.002}\n\
                design:\n  full_factorial:\n    fluct_order: {values: [0, 2]}\n";
    let f = dir.path().join("ripple.yaml");
    std::fs::write(&f, format!("name: ripple\norders: [2, fluct]\n{body}")).unwrap();
    let o = sweep(&["plan", f.to_str().unwrap()]);
    assert_clear_error(&o, &["orders", "`fluct`", "fluct_order", "reaches 0"]);

    std::fs::write(&f, format!("name: ripple\n{body}")).unwrap();
    let out = dir.path().join("out");
    let o = sweep(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let part = std::fs::read_dir(out.join("points"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "parquet"))
        .unwrap();
    let t = common::read_table(&part);
    let names: Vec<String> = t
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    assert!(
        names.iter().any(|n| n == "support_accel_y_o2_ms2"),
        "{names:?}"
    );
    assert!(
        names.iter().any(|n| n == "support_accel_y_omesh_ms2"),
        "{names:?}"
    );
    assert!(!names.iter().any(|n| n.contains("_ofluct_")), "{names:?}");

    let o = sweep(&["simulate", "--set", "fluct_order=0", "--orders", "fluct"]);
    assert_clear_error(&o, &["--orders", "fluct_order", "0 here"]);
}
