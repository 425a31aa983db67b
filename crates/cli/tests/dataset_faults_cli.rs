//! A dataset folder holds only what its run wrote, and says when it is not whole: files in
//! `points/` that are not parts of the sweep (moved aside by a run, refused by the readers),
//! a dataset missing parts (`plot` and `report` say what is missing), a file-size limit or a
//! full disk (reported like a full disk, nothing partial left), and what a resumed run's
//! closing line counts.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::*;

/// A Monte Carlo sweep of `samples` quick points in parts of `part_points`.
fn mc(samples: u64, part_points: u64) -> String {
    quick_monte_carlo("data", 3, samples, part_points)
}

/// The names in `dir`, sorted (none when it does not exist).
fn names(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut n: Vec<String> = entries
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

/// The rows a reader of `DIR/points` gets that takes every `*.parquet` there (pandas,
/// polars, pyarrow, DuckDB).
fn rows_read_by_any_reader(dir: &Path) -> usize {
    names(&dir.join("points"))
        .iter()
        .filter(|n| n.ends_with(".parquet"))
        .map(|n| read_table(&dir.join("points").join(n)).num_rows())
        .sum()
}

/// The part names `part-0000k-of-0000n.parquet` for k in 0..n, and `_SUCCESS`.
fn whole(n: u64) -> Vec<String> {
    let mut v: Vec<String> = (0..n)
        .map(|k| format!("part-{k:05}-of-{n:05}.parquet"))
        .collect();
    v.push("_SUCCESS".to_string());
    v.sort();
    v
}

#[test]
fn stray_files_in_points_are_refused_by_readers_and_moved_aside_by_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(100, 10));
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    let points = out.join("points");
    let strays = [
        "part-00011-of-00012.parquet",
        "part-00004-of-00010 (copy).parquet",
        "extra.parquet",
    ];
    for s in strays {
        std::fs::copy(points.join("part-00004-of-00010.parquet"), points.join(s)).unwrap();
    }
    assert_eq!(rows_read_by_any_reader(&out), 130);
    // the engine's readers do not take them for rows: refused, each named
    for cmd in ["plot", "report"] {
        let o = sweep(&[cmd, s(&out)]);
        let mut needles = vec!["not of this dataset", "10 parts", "--resume"];
        needles.extend(strays);
        assert_clear_error(&o, &needles);
    }
    let o = sweep_out("run", &cfg, &out, &["--resume", "--quiet"]);
    ok(&o);
    let err = stderr(&o);
    for s in strays {
        let moved = out.join(".drivesweep/stray").join(s);
        assert!(
            err.contains(&format!(
                "{} is not a part of this sweep",
                points.join(s).display()
            )) && err.contains(&moved.display().to_string()),
            "{s} not named as moved: {err}"
        );
        assert!(moved.is_file(), "{s} lost");
    }
    assert_eq!(names(&points), whole(10));
    assert_eq!(rows_read_by_any_reader(&out), 100);
    assert_eq!(read_json(&out.join("summary.json"))["parts_kept"], 10);
    ok(&sweep(&["plot", s(&out)]));
}

#[test]
fn resume_or_shards_into_a_folder_of_other_files_move_them_aside() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(40, 10));
    let out = tmp.path().join("out");
    std::fs::create_dir_all(out.join("points/older")).unwrap();
    std::fs::write(out.join("points/notes.txt"), b"rig log").unwrap();
    std::fs::write(out.join("points/older/x.parquet"), b"PAR1").unwrap();
    // a Slurm array's own files beside points/ stay where they are
    std::fs::write(out.join("sweep.sbatch"), b"#!/bin/bash").unwrap();
    // the shards of one sweep, one after the other: the other shard's parts are this
    // sweep's parts, and the first shard moves the strays aside
    ok(&sweep_out(
        "run",
        &cfg,
        &out,
        &["--shard", "0/2", "--resume", "--quiet"],
    ));
    assert_eq!(
        names(&out.join("points")),
        ["part-00000-of-00004.parquet", "part-00001-of-00004.parquet"]
    );
    assert_eq!(
        names(&out.join(".drivesweep/stray")),
        ["notes.txt", "older"]
    );
    assert!(out.join("sweep.sbatch").is_file());
    // before its last shard the dataset is incomplete, and plot says so without failing
    let o = sweep(&["plot", s(&out)]);
    ok(&o);
    assert!(
        stderr(&o).contains(
            "incomplete: 2 of 4 parts missing (points 20..40), 20 of 40 points (a sharded run"
        ),
        "{}",
        stderr(&o)
    );
    ok(&sweep_out(
        "run",
        &cfg,
        &out,
        &["--shard", "1/2", "--resume", "--quiet"],
    ));
    assert_eq!(names(&out.join("points")), whole(4));
    let o = sweep(&["plot", s(&out)]);
    ok(&o);
    assert!(!stderr(&o).contains("incomplete"), "{}", stderr(&o));
    assert_eq!(rows_read_by_any_reader(&out), 40);
}

