//! `sweep simulate`: one case with the scalar reference integrator, its measures printed.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use drivesweep_model::integrate::simulate_with;
use drivesweep_model::joints::checked_speed_rpm;
use drivesweep_model::orders::{OrderAmplitudes, SIGNALS};
use drivesweep_model::{Derived, OrderList, Params, Period, Status, MEASURE_NAMES, MEASURE_UNITS};
use drivesweep_sweep::case;
use drivesweep_sweep::simulate::{measures_json, simulate_to_dir};

/// Options of `sweep simulate` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Case file: a YAML mapping of parameter names to values.
    pub case: Option<PathBuf>,
    /// Override a parameter, NAME=VALUE (repeatable; see `sweep params`).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Print one JSON object of the measures (with steady_error, settle_periods,
    /// period_multiple, dt_used_s, set_steps and status) and nothing else.
    #[arg(long)]
    pub json: bool,
    /// Also write DIR/measures.json and DIR/timeseries.parquet. In the periodic mode (the
    /// default) the time series is the measurement window only, its time from 0 at the
    /// window's start; in the fixed mode every step from t = 0, settling included.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Keep every N-th RK4 step in timeseries.parquet.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub every: u64,
    /// Shaft orders whose amplitudes are measured, comma-separated: numbers from 0.001 to
    /// 5000 with at most three decimals, `fluct` (the ripple order), `mesh` (the mesh order),
    /// `2mesh` to `100mesh` (default: the case file's `orders`, else 1,2,4,fluct,mesh,2mesh,
    /// without `fluct` when fluct_order is 0).
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub orders: Option<Vec<String>>,
}

/// The case `sweep simulate` runs and the orders it measures (`--orders`, else the case
/// file's, else the default list for the case's ripple).
fn case_and_orders(args: &SimulateArgs) -> anyhow::Result<(drivesweep_model::Case, OrderList)> {
    // the multipliers of the orbit (docs/model.md §7d) unless the case says `floquet: false`
    let (case, mut orders) =
        case::resolve_with_defaults(args.case.as_deref(), &args.sets, case::SIMULATE_DEFAULTS)?;
    if let Some(list) = &args.orders {
        let given = OrderList::parse(list).map_err(|e| anyhow::anyhow!("--orders: {e}"))?;
        orders = OrderList::for_case(Some(given), case.params.fluct_order)
            .map_err(|e| anyhow::anyhow!("--orders: {e}"))?;
    }
    Ok((case, orders))
}

