//! The Poincaré bifurcation diagram of a speed sweep, `bifurcation.{png,svg}`: every value of
//! `poincare_dtheta_p_rad_s` (θP' − Ω at the start of each shaft period of the final motion
//! \[rad/s\]) of every row of a path as a dot at that row's speed, one panel per speed path
//! ([`crate::paths`]), coloured by branch.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::figure;
use crate::paths::{branch_colour, draw_marks, legend_strip, panel_grid};
use crate::paths::{Branch, Mark, SpeedRows, State, MAX_PATHS};
use crate::style::{axis_ticks, extent, range};

/// The figure's file stem.
pub const STEM: &str = "bifurcation";

/// The report's caption of the figure.
pub fn caption() -> String {
    format!(
        "Poincaré bifurcation diagram: θP' − Ω, the pinion's speed less the rigid shaft speed \
         [rad/s], sampled once per shaft period of each point's final motion, every sample a \
         dot at the point's shaft speed; one panel per speed path (at most {MAX_PATHS}, as in \
         the response curve). A period-1 orbit is one dot per speed, a period-n orbit n dots, \
         so a line of dots splitting into two is a period doubling. A quasi-periodic motion \
         fills a short vertical band with up to 32 dots (the section of an invariant circle), \
         a chaotic one a scattered band. Blue: the speed followed upwards (or the only \
         branch), red: downwards; two colours apart at one speed are coexisting motions. \
         Hollow circles: unstable periodic orbits."
    )
}

/// Draws the diagram into `figures`; nothing when the dataset has no Poincaré column, no path
/// through two speeds, or no section value on the paths drawn.
pub fn bifurcation_diagram(figures: &Path, d: &SpeedRows) -> anyhow::Result<Vec<PathBuf>> {
    if !d.has_poincare {
        return Ok(Vec::new());
    }
    let (paths, total) = d.paths();
    if paths.is_empty() {
        return Ok(Vec::new());
    }
    let mut wanted = vec![false; d.rows.len()];
    for p in &paths {
        for &i in &p.rows {
            wanted[i] = true;
        }
    }
    let sections = d.poincare(&wanted)?;
    if sections.iter().all(|s| s.is_empty()) {
        return Ok(Vec::new());
    }
    let branches = d.branches();
    let mut items: Vec<(Mark, String)> = Vec::new();
    for &b in &branches {
        let name = match b {
            None => "section of the final motion",
            Some(Branch::Up) => "speed followed up",
            Some(Branch::Down) => "speed followed down",
        };
        items.push((section_mark(State::Stable, b), name.to_string()));
    }
    let has_unstable = paths
        .iter()
        .flat_map(|p| &p.rows)
        .any(|&i| d.rows[i].state == State::Unstable && !sections[i].is_empty());
    if has_unstable {
        items.push((
            Mark::Ring(RGBColor(90, 90, 90)),
            "unstable orbit".to_string(),
        ));
    }
    let mut title =
        "Poincaré bifurcation diagram: θP' − Ω at the start of each shaft period".to_string();
    if total > paths.len() {
        title.push_str(&format!(
            " ({} of {total} paths, evenly spread)",
            paths.len()
        ));
    }
    let n = paths.len();
    let (rows, cols) = panel_grid(n);
    let size = if n == 1 {
        (1100, 760)
    } else {
        (560 * cols as u32, 430 * rows as u32 + 90)
    };
    figure!(figures, STEM, size, |root| {
        let root = root.titled(&title, ("sans-serif", 19))?;
        let (head, body) = root.split_vertically(30);
        legend_strip(&head, &items)?;
        for (area, p) in body.split_evenly((rows, cols)).iter().zip(&paths) {
            let values = || p.rows.iter().flat_map(|&i| sections[i].iter().copied());
            let (x0, x1) = range(
                p.rows
                    .iter()
                    .filter(|&&i| !sections[i].is_empty())
                    .map(|&i| d.rows[i].speed),
            );
            let (y0, y1) = match extent(values()) {
                Some(_) => range(values()),
                None => (-1.0, 1.0),
            };
            let mut c = ChartBuilder::on(area)
                .caption(&p.label, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(38)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            c.configure_mesh()
                .x_desc("shaft speed [rpm]")
                .y_desc("θP' − Ω [rad/s]")
                .x_label_formatter(&axis_ticks(x0, x1))
                .y_label_formatter(&axis_ticks(y0, y1))
                .label_style(("sans-serif", 12))
                .light_line_style(BLACK.mix(0.04))
                .draw()?;
            for &b in &branches {
                let rows = d.followed(p, b);
                for unstable in [false, true] {
                    let at: Vec<(f64, f64)> = rows
                        .iter()
                        .filter(|&&i| (d.rows[i].state == State::Unstable) == unstable)
                        .flat_map(|&i| sections[i].iter().map(move |&v| (d.rows[i].speed, v)))
                        .collect();
                    let m = section_mark(
                        if unstable {
                            State::Unstable
                        } else {
                            State::Stable
                        },
                        b,
                    );
                    draw_marks(&mut c, m, &at)?;
                }
            }
        }
        Ok(())
    })
}

/// The dot of a section on branch `b`: a ring for an unstable orbit, else a dot, smaller on a
/// branch followed down (drawn over the one followed up, which shows around it).
fn section_mark(s: State, b: Option<Branch>) -> Mark {
    let c = branch_colour(b);
    match (s, b) {
        (State::Unstable, _) => Mark::Ring(c),
        (_, Some(Branch::Down)) => Mark::Speck(c),
        _ => Mark::Dot(c),
    }
}
