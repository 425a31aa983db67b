//! A batch given as named columns, one parameter set per row, simulated on the batch
//! integrator into one Arrow table with units: what the Python package's
//! `drivesweep.simulate_batch` returns ([`simulate_columns`]).
//!
//! A column is named as `--set NAME=VALUE` names a parameter: a driveline parameter or a
//! simulation setting (`dt_s`, `steady_tol`, …), in the parameter's own unit (see `sweep
//! params`); a row is the defaults with that row's values set. The table is a dataset's row
//! (without `point_id`): the input columns, then the outcome columns of [`run::table`](crate::run::table)
//! (measures, order amplitudes, joints, steady_error, settle_periods, period_multiple,
//! dt_used_s, set_steps, status), every float column with its `unit` in the field metadata.

use std::collections::HashMap;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, RecordBatch};
use arrow::datatypes::{DataType, Field, Schema};
use drivesweep_model::batch::{simulate_validated, validate_batch, BatchOptions, Setting};
use drivesweep_model::joints::joint_check;
use drivesweep_model::params::{self, Kind};
use drivesweep_model::{Case, ModelError, OrderList, Params, Simulation};
use rayon::prelude::*;

use crate::run::table::{outcome_arrays, outcome_fields, unit_metadata};

/// Simulates one parameter set per row of `columns` (the values of the parameters `names`,
/// `names[k]` naming `columns[k]`) on the batch integrator and returns the table: the input
/// columns as given (Float64, not null, metadata `unit`: the parameter's unit), then the
/// outcome columns of [`outcome_fields`] for `orders` (the texts of `--orders`, `["2",
/// "mesh"]`; `None`: the default list), each order's value in its field metadata when every
/// row has the same one; the schema's metadata holds `drivesweep.engine_version`.
///
/// A value is in the parameter's unit (`speed_rpm` in rpm, `backlash_mm` in mm, `dt_s` in s),
/// a flag 0 or 1, NaN for an optional parameter left out. Every row must have the same
/// simulation setting (the batch runs one). The batch runs on `threads` worker threads (a
/// rayon pool of its own; `None`: the caller's pool, by default every core).
///
/// # Errors
///
/// The messages of `sweep` (printed after `error: `), checked in this order:
/// - a column: its name unknown (`column `speed`: unknown parameter `speed`; did you mean
///   `speed_rpm`?`), given twice, or its length not the first column's; `names` and
///   `columns` of different lengths;
/// - a row and a parameter: a value out of the parameter's range (`row 1: parameter
///   `backlash_mm` = -2 is not allowed: …`), a NaN where the parameter is not optional;
/// - `orders: …`: an order text that does not parse;
/// - `threads must be at least 1`;
/// - a row the model refuses (`row 0: parameter `steady_tol` = 0 is not allowed: (0, 1)`),
///   or one whose simulation setting differs from row 0's (`row 1: parameter `dt_s` = … is
///   not allowed: one simulation setting for the whole batch: … as in set 0`): the first such
///   row by index.
pub fn simulate_columns(
    names: &[String],
    columns: &[&[f64]],
    orders: Option<&[String]>,
    threads: Option<usize>,
) -> anyhow::Result<RecordBatch> {
    let cases = column_cases(names, columns)?;
    let sets: Vec<Params> = cases.iter().map(|c| c.params).collect();
    let orders = match orders {
        Some(texts) => OrderList::parse(texts).map_err(|e| anyhow::anyhow!("orders: {e}"))?,
        None => OrderList::default(),
    };
    let simulate = || -> anyhow::Result<Vec<_>> {
        let setting = validate_rows(&cases).map_err(|(i, e)| anyhow::anyhow!("row {i}: {e}"))?;
        let options = BatchOptions {
            orders,
            ..BatchOptions::default()
        };
        Ok(simulate_validated(&sets, &setting, &options))
    };
    let outcomes = match threads {
        Some(n) => {
            anyhow::ensure!(n >= 1, "threads must be at least 1");
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()?
                .install(simulate)?
        }
        None => simulate()?,
    };
    // an order's value in the metadata when every row has the same one (as in a dataset)
    let order_values: Vec<Option<f64>> = orders
        .orders()
        .iter()
        .map(|o| {
            let mut values = sets
                .iter()
                .map(|p| o.value_of(p.fluct_order, p.pinion_teeth));
            let first = values.next()?;
            values.all(|v| v == first).then_some(first)
        })
        .collect();
    let mut fields: Vec<Field> = names
        .iter()
        .map(|n| {
            let unit = params::spec(n).map_or("-", |s| s.unit);
            Field::new(n, DataType::Float64, false).with_metadata(unit_metadata(unit))
        })
        .collect();
    fields.extend(outcome_fields(&orders, &order_values));
    let rows: Vec<_> = outcomes
        .into_iter()
        .zip(&sets)
        .map(|(o, p)| (Some(o), Some(joint_check(p).measures())))
        .collect();
    let mut arrays: Vec<ArrayRef> = columns
        .iter()
        .map(|c| Arc::new(Float64Array::from(c.to_vec())) as ArrayRef)
        .collect();
    arrays.extend(outcome_arrays(&rows, orders.columns().len()));
    let schema = Schema::new(fields).with_metadata(
        [(
            "drivesweep.engine_version".to_string(),
            drivesweep_model::VERSION.to_string(),
        )]
        .into_iter()
        .collect::<HashMap<String, String>>(),
    );
    Ok(RecordBatch::try_new(Arc::new(schema), arrays)?)
}

