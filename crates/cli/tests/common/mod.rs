//! Helpers shared by the `sweep` integration tests (`cli`, `optimize_cli`, `plot_cli`,
//! `run_cli`): running the binary, checking how a run ended, writing input files, and reading
//! back the JSON and Parquet files a run writes.
//!
//! Each test file says `mod common;` and uses what it needs; not every file uses every
//! helper, hence the `dead_code` allowance.

#![allow(dead_code)]

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow::array::{Array, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::Field;
use arrow::record_batch::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// The `sweep` binary under test, with `args`, not yet started (for tests that spawn and
/// kill it).
pub fn sweep_command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sweep"));
    c.args(args);
    c
}

/// Runs `sweep args…` to completion and returns its exit status and captured output.
pub fn sweep(args: &[&str]) -> Output {
    sweep_command(args).output().expect("run sweep")
}

/// Runs `sweep cmd input --out out extra…`, the shape of every `run`, `optimize` and
/// `simulate --out` call.
pub fn sweep_out(cmd: &str, input: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![cmd, s(input), "--out", s(out)];
    args.extend(extra);
    sweep(&args)
}

/// A path as the `&str` argument `sweep` takes (the test's temporary paths are UTF-8).
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The run's standard error, lossily decoded.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the run succeeded (the exit code and stderr in the message if not) and returns
/// its standard output.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "sweep failed, exit {:?}: {}",
        o.status.code(),
        stderr(o)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A failed run: exit code 2, a message on stderr containing every `needle`, and no panic.
pub fn assert_clear_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "expected exit code 2, stderr: {err}"
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

/// A six-point full factorial (flywheel inertia × backlash) on the periodic steady state: the
/// small sweep most CLI tests run.
pub const SMALL: &str = "name: small
seed: 7
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5}
design:
  full_factorial:
    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}
    backlash_mm: {values: [0.1, 0.2]}
";

/// Writes `text` to `dir/name` and returns that path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A whole JSON file (`measures.json`, `summary.json`, `best.json`, …).
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_reader(File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap()
}

/// The Parquet files in `dir/points`, sorted by name (a dataset's parts in dataset order).
pub fn parquet_parts(dir: &Path) -> Vec<PathBuf> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(dir.join("points"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    parts.sort();
    parts
}

/// Every row group of a Parquet file, concatenated into one batch.
pub fn read_table(path: &Path) -> RecordBatch {
    let f = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let builder = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let schema = builder.schema().clone();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(|b| b.unwrap()).collect();
    arrow::compute::concat_batches(&schema, &batches).unwrap()
}

/// The column `name` of `t` as an array of type `A`; panics if it is missing or of another
/// type.
pub fn column<'a, A: Array + 'static>(t: &'a RecordBatch, name: &str) -> &'a A {
    t.column_by_name(name)
        .unwrap_or_else(|| panic!("column {name}"))
        .as_any()
        .downcast_ref::<A>()
        .unwrap_or_else(|| panic!("column {name} is not a {}", std::any::type_name::<A>()))
}

/// The float64 column `name` of `t`.
pub fn f64_column<'a>(t: &'a RecordBatch, name: &str) -> &'a Float64Array {
    column(t, name)
}

/// The uint64 column `name` of `t`.
pub fn u64_column<'a>(t: &'a RecordBatch, name: &str) -> &'a UInt64Array {
    column(t, name)
}

/// The string column `name` of `t`.
pub fn str_column<'a>(t: &'a RecordBatch, name: &str) -> &'a StringArray {
    column(t, name)
}

/// The `unit` metadata of a field, if it has one.
pub fn unit(f: &Field) -> Option<&str> {
    f.metadata().get("unit").map(String::as_str)
}

/// The `unit` metadata of the column `name` of `t`, if it has one; panics if there is no
/// such column.
pub fn unit_of<'a>(t: &'a RecordBatch, name: &str) -> Option<&'a str> {
    unit(
        t.schema_ref()
            .field_with_name(name)
            .unwrap_or_else(|e| panic!("column {name}: {e}")),
    )
}

/// A Monte Carlo sweep `name` (seed `seed`) of `samples` quick points, on the periodic steady
/// state, in parts of `part_points`.
pub fn quick_monte_carlo(name: &str, seed: u64, samples: u64, part_points: u64) -> String {
    format!(
        "name: {name}
seed: {seed}
simulation: {{dt_s: 1.0e-5}}
output: {{part_points: {part_points}}}
design:
  monte_carlo:
    samples: {samples}
    variables:
      flywheel_inertia_kgm2: {{uniform: {{min: 0.1, max: 0.3}}}}
      speed_rpm: {{uniform: {{min: 1500, max: 3000}}}}
"
    )
}

/// The names of the files left under a temporary name (`*.partial`, `*.tmp*`) anywhere below
/// `dir` (none when it does not exist).
pub fn leftovers(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let n = p.file_name().unwrap().to_string_lossy().into_owned();
                if n.ends_with(".partial") || n.contains(".tmp") {
                    out.push(n);
                }
            }
        }
    }
    out
}
