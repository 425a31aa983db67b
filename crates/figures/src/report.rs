//! One self-contained HTML page, `DIR/report.html`, of any result folder
//! ([`ResultKind`]): what was run (the resolved configuration), the summary, the
//! figures of [`crate::plot::plot`] embedded as base64 PNG (no external reference), and the
//! best designs (the 10 best points by a measure for sweeps, `best.json` for optimisations).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use base64::Engine as _;
use serde_json::Value;

use drivesweep_sweep::write_atomically;
use drivesweep_sweep::{check_measure, completeness, sweep_variables};
use drivesweep_sweep::{detect, label, measure_unit, ResultKind};
use drivesweep_sweep::{
    f64_col, for_each_dataset_batch, get, read_json, read_sweep_yaml, str_col, u64_col,
};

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

/// Significant figures of every number in the report's tables.
pub const SIG: usize = 4;

/// `v` to `sig` significant figures, as an engineer reads a table: plain decimals for
/// 1e-3 ≤ |v| < 1e5 (after rounding) with trailing zeros trimmed (`40`, `82.5`, `0.001`,
/// `12350`), scientific notation with a trimmed mantissa otherwise (`1.235e-4`, `1.235e6`);
/// `0` for zero of either sign, `—` for NaN or ±∞. The rounding is half-up on the shortest
/// decimal that reads back as `v` (what a configuration file says), so 0.00012345 gives
/// `1.235e-4` although its nearest `f64` lies just below.
pub fn engineering(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let shortest = format!("{:e}", v.abs());
    let (mantissa, exp) = shortest.split_once('e').expect("`{:e}` writes an exponent");
    let mut exp: i32 = exp.parse().expect("`{:e}` writes an integer exponent");
    let mut digits: Vec<u8> = mantissa
        .bytes()
        .filter(u8::is_ascii_digit)
        .map(|d| d - b'0')
        .collect();
    let sig = sig.max(1);
    if digits.len() > sig {
        let up = digits[sig] >= 5;
        digits.truncate(sig);
        if up {
            let mut i = sig;
            loop {
                if i == 0 {
                    digits.insert(0, 1);
                    digits.truncate(sig);
                    exp += 1;
                    break;
                }
                i -= 1;
                if digits[i] == 9 {
                    digits[i] = 0;
                } else {
                    digits[i] += 1;
                    break;
                }
            }
        }
    }
    while digits.len() > 1 && digits.last() == Some(&0) {
        digits.pop();
    }
    let text: String = digits.iter().map(|d| char::from(b'0' + d)).collect();
    let sign = if v < 0.0 { "-" } else { "" };
    if !(-3..5).contains(&exp) {
        let (lead, rest) = text.split_at(1);
        let point = if rest.is_empty() { "" } else { "." };
        return format!("{sign}{lead}{point}{rest}e{exp}");
    }
    if exp < 0 {
        let zeros = "0".repeat((-exp - 1) as usize);
        return format!("{sign}0.{zeros}{text}");
    }
    let whole = exp as usize + 1;
    if text.len() <= whole {
        format!("{sign}{text}{}", "0".repeat(whole - text.len()))
    } else {
        let (int, frac) = text.split_at(whole);
        format!("{sign}{int}.{frac}")
    }
}

/// `v` rounded to the [`SIG`] significant figures the tables show (NaN and ±∞ unchanged).
fn shown(v: f64) -> f64 {
    if v.is_finite() {
        engineering(v, SIG).parse().unwrap_or(v)
    } else {
        v
    }
}

/// A number for a table cell: [`engineering`] at [`SIG`] figures.
fn num(v: f64) -> String {
    engineering(v, SIG)
}

/// The measures that break ties of the ranking measure `ranking`, in order: the first two of
/// `reducer_torsion_deg`, `reducer_planar_m`, `support_accel_rms_ms2` (the paper's two
/// objectives and its support measure) that are not `ranking` itself. `point_id` comes last.
pub fn tie_breakers(ranking: &str) -> [&'static str; 2] {
    let mut it = [
        "reducer_torsion_deg",
        "reducer_planar_m",
        "support_accel_rms_ms2",
    ]
    .into_iter()
    .filter(|m| *m != ranking);
    [it.next().unwrap_or_default(), it.next().unwrap_or_default()]
}

/// One ok point offered to the best-designs table.
#[derive(Debug, Clone, PartialEq)]
struct Candidate {
    /// The ranking measure and its two tie-breakers, each rounded as shown ([`shown`]).
    key: [f64; 3],
    point_id: u64,
    variables: Vec<f64>,
    measures: Vec<f64>,
}

impl Candidate {
    /// The table's order: the shown ranking value, the shown tie-breakers, then `point_id`.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.key
            .iter()
            .zip(&other.key)
            .map(|(a, b)| a.total_cmp(b))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(self.point_id.cmp(&other.point_id))
    }
}

