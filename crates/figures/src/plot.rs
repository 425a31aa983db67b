//! Figures of a result folder, as PNG and SVG in `DIR/figures/`.
//!
//! [`plot`] detects what the folder holds — a `sweep simulate --out` folder
//! (`timeseries.parquet` + `measures.json`), a sweep dataset (`sweep.yaml` +
//! `points/part-*.parquet`), or an optimisation (`best.json` + `points/generations.parquet`) —
//! see [`ResultKind`].
//! Every figure is drawn once per backend through the [`crate::figure!`] macro, so the PNG and the
//! SVG cannot drift apart. Large datasets are read in record batches and aggregated; nothing
//! is loaded whole, except the few columns of a speed sweep's rows that the response curve,
//! the bifurcation diagram and the instability chart need ([`crate::paths`]).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};
use drivesweep_sweep::amplitude_spectrum;
use drivesweep_sweep::{aggregate_sweep, check_measure, MainEffect, SweepAggregate, BINS};
use drivesweep_sweep::{detect, label, points_dir, ResultKind, GENERATIONS_FILE};
use drivesweep_sweep::{
    fitness_history, objective_rows, read_json, read_timeseries, timeseries_params,
};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

use crate::figure;
use crate::style::{axis_ticks, extent, range, tick, viridis, PALETTE};

/// Largest number of points in a scatter-matrix (a deterministic subsample of the rest).
pub const SCATTER_POINTS: u64 = 5_000;

/// Figure size in pixels (PNG) and user units (SVG).
pub const SIZE: (u32, u32) = (1000, 700);

/// Writes every figure of `dir` into `dir/figures/`; returns the files written.
pub fn plot(dir: &Path, measure: Option<&str>) -> anyhow::Result<Vec<PathBuf>> {
    let kind = detect(dir)?;
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    match kind {
        ResultKind::Simulation => plot_simulation(dir, &figures),
        ResultKind::Sweep => plot_sweep(dir, &figures, measure),
        ResultKind::Optimization => plot_optimization(dir, &figures),
    }
}

/// One time history: name, unit, (t, value) samples.
struct Trace {
    name: String,
    unit: String,
    t: Vec<f64>,
    v: Vec<f64>,
}

/// A number from the parameters JSON.
fn param(params: &Value, name: &str) -> anyhow::Result<f64> {
    params[name]
        .as_f64()
        .ok_or_else(|| anyhow!("timeseries.parquet metadata: parameter `{name}` missing"))
}

/// Draws time histories stacked in one figure.
fn time_figure(
    figures: &Path,
    stem: &str,
    title: &str,
    traces: &[Trace],
) -> anyhow::Result<Vec<PathBuf>> {
    figure!(figures, stem, SIZE, |root| {
        let root = root.titled(title, ("sans-serif", 20))?;
        let panels = root.split_evenly((traces.len(), 1));
        for (k, (tr, area)) in traces.iter().zip(panels.iter()).enumerate() {
            let (t0, t1) = (tr.t[0], *tr.t.last().unwrap_or(&tr.t[0]));
            let (lo, hi) = range(tr.v.iter().copied());
            let mut c = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1.max(t0 + 1e-9), lo..hi)?;
            c.configure_mesh()
                .x_desc("time t [s]")
                .y_desc(label(&tr.name, &tr.unit))
                .x_label_formatter(&axis_ticks(t0, t1))
                .y_label_formatter(&axis_ticks(lo, hi))
                .label_style(("sans-serif", 13))
                .draw()?;
            c.draw_series(LineSeries::new(
                tr.t.iter().copied().zip(tr.v.iter().copied()),
                PALETTE[k % PALETTE.len()].stroke_width(1),
            ))?;
        }
        Ok(())
    })
}