/// `sweep simulate`: one simulation of a case with the scalar reference integrator.
pub fn simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    let (case, orders) = case_and_orders(args)?;
    let (p, sim) = (&case.params, &case.simulation);
    case.validate()?;
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    // a case far slower than a sweep point may be runs as asked; the wait is said before it
    if let Some(w) = drivesweep_sweep::plan::PointCost::of(p, sim).and_then(|c| c.warning()) {
        eprintln!("warning: {w}");
    }
    let start = Instant::now();
    let (outcome, j) = match &args.out {
        None => {
            let outcome = simulate_with(p, sim, &orders, None)?;
            let j = measures_json(p, &outcome, &orders);
            (outcome, j)
        }
        // the engine writes the folder: timeseries.parquet and measures.json
        Some(dir) => simulate_to_dir(&case, &orders, dir, args.every)?,
    };
    let wall = start.elapsed().as_secs_f64();
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&j)?)?;
        return Ok(());
    }
    if sim.periodic() {
        let period = Period::of(p, sim.dt_s)?;
        writeln!(
            out,
            "driveline simulation: {} rpm, {} N·m, periodic steady state (T_p = {} s, dt {:e} s, {} steps per period)",
            p.speed_rpm, p.torque_nm, period.period_s, period.dt_s, period.steps
        )?;
    } else if p.runup_rate_rpm_per_s > 0.0 {
        // a run-up ignores speed_rpm: say the ramp
        writeln!(
            out,
            "driveline simulation: run-up {} → {} rpm at {} rpm/s, {} N·m, dt {:e} s, {} s at {} rpm, window {} s ({} steps)",
            p.runup_start_rpm,
            p.runup_end_rpm,
            p.runup_rate_rpm_per_s,
            p.torque_nm,
            sim.dt_s,
            sim.settle_s,
            p.runup_start_rpm,
            sim.window_s,
            sim.settle_steps() + sim.window_steps()
        )?;
    } else {
        writeln!(
            out,
            "driveline simulation: {} rpm, {} N·m, dt {:e} s, settle {} s, window {} s ({} steps)",
            p.speed_rpm,
            p.torque_nm,
            sim.dt_s,
            sim.settle_s,
            sim.window_s,
            sim.settle_steps() + sim.window_steps()
        )?;
    }
    match outcome.measures {
        Some(m) => {
            for ((name, unit), v) in MEASURE_NAMES.iter().zip(MEASURE_UNITS).zip(m.to_array()) {
                writeln!(out, "  {name:<26} {v:>14.6e} {unit}")?;
            }
        }
        None => writeln!(out, "  (no measures: the run diverged)")?,
    }
    if let Some(a) = &outcome.orders {
        if !orders.is_empty() {
            print_orders(&mut out, p, &orders, a)?;
        }
    }
    let info = &outcome.info;
    if let Some(e) = info.steady_error {
        writeln!(
            out,
            "  {:<26} {:>14} -  (steady_tol {:e})",
            "steady_error",
            if e.is_finite() {
                format!("{e:.6e}")
            } else {
                "infinite".to_string()
            },
            sim.steady_tol
        )?;
    }
    if let Some(n) = info.settle_periods {
        writeln!(
            out,
            "  {:<26} {:>14}    (max_settle_periods {})",
            "settle_periods", n, sim.max_settle_periods
        )?;
    }
    if let Some(f) = info.floquet {
        print_floquet(&mut out, &f)?;
    }
    if let Some(n) = info.period_multiple {
        writeln!(
            out,
            "  {:<26} {:>14}    (shaft periods T_p of the orbit)",
            "period_multiple", n
        )?;
    }
    writeln!(out, "  {:<26} {:>14.6e} s", "dt_used_s", info.dt_used_s)?;
    writeln!(out, "  {:<26} {:>14}", "set_steps", info.set_steps)?;
    writeln!(out, "  {:<26} {:>14}", "status", outcome.status.as_str())?;
    if outcome.status == Status::Implausible {
        writeln!(
            out,
            "warning: the response exceeds the model's physical scales (a displacement, the mesh \
             deflection or the speed fluctuation beyond the limits of docs/model.md §10b): the \
             equations no longer describe this driveline, so the measures are not to be trusted"
        )?;
    }
    match outcome.status {
        Status::NotSettled => writeln!(
            out,
            "warning: no periodic steady state within max_settle_periods = {} (status \
             not_settled): the measures are those of the last window (raise max_settle_periods \
             or steady_tol)",
            sim.max_settle_periods
        )?,
        Status::QuasiPeriodic => writeln!(
            out,
            "warning: the motion is quasi-periodic (status quasi_periodic): it never repeats, so \
             there is no periodic steady state; the measures are those of the last window"
        )?,
        Status::Chaotic => writeln!(
            out,
            "warning: the motion is chaotic (status chaotic): there is no periodic steady state; \
             the measures are those of the last window"
        )?,
        _ => {}
    }
    print_joint_rule(&mut out, p)?;
    writeln!(out, "wall time {wall:.3} s")?;
    if let Some(dir) = &args.out {
        writeln!(
            out,
            "wrote {0}/measures.json and {0}/timeseries.parquet",
            dir.display()
        )?;
    }
    Ok(())
}