#[test]
fn overwrite_replaces_another_sweeps_dataset_and_moves_other_files_aside() {
    let tmp = tempfile::tempdir().unwrap();
    let other = write(tmp.path(), "other.yaml", &mc(36, 3));
    let cfg = write(tmp.path(), "mc.yaml", &mc(40, 10));
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &other, &out, &["--quiet"]));
    assert_eq!(names(&out.join("points")), whole(12));
    std::fs::write(out.join("points/extra.parquet"), b"PAR1").unwrap();
    let o = sweep_out("run", &cfg, &out, &["--overwrite", "--quiet"]);
    ok(&o);
    let err = stderr(&o);
    // the replaced sweep's 12 parts are gone without a word: --overwrite asked for that
    assert!(
        err.contains("extra.parquet is not a part of the dataset being replaced"),
        "{err}"
    );
    assert!(!err.contains("part-00011-of-00012"), "{err}");
    assert_eq!(names(&out.join("points")), whole(4));
    assert_eq!(names(&out.join(".drivesweep/stray")), ["extra.parquet"]);
    assert_eq!(rows_read_by_any_reader(&out), 40);

    // a folder holding no dataset: nothing of it removed unsaid, nothing left in points/
    let plain = tmp.path().join("plain");
    std::fs::create_dir_all(plain.join("points")).unwrap();
    std::fs::write(plain.join("points/part-00000-of-00004.parquet"), b"PAR1").unwrap();
    std::fs::write(plain.join("summary.json"), b"{}").unwrap();
    std::fs::write(plain.join("notes.md"), b"mine").unwrap();
    let o = sweep_out("run", &cfg, &plain, &["--overwrite", "--quiet"]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("part-00000-of-00004.parquet is not a part of a dataset")
            && err.contains("holds no sweep.yaml"),
        "{err}"
    );
    assert!(err.contains("removed `summary.json`"), "{err}");
    assert_eq!(
        std::fs::read(plain.join(".drivesweep/stray/part-00000-of-00004.parquet")).unwrap(),
        b"PAR1"
    );
    assert_eq!(std::fs::read(plain.join("notes.md")).unwrap(), b"mine");
    assert_eq!(names(&plain.join("points")), whole(4));
}

#[test]
fn plot_and_report_of_an_incomplete_dataset_say_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(100, 32));
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    std::fs::remove_file(out.join("points/part-00001-of-00004.parquet")).unwrap();
    let missing = "incomplete: 1 of 4 parts missing (points 32..64), 68 of 100 points";
    let o = sweep(&["plot", s(&out)]);
    ok(&o);
    assert!(
        stderr(&o).contains(&format!("warning: {}: {missing}", out.display())),
        "{}",
        stderr(&o)
    );
    let o = sweep(&["report", s(&out)]);
    ok(&o);
    assert!(stderr(&o).contains(missing), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains(missing),
        "the page does not say what is missing"
    );
    // a whole dataset says nothing of the kind
    ok(&sweep_out("run", &cfg, &out, &["--resume", "--quiet"]));
    let o = sweep(&["report", s(&out)]);
    ok(&o);
    assert!(!stderr(&o).contains("incomplete"), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains("incomplete:"));
}