/// The cases of a batch: the defaults, each row overridden by the named columns (parameters
/// or simulation settings). Errors name the column (an unknown name with the closest known
/// ones) or the row and the parameter (a value out of its range, a null where none is
/// allowed).
fn column_cases(names: &[String], columns: &[&[f64]]) -> anyhow::Result<Vec<Case>> {
    anyhow::ensure!(
        names.len() == columns.len(),
        "{} names for {} columns",
        names.len(),
        columns.len()
    );
    let rows = columns.first().map_or(0, |c| c.len());
    let mut specs = Vec::with_capacity(names.len());
    for (k, (name, col)) in names.iter().zip(columns).enumerate() {
        let spec = params::lookup(name).map_err(|e| anyhow::anyhow!("column `{name}`: {e}"))?;
        anyhow::ensure!(!names[..k].contains(name), "column `{name}` given twice");
        anyhow::ensure!(
            col.len() == rows,
            "column `{name}` has {} rows, column `{}` {rows}",
            col.len(),
            names[0]
        );
        specs.push(spec);
    }
    let mut sets = vec![Case::default(); rows];
    for (spec, col) in specs.iter().zip(columns) {
        for (i, (p, &v)) in sets.iter_mut().zip(col.iter()).enumerate() {
            if v.is_nan() && spec.kind != Kind::Optional {
                anyhow::bail!(
                    "row {i}: parameter `{}` cannot be null: allowed {}",
                    spec.name,
                    spec.allowed()
                );
            }
            spec.check(v).map_err(|e| anyhow::anyhow!("row {i}: {e}"))?;
            spec.set_unchecked(p, v);
        }
    }
    Ok(sets)
}

