//! The instability chart of a sweep over shaft speed and one other variable,
//! `stability-map.{png,svg}`: a cell per (speed, other) pair coloured by `floquet_max_abs`
//! (|μ|max \[-\], a diverging colour map, white at 1), the boundary |μ|max = 1 drawn along the
//! cell edges between a stable and an unstable neighbour ([`boundary`]), cells without periodic
//! motion hatched, one panel per branch. [`levels`], [`grid`] and [`boundary`] are pure.

use std::path::{Path, PathBuf};

use drivesweep_sweep::label;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::figure;
use crate::paths::{legend_strip, Branch, FloquetKind, Mark, Row, SpeedRows};
use crate::style::{axis_ticks, extent, tick};

/// The figure's file stem.
pub const STEM: &str = "stability-map";

/// Relative tolerance, of a variable's span, within which two values are one level.
pub const LEVEL_TOL: f64 = 1e-9;

/// The distinct values of `values` (finite ones), ascending, values closer than
/// [`LEVEL_TOL`] of the span merged into the first of them.
pub fn levels(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let tol = match (v.first(), v.last()) {
        (Some(a), Some(b)) => LEVEL_TOL * (b - a),
        _ => 0.0,
    };
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        if out.last().is_none_or(|l| x - l > tol) {
            out.push(x);
        }
    }
    out
}

/// The level of `levels` that `v` is, within [`LEVEL_TOL`] of their span.
fn level_of(levels: &[f64], v: f64) -> Option<usize> {
    let span = levels.last()? - levels.first()?;
    let tol = LEVEL_TOL * span;
    let k = levels.partition_point(|l| *l < v - tol);
    (k < levels.len() && (levels[k] - v).abs() <= tol).then_some(k)
}

/// One cell of the chart: what its rows say.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cell {
    /// The largest `floquet_max_abs` of its rows \[-\], NaN when none has one.
    pub mu: f64,
    /// The `floquet_kind` of the row of that multiplier.
    pub kind: Option<FloquetKind>,
    /// Whether a row of the cell is quasi-periodic, chaotic or not settled.
    pub non_periodic: bool,
    /// Whether the cell has a row.
    pub filled: bool,
}

/// The cells of the rows on `branch`, `cells[i][j]` at speed level `speeds[i]` and other
/// level `others[j]`; `None` unless every cell has a row (a full grid).
pub fn grid(
    rows: &[Row],
    branch: Option<Branch>,
    speeds: &[f64],
    others: &[f64],
) -> Option<Vec<Vec<Cell>>> {
    let empty = Cell {
        mu: f64::NAN,
        ..Cell::default()
    };
    let mut cells = vec![vec![empty; others.len()]; speeds.len()];
    for r in rows.iter().filter(|r| r.branch == branch) {
        let (Some(i), Some(j)) = (level_of(speeds, r.speed), level_of(others, r.others[0])) else {
            return None;
        };
        let c = &mut cells[i][j];
        c.filled = true;
        c.non_periodic |= r.state.non_periodic();
        if r.mu.is_finite() && (c.mu.is_nan() || r.mu > c.mu) {
            c.mu = r.mu;
            c.kind = r.kind;
        }
    }
    cells.iter().flatten().all(|c| c.filled).then_some(cells)
}

/// An edge of the boundary |μ|max = 1 between two neighbouring cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Edge {
    /// Between cells (i, j) and (i + 1, j): a line of constant speed.
    AcrossSpeed {
        /// Speed level of the lower cell.
        i: usize,
        /// Other level of both cells.
        j: usize,
    },
    /// Between cells (i, j) and (i, j + 1): a line of constant other variable.
    AcrossOther {
        /// Speed level of both cells.
        i: usize,
        /// Other level of the lower cell.
        j: usize,
    },
}

