//! `drivesweep._drivesweep`: the private extension module under the Python package
//! `drivesweep` (crates/python/python/drivesweep, which holds the public API, its docs and its
//! type stubs).
//!
//! Every function is a thin layer over the engine library, on the code paths the `sweep`
//! program takes, so a notebook gets the numbers and the messages of the command line:
//! parameters resolve through [`case::resolve_with_orders`] (the `--set NAME=VALUE` strings
//! the package builds from keyword arguments), one case through the scalar reference and
//! [`measures_json`], a batch of named columns through [`simulate_columns`] (the batch
//! integrator, as `sweep run` runs its points, into one Arrow table with units), sweeps
//! through [`drivesweep_sweep::run::run`]. Results cross as JSON text (read by `json.loads`:
//! the numbers of `sweep … --json`, bit for bit) or, for tables, as an Arrow table that
//! leaves Rust through the Arrow PyCapsule interface. An error is a `ValueError` carrying the
//! message the program prints after `error: ` (the error chain, `{:#}`). The long calls
//! (batches, sweeps, the benchmark) release the GIL.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use drivesweep_model::integrate::simulate_with;
use drivesweep_model::params::Kind;
use drivesweep_model::{modes, Case, OrderList, MEASURE_NAMES, MEASURE_UNITS, PARAMS};
use drivesweep_sweep::case;
use drivesweep_sweep::run::{self, RunOptions};
use drivesweep_sweep::simulate::{self as engine, measures_json, param_spec_json};
use drivesweep_sweep::Progress;
use drivesweep_sweep::{check_threads, simulate_columns, threads_refused};
use numpy::PyReadonlyArray1;
use pyo3::exceptions::{PyOverflowError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBool;
use pyo3_arrow::PyTable;
use serde_json::{json, Value};

/// An engine error as Python's `ValueError`, with the text `sweep` prints after `error: `.
fn value_error(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

/// JSON text, or the error as a `ValueError`.
fn to_text(v: &Value) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| value_error(e.into()))
}

/// A `TypeError` when `v`, given for the whole-number argument `name`, is a bool (Python's
/// or numpy's): `True` would otherwise count as 1.
fn refuse_bool(name: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let type_name = v.get_type().name()?.to_string();
    if v.is_instance_of::<PyBool>() || type_name == "bool_" {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a whole number (an int), not a bool ({})",
            v.repr()?
        )));
    }
    Ok(())
}

/// A whole-number argument `name` from 0 to `u64::MAX`: an int or a numpy integer, never a
/// bool (`TypeError`) nor a float (`TypeError`); a negative or larger one is a `ValueError`
/// with `out_of_range`'s message (given the value's text).
fn whole(name: &str, v: &Bound<'_, PyAny>, out_of_range: impl Fn(&str) -> String) -> PyResult<u64> {
    refuse_bool(name, v)?;
    match v.extract::<u64>() {
        Ok(n) => Ok(n),
        Err(e) if e.is_instance_of::<PyOverflowError>(v.py()) => {
            Err(PyValueError::new_err(out_of_range(&v.str()?.to_string())))
        }
        Err(_) => Err(PyTypeError::new_err(format!(
            "{name} must be a whole number (an int), not {} ({})",
            v.get_type().name()?,
            v.repr()?
        ))),
    }
}

/// The `threads` argument: `None` (every core), else 1 to [`drivesweep_sweep::MAX_THREADS`]
/// checked by the engine's [`check_threads`] (the bound of the CLI's `--threads`).
fn threads_arg(v: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    let n = whole("threads", v, |text| threads_refused(text))?;
    check_threads(n).map(Some).map_err(PyValueError::new_err)
}

