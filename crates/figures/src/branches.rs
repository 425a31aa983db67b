//! The response curve of a speed sweep, `response-curve.{png,svg}`: a measure against shaft
//! speed, one panel per speed path ([`crate::paths`]), one line per branch (the direction the
//! speed was followed), stable stretches solid, unstable ones dashed, non-periodic points and
//! jumps marked. [`pieces`] and [`jumps`] cut a branch into what is drawn; they are pure.

use std::path::{Path, PathBuf};

use drivesweep_sweep::{label, measure_unit};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure;
use crate::paths::state_mark;
use crate::paths::{branch_colour, branch_width, draw_marks, legend_strip, panel_grid};
use crate::paths::{Branch, Mark, SpeedRows, State, MAX_PATHS};
use crate::style::{axis_ticks, range};

/// The figure's file stem.
pub const STEM: &str = "response-curve";

/// One point of a branch, in the order the speed was followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchPoint {
    /// Shaft speed \[rpm\].
    pub speed: f64,
    /// The measure, in its unit (NaN where null).
    pub value: f64,
    /// What the motion is.
    pub state: State,
    /// Largest Floquet multiplier modulus \[-\], NaN where not computed.
    pub mu: f64,
    /// The measure jumped between the previous point and this one (or a fold is near).
    pub jump: bool,
}

/// A stretch of line: consecutive points joined, all stable (solid) or all unstable (dashed);
/// (speed \[rpm\], measure) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    /// The vertices, in the order followed.
    pub points: Vec<(f64, f64)>,
    /// Whether the stretch is an unstable orbit.
    pub unstable: bool,
}

/// A jump between two consecutive points of a branch, drawn as a vertical arrow half-way
/// between their speeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// Where the arrow stands: the mean of the two speeds \[rpm\].
    pub speed: f64,
    /// The measure before the jump.
    pub from: f64,
    /// The measure after it.
    pub to: f64,
}

/// Where the line between `a` (stable or unstable) and `b` (the other) changes style: at the
/// speed where |μ|max crosses 1 on the straight line between their multipliers when both are
/// known and straddle 1, half-way otherwise; the measure linearly interpolated there.
fn crossing(a: &BranchPoint, b: &BranchPoint) -> (f64, f64) {
    let t = if a.mu.is_finite() && b.mu.is_finite() && (a.mu - 1.0) * (b.mu - 1.0) <= 0.0 {
        if a.mu == b.mu {
            0.5
        } else {
            ((1.0 - a.mu) / (b.mu - a.mu)).clamp(0.0, 1.0)
        }
    } else {
        0.5
    };
    (
        a.speed + t * (b.speed - a.speed),
        a.value + t * (b.value - a.value),
    )
}

/// The lines of a branch (`points` in the order followed): two consecutive points are joined
/// when both are periodic orbits with a finite measure and the second does not jump; a stable
/// and an unstable point are joined in two parts that meet where |μ|max crosses 1 on the
/// straight line between their multipliers (when both are known and straddle 1; half-way
/// otherwise), the measure linearly interpolated there. Consecutive parts of one style form
/// one [`Piece`]. A point joined to nothing is in no piece.
pub fn pieces(points: &[BranchPoint]) -> Vec<Piece> {
    let joined = |a: &BranchPoint, b: &BranchPoint| {
        a.state.periodic()
            && b.state.periodic()
            && a.value.is_finite()
            && b.value.is_finite()
            && !b.jump
    };
    let mut out: Vec<Piece> = Vec::new();
    let mut open: Option<Piece> = None;
    for w in points.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if !joined(a, b) {
            out.extend(open.take());
            continue;
        }
        let (ua, ub) = (a.state == State::Unstable, b.state == State::Unstable);
        let (pa, pb) = ((a.speed, a.value), (b.speed, b.value));
        let parts = if ua == ub {
            vec![(pa, pb, ua)]
        } else {
            let x = crossing(a, b);
            vec![(pa, x, ua), (x, pb, ub)]
        };
        for (p, q, unstable) in parts {
            match open.as_mut() {
                Some(o) if o.unstable == unstable && o.points.last() == Some(&p) => {
                    o.points.push(q)
                }
                _ => {
                    out.extend(open.take());
                    open = Some(Piece {
                        points: vec![p, q],
                        unstable,
                    });
                }
            }
        }
    }
    out.extend(open);
    out
}

