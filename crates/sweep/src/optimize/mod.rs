//! `sweep optimize GA.yaml [--out DIR] [--force] [--quiet]`: the paper's intelligent design
//! (Liu et al., Machines 2022, 10, 428, Sec. 2.3 and 4) — design variables searched by a
//! genetic algorithm on the driveline model, one generation simulated as one SIMD batch.
//!
//! The file as written is read by [`crate::study::optimization_file`]; here `plan.rs` resolves
//! it into a [`Plan`], `problem.rs` is the driveline as a `drivesweep-ga` problem
//! ([`DrivelineProblem`]: the GA sees only "evaluate this batch"), `tables.rs` writes the
//! Parquet tables, and this file runs the optimiser ([`optimize`]) and writes `best.json`.
//!
//! The configuration is read as written ([`RawConfig`], serde) and resolved into a validated
//! [`Plan`] before any simulation: every name checked against the parameter and measure
//! registries (closest names suggested), bounds checked against the parameter's allowed range,
//! the baseline and the bounds' extremes validated at every operating point (support span below
//! l1, |E| below R_ε, dt within the RK4 bound, …). A bad file fails in milliseconds with the
//! field and its line and column, and nothing is written.
//!
//! # Configuration (YAML; every key optional)
//!
//! ```yaml
//! name: paper-ga            # default: the file's stem; output goes to results/<name>/
//! algorithm: paper          # paper (the elitist GA of Fig. 9) | nsga2
//! population: 20            # default: 20 (paper), 100 (nsga2)
//! generations: 100          # at most this many, counting the initial one; default 300 / 250
//! stall_generations: 20     # paper only: stop when the best has not improved for this many
//!                           # generations; null disables; default 50
//! stall_tolerance: 1.0e-4   # paper only: an improvement (for the stall rule) lowers the best
//!                           # fitness by more than this, relative; default 0 (any decrease)
//! seed: 1                   # default 0
//! convergence_tolerance: 1.0e-3   # relative; defines `converged_at_generation`; default 1e-3
//! variables:                # parameter name: [min, max] in its unit, or null = the paper's
//!   flywheel_inertia_kgm2: [0.1, 0.3]    # design range (Table 5); default: the four of Table 5
//!   support_span_mm: [40, 120]
//!   axis_offset_mm: [20, 60]
//!   backlash_mm: ~
//! objectives:               # measure name: weight (> 0; null = 1); default: the three below
//!   reducer_torsion_deg: 1
//!   reducer_planar_m: 1
//!   support_accel_rms_ms2: 1
//! combine: mean             # over operating points: mean | worst; default mean
//! base:                     # parameter overrides applied to every candidate (a case mapping)
//!   fluct_torque_nm: 5
//! simulation: {dt_s: 1.0e-5, steady_tol: 1.0e-6}   # default: the model's (periodic steady
//!                           # state); also max_settle_periods, window_periods, and
//!                           # periodic_steady_state: false with settle_s, window_s (fixed mode)
//! operating_points:         # or `operating_point: {...}`; default: one, the base's own
//!   - {torque_nm: 50, speed_rpm: 1500}
//!   - {torque_nm: 20, speed_rpm: 1500}
//! operators:                # optional tuning; defaults are those of drivesweep-ga
//!   elite_count: 1          # paper only
//!   mutated_count: 6        # paper only; default 30 % of the population (6 of 20)
//!   mutation_parents: tournament   # paper only: tournament | worst
//!   crossover_eta: 2
//!   crossover_probability: 1.0
//!   mutation_eta: 20
//!   mutation_probability: 0.25     # null: 1 / number of variables
//! ```
//!
//! Design variables must be real-valued parameters other than the simulation setting (`dt_s`,
//! `settle_s`, `window_s`, `periodic_steady_state`, `steady_tol`, `max_settle_periods`,
//! `window_periods`: set under `simulation`, shared by the whole batch) and not set by an
//! operating point.
//!
//! # Objective and fitness
//!
//! Each measure is **normalised by its value at the baseline design** (the base parameter set:
//! the model's defaults plus `base`, i.e. the paper's current design) at the same operating
//! point, r = value / baseline. Over the operating points, the relative objective J is the mean
//! of r (`combine: mean`) or its largest value (`combine: worst`). The fitness is the weighted
//! mean Σ wᵢ·Jᵢ / Σ wᵢ (weights normalised to sum 1), so **the baseline's fitness is exactly 1**
//! and 0.8 means 20 % less vibration on the weighted average. The paper GA minimises the
//! fitness; NSGA-II minimises the vector J (the weights only pick the reported best design: the
//! member of the final Pareto front with the lowest fitness). A candidate that diverges at any
//! operating point, reaches no periodic steady state there (periodic mode: `not_settled`
//! within `max_settle_periods`, `quasi_periodic` or `chaotic`: a point that is not a verified
//! steady state has no measures to score), or whose parameter set is invalid (e.g.
//! unstable dt), gets J = fitness = +∞ (ranked worst) and is listed under `failed_candidates`
//! in `best.json`.
//!
//! A measure whose baseline value is zero cannot be normalised: that is an error.
//!
//! # Output (default `results/<name>/`, `--out DIR` overrides)
//!
//! An existing non-empty directory is refused unless `--force` (then the run's files are
//! replaced, and a stale `pareto.parquet` of an earlier NSGA-II run and the figures and
//! `report.html` of the earlier run are removed; other files are
//! left alone). The directory is created only when the run has finished; every file is written
//! under a temporary name (`*.partial`) and renamed when complete.
//!
//! - `points/generations.parquet` (the folder layout of
//!   [`dataset::layout`](crate::dataset::layout): the table alone in `points/`, written as
//!   `generations.parquet.partial` beside it): one row per member of every generation's population, so
//!   population × generations rows (the paper GA's elites appear in every generation they
//!   survive; NSGA-II's rows are the survivors of each selection). Columns: `generation`,
//!   `candidate` (index in the population), one column per variable (its unit in the field
//!   metadata `unit`), the raw value of each objective measure at each operating point (named
//!   after the measure with one operating point, `<measure>_op<k>` with several; null if the
//!   candidate failed), `<measure>_rel` (J, combined over the operating points), `fitness`,
//!   for NSGA-II `rank` and `crowding`, `status` (`ok`; `transient` for every valid candidate
//!   of the fixed mode; `not_settled`, `quasi_periodic`, `chaotic`, `implausible`,
//!   `diverged`, `invalid`)
//!   and `origin`
//!   (paper: `initial`, `elite`, `crossover`, `mutated`; NSGA-II: `initial`, `survivor`,
//!   `offspring`). File metadata: `drivesweep.version` and `drivesweep.engine_version` (the
//!   same), `drivesweep.algorithm`,
//!   `drivesweep.config` (the resolved configuration as JSON).
//! - `pareto.parquet` (NSGA-II): the final Pareto front, `point` then the same columns.
//! - `best.json`: `baseline` and `best`, each with `variables`, `fitness`, `objectives` (J),
//!   `status` and `measures` (one object per operating point: its overrides and all twelve
//!   measures); `reduction_percent` (100·(1 − best/baseline) of the fitness and of each J),
//!   `reduction_percent_by_operating_point` (of every measure), `generations`,
//!   `converged_at_generation` (the first generation whose best-so-far fitness is within
//!   `convergence_tolerance`, relative, of the reported best: the GA keeps finding improvements
//!   in the last digits, e.g. along a variable the objectives hardly depend on, long after it
//!   has converged in any useful sense), `best_found_at_generation` (where the reported best
//!   design itself first appeared; for the paper GA its last strict improvement), `stop_reason`
//!   (`stall` or `generation_limit`), `evaluations`, `simulations`, `wall_time_s`,
//!   `failed_candidates`, `config` (resolved), `engine_version`.
//! - `optuna.journal`: every row of `generations.parquet` as a trial of an Optuna study, in
//!   the format of Optuna's `JournalFileBackend`, for `optuna-dashboard optuna.journal`
//!   (`journal.rs` says what each trial holds).
//!
//! Progress (generation, best and mean fitness, failed candidates, elapsed time) goes to stderr
//! once per generation; `--quiet` silences it. A short summary goes to stdout.