/// Validates every row with its own simulation setting, and checks that they all share the
/// first row's (a batch runs one setting): the error names the first bad row by index.
fn validate_rows(cases: &[Case]) -> Result<Setting, (usize, ModelError)> {
    // the batch's own checks of each set (its validation; a run-up is refused there), in
    // parallel; the first bad row by index wins
    let checks: Vec<Result<(), ModelError>> = cases
        .par_iter()
        .map(|c| {
            validate_batch(std::slice::from_ref(&c.params), &c.simulation)
                .map(|_| ())
                .map_err(|(_, e)| e)
        })
        .collect();
    let first = cases.first().map(|c| Setting::of(&c.simulation));
    for (i, (case, check)) in cases.iter().zip(checks).enumerate() {
        check.map_err(|e| (i, e))?;
        if Some(Setting::of(&case.simulation)) != first {
            let f = first.expect("non-empty");
            return Err((
                i,
                ModelError::InvalidParameter {
                    name: "dt_s".into(),
                    value: case.simulation.dt_s,
                    allowed: format!(
                        "one simulation setting for the whole batch: {} as in set 0",
                        f.describe()
                    ),
                },
            ));
        }
    }
    Ok(first.unwrap_or_else(|| Setting::of(&Simulation::default())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{Array, StringArray};
    use drivesweep_model::{MEASURE_NAMES, MEASURE_UNITS};

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    fn unit_of(batch: &RecordBatch, column: &str) -> Option<String> {
        let schema = batch.schema();
        let field = schema.field_with_name(column).unwrap();
        field.metadata().get("unit").cloned()
    }

    #[test]
    fn two_rows_give_the_inputs_then_the_outcome_columns_with_units() {
        let n = names(&["flywheel_inertia_kgm2", "backlash_mm"]);
        let inertia = [0.1, 0.2];
        let backlash = [0.1, 0.15];
        let batch = simulate_columns(&n, &[&inertia, &backlash], None, Some(1)).unwrap();
        assert_eq!(batch.num_rows(), 2);
        let orders = OrderList::default();
        let expected: Vec<String> = n
            .iter()
            .cloned()
            .chain(
                outcome_fields(&orders, &[])
                    .iter()
                    .map(|f| f.name().clone()),
            )
            .collect();
        let got: Vec<String> = batch
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(got, expected);
        assert_eq!(unit_of(&batch, "flywheel_inertia_kgm2").unwrap(), "kg·m²");
        assert_eq!(unit_of(&batch, "backlash_mm").unwrap(), "mm");
        for (m, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
            assert_eq!(unit_of(&batch, m).as_deref(), Some(u), "{m}");
        }
        assert_eq!(
            batch.schema().metadata()["drivesweep.engine_version"],
            drivesweep_model::VERSION
        );
        let inputs = batch
            .column(1)
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap();
        assert_eq!(inputs.values().to_vec(), backlash.to_vec());
        let status = batch
            .column_by_name("status")
            .unwrap()
            .as_any()
            .downcast_ref::<StringArray>()
            .unwrap();
        assert_eq!(status.null_count(), 0);
        assert!((0..2).all(|i| status.value(i) != "invalid"));
    }

    #[test]
    fn an_unknown_column_is_named_with_the_closest_name() {
        let e = simulate_columns(&names(&["speed"]), &[&[1000.0]], None, None).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "column `speed`: unknown parameter `speed`; did you mean `speed_rpm`?"
        );
    }

    #[test]
    fn rows_with_different_settings_are_refused_at_the_second() {
        let e = simulate_columns(&names(&["dt_s"]), &[&[1e-5, 2e-5]], None, Some(1)).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "row 1: parameter `dt_s` = 0.00002 is not allowed: one simulation setting for the \
             whole batch: dt_s = 1e-5 s, periodic steady state with steady_tol = 1e-6, \
             max_settle_periods = 2000, window_periods = 1 as in set 0"
        );
    }

    #[test]
    fn a_bad_row_is_named() {
        let e = simulate_columns(&names(&["steady_tol"]), &[&[0.0]], None, None).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "row 0: parameter `steady_tol` = 0 is not allowed: (0, 1)"
        );
        let e = simulate_columns(&names(&["backlash_mm"]), &[&[0.1, -2.0]], None, None);
        assert_eq!(
            format!("{:#}", e.unwrap_err()),
            "row 1: parameter `backlash_mm` = -2 is not allowed: [0, 10] mm"
        );
    }

    #[test]
    fn bad_orders_and_threads_are_refused() {
        let n = names(&["backlash_mm"]);
        let e = simulate_columns(&n, &[&[0.1]], Some(&names(&["nope"])), None).unwrap_err();
        assert!(format!("{e:#}").starts_with("orders: "), "{e:#}");
        let e = simulate_columns(&n, &[&[0.1]], None, Some(0)).unwrap_err();
        assert_eq!(format!("{e:#}"), "threads must be at least 1");
    }
}