/// `sweep args…` under a file-size limit of `kib` KiB (`ulimit -f`), SIGXFSZ at its default
/// action (ending the process) as a shell leaves it.
fn sweep_limited(kib: u64, args: &[&str]) -> Output {
    let script = format!("trap - XFSZ; ulimit -f {kib}; exec \"$0\" \"$@\"");
    Command::new("bash")
        .args(["-c", &script, env!("CARGO_BIN_EXE_sweep")])
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_file_size_limit_is_reported_as_a_full_disk_is_and_leaves_nothing_partial() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(40, 20));
    let out = tmp.path().join("out");
    // sweep.yaml fits in 20 KiB, a part (about 40 kB) does not
    let o = sweep_limited(20, &["run", s(&cfg), "--out", s(&out), "--quiet"]);
    assert_clear_error(
        &o,
        &[
            "cannot write the part",
            "part-00000-of-00002.parquet.partial (removed)",
            "File too large",
            "file-size limit (`ulimit -f`)",
            "needs about",
        ],
    );
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
    assert!(names(&out.join("points")).is_empty());
    // the folder is the start of this sweep's run: --resume completes it without the limit
    ok(&sweep_out("run", &cfg, &out, &["--resume", "--quiet"]));
    assert_eq!(names(&out.join("points")), whole(2));

    let sim = tmp.path().join("sim");
    let o = sweep_limited(20, &["simulate", "--out", s(&sim)]);
    assert_clear_error(
        &o,
        &[
            "timeseries.parquet.partial (removed)",
            "File too large",
            "ulimit -f",
        ],
    );
    assert!(!sim.exists(), "{:?}", names(&sim));
}

#[test]
fn no_room_for_a_single_byte_names_the_file_and_leaves_no_folder_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(40, 20));
    // a limit of 0: every write fails, as on a full disk
    let out = tmp.path().join("out");
    let o = sweep_limited(0, &["run", s(&cfg), "--out", s(&out), "--quiet"]);
    assert_clear_error(&o, &[".drivesweep", "File too large"]);
    assert!(!out.exists(), "left: {:?}", names(&out));
    // a folder that was there before stays, empty as it was
    std::fs::create_dir_all(&out).unwrap();
    let o = sweep_limited(0, &["run", s(&cfg), "--out", s(&out), "--quiet"]);
    assert_clear_error(&o, &[".drivesweep"]);
    assert!(names(&out).is_empty(), "left: {:?}", names(&out));
    let sim = tmp.path().join("sim");
    let o = sweep_limited(0, &["simulate", "--out", s(&sim)]);
    assert_clear_error(&o, &["timeseries.parquet.partial (removed)"]);
    assert!(!sim.exists(), "{:?}", names(&sim));
}

#[test]
fn a_resumed_run_says_how_many_points_it_kept_and_rates_the_simulated_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(100, 10));
    let out = tmp.path().join("out");
    ok(&sweep_out("run", &cfg, &out, &["--quiet"]));
    for k in [3, 7] {
        std::fs::remove_file(out.join(format!("points/part-{k:05}-of-00010.parquet"))).unwrap();
    }
    let o = sweep_out("run", &cfg, &out, &["--resume"]);
    ok(&o);
    let err = stderr(&o);
    assert!(
        err.contains("100 points (80 kept from an earlier run, 20 simulated; 100 ok"),
        "{err}"
    );
    assert!(err.contains(" points/s simulated"), "{err}");
    assert!(err.contains("2 parts written, 8 kept"), "{err}");
    // the progress line too: the kept points are done, but not in the rate
    assert!(
        err.contains("100/100 points (100.0 %, 80 kept from an earlier run), ")
            && err.contains(" points/s simulated, elapsed "),
        "{err}"
    );
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["points"], 100);
    assert_eq!(s["points_kept"], 80);
    assert_eq!(s["points_simulated"], 20);
    let rate = s["points_per_s"].as_f64().unwrap();
    let wall = s["wall_time_s"].as_f64().unwrap();
    assert!(
        (rate * wall - 20.0).abs() < 1e-6 * 20.0,
        "points_per_s {rate} × wall_time_s {wall} is not the 20 simulated points"
    );
    // every part kept: nothing simulated, no rate to give
    let o = sweep_out("run", &cfg, &out, &["--resume"]);
    ok(&o);
    assert!(
        stderr(&o).contains("(100 kept from an earlier run, 0 simulated;")
            && stderr(&o).contains("s, nothing simulated, ")
            && stderr(&o).contains("; 0 parts written, 10 kept"),
        "{}",
        stderr(&o)
    );
}