/// The edges between neighbouring cells of `mu[i][j]` (\[-\], NaN where unknown) where one
/// side is below 1 and the other at or above it; cells without a multiplier have no boundary.
/// Ordered as [`Edge`] sorts.
pub fn boundary(mu: &[Vec<f64>]) -> Vec<Edge> {
    let differ = |a: f64, b: f64| a.is_finite() && b.is_finite() && ((a < 1.0) != (b < 1.0));
    let mut out = Vec::new();
    for (i, col) in mu.iter().enumerate() {
        for (j, &m) in col.iter().enumerate() {
            if i + 1 < mu.len() && differ(m, mu[i + 1][j]) {
                out.push(Edge::AcrossSpeed { i, j });
            }
            if j + 1 < col.len() && differ(m, col[j + 1]) {
                out.push(Edge::AcrossOther { i, j });
            }
        }
    }
    out.sort();
    out
}

/// The (left, right) edges of the cells of `levels` (at least two): half-way between
/// neighbours, the end cells as wide as half the gap to their neighbour on each side.
fn cell_edges(levels: &[f64]) -> Vec<(f64, f64)> {
    let n = levels.len();
    (0..n)
        .map(|i| {
            let left = if i == 0 {
                levels[0] - 0.5 * (levels[1] - levels[0])
            } else {
                0.5 * (levels[i - 1] + levels[i])
            };
            let right = if i + 1 == n {
                levels[i] + 0.5 * (levels[i] - levels[i - 1])
            } else {
                0.5 * (levels[i] + levels[i + 1])
            };
            (left, right)
        })
        .collect()
}

/// The diverging colour of |μ|max = `mu`: white at 1, blue below, red above, full at
/// 10^∓`scale` (log10 of the modulus, so a multiplier and its inverse are equally intense).
fn mu_colour(mu: f64, scale: f64) -> RGBColor {
    let t = (mu.log10() / scale).clamp(-1.0, 1.0);
    let t = if t.is_nan() { -1.0 } else { t };
    let (end, u) = if t < 0.0 {
        ((33.0, 102.0, 172.0), -t)
    } else {
        ((178.0, 24.0, 43.0), t)
    };
    let mix = |w: f64, e: f64| (w + (e - w) * u).round() as u8;
    RGBColor(mix(247.0, end.0), mix(247.0, end.1), mix(247.0, end.2))
}

/// Grey of a cell with no multiplier and periodic or no motion (darker than the white of
/// |μ|max = 1).
const NO_MU: RGBColor = RGBColor(150, 150, 150);

/// Grey under the hatching of a cell without periodic motion.
const HATCH_FILL: RGBColor = RGBColor(215, 215, 215);

/// Hatching lines from each side of a cell's diagonal.
const HATCH_LINES: usize = 4;

/// The report's caption of the figure, for the other variable named `other`.
pub fn caption(other: &str) -> String {
    format!(
        "Instability chart: the largest Floquet multiplier modulus |μ|max of each point's \
         periodic orbit (the trivial multiplier aside) over shaft speed and {other}, \
         one cell per point of the grid (a row per level of {other}), one panel per branch \
         when the speed was followed both ways. Blue cells are stable orbits (|μ|max < 1, a disturbance shrinks by that \
         factor every period), red ones unstable (|μ|max > 1); the colour is log10 |μ|max, \
         white at 1. The black line is the stability boundary |μ|max = 1, drawn along the \
         edges between a stable and an unstable neighbour, so it is exact to the grid's step. \
         A tag in an unstable cell says how the leading multiplier left the unit circle: F \
         fold (real, through +1: the orbit turns back and the response jumps), PD period \
         doubling (real, through −1: a period-2 orbit is born), NS Neimark–Sacker (a complex \
         pair: the motion becomes quasi-periodic). Hatched grey: no periodic motion \
         (quasi-periodic, chaotic or not settled); plain grey: no multiplier (not computed, \
         diverged or implausible)."
    )
}

