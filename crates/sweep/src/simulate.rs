//! One case through the scalar reference integrator: its measures as JSON, its parameters as
//! JSON, and the folder of `sweep simulate --out DIR` written ([`simulate_to_dir`]:
//! `DIR/timeseries.parquet` and `DIR/measures.json`), so that the front ends only call this.

use std::path::Path;

use anyhow::Context;
use drivesweep_model::driveline::{idx, STATE_NAMES};
use drivesweep_model::joints::{joint_check, JOINT_MEASURE_NAMES};
use drivesweep_model::{Case, OrderList, Outcome, Params, MEASURE_NAMES, N_DOF, PARAMS};
use serde_json::{json, Map, Value};

use crate::dataset::write::{write_atomically, F64TableWriter};

/// The measures of an outcome as one JSON object: the section-10 names, numbers (null when
/// diverged; the model guarantees every other status carries finite measures, so a number is
/// never an infinity JSON cannot hold); how the answer was reached: `steady_error` \[-\] (a
/// number; the string `"infinite"` in the periodic mode while no estimate exists, JSON having
/// no infinity; null where it does not apply, in the fixed mode and for a run-up),
/// `settle_periods` (null in the fixed mode), `period_multiple` (shaft periods of the orbit the
/// measures describe, 1 for an ordinary steady state, n > 1 for a subharmonic; null where no
/// orbit was reached), `dt_used_s` \[s\], `set_steps` (RK4 steps); and `status` (`ok`,
/// `not_settled`, `quasi_periodic`, `chaotic`, `transient`, `implausible`, `diverged`: the
/// scalar path's [`Status`](drivesweep_model::Status), decided by the same rule as the
/// batch's, `drivesweep_model::measures::classify`). `orders` (the list
/// the run measured) adds `orders`, an object of the order-amplitude columns
/// (`<signal>_o<order>_<unit>` → amplitude in the signal's unit), and `order_phases_deg`, the
/// same names → phase φ of A·cos(k·Ω·t + φ) from the window's start \[°\]; both null when
/// diverged. The joint-angle rule of `p` (docs/model.md §11) adds
/// `joint_torsional_accel_rad_s2`, `joint_inertial_accel_rad_s2` and `joint_rule_ok` (both
/// within their limits).
pub fn measures_json(p: &Params, outcome: &Outcome, orders: &OrderList) -> Value {
    let mut m = Map::new();
    let values = outcome.measures.map(|m| m.to_array());
    for (i, name) in MEASURE_NAMES.iter().enumerate() {
        // a non-finite number would serialise as null silently: write null only for a
        // missing measure, and never a non-finite one (the model turns those into `diverged`)
        let value = values.map(|v| v[i]).filter(|v| v.is_finite());
        m.insert(name.to_string(), value.map_or(Value::Null, |v| json!(v)));
    }
    let info = &outcome.info;
    m.insert("steady_error".into(), steady_error_json(info.steady_error));
    m.insert(
        "settle_periods".into(),
        info.settle_periods.map_or(Value::Null, |n| json!(n)),
    );
    m.insert(
        "period_multiple".into(),
        info.period_multiple.map_or(Value::Null, |n| json!(n)),
    );
    m.insert(
        "floquet_max_abs".into(),
        info.floquet.map_or(Value::Null, |f| json!(f.max_abs)),
    );
    m.insert(
        "floquet_kind".into(),
        info.floquet.map_or(Value::Null, |f| json!(f.kind.as_str())),
    );
    m.insert(
        "poincare_dtheta_p_rad_s".into(),
        json!(info.poincare.as_slice()),
    );
    m.insert("dt_used_s".into(), json!(info.dt_used_s));
    m.insert("set_steps".into(), json!(info.set_steps));
    m.insert("status".into(), json!(outcome.status.as_str()));
    let (mut amp, mut phase) = (Map::new(), Map::new());
    if let Some(a) = &outcome.orders {
        for (name, _, s, j) in orders.columns() {
            let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
            amp.insert(name.clone(), finite(a.amplitude[s][j]));
            phase.insert(name, finite(a.phase_deg[s][j]));
        }
    }
    let or_null = |o: Map<String, Value>| match outcome.orders {
        Some(_) => Value::Object(o),
        None => Value::Null,
    };
    m.insert("orders".into(), or_null(amp));
    let j = joint_check(p);
    for (name, v) in JOINT_MEASURE_NAMES.iter().zip(j.measures()) {
        m.insert(name.to_string(), json!(v));
    }
    m.insert(
        "joint_rule_ok".into(),
        json!(j.torsional_ok() && j.inertial_ok()),
    );
    m.insert("order_phases_deg".into(), or_null(phase));
    Value::Object(m)
}

