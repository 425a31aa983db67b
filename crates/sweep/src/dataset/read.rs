//! The one reader of result folders: a sweep dataset's part files streamed in record batches,
//! typed columns by name, and the JSON and YAML files written beside them.

use std::fs::File;
use std::path::Path;

use anyhow::{anyhow, Context};
use arrow::array::{Array, Float64Array, RecordBatch, StringArray, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use serde_json::Value;

use super::layout::part_files;

/// Rows per record batch when streaming a dataset.
pub(crate) const BATCH_ROWS: usize = 65_536;

/// Streams the record batches of a Parquet file to `f`.
pub(crate) fn for_each_batch(
    path: &Path,
    mut f: impl FnMut(&RecordBatch) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .with_context(|| format!("cannot read {}", path.display()))?
        .with_batch_size(BATCH_ROWS)
        .build()?;
    for batch in reader {
        let batch = batch.with_context(|| format!("cannot read {}", path.display()))?;
        f(&batch)?;
    }
    Ok(())
}

/// Streams every record batch of a sweep dataset's parts to `f`, part by part. A long read
/// (a dataset of many millions of rows) says how far it is on stderr every 5 s, as `what:
/// N of M rows read (P %), T s`.
pub fn for_each_dataset_batch(
    dir: &Path,
    what: &str,
    mut f: impl FnMut(&RecordBatch) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let parts = part_files(dir)?;
    let mut total = 0i64;
    for part in &parts {
        let file = File::open(part).with_context(|| format!("cannot open {}", part.display()))?;
        total += ParquetRecordBatchReaderBuilder::try_new(file)
            .with_context(|| format!("cannot read {}", part.display()))?
            .metadata()
            .file_metadata()
            .num_rows();
    }
    let start = std::time::Instant::now();
    let mut last = start;
    let mut done = 0i64;
    for part in &parts {
        for_each_batch(part, |b| {
            f(b)?;
            done += b.num_rows() as i64;
            if last.elapsed() >= std::time::Duration::from_secs(5) {
                last = std::time::Instant::now();
                eprintln!(
                    "{what}: {done} of {total} rows read ({:.0} %), {:.0} s",
                    100.0 * done as f64 / total.max(1) as f64,
                    start.elapsed().as_secs_f64()
                );
            }
            Ok(())
        })
        .with_context(|| format!("reading {}", part.display()))?;
    }
    Ok(())
}

/// A column of a batch, by name, as the Arrow array type `A` (`kind` names it in the error).
fn typed_col<'a, A: 'static>(b: &'a RecordBatch, name: &str, kind: &str) -> anyhow::Result<&'a A> {
    b.column_by_name(name)
        .ok_or_else(|| anyhow!("no column `{name}`"))?
        .as_any()
        .downcast_ref::<A>()
        .ok_or_else(|| anyhow!("column `{name}` is not {kind}"))
}

/// A float64 column of a batch, by name.
pub fn f64_col<'a>(b: &'a RecordBatch, name: &str) -> anyhow::Result<&'a Float64Array> {
    typed_col(b, name, "float64")
}

/// A uint64 column of a batch, by name.
pub fn u64_col<'a>(b: &'a RecordBatch, name: &str) -> anyhow::Result<&'a UInt64Array> {
    typed_col(b, name, "uint64")
}

/// A string column of a batch, by name.
pub fn str_col<'a>(b: &'a RecordBatch, name: &str) -> anyhow::Result<&'a StringArray> {
    typed_col(b, name, "a string")
}

/// Value `i` of a nullable float column, NaN when null.
pub fn get(a: &Float64Array, i: usize) -> f64 {
    if a.is_null(i) {
        f64::NAN
    } else {
        a.value(i)
    }
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> anyhow::Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// The status of the rows an analysis reads, for a dataset whose resolved configuration is
/// `resolved` (its `sweep.yaml`): `ok`, a verified steady state, in the periodic mode; in the
/// fixed mode (`simulation.periodic_steady_state: false`), whose every simulated row is a
/// `transient` and none `ok`, `transient`. Rows of any other status (not settled,
/// quasi-periodic, chaotic, implausible, diverged, invalid) are never analysed.
pub fn analysed_status(resolved: &Value) -> &'static str {
    let fixed = resolved
        .get("simulation")
        .and_then(|s| s.get("periodic_steady_state"))
        .is_some_and(|v| v.as_bool() == Some(false) || v.as_f64() == Some(0.0));
    if fixed {
        "transient"
    } else {
        "ok"
    }
}