/// `sweep simulate --out` folder: time histories of the window and their spectra.
fn plot_simulation(dir: &Path, figures: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let params = timeseries_params(&dir.join("timeseries.parquet"))?;
    if param(&params, "runup_rate_rpm_per_s").unwrap_or(0.0) > 0.0 {
        return crate::orders::runup_figures(dir, figures);
    }
    let cols = [
        "support_accel_y_ms2",
        "support_accel_z_ms2",
        "theta_p_rad",
        "mesh_force_n",
    ];
    let (t, data, units, params) = read_timeseries(&dir.join("timeseries.parquet"), &cols)?;
    let speed_rpm = param(&params, "speed_rpm")?;
    // the periodic mode writes the window only, from t = 0; the fixed mode every step
    let periodic = param(&params, "periodic_steady_state").unwrap_or(0.0) != 0.0;
    let settle = if periodic {
        0.0
    } else {
        param(&params, "settle_s").unwrap_or(0.0)
    };
    let teeth = param(&params, "pinion_teeth")?;
    let omega = speed_rpm * std::f64::consts::PI / 30.0;
    // the measurement window (the settling is transient)
    let first = t.iter().position(|&x| x >= settle - 1e-12).unwrap_or(0);
    let win = |v: &[f64]| v[first..].to_vec();
    let tw = win(&t);
    if tw.len() < 4 {
        bail!("{}: fewer than 4 samples in the window", dir.display());
    }
    let torsion: Vec<f64> = data[2][first..]
        .iter()
        .zip(&tw)
        .map(|(th, t)| (th - omega * t).to_degrees())
        .collect();
    let mk = |name: &str, unit: &str, v: Vec<f64>| Trace {
        name: name.into(),
        unit: unit.into(),
        t: tw.clone(),
        v,
    };
    let accel = [
        mk("support acceleration y''m", &units[0], win(&data[0])),
        mk("support acceleration z''m", &units[1], win(&data[1])),
    ];
    let drive = [
        mk("pinion torsion θP − Ω·t", "°", torsion),
        mk("mesh force Fn", &units[3], win(&data[3])),
    ];
    let mut out = time_figure(
        figures,
        "support-acceleration",
        &format!("Intermediate-support acceleration ({speed_rpm} rpm)"),
        &accel,
    )?;
    out.extend(time_figure(
        figures,
        "torsion-mesh-force",
        &format!("Pinion torsion and mesh force ({speed_rpm} rpm)"),
        &drive,
    )?);
    // spectra
    let dt = (tw[tw.len() - 1] - tw[0]) / (tw.len() - 1) as f64;
    let shaft_hz = speed_rpm / 60.0;
    let mesh_hz = teeth * shaft_hz;
    let fmax = (2.5 * mesh_hz).min(0.5 / dt);
    let traces: Vec<&Trace> = accel.iter().chain(drive.iter()).collect();
    out.extend(figure!(figures, "spectra", (1000, 900), |root| {
        let root = root.titled(
            &format!(
                "Amplitude spectra; shaft order 1× = {shaft_hz:.2} Hz, mesh order {teeth}× = {mesh_hz:.1} Hz"
            ),
            ("sans-serif", 18),
        )?;
        let panels = root.split_evenly((traces.len(), 1));
        for (k, (tr, area)) in traces.iter().zip(panels.iter()).enumerate() {
            let (f, a) = amplitude_spectrum(&tr.v, dt);
            let pts: Vec<(f64, f64)> = f
                .iter()
                .copied()
                .zip(a.iter().copied())
                .filter(|(f, _)| *f <= fmax)
                .collect();
            let amax = pts.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-30) * 1.1;
            let mut c = ChartBuilder::on(area)
                .margin(6)
                .x_label_area_size(34)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..fmax, 0.0..amax)?;
            c.configure_mesh()
                .x_desc("frequency [Hz]")
                .y_desc(format!("|{}| [{}]", tr.name, tr.unit))
                .x_label_formatter(&axis_ticks(0.0, fmax))
                .y_label_formatter(&axis_ticks(0.0, amax))
                .label_style(("sans-serif", 12))
                .draw()?;
            // shaft orders 1×–4× (grey) and the mesh order and its harmonic (red)
            for (ord, col) in [
                (1.0, BLACK.mix(0.3)),
                (2.0, BLACK.mix(0.3)),
                (3.0, BLACK.mix(0.3)),
                (4.0, BLACK.mix(0.3)),
                (teeth, RED.mix(0.6)),
                (2.0 * teeth, RED.mix(0.6)),
            ] {
                let fx = ord * shaft_hz;
                if fx < fmax {
                    c.draw_series(std::iter::once(PathElement::new(
                        vec![(fx, 0.0), (fx, amax)],
                        col.stroke_width(1),
                    )))?;
                    c.draw_series(std::iter::once(Text::new(
                        format!("{ord}×"),
                        (fx, amax * 0.97),
                        ("sans-serif", 11).into_font().color(&col),
                    )))?;
                }
            }
            c.draw_series(LineSeries::new(pts, PALETTE[k % PALETTE.len()].stroke_width(1)))?;
        }
        Ok(())
    })?);
    Ok(out)
}

