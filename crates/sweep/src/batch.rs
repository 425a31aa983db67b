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
use drivesweep_model::params::{self, Kind, ParamSpec};
use drivesweep_model::{Case, ModelError, OrderList, Params, Simulation};
use rayon::prelude::*;

use crate::run::table::{outcome_arrays, outcome_fields, unit_metadata};
use crate::threads::check_threads;

/// The most rows one call of [`simulate_columns`] may simulate (1,000,000). The table it
/// returns holds every row in memory (about 0.6 kB a row with the default orders, so 0.6 GB at
/// the bound, on top of the caller's columns); a larger design belongs in a sweep file, whose
/// `sweep run` streams its rows to Parquet, or in calls of at most this many rows each.
pub const MAX_BATCH_ROWS: usize = 1_000_000;

/// Rows built, simulated and turned into one Arrow record batch at a time: the parameter sets
/// and the outcomes in memory at once never exceed a chunk, whatever the number of rows.
const CHUNK_ROWS: usize = 16_384;

/// Simulates one parameter set per row of `columns` (the values of the parameters `names`,
/// `names[k]` naming `columns[k]`) on the batch integrator and returns the table as record
/// batches of up to 16,384 rows each (at least one, all with one schema): the input columns as
/// given (Float64, not null, metadata `unit`: the parameter's unit), then the outcome columns
/// of [`outcome_fields`] for `orders` (the texts of `--orders`, `["2", "mesh"]`; `None`: the
/// default list), each order's value in its field metadata when every row has the same one;
/// the schema's metadata holds `drivesweep.engine_version`.
///
/// A value is in the parameter's unit (`speed_rpm` in rpm, `backlash_mm` in mm, `dt_s` in s),
/// a flag 0 or 1, NaN for an optional parameter left out. Every row must have the same
/// simulation setting (the batch runs one). The batch runs on `threads` worker threads (a
/// rayon pool of its own; `None`: the caller's pool, by default every core).
///
/// Every row is validated before the first is simulated, and nothing is allocated in
/// proportion to the rows before the values are checked: a bad value is refused at once,
/// however long the columns.
///
/// # Errors
///
/// The messages of `sweep` (printed after `error: `), checked in this order:
/// - a column: its name unknown (`column `speed`: unknown parameter `speed`; did you mean
///   `speed_rpm`?`), given twice, or its length not the first column's; `names` and
///   `columns` of different lengths;
/// - more than [`MAX_BATCH_ROWS`] rows;
/// - a row and a parameter: a value out of the parameter's range (`row 1: parameter
///   `backlash_mm` = -2 is not allowed: …`), a NaN where the parameter is not optional (the
///   first column by name order, then the first row);
/// - `orders: …`: an order text that does not parse;
/// - `threads: … is not allowed (allowed: 1 to 4096 …)` ([`check_threads`]);
/// - a row the model refuses (`row 0: parameter `steady_tol` = 0 is not allowed: (0, 1)`),
///   or one whose simulation setting differs from row 0's (`row 1: parameter `dt_s` = … is
///   not allowed: one simulation setting for the whole batch: … as in set 0`): the first such
///   row by index.
pub fn simulate_columns(
    names: &[String],
    columns: &[&[f64]],
    orders: Option<&[String]>,
    threads: Option<usize>,
) -> anyhow::Result<Vec<RecordBatch>> {
    let specs = column_specs(names, columns)?;
    check_values(&specs, columns)?;
    let given = orders
        .map(|texts| OrderList::parse(texts).map_err(|e| anyhow::anyhow!("orders: {e}")))
        .transpose()?;
    // the lowest ripple order of the rows: `fluct` is no order where it is 0
    let lowest_ripple = names
        .iter()
        .position(|n| n == "fluct_order")
        .map_or(Params::default().fluct_order, |k| {
            columns[k].iter().copied().fold(f64::INFINITY, f64::min)
        });
    let orders =
        OrderList::for_case(given, lowest_ripple).map_err(|e| anyhow::anyhow!("orders: {e}"))?;
    let threads = threads
        .map(|n| check_threads(n as u64))
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let table = Table {
        names,
        specs: &specs,
        columns,
        orders: &orders,
    };
    match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(|| table.simulate()),
        None => table.simulate(),
    }
}

/// What validating every row finds: the one simulation setting, and each order's value when
/// every row has the same one.
type Validated = (Setting, Vec<Option<f64>>);

/// A checked batch of columns on its way to a table.
struct Table<'a> {
    names: &'a [String],
    specs: &'a [&'static ParamSpec],
    columns: &'a [&'a [f64]],
    orders: &'a OrderList,
}

