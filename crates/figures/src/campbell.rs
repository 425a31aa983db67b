//! The Campbell diagram of `sweep campbell`: natural frequencies \[Hz\] against shaft speed
//! \[rpm\], the shaft-order lines from the origin, the operating speed with a ±10 % band, and
//! a dot at every critical speed, as `DIR/campbell.png` and `.svg`.
//!
//! The modes of the linearisation are flat (no speed-dependent term), so a mode is a
//! horizontal line labelled at the right edge. The mesh orders reach kilohertz where the
//! shaft orders cross the low torsion and support modes, so when the shaft orders end below
//! half of the frequency axis a second panel below zooms onto them ([`axis_limits`]).

use std::path::{Path, PathBuf};

use drivesweep_model::orders::Order;
use drivesweep_sweep::{Campbell, ModeLine, OrderLine};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::style::{axis_ticks, viridis, PALETTE};

/// Figure size in pixels (PNG) and user units (SVG).
pub const CAMPBELL_SIZE: (u32, u32) = (1100, 1000);

/// Most modes drawn on the full-range panel (the lowest ones).
pub const MAX_MODES_SHOWN: usize = 10;

/// Half-width of the band around the operating speed \[-\] (±10 %).
pub const BAND: f64 = 0.10;

/// Font height of the mode labels \[px\].
const LABEL_FONT: u32 = 13;

/// Width of the room right of a panel for the mode labels \[px\].
const LABEL_ROOM: u32 = 250;

/// A panel's chart: shaft speed \[rpm\] across, frequency \[Hz\] up.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The response drawn on the crossings: the signal's name and unit (the values are in
/// [`drivesweep_sweep::CriticalSpeed::response`]).
#[derive(Debug, Clone, Copy)]
pub struct ResponseLegend<'a> {
    /// Signal name, e.g. `support_accel_y`.
    pub signal: &'a str,
    /// Its unit, e.g. `m/s²`.
    pub unit: &'a str,
}

/// The frequency-axis limits \[Hz\]: the full panel's, and the zoom panel's when there is one.
///
/// Full panel: up to the highest order line's frequency at HI, max(k)·HI/60, but at most a
/// little above the [`MAX_MODES_SHOWN`]-th lowest elastic mode when more modes lie below that
/// line. Zoom: up to the highest non-mesh order line at HI (1×, 2×, `fluct`…), when that is
/// below half of the full panel's limit.
pub fn axis_limits(d: &Campbell) -> (f64, Option<f64>) {
    let hi = d.range.hi_rpm;
    let top = |lines: &mut dyn Iterator<Item = &OrderLine>| {
        lines
            .map(|o| o.frequency_hz(hi))
            .filter(|f| f.is_finite())
            .fold(0.0f64, f64::max)
    };
    let mut fline = top(&mut d.orders.iter());
    if fline <= 0.0 {
        // no order line: the lowest modes
        fline = d.modes.iter().map(|m| m.frequency_hz).fold(1.0, f64::max);
    }
    let below: Vec<f64> = d
        .modes
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|f| *f <= fline)
        .collect();
    let full = if below.len() > MAX_MODES_SHOWN {
        let last = below[MAX_MODES_SHOWN - 1];
        let next = below[MAX_MODES_SHOWN];
        (last * 1.08).min(0.5 * (last + next)).max(last * 1.01)
    } else {
        fline
    };
    let shaft = top(&mut d
        .orders
        .iter()
        .filter(|o| !matches!(o.order, Order::Mesh(_))));
    let zoom = (shaft > 0.0 && shaft < 0.5 * full).then_some(shaft);
    (full, zoom)
}

/// An order line's label: `2×`, `fluct (2×)`, `mesh (10×)`, `2mesh (20×)`.
pub fn order_label(o: &OrderLine) -> String {
    match o.order {
        Order::Shaft(k) => format!("{k}×"),
        _ => format!("{} ({}×)", o.order.text(), trim(o.value)),
    }
}