use std::collections::HashSet;

use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

use anyhow::Context;
use drivesweep_ga::{Nsga2, Nsga2Generation, Origin, PaperGa, PaperGeneration, StopReason};
use drivesweep_model::{ModelError, Status, MEASURE_NAMES};
use serde_json::{json, Map, Value};

use crate::dataset::layout::{points_dir, staging_path, GENERATIONS_FILE};
use crate::progress::Progress;
// the simulation setting shared by every set of a batch (`SIMULATION_NAMES`): set under
// `simulation`, never design variables, base or operating-point overrides
use crate::study::output::{check_output_dir, check_replaceable};

/// The four design variables of the paper's Table 5, searched over their design ranges when a
/// configuration names none.
pub const DEFAULT_VARIABLES: [&str; 4] = [
    "flywheel_inertia_kgm2",
    "support_span_mm",
    "axis_offset_mm",
    "backlash_mm",
];

/// The objectives used when a configuration names none, each with weight 1: the paper's
/// torsional and planar vibration of the main reducer, and the support acceleration (in this
/// model the support span acts on the support alone).
pub const DEFAULT_OBJECTIVES: [&str; 3] = [
    "reducer_torsion_deg",
    "reducer_planar_m",
    "support_accel_rms_ms2",
];

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// What can stop `sweep optimize`.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// The configuration file could not be read.
    #[error("cannot read GA configuration {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The configuration is not valid: the message names the field and, where it can, the
    /// line and column.
    #[error("{path}: {message}")]
    Config {
        /// The file.
        path: String,
        /// What is wrong and where.
        message: String,
    },
    /// The baseline design cannot serve as the reference of the normalisation.
    #[error("baseline design: {0}")]
    Baseline(String),
    /// The batch integrator refused a set that had passed validation.
    #[error("batch simulation refused parameter set {index}: {source}")]
    Simulation {
        /// Index of the set in its batch.
        index: usize,
        /// The model's error.
        source: ModelError,
    },
}

mod journal;
mod plan;
mod problem;
mod tables;

pub use crate::study::optimization_file::{
    Algorithm, Combine, MeasureName, NamedMap, ParamName, RawConfig, RawMutationParents,
    RawOperators, RawSimulation,
};
pub use plan::{Objective, OperatingPoint, Optimiser, Plan, Variable, MAX_CANDIDATES};
use problem::design_key;
pub use problem::{CandidateStatus, DrivelineProblem, Evaluation, Failure, PointOutcome};
use tables::{candidate_columns, write_table, Row};

/// Options of an optimisation run.
#[derive(Debug, Clone, Default)]
pub struct OptimizeOptions {
    /// Output folder (default: `results/<name>/`).
    pub out: Option<PathBuf>,
    /// Replace the files of an earlier run in a non-empty output folder.
    pub force: bool,
}

/// Candidates that failed, by status (their fitness is +inf; they are listed in `best.json`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FailureCounts {
    /// Candidates with a point that did not settle.
    pub not_settled: usize,
    /// Candidates with a quasi-periodic point (none diverged, implausible or chaotic).
    pub quasi_periodic: usize,
    /// Candidates with a chaotic point (none diverged or implausible).
    pub chaotic: usize,
    /// Candidates with a point whose integration diverged.
    pub diverged: usize,
    /// Candidates with a point whose response is implausible (and none diverged).
    pub implausible: usize,
    /// Candidates the model's validation refused.
    pub invalid: usize,
    /// Candidates with an unstable periodic orbit (the `floquet` setting; none of the above).
    pub unstable: usize,
}

