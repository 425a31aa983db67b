//! What `sweep run` does when things go wrong around it: damaged parts found by `--resume`,
//! a second run on a folder in use, SIGTERM, a full disk, and a folder reached by another
//! path or moved. In each case nothing is lost and nothing wrong is presented as complete.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use arrow::array::ArrayRef;
use common::*;

/// A Monte Carlo sweep of `samples` points in parts of `part_points`, on the periodic steady
/// state (quick points).
fn mc(samples: u64, part_points: u64) -> String {
    quick_monte_carlo("faults", 5, samples, part_points)
}

/// A sweep whose points take long enough (fixed mode, 20,000 steps each, parts of 7) for a
/// signal or a second run to land while it writes.
fn slow() -> String {
    "name: slow
seed: 11
simulation: {dt_s: 1.0e-5, periodic_steady_state: false, settle_s: 0.15, window_s: 0.05}
output: {part_points: 7}
design:
  monte_carlo:
    samples: 120
    variables:
      flywheel_inertia_kgm2: {uniform: {min: 0.1, max: 0.3}}
"
    .to_string()
}

/// The part files of a dataset folder (in its `points/`), sorted.
fn parts(dir: &Path) -> Vec<PathBuf> {
    let points = dir.join("points");
    if !points.exists() {
        return Vec::new();
    }
    let mut p: Vec<PathBuf> = std::fs::read_dir(points)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    p.sort();
    p
}

/// Every column of every part of a dataset, in part order (the data, not the file metadata,
/// which holds the folder the run was told to write).
fn columns(dir: &Path) -> Vec<(String, ArrayRef)> {
    let mut out = Vec::new();
    for p in parts(dir) {
        let t = read_table(&p);
        for (f, c) in t.schema().fields().iter().zip(t.columns()) {
            out.push((f.name().clone(), c.clone()));
        }
    }
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let target = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &target);
        } else {
            std::fs::copy(&p, &target).unwrap();
        }
    }
}

fn record(dir: &Path, part: &str) -> PathBuf {
    dir.join(".drivesweep/parts").join(format!("{part}.json"))
}

#[test]
fn resume_redoes_every_damaged_part_and_gives_the_uninterrupted_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(40, 4));
    let whole = tmp.path().join("whole");
    ok(&sweep_out("run", &cfg, &whole, &["--quiet"]));
    let names: Vec<String> = parts(&whole)
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 10);
    let damaged = tmp.path().join("damaged");
    copy_dir(&whole, &damaged);
    let part = |k: usize| damaged.join("points").join(&names[k]);
    // 0: truncated to half its length
    let bytes = std::fs::read(part(0)).unwrap();
    std::fs::write(part(0), &bytes[..bytes.len() / 2]).unwrap();
    // 1: 8 bytes overwritten at 10 % of its length, the length unchanged
    let mut bytes = std::fs::read(part(1)).unwrap();
    let at = bytes.len() / 10;
    bytes[at..at + 8].copy_from_slice(&[0xA5; 8]);
    std::fs::write(part(1), &bytes).unwrap();
    // 2: bytes appended
    let mut bytes = std::fs::read(part(2)).unwrap();
    bytes.extend_from_slice(&[0u8; 100]);
    std::fs::write(part(2), &bytes).unwrap();
    // 3: deleted, an empty partial left in its place
    std::fs::remove_file(part(3)).unwrap();
    std::fs::write(damaged.join(format!("{}.partial", names[3])), b"").unwrap();
    // 4 and 5: the files swapped, their records not
    std::fs::rename(part(4), damaged.join("x")).unwrap();
    std::fs::rename(part(5), part(4)).unwrap();
    std::fs::rename(damaged.join("x"), part(5)).unwrap();
    // 6 and 7: the files and their records swapped
    for p in [part(6), record(&damaged, &names[6])] {
        std::fs::rename(&p, damaged.join("x")).unwrap();
        let other = p.to_string_lossy().replace(&names[6], &names[7]);
        std::fs::rename(&other, &p).unwrap();
        std::fs::rename(damaged.join("x"), &other).unwrap();
    }
    // 8: its record deleted; 9: its record unreadable
    std::fs::remove_file(record(&damaged, &names[8])).unwrap();
    std::fs::write(record(&damaged, &names[9]), b"{\"part\": ").unwrap();

    let o = sweep_out("run", &cfg, &damaged, &["--resume"]);
    ok(&o);
    let err = stderr(&o);
    for k in [0, 1, 2, 4, 5, 6, 7, 8, 9] {
        assert!(
            err.contains(&format!("{} is not kept", part(k).display())),
            "part {k} not named in: {err}"
        );
    }
    for why in [
        "bytes long where",
        "bytes differ from those written",
        "record is for points",
        "no completion record",
        "unreadable",
    ] {
        assert!(err.contains(why), "`{why}` missing from: {err}");
    }
    assert_eq!(columns(&damaged), columns(&whole));
    let summary = read_json(&damaged.join("summary.json"));
    assert_eq!(summary["parts_kept"], 0);
    assert_eq!(summary["parts_written"], 10);
    assert_eq!(
        summary["status_counts"],
        read_json(&whole.join("summary.json"))["status_counts"]
    );
    assert!(leftovers(&damaged).is_empty(), "{:?}", leftovers(&damaged));
    // Resuming the mended folder keeps every part: each is proven whole.
    ok(&sweep_out("run", &cfg, &damaged, &["--resume", "--quiet"]));
    assert_eq!(read_json(&damaged.join("summary.json"))["parts_kept"], 10);
}

