//! Order figures, the way driveline NVH is read: order cuts (an order's amplitude against
//! shaft speed, logarithmic, one line per order, critical speeds marked) and order colormaps
//! (shaft speed against order, amplitude as colour), from a speed sweep's order columns or from
//! a run-up's order tracking.

use std::path::{Path, PathBuf};

use anyhow::bail;
use drivesweep_model::{Order, OrderList};
use drivesweep_sweep::track;
use drivesweep_sweep::{attach_response, campbell, Campbell, SpeedRange};
use drivesweep_sweep::{
    base_params, f64_col, for_each_dataset_batch, get, order_columns, read_sweep_yaml,
    read_timeseries, OrderColumn,
};
use plotters::prelude::*;
use serde_json::Value;

use crate::campbell::ResponseLegend;
use crate::figure;
use crate::style::{axis_ticks, range, tick, viridis, PALETTE};

/// A critical speed to mark on an order cut: its speed \[rpm\], the order it belongs to (a
/// multiple of the shaft speed) and its label (e.g. `2× · driveline torsion 2, 47.1 Hz`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Speed \[rpm\].
    pub rpm: f64,
    /// The order's value \[-\].
    pub order: f64,
    /// Label.
    pub label: String,
}

/// One line of an order cut: its legend, the order's value, and an amplitude per speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// Legend, e.g. `2×` or `mesh (10×)`.
    pub name: String,
    /// The order's value \[-\].
    pub order: f64,
    /// Amplitude at each speed, in the signal's unit (NaN where missing).
    pub values: Vec<f64>,
}

/// The positive, finite extent of `values` on a log axis, padded by a factor of 2; `None` when
/// no value is positive.
fn log_extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    (lo <= hi).then(|| (lo / 2.0, hi * 2.0))
}