impl FailureCounts {
    /// The counts of `failures`, by status.
    fn of(failures: &[Failure]) -> Self {
        let count =
            |status: CandidateStatus| failures.iter().filter(|f| f.status == status).count();
        Self {
            not_settled: count(CandidateStatus::NotSettled),
            quasi_periodic: count(CandidateStatus::QuasiPeriodic),
            chaotic: count(CandidateStatus::Chaotic),
            diverged: count(CandidateStatus::Diverged),
            implausible: count(CandidateStatus::Implausible),
            invalid: count(CandidateStatus::Invalid),
            unstable: count(CandidateStatus::Unstable),
        }
    }
}

/// What a finished optimisation found and wrote: everything its summary shows.
#[derive(Debug, Clone)]
pub struct Optimization {
    /// The resolved configuration.
    pub plan: Plan,
    /// Generations run, counting the initial population.
    pub generations: usize,
    /// Objective evaluations (candidates).
    pub evaluations: usize,
    /// Why the run stopped (`stall`, `generation_limit`).
    pub stop_reason: &'static str,
    /// Wall time of the run \[s\].
    pub wall_time_s: f64,
    /// First generation whose best is within `convergence_tolerance` of the best found.
    pub converged_at: Option<usize>,
    /// Generation where the best design first appeared.
    pub best_found_at: Option<usize>,
    /// The baseline design (the base values of the variables).
    pub baseline_design: Vec<f64>,
    /// The baseline's evaluation.
    pub baseline: Evaluation,
    /// The best design and its evaluation; `None` when no candidate could be evaluated.
    pub best: Option<(Vec<f64>, Evaluation)>,
    /// Failed candidates by status.
    pub failures: FailureCounts,
    /// The files written (`points/generations.parquet`, `pareto.parquet` for NSGA-II,
    /// `best.json`, `optuna.journal`).
    pub files: Vec<PathBuf>,
}

/// A member of one generation's population.
struct Member {
    generation: u64,
    candidate: u64,
    variables: Vec<f64>,
    /// NSGA-II's rank and crowding distance.
    rank_crowding: Option<(u64, f64)>,
    origin: &'static str,
}

/// What a finished run found, independent of the algorithm.
struct RunSummary {
    /// The best design and its evaluation.
    best: Option<(Vec<f64>, Evaluation)>,
    generations: usize,
    /// Generation where the best design first appeared.
    best_found_at: Option<usize>,
    stop_reason: &'static str,
    evaluations: usize,
    /// generations.parquet rows: (generation, candidate, variables, rank/crowding, origin).
    rows: Vec<Member>,
    /// NSGA-II's final front.
    pareto: Option<Vec<Vec<f64>>>,
    /// When each generation had been evaluated (index = generation).
    generation_ends: Vec<SystemTime>,
}

/// A float as JSON: a number, or null when not finite.
fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// A design and its evaluation as JSON: `variables`, `fitness`, `objectives` (J), `status`,
/// `measures` (per operating point).
fn design_json(plan: &Plan, design: &[f64], e: &Evaluation) -> Value {
    let variables: Map<String, Value> = plan
        .variables
        .iter()
        .zip(design)
        .map(|(v, x)| (v.spec.name.to_string(), json!(x)))
        .collect();
    let objectives: Map<String, Value> = plan
        .objectives
        .iter()
        .zip(&e.relative)
        .map(|(o, j)| (o.measure.to_string(), finite(*j)))
        .collect();
    let measures: Vec<Value> = e
        .outcomes
        .iter()
        .enumerate()
        .map(|(k, (status, m))| {
            let mut obj = Map::new();
            obj.insert("operating_point".into(), plan.operating_point_json(k));
            obj.insert(
                "status".into(),
                json!(status.map_or("not simulated", Status::as_str)),
            );
            let values = m.map(|m| m.to_array());
            for (i, name) in MEASURE_NAMES.iter().enumerate() {
                obj.insert(
                    name.to_string(),
                    values.map_or(Value::Null, |v| finite(v[i])),
                );
            }
            Value::Object(obj)
        })
        .collect();
    json!({
        "variables": variables,
        "fitness": finite(e.fitness),
        "objectives": objectives,
        "status": e.status.as_str(),
        "measures": measures,
    })
}

/// 100·(1 − best/baseline), null when undefined.
fn reduction(best: f64, baseline: f64) -> Value {
    finite(100.0 * (1.0 - best / baseline))
}

/// The first generation whose best-so-far fitness is within `tolerance` (relative) of `best`,
/// from (generation, fitness) pairs in generation order.
fn converged_generation(
    fitness: impl Iterator<Item = (u64, f64)>,
    best: f64,
    tolerance: f64,
) -> Option<usize> {
    let threshold = best + tolerance * best.abs();
    let mut so_far = f64::INFINITY;
    for (generation, f) in fitness {
        so_far = so_far.min(f);
        if so_far <= threshold {
            return Some(generation as usize);
        }
    }
    None
}

/// One progress line of a generation.
fn progress_line(generation: usize, fitness: impl Iterator<Item = f64>, start: Instant) -> String {
    let (mut best, mut sum, mut n, mut failed) = (f64::INFINITY, 0.0, 0usize, 0usize);
    for f in fitness {
        if f.is_finite() {
            best = best.min(f);
            sum += f;
            n += 1;
        } else {
            failed += 1;
        }
    }
    let mean = if n > 0 { sum / n as f64 } else { f64::NAN };
    format!(
        "generation {generation:>4}  best fitness {best:.6}  mean {mean:.6}  failed {failed}  elapsed {:.1} s",
        start.elapsed().as_secs_f64()
    )
}