/// The jumps of a branch: every point with `jump` set whose predecessor and itself have a
/// finite measure.
pub fn jumps(points: &[BranchPoint]) -> Vec<Jump> {
    points
        .windows(2)
        .filter(|w| w[1].jump && w[0].value.is_finite() && w[1].value.is_finite())
        .map(|w| Jump {
            speed: 0.5 * (w[0].speed + w[1].speed),
            from: w[0].value,
            to: w[1].value,
        })
        .collect()
}

/// One panel: its title and its branches' points.
type Panel = (String, Vec<(Option<Branch>, Vec<BranchPoint>)>);

/// The report's caption of the figure, for measure `measure`.
pub fn caption(measure: &str) -> String {
    format!(
        "Response curve: {} of the steady motion against shaft speed, one panel per speed path \
         (at most {MAX_PATHS}, spread evenly over the paths; a panel's title names the path and \
         the values of the other varied variables). Blue: the speed followed upwards (or the \
         only branch); red, thinner, drawn over it: followed downwards; where the two differ \
         the response is hysteretic, two motions coexisting at one speed. Solid lines and \
         filled dots: stable periodic orbits (or periodic orbits whose stability was not \
         computed); dashed lines and hollow circles: unstable orbits (status unstable or \
         largest Floquet multiplier modulus |μ|max above 1), the style changing where |μ|max \
         crosses 1 by linear interpolation. Hollow squares, crosses and diamonds: \
         quasi-periodic, chaotic and not-settled points, with the measure of their last window \
         and no line through them. Black triangles (\"discontinuity\") and vertical arrows: \
         the rows whose jump column is set, the arrow from the value before to the value \
         after, half-way between the two speeds; no line is drawn across a jump.",
        label(measure, measure_unit(measure))
    )
}

/// Draws the response curve of measure `measure` (a column name) into `figures`; nothing when
/// the dataset has no path through two speeds.
pub fn response_curve(
    figures: &Path,
    d: &SpeedRows,
    measure: &str,
) -> anyhow::Result<Vec<PathBuf>> {
    let (paths, total) = d.paths();
    if paths.is_empty() {
        return Ok(Vec::new());
    }
    let branches = d.branches();
    let panels: Vec<Panel> = paths
        .iter()
        .map(|p| {
            let lines = branches
                .iter()
                .map(|&b| {
                    let pts = d
                        .followed(p, b)
                        .into_iter()
                        .map(|i| {
                            let r = &d.rows[i];
                            BranchPoint {
                                speed: r.speed,
                                value: r.value,
                                state: r.state,
                                mu: r.mu,
                                jump: r.jump,
                            }
                        })
                        .collect();
                    (b, pts)
                })
                .collect();
            (p.label.clone(), lines)
        })
        .collect();
    let items = legend_items(&panels);
    let ylabel = label(measure, measure_unit(measure));
    let mut title = format!("Response curve: {ylabel} against shaft speed");
    if total > paths.len() {
        title.push_str(&format!(
            " ({} of {total} paths, evenly spread)",
            paths.len()
        ));
    }
    let n = panels.len();
    let (rows, cols) = panel_grid(n);
    let size = if n == 1 {
        (1100, 760)
    } else {
        (560 * cols as u32, 430 * rows as u32 + 110)
    };
    figure!(figures, STEM, size, |root| {
        let root = root.titled(&title, ("sans-serif", 19))?;
        let (head, body) = root.split_vertically(if items.len() > 5 { 50 } else { 30 });
        legend_strip(&head, &items)?;
        for (area, panel) in body.split_evenly((rows, cols)).iter().zip(&panels) {
            draw_panel(area, panel, &ylabel)?;
        }
        Ok(())
    })
}