/// Grid shape (rows, cols) for `n` panels.
fn grid(n: usize) -> (usize, usize) {
    let cols = n.clamp(1, 3);
    (n.div_ceil(cols).max(1), cols)
}

/// Line-and-points panel of (x, y, e): error bars y ± 2e where e > 0.
fn xy_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    pts: &[(f64, f64, f64)],
    xlabel: &str,
    ylabel: &str,
    color: RGBColor,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = range(pts.iter().map(|p| p.0));
    let (y0, y1) = range(pts.iter().flat_map(|p| [p.1 - 2.0 * p.2, p.1 + 2.0 * p.2]));
    let mut c = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    c.configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&axis_ticks(x0, x1))
        .y_label_formatter(&axis_ticks(y0, y1))
        .label_style(("sans-serif", 12))
        .x_labels(6)
        .y_labels(6)
        .draw()?;
    c.draw_series(
        pts.iter()
            .filter(|p| p.2 > 0.0)
            .map(|&(x, y, e)| ErrorBar::new_vertical(x, y - 2.0 * e, y, y + 2.0 * e, color, 6)),
    )?;
    c.draw_series(LineSeries::new(
        pts.iter().map(|p| (p.0, p.1)),
        color.stroke_width(2),
    ))?;
    c.draw_series(
        pts.iter()
            .map(|&(x, y, _)| Circle::new((x, y), 3, color.filled())),
    )?;
    Ok(())
}

/// `sweep run` dataset: main effects per measure, the scatter-matrix, a run-up curve.
fn plot_sweep(dir: &Path, figures: &Path, measure: Option<&str>) -> anyhow::Result<Vec<PathBuf>> {
    let measure = measure.unwrap_or("reducer_torsion_deg");
    let mi = check_measure(measure)?;
    let agg = aggregate_sweep(dir, SCATTER_POINTS, mi)?;
    if agg.unsettled() > 0 {
        eprintln!(
            "note: {} of {} rows reached no periodic steady state ({}); their measures are left \
             out of the figures",
            agg.unsettled(),
            agg.rows,
            agg.unsettled_words()
        );
    }
    let names = drivesweep_model::MEASURE_NAMES;
    let units = drivesweep_model::MEASURE_UNITS;
    let vars = &agg.variables;
    let binned = agg.effects.iter().any(MainEffect::binned);
    let mut out = Vec::new();
    for m in 0..names.len() {
        let (rows, cols) = grid(vars.len());
        out.extend(figure!(
            figures,
            format!("main-effects-{}", names[m]),
            (400 * cols as u32, 320 * rows as u32 + 40),
            |root| {
                let root = root.titled(
                    &if binned {
                        format!(
                            "Main effects: mean {} over the other variables, in {BINS} bins \
                             (bars: ±2 standard errors of each bin's mean)",
                            names[m]
                        )
                    } else {
                        format!("Main effects: mean {} over the other variables", names[m])
                    },
                    ("sans-serif", 17),
                )?;
                for (k, area) in root.split_evenly((rows, cols)).iter().enumerate() {
                    if let Some(v) = vars.get(k) {
                        let pts = agg.effects[k].means_with_errors(m);
                        xy_panel(
                            area,
                            &pts,
                            &label(&v.name, &v.unit),
                            &label(names[m], units[m]),
                            PALETTE[k % PALETTE.len()],
                        )?;
                    }
                }
                Ok(())
            }
        )?);
    }
    if vars.len() == 1 && vars[0].name == "speed_rpm" {
        out.extend(crate::orders::speed_sweep_figures(dir, figures)?);
        out.extend(figure!(figures, "run-up", (1200, 1100), |root| {
            let root = root.titled(
                "Run-up: every measure against shaft speed",
                ("sans-serif", 18),
            )?;
            for (m, area) in root.split_evenly((4, 3)).iter().enumerate() {
                let pts = agg.effects[0].means_with_errors(m);
                xy_panel(
                    area,
                    &pts,
                    "shaft speed [rpm]",
                    &label(names[m], units[m]),
                    PALETTE[m % PALETTE.len()],
                )?;
            }
            Ok(())
        })?);
    }
    out.extend(speed_figures(dir, figures, measure)?);
    out.extend(scatter_matrix(&agg, figures, measure, mi)?);
    Ok(out)
}