/// Draws an order cut to `dir/stem.{png,svg}`: every cut against `rpm` on a logarithmic
/// amplitude axis (at most 8 decades below the largest amplitude, so rounding residues of
/// orders nothing excites stay off the plot), with each mark drawn as a dashed line and labelled.
pub fn order_cuts(
    dir: &Path,
    stem: &str,
    title: &str,
    amplitude_label: &str,
    rpm: &[f64],
    cuts: &[Cut],
    marks: &[Mark],
) -> anyhow::Result<Vec<PathBuf>> {
    let (x0, x1) = range(rpm.iter().copied());
    let (mut y0, y1) =
        log_extent(cuts.iter().flat_map(|c| c.values.iter().copied())).unwrap_or((1e-12, 1.0));
    y0 = y0.max(y1 * 1e-8);
    figure!(dir, stem, (1100, 700), |root| {
        let root = root.titled(title, ("sans-serif", 19))?;
        let mut c = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
        c.configure_mesh()
            .x_desc("shaft speed [rpm]")
            .y_desc(amplitude_label)
            .x_label_formatter(&axis_ticks(x0, x1))
            .y_label_formatter(&|v| tick(v))
            .label_style(("sans-serif", 14))
            .draw()?;
        for (k, m) in marks.iter().enumerate() {
            if m.rpm < x0 || m.rpm > x1 {
                continue;
            }
            let colour = cuts
                .iter()
                .position(|c| (c.order - m.order).abs() < 1e-9)
                .map_or(BLACK.mix(0.5), |i| PALETTE[i % PALETTE.len()].mix(0.7));
            let n = 24;
            for s in 0..n {
                if s % 2 == 0 {
                    let f = |u: f64| y0 * (y1 / y0).powf(u);
                    c.draw_series(std::iter::once(PathElement::new(
                        vec![
                            (m.rpm, f(s as f64 / n as f64)),
                            (m.rpm, f((s + 1) as f64 / n as f64)),
                        ],
                        colour.stroke_width(1),
                    )))?;
                }
            }
            // labels stacked from the top so neighbouring marks do not overprint
            let y = y1 / (1.6f64).powi(1 + (k % 6) as i32);
            c.draw_series(std::iter::once(Text::new(
                m.label.clone(),
                (m.rpm, y),
                ("sans-serif", 12).into_font().color(&colour),
            )))?;
        }
        for (i, cut) in cuts.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = rpm
                .iter()
                .copied()
                .zip(cut.values.iter().map(|v| v.max(y0)))
                .filter(|(_, v)| v.is_finite())
                .collect();
            c.draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(cut.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .draw()?;
        Ok(())
    })
}

/// Draws an order colormap to `dir/stem.{png,svg}`: a cell per (speed, order) coloured by
/// log10 of `amplitude[i][m]` (speed `rpm[i]`, order `orders[m]`), over the 4 decades below the
/// largest amplitude; the colour scale is written in the subtitle.
pub fn order_map(
    dir: &Path,
    stem: &str,
    title: &str,
    unit: &str,
    rpm: &[f64],
    orders: &[f64],
    amplitude: &[Vec<f64>],
) -> anyhow::Result<Vec<PathBuf>> {
    let hi = amplitude
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(1e-300);
    let (l1, l0) = (hi.log10(), hi.log10() - 4.0);
    let edges = |v: &[f64]| -> Vec<(f64, f64)> {
        (0..v.len())
            .map(|i| {
                let left = if i == 0 {
                    v[0] - 0.5 * v.get(1).map_or(1.0, |n| n - v[0])
                } else {
                    0.5 * (v[i - 1] + v[i])
                };
                let right = if i + 1 == v.len() {
                    v[i] + 0.5 * if i > 0 { v[i] - v[i - 1] } else { 1.0 }
                } else {
                    0.5 * (v[i] + v[i + 1])
                };
                (left, right)
            })
            .collect()
    };
    let half = 0.5
        * orders
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|g| *g > 0.0)
            .fold(1.0f64, f64::min);
    let ye: Vec<(f64, f64)> = orders.iter().map(|k| (k - half, k + half)).collect();
    let xe = edges(rpm);
    let (x0, x1) = (xe[0].0, xe[xe.len() - 1].1);
    let (y0, y1) = (ye[0].0, ye[ye.len() - 1].1);
    figure!(dir, stem, (1100, 700), |root| {
        let root = root.titled(title, ("sans-serif", 19))?;
        let (top, body) = root.split_vertically(26);
        top.draw(&Text::new(
            format!(
                "colour: log10 of the amplitude [{unit}], dark {} … light {} (4 decades)",
                tick(&10f64.powf(l0)),
                tick(&hi)
            ),
            (60, 4),
            ("sans-serif", 14),
        ))?;
        let mut c = ChartBuilder::on(&body)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .disable_mesh()
            .x_desc("shaft speed [rpm]")
            .y_desc("order [× shaft speed]")
            .x_label_formatter(&axis_ticks(x0, x1))
            .y_label_formatter(&axis_ticks(y0, y1))
            .label_style(("sans-serif", 14))
            .draw()?;
        let mut cells = Vec::with_capacity(rpm.len() * orders.len());
        for (i, row) in amplitude.iter().enumerate() {
            for (m, v) in row.iter().enumerate() {
                let colour = if v.is_finite() && *v > 0.0 {
                    viridis(((v.log10() - l0) / (l1 - l0)).clamp(0.0, 1.0))
                } else {
                    viridis(0.0)
                };
                cells.push(Rectangle::new(
                    [(xe[i].0, ye[m].0), (xe[i].1, ye[m].1)],
                    colour.filled(),
                ));
            }
        }
        c.draw_series(cells)?;
        Ok(())
    })
}

/// Signals whose orders the speed-sweep figures show (names of
/// `drivesweep_model::orders::SIGNALS`), with their titles.
const SWEEP_SIGNALS: [(&str, &str); 3] = [
    ("support_accel_y", "support acceleration y''m"),
    ("pinion_torsion", "pinion torsion θP − Ω·t"),
    ("mesh_force", "mesh force Fn"),
];

/// `2×`, `1.5×`, or `mesh (10×)` for a named order.
fn order_name(text: &str, value: f64) -> String {
    if text.parse::<f64>().is_ok() {
        format!("{}×", tick(&value))
    } else {
        format!("{text} ({}×)", tick(&value))
    }
}

