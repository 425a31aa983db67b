//! The outcome columns of a dataset row as Arrow: the fields (with their `unit` metadata) and
//! the arrays of a chunk of outcomes. One definition for the part files of `sweep run` and the
//! tables the Python package returns (`drivesweep.simulate_batch`), so both have the same
//! columns, types and units.

use std::collections::HashMap;
use std::sync::Arc;

use arrow::array::{
    ArrayRef, Float64Builder, ListBuilder, StringBuilder, UInt32Builder, UInt64Builder,
};
use arrow::datatypes::{DataType, Field};
use drivesweep_model::batch::SetOutcome;
use drivesweep_model::joints::{JOINT_MEASURE_NAMES, JOINT_MEASURE_UNITS};
use drivesweep_model::orders::SIGNALS;
use drivesweep_model::{OrderList, MEASURE_NAMES, MEASURE_UNITS};

use super::INFO_COLUMNS;

/// Field metadata holding one unit.
pub fn unit_metadata(unit: &str) -> HashMap<String, String> {
    HashMap::from([("unit".to_string(), unit.to_string())])
}

/// The fields after a row's inputs: the 12 measures, the order amplitudes of `orders`
/// (metadata `unit`, `signal`, `order` and, where `order_values` has one, `order_value`), the
/// joint-angle rule's two excitations, [`INFO_COLUMNS`] and `status`; every float column
/// carries its unit.
pub fn outcome_fields(orders: &OrderList, order_values: &[Option<f64>]) -> Vec<Field> {
    let unit = unit_metadata;
    let mut fields = Vec::new();
    for (n, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
        fields.push(Field::new(*n, DataType::Float64, true).with_metadata(unit(u)));
    }
    for (n, u, s, j) in orders.columns() {
        let mut meta = unit(u);
        meta.insert("signal".into(), SIGNALS[s].name.into());
        meta.insert("order".into(), orders.orders()[j].text());
        if let Some(Some(v)) = order_values.get(j) {
            meta.insert("order_value".into(), format!("{v}"));
        }
        fields.push(Field::new(n, DataType::Float64, true).with_metadata(meta));
    }
    for (n, u) in JOINT_MEASURE_NAMES.iter().zip(JOINT_MEASURE_UNITS) {
        fields.push(Field::new(*n, DataType::Float64, true).with_metadata(unit(u)));
    }
    for (n, u) in INFO_COLUMNS {
        let data_type = match n {
            "settle_periods" | "set_steps" => DataType::UInt64,
            "period_multiple" => DataType::UInt32,
            _ => DataType::Float64,
        };
        fields.push(Field::new(n, data_type, true).with_metadata(unit(u)));
    }
    fields.push(Field::new("floquet_max_abs", DataType::Float64, true).with_metadata(unit("-")));
    fields.push(Field::new("floquet_kind", DataType::Utf8, true));
    fields.push(
        Field::new(
            "poincare_dtheta_p_rad_s",
            DataType::List(Arc::new(Field::new_list_field(DataType::Float64, true))),
            true,
        )
        .with_metadata(unit("rad/s")),
    );
    fields.push(Field::new("status", DataType::Utf8, false));
    fields
}

/// The arrays of [`outcome_fields`] for rows of `(outcome, joint excitations)`, `None` for a
/// point the model refused (its measures null, its status `invalid`); `n_orders` is the
/// number of order-amplitude columns.
pub fn outcome_arrays(
    rows: &[(Option<SetOutcome>, Option<[f64; 2]>)],
    n_orders: usize,
) -> Vec<ArrayRef> {
    let n = rows.len();
    let builders = |k: usize| -> Vec<Float64Builder> {
        (0..k).map(|_| Float64Builder::with_capacity(n)).collect()
    };
    let mut meas = builders(MEASURE_NAMES.len());
    let mut orders = builders(n_orders);
    let mut joints = builders(JOINT_MEASURE_NAMES.len());
    let mut steady_error = Float64Builder::with_capacity(n);
    let mut settle_periods = UInt64Builder::with_capacity(n);
    let mut period_multiple = UInt32Builder::with_capacity(n);
    let mut dt_used = Float64Builder::with_capacity(n);
    let mut set_steps = UInt64Builder::with_capacity(n);
    let mut floquet_max_abs = Float64Builder::with_capacity(n);
    let mut floquet_kind = StringBuilder::with_capacity(n, n * 8);
    let mut poincare = ListBuilder::new(Float64Builder::new());
    let mut status = StringBuilder::with_capacity(n, n * 8);
    for (outcome, joint) in rows {
        let m = outcome.and_then(|o| o.measures).map(|m| m.to_array());
        for (k, b) in meas.iter_mut().enumerate() {
            b.append_option(m.map(|m| m[k]));
        }
        let o = outcome.and_then(|o| o.orders).map(|o| o.values());
        for (k, b) in orders.iter_mut().enumerate() {
            b.append_option(o.as_ref().map(|o| o[k]));
        }
        for (k, b) in joints.iter_mut().enumerate() {
            b.append_option(joint.map(|j| j[k]));
        }
        let info = outcome.map(|o| o.info);
        steady_error.append_option(info.and_then(|i| i.steady_error));
        settle_periods.append_option(info.and_then(|i| i.settle_periods).map(u64::from));
        period_multiple.append_option(info.and_then(|i| i.period_multiple));
        dt_used.append_option(info.map(|i| i.dt_used_s));
        set_steps.append_option(info.map(|i| i.set_steps));
        let floquet = info.and_then(|i| i.floquet);
        floquet_max_abs.append_option(floquet.map(|f| f.max_abs));
        floquet_kind.append_option(floquet.map(|f| f.kind.as_str()));
        match info {
            Some(i) => {
                poincare.values().append_slice(i.poincare.as_slice());
                poincare.append(true);
            }
            None => poincare.append(false),
        }
        status.append_value(match outcome {
            Some(o) => o.status.as_str(),
            None => "invalid",
        });
    }
    let mut arrays: Vec<ArrayRef> = Vec::new();
    arrays.extend(meas.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
    arrays.extend(orders.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
    arrays.extend(joints.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
    arrays.push(Arc::new(steady_error.finish()));
    arrays.push(Arc::new(settle_periods.finish()));
    arrays.push(Arc::new(period_multiple.finish()));
    arrays.push(Arc::new(dt_used.finish()));
    arrays.push(Arc::new(set_steps.finish()));
    arrays.push(Arc::new(floquet_max_abs.finish()));
    arrays.push(Arc::new(floquet_kind.finish()));
    arrays.push(Arc::new(poincare.finish()));
    arrays.push(Arc::new(status.finish()));
    arrays
}
