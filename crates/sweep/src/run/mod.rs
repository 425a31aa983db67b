//! `sweep run` and `sweep plan`: a resolved plan's points through the batch integrator, in
//! chunks across rayon threads, streamed to a Parquet dataset directory.
//!
//! The dataset is `part-NNNNN-of-MMMMM.parquet` files of [`Plan::part_points`] points each
//! (columns: [`part_columns`]), `sweep.yaml` (the resolved configuration) and `summary.json`
//! (counts per status, the RK4 steps the points cost, throughput). A part is written to
//! `<name>.partial` and renamed when complete, so a file under a final name is always whole;
//! `--resume` keeps the complete parts and redoes the rest. `--shard I/N` runs the I-th of N
//! contiguous slices of the parts: the parts are the same files whoever writes them, so the
//! union of all shards is the unsharded run, row for row.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use arrow::array::{ArrayRef, Float64Builder, StringBuilder, UInt64Builder};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use drivesweep_model::batch::{simulate_validated, BatchOptions, SetOutcome, Setting};
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{Params, MEASURE_NAMES, MEASURE_UNITS};
use parquet::arrow::ArrowWriter;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::dataset::write::write_atomically;
use crate::plan::Plan;
use crate::progress::Progress;
use crate::study::sweep_file::SweepFile;

mod estimate;
pub mod slurm;

pub use estimate::estimate_seconds;

/// Points handed to the batch integrator at a time (then written as one row batch).
pub const CHUNK_POINTS: u64 = 2048;

/// Options of a sweep run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder (overrides `output.dir`).
    pub out: Option<PathBuf>,
    /// Run only the I-th of N slices of the parts (0 ≤ I < N).
    pub shard: Option<(u64, u64)>,
    /// Keep complete parts of an earlier run of the same sweep and redo the rest.
    pub resume: bool,
    /// Replace an earlier run's dataset in the output folder.
    pub overwrite: bool,
    /// Run a design larger than `limits.max_points`.
    pub force: bool,
    /// Worker threads (default: every core).
    pub threads: Option<usize>,
}

/// Reads, resolves and validates a sweep file.
pub fn load_plan(path: &Path, out: Option<&Path>) -> anyhow::Result<Plan> {
    let file = SweepFile::read(path)?;
    Ok(Plan::resolve(&file, &path.display().to_string(), out)?)
}

/// The resolved configuration as YAML (the `sweep.yaml` of a dataset).
pub fn resolved_yaml(plan: &Plan) -> anyhow::Result<String> {
    Ok(format!(
        "# Resolved by drivesweep {} from the sweep file; every value the run used.\n{}",
        env!("CARGO_PKG_VERSION"),
        serde_norway::to_string(&plan.resolved)?
    ))
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Points of this run (its shard, or the whole design).
    pub points: u64,
    /// Points with status `ok`.
    pub ok: u64,
    /// Points with status `not_settled` (periodic mode: no steady state within
    /// `max_settle_periods`; their measures are written).
    pub not_settled: u64,
    /// Points with status `diverged`.
    pub diverged: u64,
    /// Points the model's validation refused (status `invalid`; none for a checked plan).
    pub invalid: u64,
    /// Parts written by this run.
    pub parts_written: u64,
    /// Parts found complete and kept (`--resume`).
    pub parts_kept: u64,
    /// Wall time \[s\].
    pub wall_time_s: f64,
    /// Points simulated per second of wall time (kept parts excluded) \[1/s\].
    pub points_per_s: f64,
    /// RK4 steps of the points simulated by this run (kept parts excluded), summed over the
    /// points \[set-steps\].
    pub set_steps: u64,
    /// RK4 steps simulated per second of wall time \[set-steps/s\].
    pub set_steps_per_s: f64,
    /// Mean RK4 steps of a simulated point of this run's parts (kept parts included;
    /// `invalid` points excluded), `None` when there is none.
    pub mean_set_steps_per_point: Option<f64>,
    /// Largest RK4 steps of one point of this run's parts, `None` when there is none.
    pub max_set_steps_per_point: Option<u64>,
}

/// Counts of a set of rows: per status, and the `set_steps` of the simulated ones.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Counts {
    ok: u64,
    not_settled: u64,
    diverged: u64,
    invalid: u64,
    /// Rows with a `set_steps` value, their sum and largest value.
    stepped: u64,
    steps: u64,
    max_steps: u64,
}