/// The Campbell analysis of `p`'s modes for `orders` over [lo, hi] rpm (sampled every `step`).
fn campbell_of(
    p: &drivesweep_model::Params,
    orders: &OrderList,
    lo: f64,
    hi: f64,
    step: f64,
) -> anyhow::Result<Campbell> {
    let modes = drivesweep_model::modes(p)?;
    let range = SpeedRange {
        lo_rpm: lo,
        hi_rpm: hi.max(lo * (1.0 + 1e-9)),
        step_rpm: step.max(1e-9),
    };
    Ok(campbell(p, &modes, orders, range))
}

/// The critical speeds of a Campbell analysis as marks, labelled `2×·47 Hz`.
fn critical_marks(c: &Campbell) -> Vec<Mark> {
    c.critical
        .iter()
        .map(|c| Mark {
            rpm: c.rpm,
            order: c.order_value,
            label: format!("{}×·{:.0} Hz", tick(&c.order_value), c.frequency_hz),
        })
        .collect()
}

/// A speed sweep's order figures (its only variable `speed_rpm`): the base design's Campbell
/// diagram with each crossing sized by the support acceleration's order amplitude there
/// (`campbell`), and for the support acceleration, the pinion torsion and the mesh force, the
/// order cuts with the critical speeds marked (`order-cuts-<signal>`) and the order colormap
/// (`order-map-<signal>`).
/// Nothing when the dataset has no order columns.
pub fn speed_sweep_figures(dir: &Path, figures: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let cols: Vec<OrderColumn> = order_columns(dir)?;
    if cols.is_empty() {
        return Ok(Vec::new());
    }
    let base = base_params(&read_sweep_yaml(dir)?)?;
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    for_each_dataset_batch(dir, "order figures", |b| {
        let speed = f64_col(b, "speed_rpm")?;
        let vals = cols
            .iter()
            .map(|c| f64_col(b, &c.name))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for i in 0..b.num_rows() {
            rows.push((get(speed, i), vals.iter().map(|a| get(a, i)).collect()));
        }
        Ok(())
    })?;
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    if rows.len() < 2 {
        return Ok(Vec::new());
    }
    let rpm: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let mut texts: Vec<String> = Vec::new();
    for c in &cols {
        if !texts.contains(&c.order) {
            texts.push(c.order.clone());
        }
    }
    let orders = OrderList::parse(&texts).map_err(anyhow::Error::msg)?;
    let (lo, hi) = (rpm[0], rpm[rpm.len() - 1]);
    let mut camp = campbell_of(&base, &orders, lo, hi, (hi - lo) / (rpm.len() - 1) as f64)?;
    let marks = critical_marks(&camp);
    // the Campbell diagram, each crossing marked by the support's response there
    let response = attach_response(&mut camp.critical, dir, "support_accel_y")?;
    let mut out = crate::campbell::campbell_figure(
        figures,
        &camp,
        Some(ResponseLegend {
            signal: response.signal,
            unit: response.unit,
        }),
    )?;
    for (sig, what) in SWEEP_SIGNALS {
        let mine: Vec<(usize, &OrderColumn)> = cols
            .iter()
            .enumerate()
            .filter(|(_, c)| c.signal == sig && c.order_value.is_some())
            .collect();
        let Some(unit) = mine.first().map(|(_, c)| c.unit.clone()) else {
            continue;
        };
        let cuts: Vec<Cut> = mine
            .iter()
            .map(|(j, c)| Cut {
                name: order_name(&c.order, c.order_value.unwrap_or(f64::NAN)),
                order: c.order_value.unwrap_or(f64::NAN),
                values: rows.iter().map(|r| r.1[*j]).collect(),
            })
            .collect();
        out.extend(order_cuts(
            figures,
            &format!("order-cuts-{sig}"),
            &format!("Order cuts of the {what}: steady state at each speed (dashed: critical speeds of the Campbell analysis)"),
            &format!("order amplitude [{unit}]"),
            &rpm,
            &cuts,
            &marks,
        )?);
        // the colormap: one row per distinct order value, ascending
        let mut by_value: Vec<(f64, usize)> = Vec::new();
        for (j, c) in &mine {
            let v = c.order_value.unwrap_or(f64::NAN);
            if !by_value.iter().any(|(w, _)| (w - v).abs() < 1e-9) {
                by_value.push((v, *j));
            }
        }
        by_value.sort_by(|a, b| a.0.total_cmp(&b.0));
        let ks: Vec<f64> = by_value.iter().map(|b| b.0).collect();
        let amp: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| by_value.iter().map(|(_, j)| r.1[*j]).collect())
            .collect();
        out.extend(order_map(
            figures,
            &format!("order-map-{sig}"),
            &format!("Order map of the {what}: the sweep's orders at each speed"),
            &unit,
            &rpm,
            &ks,
            &amp,
        )?);
    }
    Ok(out)
}