/// Runs the paper GA.
fn run_paper(
    ga: &PaperGa,
    problem: &mut DrivelineProblem,
    progress: &mut dyn Progress,
    start: Instant,
) -> anyhow::Result<RunSummary> {
    let mut generation_ends = Vec::new();
    let result = ga.run_with_observer(problem, |g: &PaperGeneration| {
        generation_ends.push(SystemTime::now());
        progress.line(&progress_line(
            g.generation,
            g.candidates.iter().map(|c| c.fitness),
            start,
        ));
    })?;
    let rows = result
        .history
        .iter()
        .flat_map(|g| {
            g.candidates.iter().enumerate().map(move |(i, c)| {
                let origin = match c.origin {
                    Origin::Initial => "initial",
                    Origin::Elite => "elite",
                    Origin::Crossover => "crossover",
                    Origin::Mutated => "mutated",
                };
                Member {
                    generation: g.generation as u64,
                    candidate: i as u64,
                    variables: c.variables.clone(),
                    rank_crowding: None,
                    origin,
                }
            })
        })
        .collect();
    let best = problem
        .evaluation(&result.best.variables)
        .filter(|e| e.fitness.is_finite())
        .map(|e| (result.best.variables.clone(), e.clone()));
    Ok(RunSummary {
        best_found_at: best.as_ref().map(|_| result.best_generation),
        best,
        generations: result.generations,
        stop_reason: match result.stop_reason {
            StopReason::Stall => "stall",
            StopReason::GenerationLimit => "generation_limit",
        },
        evaluations: result.evaluations,
        rows,
        pareto: None,
        generation_ends,
    })
}

/// Runs NSGA-II; the reported best is the member of the final front with the lowest fitness.
fn run_nsga2(
    ga: &Nsga2,
    problem: &mut DrivelineProblem,
    progress: &mut dyn Progress,
    start: Instant,
) -> anyhow::Result<RunSummary> {
    let weights: Vec<f64> = problem
        .plan
        .objectives
        .iter()
        .map(|o| o.normalised_weight)
        .collect();
    let weighted = |objectives: &[f64]| -> f64 {
        if objectives.iter().all(|j| j.is_finite()) {
            objectives.iter().zip(&weights).map(|(j, w)| j * w).sum()
        } else {
            f64::INFINITY
        }
    };
    let mut generation_ends = Vec::new();
    let result = ga.run_with_observer(problem, |g: &Nsga2Generation| {
        generation_ends.push(SystemTime::now());
        progress.line(&progress_line(
            g.generation,
            g.candidates.iter().map(|c| weighted(&c.objectives)),
            start,
        ));
    })?;
    let mut rows = Vec::new();
    let mut previous: HashSet<Vec<u64>> = HashSet::new();
    for g in &result.history {
        for (i, c) in g.candidates.iter().enumerate() {
            let origin = if g.generation == 0 {
                "initial"
            } else if previous.contains(&design_key(&c.variables)) {
                "survivor"
            } else {
                "offspring"
            };
            rows.push(Member {
                generation: g.generation as u64,
                candidate: i as u64,
                variables: c.variables.clone(),
                rank_crowding: Some((c.rank as u64, c.crowding)),
                origin,
            });
        }
        previous = g
            .candidates
            .iter()
            .map(|c| design_key(&c.variables))
            .collect();
    }
    let mut best: Option<(Vec<f64>, Evaluation)> = None;
    for p in &result.pareto_front {
        if let Some(e) = problem.evaluation(&p.variables) {
            if e.fitness.is_finite() && best.as_ref().is_none_or(|(_, b)| e.fitness < b.fitness) {
                best = Some((p.variables.clone(), e.clone()));
            }
        }
    }
    let best_found_at = best.as_ref().and_then(|(x, _)| {
        let key = design_key(x);
        result
            .history
            .iter()
            .position(|g| g.candidates.iter().any(|c| design_key(&c.variables) == key))
    });
    Ok(RunSummary {
        best,
        generations: result.generations,
        best_found_at,
        stop_reason: "generation_limit",
        evaluations: result.evaluations,
        rows,
        pareto: Some(
            result
                .pareto_front
                .iter()
                .map(|p| p.variables.clone())
                .collect(),
        ),
        generation_ends,
    })
}

