//! What a result folder holds ([`ResultKind`]), the files derived from its results, and the
//! labels of its columns.

use std::path::Path;

use anyhow::{anyhow, bail};

use super::read::part_files;

/// What a result folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResultKind {
    /// `sweep simulate --out`: `timeseries.parquet` and `measures.json`.
    Simulation,
    /// `sweep run`: `sweep.yaml` and `part-*.parquet`.
    Sweep,
    /// `sweep optimize`: `generations.parquet` and `best.json`.
    Optimization,
}

/// Detects what `dir` holds; an error naming the three layouts otherwise.
pub fn detect(dir: &Path) -> anyhow::Result<ResultKind> {
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let has = |n: &str| dir.join(n).is_file();
    if has("timeseries.parquet") && has("measures.json") {
        return Ok(ResultKind::Simulation);
    }
    if has("generations.parquet") && has("best.json") {
        return Ok(ResultKind::Optimization);
    }
    if has("sweep.yaml") && !part_files(dir)?.is_empty() {
        return Ok(ResultKind::Sweep);
    }
    bail!(
        "{} is not a result folder: expected a `sweep simulate --out` folder (timeseries.parquet \
         + measures.json), a sweep dataset (sweep.yaml + part-*.parquet) or an optimisation \
         (generations.parquet + best.json)",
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
pub fn remove_derived_outputs(dir: &Path) -> anyhow::Result<()> {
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
