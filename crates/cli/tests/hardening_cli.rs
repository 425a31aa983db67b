//! Regression tests of the `sweep` program's edges: numeric options outside their range
//! (refused by name and range, exit 2, never a panic or a NaN), a closed stdout (quiet, exit
//! 0, the work done), `--threads 0`, shards beyond the parts, and the plan's estimate.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::Instant;

use common::*;

/// A sweep file of the repository's `sweeps/`.
fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../sweeps")
        .join(name)
}

/// A small Sobol/Saltelli dataset (two variables, 16 blocks).
fn saltelli_dataset(tmp: &Path) -> PathBuf {
    let out = tmp.join("sobol");
    let file = write(
        tmp,
        "sobol.yaml",
        "name: sobol\nseed: 0\nsimulation: {dt_s: 1.0e-5}\n\
         design:\n  sobol:\n    samples: 16\n    saltelli: true\n    variables:\n      \
         flywheel_inertia_kgm2: {min: 0.1, max: 0.3}\n      backlash_mm: {min: 0.1, max: 0.2}\n",
    );
    ok(&sweep_out("run", &file, &out, &["--quiet"]));
    out
}

/// `sweep args…` with its standard output a pipe whose reading end is already closed: the
/// first write fails with EPIPE.
fn sweep_into_closed_pipe(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    sweep_command(args)
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .expect("run sweep")
}

/// A closed pipe: exit 0 and nothing on stderr (no "Broken pipe", no panic).
fn assert_quiet_success(o: &Output, what: &str) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{what}: exit {:?}, stderr: {err}",
        o.status.code()
    );
    assert!(err.is_empty(), "{what}: stderr not empty: {err}");
}

#[test]
fn sensitivity_level_and_resamples_outside_their_range_are_refused_by_name() {
    // --level 1.5 panicked (index out of bounds); NaN and --resamples 0 printed NaN intervals
    let tmp = tempfile::tempdir().unwrap();
    let dir = saltelli_dataset(tmp.path());
    for level in ["1.5", "1", "-1", "0", "NaN", "inf"] {
        let o = sweep(&["sensitivity", s(&dir), "--level", level]);
        assert_clear_error(&o, &["`level`", "--level", "(0, 1)"]);
    }
    for resamples in ["0", "1", "99", "1000001"] {
        let o = sweep(&["sensitivity", s(&dir), "--resamples", resamples]);
        assert_clear_error(&o, &["`resamples`", "--resamples", "100 to 1000000"]);
    }
    // refused before anything is written
    assert!(!dir.join("sensitivity.parquet").exists());
    // the edges of the ranges work and give finite intervals
    let text = ok(&sweep(&[
        "sensitivity",
        s(&dir),
        "--level",
        "0.5",
        "--resamples",
        "100",
    ]));
    assert!(!text.contains("NaN"), "{text}");
    assert!(text.contains("S1 [50 % CI]"), "{text}");
}

#[test]
fn threads_zero_is_refused_everywhere() {
    // bench --threads 0 printed "speed-up inf×"; plan --threads 0 blamed the model
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let cases: [&[&str]; 4] = [
        &["bench", "--threads", "0", "--sets", "8", "--steps", "10"],
        &["plan", s(&cfg), "--threads", "0"],
        &["bench", "--threads", "5000", "--sets", "8", "--steps", "10"],
        &["plan", s(&cfg), "--threads=-1"],
    ];
    for args in cases {
        let o = sweep(args);
        assert_clear_error(&o, &["--threads"]);
        assert!(o.stdout.is_empty(), "{args:?}: printed something");
    }
    let o = sweep(&["bench", "--threads", "0"]);
    assert_clear_error(&o, &["1..=4096"]);
    // `run` refuses it too (in the engine)
    let o = sweep_out("run", &cfg, &tmp.path().join("out"), &["--threads", "0"]);
    assert_clear_error(&o, &["--threads"]);
}

#[test]
fn bench_and_slurm_numbers_outside_their_range_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let out = tmp.path().join("slurm");
    for (args, needle) in [
        (vec!["bench", "--sets", "0"], "--sets 0"),
        (
            vec!["bench", "--sets", "2000000", "--steps", "1"],
            "--sets 2000000",
        ),
        (vec!["bench", "--steps", "0"], "--steps 0"),
        (
            vec!["slurm", s(&cfg), "--shards", "0", "--out", s(&out)],
            "--shards",
        ),
        (
            vec![
                "slurm",
                s(&cfg),
                "--shards",
                "1",
                "--cpus-per-task",
                "0",
                "--out",
                s(&out),
            ],
            "--cpus-per-task",
        ),
        (
            vec![
                "slurm",
                s(&cfg),
                "--shards",
                "1",
                "--time",
                "2h",
                "--out",
                s(&out),
            ],
            "--time \"2h\"",
        ),
        (
            vec![
                "slurm",
                s(&cfg),
                "--shards",
                "1",
                "--partition",
                "a\n#SBATCH --x",
                "--out",
                s(&out),
            ],
            "--partition",
        ),
    ] {
        assert_clear_error(&sweep(&args), &[needle]);
    }
    assert!(!out.exists(), "a refused slurm wrote {}", out.display());
}