/// The rows of the statuses that reached no periodic steady state (`not_settled`,
/// `quasi_periodic`, `chaotic`) as `counts` holds them, in words: "3 `not_settled`, 1
/// `chaotic`" (the nonzero ones), empty when there are none.
pub fn unsettled_words(counts: &[(&str, u64)]) -> String {
    counts
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(label, n)| format!("{n} `{label}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Reads the resolved configuration `DIR/sweep.yaml` of a dataset (as JSON values).
pub fn read_sweep_yaml(dir: &Path) -> anyhow::Result<Value> {
    super::layout::sweep_yaml(dir)
}

/// How much of its design a sweep dataset holds: the parts its `sweep.yaml` plans and those
/// in its `points/` folder. A dataset is incomplete while a run or a shard has still to write
/// some parts (a sharded run before its last shard), or when a part was removed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Completeness {
    /// Parts of the whole design.
    pub parts: u64,
    /// Points of the whole design.
    pub points: u64,
    /// Parts missing from `points/`.
    pub missing_parts: u64,
    /// Points of the parts in `points/`.
    pub present_points: u64,
    /// The points of the missing parts, as ranges `[start, end)` (neighbouring parts merged),
    /// in order.
    pub missing: Vec<[u64; 2]>,
    /// Whether the folder holds the summary of a shard (`summary-shard-*.json`): a sharded
    /// run, whose other shards may not have run yet.
    pub sharded: bool,
}

/// Missing point ranges named in [`Completeness::describe`] (the rest counted).
const RANGES_NAMED: usize = 5;

impl Completeness {
    /// Whether every part of the design is there.
    pub fn is_complete(&self) -> bool {
        self.missing_parts == 0
    }

    /// What is missing, in words: `incomplete: 1 of 2 parts missing (points 64..100), 64 of
    /// 100 points` (the point ranges half-open, start..end); `complete: 2 parts, 100 points`.
    pub fn describe(&self) -> String {
        if self.is_complete() {
            return format!(
                "complete: {} part{}, {} points",
                self.parts,
                if self.parts == 1 { "" } else { "s" },
                self.points
            );
        }
        let mut ranges: Vec<String> = self
            .missing
            .iter()
            .take(RANGES_NAMED)
            .map(|[a, b]| format!("{a}..{b}"))
            .collect();
        if self.missing.len() > RANGES_NAMED {
            ranges.push(format!(
                "and {} more ranges",
                self.missing.len() - RANGES_NAMED
            ));
        }
        format!(
            "incomplete: {} of {} part{} missing (points {}), {} of {} points{}",
            self.missing_parts,
            self.parts,
            if self.parts == 1 { "" } else { "s" },
            ranges.join(", "),
            self.present_points,
            self.points,
            if self.sharded {
                " (a sharded run: its other shards may not have run yet)"
            } else {
                ""
            }
        )
    }
}

/// The completeness of the sweep dataset in `dir` ([`Completeness`]); `None` when its
/// `sweep.yaml` records no part layout (a dataset of an engine that recorded none). An error
/// where its parts cannot be listed (see the engine's part listing: a flat layout, files in
/// `points/` that are not parts of this dataset).
pub fn completeness(dir: &Path) -> anyhow::Result<Option<Completeness>> {
    let Some(layout) = super::layout::dataset_layout(dir)? else {
        return Ok(None);
    };
    let mut present_parts = std::collections::BTreeSet::new();
    for p in part_files(dir)? {
        if let Some(k) = p
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| layout.part_of(n))
        {
            present_parts.insert(k);
        }
    }
    let mut missing: Vec<[u64; 2]> = Vec::new();
    let mut missing_parts = 0u64;
    let mut present_points = 0u64;
    // walk the gaps between present parts, never every part (a design may have millions)
    let mut next = 0u64;
    let mut gap = |from: u64, to: u64, missing: &mut Vec<[u64; 2]>| {
        if from < to {
            missing_parts += to - from;
            let [a, _] = layout.part_range(from);
            let [_, b] = layout.part_range(to - 1);
            missing.push([a, b]);
        }
    };
    for &k in &present_parts {
        gap(next, k, &mut missing);
        let [a, b] = layout.part_range(k);
        present_points += b - a;
        next = k + 1;
    }
    gap(next, layout.parts, &mut missing);
    let sharded = super::layout::holds_file_named(dir, |n| {
        n.starts_with("summary-shard-") && n.ends_with(".json")
    });
    Ok(Some(Completeness {
        parts: layout.parts,
        points: layout.points,
        missing_parts,
        present_points,
        missing,
        sharded,
    }))
}