/// The figures of a sweep that varies `speed_rpm` (nothing otherwise): the response curve of
/// `measure` ([`crate::branches`]), the Poincaré bifurcation diagram ([`crate::bifurcation`])
/// and the instability chart ([`crate::stability`]), each only when the dataset has what it
/// needs.
fn speed_figures(dir: &Path, figures: &Path, measure: &str) -> anyhow::Result<Vec<PathBuf>> {
    let Some(rows) = crate::paths::SpeedRows::read(dir, measure)? else {
        return Ok(Vec::new());
    };
    let mut out = crate::branches::response_curve(figures, &rows, measure)?;
    out.extend(crate::bifurcation::bifurcation_diagram(figures, &rows)?);
    out.extend(crate::stability::stability_map(figures, &rows)?);
    Ok(out)
}

/// The report's caption (plain text) of the figure `stem` of a sweep, `None` for a figure
/// without one; `measure` is the measure drawn, `variables` the sweep's varied parameters'
/// names (the instability chart names the one beside `speed_rpm`).
pub fn caption(stem: &str, measure: &str, variables: &[String]) -> Option<String> {
    match stem {
        crate::branches::STEM => Some(crate::branches::caption(measure)),
        crate::bifurcation::STEM => Some(crate::bifurcation::caption()),
        crate::stability::STEM => {
            let other = variables
                .iter()
                .find(|v| v.as_str() != crate::paths::SPEED)
                .map_or("the other variable", String::as_str);
            Some(crate::stability::caption(other))
        }
        _ => None,
    }
}

/// Half the smallest gap between the distinct `levels` (for a level's cell), or 5 % of the
/// value when there is one level.
fn half_gap(levels: &[f64]) -> f64 {
    let mut v: Vec<f64> = levels.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let gap = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|g| *g > 0.0)
        .fold(f64::INFINITY, f64::min);
    if gap.is_finite() {
        0.5 * gap
    } else {
        v.first().map_or(0.5, |x| 0.05 * x.abs().max(1e-12))
    }
}

