//! One self-contained HTML page, `DIR/report.html`, of any result folder
//! ([`ResultKind`]): what was run (the resolved configuration), the summary, the
//! figures of [`crate::plot::plot`] embedded as base64 PNG (no external reference), and the
//! best designs (the 10 best points by a measure for sweeps, `best.json` for optimisations).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use base64::Engine as _;
use serde_json::Value;

use drivesweep_sweep::analysis::main_effects::{check_measure, sweep_variables};
use drivesweep_sweep::dataset::layout::{detect, label, measure_unit, ResultKind};
use drivesweep_sweep::dataset::read::{
    f64_col, for_each_dataset_batch, get, read_json, read_sweep_yaml, str_col, u64_col,
};
use drivesweep_sweep::dataset::write::write_atomically;

use crate::plot;

/// Rows of the best-designs table of a sweep.
pub const TOP: usize = 10;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A `<pre>` block of a file's text, or nothing when it is absent.
fn pre_file(html: &mut String, title: &str, path: &Path) {
    if let Ok(text) = std::fs::read_to_string(path) {
        let _ = write!(
            html,
            "<h2>{}</h2>\n<pre>{}</pre>\n",
            escape(title),
            escape(&text)
        );
    }
}

/// An HTML table of `header` and `rows` (cells already escaped).
fn table(html: &mut String, header: &[String], rows: &[Vec<String>]) {
    html.push_str("<table>\n<tr>");
    for h in header {
        let _ = write!(html, "<th>{}</th>", escape(h));
    }
    html.push_str("</tr>\n");
    for r in rows {
        html.push_str("<tr>");
        for c in r {
            let _ = write!(html, "<td>{c}</td>");
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n");
}

/// A number for a table cell.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        "–".into()
    }
}

/// A sweep's best-designs table and its row counts.
struct TopPoints {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    /// Rows read.
    read: u64,
    /// Rows with status `not_settled` (left out of the table).
    not_settled: u64,
}

/// The `TOP` ok points with the smallest value of measure `mi` (streamed, never all held);
/// rows of any other status (`not_settled`, `diverged`, `invalid`) are left out.
fn top_points(dir: &Path, mi: usize) -> anyhow::Result<TopPoints> {
    let cfg = read_sweep_yaml(dir)?;
    let vars = sweep_variables(&cfg)?;
    let names = drivesweep_model::MEASURE_NAMES;
    // (value, point_id, variables, measures), kept sorted, at most TOP
    let mut best: Vec<(f64, u64, Vec<f64>, Vec<f64>)> = Vec::new();
    let (mut read, mut not_settled) = (0u64, 0u64);
    for_each_dataset_batch(dir, "sweep report", |b| {
        let ids = u64_col(b, "point_id")?;
        let status = str_col(b, "status")?;
        let vcols = vars
            .iter()
            .map(|v| f64_col(b, &v.name))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let mcols = names
            .iter()
            .map(|m| f64_col(b, m))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            read += 1;
            match status.value(r) {
                "ok" => {}
                "not_settled" => {
                    not_settled += 1;
                    continue;
                }
                _ => continue,
            }
            let v = get(mcols[mi], r);
            if !v.is_finite() {
                continue;
            }
            if best.len() == TOP && v >= best[TOP - 1].0 {
                continue;
            }
            let row = (
                v,
                ids.value(r),
                vcols.iter().map(|c| get(c, r)).collect(),
                mcols.iter().map(|c| get(c, r)).collect(),
            );
            let at = best.partition_point(|b| (b.0, b.1) < (v, row.1));
            best.insert(at, row);
            best.truncate(TOP);
        }
        Ok(())
    })?;
    let mut header = vec!["point_id".to_string()];
    header.extend(vars.iter().map(|v| label(&v.name, &v.unit)));
    header.extend(names.iter().map(|m| label(m, measure_unit(m))));
    let rows = best
        .iter()
        .map(|(_, id, x, m)| {
            let mut r = vec![id.to_string()];
            r.extend(x.iter().map(|v| num(*v)));
            r.extend(m.iter().map(|v| num(*v)));
            r
        })
        .collect();
    Ok(TopPoints {
        header,
        rows,
        read,
        not_settled,
    })
}

/// Baseline and best design of an optimisation, from `best.json`.
fn best_designs(html: &mut String, best: &Value) {
    let b = &best["best"];
    let base = &best["baseline"];
    html.push_str("<h2>Best design against the baseline</h2>\n");
    let mut rows = Vec::new();
    if let Some(vars) = b["variables"].as_object() {
        for (k, v) in vars {
            rows.push(vec![
                escape(k),
                num(base["variables"][k].as_f64().unwrap_or(f64::NAN)),
                num(v.as_f64().unwrap_or(f64::NAN)),
                String::new(),
            ]);
        }
    }
    rows.push(vec![
        "fitness".into(),
        num(base["fitness"].as_f64().unwrap_or(f64::NAN)),
        num(b["fitness"].as_f64().unwrap_or(f64::NAN)),
        num(best["reduction_percent"]["fitness"]
            .as_f64()
            .unwrap_or(f64::NAN)),
    ]);
    if let Some(obj) = b["objectives"].as_object() {
        for (k, v) in obj {
            rows.push(vec![
                format!("J {}", escape(k)),
                num(base["objectives"][k].as_f64().unwrap_or(f64::NAN)),
                num(v.as_f64().unwrap_or(f64::NAN)),
                num(best["reduction_percent"][k].as_f64().unwrap_or(f64::NAN)),
            ]);
        }
    }
    table(
        html,
        &[
            "quantity".into(),
            "baseline".into(),
            "best".into(),
            "reduction [%]".into(),
        ],
        &rows,
    );
}

