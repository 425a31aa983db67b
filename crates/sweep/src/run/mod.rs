//! `sweep run` and `sweep plan`: a resolved plan's points through the batch integrator, in
//! chunks across rayon threads, streamed to a Parquet dataset directory.
//!
//! The dataset is `points/part-NNNNN-of-MMMMM.parquet` files of [`Plan::part_points`] points
//! each (columns: [`part_columns`]; the folder layout is that of
//! [`dataset::layout`](crate::dataset::layout)), with an empty `points/_SUCCESS` once every part
//! is there, and beside `points/`: `sweep.yaml` (the resolved configuration) and `summary.json`
//! (counts per status, the RK4 steps the points cost, throughput). A part is written to
//! `<name>.partial` beside `points/`, flushed to disk, recorded (size and hash, see [`record`])
//! and renamed into `points/` when complete, so a file there is always whole; every part
//! carries the resolved configuration and the engine version in its key-value metadata, so a
//! part copied alone still says what it is. `--resume` keeps the parts
//! that still match their records and redoes the rest. Whatever else a run finds in
//! `points/` (another plan's parts, copies, other files), which every reader would take for
//! rows, it moves aside into `.drivesweep/stray/` and names in a warning ([`stray`]); a run
//! that fails before it has written anything leaves no trace ([`folder`]). The folder is
//! locked while a run writes it ([`lock`]). A run asked to stop (`RunOptions::stop`, set on
//! SIGINT or SIGTERM by the CLI) stops at the next chunk, removes the part it was writing and
//! returns [`Interrupted`]. `--shard I/N` runs the I-th of N contiguous slices of the parts:
//! the parts are the same files whoever writes them, so the union of all shards is the
//! unsharded run, row for row. `--shard-from-env` takes I/N from a job array's environment
//! (Slurm, AWS Batch, Kubernetes, HyperQueue, HTCondor: [`shard_env`]).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use arrow::array::{ArrayRef, Float64Builder, UInt64Builder};
use arrow::datatypes::{DataType, Field, SchemaRef};
use arrow::record_batch::RecordBatch;
use drivesweep_model::batch::{simulate_validated, BatchOptions, SetOutcome, Setting};
use drivesweep_model::joints::{joint_check, JOINT_MEASURE_NAMES, JOINT_MEASURE_UNITS};
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::{Params, MEASURE_NAMES, MEASURE_UNITS};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::dataset::layout::{foreign_entries, points_dir, SUCCESS_FILE};
use crate::dataset::part::PartWriter;
use crate::dataset::sink::unit_field;
use crate::dataset::write::write_atomically;
use crate::plan::Plan;
use crate::progress::Progress;
use crate::study::sweep_file::SweepFile;

mod estimate;
mod folder;
pub mod lock;
pub mod paths;
pub mod record;
pub mod shard_env;
pub mod slurm;
mod stray;
pub mod table;

pub use estimate::{estimate_seconds, Estimate};
use lock::FolderLock;
use record::PartRecord;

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
    /// Set to stop the run at the next chunk (the CLI sets it on SIGINT and SIGTERM).
    pub stop: Option<Arc<AtomicBool>>,
}

