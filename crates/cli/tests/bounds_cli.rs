//! Requests whose cost had no bound (issue 27): `sweep plan` at every design's size limits is
//! quick, and a design whose slowest point would take too long is refused before it runs.

mod common;

use std::time::Instant;

use common::{assert_clear_error, ok, s, sweep, sweep_out, write};

/// A sweep file: the periodic mode at dt_s = 1e-5 s, `limits`, and `design`.
fn sweep_file(limit: u64, design: &str) -> String {
    format!(
        "name: bounds\nseed: 3\nsimulation: {{dt_s: 1.0e-5}}\nlimits: {{max_points: {limit}}}\n\
         design:\n{design}"
    )
}

#[test]
fn plan_is_quick_on_every_design_at_its_size_limits() {
    // Regression: a Monte Carlo of 1e8 samples took 43 s in `plan` (every draw scanned); a
    // Latin hypercube of 5e8 samples 2 GB and 10 s (its permutations built). The bound
    // below is generous (the plans take about 0.2 s each here, most of it the calibration),
    // so that only work per point can break it.
    let vars = "    variables:\n      backlash_mm: {min: 0.1, max: 0.2}\n      torque_nm: {min: 20, max: 150}\n";
    let tmp = tempfile::tempdir().unwrap();
    let limit = 100_000_000u64;
    let most = 1_000_000_000_000u64;
    let designs = [
        ("monte_carlo", limit, sweep_file(limit, &format!(
            "  monte_carlo:\n    samples: {limit}\n    variables:\n      mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.01}}}}\n      torque_nm: {{uniform: {{min: 20, max: 150}}}}\n"
        ))),
        ("latin_hypercube", limit, sweep_file(limit, &format!("  latin_hypercube:\n    samples: {limit}\n{vars}"))),
        ("latin_hypercube", most, sweep_file(most, &format!("  latin_hypercube:\n    samples: {most}\n{vars}"))),
        ("sobol", (1 << 31) - 1, sweep_file(limit, &format!("  sobol:\n    samples: {}\n{vars}", (1u64 << 31) - 1))),
        ("full_factorial", limit, sweep_file(limit,
            "  full_factorial:\n    backlash_mm: {min: 0.1, max: 0.2, levels: 10000}\n    speed_rpm: {min: 1000, max: 3000, levels: 10000}\n")),
        ("full_factorial", most, sweep_file(most,
            "  full_factorial:\n    backlash_mm: {min: 0.1, max: 0.2, levels: 1000000}\n    speed_rpm: {min: 1000, max: 3000, levels: 1000000}\n")),
        ("continuation", limit, sweep_file(limit,
            "  full_factorial:\n    backlash_mm: {min: 0.1, max: 0.2, levels: 10000}\n    speed_rpm: {min: 1000, max: 3000, levels: 10000}\n")
            .replace("simulation: {dt_s: 1.0e-5}", "simulation: {dt_s: 1.0e-5, continuation: up}")),
    ];
    for (kind, points, text) in designs {
        let cfg = write(tmp.path(), "big.yaml", &text);
        let start = Instant::now();
        let out = ok(&sweep(&["plan", s(&cfg), "--threads", "2"]));
        let secs = start.elapsed().as_secs_f64();
        eprintln!("sweep plan, {kind} of {points} points: {secs:.2} s");
        assert!(out.contains(&format!("points: {points}")), "{out}");
        assert!(secs < 10.0, "{kind} of {points} points: {secs:.1} s");
    }
}

#[test]
fn a_design_reaching_a_speed_too_slow_to_settle_is_refused_before_it_runs() {
    // Regression: `speed_rpm: 1` took 59 s a point, a factorial over 0.5–2.5 rpm minutes,
    // with no word before the run.
    let tmp = tempfile::tempdir().unwrap();
    let text = sweep_file(
        1000,
        "  full_factorial:\n    backlash_mm: {values: [0.1, 0.2]}\n    speed_rpm: {min: 0.5, max: 2.5, levels: 5}\n",
    );
    let cfg = write(tmp.path(), "slow.yaml", &text);
    let start = Instant::now();
    let plan = ok(&sweep(&["plan", s(&cfg)]));
    eprintln!(
        "sweep plan of a 0.5 rpm design: {:.2} s",
        start.elapsed().as_secs_f64()
    );
    assert!(
        plan.contains("slowest point: speed_rpm = 0.5 rpm, T_p = 120 s")
            && plan.contains("about 9.60e7 RK4 steps expected (8 periods), limit 1e7 a point")
            && plan.contains("refused unless forced: speed_rpm:"),
        "{plan}"
    );
    let out = tmp.path().join("out");
    let o = sweep_out("run", &cfg, &out, &["--quiet"]);
    assert_clear_error(
        &o,
        &[
            "speed_rpm",
            "0.5 rpm",
            "10000000 a point",
            "speed_rpm ≥ 4.800 rpm",
            "--force",
        ],
    );
    assert!(!out.exists(), "a refused run wrote {}", out.display());
    // the paper's speeds are far from the limit
    let text = text.replace("{min: 0.5, max: 2.5, levels: 5}", "{values: [500, 4000]}");
    let cfg = write(tmp.path(), "paper.yaml", &text);
    let plan = ok(&sweep(&["plan", s(&cfg)]));
    assert!(
        plan.contains("speed_rpm = 500 rpm") && !plan.contains("refused"),
        "{plan}"
    );
}

#[test]
fn simulate_warns_of_a_slow_case_before_it_runs() {
    // One case runs as asked (no --force for one case), but at 1 rpm (59 s) the wait is said
    // first: the warning is on stderr while the run is still going; the test stops it there.
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let mut child = common::sweep_command(&["simulate", "--set", "speed_rpm=1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        line.starts_with(
            "warning: speed_rpm = 1 rpm: this case is expected to take 4.80e7 RK4 steps"
        ) && line.contains("more than the 10000000 a sweep point may take"),
        "{line}"
    );
    assert!(running, "the warning came after the run");
    // a usual speed: no warning
    let o = sweep(&["simulate", "--set", "speed_rpm=1500", "--json"]);
    ok(&o);
    assert!(
        !common::stderr(&o).contains("warning"),
        "{}",
        common::stderr(&o)
    );
}