/// Time \[s\], the wanted columns, their units, and the run's parameters (file metadata).
pub(crate) type TimeSeries = (Vec<f64>, Vec<Vec<f64>>, Vec<String>, Value);

/// The run's parameters (name → value) from a `timeseries.parquet`'s file metadata, and the
/// builder of a reader of its rows.
fn timeseries_reader(
    path: &Path,
) -> anyhow::Result<(Value, ParquetRecordBatchReaderBuilder<File>)> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let params: Value = builder
        .schema()
        .metadata()
        .get("drivesweep.params")
        .map(|s| serde_json::from_str(s))
        .transpose()?
        .unwrap_or(Value::Null);
    Ok((params, builder))
}

/// The run's parameters of a `timeseries.parquet` (its file metadata only; no rows are read).
pub fn timeseries_params(path: &Path) -> anyhow::Result<Value> {
    timeseries_reader(path).map(|(params, _)| params)
}

/// Reads `timeseries.parquet`: the wanted columns (with units) and the run's parameters.
pub fn read_timeseries(path: &Path, wanted: &[&str]) -> anyhow::Result<TimeSeries> {
    let (params, builder) = timeseries_reader(path)?;
    let schema = builder.schema().clone();
    let units = wanted
        .iter()
        .map(|w| {
            schema
                .field_with_name(w)
                .map(|f| f.metadata().get("unit").cloned().unwrap_or_default())
                .map_err(|_| anyhow!("{}: no column `{w}`", path.display()))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut t = Vec::new();
    let mut cols = vec![Vec::new(); wanted.len()];
    for b in builder.with_batch_size(BATCH_ROWS).build()? {
        let b = b?;
        let tc = f64_col(&b, "time_s")?;
        t.extend((0..b.num_rows()).map(|i| get(tc, i)));
        for (k, w) in wanted.iter().enumerate() {
            let c = f64_col(&b, w)?;
            cols[k].extend((0..b.num_rows()).map(|i| get(c, i)));
        }
    }
    Ok((t, cols, units, params))
}

/// Per generation: (generation, best finite fitness, mean finite fitness).
pub fn fitness_history(path: &Path) -> anyhow::Result<Vec<(f64, f64, f64)>> {
    let mut acc: std::collections::BTreeMap<u64, (f64, f64, u64)> = Default::default();
    for_each_batch(path, |b| {
        let g = u64_col(b, "generation")?;
        let f = f64_col(b, "fitness")?;
        for r in 0..b.num_rows() {
            let e = acc.entry(g.value(r)).or_insert((f64::INFINITY, 0.0, 0));
            let v = get(f, r);
            if v.is_finite() {
                e.0 = e.0.min(v);
                e.1 += v;
                e.2 += 1;
            }
        }
        Ok(())
    })?;
    Ok(acc
        .into_iter()
        .map(|(g, (best, sum, n))| {
            (
                g as f64,
                best,
                if n > 0 { sum / n as f64 } else { f64::NAN },
            )
        })
        .collect())
}

/// The `<measure>_rel` objective columns and the rows of a Parquet file (NaN when null).
pub fn objective_rows(path: &Path) -> anyhow::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file)?;
    let names: Vec<String> = builder
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .filter(|n| n.ends_with("_rel"))
        .collect();
    let mut rows = Vec::new();
    for b in builder.with_batch_size(BATCH_ROWS).build()? {
        let b = b?;
        let cols = names
            .iter()
            .map(|n| f64_col(&b, n))
            .collect::<anyhow::Result<Vec<_>>>()?;
        for r in 0..b.num_rows() {
            rows.push(cols.iter().map(|c| get(c, r)).collect());
        }
    }
    Ok((names, rows))
}

/// An order-amplitude column of a sweep dataset (docs/model.md §10c), from its field metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderColumn {
    /// Column name, `<signal>_o<order>_<unit>`.
    pub name: String,
    /// Unit of the amplitude.
    pub unit: String,
    /// The signal, a name of `drivesweep_model::orders::SIGNALS`.
    pub signal: String,
    /// The order as named in the sweep file (`2`, `fluct`, `mesh`).
    pub order: String,
    /// The order as a multiple of the shaft speed, when the same at every point.
    pub order_value: Option<f64>,
}