/// The error of a run stopped by [`RunOptions::stop`]: the parts completed before it are
/// kept, the one being written was removed, and `--resume` continues.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("interrupted; `--resume` continues")]
pub struct Interrupted;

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
    /// Rows of this run's parts: one per point, two in an `up_down` continuation (one per
    /// branch). The status counts below count rows.
    pub rows: u64,
    /// Points with status `ok`.
    pub ok: u64,
    /// Points with status `unstable` (periodic mode: a periodic orbit with a Floquet
    /// multiplier outside the unit circle; its measures are written).
    pub unstable: u64,
    /// Points with status `not_settled` (periodic mode: no steady state, and no other motion
    /// decided, within `max_settle_periods`; their measures are written).
    pub not_settled: u64,
    /// Points with status `quasi_periodic` (periodic mode: motion on an invariant torus, never
    /// repeating; their measures, those of the last window, are written).
    pub quasi_periodic: u64,
    /// Points with status `chaotic` (periodic mode: chaotic motion; their measures, those of
    /// the last window, are written).
    pub chaotic: u64,
    /// Points with status `transient` (fixed mode: a time history of fixed length, not a
    /// steady state; their measures, those of the window, are written).
    pub transient: u64,
    /// Points with status `implausible` (finite measures beyond the model's physical scales;
    /// their measures are written).
    pub implausible: u64,
    /// Points with status `diverged`.
    pub diverged: u64,
    /// Points the model's validation refused (status `invalid`; none for a checked plan).
    pub invalid: u64,
    /// Jumps flagged on the paths of a continuation sweep, in the parts this run wrote
    /// (docs/model.md §7e; each printed as a note, the first 20).
    pub jumps: u64,
    /// Parts written by this run.
    pub parts_written: u64,
    /// Parts found complete and kept (`--resume`).
    pub parts_kept: u64,
    /// Points of the parts kept from an earlier run (`--resume`), not simulated again.
    pub points_kept: u64,
    /// Points simulated by this run (`points` less `points_kept`).
    pub points_simulated: u64,
    /// Wall time \[s\].
    pub wall_time_s: f64,
    /// Points simulated by this run per second of its wall time: `points_simulated /
    /// wall_time_s`, the points of kept parts excluded (0 when every part was kept) \[1/s\].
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

impl Summary {
    /// Takes the counts per status, the jumps and the rows of `all` (every row of the run's
    /// parts).
    fn count(&mut self, all: &Counts) {
        self.ok = all.ok;
        self.unstable = all.unstable;
        self.not_settled = all.not_settled;
        self.quasi_periodic = all.quasi_periodic;
        self.chaotic = all.chaotic;
        self.transient = all.transient;
        self.implausible = all.implausible;
        self.diverged = all.diverged;
        self.invalid = all.invalid;
        self.jumps = all.jumps;
        self.rows = all.ok
            + all.unstable
            + all.not_settled
            + all.quasi_periodic
            + all.chaotic
            + all.transient
            + all.implausible
            + all.diverged
            + all.invalid;
    }
}

/// Counts of a set of rows: per status, and the `set_steps` of the simulated ones.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Counts {
    ok: u64,
    unstable: u64,
    not_settled: u64,
    quasi_periodic: u64,
    chaotic: u64,
    transient: u64,
    implausible: u64,
    diverged: u64,
    invalid: u64,
    /// Jumps flagged on the paths of a continuation sweep (of the parts written).
    jumps: u64,
    /// Rows with a `set_steps` value, their sum and largest value.
    stepped: u64,
    steps: u64,
    max_steps: u64,
}