/// Writes `points/generations.parquet` (every candidate of every generation), its rows as the
/// Optuna journal `optuna.journal` (the optimiser started at `started`) and, for NSGA-II,
/// `pareto.parquet` (its final front; a stale one removed otherwise), and removes what an
/// earlier run derived from the files they replace. Returns each row's (generation, fitness).
fn write_tables(
    plan: &Plan,
    summary: &RunSummary,
    problem: &DrivelineProblem,
    out: &Path,
    (config, started): (&Value, SystemTime),
) -> anyhow::Result<Vec<(u64, f64)>> {
    let metadata = vec![
        (
            "drivesweep.version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        (
            "drivesweep.engine_version".to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        ),
        (
            "drivesweep.algorithm".to_string(),
            plan.optimiser.algorithm().as_str().to_string(),
        ),
        ("drivesweep.config".to_string(), config.to_string()),
    ];
    let missing = |x: &[f64]| anyhow::anyhow!("internal: design {x:?} was never evaluated");
    let mut rows = Vec::with_capacity(summary.rows.len());
    for m in &summary.rows {
        rows.push(Row {
            generation: m.generation,
            candidate: m.candidate,
            variables: &m.variables,
            evaluation: problem
                .evaluation(&m.variables)
                .ok_or_else(|| missing(&m.variables))?,
            rank_crowding: m.rank_crowding,
            origin: m.origin,
        });
    }
    let points = points_dir(out);
    std::fs::create_dir_all(&points)
        .with_context(|| format!("cannot create {}", points.display()))?;
    write_table(
        &points.join(GENERATIONS_FILE),
        &staging_path(out, GENERATIONS_FILE),
        candidate_columns(plan, &rows, &["generation", "candidate"]),
        &metadata,
    )?;
    let ops = journal::journal_operations(plan, &rows, started, &summary.generation_ends);
    journal::write_journal(&out.join(journal::JOURNAL_FILE), &ops)?;
    let pareto_path = out.join("pareto.parquet");
    match &summary.pareto {
        Some(front) => {
            let mut rows = Vec::with_capacity(front.len());
            for (i, x) in front.iter().enumerate() {
                rows.push(Row {
                    generation: 0,
                    candidate: i as u64,
                    variables: x,
                    evaluation: problem.evaluation(x).ok_or_else(|| missing(x))?,
                    rank_crowding: None,
                    origin: "",
                });
            }
            write_table(
                &pareto_path,
                &crate::dataset::sink::partial_path(&pareto_path),
                candidate_columns(plan, &rows, &["point"]),
                &metadata,
            )?;
        }
        None if pareto_path.exists() => std::fs::remove_file(&pareto_path)
            .with_context(|| format!("cannot remove stale {}", pareto_path.display()))?,
        None => {}
    }
    // figures and a report of the run these files replace, and the table of an earlier run
    // of the flat layout (drivesweep 0.1), which `--force` replaces too
    crate::dataset::layout::remove_derived_outputs(out)?;
    let flat = out.join(GENERATIONS_FILE);
    if flat.is_file() {
        std::fs::remove_file(&flat)
            .with_context(|| format!("cannot remove stale {}", flat.display()))?;
    }

    Ok(rows
        .iter()
        .map(|r| (r.generation, r.evaluation.fitness))
        .collect())
}

/// The report `best.json` holds: the baseline and the best design with their evaluations,
/// the reductions (overall and per operating point), the run's counts and times, the failed
/// candidates and the resolved configuration; `run` is (configuration, wall time \[s\],
/// generation of convergence).
fn best_json(
    plan: &Plan,
    summary: &RunSummary,
    problem: &DrivelineProblem,
    (config, wall_time_s, converged_at): (Value, f64, Option<usize>),
) -> Value {
    let baseline_design = plan.baseline_design();
    let baseline = problem.baseline_evaluation();
    let best_json = summary
        .best
        .as_ref()
        .map_or(Value::Null, |(x, e)| design_json(plan, x, e));
    let mut reduction_percent = Map::new();
    let mut by_op: Vec<Value> = Vec::new();
    if let Some((_, e)) = &summary.best {
        reduction_percent.insert("fitness".into(), reduction(e.fitness, baseline.fitness));
        for (o, (j, j0)) in plan
            .objectives
            .iter()
            .zip(e.relative.iter().zip(&baseline.relative))
        {
            reduction_percent.insert(o.measure.to_string(), reduction(*j, *j0));
        }
        for (k, ((_, m), (_, m0))) in e.outcomes.iter().zip(&baseline.outcomes).enumerate() {
            let mut obj = Map::new();
            obj.insert("operating_point".into(), plan.operating_point_json(k));
            if let (Some(m), Some(m0)) = (m, m0) {
                for ((name, v), v0) in MEASURE_NAMES.iter().zip(m.to_array()).zip(m0.to_array()) {
                    obj.insert(name.to_string(), reduction(v, v0));
                }
            }
            by_op.push(Value::Object(obj));
        }
    }
    let failed: Vec<Value> = problem
        .failures
        .iter()
        .map(|f| {
            json!({
                "generation": f.generation,
                "variables": plan.variables.iter().zip(&f.variables)
                    .map(|(v, x)| (v.spec.name.to_string(), json!(x)))
                    .collect::<Map<String, Value>>(),
                "status": f.status.as_str(),
                "message": f.message,
            })
        })
        .collect();
    json!({
        "name": plan.name,
        "algorithm": plan.optimiser.algorithm().as_str(),
        "baseline": design_json(plan, &baseline_design, baseline),
        "best": best_json,
        "reduction_percent": reduction_percent,
        "reduction_percent_by_operating_point": by_op,
        "generations": summary.generations,
        "converged_at_generation": converged_at,
        "best_found_at_generation": summary.best_found_at,
        "stop_reason": summary.stop_reason,
        "evaluations": summary.evaluations,
        "simulations": problem.simulations,
        "wall_time_s": wall_time_s,
        "failed_candidates": failed,
        "config": config,
        "engine_version": env!("CARGO_PKG_VERSION"),
    })
}