/// The parameter set of an optional case file and `NAME=VALUE` overrides, with the orders of
/// the file or of `orders` (the CLI's `--orders`).
fn resolve(
    case_file: Option<&Path>,
    sets: &[String],
    orders: Option<Vec<String>>,
    defaults: &[(&str, f64)],
) -> anyhow::Result<(Case, OrderList)> {
    let (p, mut list) = case::resolve_with_defaults(case_file, sets, defaults)?;
    if let Some(texts) = orders {
        let given = OrderList::parse(&texts).map_err(|e| anyhow::anyhow!("--orders: {e}"))?;
        list = OrderList::for_case(Some(given), p.params.fluct_order)
            .map_err(|e| anyhow::anyhow!("--orders: {e}"))?;
    }
    Ok((p, list))
}

/// Every parameter as the JSON list of `sweep params --json` (name, unit, default, allowed,
/// design_range, source, description), each with its kind (`real`, `integer`, `flag`,
/// `optional`).
#[pyfunction]
fn params_json() -> PyResult<String> {
    let list: Vec<Value> = PARAMS
        .iter()
        .map(|s| {
            let mut j = param_spec_json(s);
            j["kind"] = json!(match s.kind {
                Kind::Real => "real",
                Kind::Integer => "integer",
                Kind::Flag => "flag",
                Kind::Optional => "optional",
            });
            j
        })
        .collect();
    to_text(&Value::Array(list))
}

/// One case on the scalar reference, as `sweep simulate [CASE] --set … [--orders …] --json`
/// prints it, plus `units` (measure name → unit).
#[pyfunction]
#[pyo3(signature = (sets, case_file=None, orders=None))]
fn simulate_json(
    py: Python<'_>,
    sets: Vec<String>,
    case_file: Option<PathBuf>,
    orders: Option<Vec<String>>,
) -> PyResult<String> {
    let j = py
        .detach(|| -> anyhow::Result<Value> {
            let (case, orders) =
                resolve(case_file.as_deref(), &sets, orders, case::SIMULATE_DEFAULTS)?;
            case.validate()?;
            let outcome = simulate_with(&case.params, &case.simulation, &orders, None)?;
            let mut j = measures_json(&case.params, &outcome, &orders);
            let units: serde_json::Map<String, Value> = MEASURE_NAMES
                .iter()
                .zip(MEASURE_UNITS)
                .map(|(n, u)| (n.to_string(), json!(u)))
                .collect();
            if let Value::Object(m) = &mut j {
                m.insert("units".into(), Value::Object(units));
            }
            Ok(j)
        })
        .map_err(value_error)?;
    to_text(&j)
}

/// The warning `sweep simulate` gives before a case expected to take more RK4 steps than a
/// sweep point may ([`drivesweep_sweep::plan::PointCost::warning`]), or `None`; a case that
/// does not resolve is `None` too (`simulate_json` then gives its error).
#[pyfunction]
#[pyo3(signature = (sets, case_file=None))]
fn simulate_cost_warning(sets: Vec<String>, case_file: Option<PathBuf>) -> Option<String> {
    let (case, _) =
        case::resolve_with_defaults(case_file.as_deref(), &sets, case::SIMULATE_DEFAULTS).ok()?;
    drivesweep_sweep::plan::PointCost::of(&case.params, &case.simulation)?.warning()
}

/// The linearised modes of a case, as `sweep modes [CASE] --set … --json` prints them.
#[pyfunction]
#[pyo3(signature = (sets, case_file=None))]
fn modes_json(sets: Vec<String>, case_file: Option<PathBuf>) -> PyResult<String> {
    let j = (|| -> anyhow::Result<Value> {
        let case = case::resolve(case_file.as_deref(), &sets)?;
        case.params.validate_without_stability(&case.simulation)?;
        Ok(engine::modes_json(&case, &modes::modes(&case.params)?))
    })()
    .map_err(value_error)?;
    to_text(&j)
}

