//! What a result folder holds ([`ResultKind`]), where its rows live ([`POINTS_DIR`]), the
//! files derived from its results, and the labels of its columns.
//!
//! # The dataset folder
//!
//! The rows of a result folder `DIR` are Parquet files alone in a folder of their own,
//! `DIR/points/` (a sweep's `part-NNNNN-of-MMMMM.parquet`, an optimisation's
//! `generations.parquet`), with at most an empty `_SUCCESS` beside them once every part of a
//! sweep is there. Everything else (`sweep.yaml`, `summary.json`, `best.json`, Sobol indices,
//! figures, the report) lies one level up, in `DIR`. So every reader takes the folder as one
//! table: `pandas.read_parquet("DIR/points")`, `polars.read_parquet("DIR/points")`,
//! `pyarrow.dataset.dataset("DIR/points")`, DuckDB's `read_parquet('DIR/points/*.parquet')`.
//! A file is written in `DIR` under a temporary name and renamed into `DIR/points` when
//! complete ([`staging_path`]), so the points folder only ever holds whole files.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};

/// The folder of a result folder that holds its rows, and nothing else.
pub(crate) const POINTS_DIR: &str = "points";

/// The empty file written into `DIR/points` when every part of a sweep is there.
pub(crate) const SUCCESS_FILE: &str = "_SUCCESS";

/// Where the table of an optimisation's evaluated designs lies, inside [`POINTS_DIR`].
pub const GENERATIONS_FILE: &str = "generations.parquet";

/// `DIR/points`: the folder of `dir`'s rows.
pub fn points_dir(dir: &Path) -> PathBuf {
    dir.join(POINTS_DIR)
}

/// Where a file of `DIR/points` named `name` is written until complete: `DIR/<name>.partial`,
/// outside the points folder, on the same filesystem (so the rename into it is atomic).
pub(crate) fn staging_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.partial"))
}

/// The complete part files of the sweep dataset in `dir` (`dir/points/part-*.parquet`), sorted
/// by name; none when `dir/points` does not exist. An error for a folder of the flat layout,
/// saying how to convert it.
pub(crate) fn part_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    refuse_flat_layout(dir)?;
    let points = points_dir(dir);
    if !points.is_dir() {
        if !dir.is_dir() {
            anyhow::bail!("{} is not a folder", dir.display());
        }
        return Ok(Vec::new());
    }
    let mut parts: Vec<PathBuf> = std::fs::read_dir(&points)
        .with_context(|| format!("cannot read {}", points.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        })
        .collect();
    parts.sort();
    Ok(parts)
}

/// An error when `dir` was written by the flat layout of drivesweep 0.1 (part files or
/// `generations.parquet` beside `sweep.yaml`, no `points/` folder), saying how to convert it.
pub fn refuse_flat_layout(dir: &Path) -> anyhow::Result<()> {
    if points_dir(dir).is_dir() {
        return Ok(());
    }
    let flat_parts = std::fs::read_dir(dir)
        .map(|entries| {
            entries.flatten().any(|e| {
                e.file_name()
                    .to_str()
                    .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
            })
        })
        .unwrap_or(false);
    let d = dir.display();
    if flat_parts {
        bail!(
            "{d} holds its part files beside sweep.yaml, the flat layout of drivesweep 0.1; \
             this version reads the parts from {d}/points/. Convert the folder with \
             `mkdir {d}/points && mv {d}/part-*.parquet {d}/points/` (then `sweep plot`, \
             `sweep sensitivity` and `sweep report` write their outputs again)"
        );
    }
    if dir.join(GENERATIONS_FILE).is_file() {
        bail!(
            "{d} holds generations.parquet beside best.json, the flat layout of drivesweep \
             0.1; this version reads it from {d}/points/. Convert the folder with \
             `mkdir {d}/points && mv {d}/generations.parquet {d}/points/`"
        );
    }
    Ok(())
}

/// What a result folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultKind {
    /// `sweep simulate --out`: `timeseries.parquet` and `measures.json`.
    Simulation,
    /// `sweep run`: `sweep.yaml` and `points/part-*.parquet`.
    Sweep,
    /// `sweep optimize`: `best.json` and `points/generations.parquet`.
    Optimization,
}

/// Detects what `dir` holds; an error naming the three layouts otherwise, or saying how to
/// convert a folder of the flat layout ([`refuse_flat_layout`]).
pub fn detect(dir: &Path) -> anyhow::Result<ResultKind> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let has = |n: &str| dir.join(n).is_file();
    if has("timeseries.parquet") && has("measures.json") {
        return Ok(ResultKind::Simulation);
    }
    refuse_flat_layout(dir)?;
    if has("best.json") && points_dir(dir).join(GENERATIONS_FILE).is_file() {
        return Ok(ResultKind::Optimization);
    }
    if has("sweep.yaml") && !part_files(dir)?.is_empty() {
        return Ok(ResultKind::Sweep);
    }
    bail!(
        "{} is not a result folder: expected a `sweep simulate --out` folder (timeseries.parquet \
         + measures.json), a sweep dataset (sweep.yaml + points/part-*.parquet) or an \
         optimisation (best.json + points/generations.parquet)",
        dir.display()
    )
}

/// Axis label `name [unit]` (or just the name for a dimensionless quantity).
pub fn label(name: &str, unit: &str) -> String {
    if unit.is_empty() || unit == "-" {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// Unit of a measure, `-` if unknown.
pub fn measure_unit(name: &str) -> &'static str {
    drivesweep_model::MEASURE_NAMES
        .iter()
        .position(|m| *m == name)
        .map(|k| drivesweep_model::MEASURE_UNITS[k])
        .unwrap_or("-")
}

/// Removes what `sweep plot`, `sweep sensitivity` and `sweep report` derived from the results
/// in `dir` (`figures/*.png|svg`, `sensitivity.{parquet,png,svg}`, `report.html`), so that a run
/// that replaces or extends those results leaves nothing describing the old ones. A file that
/// is already gone is fine; `figures/` goes too when that leaves it empty.
pub(crate) fn remove_derived_outputs(dir: &Path) -> anyhow::Result<()> {
    let remove = |p: &Path| match std::fs::remove_file(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(anyhow!("cannot remove stale {}: {e}", p.display()))
        }
        _ => Ok(()),
    };
    for name in [
        "report.html",
        "sensitivity.parquet",
        "sensitivity.png",
        "sensitivity.svg",
    ] {
        remove(&dir.join(name))?;
    }
    let figures = dir.join("figures");
    if let Ok(entries) = std::fs::read_dir(&figures) {
        for e in entries.flatten() {
            let p = e.path();
            if matches!(p.extension().and_then(|x| x.to_str()), Some("png" | "svg")) {
                remove(&p)?;
            }
        }
        // left in place when it holds anything else
        let _ = std::fs::remove_dir(&figures);
    }
    Ok(())
}