/// The legend: the branches drawn, then the markers of the states and the jumps present.
fn legend_items(panels: &[Panel]) -> Vec<(Mark, String)> {
    let all = || panels.iter().flat_map(|p| p.1.iter());
    let mut items: Vec<(Mark, String)> = Vec::new();
    let seen: Vec<Option<Branch>> = all().map(|l| l.0).collect();
    for b in [None, Some(Branch::Up), Some(Branch::Down)] {
        if seen.contains(&b) {
            let name = match b {
                None => "periodic orbit",
                Some(Branch::Up) => "speed followed up",
                Some(Branch::Down) => "speed followed down",
            };
            items.push((Mark::Line(branch_colour(b), false), name.to_string()));
        }
    }
    let grey = RGBColor(90, 90, 90);
    let states = [
        (State::Unstable, "unstable orbit (|μ|max > 1)"),
        (State::QuasiPeriodic, "quasi-periodic"),
        (State::Chaotic, "chaotic"),
        (State::NotSettled, "not settled"),
    ];
    for (s, name) in states {
        if all().any(|l| l.1.iter().any(|p| p.state == s)) {
            if s == State::Unstable {
                items.push((Mark::Line(grey, true), "unstable stretch".to_string()));
            }
            let m = match s {
                State::Unstable => Mark::Ring(grey),
                State::QuasiPeriodic => Mark::Square(grey),
                State::Chaotic => Mark::Cross(grey),
                _ => Mark::Diamond(grey),
            };
            items.push((m, name.to_string()));
        }
    }
    if all().any(|l| l.1.iter().any(|p| p.jump)) {
        // (no "j" in a PNG legend: plotters' bitmap text clips the glyph's leftward hook)
        items.push((Mark::Triangle(BLACK), "discontinuity".to_string()));
    }
    items
}

