//! The bar chart of `sweep sensitivity`: S1 and ST of every measure that varies, per variable,
//! with their confidence intervals, as `DIR/sensitivity.png` and `.svg`.

use std::path::{Path, PathBuf};

use drivesweep_sweep::MeasureSensitivity;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The bar chart: one panel per measure that varies, S1 and ST per variable with their
/// confidence intervals.
pub fn chart(
    dir: &Path,
    results: &[MeasureSensitivity],
    vars: &[(String, String)],
    level: f64,
) -> anyhow::Result<Vec<PathBuf>> {
    let shown: Vec<&MeasureSensitivity> = results.iter().filter(|r| r.indices.is_some()).collect();
    let cols = 3usize;
    let rows = shown.len().div_ceil(cols).max(1);
    let d = vars.len();
    let size = (1200u32, (260 * rows as u32).max(300) + 40);
    crate::figure!(dir, "sensitivity", size, |root| {
        let (title, body) = root.split_vertically(40);
        title.titled(
            &format!(
                "Sobol indices (S1 Saltelli 2010, ST Jansen; {:.0} % bootstrap intervals)",
                100.0 * level
            ),
            ("sans-serif", 20),
        )?;
        let panels = body.split_evenly((rows, cols));
        for (r, area) in shown.iter().zip(panels.iter()) {
            let ix = r.indices.as_ref().expect("filtered");
            let ymax = ix
                .iter()
                .flat_map(|x| [x.hi.s1, x.hi.st, x.value.st, x.value.s1])
                .filter(|v| v.is_finite())
                .fold(1.0f64, f64::max)
                .min(1.5)
                * 1.05;
            let ymin = ix
                .iter()
                .flat_map(|x| [x.lo.s1, x.value.s1])
                .filter(|v| v.is_finite())
                .fold(0.0f64, f64::min)
                .max(-0.5);
            let names: Vec<Vec<String>> = vars.iter().map(|(n, _)| wrap_name(n, 14)).collect();
            let lines = names.iter().map(Vec::len).max().unwrap_or(1) as f64;
            let ymin = ymin - (0.03 + 0.065 * lines) * (ymax - ymin);
            let mut c = ChartBuilder::on(area)
                .caption(
                    format!("{} ({} blocks)", r.measure, r.blocks),
                    ("sans-serif", 14),
                )
                .margin(6)
                .x_label_area_size(8)
                .y_label_area_size(44)
                .build_cartesian_2d(0.0..d as f64, ymin..ymax)?;
            c.configure_mesh()
                .disable_x_mesh()
                .x_label_formatter(&|_| String::new())
                .y_desc("index [-]")
                .y_label_formatter(&|v| format!("{v:.1}"))
                .label_style(("sans-serif", 11))
                .draw()?;
            let name_style = TextStyle::from(("sans-serif", 11).into_font())
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            // each variable's name under its bars, wrapped at underscores onto up to
            // `lines` lines so that neighbours do not overlap
            let name_style = &name_style;
            c.draw_series(names.iter().enumerate().flat_map(|(i, wrapped)| {
                let below = wrapped.len();
                wrapped.iter().enumerate().map(move |(k, line)| {
                    let up = (below - 1 - k) as f64;
                    Text::new(
                        line.clone(),
                        (i as f64 + 0.5, ymin + (0.02 + 0.065 * up) * (ymax - ymin)),
                        name_style.clone(),
                    )
                })
            }))?;
            c.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, 0.0), (d as f64, 0.0)],
                BLACK.stroke_width(1),
            )))?;
            for (i, x) in ix.iter().enumerate() {
                let x0 = i as f64;
                let bars = [
                    (x0 + 0.12, x0 + 0.48, x.value.s1, x.lo.s1, x.hi.s1, BLUE),
                    (x0 + 0.52, x0 + 0.88, x.value.st, x.lo.st, x.hi.st, RED),
                ];
                for (a, b, v, lo, hi, col) in bars {
                    let v = v.clamp(ymin, ymax);
                    c.draw_series(std::iter::once(Rectangle::new(
                        [(a, 0.0), (b, v)],
                        col.mix(0.6).filled(),
                    )))?;
                    if lo.is_finite() && hi.is_finite() {
                        let m = 0.5 * (a + b);
                        c.draw_series(std::iter::once(PathElement::new(
                            vec![(m, lo.clamp(ymin, ymax)), (m, hi.clamp(ymin, ymax))],
                            BLACK.stroke_width(2),
                        )))?;
                    }
                }
            }
            // legend entries: an empty rectangle per index, labelled
            for (name, col) in [("S1", BLUE), ("ST", RED)] {
                c.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, 0.0), (0.0, 0.0)],
                    col.mix(0.6).filled(),
                )))?
                .label(name)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], col.mix(0.6).filled())
                });
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        }
        Ok(())
    })
}

/// `name`'s underscore-separated words, joined by spaces into lines of at most `width`
/// characters (a longer word stands on a line of its own).
fn wrap_name(name: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in name.split('_').filter(|w| !w.is_empty()) {
        match lines.last_mut() {
            Some(line) if line.len() + 1 + word.len() <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    if lines.is_empty() {
        lines.push(name.to_string());
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_wrap_at_underscores_within_the_width() {
        assert_eq!(
            wrap_name("flywheel_inertia_kgm2", 14),
            ["flywheel", "inertia kgm2"]
        );
        assert_eq!(wrap_name("backlash_mm", 14), ["backlash mm"]);
        assert_eq!(
            wrap_name("shaft_damping_ratio", 14),
            ["shaft damping", "ratio"]
        );
        // a word longer than the width is kept whole
        assert_eq!(
            wrap_name("x_averyveryverylongword", 8),
            ["x", "averyveryverylongword"]
        );
        for line in wrap_name("mesh_damping_ratio_of_the_hypoid_pair", 14) {
            assert!(line.len() <= 14, "{line}");
        }
    }
}