impl Counts {
    fn add_status(&mut self, status: &str) {
        match status {
            "ok" => self.ok += 1,
            "unstable" => self.unstable += 1,
            "not_settled" => self.not_settled += 1,
            "quasi_periodic" => self.quasi_periodic += 1,
            "chaotic" => self.chaotic += 1,
            "transient" => self.transient += 1,
            "implausible" => self.implausible += 1,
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
        self.unstable += o.unstable;
        self.not_settled += o.not_settled;
        self.quasi_periodic += o.quasi_periodic;
        self.chaotic += o.chaotic;
        self.transient += o.transient;
        self.implausible += o.implausible;
        self.diverged += o.diverged;
        self.invalid += o.invalid;
        self.jumps += o.jumps;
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

/// What identifies a sweep: its resolved configuration without the output folder, so a
/// folder typed another way (`./x`, an absolute path) or moved elsewhere is the same sweep.
fn identity(resolved: &Value) -> Value {
    let mut v = resolved.clone();
    if let Some(output) = v.get_mut("output").and_then(Value::as_object_mut) {
        output.remove("dir");
    }
    v
}

/// The identity of the sweep whose `sweep.yaml` is `text` (`None`: not a readable one).
fn identity_of_yaml(text: &str) -> Option<Value> {
    serde_norway::from_str::<Value>(text)
        .ok()
        .map(|v| identity(&v))
}

/// Prepares the output folder (which exists and is locked by this run): checks it may be
/// used, clears it for `--overwrite`, moves aside what in `points/` is not a part of this
/// sweep ([`stray`]), then writes `sweep.yaml`.
fn prepare_dir(
    plan: &Plan,
    opts: &RunOptions,
    yaml: &str,
    progress: &mut dyn Progress,
) -> anyhow::Result<()> {
    let dir = &plan.output_dir;
    if !opts.overwrite {
        crate::dataset::layout::refuse_flat_layout(dir)?;
    }
    // the engine's own bookkeeping does not make a folder hold something
    let nonempty = std::fs::read_dir(dir)?
        .flatten()
        .any(|e| e.file_name() != record::STATE_DIR);
    if opts.overwrite {
        folder::clear_for_overwrite(dir, progress)?;
    } else if nonempty {
        let sweep_yaml = dir.join("sweep.yaml");
        if !(opts.resume || opts.shard.is_some()) {
            bail!(
                "output folder {} already exists; pass --resume to complete that run, or --overwrite to replace it",
                dir.display()
            );
        }
        if sweep_yaml.exists() {
            let text = std::fs::read_to_string(&sweep_yaml)
                .with_context(|| format!("cannot read {}", sweep_yaml.display()))?;
            if identity_of_yaml(&text) != Some(identity(&plan.resolved)) {
                bail!(
                    "output folder {} holds a different sweep (its sweep.yaml differs from this one's resolved configuration); \
                     choose another --out, or pass --overwrite to replace it",
                    dir.display()
                );
            }
        } else if !folder::dataset_files(dir)?.is_empty() || folder::has_part_files(dir) {
            bail!(
                "output folder {} holds dataset files without a sweep.yaml; pass --overwrite to replace them",
                dir.display()
            );
        }
        let layout = folder::layout_of(plan);
        let foreign = foreign_entries(&points_dir(dir), &layout)?;
        stray::move_aside(dir, &foreign, &folder::not_a_part(&layout), progress)?;
    }
    // figures, Sobol indices and a report of the dataset this run replaces or extends
    crate::dataset::layout::remove_derived_outputs(dir)?;
    // the dataset is incomplete until this run has written its parts
    let success = points_dir(dir).join(SUCCESS_FILE);
    match std::fs::remove_file(&success) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(anyhow::anyhow!("cannot remove {}: {e}", success.display()));
        }
        _ => {}
    }
    write_atomically(&dir.join("sweep.yaml"), yaml.as_bytes())
}

/// Writes the empty `points/_SUCCESS` when every part of the plan is in `dir/points` (after
/// the last shard, or an unsharded run).
fn mark_complete(plan: &Plan, dir: &Path) -> anyhow::Result<()> {
    let points = points_dir(dir);
    if (0..plan.parts()).all(|k| points.join(plan.part_name(k)).is_file()) {
        write_atomically(&points.join(SUCCESS_FILE), b"")?;
    }
    Ok(())
}

/// The parts `[first, end)` a run of `plan` writes: its shard's (`shard` = (I, N), at most one
/// shard per part), or every part.
fn run_parts(plan: &Plan, shard: Option<(u64, u64)>) -> anyhow::Result<(u64, u64)> {
    Ok(match shard {
        Some((i, n)) => {
            let parts = plan.parts();
            anyhow::ensure!(
                n <= parts,
                "--shard {i}/{n}: this sweep has {parts} part{} ({} points, output.part_points = \
                 {}), so at most {parts} shard{}; lower output.part_points for more",
                if parts == 1 { "" } else { "s" },
                plan.points,
                plan.part_points,
                if parts == 1 { "" } else { "s" },
            );
            plan.shard_parts(i, n)
        }
        None => (0, plan.parts()),
    })
}

/// Runs a plan on the current rayon pool. A run that fails before it has written anything
/// into its folder (a full disk, say) leaves no trace there: not the engine's state folder
/// `DIR/.drivesweep/`, nor `DIR` itself when the run created it.
pub fn run_plan(
    plan: &Plan,
    opts: &RunOptions,
    progress: &mut dyn Progress,
) -> anyhow::Result<Summary> {
    let dir = &plan.output_dir;
    let existed = dir.exists();
    let result = run_in_folder(plan, opts, progress);
    if result.is_err() {
        folder::forget_failed_run(dir, !existed);
    }
    result
}

/// [`run_plan`] in its folder, created if needed and locked while the run writes it.
fn run_in_folder(
    plan: &Plan,
    opts: &RunOptions,
    progress: &mut dyn Progress,
) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let yaml = resolved_yaml(plan)?;
    let (first, end) = run_parts(plan, opts.shard)?;
    let dir = &plan.output_dir;
    if dir.exists() {
        anyhow::ensure!(
            dir.is_dir(),
            "output {} exists and is not a folder",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let _lock = FolderLock::acquire(dir, opts.shard).map_err(|e| folder::lock_error(dir, e))?;
    prepare_dir(plan, opts, &yaml, progress)?;
    let points_folder = points_dir(dir);
    std::fs::create_dir_all(&points_folder)
        .with_context(|| format!("cannot create {}", points_folder.display()))?;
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
        rows: 0,
        ok: 0,
        unstable: 0,
        not_settled: 0,
        quasi_periodic: 0,
        chaotic: 0,
        transient: 0,
        implausible: 0,
        diverged: 0,
        invalid: 0,
        jumps: 0,
        parts_written: 0,
        parts_kept: 0,
        points_kept: 0,
        points_simulated: 0,
        wall_time_s: 0.0,
        points_per_s: 0.0,
        set_steps: 0,
        set_steps_per_s: 0.0,
        mean_set_steps_per_point: None,
        max_set_steps_per_point: None,
    };
    let stopped = || {
        opts.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    };
    // every row of this run's parts, kept ones included
    let mut all = Counts::default();
    progress.start(points);
    let mut simulated = 0u64;
    // size of the last part written, for the space a part needs
    let mut part_bytes: Option<u64> = None;
    for k in first..end {
        if stopped() {
            return Err(Interrupted.into());
        }
        let name = plan.part_name(k);
        let path = points_folder.join(&name);
        let (a, b) = plan.part_range(k);
        if opts.resume && path.exists() {
            match check_kept(dir, &name, &path, [a, b], &expected_ids(plan, a, b)) {
                Ok(counts) => {
                    all.merge(&counts);
                    summary.parts_kept += 1;
                    summary.points_kept += b - a;
                    progress.kept(b - a);
                    continue;
                }
                Err(why) => progress.warning(&format!(
                    "part {} is not kept: {why}; it is written again",
                    path.display()
                )),
            }
        }
        let steps = &mut summary.set_steps;
        let bytes = write_part(
            plan,
            &yaml,
            &name,
            [a, b],
            part_bytes,
            &stopped,
            &mut all,
            steps,
            progress,
        )?;
        part_bytes = Some(bytes);
        simulated += b - a;
        summary.parts_written += 1;
    }
    mark_complete(plan, dir)?;
    progress.finish();
    summary.count(&all);
    if all.jumps > MAX_JUMPS_PRINTED {
        progress.note(&format!(
            "{} more jumps (rows with jump = true in the dataset)",
            all.jumps - MAX_JUMPS_PRINTED
        ));
    }
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.points_simulated = simulated;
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
    warn_of_statuses(plan, &summary, progress);
    Ok(summary)
}

/// Warns of the points of a run whose status is not the one its mode expects (`ok` in the
/// periodic mode, `transient` in the fixed one): refused, implausible, or not settled onto a
/// periodic steady state (`not_settled`, `quasi_periodic`, `chaotic`). A fixed-mode run's
/// `transient` points are what it asked for and warned of by no one.
fn warn_of_statuses(plan: &Plan, summary: &Summary, progress: &mut dyn Progress) {
    // an up_down continuation writes each point twice: its counts are of rows
    let unit = if summary.rows > summary.points {
        "rows"
    } else {
        "points"
    };
    if summary.invalid > 0 {
        progress.warning(&format!(
            "{} points were refused by the model's validation (status `invalid`)",
            summary.invalid
        ));
    }
    if summary.implausible > 0 {
        progress.warning(&format!(
            "{} of {} {unit} reached responses beyond the model's physical scales (status \
             `implausible`); their measures are written but left out of figures and Sobol indices",
            summary.implausible, summary.rows
        ));
    }
    if summary.unstable > 0 {
        progress.warning(&format!(
            "{} of {} {unit} reached a periodic orbit that is unstable (status `unstable`: a \
             Floquet multiplier outside the unit circle, docs/model.md §7d); a rig would leave \
             it, so its measures are written but left out of figures and Sobol indices",
            summary.unstable, summary.rows
        ));
    }
    let unsettled = [
        ("not_settled", summary.not_settled),
        ("quasi_periodic", summary.quasi_periodic),
        ("chaotic", summary.chaotic),
    ];
    let total: u64 = unsettled.iter().map(|(_, n)| n).sum();
    if total > 0 {
        let labels: Vec<String> = unsettled
            .iter()
            .filter(|(_, n)| *n > 0)
            .map(|(label, n)| format!("{n} `{label}`"))
            .collect();
        progress.warning(&format!(
            "{} of {} {unit} did not settle onto a periodic steady state within \
             max_settle_periods = {} (status {}; steady_tol = {:e}); their measures, those of \
             the last window, are written but left out of figures and Sobol indices{}",
            total,
            summary.rows,
            plan.simulation.max_settle_periods,
            labels.join(", "),
            plan.simulation.steady_tol,
            if summary.not_settled > 0 {
                "; for the `not_settled` ones raise max_settle_periods or steady_tol"
            } else {
                ""
            }
        ));
    }
}

/// The `summary.json` (or shard summary) of a run of parts `[first, end)`: the [`Summary`]'s
/// counts; `points` are this run's (its shard's), of which `points_kept` were kept from an
/// earlier run and `points_simulated` simulated, and `points_per_s` counts the simulated ones
/// only (`points_simulated / wall_time_s` \[1/s\]).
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
        "rows": s.rows,
        "ok": s.ok,
        "unstable": s.unstable,
        "not_settled": s.not_settled,
        "quasi_periodic": s.quasi_periodic,
        "chaotic": s.chaotic,
        "transient": s.transient,
        "implausible": s.implausible,
        "diverged": s.diverged,
        "invalid": s.invalid,
        "jumps": s.jumps,
        "continuation": plan.continuation.map(|p| p.mode.as_str()),
        "status_counts": {
            "ok": s.ok,
            "unstable": s.unstable,
            "not_settled": s.not_settled,
            "quasi_periodic": s.quasi_periodic,
            "chaotic": s.chaotic,
            "transient": s.transient,
            "implausible": s.implausible,
            "diverged": s.diverged,
            "invalid": s.invalid,
        },
        "parts_written": s.parts_written,
        "parts_kept": s.parts_kept,
        "points_kept": s.points_kept,
        "points_simulated": s.points_simulated,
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
    /// The joint-angle rule's excitations ([`JOINT_MEASURE_NAMES`]) of a valid point.
    joints: Option<[f64; 2]>,
    /// A continuation sweep's branch, path and jump flag (`None` otherwise).
    branch: Option<paths::Branch>,
    path: Option<u64>,
    jump: Option<bool>,
}

