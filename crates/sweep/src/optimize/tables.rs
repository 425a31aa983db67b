//! The Parquet tables of an optimisation: `generations.parquet` and `pareto.parquet`, a unit on
//! every column.

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;

use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::DataType;
use arrow::record_batch::RecordBatch;

use super::{Evaluation, Objective, Plan};
use crate::dataset::sink::{unit_field, Table, TableSink};
use crate::study::optimization_file::Algorithm;

/// The values of one column.
pub(crate) enum ColumnData {
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Floats; `None` is null.
    F64(Vec<Option<f64>>),
    /// Strings.
    Str(Vec<String>),
}

/// One column: name, unit, values.
pub(crate) struct Column {
    name: String,
    unit: String,
    data: ColumnData,
}

/// Writes `columns` as one Parquet file, each column's unit in its Arrow field metadata, through
/// `partial` (a temporary name on the same filesystem) renamed to `path` when complete.
pub(crate) fn write_table(
    path: &Path,
    partial: &Path,
    columns: Vec<Column>,
    metadata: &[(String, String)],
) -> anyhow::Result<()> {
    let mut fields = Vec::with_capacity(columns.len());
    let mut arrays: Vec<ArrayRef> = Vec::with_capacity(columns.len());
    for c in columns {
        let (data_type, nullable, array): (DataType, bool, ArrayRef) = match c.data {
            ColumnData::U64(v) => (DataType::UInt64, false, Arc::new(UInt64Array::from(v))),
            ColumnData::F64(v) => (DataType::Float64, true, Arc::new(Float64Array::from(v))),
            ColumnData::Str(v) => (DataType::Utf8, false, Arc::new(StringArray::from(v))),
        };
        fields.push(unit_field(&c.name, data_type, nullable, &c.unit));
        arrays.push(array);
    }
    let table = Table::new(fields, metadata);
    let batch = RecordBatch::try_new(table.schema()?, arrays)?;
    let mut sink = TableSink::begin(path, partial, &table)?;
    sink.write_batch(&batch)
        .and_then(|()| sink.finish())
        .with_context(|| format!("cannot write {}", partial.display()))?;
    Ok(())
}

/// One row of `generations.parquet` or `pareto.parquet`.
pub(crate) struct Row<'e> {
    pub(super) generation: u64,
    pub(super) candidate: u64,
    pub(super) variables: &'e [f64],
    pub(super) evaluation: &'e Evaluation,
    pub(super) rank_crowding: Option<(u64, f64)>,
    pub(super) origin: &'static str,
}

/// Name of the raw-measure column of objective `o` at operating point `k`.
fn raw_column(plan: &Plan, o: &Objective, k: usize) -> String {
    if plan.operating_points.len() == 1 {
        o.measure.to_string()
    } else {
        format!("{}_op{k}", o.measure)
    }
}

/// The columns of a table of candidates; `index_columns` names the leading integer columns.
pub(crate) fn candidate_columns(plan: &Plan, rows: &[Row], index_columns: &[&str]) -> Vec<Column> {
    let ranked =
        index_columns.contains(&"generation") && plan.optimiser.algorithm() == Algorithm::Nsga2;
    let mut cols = Vec::new();
    let u = |name: &str, values: Vec<u64>| Column {
        name: name.to_string(),
        unit: "-".to_string(),
        data: ColumnData::U64(values),
    };
    if index_columns.contains(&"generation") {
        cols.push(u("generation", rows.iter().map(|r| r.generation).collect()));
    }
    let first = if index_columns.contains(&"point") {
        "point"
    } else {
        "candidate"
    };
    cols.push(u(first, rows.iter().map(|r| r.candidate).collect()));
    for (j, v) in plan.variables.iter().enumerate() {
        cols.push(Column {
            name: v.spec.name.to_string(),
            unit: v.spec.unit.to_string(),
            data: ColumnData::F64(rows.iter().map(|r| Some(r.variables[j])).collect()),
        });
    }
    for o in &plan.objectives {
        for k in 0..plan.operating_points.len() {
            cols.push(Column {
                name: raw_column(plan, o, k),
                unit: o.unit.to_string(),
                data: ColumnData::F64(
                    rows.iter()
                        .map(|r| r.evaluation.outcomes[k].1.map(|m| m.to_array()[o.index]))
                        .collect(),
                ),
            });
        }
    }
    for (i, o) in plan.objectives.iter().enumerate() {
        cols.push(Column {
            name: format!("{}_rel", o.measure),
            unit: "-".to_string(),
            data: ColumnData::F64(
                rows.iter()
                    .map(|r| Some(r.evaluation.relative[i]))
                    .collect(),
            ),
        });
    }
    cols.push(Column {
        name: "fitness".to_string(),
        unit: "-".to_string(),
        data: ColumnData::F64(rows.iter().map(|r| Some(r.evaluation.fitness)).collect()),
    });
    if ranked {
        cols.push(u(
            "rank",
            rows.iter()
                .map(|r| r.rank_crowding.map_or(0, |(rank, _)| rank))
                .collect(),
        ));
        cols.push(Column {
            name: "crowding".to_string(),
            unit: "-".to_string(),
            data: ColumnData::F64(
                rows.iter()
                    .map(|r| r.rank_crowding.map(|(_, c)| c))
                    .collect(),
            ),
        });
    }
    cols.push(Column {
        name: "status".to_string(),
        unit: "-".to_string(),
        data: ColumnData::Str(
            rows.iter()
                .map(|r| r.evaluation.status.as_str().to_string())
                .collect(),
        ),
    });
    if index_columns.contains(&"generation") {
        cols.push(Column {
            name: "origin".to_string(),
            unit: "-".to_string(),
            data: ColumnData::Str(rows.iter().map(|r| r.origin.to_string()).collect()),
        });
    }
    cols
}