#[test]
fn slurm_shards_beyond_the_parts_say_how_many_there_are_and_how_to_get_more() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let out = tmp.path().join("out");
    let o = sweep(&["slurm", s(&cfg), "--shards", "4", "--out", s(&out)]);
    assert_clear_error(
        &o,
        &[
            "--shards 4",
            "1 part file of up to 100000 points",
            "--shards 1 or fewer",
            "part_points: 1}",
            "at least 4 parts",
        ],
    );
    assert!(!out.exists());
}

#[test]
fn the_readmes_slurm_command_runs_as_written() {
    // `sweep slurm sweeps/monte-carlo.yaml --shards 16 …` was refused ("only 1 part files")
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mc");
    let text = ok(&sweep(&[
        "slurm",
        s(&example("monte-carlo.yaml")),
        "--shards",
        "16",
        "--cpus-per-task",
        "8",
        "--partition",
        "compute",
        "--time",
        "02:00:00",
        "--out",
        s(&out),
    ]));
    assert!(text.contains("sweep.sbatch"), "{text}");
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    for needle in [
        "#SBATCH --array=0-15",
        "#SBATCH --cpus-per-task=8",
        "#SBATCH --partition=compute",
        "#SBATCH --time=02:00:00",
        "--shard \"${SLURM_ARRAY_TASK_ID}/16\"",
    ] {
        assert!(script.contains(needle), "`{needle}` missing: {script}");
    }
}

#[test]
fn a_closed_stdout_ends_every_command_quietly_with_its_work_done() {
    // `sweep params | head` ended with "Broken pipe" and exit 2 (println! panicked)
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let dir = saltelli_dataset(tmp.path());
    let slurm_out = tmp.path().join("slurm");
    let sim_out = tmp.path().join("sim");
    let cases: Vec<Vec<&str>> = vec![
        vec!["params"],
        vec!["params", "--json"],
        vec!["modes"],
        vec!["modes", "--json"],
        vec!["simulate", "--json"],
        vec!["simulate", "--out", s(&sim_out)],
        vec!["plan", s(&cfg)],
        vec!["bench", "--sets", "8", "--steps", "10", "--threads", "1"],
        vec!["bench", "--sets", "8", "--steps", "10", "--json"],
        vec!["sensitivity", s(&dir), "--resamples", "100"],
        vec!["plot", s(&dir)],
        vec!["report", s(&dir)],
        vec!["slurm", s(&cfg), "--shards", "1", "--out", s(&slurm_out)],
        vec!["--help"],
        vec!["params", "--help"],
    ];
    for args in &cases {
        assert_quiet_success(&sweep_into_closed_pipe(args), &args.join(" "));
    }
    // the work was done before the printing stopped
    for f in [
        dir.join("sensitivity.parquet"),
        dir.join("report.html"),
        slurm_out.join("sweep.sbatch"),
        sim_out.join("measures.json"),
    ] {
        assert!(f.is_file(), "{} missing", f.display());
    }
    assert!(dir.join("figures").is_dir());
}

#[test]
fn a_full_stdout_is_still_an_error() {
    // only a closed pipe is quiet: a write that fails otherwise (a full disk) is reported
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // not Linux
    };
    let o = sweep_command(&["params"])
        .stdout(Stdio::from(full))
        .output()
        .unwrap();
    assert_clear_error(&o, &["No space left on device"]);
}

#[test]
fn plan_counts_the_periodic_cost_on_the_designs_own_points_quickly() {
    // the estimate once assumed 8 periods (32000 steps) a point; these points, started at
    // their harmonic-balance orbit, take 2 (8000: a period, then the window that confirms
    // it), the fewest a verified answer can take, 5 (20000) from the initial condition
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "small.yaml", SMALL);
    let text = ok(&sweep(&["plan", s(&cfg)]));
    let cost: f64 = text
        .split("cost: ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no cost line: {text}"));
    assert!((8_000.0..=12_000.0).contains(&cost), "{cost}: {text}");
    assert!(text.contains("counted on 6 points"), "{text}");
    // a big design is planned as quickly as a small one: the calibration samples it
    let big = SMALL.replace(
        "backlash_mm: {values: [0.1, 0.2]}",
        "backlash_mm: {min: 0.1, max: 0.2, levels: 1000}\n    \
         support_span_mm: {min: 40, max: 120, levels: 1000}",
    );
    let cfg = write(tmp.path(), "big.yaml", &big);
    let start = Instant::now();
    let text = ok(&sweep(&["plan", s(&cfg)]));
    let secs = start.elapsed().as_secs_f64();
    assert!(text.contains("points: 3000000"), "{text}");
    assert!(text.contains("estimated run time"), "{text}");
    assert!(secs < 20.0, "plan of 3,000,000 points took {secs:.1} s");
}