/// Points `[a, b)` built in parallel: each one's variable values, parameter set, and whether
/// the model's validation accepts it.
fn build_points(plan: &Plan, a: u64, b: u64) -> Vec<(Vec<f64>, Params, bool)> {
    (a..b)
        .into_par_iter()
        .map(|i| {
            let values = plan.point(i);
            let p = plan.params_of(&values);
            let ok = p.validate(&plan.simulation).is_ok();
            (values, p, ok)
        })
        .collect()
}

/// Points `[a, b)`: parameter sets built and validated in parallel, the valid ones simulated
/// on the batch path.
fn simulate_points(plan: &Plan, a: u64, b: u64) -> Vec<Row> {
    let built = build_points(plan, a, b);
    let valid: Vec<Params> = built
        .iter()
        .filter(|(_, _, ok)| *ok)
        .map(|(_, p, _)| *p)
        .collect();
    let setting = Setting::of(&plan.simulation);
    let options = BatchOptions {
        orders: plan.orders,
        ..BatchOptions::default()
    };
    let mut outcomes = simulate_validated(&valid, &setting, &options).into_iter();
    built
        .into_iter()
        .zip(a..b)
        .map(|((values, p, ok), id)| Row {
            id,
            values,
            outcome: if ok { outcomes.next() } else { None },
            joints: ok.then(|| joint_check(&p).measures()),
            branch: None,
            path: None,
            jump: None,
        })
        .collect()
}