#[test]
fn a_folder_is_the_same_sweep_whatever_path_reaches_it_and_wherever_it_moves() {
    let tmp = tempfile::tempdir().unwrap();
    write(tmp.path(), "mc.yaml", &mc(12, 4));
    let run = |out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_sweep"))
            .args(["run", "mc.yaml", "--out", out, "--resume", "--quiet"])
            .current_dir(tmp.path())
            .output()
            .unwrap();
        ok(&o);
    };
    run("x");
    let first = columns(&tmp.path().join("x"));
    let absolute = tmp.path().join("x");
    for typed in ["./x", "x/", absolute.to_str().unwrap()] {
        run(typed);
        assert_eq!(
            read_json(&tmp.path().join("x/summary.json"))["parts_kept"],
            3,
            "{typed}"
        );
    }
    std::fs::rename(tmp.path().join("x"), tmp.path().join("moved")).unwrap();
    run("moved");
    assert_eq!(
        read_json(&tmp.path().join("moved/summary.json"))["parts_kept"],
        3
    );
    assert_eq!(columns(&tmp.path().join("moved")), first);
    // More shards than parts would leave a shard with nothing to do: refused, saying so.
    let o = sweep_out(
        "run",
        &tmp.path().join("mc.yaml"),
        &tmp.path().join("moved"),
        &["--shard", "0/4"],
    );
    assert_clear_error(
        &o,
        &[
            "--shard 0/4",
            "has 3 parts",
            "at most 3 shards",
            "part_points",
        ],
    );
}

/// Spawns `sweep run` of the slow sweep into `out` and waits until its first part is complete.
fn start_slow(cfg: &Path, out: &Path) -> Child {
    let child = sweep_command(&["run", s(cfg), "--out", s(out), "--quiet", "--threads", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let first = out.join("points/part-00000-of-00018.parquet");
    let t0 = Instant::now();
    while !first.exists() && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(first.exists(), "the run wrote no part within 120 s");
    child
}

#[test]
fn a_second_run_on_a_folder_in_use_is_refused_naming_the_first() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "slow.yaml", &slow());
    let out = tmp.path().join("out");
    let mut first = start_slow(&cfg, &out);
    let second = sweep_out("run", &cfg, &out, &["--resume", "--quiet"]);
    let shard = sweep_out("run", &cfg, &out, &["--shard", "0/2", "--quiet"]);
    let done = first.try_wait().unwrap();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(
        done.is_none(),
        "the first run ended before the second started"
    );
    for o in [&second, &shard] {
        assert_clear_error(
            o,
            &[
                "is in use by",
                &format!("process {}", first.id()),
                "slow.yaml",
            ],
        );
    }
    // Once the first run has ended, the folder is free again.
    ok(&sweep_out("run", &cfg, &out, &["--resume", "--quiet"]));
    assert_eq!(
        columns(&out)
            .iter()
            .filter(|(n, _)| n == "point_id")
            .count(),
        18
    );
}