impl Table<'_> {
    /// Rows of the batch.
    fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }

    /// The case of row `i`: the defaults with the row's values set.
    fn case(&self, i: usize) -> Case {
        let mut case = Case::default();
        for (spec, col) in self.specs.iter().zip(self.columns) {
            spec.set_unchecked(&mut case, col[i]);
        }
        case
    }

    /// The cases of rows `[a, b)`.
    fn cases(&self, a: usize, b: usize) -> Vec<Case> {
        (a..b).into_par_iter().map(|i| self.case(i)).collect()
    }

    /// Validates every row (chunk by chunk, nothing kept), then simulates them chunk by chunk
    /// into record batches.
    fn simulate(&self) -> anyhow::Result<Vec<RecordBatch>> {
        let rows = self.rows();
        let (setting, order_values) = self
            .validate()
            .map_err(|(i, e)| anyhow::anyhow!("row {i}: {e}"))?;
        let schema = Arc::new(self.schema(&order_values));
        let options = BatchOptions {
            orders: *self.orders,
            ..BatchOptions::default()
        };
        let mut batches = Vec::with_capacity(rows.div_ceil(CHUNK_ROWS).max(1));
        let mut a = 0;
        loop {
            let b = (a + CHUNK_ROWS).min(rows);
            let sets: Vec<Params> = self.cases(a, b).iter().map(|c| c.params).collect();
            let outcomes = simulate_validated(&sets, &setting, &options);
            let joined: Vec<_> = outcomes
                .into_iter()
                .zip(&sets)
                .map(|(o, p)| (Some(o), Some(joint_check(p).measures())))
                .collect();
            let mut arrays: Vec<ArrayRef> = self
                .columns
                .iter()
                .map(|c| Arc::new(Float64Array::from(c[a..b].to_vec())) as ArrayRef)
                .collect();
            arrays.extend(outcome_arrays(&joined, self.orders.columns().len()));
            batches.push(RecordBatch::try_new(schema.clone(), arrays)?);
            a = b;
            if a >= rows {
                return Ok(batches);
            }
        }
    }

    /// The table's schema: the input columns, then the outcome columns.
    fn schema(&self, order_values: &[Option<f64>]) -> Schema {
        let mut fields: Vec<Field> = self
            .names
            .iter()
            .zip(self.specs)
            .map(|(n, s)| {
                Field::new(n, DataType::Float64, false).with_metadata(unit_metadata(s.unit))
            })
            .collect();
        fields.extend(outcome_fields(self.orders, order_values));
        Schema::new(fields).with_metadata(
            [(
                "drivesweep.engine_version".to_string(),
                drivesweep_model::VERSION.to_string(),
            )]
            .into_iter()
            .collect::<HashMap<String, String>>(),
        )
    }

    /// Validates every row with its own simulation setting, and checks that they all share
    /// the first row's (a batch runs one setting): the error names the first bad row by index.
    /// Returns the setting and each order's value when every row has the same one (as in a
    /// dataset's metadata).
    fn validate(&self) -> Result<Validated, (usize, ModelError)> {
        let rows = self.rows();
        let first = (rows > 0).then(|| Setting::of(&self.case(0).simulation));
        let orders = self.orders.orders();
        // per order: the value of row 0, and whether every row so far had it
        let mut values: Vec<(f64, bool)> = Vec::new();
        for a in (0..rows).step_by(CHUNK_ROWS) {
            let cases = self.cases(a, (a + CHUNK_ROWS).min(rows));
            // the batch's own checks of each set (its validation; a run-up is refused
            // there), in parallel; the first bad row by index wins
            let checks: Vec<Result<(), ModelError>> = cases
                .par_iter()
                .map(|c| {
                    validate_batch(std::slice::from_ref(&c.params), &c.simulation)
                        .map(|_| ())
                        .map_err(|(_, e)| e)
                })
                .collect();
            for (j, (case, check)) in cases.iter().zip(checks).enumerate() {
                let i = a + j;
                check.map_err(|e| (i, e))?;
                if Some(Setting::of(&case.simulation)) != first {
                    return Err((i, differing_setting(case, first)));
                }
                let p = &case.params;
                if values.is_empty() {
                    values = orders
                        .iter()
                        .map(|o| (o.value_of(p.fluct_order, p.pinion_teeth), true))
                        .collect();
                }
                for (o, (v, same)) in orders.iter().zip(values.iter_mut()) {
                    *same &= o.value_of(p.fluct_order, p.pinion_teeth) == *v;
                }
            }
        }
        let setting = first.unwrap_or_else(|| Setting::of(&Simulation::default()));
        Ok((
            setting,
            values
                .into_iter()
                .map(|(v, same)| same.then_some(v))
                .collect(),
        ))
    }
}

/// The error of a row whose simulation setting is not `first`'s (row 0's).
fn differing_setting(case: &Case, first: Option<Setting>) -> ModelError {
    ModelError::InvalidParameter {
        name: "dt_s".into(),
        value: case.simulation.dt_s,
        allowed: format!(
            "one simulation setting for the whole batch: {} as in set 0",
            first.map_or_else(String::new, |f| f.describe())
        ),
    }
}