/// A number without trailing zeros (at most 3 decimals).
fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Vertical pixel positions for labels wanted at `want` (any order), at least `gap` apart:
/// each label is pushed up (towards smaller y) past the one below it; a label pushed more than
/// `3·gap` from where it belongs is dropped (`None`), and so is one pushed above `top`.
pub fn stagger(want: &[i32], gap: i32, top: i32) -> Vec<Option<i32>> {
    let mut order: Vec<usize> = (0..want.len()).collect();
    // from the bottom of the figure (largest y) up
    order.sort_by(|&a, &b| want[b].cmp(&want[a]));
    let mut out = vec![None; want.len()];
    let mut last: Option<i32> = None;
    for i in order {
        let y = match last {
            Some(l) => want[i].min(l - gap),
            None => want[i],
        };
        if want[i] - y > 3 * gap || y < top {
            continue;
        }
        out[i] = Some(y);
        last = Some(y);
    }
    out
}

/// Draws the Campbell diagram `d` to `DIR/campbell.png` and `.svg`; `response` when the
/// crossings carry an order amplitude. Returns the two files.
pub fn campbell_figure(
    dir: &Path,
    d: &Campbell,
    response: Option<ResponseLegend<'_>>,
) -> anyhow::Result<Vec<PathBuf>> {
    let (full, zoom) = axis_limits(d);
    let shown = d.modes.iter().filter(|m| m.frequency_hz <= full).count();
    crate::figure!(dir, "campbell", CAMPBELL_SIZE, |root| {
        let (head, body) = root.split_vertically(88);
        head.draw(&Text::new(
            "Campbell diagram: natural frequencies and shaft orders",
            (20, 10),
            ("sans-serif", 22).into_font(),
        ))?;
        let sub = format!(
            "Modes of the linearisation (docs/model.md §8), computed once: no speed-dependent \
             term, so each mode is flat. {shown} of {} elastic modes shown (below {} Hz).",
            d.modes.len(),
            trim_hz(full)
        );
        let sub2 =
            format!(
            "Shaded: operating speed {} rpm ±{:.0} %. Dots: critical speeds (order × rpm / 60 = \
             mode){}.",
            trim(d.operating_rpm),
            100.0 * BAND,
            match response {
                Some(r) => format!(", dot size and colour: {} at the order [{}]", r.signal, r.unit),
                None => String::new(),
            }
        );
        let sub3 = format!(
            "Mode labels closer than the font height are staggered or left out{}.",
            if zoom.is_some() {
                " (see the zoom)"
            } else {
                ""
            }
        );
        for (k, line) in [sub, sub2, sub3].iter().enumerate() {
            head.draw(&Text::new(
                line.as_str(),
                (20, 38 + 16 * k as i32),
                ("sans-serif", 13).into_font().color(&BLACK.mix(0.75)),
            ))?;
        }
        match zoom {
            Some(z) => {
                let (top, bottom) =
                    body.split_vertically((body.dim_in_pixel().1 as f64 * 0.45) as u32);
                panel(&top, &root, d, full, "all orders", response)?;
                panel(&bottom, &root, d, z, "shaft orders (zoom)", response)?;
            }
            None => panel(&body, &root, d, full, "", response)?,
        }
        Ok(())
    })
}