/// Draws the chart into `figures`: when the sweep varies exactly `speed_rpm` and one other
/// variable, some row has a `floquet_max_abs`, and every branch covers the full grid of their
/// levels (at least two each); nothing otherwise (a note on stderr when only the grid is
/// incomplete).
pub fn stability_map(figures: &Path, d: &SpeedRows) -> anyhow::Result<Vec<PathBuf>> {
    if !d.has_floquet || d.others.len() != 1 {
        return Ok(Vec::new());
    }
    let speeds = levels(d.rows.iter().map(|r| r.speed));
    let others = levels(d.rows.iter().map(|r| r.others[0]));
    if speeds.len() < 2 || others.len() < 2 {
        return Ok(Vec::new());
    }
    let mut panels = Vec::new();
    for b in d.branches() {
        match grid(&d.rows, b, &speeds, &others) {
            Some(cells) => panels.push((b, cells)),
            None => {
                eprintln!(
                    "note: no instability chart: the rows{} do not cover the full grid of \
                     {} speeds × {} values of {}",
                    match b {
                        Some(Branch::Up) => " followed up",
                        Some(Branch::Down) => " followed down",
                        None => "",
                    },
                    speeds.len(),
                    others.len(),
                    d.others[0].name
                );
                return Ok(Vec::new());
            }
        }
    }
    let scale = extent(
        panels
            .iter()
            .flat_map(|p| p.1.iter().flatten())
            .filter(|c| c.mu > 0.0)
            .map(|c| c.mu.log10().abs()),
    )
    .map_or(0.1, |e| e.1)
    .max(0.02);
    let ylabel = label(&d.others[0].name, &d.others[0].unit);
    let n = panels.len() as u32;
    let size = (560 * n + 200, 680);
    let items = [
        (
            Mark::Swatch(mu_colour(10f64.powf(-scale), scale)),
            "stable, |μ|max < 1".to_string(),
        ),
        (
            Mark::Swatch(mu_colour(10f64.powf(scale), scale)),
            "unstable, |μ|max > 1".to_string(),
        ),
        (Mark::Line(BLACK, false), "|μ|max = 1".to_string()),
        (Mark::Hatched, "no periodic motion".to_string()),
        (Mark::Swatch(NO_MU), "no multiplier".to_string()),
    ];
    figure!(figures, STEM, size, |root| {
        let root = root.titled(
            &format!(
                "Instability chart: largest Floquet multiplier modulus |μ|max over shaft speed \
                 and {}",
                d.others[0].name
            ),
            ("sans-serif", 19),
        )?;
        let (head, body) = root.split_vertically(30);
        legend_strip(&head, &items)?;
        let (maps, bar) = body.split_horizontally(560 * n);
        for (area, (b, cells)) in maps.split_evenly((1, panels.len())).iter().zip(&panels) {
            let title = match b {
                Some(Branch::Up) => "speed followed up",
                Some(Branch::Down) => "speed followed down",
                None => "",
            };
            draw_map(area, title, cells, &speeds, &others, scale, &ylabel)?;
        }
        colour_bar(&bar, scale)?;
        Ok(())
    })
}