/// The order-amplitude columns of the dataset in `dir`, in column order (from its first
/// part's schema; empty for a dataset written without orders).
pub fn order_columns(dir: &Path) -> anyhow::Result<Vec<OrderColumn>> {
    let Some(first) = part_files(dir)?.into_iter().next() else {
        return Ok(Vec::new());
    };
    let file = File::open(&first).with_context(|| format!("cannot open {}", first.display()))?;
    let schema = ParquetRecordBatchReaderBuilder::try_new(file)
        .with_context(|| format!("cannot read {}", first.display()))?
        .schema()
        .clone();
    Ok(schema
        .fields()
        .iter()
        .filter_map(|f| {
            let m = f.metadata();
            Some(OrderColumn {
                name: f.name().clone(),
                unit: m.get("unit").cloned().unwrap_or_default(),
                signal: m.get("signal")?.clone(),
                order: m.get("order")?.clone(),
                order_value: m.get("order_value").and_then(|v| v.parse().ok()),
            })
        })
        .collect())
}

/// The base parameter set of a dataset's resolved configuration (`sweep.yaml`): the model's
/// defaults with the file's `base` values.
pub fn base_params(resolved: &Value) -> anyhow::Result<drivesweep_model::Params> {
    let mut p = drivesweep_model::Params::default();
    if let Some(base) = resolved.get("base").and_then(Value::as_object) {
        for (name, v) in base {
            let v = v.as_f64().unwrap_or(f64::NAN);
            p.set(name, v)
                .map_err(|e| anyhow!("sweep.yaml: base.{name}: {e}"))?;
        }
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dataset folder of `points` points in parts of `part_points` whose `sweep.yaml` is
    /// written and whose `points/` holds (empty) files for the parts `present`.
    fn dataset(points: u64, part_points: u64, present: &[u64]) -> tempfile::TempDir {
        let tmp = tempfile::tempdir().unwrap();
        let parts = points.div_ceil(part_points);
        std::fs::write(
            tmp.path().join("sweep.yaml"),
            format!("points: {points}\noutput: {{part_points: {part_points}, parts: {parts}}}\n"),
        )
        .unwrap();
        std::fs::create_dir_all(tmp.path().join("points")).unwrap();
        for &k in present {
            let name = super::super::layout::part_file_name(k, parts);
            std::fs::write(tmp.path().join("points").join(name), b"").unwrap();
        }
        tmp
    }

    #[test]
    fn completeness_names_the_missing_points_in_merged_ranges() {
        let d = dataset(100, 30, &[0, 2]);
        let c = completeness(d.path()).unwrap().unwrap();
        assert_eq!(c.missing, vec![[30, 60], [90, 100]]);
        assert_eq!((c.parts, c.missing_parts, c.present_points), (4, 2, 60));
        assert_eq!(
            c.describe(),
            "incomplete: 2 of 4 parts missing (points 30..60, 90..100), 60 of 100 points"
        );
        let d = dataset(100, 10, &[0, 1, 9]);
        let c = completeness(d.path()).unwrap().unwrap();
        assert_eq!(c.missing, vec![[20, 90]]);
        assert_eq!(c.missing_parts, 7);
        let d = dataset(100, 10, &(0..10).collect::<Vec<_>>());
        let c = completeness(d.path()).unwrap().unwrap();
        assert!(c.is_complete());
        assert_eq!(c.describe(), "complete: 10 parts, 100 points");
        // nothing there at all, and many gaps (the ranges named, the rest counted)
        let d = dataset(100, 1, &(0..100).step_by(2).collect::<Vec<_>>());
        let c = completeness(d.path()).unwrap().unwrap();
        assert_eq!(c.missing.len(), 50);
        assert!(c
            .describe()
            .contains("(points 1..2, 3..4, 5..6, 7..8, 9..10, and 45 more ranges), 50 of 100"));
        std::fs::remove_dir_all(d.path().join("points")).unwrap();
        let c = completeness(d.path()).unwrap().unwrap();
        assert_eq!(c.missing, vec![[0, 100]]);
    }

    #[test]
    fn a_reader_refuses_a_points_folder_holding_other_files_naming_them() {
        let d = dataset(100, 10, &[0, 1]);
        assert_eq!(part_files(d.path()).unwrap().len(), 2);
        std::fs::write(d.path().join("points/part-00011-of-00012.parquet"), b"").unwrap();
        let e = format!("{:#}", part_files(d.path()).unwrap_err());
        assert!(e.contains("`part-00011-of-00012.parquet`"), "{e}");
        assert!(e.contains("10 parts"), "{e}");
        assert!(completeness(d.path()).is_err());
    }
}
