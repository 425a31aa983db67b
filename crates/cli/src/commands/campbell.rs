//! `sweep campbell`: the Campbell diagram of a case and its critical speeds, printed, written
//! to `critical_speeds.parquet` and drawn to `campbell.png` / `.svg`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use drivesweep_figures::campbell::{campbell_figure, ResponseLegend, BAND};
use drivesweep_model::modes;
use drivesweep_model::orders::OrderList;
use drivesweep_sweep::case;
use drivesweep_sweep::simulate::params_json;
use drivesweep_sweep::{
    attach_response, campbell, write_critical_speeds, Campbell, Response, SpeedRange,
    DEFAULT_SPEEDS,
};

/// Options of `sweep campbell` (the field docs are its `--help`).
#[derive(Debug, Clone, clap::Args)]
pub struct CampbellArgs {
    /// Case file: a YAML mapping of parameter names to values.
    pub case: Option<PathBuf>,
    /// Override a parameter, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub sets: Vec<String>,
    /// Speed range searched for critical speeds, LO:HI:STEP in rpm (LO > 0, HI > LO, STEP > 0,
    /// at most 100000 speeds); STEP is the grid the lines are sampled on.
    #[arg(long, value_name = "LO:HI:STEP", default_value = DEFAULT_SPEEDS, allow_hyphen_values = true)]
    pub speeds: String,
    /// Orders, comma-separated: numbers from 0.001 to 5000 (multiples of the shaft speed, at
    /// most three decimals), `fluct` (fluct_order), `mesh` (pinion_teeth), `<m>mesh` (m = 2 to
    /// 100); default 1,2,4,fluct,mesh,2mesh, without `fluct` when fluct_order is 0.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub orders: Option<String>,
    /// Output folder (critical_speeds.parquet, campbell.png, campbell.svg).
    #[arg(long, value_name = "DIR", default_value = "results/campbell")]
    pub out: PathBuf,
    /// A speed-sweep dataset made by `sweep run`: each crossing takes the order amplitude of
    /// `--signal` from the row nearest in speed (within one speed step).
    #[arg(long = "with", value_name = "DATASET_DIR")]
    pub with: Option<PathBuf>,
    /// Signal whose order amplitude `--with` reads (support_accel_y, support_accel_z,
    /// pinion_torsion, mesh_force, dte, pinion_y, pinion_z).
    #[arg(long, value_name = "NAME", default_value = "support_accel_y")]
    pub signal: String,
}

