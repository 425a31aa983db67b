//! The `sweep` subcommands: `simulate`, `modes`, `params`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use drivesweep_model::driveline::{idx, STATE_NAMES};
use drivesweep_model::modes::{self, Modes};
use drivesweep_model::params::Kind;
use drivesweep_model::{
    Outcome, Params, Period, Status, MEASURE_NAMES, MEASURE_UNITS, N_DOF, PARAMS,
};
use serde_json::{json, Map, Value};

use crate::case;
use crate::parquet_out::F64TableWriter;

/// The measures of an outcome as one JSON object: the section-10 names, numbers (null when
/// diverged); how the answer was reached: `steady_error` \[-\] (null in the fixed mode or when
/// not finite: JSON has no infinity), `settle_periods` (null in the fixed mode), `dt_used_s`
/// \[s\], `set_steps` (RK4 steps); and `status` (`ok`, `not_settled`, `diverged`).
pub fn measures_json(outcome: &Outcome) -> Value {
    let mut m = Map::new();
    let values = outcome.measures.map(|m| m.to_array());
    for (i, name) in MEASURE_NAMES.iter().enumerate() {
        m.insert(
            name.to_string(),
            values.map_or(Value::Null, |v| json!(v[i])),
        );
    }
    let info = &outcome.info;
    m.insert(
        "steady_error".into(),
        info.steady_error
            .filter(|e| e.is_finite())
            .map_or(Value::Null, |e| json!(e)),
    );
    m.insert(
        "settle_periods".into(),
        info.settle_periods.map_or(Value::Null, |n| json!(n)),
    );
    m.insert("dt_used_s".into(), json!(info.dt_used_s));
    m.insert("set_steps".into(), json!(info.set_steps));
    m.insert("status".into(), json!(outcome.status.as_str()));
    Value::Object(m)
}

/// Options of `sweep simulate` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Case file: a YAML mapping of parameter names to values.
    pub case: Option<PathBuf>,
    /// Override a parameter, NAME=VALUE (repeatable; see `sweep params`).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Print one JSON object of the measures (with steady_error, settle_periods, dt_used_s,
    /// set_steps and status) and nothing else.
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
}

/// `sweep simulate`: one simulation of a case with the scalar reference integrator.
pub fn simulate(args: &SimulateArgs) -> anyhow::Result<()> {
    let p = case::resolve(args.case.as_deref(), &args.sets)?;
    p.validate()?;
    anyhow::ensure!(args.every >= 1, "--every must be at least 1");
    let start = Instant::now();
    let outcome = match &args.out {
        None => drivesweep_model::simulate(&p)?,
        Some(dir) => simulate_to_dir(&p, dir, args.every)?,
    };
    let wall = start.elapsed().as_secs_f64();
    let j = measures_json(&outcome);
    if let Some(dir) = &args.out {
        write_atomically(&dir.join("measures.json"), &serde_json::to_vec_pretty(&j)?)?;
    }
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&j)?)?;
        return Ok(());
    }
    if p.periodic_steady_state != 0.0 {
        let period = Period::of(&p)?;
        writeln!(
            out,
            "driveline simulation: {} rpm, {} N·m, periodic steady state (T_p = {} s, dt {:e} s, {} steps per period)",
            p.speed_rpm, p.torque_nm, period.period_s, period.dt_s, period.steps
        )?;
    } else {
        writeln!(
            out,
            "driveline simulation: {} rpm, {} N·m, dt {:e} s, settle {} s, window {} s ({} steps)",
            p.speed_rpm,
            p.torque_nm,
            p.dt_s,
            p.settle_s,
            p.window_s,
            p.settle_steps() + p.window_steps()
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
    let info = &outcome.info;
    if let Some(e) = info.steady_error {
        writeln!(
            out,
            "  {:<26} {:>14} -  (steady_tol {:e})",
            "steady_error",
            if e.is_finite() {
                format!("{e:.6e}")
            } else {
                "inf".to_string()
            },
            p.steady_tol
        )?;
    }
    if let Some(n) = info.settle_periods {
        writeln!(
            out,
            "  {:<26} {:>14}    (max_settle_periods {})",
            "settle_periods", n, p.max_settle_periods
        )?;
    }
    writeln!(out, "  {:<26} {:>14.6e} s", "dt_used_s", info.dt_used_s)?;
    writeln!(out, "  {:<26} {:>14}", "set_steps", info.set_steps)?;
    writeln!(out, "  {:<26} {:>14}", "status", outcome.status.as_str())?;
    if outcome.status == Status::NotSettled {
        writeln!(
            out,
            "warning: no periodic steady state within max_settle_periods = {}: the measures are \
             those of the last window (raise max_settle_periods or steady_tol)",
            p.max_settle_periods
        )?;
    }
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

fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("json.partial");
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot rename to {}", path.display()))?;
    Ok(())
}

/// Column names and units of `timeseries.parquet`.
pub fn timeseries_columns() -> Vec<(String, String)> {
    let unit_of = |name: &str| {
        let u = if name.ends_with("_rad_per_s") {
            "rad/s"
        } else if name.ends_with("_m_per_s") {
            "m/s"
        } else if name.ends_with("_rad") {
            "rad"
        } else {
            "m"
        };
        u.to_string()
    };
    let mut cols = vec![("time_s".to_string(), "s".to_string())];
    cols.extend(STATE_NAMES.iter().map(|n| (n.to_string(), unit_of(n))));
    cols.push(("support_accel_y_ms2".into(), "m/s²".into()));
    cols.push(("support_accel_z_ms2".into(), "m/s²".into()));
    cols.push(("mesh_disp_m".into(), "m".into()));
    cols.push(("mesh_force_n".into(), "N".into()));
    cols
}

fn simulate_to_dir(p: &Params, dir: &Path, every: u64) -> anyhow::Result<Outcome> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let config = params_json(p).to_string();
    let metadata = vec![
        (
            "drivesweep.version".to_string(),
            drivesweep_model::VERSION.to_string(),
        ),
        ("drivesweep.params".to_string(), config),
    ];
    let mut writer = F64TableWriter::create(
        &dir.join("timeseries.parquet"),
        &timeseries_columns(),
        &metadata,
    )?;
    let mut error = None;
    let outcome = drivesweep_model::simulate_observed(p, |s| {
        if s.step % every != 0 || error.is_some() {
            return;
        }
        let row = std::iter::once(s.t).chain(s.y.iter().copied()).chain([
            s.dy[idx::YM + N_DOF],
            s.dy[idx::ZM + N_DOF],
            s.aux.mesh_disp,
            s.aux.mesh_force,
        ]);
        if let Err(e) = writer.push_row(row) {
            error = Some(e);
        }
    })?;
    if let Some(e) = error {
        return Err(e);
    }
    writer.finish()?;
    Ok(outcome)
}

