//! `sweep modes`: linearised natural frequencies and the RK4 stability bound of a case.

use std::io::Write;
use std::path::Path;

use drivesweep_model::modes::{self, Modes};
use drivesweep_sweep::case;
use drivesweep_sweep::simulate::modes_json;

/// `sweep modes`: linearised natural frequencies and the RK4 stability bound.
pub fn modes(case: Option<&Path>, sets: &[String], as_json: bool) -> anyhow::Result<()> {
    let case = case::resolve(case, sets)?;
    case.params.validate_without_stability(&case.simulation)?;
    let m: Modes = modes::modes(&case.params)?;
    let (bound, stiffest) = m.stability_bound_s();
    let mut out = std::io::stdout().lock();
    if as_json {
        let j = modes_json(&case, &m);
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
        case.simulation.dt_s,
        if case.simulation.dt_s <= bound {
            "stable"
        } else {
            "UNSTABLE"
        }
    )?;
    Ok(())
}
