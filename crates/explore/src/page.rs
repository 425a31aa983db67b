//! `DIR/explore.html`: one self-contained page over a sweep dataset: parallel coordinates of
//! the design variables and the measures (each axis labelled with its unit), brushes on any
//! axis (combined with AND), a linked scatter plot of any two columns, the selected rows in a
//! sortable table, filters by status, and the report's best designs highlighted.
//!
//! The rows travel in the page as JSON holding, per column, the base64 of its little-endian
//! `f64` values (exact: a brush in the page compares the very numbers of the dataset), and the
//! status as one byte per row. Above [`MAX_ROWS`] rows the page holds an evenly spaced
//! subsample of [`MAX_ROWS`] rows in dataset order (plus the best designs) and says so.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::bail;
use base64::Engine as _;
use serde_json::{json, Value};

use drivesweep_sweep::{detect, label, measure_unit, write_atomically, ResultKind};
use drivesweep_sweep::{f64_col, for_each_dataset_batch, get, read_sweep_yaml, str_col};
use drivesweep_sweep::{sweep_variables, u64_col};

use crate::best::best_point_ids;

/// Most rows the page embeds (about 15 MB of page at 18 columns); a larger dataset is
/// subsampled evenly to this many, the best designs added.
pub const MAX_ROWS: usize = 100_000;

/// Most rows the page's table shows at once (its count says how many are selected).
pub const TABLE_CAP: usize = 200;

/// The page's script, the crate's own (`assets/explore.js`).
const SCRIPT: &str = include_str!("../assets/explore.js");

/// What [`explore`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Explored {
    /// The page, `DIR/explore.html`.
    pub path: PathBuf,
    /// Rows of the dataset.
    pub rows: u64,
    /// Rows in the page (`rows` unless the dataset has more than the limit).
    pub embedded: u64,
    /// The columns on the page's axes, in order: the sweep's variables then the measures.
    pub columns: Vec<String>,
}

/// One column of the page: name, unit (from the dataset's Arrow field metadata, else its
/// `sweep.yaml` or the measure's unit), whether a variable or a measure, and its values.
struct Column {
    name: String,
    unit: String,
    kind: &'static str,
    values: Vec<f64>,
}

/// The unit of column `name` recorded in a batch's schema (field metadata `unit`).
fn schema_unit(b: &arrow::array::RecordBatch, name: &str) -> Option<String> {
    let schema = b.schema();
    let field = schema.field_with_name(name).ok()?;
    field.metadata().get("unit").cloned()
}

/// Writes `DIR/explore.html` for the sweep dataset in `dir` (the best designs by `measure`,
/// default `reducer_torsion_deg`, as `sweep report` ranks them), at most [`MAX_ROWS`] rows.
pub fn explore(dir: &Path, measure: Option<&str>) -> anyhow::Result<Explored> {
    explore_rows(dir, measure, MAX_ROWS)
}

/// [`explore`] with the row limit `max_rows` (at least 1).
pub fn explore_rows(
    dir: &Path,
    measure: Option<&str>,
    max_rows: usize,
) -> anyhow::Result<Explored> {
    let kind = detect(dir)?;
    if kind != ResultKind::Sweep {
        bail!(
            "{} is not a sweep dataset (it holds {}): the explore page reads the rows of \
             `sweep run` (sweep.yaml + points/part-*.parquet)",
            dir.display(),
            match kind {
                ResultKind::Simulation => "one simulation, `sweep simulate --out`",
                _ => "an optimisation, `sweep optimize`",
            }
        );
    }
    let measure = measure.unwrap_or("reducer_torsion_deg");
    let best = best_point_ids(dir, measure)?;
    let best_set: BTreeSet<u64> = best.iter().copied().collect();
    let cfg = read_sweep_yaml(dir)?;
    let mut columns: Vec<Column> = sweep_variables(&cfg)?
        .into_iter()
        .map(|v| Column {
            name: v.name,
            unit: v.unit,
            kind: "variable",
            values: Vec::new(),
        })
        .collect();
    columns.extend(drivesweep_model::MEASURE_NAMES.iter().map(|m| Column {
        name: m.to_string(),
        unit: measure_unit(m).to_string(),
        kind: "measure",
        values: Vec::new(),
    }));
    let mut total = 0u64;
    for_each_dataset_batch(dir, "sweep explore (counting)", |b| {
        total += b.num_rows() as u64;
        Ok(())
    })?;
    let limit = max_rows.max(1) as u64;
    let mut ids: Vec<f64> = Vec::new();
    let mut status: Vec<u8> = Vec::new();
    let mut levels: BTreeMap<String, u8> = BTreeMap::new();
    let mut level_list: Vec<String> = Vec::new();
    let mut row = 0u64;
    let mut units_seen = false;
    for_each_dataset_batch(dir, "sweep explore", |b| {
        if !units_seen {
            for c in &mut columns {
                if let Some(u) = schema_unit(b, &c.name) {
                    c.unit = u;
                }
            }
            units_seen = true;
        }
        let pid = u64_col(b, "point_id")?;
        let st = str_col(b, "status")?;
        let vals = columns
            .iter()
            .map(|c| f64_col(b, &c.name))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            // evenly spaced: row k is kept when floor((k+1)·L/N) steps past floor(k·L/N)
            let keep = total <= limit
                || (row + 1) * limit / total > row * limit / total
                || best_set.contains(&pid.value(r));
            row += 1;
            if !keep {
                continue;
            }
            ids.push(pid.value(r) as f64);
            let s = st.value(r);
            let code = match levels.get(s) {
                Some(c) => *c,
                None => {
                    let c = u8::try_from(level_list.len())
                        .map_err(|_| anyhow::anyhow!("more than 256 status values"))?;
                    levels.insert(s.to_string(), c);
                    level_list.push(s.to_string());
                    c
                }
            };
            status.push(code);
            for (c, v) in columns.iter_mut().zip(&vals) {
                c.values.push(get(v, r));
            }
        }
        Ok(())
    })?;
    let embedded = ids.len() as u64;
    let html = page(
        dir,
        &columns,
        &ids,
        &status,
        &level_list,
        &best,
        total,
        limit,
        measure,
    );
    let out = dir.join("explore.html");
    write_atomically(&out, html.as_bytes())?;
    Ok(Explored {
        path: out,
        rows: total,
        embedded,
        columns: columns.into_iter().map(|c| c.name).collect(),
    })
}