/// The parameter each column names, checked: names known and not repeated, every column as
/// long as the first, at most [`MAX_BATCH_ROWS`] rows.
fn column_specs(names: &[String], columns: &[&[f64]]) -> anyhow::Result<Vec<&'static ParamSpec>> {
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
    anyhow::ensure!(
        rows <= MAX_BATCH_ROWS,
        "{rows} rows, more than the {MAX_BATCH_ROWS} one batch may have (allowed: 0 to \
         {MAX_BATCH_ROWS} rows a call): simulate the design in slices of at most \
         {MAX_BATCH_ROWS} rows, or as a sweep file with `sweep run`, which streams its rows to \
         Parquet"
    );
    Ok(specs)
}

/// Checks every value against its parameter, column by column and row by row, without
/// building any row: a value out of the parameter's range, or a NaN where the parameter is not
/// optional, names the row and the parameter.
fn check_values(specs: &[&'static ParamSpec], columns: &[&[f64]]) -> anyhow::Result<()> {
    for (spec, col) in specs.iter().zip(columns) {
        for (i, &v) in col.iter().enumerate() {
            if v.is_nan() && spec.kind != Kind::Optional {
                anyhow::bail!(
                    "row {i}: parameter `{}` cannot be null: allowed {}",
                    spec.name,
                    spec.allowed()
                );
            }
            spec.check(v).map_err(|e| anyhow::anyhow!("row {i}: {e}"))?;
        }
    }
    Ok(())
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
        let batches = simulate_columns(&n, &[&inertia, &backlash], None, Some(1)).unwrap();
        assert_eq!(batches.len(), 1);
        let batch = &batches[0];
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
        assert_eq!(unit_of(batch, "flywheel_inertia_kgm2").unwrap(), "kg·m²");
        assert_eq!(unit_of(batch, "backlash_mm").unwrap(), "mm");
        for (m, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
            assert_eq!(unit_of(batch, m).as_deref(), Some(u), "{m}");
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
        // the engine's one bound on threads (the CLI's `--threads` has the same)
        for t in [0, 4097, 1_000_000_000] {
            let e = simulate_columns(&n, &[&[0.1]], None, Some(t)).unwrap_err();
            assert_eq!(format!("{e:#}"), crate::threads_refused(t), "{t}");
        }
    }

    #[test]
    fn more_rows_than_the_bound_are_refused_before_any_value_is_read() {
        // Regression: 1e7 rows (even all NaN) were built into cases, 8 GB, before row 0 was
        // refused. Rows over the bound are refused from the lengths alone.
        let nan = vec![f64::NAN; MAX_BATCH_ROWS + 1];
        let e = simulate_columns(&names(&["speed_rpm"]), &[&nan], None, None).unwrap_err();
        let e = format!("{e:#}");
        assert!(
            e.starts_with("1000001 rows, more than the 1000000 one batch may have")
                && e.contains("0 to 1000000 rows")
                && e.contains("sweep run"),
            "{e}"
        );
        // at the bound the values are checked: row 0 is refused, nothing simulated
        let e = simulate_columns(&names(&["speed_rpm"]), &[&nan[1..]], None, None).unwrap_err();
        assert!(format!("{e:#}").starts_with("row 0: parameter `speed_rpm` cannot be null"));
    }

    #[test]
    fn rows_beyond_a_chunk_come_in_several_record_batches_in_order() {
        // the fixed mode with one RK4 step a row keeps this cheap
        let n = names(&[
            "periodic_steady_state",
            "settle_s",
            "window_s",
            "backlash_mm",
        ]);
        let rows = CHUNK_ROWS + 3;
        let backlash: Vec<f64> = (0..rows).map(|i| 0.1 + 1e-6 * i as f64).collect();
        let cols: [&[f64]; 4] = [
            &vec![0.0; rows],
            &vec![0.0; rows],
            &vec![1e-5; rows],
            &backlash,
        ];
        let batches = simulate_columns(&n, &cols, None, Some(2)).unwrap();
        assert_eq!(
            batches.iter().map(|b| b.num_rows()).collect::<Vec<_>>(),
            vec![CHUNK_ROWS, 3]
        );
        assert!(batches.iter().all(|b| b.schema() == batches[0].schema()));
        let got: Vec<f64> = batches
            .iter()
            .flat_map(|b| {
                let c = b.column(3).as_any().downcast_ref::<Float64Array>().unwrap();
                c.values().to_vec()
            })
            .collect();
        assert_eq!(got, backlash);
        // a bad row in the second chunk is found before any is simulated
        let mut dt = vec![1e-5; rows];
        dt[CHUNK_ROWS + 1] = 2e-5;
        let n = names(&["periodic_steady_state", "settle_s", "window_s", "dt_s"]);
        let cols: [&[f64]; 4] = [&vec![0.0; rows], &vec![0.0; rows], &vec![2e-5; rows], &dt];
        let e = simulate_columns(&n, &cols, None, None).unwrap_err();
        assert!(
            format!("{e:#}").starts_with(&format!("row {}: parameter `dt_s`", CHUNK_ROWS + 1)),
            "{e:#}"
        );
    }
}