/// One path's panel: every branch's lines, markers and jumps.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (title, lines): &Panel,
    ylabel: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let drawn = || {
        lines
            .iter()
            .flat_map(|l| l.1.iter())
            .filter(|p| p.state != State::Other && p.value.is_finite())
    };
    let (x0, x1) = range(drawn().map(|p| p.speed));
    let (y0, y1) = range(drawn().map(|p| p.value));
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    c.configure_mesh()
        .x_desc("shaft speed [rpm]")
        .y_desc(ylabel)
        .x_label_formatter(&axis_ticks(x0, x1))
        .y_label_formatter(&axis_ticks(y0, y1))
        .label_style(("sans-serif", 12))
        .light_line_style(BLACK.mix(0.04))
        .draw()?;
    for (b, pts) in lines {
        let (col, width) = (branch_colour(*b), branch_width(*b));
        for p in pieces(pts) {
            if p.unstable {
                c.draw_series(DashedLineSeries::new(
                    p.points,
                    6,
                    4,
                    col.stroke_width(width),
                ))?;
            } else {
                c.draw_series(LineSeries::new(p.points, col.stroke_width(width)))?;
            }
        }
        for j in jumps(pts) {
            // the head points the way the measure went (pixels grow downwards)
            let head = if j.to > j.from { 7 } else { -7 };
            c.draw_series(std::iter::once(PathElement::new(
                vec![(j.speed, j.from), (j.speed, j.to)],
                col.mix(0.8).stroke_width(1),
            )))?;
            c.draw_series(std::iter::once(
                EmptyElement::at((j.speed, j.to))
                    + PathElement::new(vec![(-4, head), (0, 0), (4, head)], col.stroke_width(2)),
            ))?;
        }
        for s in [
            State::Stable,
            State::Unstable,
            State::QuasiPeriodic,
            State::Chaotic,
            State::NotSettled,
        ] {
            let at: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| p.state == s && p.value.is_finite())
                .map(|p| (p.speed, p.value))
                .collect();
            if let Some(m) = state_mark(s, *b) {
                draw_marks(&mut c, m, &at)?;
            }
        }
        c.draw_series(
            pts.iter()
                .filter(|p| p.jump && p.value.is_finite())
                .map(|p| {
                    EmptyElement::at((p.speed, p.value))
                        + TriangleMarker::new((0, -10), 5, BLACK.filled())
                }),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(speed: f64, value: f64, state: State, mu: f64, jump: bool) -> BranchPoint {
        BranchPoint {
            speed,
            value,
            state,
            mu,
            jump,
        }
    }

    #[test]
    fn a_branch_is_cut_where_it_loses_stability_jumps_or_stops_being_periodic() {
        use State::*;
        let nan = f64::NAN;
        let pts = [
            pt(1000.0, 1.0, Stable, 0.5, false),
            pt(1100.0, 2.0, Stable, 0.8, false),
            // |μ| goes 0.8 → 1.4: crosses 1 a third of the way, at 1133.3 rpm, value 2 + 1/3·1
            pt(1200.0, 3.0, Unstable, 1.4, false),
            pt(1300.0, 5.0, Unstable, 1.2, false),
            // back to stable with no multiplier known: half-way
            pt(1400.0, 4.0, Stable, nan, false),
            // a jump: no line from 1400 to 1500
            pt(1500.0, 0.5, Stable, 0.3, true),
            pt(1600.0, 0.6, Stable, 0.3, false),
            // not periodic: the line stops, and starts again after it
            pt(1700.0, 0.9, QuasiPeriodic, nan, false),
            pt(1800.0, 0.7, Stable, 0.4, false),
            pt(1900.0, 0.8, Stable, 0.4, false),
            // a diverged point (no measure) ends the line, leaving 2100 alone
            pt(2000.0, nan, Other, nan, false),
            pt(2100.0, 0.8, Stable, 0.4, false),
        ];
        let got = pieces(&pts);
        let x = 1100.0 + 100.0 / 3.0;
        let want = [
            Piece {
                points: vec![(1000.0, 1.0), (1100.0, 2.0), (x, 2.0 + 1.0 / 3.0)],
                unstable: false,
            },
            Piece {
                points: vec![
                    (x, 2.0 + 1.0 / 3.0),
                    (1200.0, 3.0),
                    (1300.0, 5.0),
                    (1350.0, 4.5),
                ],
                unstable: true,
            },
            Piece {
                points: vec![(1350.0, 4.5), (1400.0, 4.0)],
                unstable: false,
            },
            Piece {
                points: vec![(1500.0, 0.5), (1600.0, 0.6)],
                unstable: false,
            },
            Piece {
                points: vec![(1800.0, 0.7), (1900.0, 0.8)],
                unstable: false,
            },
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.unstable, w.unstable, "{g:?}");
            assert_eq!(g.points.len(), w.points.len(), "{g:?}");
            for (a, b) in g.points.iter().zip(&w.points) {
                assert!(
                    (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-12,
                    "{g:?} against {w:?}"
                );
            }
        }
        assert_eq!(
            jumps(&pts),
            [Jump {
                speed: 1450.0,
                from: 4.0,
                to: 0.5
            }]
        );
    }

    #[test]
    fn a_single_point_or_an_unjoined_branch_makes_no_line() {
        use State::*;
        assert!(pieces(&[pt(1.0, 1.0, Stable, 0.5, false)]).is_empty());
        assert!(pieces(&[]).is_empty());
        let chaos = [
            pt(1.0, 1.0, Chaotic, f64::NAN, false),
            pt(2.0, 1.0, NotSettled, f64::NAN, false),
        ];
        assert!(pieces(&chaos).is_empty());
        // a jump onto a point with no measure is no arrow
        assert!(jumps(&[
            pt(1.0, 1.0, Stable, 0.5, false),
            pt(2.0, f64::NAN, Other, f64::NAN, true)
        ])
        .is_empty());
    }
}