/// `sweep optimize`: resolve the configuration, evaluate the baseline, run the optimiser (one
/// batch per generation), and write `generations.parquet`, `best.json` and, for NSGA-II,
/// `pareto.parquet`.
pub fn optimize(
    config: &Path,
    opts: &OptimizeOptions,
    progress: &mut dyn Progress,
) -> anyhow::Result<Optimization> {
    let plan = Plan::read(config)?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| Path::new("results").join(&plan.name));
    check_output_dir(&out).map_err(|m| anyhow::anyhow!("output folder {}: {m}", out.display()))?;
    check_replaceable(&out, opts.force)?;

    let start = Instant::now();
    let mut problem = DrivelineProblem::new(&plan)?;
    {
        progress.line(&format!(
            "optimising {} variable(s) on {} operating point(s) with {}: baseline evaluated in {:.1} s",
            plan.variables.len(),
            plan.operating_points.len(),
            match plan.optimiser {
                Optimiser::Paper(_) => "the paper's GA",
                Optimiser::Nsga2(_) => "NSGA-II",
            },
            start.elapsed().as_secs_f64()
        ));
    }
    let started = SystemTime::now();
    let summary = match &plan.optimiser {
        Optimiser::Paper(ga) => run_paper(ga, &mut problem, progress, start)?,
        Optimiser::Nsga2(ga) => run_nsga2(ga, &mut problem, progress, start)?,
    };
    let wall_time_s = start.elapsed().as_secs_f64();

    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let config = plan.config_json();
    let fitness = write_tables(&plan, &summary, &problem, &out, (&config, started))?;
    let converged_at = summary.best.as_ref().and_then(|(_, best)| {
        converged_generation(
            fitness.into_iter(),
            best.fitness,
            plan.convergence_tolerance,
        )
    });
    let baseline_design = plan.baseline_design();
    let baseline = problem.baseline_evaluation();
    let report = best_json(
        &plan,
        &summary,
        &problem,
        (config, wall_time_s, converged_at),
    );
    let best_path = out.join("best.json");
    let tmp = out.join("best.json.partial");
    std::fs::write(&tmp, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &best_path)
        .with_context(|| format!("cannot rename to {}", best_path.display()))?;

    let failures = FailureCounts::of(&problem.failures);
    let files = [
        Some("points/generations.parquet"),
        summary.pareto.as_ref().map(|_| "pareto.parquet"),
        Some("best.json"),
        Some(journal::JOURNAL_FILE),
    ]
    .iter()
    .flatten()
    .map(|f| out.join(f))
    .collect();
    Ok(Optimization {
        generations: summary.generations,
        evaluations: summary.evaluations,
        stop_reason: summary.stop_reason,
        wall_time_s,
        converged_at,
        best_found_at: summary.best_found_at,
        baseline_design,
        baseline: baseline.clone(),
        best: summary.best,
        failures,
        files,
        plan,
    })
}

#[cfg(test)]
mod tests {
    use super::problem::failure_message;
    use super::*;
    use drivesweep_ga::Problem;
    use drivesweep_model::batch::SetOutcome;

    fn parse(text: &str) -> Result<Plan, String> {
        Plan::parse(text, "t.yaml", "t").map_err(|e| e.to_string())
    }

    #[test]
    fn empty_file_is_the_paper_run_on_table_5() {
        let plan = parse("# nothing\n").unwrap();
        assert_eq!(plan.name, "t");
        assert_eq!(plan.optimiser.algorithm(), Algorithm::Paper);
        let names: Vec<&str> = plan.variables.iter().map(|v| v.spec.name).collect();
        assert_eq!(names, DEFAULT_VARIABLES);
        assert_eq!(
            (plan.variables[1].min, plan.variables[1].max),
            (40.0, 120.0)
        );
        let objectives: Vec<&str> = plan.objectives.iter().map(|o| o.measure).collect();
        assert_eq!(objectives, DEFAULT_OBJECTIVES);
        let w: f64 = plan.objectives.iter().map(|o| o.normalised_weight).sum();
        assert!((w - 1.0).abs() < 1e-15);
        assert_eq!(plan.operating_points.len(), 1);
        assert_eq!(plan.baseline_design(), vec![0.2, 82.5, 38.0, 0.15]);
    }

    #[test]
    fn full_configuration_resolves() {
        let plan = parse(
            "name: run1\nalgorithm: nsga2\npopulation: 8\ngenerations: 3\nseed: 7\n\
             variables:\n  backlash_mm: [0.1, 0.12]\n  mesh_damping_ratio: ~\n\
             objectives:\n  reducer_planar_m: 2\n  dte_rms_m: ~\ncombine: worst\n\
             base: {fluct_torque_nm: 4}\nsimulation: {settle_s: 0.01, window_s: 0.01}\n\
             operating_points:\n  - {torque_nm: 50}\n  - {torque_nm: 20, speed_rpm: 1000}\n\
             operators: {crossover_eta: 10, mutation_probability: null}\n",
        )
        .unwrap();
        assert_eq!(plan.name, "run1");
        assert_eq!(plan.combine, Combine::Worst);
        assert_eq!(plan.variables[1].min, 0.03);
        assert_eq!(plan.objectives[0].normalised_weight, 2.0 / 3.0);
        assert_eq!(plan.base.fluct_torque_nm, 4.0);
        let p = plan.parameter_set(&[0.11, 0.05], 1);
        assert_eq!(
            (
                p.torque_nm,
                p.speed_rpm,
                p.backlash_mm,
                plan.simulation.settle_s
            ),
            (20.0, 1000.0, 0.11, 0.01)
        );
        match plan.optimiser {
            Optimiser::Nsga2(ga) => {
                assert_eq!((ga.population, ga.max_generations, ga.seed), (8, 3, 7));
                assert_eq!(ga.crossover_eta, 10.0);
            }
            _ => panic!("nsga2 expected"),
        }
    }

    #[test]
    fn unknown_key_names_line_and_closest_key() {
        let e = parse("population: 8\npopulaton: 8\n").unwrap_err();
        assert!(e.contains("populaton") && e.contains("line 2"), "{e}");
        assert!(e.contains("did you mean `population`"), "{e}");
        let e = parse("simulation:\n  settle: 0.1\n").unwrap_err();
        assert!(
            e.contains("did you mean `settle_s`") && e.contains("line 2"),
            "{e}"
        );
        let e = parse("algorithm: nsga\n").unwrap_err();
        assert!(e.contains("did you mean `nsga2`"), "{e}");
    }