/// The scatter-matrix coloured by measure `mi`. Random designs: the subsample's points in
/// every panel. Full factorials, whose points fall on one another: each off-diagonal panel is
/// the two-way map of the measure's mean over the other variables at every pair of levels
/// (from every row, not the subsample); the diagonal is the measure against the variable.
fn scatter_matrix(
    agg: &SweepAggregate,
    figures: &Path,
    measure: &str,
    mi: usize,
) -> anyhow::Result<Vec<PathBuf>> {
    let units = drivesweep_model::MEASURE_UNITS;
    let vars = &agg.variables;
    let d = vars.len();
    let factorial = !agg.pair_sums.is_empty();
    let pair_means: Vec<Vec<(f64, f64, f64)>> = agg
        .pair_sums
        .iter()
        .map(|p| p.means(&agg.effects))
        .collect();
    // the colour scale: the cell means of a factorial, the sampled values otherwise
    let (c0, c1) = if factorial {
        extent(pair_means.iter().flatten().map(|c| c.2)).unwrap_or((0.0, 1.0))
    } else {
        extent(agg.sample.iter().map(|s| s.measures[mi])).unwrap_or((0.0, 1.0))
    };
    let colour = |v: f64| {
        if v.is_finite() {
            viridis(if c1 > c0 { (v - c0) / (c1 - c0) } else { 0.5 })
        } else {
            RGBColor(180, 180, 180)
        }
    };
    let title = format!(
        "Scatter-matrix coloured by {}: dark {} … light {}",
        label(measure, units[mi]),
        tick(&c0),
        tick(&c1)
    );
    let mut subtitle = if factorial {
        format!(
            "off the diagonal: its mean over the other variables at each pair of levels; \
             diagonal: {} points",
            agg.sample.len()
        )
    } else {
        format!("{} points; diagonal: the measure itself", agg.sample.len())
    };
    if agg.unsettled() > 0 {
        subtitle.push_str(&format!(
            "; {} rows without a steady state left out (grey)",
            agg.unsettled()
        ));
    }
    // the axis range of variable k: the sampled values, or the levels and their cells
    let var_range = |k: usize| {
        let levels = &agg.effects[k].x;
        match extent(levels.iter().copied()) {
            Some((a, b)) if factorial && b > a => {
                let h = half_gap(levels);
                (a - 1.1 * h, b + 1.1 * h)
            }
            _ if factorial => range(levels.iter().copied()),
            _ => range(agg.sample.iter().map(|s| s.x[k])),
        }
    };
    let side = (260 * d as u32).clamp(640, 1400);
    figure!(figures, "scatter-matrix", (side, side + 56), |root| {
        let root = root.titled(&title, ("sans-serif", 15))?;
        let root = root.titled(&subtitle, ("sans-serif", 12))?;
        let panels = root.split_evenly((d, d));
        for i in 0..d {
            for j in 0..d {
                let area = &panels[i * d + j];
                let (x0, x1) = var_range(j);
                let (y0, y1) = if i == j {
                    range(agg.sample.iter().map(|s| s.measures[mi]))
                } else {
                    var_range(i)
                };
                let mut c = ChartBuilder::on(area)
                    .margin(4)
                    .x_label_area_size(if i + 1 == d { 34 } else { 18 })
                    .y_label_area_size(if j == 0 || (i == 0 && j == 1) { 56 } else { 36 })
                    .build_cartesian_2d(x0..x1, y0..y1)?;
                let (xticks, yticks) = (axis_ticks(x0, x1), axis_ticks(y0, y1));
                let mut mesh = c.configure_mesh();
                mesh.x_labels(4)
                    .y_labels(4)
                    .x_label_formatter(&xticks)
                    .y_label_formatter(&yticks)
                    .label_style(("sans-serif", 10));
                if i + 1 == d {
                    mesh.x_desc(label(&vars[j].name, &vars[j].unit));
                }
                // the first column names each row's variable, but row 0 starts with the
                // diagonal (the measure), so its variable is named on the next panel
                if j == 0 || (i == 0 && j == 1) {
                    mesh.y_desc(if i == j {
                        label(measure, units[mi])
                    } else {
                        label(&vars[i].name, &vars[i].unit)
                    });
                }
                mesh.draw()?;
                if i == j {
                    c.draw_series(agg.sample.iter().map(|s| {
                        let v = s.measures[mi];
                        Circle::new((s.x[j], v), 2, colour(v).filled())
                    }))?;
                } else if factorial {
                    let k = agg
                        .pair_sums
                        .iter()
                        .position(|p| p.vars == (i.min(j), i.max(j)))
                        .expect("every pair is aggregated");
                    let (hx, hy) = (
                        0.9 * half_gap(&agg.effects[j].x),
                        0.9 * half_gap(&agg.effects[i].x),
                    );
                    c.draw_series(pair_means[k].iter().map(|&(a, b, mean)| {
                        // the pair is (min, max) of (i, j); the panel's x is j, y is i
                        let (x, y) = if i < j { (b, a) } else { (a, b) };
                        Rectangle::new([(x - hx, y - hy), (x + hx, y + hy)], colour(mean).filled())
                    }))?;
                } else {
                    c.draw_series(agg.sample.iter().map(|s| {
                        Circle::new((s.x[j], s.x[i]), 2, colour(s.measures[mi]).filled())
                    }))?;
                }
            }
        }
        Ok(())
    })
}

/// `sweep optimize` folder: fitness history (Fig. 12), baseline against optimum (Fig. 13),
/// the Pareto front of NSGA-II.
fn plot_optimization(dir: &Path, figures: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let best = read_json(&dir.join("best.json"))?;
    let mut out = fitness_figure(dir, figures, &best)?;
    out.extend(baseline_figure(figures, &best)?);
    let pareto = dir.join("pareto.parquet");
    if pareto.is_file() {
        out.extend(pareto_figure(dir, figures, &pareto)?);
    }
    Ok(out)
}