/// Simulates one parameter set per row on the batch integrator (the GIL released) and
/// returns the Arrow table of [`simulate_columns`] (its record batches of up to 16,384 rows).
/// At most [`drivesweep_sweep::MAX_BATCH_ROWS`] rows a call (1,000,000); every row is
/// checked before anything is allocated for the rows.
#[pyfunction]
#[pyo3(signature = (names, columns, orders=None, threads=None))]
fn simulate_batch(
    py: Python<'_>,
    names: Vec<String>,
    columns: Vec<PyReadonlyArray1<'_, f64>>,
    orders: Option<Vec<String>>,
    threads: Option<Bound<'_, PyAny>>,
) -> PyResult<PyTable> {
    let threads = threads_arg(threads.as_ref())?;
    let views: Vec<_> = columns
        .iter()
        .map(|c| {
            c.as_slice()
                .map_err(|e| PyValueError::new_err(e.to_string()))
        })
        .collect::<PyResult<_>>()?;
    let batches = py
        .detach(|| simulate_columns(&names, &views, orders.as_deref(), threads))
        .map_err(value_error)?;
    let schema = batches[0].schema();
    PyTable::try_new(batches, schema)
}

/// A sweep file's plan, as `sweep plan` reads it (without the timing estimate).
#[pyfunction]
#[pyo3(signature = (path, out=None))]
fn plan_json(path: PathBuf, out: Option<PathBuf>) -> PyResult<String> {
    let plan = run::load_plan(&path, out.as_deref()).map_err(value_error)?;
    let variables: Vec<Value> = plan
        .variables
        .iter()
        .map(|v| json!({"name": v.name(), "unit": v.unit(), "min": v.min, "max": v.max, "law": v.law}))
        .collect();
    let period = plan.base_period().map(|p| {
        json!({"period_s": p.period_s, "dt_s": p.dt_s, "steps": p.steps, "revolutions": p.revolutions})
    });
    let j = json!({
        "name": plan.name,
        "design": plan.design_kind,
        "points": plan.points,
        "size_error": plan.check_limits(false).err(),
        "slowest_point": plan.slowest.map(|c| json!({
            "speed_rpm": c.speed_rpm,
            "fluct_order": c.fluct_order,
            "period_s": c.period.period_s,
            "steps_per_period": c.period.steps,
            "periods": c.periods,
            "steps": c.steps,
            "max_steps": drivesweep_sweep::plan::MAX_POINT_STEPS,
        })),
        "variables": variables,
        "mode": if plan.periodic() { "periodic_steady_state" } else { "fixed" },
        "period": period,
        "steps_per_point": if plan.periodic() { Value::Null } else { json!(plan.steps_per_point()) },
        "output_dir": plan.output_dir.display().to_string(),
        "parts": plan.parts(),
        "part_points": plan.part_points,
        "resolved": plan.resolved,
    });
    to_text(&j)
}

/// The notes and warnings of a run, for the Python side to show.
#[derive(Default)]
struct Collect {
    notes: Vec<String>,
    warnings: Vec<String>,
}

impl Progress for Collect {
    fn note(&mut self, text: &str) {
        self.notes.push(text.to_string());
    }
    fn warning(&mut self, text: &str) {
        self.warnings.push(text.to_string());
    }
}