    #[test]
    fn unknown_names_suggest_known_ones() {
        let e = parse("variables:\n  support_span: [40, 120]\n").unwrap_err();
        assert!(e.contains("support_span_mm") && e.contains("line 2"), "{e}");
        let e = parse("objectives:\n  reducer_torsion: 1\n").unwrap_err();
        assert!(
            e.contains("reducer_torsion_deg") && e.contains("line 2"),
            "{e}"
        );
        let e = parse("base:\n  torque: 3\n").unwrap_err();
        assert!(e.contains("torque_nm"), "{e}");
    }

    #[test]
    fn bounds_are_checked_against_the_parameter() {
        let e = parse("variables:\n  backlash_mm: [-0.1, 0.2]\n").unwrap_err();
        assert!(
            e.contains("variables.backlash_mm")
                && e.contains("lower bound")
                && e.contains("line 2"),
            "{e}"
        );
        let e = parse("variables:\n  support_span_mm: [40, 700]\n").unwrap_err();
        assert!(
            e.contains("variables.support_span_mm") && e.contains("upper bound"),
            "{e}"
        );
        let e = parse("variables:\n  backlash_mm: [0.2, 0.1]\n").unwrap_err();
        assert!(e.contains("min < max"), "{e}");
        let e = parse("variables:\n  pinion_teeth: [8, 12]\n").unwrap_err();
        assert!(e.contains("whole number"), "{e}");
        let e = parse("variables:\n  dt_s: [1e-6, 1e-5]\n").unwrap_err();
        assert!(e.contains("variables.dt_s"), "{e}");
        let e = parse("variables:\n  k4_nm_per_rad: ~\n").unwrap_err();
        assert!(e.contains("no design range"), "{e}");
    }

    #[test]
    fn other_errors_name_their_field() {
        let e = parse("population: 2\n").unwrap_err();
        assert!(e.contains("population") && e.contains("line 1"), "{e}");
        let e = parse("algorithm: nsga2\nstall_generations: 5\n").unwrap_err();
        assert!(
            e.contains("stall_generations") && e.contains("line 2"),
            "{e}"
        );
        let e = parse("seed: 1\nstall_tolerance: -0.5\n").unwrap_err();
        assert!(e.contains("stall_tolerance") && e.contains("line 2"), "{e}");
        let e = parse("algorithm: nsga2\nstall_tolerance: 1.0e-4\n").unwrap_err();
        assert!(e.contains("stall_tolerance"), "{e}");
        let e = parse("objectives:\n  dte_rms_m: -1\n").unwrap_err();
        assert!(e.contains("objectives.dte_rms_m"), "{e}");
        let e = parse("base:\n  settle_s: 0.1\n").unwrap_err();
        assert!(
            e.contains("base.settle_s") && e.contains("simulation"),
            "{e}"
        );
        let e = parse("operating_points:\n  - {torque_nm: 5}\nvariables:\n  torque_nm: [1, 2]\n")
            .unwrap_err();
        assert!(e.contains("variables.torque_nm"), "{e}");
        let e = parse("simulation: {dt_s: 1e-3}\n").unwrap_err();
        assert!(e.contains("dt_s"), "{e}");
        let e = parse("name: ../x\n").unwrap_err();
        assert!(e.contains("name"), "{e}");
    }

    #[test]
    fn failed_candidates_rank_worst_and_are_recorded() {
        let plan =
            parse("simulation: {periodic_steady_state: false, settle_s: 0.01, window_s: 0.01}\n")
                .unwrap();
        let mut problem = DrivelineProblem::new(&plan).unwrap();
        assert_eq!(problem.baseline_evaluation().fitness, 1.0);
        let baseline = plan.baseline_design();
        // Outside the bounds the optimiser keeps to: support span beyond l1 is invalid.
        let invalid = vec![0.2, 700.0, 38.0, 0.15];
        let objectives = problem
            .evaluate(&[baseline.clone(), invalid.clone()])
            .unwrap();
        assert!((objectives[0][0] - 1.0).abs() < 1e-12, "{objectives:?}");
        assert_eq!(objectives[1], vec![f64::INFINITY]);
        assert_eq!(
            problem.evaluation(&invalid).unwrap().status,
            CandidateStatus::Invalid
        );
        assert_eq!(problem.failures.len(), 1);
        assert!(problem.failures[0].message.contains("support_span_mm"));
        let diverged = problem.score(
            vec![(Some(Status::Diverged), None)],
            Some("diverged at operating point 0".into()),
        );
        assert_eq!(diverged.status, CandidateStatus::Diverged);
        assert_eq!(diverged.fitness, f64::INFINITY);
        assert!(diverged.relative.iter().all(|j| *j == f64::INFINITY));
    }