impl Counts {
    fn rows(&self) -> u64 {
        self.ok + self.not_settled + self.diverged + self.invalid
    }

    fn add_status(&mut self, status: &str) {
        match status {
            "ok" => self.ok += 1,
            "not_settled" => self.not_settled += 1,
            "diverged" => self.diverged += 1,
            _ => self.invalid += 1,
        }
    }

    fn add_steps(&mut self, steps: u64) {
        self.stepped += 1;
        self.steps += steps;
        self.max_steps = self.max_steps.max(steps);
    }

    fn merge(&mut self, o: &Counts) {
        self.ok += o.ok;
        self.not_settled += o.not_settled;
        self.diverged += o.diverged;
        self.invalid += o.invalid;
        self.stepped += o.stepped;
        self.steps += o.steps;
        self.max_steps = self.max_steps.max(o.max_steps);
    }
}

/// Worker threads when none are asked for: every core (rayon's global pool).
pub fn default_threads() -> usize {
    rayon::current_num_threads()
}

/// Loads the sweep file at `path`, checks its size and runs it on `opts.threads` threads.
pub fn run(path: &Path, opts: &RunOptions, progress: &mut dyn Progress) -> anyhow::Result<Summary> {
    let plan = load_plan(path, opts.out.as_deref())?;
    plan.check_size(opts.force)
        .map_err(|e| anyhow::anyhow!(e))?;
    let threads = opts.threads.unwrap_or_else(rayon::current_num_threads);
    anyhow::ensure!(threads >= 1, "--threads must be at least 1");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| run_plan(&plan, opts, progress))
}

