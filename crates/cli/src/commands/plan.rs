//! `sweep plan`: a sweep file checked and its run estimated; nothing written.

use std::io::Write;
use std::path::Path;

use drivesweep_model::lanes::SimdWidth;
use drivesweep_sweep::run::{self, estimate_seconds, load_plan};

/// `sweep plan`: validates, prints the size, the variables, the slowest point's cost, an
/// estimated run time from a short calibration run on this machine, and the expected output
/// size. Writes nothing, and looks at no more than a fixed number of points whatever the
/// design's size (`drivesweep_sweep::plan::CHECKED_POINTS` and the calibration's sample).
pub fn plan(path: &Path, out: Option<&Path>, threads: Option<usize>) -> anyhow::Result<()> {
    let plan = load_plan(path, out)?;
    let threads = threads.unwrap_or_else(run::default_threads);
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "sweep `{}`: {} design", plan.name, plan.design_kind)?;
    writeln!(stdout, "points: {}", plan.points)?;
    if let Err(e) = plan.check_count(false) {
        writeln!(stdout, "size: {e}")?;
    }
    writeln!(stdout, "variables:")?;
    for v in &plan.variables {
        writeln!(
            stdout,
            "  {:<28} [{}, {}] {}  ({})",
            v.name(),
            v.min,
            v.max,
            v.unit(),
            v.law
        )?;
    }
    let steps = plan.steps_per_point();
    // the calibration (about 0.1 s) before the lines that quote it
    let estimate = estimate_seconds(&plan, threads)?;
    match plan.base_period() {
        Some(period) => {
            let b = &plan.base;
            writeln!(
                stdout,
                "simulation: periodic steady state (T_p = {} s at the base speed {} rpm, \
                 {} shaft revolution(s); dt {:e} s, {} steps per period); steady_tol = {:e}, \
                 at most {} settling periods, a window of {} period(s)",
                period.period_s,
                b.speed_rpm,
                period.revolutions,
                period.dt_s,
                period.steps,
                plan.simulation.steady_tol,
                plan.simulation.max_settle_periods,
                plan.simulation.window_periods
            )?;
            if estimate.sampled_points > 0 {
                writeln!(
                    stdout,
                    "  cost: {:.0} RK4 steps per point on average (about {:.1} periods at the \
                     base speed), counted on {} points spread over the design (an estimate: \
                     the real number depends on each point's damping and speed)",
                    estimate.steps_per_point,
                    estimate.steps_per_point / period.steps as f64,
                    estimate.sampled_points
                )?;
            } else {
                writeln!(
                    stdout,
                    "  cost: {:.0} RK4 steps per point on average, expected ({} settling \
                     periods and the window at each point's own period; the points are too \
                     slow to count on a sample within a quick calibration)",
                    estimate.steps_per_point,
                    drivesweep_sweep::plan::EXPECTED_SETTLE_PERIODS
                )?;
            }
            if let Some(c) = plan.slowest {
                writeln!(
                    stdout,
                    "  slowest point: speed_rpm = {} rpm, T_p = {} s ({} shaft revolution(s), \
                     {} steps): about {:.2e} RK4 steps expected ({} periods), limit {:.0e} a \
                     point",
                    c.speed_rpm,
                    c.period.period_s,
                    c.period.revolutions,
                    c.period.steps,
                    c.steps as f64,
                    c.periods,
                    drivesweep_sweep::plan::MAX_POINT_STEPS as f64
                )?;
                if let Err(e) = c.check(false) {
                    writeln!(stdout, "  refused unless forced: {e}")?;
                }
            }
            if !plan.unused_keys.is_empty() {
                writeln!(
                    stdout,
                    "  {} not used in the periodic mode (`periodic_steady_state: false` selects \
                     the fixed mode)",
                    plan.unused_keys.join(" and ")
                )?;
            }
        }
        None => writeln!(
            stdout,
            "simulation: dt_s = {:e} s, settle_s = {} s, window_s = {} s ({} RK4 steps per point)",
            plan.simulation.dt_s, plan.simulation.settle_s, plan.simulation.window_s, steps
        )?,
    }
    if let Some(paths) = plan.continuation {
        let n = plan.points / paths.len;
        let twice = paths.mode == drivesweep_sweep::plan::Continuation::UpDown;
        writeln!(
            stdout,
            "continuation: {} — {n} path{} of {} speeds, each speed started from its \
             neighbour's orbit{} (docs/model.md §7e); the estimate below counts cold starts, \
             which a path usually beats",
            paths.mode.as_str(),
            if n == 1 { "" } else { "s" },
            paths.len,
            if twice {
                format!(
                    ", up then down: every point twice ({} rows)",
                    2 * plan.points
                )
            } else {
                String::new()
            }
        )?;
    }
    writeln!(
        stdout,
        "estimated run time: {}{} on {threads} threads ({:.3e} set-steps/s measured on this \
         plan's points, {})",
        human_duration(estimate.seconds),
        if plan.periodic() && estimate.sampled_points > 0 {
            " (from the steps per point counted above)"
        } else if plan.periodic() {
            " (from the steps per point expected above)"
        } else {
            ""
        },
        estimate.set_steps_per_s,
        SimdWidth::detect().name()
    )?;
    // Per row: every numeric column of a part (point_id, the variables, the measures, the
    // order amplitudes, the joint-angle rule's excitations, how the answer was reached) as an
    // 8-byte value, and the status string.
    let numeric = run::part_columns(&plan).len() - 1;
    let row_bytes = 8 * numeric + 4;
    let parts = plan.parts();
    writeln!(
        stdout,
        "output: {} (the rows in {}: {parts} part file{} of up to {} points, at most about {:.1} MB)",
        plan.output_dir.display(),
        drivesweep_sweep::points_dir(&plan.output_dir).display(),
        if parts == 1 { "" } else { "s" },
        plan.part_points,
        plan.points as f64 * row_bytes as f64 / 1e6
    )?;
    Ok(())
}

/// "1 h 02 min", "3 min 20 s", "12.5 s".
fn human_duration(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02.0} s", (s / 60.0).floor(), s % 60.0)
    } else {
        format!(
            "{} h {:02.0} min",
            (s / 3600.0).floor(),
            (s % 3600.0) / 60.0
        )
    }
}