/// Fig. 12 of an optimisation folder, `fitness.{png,svg}`: the best and the mean fitness of
/// each generation (relative to the baseline \[-\]) against the generation, from
/// `DIR/points/generations.parquet`; `best` is `DIR/best.json` (its `algorithm` in the title).
fn fitness_figure(dir: &Path, figures: &Path, best: &Value) -> anyhow::Result<Vec<PathBuf>> {
    let algorithm = best["algorithm"].as_str().unwrap_or("?").to_string();
    let hist = fitness_history(&points_dir(dir).join(GENERATIONS_FILE))?;
    figure!(figures, "fitness", SIZE, |root| {
        let finite = |v: f64| v.is_finite();
        let (x0, x1) = range(hist.iter().map(|h| h.0));
        let (y0, y1) = range(hist.iter().flat_map(|h| [h.1, h.2]).filter(|v| finite(*v)));
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!("Fitness against generation ({algorithm})"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        c.configure_mesh()
            .x_desc("generation [-]")
            .y_desc("fitness (relative to the baseline) [-]")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&axis_ticks(y0, y1))
            .label_style(("sans-serif", 14))
            .draw()?;
        let series = [("best", 1usize, PALETTE[1]), ("mean", 2, PALETTE[0])];
        for (name, k, col) in series {
            let pts: Vec<(f64, f64)> = hist
                .iter()
                .map(|h| (h.0, if k == 1 { h.1 } else { h.2 }))
                .filter(|p| p.1.is_finite())
                .collect();
            c.draw_series(LineSeries::new(pts, col.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
        Ok(())
    })
}

/// Fig. 13 of an optimisation folder, `baseline-vs-optimum.{png,svg}`: at each operating point
/// of `best` (`DIR/best.json`), every measure of the optimum and of the baseline divided by its
/// baseline value \[-\], one panel per operating point.
fn baseline_figure(figures: &Path, best: &Value) -> anyhow::Result<Vec<PathBuf>> {
    let ops = best["baseline"]["measures"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let names = drivesweep_model::MEASURE_NAMES;
    let ratios: Vec<Vec<(usize, f64, f64, f64)>> = ops
        .iter()
        .enumerate()
        .map(|(k, base)| {
            let opt = &best["best"]["measures"][k];
            names
                .iter()
                .enumerate()
                .filter_map(|(m, n)| {
                    let (b, o) = (base[n].as_f64()?, opt[n].as_f64()?);
                    (b != 0.0 && b.is_finite() && o.is_finite()).then_some((m, o / b, b, o))
                })
                .collect()
        })
        .collect();
    let n_ops = ratios.len().max(1);
    figure!(
        figures,
        "baseline-vs-optimum",
        (1100, 520 * n_ops as u32),
        |root| {
            for (k, area) in root.split_evenly((n_ops, 1)).iter().enumerate() {
                let Some(r) = ratios.get(k) else { continue };
                let xmax = r.iter().map(|x| x.1).fold(1.0f64, f64::max) * 1.7;
                let n = r.len().max(1) as f64;
                let op = match ops[k]["operating_point"].as_object() {
                    Some(m) => m
                        .iter()
                        .map(|(name, v)| match v.as_f64() {
                            Some(x) => format!("{name} = {}", tick(&x)),
                            None => format!("{name} = {v}"),
                        })
                        .collect::<Vec<_>>()
                        .join(", "),
                    None => ops[k]["operating_point"].to_string(),
                };
                let mut c = ChartBuilder::on(area)
                .caption(
                    format!("Baseline (grey) and optimum (blue), each measure / its baseline; operating point {op}"),
                    ("sans-serif", 15),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(10)
                .build_cartesian_2d(0.0..xmax, 0.0..n)?;
                c.configure_mesh()
                    .disable_y_mesh()
                    .x_desc("value / baseline [-]")
                    .y_label_formatter(&|_| String::new())
                    .x_label_formatter(&axis_ticks(0.0, xmax))
                    .label_style(("sans-serif", 12))
                    .draw()?;
                let style = TextStyle::from(("sans-serif", 12).into_font())
                    .pos(Pos::new(HPos::Left, VPos::Center));
                for (i, e) in r.iter().enumerate() {
                    let y = n - 1.0 - i as f64;
                    c.draw_series(std::iter::once(Rectangle::new(
                        [(0.0, y + 0.52), (1.0, y + 0.9)],
                        RGBColor(160, 160, 160).filled(),
                    )))?;
                    c.draw_series(std::iter::once(Rectangle::new(
                        [(0.0, y + 0.1), (e.1, y + 0.48)],
                        PALETTE[0].filled(),
                    )))?;
                    c.draw_series(std::iter::once(Text::new(
                        format!(
                            "{} {} → {} {} ({:+.1} %)",
                            names[e.0],
                            tick(&e.2),
                            tick(&e.3),
                            drivesweep_model::MEASURE_UNITS[e.0],
                            100.0 * (e.1 - 1.0)
                        ),
                        (e.1.max(1.0) + 0.02 * xmax, y + 0.5),
                        style.clone(),
                    )))?;
                }
            }
            Ok(())
        }
    )
}

/// The NSGA-II figure, `pareto.{png,svg}`: for each pair of objectives (relative to the
/// baseline \[-\]) the final front of `pareto` (`DIR/pareto.parquet`) over every member of every
/// generation, and the front close up; no figure (an empty list) with fewer than two objectives.
fn pareto_figure(dir: &Path, figures: &Path, pareto: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let (obj, front) = objective_rows(pareto)?;
    let (_, all) = objective_rows(&points_dir(dir).join(GENERATIONS_FILE))?;
    let pairs: Vec<(usize, usize)> = (0..obj.len())
        .flat_map(|a| (a + 1..obj.len()).map(move |b| (a, b)))
        .collect();
    if pairs.is_empty() {
        return Ok(Vec::new());
    }
    // each pair twice: every member of every generation, then the front close up
    let rows = pairs.len();
    figure!(
        figures,
        "pareto",
        (1000, (420 * rows as u32).max(460) + 56),
        |root| {
            let root = root.titled(
                "NSGA-II: final Pareto front (red) and every member of every generation (grey)",
                ("sans-serif", 16),
            )?;
            let root = root.titled(
                "left: all members; right: close up on the front (objectives relative to the baseline)",
                ("sans-serif", 12),
            )?;
            let panels = root.split_evenly((rows, 2));
            for (k, &(a, b)) in pairs.iter().enumerate() {
                let fin = |r: &&Vec<f64>| r[a].is_finite() && r[b].is_finite();
                for zoom in [false, true] {
                    let area = &panels[2 * k + usize::from(zoom)];
                    let shown = || {
                        let source: Box<dyn Iterator<Item = &Vec<f64>>> = if zoom {
                            Box::new(front.iter())
                        } else {
                            Box::new(all.iter().chain(&front))
                        };
                        source.filter(fin)
                    };
                    let (x0, x1) = range(shown().map(|r| r[a]));
                    let (y0, y1) = range(shown().map(|r| r[b]));
                    let inside =
                        |r: &&Vec<f64>| (x0..=x1).contains(&r[a]) && (y0..=y1).contains(&r[b]);
                    let mut c = ChartBuilder::on(area)
                        .margin(8)
                        .x_label_area_size(36)
                        .y_label_area_size(60)
                        .build_cartesian_2d(x0..x1, y0..y1)?;
                    c.configure_mesh()
                        .x_desc(format!("{} [-]", obj[a]))
                        .y_desc(format!("{} [-]", obj[b]))
                        .x_label_formatter(&axis_ticks(x0, x1))
                        .y_label_formatter(&axis_ticks(y0, y1))
                        .label_style(("sans-serif", 11))
                        .draw()?;
                    c.draw_series(
                        all.iter().filter(fin).filter(inside).map(|r| {
                            Circle::new((r[a], r[b]), 2, RGBColor(170, 170, 170).filled())
                        }),
                    )?;
                    c.draw_series(
                        front
                            .iter()
                            .filter(fin)
                            .map(|r| Circle::new((r[a], r[b]), 4, PALETTE[1].filled())),
                    )?;
                }
            }
            Ok(())
        }
    )
}