/// Writes `DIR/report.html` (figures regenerated into `DIR/figures/`); returns its path.
pub fn report(dir: &Path, measure: Option<&str>) -> anyhow::Result<PathBuf> {
    let kind = detect(dir)?;
    let measure = measure.unwrap_or("reducer_torsion_deg");
    let mi = check_measure(measure)?;
    let figures = plot::plot(dir, Some(measure))?;
    let title = format!(
        "drivesweep report: {}",
        dir.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string())
    );
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1200px;margin:auto}}\
         pre{{background:#f4f4f4;padding:8px;overflow:auto;max-height:400px}}\
         table{{border-collapse:collapse;font-size:12px}}td,th{{border:1px solid #ccc;padding:2px 6px}}\
         img{{max-width:100%}}</style>\n</head>\n<body>\n<h1>{}</h1>\n<p>Folder: <code>{}</code>; \
         drivesweep {}.</p>\n",
        escape(&title),
        escape(&title),
        escape(&dir.display().to_string()),
        env!("CARGO_PKG_VERSION")
    );
    match kind {
        ResultKind::Simulation => {
            html.push_str("<p>One simulation (<code>sweep simulate --out</code>).</p>\n");
            pre_file(
                &mut html,
                "Measures (measures.json)",
                &dir.join("measures.json"),
            );
        }
        ResultKind::Sweep => {
            html.push_str("<p>A parameter sweep (<code>sweep run</code>).</p>\n");
            pre_file(
                &mut html,
                "What was run (sweep.yaml, the resolved configuration)",
                &dir.join("sweep.yaml"),
            );
            pre_file(
                &mut html,
                "Summary (summary.json)",
                &dir.join("summary.json"),
            );
        }
        ResultKind::Optimization => {
            html.push_str("<p>An optimisation (<code>sweep optimize</code>).</p>\n");
            let best = read_json(&dir.join("best.json"))?;
            let _ = write!(
                html,
                "<h2>What was run (the resolved configuration)</h2>\n<pre>{}</pre>\n",
                escape(&serde_json::to_string_pretty(&best["config"])?)
            );
            let mut summary = serde_json::Map::new();
            for k in [
                "algorithm",
                "generations",
                "converged_at_generation",
                "best_found_at_generation",
                "stop_reason",
                "evaluations",
                "simulations",
                "wall_time_s",
                "reduction_percent",
            ] {
                summary.insert(k.into(), best[k].clone());
            }
            let _ = write!(
                html,
                "<h2>Summary</h2>\n<pre>{}</pre>\n",
                escape(&serde_json::to_string_pretty(&Value::Object(summary))?)
            );
            best_designs(&mut html, &best);
        }
    }
    if kind == ResultKind::Sweep {
        let top = top_points(dir, mi)?;
        if top.not_settled > 0 {
            let _ = writeln!(
                html,
                "<p><strong>{} of {} points did not settle</strong> (status <code>not_settled</code>: \
                 no periodic steady state within <code>max_settle_periods</code>); their measures \
                 are left out of the figures and of the table below.</p>",
                top.not_settled, top.read
            );
        }
        let _ = writeln!(
            html,
            "<h2>Best designs: the {TOP} smallest {}</h2>",
            escape(&label(measure, measure_unit(measure)))
        );
        table(&mut html, &top.header, &top.rows);
        let sens = dir.join("sensitivity.png");
        if sens.is_file() {
            html.push_str("<h2>Sobol indices (sweep sensitivity)</h2>\n");
            embed(&mut html, &sens)?;
        }
    }
    html.push_str("<h2>Figures</h2>\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let _ = writeln!(
            html,
            "<h3>{}</h3>",
            escape(&f.file_stem().unwrap_or_default().to_string_lossy())
        );
        embed(&mut html, f)?;
    }
    html.push_str("</body>\n</html>\n");
    let out = dir.join("report.html");
    write_atomically(&out, html.as_bytes())?;
    Ok(out)
}

/// Appends a PNG as a `data:` URI image.
fn embed(html: &mut String, png: &Path) -> anyhow::Result<()> {
    let bytes = std::fs::read(png).with_context(|| format!("cannot read {}", png.display()))?;
    let _ = writeln!(
        html,
        "<p><img alt=\"{}\" src=\"data:image/png;base64,{}\"></p>",
        escape(&png.file_name().unwrap_or_default().to_string_lossy()),
        base64::engine::general_purpose::STANDARD.encode(bytes)
    );
    Ok(())
}