/// One panel of the diagram, frequencies 0 to `fmax` \[Hz\]; labels outside the plot are drawn
/// on `root` (absolute pixels).
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    root: &DrawingArea<DB, Shift>,
    d: &Campbell,
    fmax: f64,
    title: &str,
    response: Option<ResponseLegend<'_>>,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let hi = d.range.hi_rpm;
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(8)
        .margin_right(LABEL_ROOM)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..hi, 0.0..fmax)?;
    c.configure_mesh()
        .x_desc("shaft speed [rpm]")
        .y_desc("frequency [Hz]")
        .x_label_formatter(&axis_ticks(0.0, hi))
        .y_label_formatter(&axis_ticks(0.0, fmax))
        .label_style(("sans-serif", 13))
        .light_line_style(BLACK.mix(0.04))
        .draw()?;
    speed_marks(&mut c, d, fmax)?;
    // modes: flat lines
    let modes: Vec<_> = d.modes.iter().filter(|m| m.frequency_hz <= fmax).collect();
    for m in &modes {
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, m.frequency_hz), (hi, m.frequency_hz)],
            BLACK.mix(0.55).stroke_width(1),
        )))?;
    }
    order_lines(&mut c, d, fmax)?;
    let rmax = critical_speeds(&mut c, d, fmax, response)?;
    mode_labels(&c, root, &modes, hi, fmax)?;
    if let (Some(r), true) = (response, rmax > 0.0) {
        c.draw_series(std::iter::once(Text::new(
            format!(
                "largest dot: {} {}",
                if (1e-2..1e4).contains(&rmax) {
                    format!("{rmax:.3}")
                } else {
                    format!("{rmax:.3e}")
                },
                r.unit
            ),
            (hi * 0.01, fmax * 0.98),
            TextStyle::from(("sans-serif", 12).into_font()).pos(Pos::new(HPos::Left, VPos::Top)),
        )))?;
    }
    Ok(())
}

/// The speeds marked on a panel: the range below LO (not searched) shaded, and the operating
/// speed \[rpm\] dashed, with its ±[`BAND`] band shaded and labelled.
fn speed_marks<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    d: &Campbell,
    fmax: f64,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let hi = d.range.hi_rpm;
    // below LO: not searched
    if d.range.lo_rpm > 0.0 {
        c.draw_series(std::iter::once(Rectangle::new(
            [(0.0, 0.0), (d.range.lo_rpm, fmax)],
            BLACK.mix(0.06).filled(),
        )))?;
    }
    // the operating speed and its band
    let op = d.operating_rpm;
    if op > 0.0 {
        let (a, b) = ((1.0 - BAND) * op, ((1.0 + BAND) * op).min(hi));
        if a < hi {
            c.draw_series(std::iter::once(Rectangle::new(
                [(a, 0.0), (b, fmax)],
                RGBColor(255, 165, 0).mix(0.18).filled(),
            )))?;
        }
        if op <= hi {
            c.draw_series(DashedLineSeries::new(
                [(op, 0.0), (op, fmax)],
                6,
                4,
                RGBColor(200, 110, 0).stroke_width(2),
            ))?;
            c.draw_series(std::iter::once(Text::new(
                format!("{} rpm ±{:.0} %", trim(op), 100.0 * BAND),
                (b + 0.005 * hi, fmax),
                TextStyle::from(("sans-serif", 12).into_font())
                    .color(&RGBColor(160, 90, 0))
                    .pos(Pos::new(HPos::Left, VPos::Top)),
            )))?;
        }
    }
    Ok(())
}

/// The order lines of a panel, from the origin to the top or the right edge: f = k·rpm/60
/// \[Hz\]; lines of equal value k drawn once, labelled together (`2× = fluct (2×)`).
fn order_lines<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    d: &Campbell,
    fmax: f64,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let hi = d.range.hi_rpm;
    let mut groups: Vec<(f64, Vec<String>)> = Vec::new();
    for o in d.orders.iter().filter(|o| o.value > 0.0) {
        match groups.iter_mut().find(|g| g.0 == o.value) {
            Some(g) => g.1.push(order_label(o)),
            None => groups.push((o.value, vec![order_label(o)])),
        }
    }
    for (j, (k, names)) in groups.iter().enumerate() {
        let col = PALETTE[j % PALETTE.len()];
        let f_hi = k * hi / 60.0;
        let end = if f_hi <= fmax {
            (hi, f_hi)
        } else {
            (60.0 * fmax / k, fmax)
        };
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), end],
            col.stroke_width(2),
        )))?;
        // the label inside the plot, just before the line leaves it
        let at = if f_hi <= fmax {
            (end.0 * 0.97, end.1 * 0.97)
        } else {
            (end.0 - 0.012 * hi, end.1 * 0.985)
        };
        c.draw_series(std::iter::once(Text::new(
            names.join(" = "),
            at,
            TextStyle::from(("sans-serif", 13).into_font())
                .color(&col)
                .pos(Pos::new(HPos::Right, VPos::Bottom)),
        )))?;
    }
    Ok(())
}

