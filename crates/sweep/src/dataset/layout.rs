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
//!
//! Those readers take every file of `DIR/points` as rows of the dataset, so the folder holds
//! nothing but the parts of the sweep its `sweep.yaml` describes
//! ([`PartLayout::part_name`] for k in 0..parts, and `_SUCCESS`; a hidden file that is no
//! Parquet file, such as a file browser's `.DS_Store`, is let be). A run moves anything else it
//! finds there aside into `DIR/.drivesweep/stray/`, naming each file in a warning
//! ([`stray_dir`]); the engine's own readers ([`part_files`]) refuse such a folder, naming
//! the files.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};
use serde_json::Value;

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

/// The folder, inside a dataset folder, of the engine's own bookkeeping (completion records,
/// locks, files moved aside). Readers of the dataset skip it: its name begins with a dot.
pub const STATE_DIR: &str = ".drivesweep";

/// `DIR/.drivesweep/stray`: where a run moves the files it finds in `DIR/points` that are not
/// parts of its sweep (so that no reader takes them for rows of the dataset).
pub(crate) fn stray_dir(dir: &Path) -> PathBuf {
    dir.join(STATE_DIR).join("stray")
}

/// How a sweep's points are cut into part files, as its resolved configuration records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PartLayout {
    /// Points of the whole design.
    pub points: u64,
    /// Points per part (the last part may hold fewer).
    pub part_points: u64,
    /// Part files of the whole design.
    pub parts: u64,
}

impl PartLayout {
    /// The layout of the resolved configuration `resolved` (a `sweep.yaml`): `points`,
    /// `output.part_points` and `output.parts` (the part count from the other two when a
    /// configuration does not record it); `None` when it records no layout.
    pub(crate) fn of(resolved: &Value) -> Option<Self> {
        let points = resolved.get("points")?.as_u64()?;
        let output = resolved.get("output")?;
        let part_points = output.get("part_points")?.as_u64().filter(|&n| n > 0)?;
        let parts = output
            .get("parts")
            .and_then(Value::as_u64)
            .unwrap_or_else(|| points.div_ceil(part_points));
        Some(Self {
            points,
            part_points,
            parts,
        })
    }

    /// File name of part `k`: `part-00000-of-00012.parquet`, the numbers of at least five
    /// digits (the name `Plan::part_name` gives).
    pub(crate) fn part_name(&self, k: u64) -> String {
        part_file_name(k, self.parts)
    }

    /// Points `[start, end)` of part `k`.
    pub(crate) fn part_range(&self, k: u64) -> [u64; 2] {
        let start = k.saturating_mul(self.part_points).min(self.points);
        [
            start,
            start.saturating_add(self.part_points).min(self.points),
        ]
    }

    /// The part `k` whose file is named `name`, if `name` is one of this layout's parts.
    pub(crate) fn part_of(&self, name: &str) -> Option<u64> {
        let rest = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
        let (k, _) = rest.split_once("-of-")?;
        let k: u64 = k.parse().ok()?;
        (k < self.parts && part_file_name(k, self.parts) == name).then_some(k)
    }
}

/// File name of part `k` of a sweep of `parts` parts: `part-00000-of-00012.parquet`, both
/// numbers of at least five digits, of as many as `parts` has.
pub(crate) fn part_file_name(k: u64, parts: u64) -> String {
    let width = 5.max(parts.to_string().len());
    format!("part-{k:0width$}-of-{parts:0width$}.parquet")
}