/// The [`TOP`] smallest candidates, kept sorted while the dataset streams past, and how many
/// points left out tie with the last kept one on the ranking measure.
#[derive(Debug, Default)]
struct Best {
    rows: Vec<Candidate>,
    /// Points outside `rows` whose shown ranking value equals that of `rows[TOP - 1]`.
    ties_beyond: u64,
}

impl Best {
    /// Offers one candidate. A point that ties with the last kept row and is dropped (now or
    /// later) is counted in `ties_beyond`: dropped points are never smaller than the last kept
    /// row, and its ranking value only decreases, so the count is exact whatever the order.
    fn offer(&mut self, c: Candidate) {
        if self.rows.len() == TOP && c.cmp(&self.rows[TOP - 1]).is_gt() {
            if c.key[0] == self.rows[TOP - 1].key[0] {
                self.ties_beyond += 1;
            }
            return;
        }
        let at = self.rows.partition_point(|b| b.cmp(&c).is_lt());
        self.rows.insert(at, c);
        if self.rows.len() > TOP {
            let dropped = self.rows.pop().expect("more than TOP rows");
            let last = self.rows[TOP - 1].key[0];
            if dropped.key[0] != last {
                self.ties_beyond = 0;
            } else {
                self.ties_beyond += 1;
            }
        }
    }

    /// The rank of each kept row, competition style: `1`, `=2`, `=2`, `4`, … A row is marked
    /// `=` when its shown ranking value equals that of another point, shown or not.
    fn ranks(&self) -> Vec<String> {
        let n = self.rows.len();
        let same = |i: usize, j: usize| self.rows[i].key[0] == self.rows[j].key[0];
        let mut out = Vec::with_capacity(n);
        let mut first = 0;
        for i in 0..n {
            if i > 0 && !same(i, i - 1) {
                first = i;
            }
            let tied = (i > 0 && same(i, i - 1))
                || (i + 1 < n && same(i, i + 1))
                || (i + 1 == n && self.ties_beyond > 0);
            out.push(format!("{}{}", if tied { "=" } else { "" }, first + 1));
        }
        out
    }
}