/// The columns after the measures that say how each point's answer was reached, with their
/// units: `steady_error` (float64: +inf in the periodic mode while no estimate exists; null
/// where it does not apply, in the fixed mode, and for invalid points), `settle_periods`
/// (uint64, null in the fixed mode and for invalid points), `period_multiple` (uint32: the
/// shaft periods T_p of the orbit the measures describe, 1 for an ordinary steady state, n > 1
/// for a subharmonic; null where no orbit was reached: the fixed mode, motion that did not
/// settle, divergence, invalid points), `dt_used_s` (float64 \[s\], the RK4 step used) and
/// `set_steps` (uint64, the RK4 steps the point cost; null for invalid points).
pub const INFO_COLUMNS: [(&str, &str); 5] = [
    ("steady_error", "-"),
    ("settle_periods", "-"),
    ("period_multiple", "-"),
    ("dt_used_s", "s"),
    ("set_steps", "-"),
];

/// Column names and units of a part file: `point_id`, the variables, the 12 measures, the
/// order amplitudes of [`Plan::orders`] (`<signal>_o<order>_<unit>`, see
/// [`drivesweep_model::orders`]), the joint-angle rule's two excitations
/// ([`JOINT_MEASURE_NAMES`], rad/s²), [`INFO_COLUMNS`], the Floquet verdict
/// (`floquet_max_abs`, `floquet_kind`: null where none was taken), the Poincaré samples
/// (`poincare_dtheta_p_rad_s`, a list), `status` (`ok`, `unstable`, `not_settled`,
/// `quasi_periodic`, `chaotic`, `transient`, `implausible`, `diverged`, `invalid`), and a
/// continuation sweep's `branch`, `path` and `jump` (null otherwise).
pub fn part_columns(plan: &Plan) -> Vec<(String, String)> {
    let mut cols = vec![("point_id".to_string(), "-".to_string())];
    for v in &plan.variables {
        cols.push((v.name().to_string(), v.unit().to_string()));
    }
    for (n, u) in MEASURE_NAMES.iter().zip(MEASURE_UNITS) {
        cols.push((n.to_string(), u.to_string()));
    }
    for (n, u, _, _) in plan.orders.columns() {
        cols.push((n, u.to_string()));
    }
    for (n, u) in JOINT_MEASURE_NAMES.iter().zip(JOINT_MEASURE_UNITS) {
        cols.push((n.to_string(), u.to_string()));
    }
    for (n, u) in INFO_COLUMNS {
        cols.push((n.to_string(), u.to_string()));
    }
    for (n, u) in [
        ("floquet_max_abs", "-"),
        ("floquet_kind", "-"),
        ("poincare_dtheta_p_rad_s", "rad/s"),
        ("status", "-"),
        ("branch", "-"),
        ("path", "-"),
        ("jump", "-"),
    ] {
        cols.push((n.to_string(), u.to_string()));
    }
    cols
}