/// Whether `name`, in `DIR/points`, is the `_SUCCESS` file a run writes there (or the
/// temporary name it is written under).
pub(crate) fn is_success_file(name: &str) -> bool {
    name == SUCCESS_FILE
        || name
            .strip_prefix(SUCCESS_FILE)
            .and_then(|r| r.strip_prefix(".tmp"))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

/// Whether `name` is a hidden file that no reader takes for rows and a file browser may put
/// in any folder (`.DS_Store`): its name begins with a dot and does not end in `.parquet`.
fn is_hidden_non_parquet(name: &str) -> bool {
    name.starts_with('.') && !name.ends_with(".parquet")
}

/// The entries of `points` (a dataset's `points/` folder) that no run of a sweep of part
/// layout `layout` writes there: anything but its parts and `_SUCCESS` (files of other names,
/// parts of another part count, copies, folders; not a hidden file that is no Parquet file,
/// such as `.DS_Store`, which every reader skips), sorted; none when `points` does not exist.
pub(crate) fn foreign_entries(points: &Path, layout: &PartLayout) -> anyhow::Result<Vec<PathBuf>> {
    let listing = match std::fs::read_dir(points) {
        Ok(l) => l,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot list {}", points.display())),
    };
    let mut out = Vec::new();
    for e in listing {
        let e = e.with_context(|| format!("cannot list {}", points.display()))?;
        let name = e.file_name();
        let file = e.file_type().is_ok_and(|t| !t.is_dir());
        let own = file
            && name.to_str().is_some_and(|n| {
                is_success_file(n) || layout.part_of(n).is_some() || is_hidden_non_parquet(n)
            });
        if !own {
            out.push(e.path());
        }
    }
    out.sort();
    Ok(out)
}

/// The names of `paths` for a message: the first `max` of them, then how many more.
pub(crate) fn some_names(paths: &[PathBuf], max: usize) -> String {
    let mut names: Vec<String> = paths
        .iter()
        .take(max)
        .map(|p| {
            let n = p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            format!("`{n}`")
        })
        .collect();
    if paths.len() > max {
        names.push(format!("and {} more", paths.len() - max));
    }
    names.join(", ")
}

/// Reads the resolved configuration `DIR/sweep.yaml` of a dataset (as JSON values).
pub(crate) fn sweep_yaml(dir: &Path) -> anyhow::Result<Value> {
    let path = dir.join("sweep.yaml");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_norway::from_str(&text).with_context(|| format!("{} is not YAML", path.display()))
}

/// The part layout of the dataset in `dir`, from its `sweep.yaml`; `None` when it has none,
/// or one that records no layout.
pub(crate) fn dataset_layout(dir: &Path) -> anyhow::Result<Option<PartLayout>> {
    if !dir.join("sweep.yaml").is_file() {
        return Ok(None);
    }
    Ok(PartLayout::of(&sweep_yaml(dir)?))
}

/// The complete part files of the sweep dataset in `dir` (`dir/points/part-*.parquet`), in
/// part order; none when `dir/points` does not exist. An error for a folder of the flat
/// layout, saying how to convert it, and for a `points/` folder that holds anything but the
/// parts of the sweep its `sweep.yaml` describes (every reader would take those files for rows
/// of the dataset), naming them.
pub(crate) fn part_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    refuse_flat_layout(dir)?;
    let points = points_dir(dir);
    if !points.is_dir() {
        if !dir.is_dir() {
            anyhow::bail!("{} is not a folder", dir.display());
        }
        return Ok(Vec::new());
    }
    let layout = dataset_layout(dir)?;
    if let Some(layout) = &layout {
        let foreign = foreign_entries(&points, layout)?;
        if !foreign.is_empty() {
            bail!(
                "{} holds {} not of this dataset, whose sweep.yaml has {} part{} ({}, …): {}; \
                 pandas, polars, pyarrow and DuckDB read every file there as rows of the \
                 dataset. Move {} out of {} (`sweep run --resume` moves {} into {})",
                points.display(),
                if foreign.len() == 1 {
                    "a file"
                } else {
                    "files"
                },
                layout.parts,
                if layout.parts == 1 { "" } else { "s" },
                layout.part_name(0),
                some_names(&foreign, 10),
                if foreign.len() == 1 { "it" } else { "them" },
                points.display(),
                if foreign.len() == 1 { "it" } else { "them" },
                stray_dir(dir).display(),
            );
        }
    }
    let mut parts: Vec<PathBuf> = std::fs::read_dir(&points)
        .with_context(|| format!("cannot read {}", points.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet") && !p.is_dir())
        })
        .collect();
    parts.sort();
    Ok(parts)
}

/// Whether `dir` holds an entry whose name `named` accepts (false when it cannot be read).
pub(crate) fn holds_file_named(dir: &Path, named: impl Fn(&str) -> bool) -> bool {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_str().is_some_and(&named))
        })
        .unwrap_or(false)
}

/// An error when `dir` was written by the flat layout of drivesweep 0.1 (part files or
/// `generations.parquet` beside `sweep.yaml`, no `points/` folder), saying how to convert it.
pub fn refuse_flat_layout(dir: &Path) -> anyhow::Result<()> {
    if points_dir(dir).is_dir() {
        return Ok(());
    }
    let flat_parts = holds_file_named(dir, |n| n.starts_with("part-") && n.ends_with(".parquet"));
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

/// Removes what `sweep plot`, `sweep sensitivity`, `sweep report` and `sweep explore` derived
/// from the results in `dir` (`figures/*.png|svg`, `sensitivity.{parquet,png,svg}`,
/// `report.html`, `explore.html`), so that a run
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
        "explore.html",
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