/// `sweep campbell`: modes once, crossings, files, then the printout.
pub fn run(args: &CampbellArgs) -> anyhow::Result<()> {
    let range = SpeedRange::parse(&args.speeds).map_err(|e| anyhow!("--speeds {e}"))?;
    let given = match &args.orders {
        Some(list) => {
            let texts: Vec<&str> = list.split(',').collect();
            Some(OrderList::parse(&texts).map_err(|e| anyhow!("--orders: {e}"))?)
        }
        None => None,
    };
    let case = case::resolve(args.case.as_deref(), &args.sets)?;
    let p = case.params;
    let orders = OrderList::for_case(given, p.fluct_order).map_err(|e| anyhow!("--orders: {e}"))?;
    if orders.is_empty() {
        return Err(anyhow!("--orders: no order given"));
    }
    p.validate_without_stability(&case.simulation)?;
    let m = modes::modes(&p)?;
    let mut d = campbell(&p, &m, &orders, range);
    let response = match &args.with {
        Some(dir) => Some(attach_response(&mut d.critical, dir, &args.signal)?),
        None => None,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let table = args.out.join("critical_speeds.parquet");
    let meta = vec![
        (
            "drivesweep.engine_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        (
            "drivesweep.params".to_string(),
            params_json(&case).to_string(),
        ),
        (
            "drivesweep.campbell".to_string(),
            serde_json::json!({
                "speeds": args.speeds,
                "orders": args.orders,
                "with": args.with.as_ref().map(|w| w.display().to_string()),
                "signal": response.as_ref().map(|r| r.signal),
            })
            .to_string(),
        ),
    ];
    write_critical_speeds(
        &table,
        &d.critical,
        response.as_ref().map(|r| r.unit),
        &meta,
    )
    .with_context(|| format!("cannot write {}", table.display()))?;
    let legend = response.as_ref().map(|r| ResponseLegend {
        signal: r.signal,
        unit: r.unit,
    });
    let figures = campbell_figure(&args.out, &d, legend)?;
    let mut out = std::io::stdout().lock();
    print(&mut out, &d, response.as_ref(), args.with.as_deref())?;
    writeln!(
        out,
        "wrote {}, {}",
        table.display(),
        figures
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    Ok(())
}

/// The header, the modes and the table of critical speeds.
fn print(
    out: &mut impl Write,
    d: &Campbell,
    response: Option<&Response>,
    with: Option<&Path>,
) -> std::io::Result<()> {
    let op = d.operating_rpm;
    let (a, b) = ((1.0 - BAND) * op, (1.0 + BAND) * op);
    writeln!(
        out,
        "Campbell diagram, {}–{} rpm; operating speed {op} rpm (±{:.0} %: {a:.0}–{b:.0} rpm)",
        d.range.lo_rpm,
        d.range.hi_rpm,
        100.0 * BAND
    )?;
    writeln!(
        out,
        "natural frequencies of the linearisation (docs/model.md §8), computed once: it has no \
         speed-dependent term (no gyroscopic effect, straight joints, mean mesh stiffness), so \
         every mode is the same at every speed; rigid-body mode left out"
    )?;
    writeln!(
        out,
        "orders: {}",
        d.orders
            .iter()
            .map(|o| format!("{} = {}×", o.order.text(), o.value))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let lw = d
        .critical
        .iter()
        .map(|c| c.label.chars().count())
        .chain(d.modes.iter().map(|m| m.label.chars().count()))
        .max()
        .unwrap_or(5)
        .max(5);
    writeln!(out, "modes:")?;
    writeln!(out, "  {:>4}  {:<lw$}  {:>12}", "mode", "label", "f [Hz]")?;
    for ml in &d.modes {
        writeln!(
            out,
            "  {:>4}  {:<lw$}  {:>12.3}",
            ml.mode, ml.label, ml.frequency_hz
        )?;
    }
    writeln!(
        out,
        "critical speeds ({}, by speed; * inside the ±{:.0} % band):",
        d.critical.len(),
        100.0 * BAND
    )?;
    let resp_head = response.map(|r| format!("response [{}]", r.unit));
    write!(
        out,
        "  {:>4}  {:<lw$}  {:>12}  {:<6}  {:>9}  {:>11}",
        "mode", "label", "f [Hz]", "order", "k [-]", "speed [rpm]"
    )?;
    if let Some(h) = &resp_head {
        write!(out, "  {h:>16}")?;
    }
    writeln!(out)?;
    for c in &d.critical {
        let band = if (a..=b).contains(&c.rpm) { " *" } else { "" };
        write!(
            out,
            "  {:>4}  {:<lw$}  {:>12.3}  {:<6}  {:>9}  {:>11.1}",
            c.mode,
            c.label,
            c.frequency_hz,
            c.order.text(),
            c.order_value,
            c.rpm
        )?;
        if response.is_some() {
            match c.response {
                Some(v) => write!(out, "  {v:>16.4e}")?,
                None => write!(out, "  {:>16}", "–")?,
            }
        }
        writeln!(out, "{band}")?;
    }
    if let (Some(r), Some(dir)) = (response, with) {
        writeln!(
            out,
            "response: {} at each crossing's order, from the ok row of {} nearest in speed \
             ({} rows; {} of {} crossings within one speed step)",
            r.signal,
            dir.display(),
            r.rows,
            r.matched,
            d.critical.len()
        )?;
    }
    Ok(())
}