/// Output files of an earlier run in `dir`: part files, partial files, sweep.yaml, summaries.
fn dataset_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
        let p = e?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if (name.starts_with("part-")
            && (name.ends_with(".parquet") || name.ends_with(".parquet.partial")))
            || name == "sweep.yaml"
            || (name.starts_with("summary") && name.ends_with(".json"))
        {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Prepares the output folder: creates it, or checks an existing one may be used.
fn prepare_dir(plan: &Plan, opts: &RunOptions, yaml: &str) -> anyhow::Result<()> {
    let dir = &plan.output_dir;
    if dir.exists() {
        anyhow::ensure!(
            dir.is_dir(),
            "output {} exists and is not a folder",
            dir.display()
        );
        let existing = dataset_files(dir)?;
        let nonempty = std::fs::read_dir(dir)?.next().is_some();
        if opts.overwrite {
            for f in existing {
                std::fs::remove_file(&f)
                    .with_context(|| format!("cannot remove {}", f.display()))?;
            }
        } else if nonempty {
            let sweep_yaml = dir.join("sweep.yaml");
            let same = std::fs::read_to_string(&sweep_yaml).ok().as_deref() == Some(yaml);
            if !(opts.resume || opts.shard.is_some()) {
                bail!(
                    "output folder {} already exists; pass --resume to complete that run, or --overwrite to replace it",
                    dir.display()
                );
            }
            if !same && sweep_yaml.exists() {
                bail!(
                    "output folder {} holds a different sweep (its sweep.yaml differs from this one's resolved configuration); \
                     choose another --out, or pass --overwrite to replace it",
                    dir.display()
                );
            }
            if !sweep_yaml.exists() && !existing.is_empty() {
                bail!(
                    "output folder {} holds dataset files without a sweep.yaml; pass --overwrite to replace them",
                    dir.display()
                );
            }
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    // figures, Sobol indices and a report of the dataset this run replaces or extends
    crate::dataset::layout::remove_derived_outputs(dir)?;
    write_atomically(&dir.join("sweep.yaml"), yaml.as_bytes())
}

/// Runs a plan on the current rayon pool.
pub fn run_plan(
    plan: &Plan,
    opts: &RunOptions,
    progress: &mut dyn Progress,
) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let yaml = resolved_yaml(plan)?;
    prepare_dir(plan, opts, &yaml)?;
    let (first, end) = match opts.shard {
        Some((i, n)) => plan.shard_parts(i, n),
        None => (0, plan.parts()),
    };
    let points: u64 = (first..end)
        .map(|k| {
            let (a, b) = plan.part_range(k);
            b - a
        })
        .sum();
    if !plan.unused_keys.is_empty() {
        progress.note(&format!(
            "{} not used in the periodic mode (set `periodic_steady_state: false` under \
             `simulation` for the fixed mode)",
            plan.unused_keys.join(" and ")
        ));
    }
    let mut summary = Summary {
        points,
        ok: 0,
        not_settled: 0,
        diverged: 0,
        invalid: 0,
        parts_written: 0,
        parts_kept: 0,
        wall_time_s: 0.0,
        points_per_s: 0.0,
        set_steps: 0,
        set_steps_per_s: 0.0,
        mean_set_steps_per_point: None,
        max_set_steps_per_point: None,
    };
    // every row of this run's parts, kept ones included
    let mut all = Counts::default();
    progress.start(points);
    let mut simulated = 0u64;
    for k in first..end {
        let path = plan.output_dir.join(plan.part_name(k));
        let (a, b) = plan.part_range(k);
        if opts.resume && path.exists() {
            let counts = count_rows(&path)
                .with_context(|| format!("cannot read the kept part {}", path.display()))?;
            anyhow::ensure!(
                counts.rows() == b - a,
                "kept part {} has {} rows, expected {}; remove it and resume",
                path.display(),
                counts.rows(),
                b - a
            );
            all.merge(&counts);
            summary.parts_kept += 1;
            progress.advance(b - a);
            continue;
        }
        let mut w = PartWriter::create(&path, plan, &yaml)?;
        let mut i = a;
        while i < b {
            let j = (i + CHUNK_POINTS).min(b);
            let rows = simulate_points(plan, i, j);
            for r in &rows {
                match r.outcome {
                    Some(o) => {
                        all.add_status(o.status.as_str());
                        all.add_steps(o.info.set_steps);
                        summary.set_steps += o.info.set_steps;
                    }
                    None => all.add_status("invalid"),
                }
            }
            w.push(&rows)?;
            progress.advance(j - i);
            simulated += j - i;
            i = j;
        }
        w.finish()?;
        summary.parts_written += 1;
    }
    progress.finish();
    summary.ok = all.ok;
    summary.not_settled = all.not_settled;
    summary.diverged = all.diverged;
    summary.invalid = all.invalid;
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.points_per_s = simulated as f64 / summary.wall_time_s.max(1e-9);
    summary.set_steps_per_s = summary.set_steps as f64 / summary.wall_time_s.max(1e-9);
    if all.stepped > 0 {
        summary.mean_set_steps_per_point = Some(all.steps as f64 / all.stepped as f64);
        summary.max_set_steps_per_point = Some(all.max_steps);
    }
    let name = match opts.shard {
        Some((i, n)) => format!("summary-shard-{i:05}-of-{n:05}.json"),
        None => "summary.json".to_string(),
    };
    write_atomically(
        &plan.output_dir.join(name),
        &serde_json::to_vec_pretty(&summary_json(plan, &summary, opts, (first, end)))?,
    )?;
    if summary.invalid > 0 {
        progress.warning(&format!(
            "{} points were refused by the model's validation (status `invalid`)",
            summary.invalid
        ));
    }
    if summary.not_settled > 0 {
        progress.warning(&format!(
            "{} of {} points did not settle within max_settle_periods = {} (status \
             `not_settled`: steady_error above steady_tol = {:e}); their measures, those of the \
             last window, are written but left out of figures and Sobol indices; raise \
             max_settle_periods or steady_tol",
            summary.not_settled, summary.points, plan.base.max_settle_periods, plan.base.steady_tol
        ));
    }
    Ok(summary)
}

/// The `summary.json` (or shard summary) of a run of parts `[first, end)`.
fn summary_json(plan: &Plan, s: &Summary, opts: &RunOptions, (first, end): (u64, u64)) -> Value {
    // fixed mode: every point costs the plan's steps; periodic mode: the measured mean
    let steps_per_point = if plan.periodic() {
        s.mean_set_steps_per_point.map_or(Value::Null, |m| json!(m))
    } else {
        json!(plan.steps_per_point())
    };
    json!({
        "name": plan.name,
        "mode": if plan.periodic() { "periodic_steady_state" } else { "fixed" },
        "points": s.points,
        "ok": s.ok,
        "not_settled": s.not_settled,
        "diverged": s.diverged,
        "invalid": s.invalid,
        "status_counts": {
            "ok": s.ok,
            "not_settled": s.not_settled,
            "diverged": s.diverged,
            "invalid": s.invalid,
        },
        "parts_written": s.parts_written,
        "parts_kept": s.parts_kept,
        "parts": [first, end],
        "shard": opts.shard.map(|(i, n)| json!({"index": i, "count": n})),
        "wall_time_s": s.wall_time_s,
        "points_per_s": s.points_per_s,
        "set_steps": s.set_steps,
        "set_steps_per_s": s.set_steps_per_s,
        "mean_set_steps_per_point": s.mean_set_steps_per_point,
        "max_set_steps_per_point": s.max_set_steps_per_point,
        "steps_per_point": steps_per_point,
        "threads": rayon::current_num_threads(),
        "simd": SimdWidth::detect().name(),
        "engine_version": env!("CARGO_PKG_VERSION"),
    })
}

/// One output row: the point, its variable values, and its outcome (`None`: invalid).
struct Row {
    id: u64,
    values: Vec<f64>,
    outcome: Option<SetOutcome>,
}

/// Points `[a, b)`: parameter sets built and validated in parallel, the valid ones simulated
/// on the batch path.
fn simulate_points(plan: &Plan, a: u64, b: u64) -> Vec<Row> {
    let built: Vec<(Vec<f64>, Params, bool)> = (a..b)
        .into_par_iter()
        .map(|i| {
            let values = plan.point(i);
            let p = plan.params_at(i);
            let ok = p.validate().is_ok();
            (values, p, ok)
        })
        .collect();
    let valid: Vec<Params> = built
        .iter()
        .filter(|(_, _, ok)| *ok)
        .map(|(_, p, _)| *p)
        .collect();
    let setting = Setting::of(&plan.base);
    let mut outcomes = simulate_validated(&valid, &setting, &BatchOptions::default()).into_iter();
    built
        .into_iter()
        .zip(a..b)
        .map(|((values, _, ok), id)| Row {
            id,
            values,
            outcome: if ok { outcomes.next() } else { None },
        })
        .collect()
}

/// The columns after the measures that say how each point's answer was reached, with their
/// units: `steady_error` (float64, null in the fixed mode and for invalid points, +inf while
/// no estimate exists), `settle_periods` (uint64, null in the fixed mode and for invalid
/// points), `dt_used_s` (float64 \[s\], the RK4 step used) and `set_steps` (uint64, the RK4
/// steps the point cost; null for invalid points).
pub const INFO_COLUMNS: [(&str, &str); 4] = [
    ("steady_error", "-"),
    ("settle_periods", "-"),
    ("dt_used_s", "s"),
    ("set_steps", "-"),
];

/// Column names and units of a part file: `point_id`, the variables, the 12 measures,
/// [`INFO_COLUMNS`], `status` (`ok`, `not_settled`, `diverged`, `invalid`).
pub fn part_columns(plan: &Plan) -> Vec<(String, String)> {
    let mut cols = vec![("point_id".to_string(), "-".to_string())];
    for v in &plan.variables {
        cols.push((v.name.clone(), v.unit.to_string()));
    }
    for (n, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
        cols.push((n.to_string(), u.to_string()));
    }
    for (n, u) in INFO_COLUMNS {
        cols.push((n.to_string(), u.to_string()));
    }
    cols.push(("status".to_string(), "-".to_string()));
    cols
}

/// A part file being written (under `<name>.partial` until [`PartWriter::finish`]).
struct PartWriter {
    writer: Option<ArrowWriter<File>>,
    schema: Arc<Schema>,
    partial: PathBuf,
    path: PathBuf,
}

impl PartWriter {
    fn create(path: &Path, plan: &Plan, yaml: &str) -> anyhow::Result<Self> {
        let unit = |u: &str| HashMap::from([("unit".to_string(), u.to_string())]);
        let mut fields = vec![Field::new("point_id", DataType::UInt64, false)];
        for v in &plan.variables {
            fields.push(Field::new(&v.name, DataType::Float64, false).with_metadata(unit(v.unit)));
        }
        for (n, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
            fields.push(Field::new(*n, DataType::Float64, true).with_metadata(unit(u)));
        }
        for (n, u) in INFO_COLUMNS {
            let data_type = match n {
                "settle_periods" | "set_steps" => DataType::UInt64,
                _ => DataType::Float64,
            };
            fields.push(Field::new(n, data_type, true).with_metadata(unit(u)));
        }
        fields.push(Field::new("status", DataType::Utf8, false));
        let meta = [
            ("drivesweep.config".to_string(), yaml.to_string()),
            (
                "drivesweep.engine_version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            ("drivesweep.seed".to_string(), plan.seed.to_string()),
            ("drivesweep.name".to_string(), plan.name.clone()),
        ];
        let schema = Arc::new(
            Schema::new(fields)
                .with_metadata(meta.iter().cloned().collect::<HashMap<String, String>>()),
        );
        let partial = crate::dataset::write::partial_path(path);
        let file = File::create(&partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        // Row groups of one chunk: the writer holds at most one chunk's rows in memory.
        let props = crate::dataset::write::writer_properties(&meta, Some(CHUNK_POINTS as usize));
        let writer = ArrowWriter::try_new(file, schema.clone(), Some(props))?;
        Ok(Self {
            writer: Some(writer),
            schema,
            partial,
            path: path.to_path_buf(),
        })
    }

    fn push(&mut self, rows: &[Row]) -> anyhow::Result<()> {
        let n = rows.len();
        let mut id = UInt64Builder::with_capacity(n);
        let nv = rows.first().map_or(0, |r| r.values.len());
        let mut vars: Vec<Float64Builder> =
            (0..nv).map(|_| Float64Builder::with_capacity(n)).collect();
        let mut meas: Vec<Float64Builder> = (0..MEASURE_NAMES.len())
            .map(|_| Float64Builder::with_capacity(n))
            .collect();
        let mut steady_error = Float64Builder::with_capacity(n);
        let mut settle_periods = UInt64Builder::with_capacity(n);
        let mut dt_used = Float64Builder::with_capacity(n);
        let mut set_steps = UInt64Builder::with_capacity(n);
        let mut status = StringBuilder::with_capacity(n, n * 8);
        for r in rows {
            id.append_value(r.id);
            for (b, v) in vars.iter_mut().zip(&r.values) {
                b.append_value(*v);
            }
            let m = r.outcome.and_then(|o| o.measures).map(|m| m.to_array());
            for (k, b) in meas.iter_mut().enumerate() {
                b.append_option(m.map(|m| m[k]));
            }
            let info = r.outcome.map(|o| o.info);
            steady_error.append_option(info.and_then(|i| i.steady_error));
            settle_periods.append_option(info.and_then(|i| i.settle_periods).map(u64::from));
            dt_used.append_option(info.map(|i| i.dt_used_s));
            set_steps.append_option(info.map(|i| i.set_steps));
            status.append_value(match r.outcome {
                Some(o) => o.status.as_str(),
                None => "invalid",
            });
        }
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(id.finish())];
        arrays.extend(vars.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        arrays.extend(meas.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        arrays.push(Arc::new(steady_error.finish()));
        arrays.push(Arc::new(settle_periods.finish()));
        arrays.push(Arc::new(dt_used.finish()));
        arrays.push(Arc::new(set_steps.finish()));
        arrays.push(Arc::new(status.finish()));
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)?;
        self.writer.as_mut().expect("open writer").write(&batch)?;
        Ok(())
    }

    fn finish(mut self) -> anyhow::Result<()> {
        let writer = self.writer.take().expect("open writer");
        writer.close()?;
        std::fs::rename(&self.partial, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.partial.display(),
                self.path.display()
            )
        })
    }
}

impl Drop for PartWriter {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// The counts per status and the `set_steps` of a complete part file (read from its `status`
/// and `set_steps` columns).
fn count_rows(path: &Path) -> anyhow::Result<Counts> {
    use arrow::array::{Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
    let schema = builder.schema().clone();
    let status_idx = schema.index_of("status").context("no status column")?;
    let steps_idx = schema
        .index_of("set_steps")
        .context("no set_steps column")?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [status_idx, steps_idx]);
    let reader = builder.with_projection(mask).build()?;
    let mut c = Counts::default();
    for batch in reader {
        let batch = batch?;
        let s = batch
            .column_by_name("status")
            .and_then(|a| a.as_any().downcast_ref::<StringArray>())
            .context("status is not a string column")?;
        let steps = batch
            .column_by_name("set_steps")
            .and_then(|a| a.as_any().downcast_ref::<UInt64Array>())
            .context("set_steps is not a uint64 column")?;
        for i in 0..s.len() {
            c.add_status(s.value(i));
            if !steps.is_null(i) {
                c.add_steps(steps.value(i));
            }
        }
    }
    Ok(c)
}