/// One branch's panel: the cells, the hatching, the boundary, the tags.
fn draw_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    cells: &[Vec<Cell>],
    speeds: &[f64],
    others: &[f64],
    scale: f64,
    ylabel: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    // speed on a continuous axis; the other variable one row per level, labelled with it
    let xe = cell_edges(speeds);
    let ye: Vec<(f64, f64)> = (0..others.len())
        .map(|j| (j as f64 - 0.5, j as f64 + 0.5))
        .collect();
    let (x0, x1) = (xe[0].0, xe[xe.len() - 1].1);
    let (y0, y1) = (-0.5, others.len() as f64 - 0.5);
    let level_label = |y: &f64| {
        let k = y.round();
        if (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < others.len() {
            tick(&others[k as usize])
        } else {
            String::new()
        }
    };
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    c.configure_mesh()
        .disable_mesh()
        .x_desc("shaft speed [rpm]")
        .y_desc(ylabel)
        .x_label_formatter(&axis_ticks(x0, x1))
        .y_labels(others.len().min(12))
        .y_label_formatter(&level_label)
        .label_style(("sans-serif", 12))
        .draw()?;
    let rect = |i: usize, j: usize| [(xe[i].0, ye[j].0), (xe[i].1, ye[j].1)];
    let mut fills = Vec::new();
    let mut hatch = Vec::new();
    for (i, col) in cells.iter().enumerate() {
        for (j, cell) in col.iter().enumerate() {
            let colour = if cell.mu.is_finite() {
                mu_colour(cell.mu, scale)
            } else if cell.non_periodic {
                // lines parallel to the cell's diagonal, all inside it
                let ((a, b), (p, q)) = (xe[i], ye[j]);
                for k in 0..HATCH_LINES {
                    let f = k as f64 / HATCH_LINES as f64;
                    hatch.push(vec![(a + f * (b - a), p), (b, q - f * (q - p))]);
                    if k > 0 {
                        hatch.push(vec![(a, p + f * (q - p)), (b - f * (b - a), q)]);
                    }
                }
                HATCH_FILL
            } else {
                NO_MU
            };
            fills.push(Rectangle::new(rect(i, j), colour.filled()));
        }
    }
    c.draw_series(fills)?;
    c.draw_series(
        hatch
            .into_iter()
            .map(|l| PathElement::new(l, BLACK.mix(0.45).stroke_width(1))),
    )?;
    let mu: Vec<Vec<f64>> = cells
        .iter()
        .map(|col| col.iter().map(|c| c.mu).collect())
        .collect();
    c.draw_series(boundary(&mu).into_iter().map(|e| {
        let line = match e {
            Edge::AcrossSpeed { i, j } => vec![(xe[i].1, ye[j].0), (xe[i].1, ye[j].1)],
            Edge::AcrossOther { i, j } => vec![(xe[i].0, ye[j].1), (xe[i].1, ye[j].1)],
        };
        PathElement::new(line, BLACK.stroke_width(3))
    }))?;
    // the tags, where a cell has room for two letters
    let (w, h) = c.plotting_area().dim_in_pixel();
    if w as usize >= 24 * speeds.len() && h as usize >= 14 * others.len() {
        let style = TextStyle::from(("sans-serif", 11).into_font())
            .pos(Pos::new(HPos::Center, VPos::Center));
        c.draw_series(cells.iter().enumerate().flat_map(|(i, col)| {
            let style = style.clone();
            col.iter().enumerate().filter_map(move |(j, cell)| {
                let k = cell.kind.filter(|_| cell.mu >= 1.0)?;
                Some(Text::new(k.tag(), (speeds[i], j as f64), style.clone()))
            })
        }))?;
    }
    Ok(())
}

/// The colour bar: |μ|max from 10^−`scale` to 10^`scale`, on a logarithmic axis when that
/// spans a factor of 10 or more (plotters' logarithmic ticks are sparse on a shorter one).
fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scale: f64) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = (10f64.powf(-scale), 10f64.powf(scale));
    let mut b = ChartBuilder::on(area);
    b.margin_top(40)
        .margin_bottom(50)
        .margin_left(10)
        .margin_right(60)
        .y_label_area_size(70);
    if scale >= 0.5 {
        bar_body(b.build_cartesian_2d(0.0..1.0, (lo..hi).log_scale())?, scale)
    } else {
        bar_body(b.build_cartesian_2d(0.0..1.0, lo..hi)?, scale)
    }
}

