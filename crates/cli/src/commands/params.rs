//! `sweep params`: every parameter with its unit, default, allowed range and source.

use std::io::Write;

use drivesweep_model::params::Kind;
use drivesweep_model::PARAMS;
use drivesweep_sweep::simulate::param_spec_json;
use serde_json::Value;

/// `sweep params`: every parameter with its unit, default, allowed range and source.
pub fn params(as_json: bool) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let fmt_default = |v: f64, kind: Kind| match kind {
        Kind::Flag => (if v != 0.0 { "true" } else { "false" }).to_string(),
        _ if v.is_nan() => "none".to_string(),
        _ => format!("{v}"),
    };
    if as_json {
        let list: Vec<Value> = PARAMS.iter().map(param_spec_json).collect();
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