#[test]
fn sigterm_stops_at_a_chunk_removes_the_partial_and_resume_completes() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "slow.yaml", &slow());
    let out = tmp.path().join("out");
    let child = start_slow(&cfg, &out);
    let pid = child.id();
    let killed = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("interrupted; `--resume` continues"),
        "{}",
        stderr(&o)
    );
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
    assert!(!out.join("summary.json").exists());
    let complete = parts(&out).len();
    assert!(
        (1..18).contains(&complete),
        "{complete} parts at the signal"
    );
    ok(&sweep_out("run", &cfg, &out, &["--resume", "--quiet"]));
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["parts_kept"], complete as u64);
    assert_eq!(summary["points"], 120);
    // the fixed mode: every point a transient
    assert_eq!(summary["transient"], 120);
}

/// A tmpfs of `kib` KiB mounted at `dir`, when this machine lets the test mount one.
fn small_filesystem(dir: &Path, kib: u64) -> bool {
    std::fs::create_dir_all(dir).unwrap();
    Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            &format!("size={kib}k"),
            "tmpfs",
            s(dir),
        ])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn a_full_disk_names_the_file_and_the_space_needed_and_leaves_no_partial() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "mc.yaml", &mc(600, 150));
    let whole = tmp.path().join("whole");
    ok(&sweep_out("run", &cfg, &whole, &["--quiet"]));
    let part_bytes = std::fs::metadata(&parts(&whole)[0]).unwrap().len();
    let mount = tmp.path().join("small");
    // room for sweep.yaml and two parts of four, not more
    let kib = (2 * part_bytes + part_bytes / 2) / 1024 + 16;
    let out = mount.join("out");
    let o = if small_filesystem(&mount, kib) {
        let o = sweep_out("run", &cfg, &out, &["--quiet"]);
        assert_clear_error(
            &o,
            &[
                "cannot write the part",
                ".parquet.partial",
                "needs about",
                "kB free",
            ],
        );
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
        // nothing complete is lost: moved to a disk with room, the run resumes
        let moved = tmp.path().join("moved");
        copy_dir(&out, &moved);
        let _ = Command::new("umount").arg(&mount).status();
        let kept = parts(&moved).len();
        assert!((1..4).contains(&kept), "{kept} parts fitted");
        ok(&sweep_out("run", &cfg, &moved, &["--resume", "--quiet"]));
        assert_eq!(
            read_json(&moved.join("summary.json"))["parts_kept"],
            kept as u64
        );
        assert_eq!(columns(&moved), columns(&whole));
        o
    } else {
        // No mount here: a file-size limit makes every write past it fail the same way.
        std::fs::create_dir_all(&mount).unwrap();
        let script = format!(
            "trap '' XFSZ; ulimit -f {}; exec \"$0\" run \"$1\" --out \"$2\" --quiet",
            part_bytes / 2048
        );
        let o = Command::new("bash")
            .args(["-c", &script, env!("CARGO_BIN_EXE_sweep"), s(&cfg), s(&out)])
            .output()
            .unwrap();
        assert_clear_error(
            &o,
            &["cannot write the part", ".parquet.partial", "needs about"],
        );
        assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
        o
    };
    eprintln!("{}", stderr(&o));
}