/// The fields of a part file of `plan`: `point_id`, the variables (each with its unit in the
/// field metadata `unit`) and the outcome fields ([`table::outcome_fields`]).
fn part_fields(plan: &Plan) -> Vec<Field> {
    let mut fields = vec![Field::new("point_id", DataType::UInt64, false)];
    for v in &plan.variables {
        fields.push(unit_field(v.name(), DataType::Float64, false, v.unit()));
    }
    fields.extend(table::outcome_fields(&plan.orders, &plan.order_values()));
    fields.extend(path_fields());
    fields
}

/// The columns of a continuation sweep's paths (null in other sweeps): `branch` ("up" or
/// "down"), `path` (which combination of the other variables, 0, 1, …) and `jump`
/// ([`paths::jump`] between this row and the one before it on its branch).
fn path_fields() -> [Field; 3] {
    [
        Field::new("branch", DataType::Utf8, true),
        Field::new("path", DataType::UInt64, true),
        Field::new("jump", DataType::Boolean, true),
    ]
}

/// The key–value metadata of every part of `plan`: the resolved configuration `yaml`, the
/// engine version, the seed and the sweep's name.
fn part_metadata(plan: &Plan, yaml: &str) -> [(String, String); 4] {
    [
        ("drivesweep.config".to_string(), yaml.to_string()),
        (
            "drivesweep.engine_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        ("drivesweep.seed".to_string(), plan.seed.to_string()),
        ("drivesweep.name".to_string(), plan.name.clone()),
    ]
}

/// The record batch of `rows` in a part of schema `schema` ([`part_fields`]), with
/// `order_columns` order-amplitude columns.
fn part_batch(
    schema: &SchemaRef,
    rows: &[Row],
    order_columns: usize,
) -> anyhow::Result<RecordBatch> {
    let n = rows.len();
    let mut id = UInt64Builder::with_capacity(n);
    let nv = rows.first().map_or(0, |r| r.values.len());
    let mut vars: Vec<Float64Builder> = (0..nv).map(|_| Float64Builder::with_capacity(n)).collect();
    for r in rows {
        id.append_value(r.id);
        for (b, v) in vars.iter_mut().zip(&r.values) {
            b.append_value(*v);
        }
    }
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(id.finish())];
    arrays.extend(vars.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
    let outcomes: Vec<_> = rows.iter().map(|r| (r.outcome, r.joints)).collect();
    arrays.extend(table::outcome_arrays(&outcomes, order_columns));
    let mut branch = arrow::array::StringBuilder::with_capacity(n, n * 4);
    let mut path = UInt64Builder::with_capacity(n);
    let mut jump = arrow::array::BooleanBuilder::with_capacity(n);
    for r in rows {
        branch.append_option(r.branch.map(|b| b.as_str()));
        path.append_option(r.path);
        jump.append_option(r.jump);
    }
    arrays.push(Arc::new(branch.finish()));
    arrays.push(Arc::new(path.finish()));
    arrays.push(Arc::new(jump.finish()));
    Ok(RecordBatch::try_new(schema.clone(), arrays)?)
}

/// Simulates the points `[a, b)` of the part `name` of `plan` and writes it in `dir`, chunk by
/// chunk, then records it ([`PartRecord`]) and renames it into `dir/points`; returns its size
/// \[bytes\]. Adds its rows to `all` and their RK4 steps to `set_steps`. `known_bytes` is the
/// size of a part already written, if any; [`Interrupted`] (the partial file removed) when
/// `stopped` says so between chunks.
fn write_part(
    plan: &Plan,
    yaml: &str,
    name: &str,
    [a, b]: [u64; 2],
    known_bytes: Option<u64>,
    stopped: &dyn Fn() -> bool,
    all: &mut Counts,
    set_steps: &mut u64,
    progress: &mut dyn Progress,
) -> anyhow::Result<u64> {
    let dir = &plan.output_dir;
    // Row groups of one chunk: the writer holds at most one chunk's rows in memory.
    let mut w = PartWriter::create(
        dir,
        name,
        part_fields(plan),
        &part_metadata(plan, yaml),
        CHUNK_POINTS as usize,
        part_rows(plan, a, b) as u64,
        known_bytes,
    )?;
    let order_columns = plan.orders.columns().len();
    // a chunk of a continuation sweep holds whole paths
    let chunk = plan
        .continuation
        .map_or(CHUNK_POINTS, |p| CHUNK_POINTS.div_ceil(p.len) * p.len);
    let mut i = a;
    while i < b {
        if stopped() {
            // dropping the writer removes its partial file
            drop(w);
            return Err(Interrupted.into());
        }
        let j = (i + chunk).min(b);
        let rows = match plan.continuation {
            Some(paths) => {
                let rows = paths::simulate_paths(plan, paths, i, j);
                for r in rows.iter().filter(|r| r.jump_reason.is_some()) {
                    all.jumps += 1;
                    if all.jumps <= MAX_JUMPS_PRINTED {
                        progress.note(&jump_line(plan, &r.row, r.jump_reason.as_deref()));
                    }
                }
                rows.into_iter().map(|r| r.row).collect()
            }
            None => simulate_points(plan, i, j),
        };
        for r in &rows {
            match r.outcome {
                Some(o) => {
                    all.add_status(o.status.as_str());
                    all.add_steps(o.info.set_steps);
                    *set_steps += o.info.set_steps;
                }
                None => all.add_status("invalid"),
            }
        }
        let batch = part_batch(w.schema(), &rows, order_columns)?;
        w.push(&batch)?;
        progress.advance(j - i);
        i = j;
    }
    w.finish(|bytes, xxh64| {
        PartRecord {
            part: name.to_string(),
            points: [a, b],
            rows: part_rows(plan, a, b) as u64,
            bytes,
            xxh64: xxh64.to_string(),
        }
        .write(dir)
    })
}

/// Jumps printed one per line (the rest counted in the summary).
const MAX_JUMPS_PRINTED: u64 = 20;

/// The line a jump is printed as: where (the path's other variables, the speed, the branch)
/// and why.
fn jump_line(plan: &Plan, row: &Row, why: Option<&str>) -> String {
    let others: Vec<String> = plan
        .variables
        .iter()
        .zip(&row.values)
        .take(plan.variables.len().saturating_sub(1))
        .map(|(v, x)| format!("{} = {x}", v.name()))
        .collect();
    format!(
        "jump on path {}{} ({}) at speed_rpm = {}: {}",
        row.path.unwrap_or(0),
        if others.is_empty() {
            String::new()
        } else {
            format!(" [{}]", others.join(", "))
        },
        row.branch.map_or("-", |b| b.as_str()),
        row.values.last().copied().unwrap_or(f64::NAN),
        why.unwrap_or("")
    )
}

/// Rows of the part of points `[a, b)`: one per point, two (one per branch) in an `up_down`
/// continuation.
fn part_rows(plan: &Plan, a: u64, b: u64) -> usize {
    expected_ids(plan, a, b).len()
}

/// The `point_id` of each row of the part of points `[a, b)`, in order.
fn expected_ids(plan: &Plan, a: u64, b: u64) -> Vec<u64> {
    match plan.continuation {
        Some(p) => paths::row_points(p, a, b),
        None => (a..b).collect(),
    }
}

/// Whether the part `name` at `path` of the points `[a, b)` may be kept: its bytes match
/// its completion record and its `point_id` column is exactly `a, a+1, …, b−1`. Its counts
/// per status and `set_steps`, or why it is not kept.
fn check_kept(
    dir: &Path,
    name: &str,
    path: &Path,
    points: [u64; 2],
    ids: &[u64],
) -> Result<Counts, String> {
    let record = PartRecord::read(dir, name).map_err(|e| format!("{e:#}"))?;
    if let Some(why) = record::damage(path, record.as_ref(), points, ids.len() as u64) {
        return Err(why);
    }
    count_rows(path, ids).map_err(|e| format!("{e:#}"))
}

/// The counts per status and the `set_steps` of a part file (read from its `point_id`,
/// `status` and `set_steps` columns); an error unless `point_id` is exactly `ids` (`a, a+1, …,
/// b−1` for the points `[a, b)`; a continuation sweep's rows in path order).
fn count_rows(path: &Path, ids_expected: &[u64]) -> anyhow::Result<Counts> {
    use arrow::array::{Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
    let schema = builder.schema().clone();
    let idx = |name: &str| {
        schema
            .index_of(name)
            .with_context(|| format!("no {name} column"))
    };
    let roots = [idx("point_id")?, idx("status")?, idx("set_steps")?];
    let mask = ProjectionMask::roots(builder.parquet_schema(), roots);
    let reader = builder.with_projection(mask).build()?;
    let mut c = Counts::default();
    let mut row = 0usize;
    for batch in reader {
        let batch = batch?;
        let column = |name: &str| {
            batch
                .column_by_name(name)
                .with_context(|| format!("no {name}"))
        };
        let ids = column("point_id")?
            .as_any()
            .downcast_ref::<UInt64Array>()
            .context("point_id is not a uint64 column")?;
        let s = column("status")?
            .as_any()
            .downcast_ref::<StringArray>()
            .context("status is not a string column")?;
        let steps = column("set_steps")?
            .as_any()
            .downcast_ref::<UInt64Array>()
            .context("set_steps is not a uint64 column")?;
        for i in 0..s.len() {
            let want = ids_expected.get(row).copied();
            anyhow::ensure!(
                Some(ids.value(i)) == want,
                "row {row} holds point {}, expected {}",
                ids.value(i),
                want.map_or("no more rows".to_string(), |w| format!("point {w}"))
            );
            row += 1;
            c.add_status(s.value(i));
            if !steps.is_null(i) {
                c.add_steps(steps.value(i));
            }
        }
    }
    anyhow::ensure!(
        row == ids_expected.len(),
        "it holds {row} rows, expected {}",
        ids_expected.len()
    );
    Ok(c)
}