/// Base64 of `f64` values, little-endian.
fn b64_f64(v: &[f64]) -> String {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Escapes text for HTML.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The page's HTML: the controls, the data (JSON) and the script.
fn page(
    dir: &Path,
    columns: &[Column],
    ids: &[f64],
    status: &[u8],
    levels: &[String],
    best: &[u64],
    total: u64,
    limit: u64,
    measure: &str,
) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    let data = json!({
        "rows": ids.len(),
        "total_rows": total,
        "point_id": b64_f64(ids),
        "status": base64::engine::general_purpose::STANDARD.encode(status),
        "status_levels": levels,
        "best": best,
        "best_measure": measure,
        "table_cap": TABLE_CAP,
        "columns": columns.iter().map(|c| json!({
            "name": c.name,
            "unit": c.unit,
            "label": label(&c.name, &c.unit),
            "kind": c.kind,
            "values": b64_f64(&c.values),
        })).collect::<Vec<Value>>(),
    });
    // JSON inside <script>: no `</` may close the element early
    let data = data.to_string().replace("</", "<\\/");
    let sampled = if (ids.len() as u64) < total {
        format!(
            " <strong>The page holds an evenly spaced subsample: {} of the dataset's {total} \
             rows</strong> ({limit} rows evenly spaced in dataset order, <code>--max-rows</code>, \
             and the best designs); every count and selection below is of these rows. Load the \
             whole dataset in Python or DuckDB for the rest.",
            ids.len()
        )
    } else {
        String::new()
    };
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>drivesweep explore: {title}</title>\n<style>\
         body{{font-family:sans-serif;margin:12px}}canvas{{border:1px solid #ccc;display:block;margin:6px 0}}\
         #pc{{cursor:crosshair}}table{{border-collapse:collapse;font-size:12px}}\
         td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}th{{cursor:pointer;background:#f4f4f4}}\
         tr.best{{background:#fde0e0}}#status label{{margin-right:12px}}</style>\n</head>\n<body>\n\
         <h1>drivesweep explore: {title}</h1>\n<p>Folder: <code>{folder}</code>; drivesweep {version}. \
         {rows} rows, {ncols} columns (the sweep's variables, then the measures).{sampled} \
         Drag along an axis to brush it (brushes combine with AND); click an axis to clear its \
         brush. <span style=\"color:#d62728\">Red</span>: the {nbest} best designs by \
         <code>{measure}</code>, as in <a href=\"report.html\">report.html</a>. Blue: the \
         selected rows.</p>\n<div id=\"status\">Status: </div>\n\
         <canvas id=\"pc\" width=\"{pcw}\" height=\"440\"></canvas>\n\
         <div>Scatter plot: x <select id=\"sx\"></select> y <select id=\"sy\"></select> \
         <button id=\"clear\">clear every brush</button></div>\n\
         <canvas id=\"sc\" width=\"700\" height=\"480\"></canvas>\n<p id=\"count\"></p>\n\
         <table id=\"rows\"></table>\n<script type=\"application/json\" id=\"data\">{data}</script>\n\
         <script>{SCRIPT}</script>\n</body>\n</html>\n",
        title = escape(&name),
        folder = escape(&dir.display().to_string()),
        version = env!("CARGO_PKG_VERSION"),
        rows = ids.len(),
        ncols = columns.len(),
        nbest = best.len(),
        measure = escape(measure),
        pcw = (90 * columns.len()).max(900),
    );
    html
}
