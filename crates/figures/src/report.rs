//! One self-contained HTML page, `DIR/report.html`, of any result folder
//! ([`ResultKind`]): what was run (the resolved configuration), the summary, the
//! figures of [`crate::plot::plot`] embedded as base64 PNG (no external reference), and the
//! best designs (the 10 best points by a measure for sweeps, `best.json` for optimisations).
//! For a sweep it also writes `DIR/explore.html` ([`drivesweep_explore::explore`], the same
//! best designs highlighted) and links it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use base64::Engine as _;
use serde_json::Value;

use drivesweep_sweep::write_atomically;
use drivesweep_sweep::{check_measure, completeness, sweep_variables};
use drivesweep_sweep::{detect, label, measure_unit, ResultKind};
use drivesweep_sweep::{read_json, read_sweep_yaml};

pub use drivesweep_explore::best::{engineering, num, tie_breakers, top_points, TopPoints};
pub use drivesweep_explore::best::{SIG, TOP};

use crate::plot;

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

/// The sentence above the best-designs table: the order, the precision, and the ties.
fn ranking_note(measure: &str, top: &TopPoints) -> String {
    let [t1, t2] = tie_breakers(measure);
    let mut note = format!(
        "<p>Ranked by <code>{}</code>, smallest first, then by <code>{}</code> and \
         <code>{}</code>, then by <code>point_id</code>. Every value is compared as shown: \
         {SIG} significant figures.",
        escape(measure),
        escape(t1),
        escape(t2)
    );
    if top.any_tie {
        note.push_str(&format!(
            " A rank marked <code>=</code> ties with another point on <code>{}</code>.",
            escape(measure)
        ));
    }
    if top.ties_beyond > 0 {
        let s = if top.ties_beyond == 1 { "" } else { "s" };
        note.push_str(&format!(
            " <strong>{} more point{s} tie{} with the last row</strong> and {} not shown.",
            top.ties_beyond,
            if top.ties_beyond == 1 { "s" } else { "" },
            if top.ties_beyond == 1 { "is" } else { "are" },
        ));
    }
    note.push_str("</p>\n");
    note
}

/// Baseline and best design of an optimisation, from `best.json`.
fn best_designs(html: &mut String, best: &Value) {
    let b = &best["best"];
    let base = &best["baseline"];
    html.push_str("<h2>Best design against the baseline</h2>\n");
    let mut rows = Vec::new();
    if let Some(vars) = b["variables"].as_object() {
        for (k, v) in vars {
            let unit = drivesweep_model::params::spec(k).map_or("-", |p| p.unit);
            rows.push(vec![
                escape(&label(k, unit)),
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
                format!("J {} (relative to the baseline)", escape(k)),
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
            if let Some(c) = completeness(dir)?.filter(|c| !c.is_complete()) {
                let _ = writeln!(
                    html,
                    "<p class=\"incomplete\"><strong>{}</strong>: the figures and tables below \
                     describe only the points there are.</p>",
                    escape(&c.describe())
                );
            }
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
        let unsettled: u64 = top.unsettled.iter().map(|(_, n)| n).sum();
        if unsettled > 0 {
            let _ = writeln!(
                html,
                "<p><strong>{} of {} points did not settle</strong> onto a periodic steady state \
                 within <code>max_settle_periods</code> ({}); their measures are left out of the \
                 figures and of the table below.</p>",
                unsettled,
                top.read,
                escape(&drivesweep_sweep::unsettled_words(&top.unsettled).replace('`', ""))
            );
        }
        let _ = writeln!(
            html,
            "<h2>Best designs: the {TOP} smallest {}</h2>",
            escape(&label(measure, measure_unit(measure)))
        );
        html.push_str(&ranking_note(measure, &top));
        table(&mut html, &top.header, &top.rows);
        explore_link(&mut html, dir, measure)?;
        let sens = dir.join("sensitivity.png");
        if sens.is_file() {
            html.push_str("<h2>Sobol indices (sweep sensitivity)</h2>\n");
            embed(&mut html, &sens)?;
        }
    }
    let variables: Vec<String> = if kind == ResultKind::Sweep {
        sweep_variables(&read_sweep_yaml(dir)?)?
            .into_iter()
            .map(|v| v.name)
            .collect()
    } else {
        Vec::new()
    };
    html.push_str("<h2>Figures</h2>\n");
    for f in figures
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
    {
        let stem = f.file_stem().unwrap_or_default().to_string_lossy();
        let _ = writeln!(html, "<h3>{}</h3>", escape(&stem));
        embed(&mut html, f)?;
        if let Some(c) = plot::caption(&stem, measure, &variables) {
            let _ = writeln!(html, "<p class=\"caption\">{}</p>", escape(&c));
        }
    }
    html.push_str("</body>\n</html>\n");
    let out = dir.join("report.html");
    write_atomically(&out, html.as_bytes())?;
    Ok(out)
}

/// Writes `DIR/explore.html` of a sweep ([`drivesweep_explore::explore`], the best designs by
/// `measure` highlighted) and appends the paragraph that links it.
fn explore_link(html: &mut String, dir: &Path, measure: &str) -> anyhow::Result<()> {
    let explored = drivesweep_explore::explore(dir, Some(measure))?;
    let _ = writeln!(
        html,
        "<p><a href=\"explore.html\">explore.html</a>: the {} rows{} on parallel \
         coordinates, with brushes, a linked scatter plot and the selected rows, these best \
         designs in red (written beside this page by <code>sweep report</code>; \
         <code>sweep explore</code> writes it alone).</p>",
        explored.embedded,
        if explored.embedded < explored.rows {
            format!(" (an evenly spaced subsample of the {})", explored.rows)
        } else {
            String::new()
        }
    );
    Ok(())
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