    #[test]
    fn a_candidate_that_does_not_settle_fails_as_not_settled() {
        use drivesweep_model::RunInfo;
        let plan = parse("simulation: {max_settle_periods: 40, steady_tol: 1.0e-7}\n").unwrap();
        let problem = DrivelineProblem::new(&plan).unwrap();
        let measures = problem.baseline[0];
        let sim = |status, measures| SetOutcome {
            status,
            measures,
            orders: None,
            info: RunInfo {
                steady_error: Some(3.0e-4),
                settle_periods: Some(40),
                period_multiple: None,
                floquet: None,
                poincare: Default::default(),
                dt_used_s: 1e-5,
                set_steps: 41 * 4000,
            },
            orbit: None,
        };
        let unsettled = [sim(Status::NotSettled, Some(measures))];
        let message = failure_message(&unsettled, &plan.simulation).unwrap();
        assert!(
            message.contains("not settled")
                && message.contains("max_settle_periods = 40")
                && message.contains("steady_error 3.000e-4")
                && message.contains("operating point 0"),
            "{message}"
        );
        let e = problem.score(
            vec![(Some(Status::NotSettled), Some(measures))],
            Some(message),
        );
        assert_eq!(e.status, CandidateStatus::NotSettled);
        assert_eq!(e.status.as_str(), "not_settled");
        assert_eq!(e.fitness, f64::INFINITY);
        assert!(e.relative.iter().all(|j| *j == f64::INFINITY));
        // diverged somewhere is the worse failure
        let both = [
            sim(Status::NotSettled, Some(measures)),
            sim(Status::Diverged, None),
        ];
        let message = failure_message(&both, &plan.simulation).unwrap();
        assert!(
            message.contains("diverged at operating point 1"),
            "{message}"
        );
        let e = problem.score(
            vec![
                (Some(Status::NotSettled), Some(measures)),
                (Some(Status::Diverged), None),
            ],
            Some(message),
        );
        assert_eq!(e.status, CandidateStatus::Diverged);
        assert!(failure_message(&[sim(Status::Ok, Some(measures))], &plan.simulation).is_none());
        // motion off any steady state is never a valid candidate, and the message says why
        for (status, word, candidate) in [
            (
                Status::QuasiPeriodic,
                "quasi-periodic",
                CandidateStatus::QuasiPeriodic,
            ),
            (Status::Chaotic, "chaotic", CandidateStatus::Chaotic),
        ] {
            let two = [sim(Status::Ok, Some(measures)), sim(status, Some(measures))];
            let message = failure_message(&two, &plan.simulation).unwrap();
            assert!(
                message.contains(word)
                    && message.contains("no steady state")
                    && message.contains("operating point 1"),
                "{message}"
            );
            let e = problem.score(
                vec![
                    (Some(Status::Ok), Some(measures)),
                    (Some(status), Some(measures)),
                ],
                Some(message),
            );
            assert_eq!(e.status, candidate);
            assert_eq!(e.status.as_str(), status.as_str());
            assert_eq!(e.fitness, f64::INFINITY);
        }
        // a transient is no steady state either: not a valid periodic-mode result
        let message =
            failure_message(&[sim(Status::Transient, Some(measures))], &plan.simulation).unwrap();
        assert!(
            message.contains("other than `ok`") && message.contains("0 (transient)"),
            "{message}"
        );
    }

    #[test]
    fn a_fixed_mode_candidate_is_a_valid_transient_and_an_ok_one_is_not() {
        use drivesweep_model::RunInfo;
        let plan =
            parse("simulation: {periodic_steady_state: false, settle_s: 0.01, window_s: 0.01}\n")
                .unwrap();
        let problem = DrivelineProblem::new(&plan).unwrap();
        // the fixed mode's every result is a transient: the baseline is one, and valid
        assert_eq!(
            problem.baseline_evaluation().status,
            CandidateStatus::Transient
        );
        assert_eq!(problem.baseline_evaluation().status.as_str(), "transient");
        assert_eq!(
            problem.baseline_evaluation().outcomes[0].0,
            Some(Status::Transient)
        );
        let measures = problem.baseline[0];
        let sim = |status| SetOutcome {
            status,
            measures: Some(measures),
            orders: None,
            info: RunInfo::fixed(1e-5, 2000),
            orbit: None,
        };
        assert!(failure_message(&[sim(Status::Transient)], &plan.simulation).is_none());
        let message = failure_message(&[sim(Status::Ok)], &plan.simulation).unwrap();
        assert!(message.contains("other than `transient`"), "{message}");
    }

    #[test]
    fn the_periodic_settings_are_simulation_keys() {
        let plan = parse(
            "simulation: {periodic_steady_state: true, steady_tol: 1.0e-7, max_settle_periods: 50, window_periods: 2}\n",
        )
        .unwrap();
        assert_eq!(
            (
                plan.simulation.periodic_steady_state,
                plan.simulation.steady_tol,
                plan.simulation.max_settle_periods,
                plan.simulation.window_periods
            ),
            (1.0, 1.0e-7, 50.0, 2.0)
        );
        let sim = &plan.config_json()["simulation"];
        assert_eq!(sim["periodic_steady_state"], true);
        assert_eq!(sim["max_settle_periods"], 50);
        let plan = parse("simulation: {periodic_steady_state: 0}\n").unwrap();
        assert_eq!(plan.simulation.periodic_steady_state, 0.0);
        for (text, needles) in [
            (
                "simulation: {steady_tol: 0}\n",
                &["simulation.steady_tol", "(0, 1)", "line 1"][..],
            ),
            (
                "simulation:\n  window_periods: 0\n",
                &["simulation.window_periods", "line 2"],
            ),
            (
                "simulation: {max_settle_periods: 0}\n",
                &["simulation.max_settle_periods"],
            ),
            (
                "simulation: {periodic_steady_state: 3}\n",
                &["periodic_steady_state", "false/true"],
            ),
            (
                "base:\n  steady_tol: 1.0e-3\n",
                &["base.steady_tol", "simulation"],
            ),
            (
                "operating_point: {window_periods: 2}\n",
                &["operating_point[0].window_periods", "simulation"],
            ),
            (
                "variables:\n  steady_tol: [1.0e-7, 1.0e-5]\n",
                &["variables.steady_tol"],
            ),
            (
                "base: {fluct_order: 0.3}\n",
                &["fluct_order", "common period"],
            ),
        ] {
            let e = parse(text).unwrap_err();
            for n in needles {
                assert!(e.contains(n), "{text}: `{n}` missing from {e}");
            }
        }
    }

    #[test]
    fn convergence_is_the_first_generation_near_the_best() {
        let history = [(0, 2.0), (0, 1.5), (1, 1.2), (2, 1.0009), (3, 1.0)];
        assert_eq!(
            converged_generation(history.into_iter(), 1.0, 1e-3),
            Some(2)
        );
        assert_eq!(converged_generation(history.into_iter(), 1.0, 0.0), Some(3));
        assert_eq!(converged_generation(history.into_iter(), 0.5, 0.0), None);
    }
}