/// Every parameter of a set as a JSON object (name → value; null for an absent optional one).
pub fn params_json(p: &Params) -> Value {
    let mut m = Map::new();
    for s in PARAMS {
        let v = (s.get)(p);
        m.insert(
            s.name.to_string(),
            if v.is_nan() { Value::Null } else { json!(v) },
        );
    }
    Value::Object(m)
}

/// `sweep modes`: linearised natural frequencies and the RK4 stability bound.
pub fn modes(case: Option<&Path>, sets: &[String], as_json: bool) -> anyhow::Result<()> {
    let p = case::resolve(case, sets)?;
    p.validate_without_stability()?;
    let m: Modes = modes::modes(&p)?;
    let (bound, stiffest) = m.stability_bound_s();
    let mut out = std::io::stdout().lock();
    if as_json {
        let list: Vec<Value> = (0..m.frequencies_hz.len())
            .map(|i| {
                json!({
                    "index": i + 1,
                    "frequency_hz": m.frequencies_hz[i],
                    "omega_rad_per_s": m.omega_rad_s[i],
                    "dominant_dofs": m.describe(i),
                })
            })
            .collect();
        let j = json!({
            "frequencies_hz": m.frequencies_hz,
            "modes": list,
            "stability_bound_s": bound,
            "stiffest_mode": stiffest + 1,
            "dt_s": p.dt_s,
            "dt_stable": p.dt_s <= bound,
        });
        writeln!(out, "{}", serde_json::to_string(&j)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "linearised modes (straight joints, mesh in contact, no governor):"
    )?;
    writeln!(
        out,
        "  {:>4} {:>12}  dominant degrees of freedom (kinetic energy share)",
        "mode", "f [Hz]"
    )?;
    for i in 0..m.frequencies_hz.len() {
        writeln!(
            out,
            "  {:>4} {:>12.3}  {}",
            i + 1,
            m.frequencies_hz[i],
            m.describe(i)
        )?;
    }
    writeln!(
        out,
        "RK4 stability bound: dt ≤ 2.78/ω_max = {bound:.4e} s (mode {}); dt_s = {:e} s is {}",
        stiffest + 1,
        p.dt_s,
        if p.dt_s <= bound {
            "stable"
        } else {
            "UNSTABLE"
        }
    )?;
    Ok(())
}

/// `sweep params`: every parameter with its unit, default, allowed range and source.
pub fn params(as_json: bool) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let fmt_default = |v: f64, kind: Kind| match kind {
        Kind::Flag => (if v != 0.0 { "true" } else { "false" }).to_string(),
        _ if v.is_nan() => "none".to_string(),
        _ => format!("{v}"),
    };
    if as_json {
        let list: Vec<Value> = PARAMS
            .iter()
            .map(|s| {
                json!({
                    "name": s.name,
                    "unit": s.unit,
                    "default": if s.default.is_nan() { Value::Null } else { json!(s.default) },
                    "allowed": s.allowed(),
                    "design_range": s.design_range.map(|(a, b)| json!([a, b])),
                    "source": s.source,
                    "description": s.doc.trim(),
                })
            })
            .collect();
        writeln!(out, "{}", serde_json::to_string_pretty(&list)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{:<30} {:<10} {:>10}  {:<28} {:<14} source",
        "name", "unit", "default", "allowed", "design range"
    )?;
    for s in PARAMS {
        let design = s
            .design_range
            .map_or(String::new(), |(a, b)| format!("{a}–{b}"));
        writeln!(
            out,
            "{:<30} {:<10} {:>10}  {:<28} {:<14} {}",
            s.name,
            s.unit,
            fmt_default(s.default, s.kind),
            s.allowed(),
            design,
            s.source
        )?;
    }
    writeln!(
        out,
        "\nIn the periodic mode (periodic_steady_state = true, the default) settle_s and window_s \
         are not used: each point is measured on its periodic steady state (steady_tol, \
         max_settle_periods, window_periods), with the largest step not above dt_s that divides \
         the period."
    )?;
    Ok(())
}