/// Runs a sweep file as `sweep run` does, on a thread of its own while this one waits with the
/// GIL released, looking for signals every 50 ms: Ctrl-C (a `KeyboardInterrupt`) stops the
/// run at its next chunk as SIGINT stops `sweep run` (the complete parts are kept, `resume`
/// continues) and is raised once the run has stopped. Returns the output folder, the
/// folder's `summary.json`, and the run's notes and warnings.
#[pyfunction]
#[pyo3(signature = (path, out=None, resume=false, overwrite=false, force=false, threads=None))]
fn run_json(
    py: Python<'_>,
    path: PathBuf,
    out: Option<PathBuf>,
    resume: bool,
    overwrite: bool,
    force: bool,
    threads: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let threads = threads_arg(threads.as_ref())?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let work = move || -> anyhow::Result<Value> {
        anyhow::ensure!(
            !(resume && overwrite),
            "resume and overwrite cannot be used together"
        );
        let dir = run::load_plan(&path, out.as_deref())?.output_dir;
        let opts = RunOptions {
            out,
            shard: None,
            resume,
            overwrite,
            force,
            threads,
            stop: Some(flag),
        };
        let mut progress = Collect::default();
        run::run(&path, &opts, &mut progress)?;
        let summary = drivesweep_sweep::read_json(&dir.join("summary.json"))?;
        Ok(json!({
            "dir": dir.display().to_string(),
            "summary": summary,
            "notes": progress.notes,
            "warnings": progress.warnings,
        }))
    };
    let handle = std::thread::spawn(work);
    let mut interrupt = None;
    while !handle.is_finished() {
        if interrupt.is_none() {
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                interrupt = Some(e);
            }
        }
        py.detach(|| std::thread::sleep(Duration::from_millis(50)));
    }
    let result = py.detach(|| handle.join());
    if let Some(e) = interrupt {
        return Err(e);
    }
    let j = match result {
        Ok(r) => r.map_err(value_error)?,
        Err(_) => {
            return Err(PyRuntimeError::new_err(
                "the sweep run failed inside the engine",
            ))
        }
    };
    to_text(&j)
}

/// `sweep bench`'s figures (the GIL released), as `sweep bench --json` prints them (`sets`
/// 4096 and `steps` 2000 when `None`).
#[pyfunction]
#[pyo3(signature = (sets=None, steps=None, threads=None))]
fn bench_json(
    py: Python<'_>,
    sets: Option<Bound<'_, PyAny>>,
    steps: Option<Bound<'_, PyAny>>,
    threads: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let big = |name: &'static str| {
        move |text: &str| format!("{name}: {text} is not allowed (allowed: a whole number from 1)")
    };
    let sets = match &sets {
        Some(v) => whole("sets", v, big("sets"))?,
        None => 4096,
    };
    let sets =
        usize::try_from(sets).map_err(|_| PyValueError::new_err(big("sets")(&sets.to_string())))?;
    let steps = match &steps {
        Some(v) => whole("steps", v, big("steps"))?,
        None => 2000,
    };
    let threads = threads_arg(threads.as_ref())?
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let f = py
        .detach(|| drivesweep_sweep::bench::measure(sets, steps, threads))
        .map_err(value_error)?;
    to_text(&f.to_json())
}

/// Checks that `dir` is not a result folder of the flat layout of drivesweep 0.1 (its rows
/// beside `sweep.yaml` or `best.json` rather than in `points/`): a `ValueError` with the
/// message `sweep plot` gives, the commands that convert it included.
#[pyfunction]
fn check_layout(dir: PathBuf) -> PyResult<()> {
    drivesweep_sweep::refuse_flat_layout(&dir).map_err(value_error)
}

/// Writes `DIR/explore.html` of the sweep dataset in `dir` as `sweep explore DIR` does (the
/// best designs by `measure`, default `reducer_torsion_deg`), the GIL released; returns the
/// page's path. A `ValueError` with `sweep explore`'s message for a folder that is not one.
#[pyfunction]
#[pyo3(signature = (dir, measure=None))]
fn explore_page(py: Python<'_>, dir: PathBuf, measure: Option<String>) -> PyResult<PathBuf> {
    py.detach(|| drivesweep_explore::explore(&dir, measure.as_deref()))
        .map(|e| e.path)
        .map_err(value_error)
}

/// The extension module `drivesweep._drivesweep`.
#[pymodule]
fn _drivesweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", drivesweep_model::VERSION)?;
    m.add_function(wrap_pyfunction!(params_json, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_json, m)?)?;
    m.add_function(wrap_pyfunction!(modes_json, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_cost_warning, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(plan_json, m)?)?;
    m.add_function(wrap_pyfunction!(run_json, m)?)?;
    m.add_function(wrap_pyfunction!(bench_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_layout, m)?)?;
    m.add_function(wrap_pyfunction!(explore_page, m)?)?;
    Ok(())
}