/// The order amplitudes as a table: one row per signal, one column per order (its value as a
/// multiple of the shaft speed and, in the header, its frequency at this speed, or for a
/// run-up at its start speed and at the highest speed it reaches).
fn print_orders(
    out: &mut impl Write,
    p: &Params,
    orders: &OrderList,
    a: &OrderAmplitudes,
) -> anyhow::Result<()> {
    let d = Derived::new(p);
    writeln!(
        out,
        "order amplitudes over the window (A of A·cos(k·Ω·t + φ); --json and measures.json give φ):"
    )?;
    let mut head = format!("  {:<28}", "signal [unit] \\ order k");
    // the speeds whose order frequencies are shown: speed_rpm, or a run-up's start and top
    let speeds: Vec<(String, f64)> = if p.runup_rate_rpm_per_s > 0.0 {
        let top = checked_speed_rpm(p);
        vec![
            (
                format!("  frequency at {} rpm", p.runup_start_rpm),
                p.runup_start_rpm,
            ),
            (format!("  frequency at {top} rpm"), top),
        ]
    } else {
        vec![("  frequency at this speed".to_string(), p.speed_rpm)]
    };
    let mut freqs: Vec<String> = speeds
        .iter()
        .map(|(label, _)| format!("  {label:<28}"))
        .collect();
    for o in orders.orders() {
        let k = o.value(&d);
        let name = match o.text() {
            t if t.parse::<f64>().is_ok() => t,
            t => format!("{t} ({k})"),
        };
        head.push_str(&format!(" {name:>12}"));
        for (freq, (_, rpm)) in freqs.iter_mut().zip(&speeds) {
            freq.push_str(&format!(" {:>10.1}Hz", k * rpm / 60.0));
        }
    }
    writeln!(out, "{head}")?;
    for freq in &freqs {
        writeln!(out, "{freq}")?;
    }
    for (s, sig) in SIGNALS.iter().enumerate() {
        let mut row = format!("  {:<28}", format!("{} [{}]", sig.name, sig.unit));
        for j in 0..orders.len() {
            row.push_str(&format!(" {:>12.4e}", a.amplitude[s][j]));
        }
        writeln!(out, "{row}")?;
    }
    Ok(())
}

/// The joint-angle design rule (docs/model.md §11): both excitations against their limits.
fn print_joint_rule(out: &mut impl Write, p: &Params) -> anyhow::Result<()> {
    use drivesweep_model::joints::{joint_check, INERTIAL_LIMIT_RAD_S2, TORSIONAL_LIMIT_RAD_S2};
    let j = joint_check(p);
    let verdict = |ok: bool| if ok { "pass" } else { "FAIL" };
    // a run-up is checked at the highest speed it reaches
    let at = if p.runup_rate_rpm_per_s > 0.0 {
        format!(
            ", at the run-up's highest speed {} rpm",
            checked_speed_rpm(p)
        )
    } else {
        String::new()
    };
    writeln!(
        out,
        "joint-angle rule (Spicer; effective angle θe = {:.3}°{at}):",
        j.effective_angle_deg
    )?;
    writeln!(
        out,
        "  {:<26} {:>14.4} rad/s²  limit {TORSIONAL_LIMIT_RAD_S2}  {}",
        "torsional excitation",
        j.torsional_rad_s2,
        verdict(j.torsional_ok())
    )?;
    writeln!(
        out,
        "  {:<26} {:>14.4} rad/s²  limit {INERTIAL_LIMIT_RAD_S2}  {}",
        "inertial excitation",
        j.inertial_rad_s2,
        verdict(j.inertial_ok())
    )?;
    Ok(())
}

/// The Floquet verdict's line of the text output (docs/model.md §7d).
fn print_floquet(
    out: &mut impl Write,
    f: &drivesweep_model::steady::Floquet,
) -> std::io::Result<()> {
    writeln!(
        out,
        "  {:<26} {:>14.9} -  ({}: largest Floquet multiplier |μ|, the neutral one aside; {})",
        "floquet_max_abs",
        f.max_abs,
        f.kind.as_str(),
        if f.unstable() {
            "unstable"
        } else if f.stable() {
            "stable"
        } else {
            "undecided, within 1e-5 of 1"
        }
    )
}