/// A sweep's best-designs table and its row counts.
struct TopPoints {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    /// Points left out of the table that tie with its last row.
    ties_beyond: u64,
    /// Whether any shown row is marked as a tie.
    any_tie: bool,
    /// Rows read.
    read: u64,
    /// Rows that reached no periodic steady state, by status: `not_settled`,
    /// `quasi_periodic`, `chaotic` (left out of the table).
    unsettled: [(&'static str, u64); 3],
}

/// The `TOP` analysed points (`ok`, or `transient` in a fixed-mode sweep) with the smallest
/// value of measure `mi`, in the order of [`Best`] (streamed, never all held); rows of any
/// other status (`not_settled`, `quasi_periodic`, `chaotic`, `implausible`, `diverged`,
/// `invalid`) are left out.
fn top_points(dir: &Path, mi: usize) -> anyhow::Result<TopPoints> {
    let cfg = read_sweep_yaml(dir)?;
    let vars = sweep_variables(&cfg)?;
    let names = drivesweep_model::MEASURE_NAMES;
    let ti = tie_breakers(names[mi]).map(|t| {
        names
            .iter()
            .position(|m| *m == t)
            .expect("tie-breakers are measures")
    });
    let mut best = Best::default();
    let analysed = drivesweep_sweep::analysed_status(&cfg);
    let mut read = 0u64;
    let mut unsettled = [("not_settled", 0u64), ("quasi_periodic", 0), ("chaotic", 0)];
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
                s if s == analysed => {}
                s => {
                    if let Some(c) = unsettled.iter_mut().find(|(label, _)| *label == s) {
                        c.1 += 1;
                    }
                    continue;
                }
            }
            let v = get(mcols[mi], r);
            if !v.is_finite() {
                continue;
            }
            best.offer(Candidate {
                key: [
                    shown(v),
                    shown(get(mcols[ti[0]], r)),
                    shown(get(mcols[ti[1]], r)),
                ],
                point_id: ids.value(r),
                variables: vcols.iter().map(|c| get(c, r)).collect(),
                measures: mcols.iter().map(|c| get(c, r)).collect(),
            });
        }
        Ok(())
    })?;
    let mut header = vec!["rank".to_string(), "point_id".to_string()];
    header.extend(vars.iter().map(|v| label(&v.name, &v.unit)));
    header.extend(names.iter().map(|m| label(m, measure_unit(m))));
    let ranks = best.ranks();
    let any_tie = ranks.iter().any(|r| r.starts_with('='));
    let rows = best
        .rows
        .iter()
        .zip(ranks)
        .map(|(c, rank)| {
            let mut r = vec![rank, c.point_id.to_string()];
            r.extend(c.variables.iter().map(|v| num(*v)));
            r.extend(c.measures.iter().map(|v| num(*v)));
            r
        })
        .collect();
    Ok(TopPoints {
        header,
        rows,
        ties_beyond: best.ties_beyond,
        any_tie,
        read,
        unsettled,
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engineering_reads_like_an_engineers_table() {
        let e = |v| engineering(v, 4);
        assert_eq!(e(40.0), "40");
        assert_eq!(e(82.5), "82.5");
        assert_eq!(e(0.1), "0.1");
        assert_eq!(e(0.2959), "0.2959");
        assert_eq!(e(119.92), "119.9");
        assert_eq!(e(-4.566), "-4.566");
        assert_eq!(e(12345.6), "12350");
        assert_eq!(e(1e-3), "0.001");
        assert_eq!(e(0.00012345), "1.235e-4");
        assert_eq!(e(4.75e-7), "4.75e-7");
        assert_eq!(e(1234567.0), "1.235e6");
        assert_eq!(e(-2.0e8), "-2e8");
        // rounding decides the notation: 99999.7 is 1.000e5 at four figures
        assert_eq!(e(99_999.7), "1e5");
        assert_eq!(e(9.9996), "10");
        assert_eq!(e(1.0), "1");
        assert_eq!(e(0.00099996), "0.001");
        assert_eq!(e(0.0), "0");
        assert_eq!(e(-0.0), "0");
        assert_eq!(e(f64::NAN), "—");
        assert_eq!(e(f64::INFINITY), "—");
        assert_eq!(engineering(2.0 / 3.0, 2), "0.67");
        assert_eq!(engineering(2.0 / 3.0, 0), "0.7");
    }

    #[test]
    fn tie_breakers_skip_the_ranking_measure() {
        assert_eq!(
            tie_breakers("support_accel_rms_ms2"),
            ["reducer_torsion_deg", "reducer_planar_m"]
        );
        assert_eq!(
            tie_breakers("reducer_torsion_deg"),
            ["reducer_planar_m", "support_accel_rms_ms2"]
        );
        for m in drivesweep_model::MEASURE_NAMES {
            for t in tie_breakers(m) {
                assert!(drivesweep_model::MEASURE_NAMES.contains(&t) && t != m);
            }
        }
    }

    /// A candidate of ranking value `v`, first tie-breaker `t`, id `id`.
    fn cand(v: f64, t: f64, id: u64) -> Candidate {
        Candidate {
            key: [shown(v), shown(t), 0.0],
            point_id: id,
            variables: vec![id as f64],
            measures: vec![v, t],
        }
    }

    fn best_of(cands: &[Candidate]) -> Best {
        let mut b = Best::default();
        for c in cands {
            b.offer(c.clone());
        }
        b
    }

    #[test]
    fn ties_are_broken_by_the_next_measure_then_point_id_and_marked() {
        // Ranking values: 0.5 ×1, 0.7 ×3 (one differs only beyond the 4th figure), 0.9 ×10.
        let mut cands = vec![
            cand(0.7, 3.0, 11),
            cand(0.9, 1.0, 20),
            cand(0.700_000_01, 2.0, 12),
            cand(0.5, 9.0, 30),
            cand(0.7, 2.0, 10),
        ];
        cands.extend((0..10).map(|k| cand(0.9, 1.0, 40 + k)));
        let b = best_of(&cands);
        let ids: Vec<u64> = b.rows.iter().map(|c| c.point_id).collect();
        // 0.5 first; the three 0.7 by tie-breaker (2, 2, 3) then id; then the 0.9 by id
        assert_eq!(ids, [30, 10, 12, 11, 20, 40, 41, 42, 43, 44]);
        assert_eq!(
            b.ranks(),
            ["1", "=2", "=2", "=2", "=5", "=5", "=5", "=5", "=5", "=5"]
        );
        // 11 points at 0.9, six shown: five more tie with the last row
        assert_eq!(b.ties_beyond, 5);
        // the same table whatever order the dataset streams in
        for rot in 1..cands.len() {
            let mut c = cands.clone();
            c.rotate_left(rot);
            let r = best_of(&c);
            assert_eq!(r.rows, b.rows, "rotation {rot}");
            assert_eq!(r.ties_beyond, 5, "rotation {rot}");
            c.reverse();
            assert_eq!(best_of(&c).ties_beyond, 5, "reversed rotation {rot}");
        }
    }

    #[test]
    fn distinct_values_get_plain_ranks_and_no_ties_beyond() {
        let cands: Vec<_> = (0..15).map(|k| cand(1.0 + k as f64, 0.0, k)).collect();
        let b = best_of(&cands);
        assert_eq!(
            b.ranks(),
            (1..=10).map(|k| k.to_string()).collect::<Vec<_>>()
        );
        assert_eq!(b.ties_beyond, 0);
        // a tie only with a point outside the table still marks the last row
        let mut c = cands.clone();
        c.push(cand(10.0, 5.0, 99));
        let b = best_of(&c);
        assert_eq!(b.ranks().last().unwrap(), "=10");
        assert_eq!(b.ties_beyond, 1);
        // fewer points than TOP
        let b = best_of(&cands[..3]);
        assert_eq!(b.ranks(), ["1", "2", "3"]);
    }
}