/// A dot at every critical speed of a panel: sized and coloured by its response when
/// `response` is given (an open circle where there is none), black otherwise. Returns the
/// largest finite response, in the response's unit (0 when there is none).
fn critical_speeds<DB: DrawingBackend>(
    c: &mut Chart<'_, DB>,
    d: &Campbell,
    fmax: f64,
    response: Option<ResponseLegend<'_>>,
) -> anyhow::Result<f64>
where
    DB::ErrorType: 'static,
{
    let rmax = d
        .critical
        .iter()
        .filter_map(|x| x.response)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    for x in d.critical.iter().filter(|x| x.frequency_hz <= fmax) {
        let p = (x.rpm, x.frequency_hz);
        match (response, x.response) {
            (Some(_), Some(v)) if rmax > 0.0 => {
                let u = (v / rmax).clamp(0.0, 1.0);
                let r = (3.0 + 9.0 * u.sqrt()).round() as i32;
                c.draw_series(std::iter::once(Circle::new(p, r, viridis(u).filled())))?;
                c.draw_series(std::iter::once(Circle::new(p, r, BLACK.stroke_width(1))))?;
            }
            (Some(_), _) => {
                // no dataset row within a step: an open circle
                c.draw_series(std::iter::once(Circle::new(p, 4, BLACK.stroke_width(1))))?;
            }
            (None, _) => {
                c.draw_series(std::iter::once(Circle::new(p, 4, BLACK.filled())))?;
            }
        }
    }
    Ok(rmax)
}

/// The labels of the panel's `modes` right of the plot, drawn on `root` (absolute pixels),
/// each joined to its line; staggered ([`stagger`]) when closer than the font height.
fn mode_labels<DB: DrawingBackend>(
    c: &Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    modes: &[&ModeLine],
    hi: f64,
    fmax: f64,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let x_edge = c.backend_coord(&(hi, 0.0)).0;
    let top = c.backend_coord(&(hi, fmax)).1;
    let want: Vec<i32> = modes
        .iter()
        .map(|m| c.backend_coord(&(hi, m.frequency_hz)).1)
        .collect();
    let placed = stagger(&want, LABEL_FONT as i32 + 1, top - LABEL_FONT as i32 / 2);
    let style = TextStyle::from(("sans-serif", LABEL_FONT).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center));
    for ((m, y0), y) in modes.iter().zip(&want).zip(&placed) {
        let Some(y) = *y else { continue };
        root.draw(&PathElement::new(
            vec![(x_edge, *y0), (x_edge + 8, y)],
            BLACK.mix(0.5).stroke_width(1),
        ))?;
        root.draw(&Text::new(
            format!(
                "{} Hz  {} (mode {})",
                trim_hz(m.frequency_hz),
                m.label,
                m.mode
            ),
            (x_edge + 11, y),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// A frequency with one decimal below 1000 Hz, none above.
fn trim_hz(f: f64) -> String {
    if f < 1000.0 {
        format!("{f:.1}")
    } else {
        format!("{f:.0}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_stay_a_font_height_apart_or_are_dropped() {
        // two modes at one frequency (the support's), one close by, one far
        let want = [500, 500, 495, 300];
        let got = stagger(&want, 14, 0);
        assert_eq!(got, [Some(500), Some(486), Some(472), Some(300)]);
        // a pile of labels: the ones pushed too far are dropped
        let pile = [400; 6];
        let got = stagger(&pile, 14, 0);
        assert_eq!(got.iter().filter(|y| y.is_some()).count(), 4);
        let mut ys: Vec<i32> = got.iter().flatten().copied().collect();
        ys.sort();
        assert!(ys.windows(2).all(|w| w[1] - w[0] >= 14));
        // nothing above the top
        assert_eq!(stagger(&[10, 10], 14, 0), [Some(10), None]);
    }
}