/// A `steady_error` as JSON, which has no infinity: the number; `"infinite"` for an infinite
/// estimate (the periodic mode before one exists); null where none applies (`None`: the fixed
/// mode, a run-up). A NaN, which the solver never gives, would be written null as well.
pub fn steady_error_json(steady_error: Option<f64>) -> Value {
    match steady_error {
        Some(e) if e.is_finite() => json!(e),
        Some(e) if e.is_infinite() => json!("infinite"),
        _ => Value::Null,
    }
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

/// The `sweep simulate --out DIR` folder: simulates `case` (validated) with the scalar
/// reference, measuring `orders`, and writes `DIR/timeseries.parquet` (every `every`-th step,
/// [`timeseries_columns`]) and `DIR/measures.json` ([`measures_json`], pretty-printed, written
/// atomically), creating `DIR` if needed. Returns the outcome and its measures JSON.
///
/// A failed write (a full disk, a file-size limit) leaves no partial file, names the file,
/// and leaves no half of a result folder: `timeseries.parquet` is removed when
/// `measures.json` cannot be written (and an earlier run's `measures.json`, which would
/// describe another run), and `DIR` when this call created it and it is left empty.
pub fn simulate_to_dir(
    case: &Case,
    orders: &OrderList,
    dir: &Path,
    every: u64,
) -> anyhow::Result<(Outcome, Value)> {
    let existed = dir.exists();
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let written = (|| {
        let outcome = simulate_with_timeseries(case, orders, dir, every)?;
        let j = measures_json(&case.params, &outcome, orders);
        let bytes = serde_json::to_vec_pretty(&j)?;
        if let Err(e) = write_atomically(&dir.join("measures.json"), &bytes) {
            let series = dir.join("timeseries.parquet");
            let _ = std::fs::remove_file(&series);
            let _ = std::fs::remove_file(dir.join("measures.json"));
            return Err(anyhow::anyhow!(
                "{e:#}; {} removed with it, so that {} holds no half of a result",
                series.display(),
                dir.display()
            ));
        }
        Ok((outcome, j))
    })();
    if written.is_err() && !existed {
        // (only when empty)
        let _ = std::fs::remove_dir(dir);
    }
    written
}

/// Simulates `case` with the scalar reference, measuring `orders`, writing every `every`-th
/// step of the time series to `DIR/timeseries.parquet` (`DIR` exists); returns the outcome.
fn simulate_with_timeseries(
    case: &Case,
    orders: &OrderList,
    dir: &Path,
    every: u64,
) -> anyhow::Result<Outcome> {
    let config = params_json(case).to_string();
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
    let mut observe = |s: &drivesweep_model::Sample<'_>| {
        if !s.step.is_multiple_of(every) || error.is_some() {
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
    };
    let outcome = drivesweep_model::integrate::simulate_with(
        &case.params,
        &case.simulation,
        orders,
        Some(&mut observe),
    )?;
    if let Some(e) = error {
        return Err(e);
    }
    writer.finish()?;
    Ok(outcome)
}

/// Every parameter and simulation setting of a case as a JSON object (name → value; null for
/// an absent optional one), in the order of [`PARAMS`].
pub fn params_json(case: &Case) -> Value {
    let mut m = Map::new();
    for s in PARAMS {
        let v = s.get(case);
        m.insert(
            s.name.to_string(),
            if v.is_nan() { Value::Null } else { json!(v) },
        );
    }
    Value::Object(m)
}

/// One parameter of the registry as `sweep params --json` lists it: `name`, `unit`,
/// `default` (null for an optional one absent by default), `allowed` (the range in words),
/// `design_range` (\[lo, hi\] of the paper's Table 5, or null), `source`, `description`.
pub fn param_spec_json(s: &drivesweep_model::params::ParamSpec) -> Value {
    json!({
        "name": s.name,
        "unit": s.unit,
        "default": if s.default.is_nan() { Value::Null } else { json!(s.default) },
        "allowed": s.allowed(),
        "design_range": s.design_range.map(|(a, b)| json!([a, b])),
        "source": s.source,
        "description": s.doc.trim(),
    })
}

/// The linearised modes `m` of the case `case` as `sweep modes --json` prints them:
/// `frequencies_hz` \[Hz\], `modes` (index, frequency_hz, omega_rad_per_s, dominant_dofs),
/// `stability_bound_s` (the RK4 bound 2.78/ω_max \[s\]), `stiffest_mode`, `dt_s` \[s\] and
/// `dt_stable`.
pub fn modes_json(case: &Case, m: &drivesweep_model::modes::Modes) -> Value {
    let (bound, stiffest) = m.stability_bound_s();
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
    json!({
        "frequencies_hz": m.frequencies_hz,
        "modes": list,
        "stability_bound_s": bound,
        "stiffest_mode": stiffest + 1,
        "dt_s": case.simulation.dt_s,
        "dt_stable": case.simulation.dt_s <= bound,
    })
}