/// Revolutions per block of a run-up's order tracking (order resolution 1/8).
pub const TRACK_REVS: usize = 8;

/// A run-up's figures (`sweep simulate --out` of a case with `runup_rate_rpm_per_s` > 0):
/// for the support acceleration and the mesh force, the order-tracked colormap
/// (`runup-order-map-<signal>`: short-time order spectra against the instantaneous shaft
/// speed) and the order cuts of orders 1, 2, 4, the ripple order, the mesh order and twice it
/// (`runup-order-cuts-<signal>`), critical speeds marked.
pub fn runup_figures(dir: &Path, figures: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let wanted = ["theta1_rad", "support_accel_y_ms2", "mesh_force_n"];
    let (t, data, units, params) = read_timeseries(&dir.join("timeseries.parquet"), &wanted)?;
    let mut p = drivesweep_model::Params::default();
    if let Value::Object(m) = &params {
        for (name, v) in m {
            if let Some(v) = v.as_f64() {
                let _ = p.set(name, v);
            }
        }
    }
    let orders = OrderList::default();
    let ks: Vec<f64> = orders
        .orders()
        .iter()
        .map(|o| o.value_of(p.fluct_order, p.pinion_teeth))
        .collect();
    let max_order = 1.25 * ks.iter().copied().fold(0.0, f64::max);
    let mut out = Vec::new();
    for (k, (stem, what)) in [
        ("support_accel_y", "support acceleration y''m"),
        ("mesh_force", "mesh force Fn"),
    ]
    .into_iter()
    .enumerate()
    {
        let Some(tr) = track(&t, &data[0], &data[k + 1], TRACK_REVS, max_order) else {
            bail!(
                "{}: the run-up spans less than {TRACK_REVS} shaft revolutions, or its shaft angle does not increase",
                dir.display()
            );
        };
        let (lo, hi) = (tr.rpm[0], tr.rpm[tr.rpm.len() - 1]);
        let marks = critical_marks(&campbell_of(&p, &orders, lo.min(hi), hi.max(lo), 10.0)?);
        let unit = &units[k + 1];
        let cuts: Vec<Cut> = orders
            .orders()
            .iter()
            .zip(&ks)
            .filter(|(o, _)| **o != Order::Fluct || (p.fluct_order - 2.0).abs() > 1e-9)
            .map(|(o, kv)| Cut {
                name: order_name(&o.text(), *kv),
                order: *kv,
                values: tr.cut(*kv),
            })
            .collect();
        out.extend(order_cuts(
            figures,
            &format!("runup-order-cuts-{stem}"),
            &format!(
                "Run-up order cuts of the {what}: {} → {} rpm at {} rpm/s (order tracking, {TRACK_REVS}-revolution blocks)",
                tick(&p.runup_start_rpm),
                tick(&p.runup_end_rpm),
                tick(&p.runup_rate_rpm_per_s)
            ),
            &format!("order amplitude [{unit}]"),
            &tr.rpm,
            &cuts,
            &marks,
        )?);
        out.extend(order_map(
            figures,
            &format!("runup-order-map-{stem}"),
            &format!("Run-up order map of the {what}: order spectra against the instantaneous shaft speed"),
            unit,
            &tr.rpm,
            &tr.orders,
            &tr.amplitude,
        )?);
    }
    Ok(out)
}