/// The colour bar's axis and colours on chart `c` (|μ|max up, 10^−`scale` to 10^`scale`).
fn bar_body<DB, Y>(
    mut c: ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    scale: f64,
) -> anyhow::Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    c.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("|μ|max [-]")
        .y_labels(8)
        .y_label_formatter(&|y| tick(y))
        .label_style(("sans-serif", 12))
        .draw()?;
    let steps = 60;
    let at = |k: usize| 10f64.powf(-scale + 2.0 * scale * k as f64 / steps as f64);
    c.draw_series((0..steps).map(|k| {
        let mid = (at(k) * at(k + 1)).sqrt();
        Rectangle::new(
            [(0.0, at(k)), (1.0, at(k + 1))],
            mu_colour(mid, scale).filled(),
        )
    }))?;
    c.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, 1.0), (1.0, 1.0)],
        BLACK.stroke_width(3),
    )))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paths::State;

    #[test]
    fn the_boundary_runs_between_stable_and_unstable_neighbours() {
        // speeds across (i), the other variable up (j); unstable cells (≥ 1) marked U:
        //   j=2   .  U  U
        //   j=1   .  U  ?        ? = no multiplier
        //   j=0   .  .  U
        let nan = f64::NAN;
        let mu = vec![
            vec![0.5, 0.9, 0.2], // i = 0
            vec![0.8, 1.0, 1.3], // i = 1 (exactly 1 counts as unstable)
            vec![1.1, nan, 2.0], // i = 2
        ];
        // worked out by hand, in the order of `Edge`: the lines of constant speed first
        let want = vec![
            Edge::AcrossSpeed { i: 0, j: 1 },
            Edge::AcrossSpeed { i: 0, j: 2 },
            Edge::AcrossSpeed { i: 1, j: 0 },
            Edge::AcrossOther { i: 1, j: 0 },
        ];
        assert_eq!(boundary(&mu), want);
        // all stable, or all unstable: no boundary
        assert!(boundary(&[vec![0.5, 0.6], vec![0.7, 0.99]]).is_empty());
        assert!(boundary(&[vec![1.5, 1.6], vec![1.0, 3.0]]).is_empty());
    }

    #[test]
    fn levels_merge_rounding_and_a_full_grid_needs_every_cell() {
        let l = levels([2000.0, 1000.0, 1500.0, 1500.0 + 1e-10, f64::NAN, 1000.0]);
        assert_eq!(l, [1000.0, 1500.0, 2000.0]);
        assert_eq!(level_of(&l, 1500.0 - 1e-10), Some(1));
        assert_eq!(level_of(&l, 1750.0), None);
        let row = |speed: f64, other: f64, mu: f64, state: State| Row {
            speed,
            others: vec![other],
            path: None,
            branch: None,
            state,
            value: 0.0,
            mu,
            kind: None,
            jump: false,
        };
        let (s, o) = ([1.0, 2.0], [10.0, 20.0]);
        let mut rows = vec![
            row(1.0, 10.0, 0.5, State::Stable),
            row(2.0, 10.0, 1.5, State::Unstable),
            row(1.0, 20.0, f64::NAN, State::Chaotic),
        ];
        assert_eq!(grid(&rows, None, &s, &o), None, "a cell is missing");
        rows.push(row(2.0, 20.0, 0.7, State::Stable));
        rows.push(row(2.0, 20.0, 0.9, State::Stable));
        let g = grid(&rows, None, &s, &o).expect("full");
        assert_eq!(g[1][1].mu, 0.9, "the largest multiplier of a cell");
        assert!(g[0][1].non_periodic && g[0][1].mu.is_nan());
        assert!(!g[0][0].non_periodic);
        assert_eq!(
            grid(&rows, Some(Branch::Up), &s, &o),
            None,
            "no row followed up"
        );
    }

    #[test]
    fn the_colour_is_white_at_one_and_symmetric_in_log() {
        assert_eq!(mu_colour(1.0, 0.5), RGBColor(247, 247, 247));
        assert_eq!(mu_colour(10f64.powf(0.5), 0.5), RGBColor(178, 24, 43));
        assert_eq!(mu_colour(10f64.powf(-0.5), 0.5), RGBColor(33, 102, 172));
        assert_eq!(mu_colour(0.0, 0.5), RGBColor(33, 102, 172));
    }
}
