//! `sweep optimize GA.yaml [--out DIR] [--force] [--quiet]`: the paper's intelligent design
//! (Liu et al., Machines 2022, 10, 428, Sec. 2.3 and 4) — design variables searched by a
//! genetic algorithm on the driveline model, one generation simulated as one SIMD batch.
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
//! operating point, does not settle there (periodic mode: no steady state within
//! `max_settle_periods`, status `not_settled`), or whose parameter set is invalid (e.g.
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
//! - `generations.parquet`: one row per member of every generation's population, so
//!   population × generations rows (the paper GA's elites appear in every generation they
//!   survive; NSGA-II's rows are the survivors of each selection). Columns: `generation`,
//!   `candidate` (index in the population), one column per variable (its unit in the field
//!   metadata `unit`), the raw value of each objective measure at each operating point (named
//!   after the measure with one operating point, `<measure>_op<k>` with several; null if the
//!   candidate failed), `<measure>_rel` (J, combined over the operating points), `fitness`,
//!   for NSGA-II `rank` and `crowding`, `status` (`ok`, `not_settled`, `diverged`, `invalid`)
//!   and `origin`
//!   (paper: `initial`, `elite`, `crossover`, `mutated`; NSGA-II: `initial`, `survivor`,
//!   `offspring`). File metadata: `drivesweep.version`, `drivesweep.algorithm`,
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
//!
//! Progress (generation, best and mean fitness, failed candidates, elapsed time) goes to stderr
//! once per generation; `--quiet` silences it. A short summary goes to stdout.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::fs::File;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use arrow::array::{ArrayRef, Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use drivesweep_ga::{
    GaError, MutationParents, Nsga2, Nsga2Generation, Origin, PaperGa, PaperGeneration, Problem,
    StopReason,
};
use drivesweep_model::batch::{simulate_batch, BatchOptions, SetOutcome};
use drivesweep_model::lanes::SimdWidth;
use drivesweep_model::params::{self, Kind, ParamSpec};
use drivesweep_model::{Measures, ModelError, Params, Status, MEASURE_NAMES, MEASURE_UNITS};
use parquet::arrow::ArrowWriter;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use serde_json::{json, Map, Value};

use crate::progress::Progress;
use crate::study::case::CaseFile;
use crate::study::names::{at, closest, locate_in, locate_key, with_location};
// the simulation parameters shared by every set of a batch: set under `simulation`, never
// design variables, base or operating-point overrides
use crate::study::sweep_file::SIMULATION_KEYS;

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

// ---------------------------------------------------------------------------------------------
// Raw configuration, as written
// ---------------------------------------------------------------------------------------------

/// Which optimiser runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// The single-objective elitist GA of the paper's Fig. 9 ([`PaperGa`]) on the fitness.
    Paper,
    /// NSGA-II ([`Nsga2`]) on the vector of relative objectives.
    Nsga2,
}

impl Algorithm {
    /// `"paper"` or `"nsga2"`, as written in the configuration.
    pub fn as_str(self) -> &'static str {
        match self {
            Algorithm::Paper => "paper",
            Algorithm::Nsga2 => "nsga2",
        }
    }
}

/// How an objective is combined over several operating points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// The mean of the relative values.
    Mean,
    /// The largest relative value (the worst operating point).
    Worst,
}

impl Combine {
    /// `"mean"` or `"worst"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Combine::Mean => "mean",
            Combine::Worst => "worst",
        }
    }
}

/// `mutation_parents` as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RawMutationParents {
    /// [`MutationParents::Tournament`].
    Tournament,
    /// [`MutationParents::Worst`].
    Worst,
}

/// A configuration file as written (see the module documentation).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Run name: the default output folder is `results/<name>/`.
    pub name: Option<String>,
    /// `paper` or `nsga2`.
    pub algorithm: Option<Algorithm>,
    /// Candidates per generation.
    pub population: Option<usize>,
    /// Largest number of generations, the initial one included.
    pub generations: Option<usize>,
    /// Paper GA: stop after this many generations without improvement; `Some(None)` = null.
    #[serde(default, deserialize_with = "present")]
    pub stall_generations: Option<Option<usize>>,
    /// Paper GA: relative decrease of the best fitness that counts as an improvement for
    /// `stall_generations` (default 0: any decrease).
    pub stall_tolerance: Option<f64>,
    /// Seed of the optimiser's random stream.
    pub seed: Option<u64>,
    /// Relative tolerance that defines the reported generation of convergence.
    pub convergence_tolerance: Option<f64>,
    /// Design variables: parameter name → `[min, max]` or null (the design range).
    pub variables: Option<NamedMap<ParamName, Option<[f64; 2]>>>,
    /// Objectives: measure name → weight (null = 1).
    pub objectives: Option<NamedMap<MeasureName, Option<f64>>>,
    /// How objectives are combined over operating points.
    pub combine: Option<Combine>,
    /// Parameter overrides of the base (baseline) design.
    pub base: Option<CaseFile>,
    /// The simulation setting: time step, periodic steady state or fixed windows.
    pub simulation: Option<RawSimulation>,
    /// One operating point (parameter overrides).
    pub operating_point: Option<CaseFile>,
    /// Several operating points.
    pub operating_points: Option<Vec<CaseFile>>,
    /// Operator tuning.
    pub operators: Option<RawOperators>,
}

/// `simulation` as written: the keys of a sweep file's `simulation` block (`dt_s` \[s\],
/// `periodic_steady_state`, `steady_tol`, `max_settle_periods`, `window_periods`, and for the
/// fixed mode `settle_s`, `window_s` \[s\]).
pub type RawSimulation = crate::study::sweep_file::Simulation;

/// `operators` as written: the optimisers' tuning knobs (see [`PaperGa`] and [`Nsga2`]).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOperators {
    /// Paper GA: best candidates passed on unchanged.
    pub elite_count: Option<usize>,
    /// Paper GA: worst places refilled by mutants.
    pub mutated_count: Option<usize>,
    /// Paper GA: which candidates the mutants are made from.
    pub mutation_parents: Option<RawMutationParents>,
    /// SBX distribution index.
    pub crossover_eta: Option<f64>,
    /// Probability that a pair of parents is crossed.
    pub crossover_probability: Option<f64>,
    /// Polynomial-mutation distribution index.
    pub mutation_eta: Option<f64>,
    /// Per-variable mutation probability; `Some(None)` (null) = 1 / number of variables.
    #[serde(default, deserialize_with = "present")]
    pub mutation_probability: Option<Option<f64>>,
}

/// Deserializes a present key (possibly null) as `Some(value)`; an absent key stays `None`
/// through `#[serde(default)]`.
fn present<'de, D, T>(d: D) -> Result<Option<Option<T>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<T>::deserialize(d).map(Some)
}

/// A mapping kept in file order, each key at most once.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMap<K, V>(pub Vec<(K, V)>);

impl<'de, K, V> Deserialize<'de> for NamedMap<K, V>
where
    K: Deserialize<'de> + PartialEq + fmt::Display,
    V: Deserialize<'de>,
{
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<K, V>(std::marker::PhantomData<(K, V)>);
        impl<'de, K, W> Visitor<'de> for V<K, W>
        where
            K: Deserialize<'de> + PartialEq + fmt::Display,
            W: Deserialize<'de>,
        {
            type Value = NamedMap<K, W>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of names to values")
            }
            fn visit_unit<E: de::Error>(self) -> Result<Self::Value, E> {
                Ok(NamedMap(Vec::new()))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut entries: Vec<(K, W)> = Vec::new();
                while let Some(key) = map.next_key::<K>()? {
                    if entries.iter().any(|(k, _)| *k == key) {
                        return Err(de::Error::custom(format!("`{key}` given twice")));
                    }
                    let value = map.next_value()?;
                    entries.push((key, value));
                }
                Ok(NamedMap(entries))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

/// A parameter name known to the model (checked while parsing, so the error has a location).
#[derive(Debug, Clone, Copy)]
pub struct ParamName(pub &'static ParamSpec);

impl PartialEq for ParamName {
    fn eq(&self, other: &Self) -> bool {
        self.0.name == other.0.name
    }
}

impl fmt::Display for ParamName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name)
    }
}

impl<'de> Deserialize<'de> for ParamName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        params::lookup(&name)
            .map(ParamName)
            .map_err(|e| de::Error::custom(format!("design variable: {e}")))
    }
}

/// A response-measure name (one of [`MEASURE_NAMES`]), checked while parsing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeasureName(pub usize);

impl fmt::Display for MeasureName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(MEASURE_NAMES[self.0])
    }
}

impl<'de> Deserialize<'de> for MeasureName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        match MEASURE_NAMES.iter().position(|m| *m == name) {
            Some(i) => Ok(MeasureName(i)),
            None => {
                let hint = closest(&name, MEASURE_NAMES.iter().copied())
                    .map_or(String::new(), |c| format!("; did you mean `{c}`?"));
                Err(de::Error::custom(format!(
                    "unknown objective measure `{name}`{hint} (measures: {})",
                    MEASURE_NAMES.join(", ")
                )))
            }
        }
    }
}

/// Rewrites serde's "unknown field/variant `x`, expected one of …" so that it suggests the
/// closest allowed name; other messages are returned unchanged.
fn suggest_known(message: &str) -> String {
    for marker in ["unknown field `", "unknown variant `"] {
        let Some(start) = message.find(marker) else {
            continue;
        };
        let rest = &message[start + marker.len()..];
        let Some(end) = rest.find('`') else {
            continue;
        };
        let given = &rest[..end];
        let tail = &rest[end + 1..];
        let (expected, location) = match tail.find(" at line ") {
            Some(i) => (&tail[..i], &tail[i..]),
            None => (tail, ""),
        };
        let allowed: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
        if allowed.is_empty() {
            continue;
        }
        let hint = closest(given, allowed.iter().copied())
            .map_or(String::new(), |c| format!("; did you mean `{c}`?"));
        return format!(
            "{}{given}`{location}{hint} (allowed: {})",
            &message[..start + marker.len()],
            allowed.join(", ")
        );
    }
    message.to_string()
}

/// Whether a YAML text holds no document (only blanks and comments).
fn is_blank_yaml(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .all(|l| l.is_empty() || l.starts_with('#') || l == "---")
}

// ---------------------------------------------------------------------------------------------
// The resolved plan
// ---------------------------------------------------------------------------------------------

/// A design variable: a real-valued model parameter and the interval searched.
#[derive(Debug, Clone, Copy)]
pub struct Variable {
    /// The parameter.
    pub spec: &'static ParamSpec,
    /// Lower bound, in the parameter's unit.
    pub lower: f64,
    /// Upper bound, in the parameter's unit.
    pub upper: f64,
}

/// An objective: a response measure and its weight.
#[derive(Debug, Clone, Copy)]
pub struct Objective {
    /// Index in [`MEASURE_NAMES`].
    pub index: usize,
    /// The measure's name.
    pub measure: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The weight as written.
    pub weight: f64,
    /// The weight divided by the sum of all weights (the fitness's coefficient).
    pub normalised_weight: f64,
}

/// An operating point: parameter overrides applied after the base, before the design variables.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OperatingPoint {
    /// (canonical name, value) in file order.
    pub overrides: Vec<(String, f64)>,
}

impl OperatingPoint {
    /// The overrides as a JSON object.
    pub fn to_json(&self) -> Value {
        Value::Object(
            self.overrides
                .iter()
                .map(|(n, v)| (n.clone(), json!(v)))
                .collect(),
        )
    }
}

/// The configured optimiser.
#[derive(Debug, Clone, PartialEq)]
pub enum Optimiser {
    /// The paper's elitist GA.
    Paper(PaperGa),
    /// NSGA-II.
    Nsga2(Nsga2),
}

impl Optimiser {
    /// Which algorithm.
    pub fn algorithm(&self) -> Algorithm {
        match self {
            Optimiser::Paper(_) => Algorithm::Paper,
            Optimiser::Nsga2(_) => Algorithm::Nsga2,
        }
    }
}

/// A validated optimisation run: everything resolved and checked, ready to start.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Run name (default output folder `results/<name>/`).
    pub name: String,
    /// The configuration file, as given.
    pub source: String,
    /// The optimiser and its settings.
    pub optimiser: Optimiser,
    /// Design variables, in order.
    pub variables: Vec<Variable>,
    /// Objectives, in order.
    pub objectives: Vec<Objective>,
    /// How objectives are combined over operating points.
    pub combine: Combine,
    /// Relative tolerance on the fitness that defines `converged_at_generation`.
    pub convergence_tolerance: f64,
    /// The base parameter set (defaults, `base`, `simulation`): the baseline design.
    pub base: Params,
    /// The `base` overrides as written.
    pub base_overrides: Vec<(String, f64)>,
    /// Operating points (at least one).
    pub operating_points: Vec<OperatingPoint>,
}

/// A stand-in problem that stops at the first evaluation: running an optimiser on it checks
/// the optimiser's configuration (which is checked before any evaluation) without simulating.
struct ConfigProbe {
    bounds: Vec<(f64, f64)>,
    n_objectives: usize,
}

/// The probe's deliberate stop.
#[derive(Debug, thiserror::Error)]
#[error("configuration probe")]
struct ProbeStop;

impl Problem for ConfigProbe {
    type Error = ProbeStop;
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.bounds.clone()
    }
    fn n_objectives(&self) -> usize {
        self.n_objectives
    }
    fn evaluate(&mut self, _: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, ProbeStop> {
        Err(ProbeStop)
    }
}

impl Plan {
    /// Reads and resolves a configuration file.
    pub fn read(path: &Path) -> Result<Self, OptimizeError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| OptimizeError::Read {
            path: name.clone(),
            source,
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "optimize".to_string());
        Self::parse(&text, &name, &stem)
    }

    /// Parses and resolves a configuration from YAML text; `path` names it in errors and
    /// `default_name` is the run name when the file gives none.
    pub fn parse(text: &str, path: &str, default_name: &str) -> Result<Self, OptimizeError> {
        let raw: RawConfig = if is_blank_yaml(text) {
            RawConfig::default()
        } else {
            serde_norway::from_str(text).map_err(|e| OptimizeError::Config {
                path: path.to_string(),
                message: with_location(text, &suggest_known(&e.to_string())),
            })?
        };
        Self::resolve(raw, text, path, default_name)
    }

    /// Resolves a raw configuration; `text` (the file's content) is used to locate errors.
    pub fn resolve(
        raw: RawConfig,
        text: &str,
        path: &str,
        default_name: &str,
    ) -> Result<Self, OptimizeError> {
        let fail = |message: String| OptimizeError::Config {
            path: path.to_string(),
            message,
        };

        // Name.
        let name = raw.name.clone().unwrap_or_else(|| default_name.to_string());
        let name_ok = !name.is_empty()
            && !name.starts_with('.')
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !name_ok {
            return Err(fail(at(
                format!(
                    "name: `{name}` is not a folder name (letters, digits, `-`, `_`, `.`; not starting with `.`)"
                ),
                locate_key(text, "name"),
            )));
        }

        // Base and simulation.
        let mut base = Params::default();
        let base_overrides = raw.base.clone().unwrap_or_default().values;
        for (n, v) in &base_overrides {
            if SIMULATION_KEYS.contains(&n.as_str()) {
                return Err(fail(at(
                    format!("base.{n}: set the simulation under `simulation`, not `base`"),
                    locate_in(text, "base", n),
                )));
            }
            base.set(n, *v).map_err(|e| fail(format!("base: {e}")))?;
        }
        let sim = raw.simulation.clone().unwrap_or_default();
        for (n, v) in sim.given() {
            base.set(n, v).map_err(|e| {
                fail(at(
                    format!("simulation.{n}: {e}"),
                    locate_in(text, "simulation", n),
                ))
            })?;
        }

        // Operating points.
        let operating_points: Vec<OperatingPoint> =
            match (&raw.operating_point, &raw.operating_points) {
                (Some(_), Some(_)) => {
                    return Err(fail(at(
                        "operating_point and operating_points: give one of them, not both"
                            .to_string(),
                        locate_key(text, "operating_point"),
                    )))
                }
                (Some(op), None) => vec![OperatingPoint {
                    overrides: op.values.clone(),
                }],
                (None, Some(ops)) if ops.is_empty() => {
                    return Err(fail(at(
                        "operating_points: the list is empty".to_string(),
                        locate_key(text, "operating_points"),
                    )))
                }
                (None, Some(ops)) => ops
                    .iter()
                    .map(|op| OperatingPoint {
                        overrides: op.values.clone(),
                    })
                    .collect(),
                (None, None) => vec![OperatingPoint::default()],
            };
        let op_section = if raw.operating_point.is_some() {
            "operating_point"
        } else {
            "operating_points"
        };
        for (k, op) in operating_points.iter().enumerate() {
            for (n, _) in &op.overrides {
                if SIMULATION_KEYS.contains(&n.as_str()) {
                    return Err(fail(at(
                        format!(
                            "{op_section}[{k}].{n}: every operating point shares one simulation; set it under `simulation`"
                        ),
                        locate_in(text, op_section, n),
                    )));
                }
            }
        }

        // Variables.
        let raw_variables: Vec<(&'static ParamSpec, Option<[f64; 2]>)> = match &raw.variables {
            Some(NamedMap(v)) if !v.is_empty() => v.iter().map(|(n, b)| (n.0, *b)).collect(),
            Some(_) => {
                return Err(fail(at(
                    "variables: no design variable given".to_string(),
                    locate_key(text, "variables"),
                )))
            }
            None => DEFAULT_VARIABLES
                .iter()
                .map(|n| (params::spec(n).expect("a model parameter"), None))
                .collect(),
        };
        let mut variables = Vec::with_capacity(raw_variables.len());
        for (spec, bounds) in raw_variables {
            let n = spec.name;
            let here = || locate_in(text, "variables", n);
            if SIMULATION_KEYS.contains(&n) {
                return Err(fail(at(
                    format!(
                        "variables.{n}: the simulation setting cannot be a design variable (one setting per batch)"
                    ),
                    here(),
                )));
            }
            if matches!(spec.kind, Kind::Flag | Kind::Integer) {
                return Err(fail(at(
                    format!(
                        "variables.{n}: only real-valued parameters can be design variables (`{n}` is {})",
                        if spec.kind == Kind::Flag { "a flag" } else { "a whole number" }
                    ),
                    here(),
                )));
            }
            if let Some(k) = operating_points
                .iter()
                .position(|op| op.overrides.iter().any(|(o, _)| o == n))
            {
                return Err(fail(at(
                    format!(
                        "variables.{n}: also set by operating point {k}; a design variable cannot vary with the operating point"
                    ),
                    here(),
                )));
            }
            let [lower, upper] = match bounds.or(spec.design_range.map(|(a, b)| [a, b])) {
                Some(b) => b,
                None => {
                    return Err(fail(at(
                        format!(
                            "variables.{n}: the paper gives no design range for `{n}`; give [min, max] in {}",
                            spec.unit
                        ),
                        here(),
                    )))
                }
            };
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(fail(at(
                    format!(
                        "variables.{n}: bounds [{lower}, {upper}] must be finite with min < max"
                    ),
                    here(),
                )));
            }
            for (which, v) in [("lower", lower), ("upper", upper)] {
                if spec.check(v).is_err() {
                    return Err(fail(at(
                        format!(
                            "variables.{n}: {which} bound {v} {} is outside the parameter's allowed range {}",
                            spec.unit,
                            spec.allowed()
                        ),
                        here(),
                    )));
                }
            }
            variables.push(Variable { spec, lower, upper });
        }

        // Objectives.
        let raw_objectives: Vec<(usize, f64)> = match &raw.objectives {
            Some(NamedMap(o)) if !o.is_empty() => {
                let mut list = Vec::with_capacity(o.len());
                for (m, w) in o {
                    let w = w.unwrap_or(1.0);
                    if !(w.is_finite() && w > 0.0) {
                        return Err(fail(at(
                            format!(
                                "objectives.{m}: weight {w} is not allowed: a finite number > 0"
                            ),
                            locate_in(text, "objectives", &m.to_string()),
                        )));
                    }
                    list.push((m.0, w));
                }
                list
            }
            Some(_) => {
                return Err(fail(at(
                    "objectives: no objective given".to_string(),
                    locate_key(text, "objectives"),
                )))
            }
            None => DEFAULT_OBJECTIVES
                .iter()
                .map(|m| {
                    (
                        MEASURE_NAMES
                            .iter()
                            .position(|n| n == m)
                            .expect("a measure"),
                        1.0,
                    )
                })
                .collect(),
        };
        let total: f64 = raw_objectives.iter().map(|(_, w)| w).sum();
        let objectives = raw_objectives
            .into_iter()
            .map(|(index, weight)| Objective {
                index,
                measure: MEASURE_NAMES[index],
                unit: MEASURE_UNITS[index],
                weight,
                normalised_weight: weight / total,
            })
            .collect();

        // The optimiser.
        let algorithm = raw.algorithm.unwrap_or(Algorithm::Paper);
        let ops = raw.operators.clone().unwrap_or_default();
        let optimiser = match algorithm {
            Algorithm::Paper => {
                let d = PaperGa::default();
                let population = raw.population.unwrap_or(d.population);
                let elite_count = ops.elite_count.unwrap_or(d.elite_count);
                // The crate's default, 6 of 20, as a share of any population.
                let mutated_default = ((population as f64 * d.mutated_count as f64
                    / d.population as f64)
                    .round() as usize)
                    .min(population.saturating_sub(elite_count + 2));
                Optimiser::Paper(PaperGa {
                    population,
                    max_generations: raw.generations.unwrap_or(d.max_generations),
                    stall_generations: raw.stall_generations.unwrap_or(d.stall_generations),
                    stall_tolerance: raw.stall_tolerance.unwrap_or(d.stall_tolerance),
                    elite_count,
                    mutated_count: ops.mutated_count.unwrap_or(mutated_default),
                    crossover_eta: ops.crossover_eta.unwrap_or(d.crossover_eta),
                    crossover_probability: ops
                        .crossover_probability
                        .unwrap_or(d.crossover_probability),
                    mutation_parents: match ops.mutation_parents {
                        None => d.mutation_parents,
                        Some(RawMutationParents::Tournament) => MutationParents::Tournament,
                        Some(RawMutationParents::Worst) => MutationParents::Worst,
                    },
                    mutation_eta: ops.mutation_eta.unwrap_or(d.mutation_eta),
                    mutation_probability: ops
                        .mutation_probability
                        .unwrap_or(d.mutation_probability),
                    seed: raw.seed.unwrap_or(d.seed),
                })
            }
            Algorithm::Nsga2 => {
                let paper_only = [
                    ("stall_generations", None, raw.stall_generations.is_some()),
                    ("stall_tolerance", None, raw.stall_tolerance.is_some()),
                    ("elite_count", Some("operators"), ops.elite_count.is_some()),
                    (
                        "mutated_count",
                        Some("operators"),
                        ops.mutated_count.is_some(),
                    ),
                    (
                        "mutation_parents",
                        Some("operators"),
                        ops.mutation_parents.is_some(),
                    ),
                ];
                if let Some((key, section, _)) = paper_only.iter().find(|(_, _, given)| *given) {
                    let location = match section {
                        Some(s) => locate_in(text, s, key),
                        None => locate_key(text, key),
                    };
                    return Err(fail(at(
                        format!(
                            "{}{key}: applies to `algorithm: paper` only (NSGA-II runs all `generations`)",
                            section.map_or(String::new(), |s| format!("{s}."))
                        ),
                        location,
                    )));
                }
                let d = Nsga2::default();
                Optimiser::Nsga2(Nsga2 {
                    population: raw.population.unwrap_or(d.population),
                    max_generations: raw.generations.unwrap_or(d.max_generations),
                    crossover_eta: ops.crossover_eta.unwrap_or(d.crossover_eta),
                    crossover_probability: ops
                        .crossover_probability
                        .unwrap_or(d.crossover_probability),
                    mutation_eta: ops.mutation_eta.unwrap_or(d.mutation_eta),
                    mutation_probability: ops
                        .mutation_probability
                        .unwrap_or(d.mutation_probability),
                    seed: raw.seed.unwrap_or(d.seed),
                })
            }
        };

        let convergence_tolerance = raw.convergence_tolerance.unwrap_or(1e-3);
        if !(convergence_tolerance.is_finite() && convergence_tolerance >= 0.0) {
            return Err(fail(at(
                format!(
                    "convergence_tolerance: {convergence_tolerance} is not allowed: a finite number ≥ 0"
                ),
                locate_key(text, "convergence_tolerance"),
            )));
        }
        let plan = Plan {
            name,
            convergence_tolerance,
            source: path.to_string(),
            optimiser,
            variables,
            objectives,
            combine: raw.combine.unwrap_or(Combine::Mean),
            base,
            base_overrides,
            operating_points,
        };
        plan.check_optimiser(text).map_err(&fail)?;
        plan.check_designs(text, op_section).map_err(&fail)?;
        Ok(plan)
    }

    /// Checks the optimiser's settings by running it on a probe that stops at the first
    /// evaluation (every setting is checked before it).
    fn check_optimiser(&self, text: &str) -> Result<(), String> {
        let mut probe = ConfigProbe {
            bounds: self.variables.iter().map(|v| (v.lower, v.upper)).collect(),
            n_objectives: self.n_objectives(),
        };
        let outcome = match &self.optimiser {
            Optimiser::Paper(ga) => ga.run(&mut probe).map(|_| ()),
            Optimiser::Nsga2(ga) => ga.run(&mut probe).map(|_| ()),
        };
        let e = match outcome {
            Ok(()) | Err(GaError::Evaluation { .. }) => return Ok(()),
            Err(e) => e,
        };
        let (field, location) = match &e {
            GaError::PopulationTooSmall { .. } => ("population", locate_key(text, "population")),
            GaError::InvalidParameter { name, .. } => match *name {
                "max_generations" => ("generations", locate_key(text, "generations")),
                "stall_generations" => ("stall_generations", locate_key(text, "stall_generations")),
                "stall_tolerance" => ("stall_tolerance", locate_key(text, "stall_tolerance")),
                "elite_count + mutated_count" => (
                    "operators.elite_count + operators.mutated_count",
                    locate_in(text, "operators", "mutated_count")
                        .or_else(|| locate_key(text, "population")),
                ),
                other => (other, locate_in(text, "operators", other)),
            },
            _ => ("variables", locate_key(text, "variables")),
        };
        let field = match field {
            "crossover_eta" | "crossover_probability" | "mutation_eta" | "mutation_probability" => {
                format!("operators.{field}")
            }
            f => f.to_string(),
        };
        Err(at(format!("{field}: {e}"), location))
    }

    /// Validates the baseline, each variable at each bound, and all variables at their lower
    /// and at their upper bounds, at every operating point: the checks that involve several
    /// parameters (support span below l1, |E| below R_ε, dt within the RK4 bound, …).
    fn check_designs(&self, text: &str, op_section: &str) -> Result<(), String> {
        let baseline = self.baseline_design();
        for k in 0..self.operating_points.len() {
            if let Err(e) = self.parameter_set(&baseline, k).validate() {
                let context = if self.operating_points[k].overrides.is_empty() {
                    "baseline design".to_string()
                } else {
                    format!("{op_section}[{k}], baseline design")
                };
                return Err(with_location(text, &format!("{context}: {e}")));
            }
        }
        let mut trials: Vec<(Option<usize>, &str, Vec<f64>)> = Vec::new();
        for (j, v) in self.variables.iter().enumerate() {
            for (which, bound) in [("lower", v.lower), ("upper", v.upper)] {
                let mut design = baseline.clone();
                design[j] = bound;
                trials.push((Some(j), which, design));
            }
        }
        trials.push((
            None,
            "lower",
            self.variables.iter().map(|v| v.lower).collect(),
        ));
        trials.push((
            None,
            "upper",
            self.variables.iter().map(|v| v.upper).collect(),
        ));
        for (j, which, design) in &trials {
            for k in 0..self.operating_points.len() {
                let Err(e) = self.parameter_set(design, k).validate() else {
                    continue;
                };
                let op = if self.operating_points.len() > 1 {
                    format!(" at operating point {k}")
                } else {
                    String::new()
                };
                return Err(match j {
                    Some(j) => {
                        let v = &self.variables[*j];
                        let n = v.spec.name;
                        let value = if *which == "lower" { v.lower } else { v.upper };
                        at(
                            format!(
                                "variables.{n}: the {which} bound {value} {} gives an invalid design{op}: {e}",
                                v.spec.unit
                            ),
                            locate_in(text, "variables", n),
                        )
                    }
                    None => at(
                        format!(
                            "variables: every variable at its {which} bound gives an invalid design{op}: {e}"
                        ),
                        locate_key(text, "variables"),
                    ),
                });
            }
        }
        Ok(())
    }

    /// Number of objectives the optimiser sees: 1 (the fitness) for the paper GA, one per
    /// objective for NSGA-II.
    pub fn n_objectives(&self) -> usize {
        match self.optimiser {
            Optimiser::Paper(_) => 1,
            Optimiser::Nsga2(_) => self.objectives.len(),
        }
    }

    /// Operating point `k` as JSON: its effective `torque_nm` and `speed_rpm`, then its other
    /// overrides.
    pub fn operating_point_json(&self, k: usize) -> Value {
        let p = self.parameter_set(&self.baseline_design(), k);
        let mut m = Map::new();
        m.insert("torque_nm".into(), json!(p.torque_nm));
        m.insert("speed_rpm".into(), json!(p.speed_rpm));
        for (n, v) in &self.operating_points[k].overrides {
            m.insert(n.clone(), json!(v));
        }
        Value::Object(m)
    }

    /// The baseline design: the base parameter set's value of each variable.
    pub fn baseline_design(&self) -> Vec<f64> {
        self.variables
            .iter()
            .map(|v| (v.spec.get)(&self.base))
            .collect()
    }

    /// The parameter set of `design` (one value per variable) at operating point `k`: the
    /// base, then the operating point's overrides, then the design variables.
    pub fn parameter_set(&self, design: &[f64], k: usize) -> Params {
        let mut p = self.base;
        for (n, v) in &self.operating_points[k].overrides {
            let spec = params::spec(n).expect("checked while parsing");
            (spec.set)(&mut p, *v);
        }
        for (v, &x) in self.variables.iter().zip(design) {
            (v.spec.set)(&mut p, x);
        }
        p
    }

    /// The resolved configuration as JSON (recorded in `best.json` and the Parquet metadata).
    pub fn config_json(&self) -> Value {
        let optimiser = match &self.optimiser {
            Optimiser::Paper(ga) => json!({
                "algorithm": "paper",
                "population": ga.population,
                "generations": ga.max_generations,
                "stall_generations": ga.stall_generations,
                "stall_tolerance": ga.stall_tolerance,
                "seed": ga.seed,
                "operators": {
                    "elite_count": ga.elite_count,
                    "mutated_count": ga.mutated_count,
                    "mutation_parents": match ga.mutation_parents {
                        MutationParents::Tournament => "tournament",
                        MutationParents::Worst => "worst",
                    },
                    "crossover_eta": ga.crossover_eta,
                    "crossover_probability": ga.crossover_probability,
                    "mutation_eta": ga.mutation_eta,
                    "mutation_probability": ga.mutation_probability,
                },
            }),
            Optimiser::Nsga2(ga) => json!({
                "algorithm": "nsga2",
                "population": ga.population,
                "generations": ga.max_generations,
                "seed": ga.seed,
                "operators": {
                    "crossover_eta": ga.crossover_eta,
                    "crossover_probability": ga.crossover_probability,
                    "mutation_eta": ga.mutation_eta,
                    "mutation_probability": ga.mutation_probability,
                },
            }),
        };
        let mut m = match optimiser {
            Value::Object(m) => m,
            _ => Map::new(),
        };
        let mut out = Map::new();
        out.insert("name".into(), json!(self.name));
        out.insert("source".into(), json!(self.source));
        out.append(&mut m);
        out.insert(
            "variables".into(),
            Value::Array(
                self.variables
                    .iter()
                    .map(|v| {
                        json!({
                            "name": v.spec.name,
                            "unit": v.spec.unit,
                            "min": v.lower,
                            "max": v.upper,
                            "baseline": (v.spec.get)(&self.base),
                        })
                    })
                    .collect(),
            ),
        );
        out.insert(
            "objectives".into(),
            Value::Array(
                self.objectives
                    .iter()
                    .map(|o| {
                        json!({
                            "measure": o.measure,
                            "unit": o.unit,
                            "weight": o.weight,
                            "normalised_weight": o.normalised_weight,
                        })
                    })
                    .collect(),
            ),
        );
        out.insert("combine".into(), json!(self.combine.as_str()));
        out.insert(
            "convergence_tolerance".into(),
            json!(self.convergence_tolerance),
        );
        out.insert(
            "base".into(),
            Value::Object(
                self.base_overrides
                    .iter()
                    .map(|(n, v)| (n.clone(), json!(v)))
                    .collect(),
            ),
        );
        out.insert(
            "simulation".into(),
            json!({
                "dt_s": self.base.dt_s,
                "settle_s": self.base.settle_s,
                "window_s": self.base.window_s,
                "periodic_steady_state": self.base.periodic_steady_state != 0.0,
                "steady_tol": self.base.steady_tol,
                "max_settle_periods": self.base.max_settle_periods as u64,
                "window_periods": self.base.window_periods as u64,
            }),
        );
        out.insert(
            "operating_points".into(),
            Value::Array(
                self.operating_points
                    .iter()
                    .map(OperatingPoint::to_json)
                    .collect(),
            ),
        );
        Value::Object(out)
    }
}

// ---------------------------------------------------------------------------------------------
// The driveline as an optimisation problem
// ---------------------------------------------------------------------------------------------

/// How a candidate's evaluation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CandidateStatus {
    /// Simulated at every operating point with finite measures.
    Ok,
    /// Periodic mode: reached no steady state within `max_settle_periods` at some operating
    /// point (and diverged at none); failed like a diverged candidate.
    NotSettled,
    /// Diverged (or gave a non-finite measure) at some operating point.
    Diverged,
    /// Its parameter set failed validation (e.g. dt above the RK4 bound) and was not simulated.
    Invalid,
}

impl CandidateStatus {
    /// `"ok"`, `"not_settled"`, `"diverged"` or `"invalid"`.
    pub fn as_str(self) -> &'static str {
        match self {
            CandidateStatus::Ok => "ok",
            CandidateStatus::NotSettled => "not_settled",
            CandidateStatus::Diverged => "diverged",
            CandidateStatus::Invalid => "invalid",
        }
    }
}

/// A simulation's status and measures at one operating point (`None`, `None`: not simulated;
/// measures `None`: diverged; a `not_settled` simulation has the measures of its last window).
pub type PointOutcome = (Option<Status>, Option<Measures>);

/// What the batch gave one design: its outcome at every operating point and, if it diverged,
/// a message; `Err` (the message) if its parameter set is invalid and it was not simulated.
type DesignOutcome = Result<(Vec<PointOutcome>, Option<String>), String>;

/// One candidate's evaluation over every operating point.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// How it ended.
    pub status: CandidateStatus,
    /// Per operating point: the simulation's status and measures (`None`: diverged or not run).
    pub outcomes: Vec<PointOutcome>,
    /// Relative objectives J (one per objective, combined over operating points; `+∞` when the
    /// candidate failed).
    pub relative: Vec<f64>,
    /// Weighted mean of `relative` (`+∞` when the candidate failed).
    pub fitness: f64,
    /// Why it failed, if it did.
    pub message: Option<String>,
}

/// A failed candidate, as recorded in `best.json`.
#[derive(Debug, Clone)]
pub struct Failure {
    /// Generation whose batch held it.
    pub generation: usize,
    /// Its design variables.
    pub variables: Vec<f64>,
    /// `not_settled`, `diverged` or `invalid`.
    pub status: CandidateStatus,
    /// What went wrong.
    pub message: String,
}

/// Why a candidate simulated at every operating point (`sims`, in order) failed, or `None`
/// when every simulation is `ok`: the operating points where it diverged, and those where it
/// did not settle (with their `steady_error` and the setting of `base`).
fn failure_message(sims: &[SetOutcome], base: &Params) -> Option<String> {
    let at = |status: Status| -> Vec<String> {
        sims.iter()
            .enumerate()
            .filter(|(_, o)| o.status == status)
            .map(|(k, o)| match o.info.steady_error {
                Some(e) if status == Status::NotSettled => format!("{k} (steady_error {e:.3e})"),
                _ => k.to_string(),
            })
            .collect()
    };
    let mut problems = Vec::new();
    let diverged = at(Status::Diverged);
    if !diverged.is_empty() {
        problems.push(format!(
            "diverged at operating point {}",
            diverged.join(", ")
        ));
    }
    let unsettled = at(Status::NotSettled);
    if !unsettled.is_empty() {
        problems.push(format!(
            "not settled (no periodic steady state within max_settle_periods = {}, steady_tol = \
             {:e}) at operating point {}",
            base.max_settle_periods,
            base.steady_tol,
            unsettled.join(", ")
        ));
    }
    (!problems.is_empty()).then(|| problems.join("; "))
}

/// The bit pattern of a design, a key that identifies re-used candidates (elites, survivors).
fn design_key(design: &[f64]) -> Vec<u64> {
    design.iter().map(|x| x.to_bits()).collect()
}

/// The driveline model as a [`Problem`]: each call of `evaluate` (one generation) builds the
/// parameter sets of every candidate at every operating point and runs them as **one**
/// [`simulate_batch`] call.
pub struct DrivelineProblem<'a> {
    plan: &'a Plan,
    /// Baseline measures at each operating point (the normalisation).
    baseline: Vec<Measures>,
    /// The baseline's own evaluation (fitness 1).
    baseline_evaluation: Evaluation,
    options: BatchOptions,
    generation: usize,
    simulations: usize,
    evaluations: HashMap<Vec<u64>, Evaluation>,
    failures: Vec<Failure>,
}

impl<'a> DrivelineProblem<'a> {
    /// Simulates the baseline design at every operating point (one batch) and keeps its
    /// measures as the normalisation.
    ///
    /// # Errors
    /// The baseline diverges, or an objective's baseline value is zero or not finite.
    pub fn new(plan: &'a Plan) -> Result<Self, OptimizeError> {
        let lanes = SimdWidth::detect().lanes();
        let options = BatchOptions {
            // One lane group per rayon task, so even a small generation uses every core.
            chunk_sets: lanes,
            simd: None,
        };
        let mut problem = DrivelineProblem {
            plan,
            baseline: Vec::new(),
            baseline_evaluation: Evaluation {
                status: CandidateStatus::Ok,
                outcomes: Vec::new(),
                relative: Vec::new(),
                fitness: 1.0,
                message: None,
            },
            options,
            generation: 0,
            simulations: 0,
            evaluations: HashMap::new(),
            failures: Vec::new(),
        };
        let design = plan.baseline_design();
        let outcomes = problem.simulate(std::slice::from_ref(&design))?.remove(0);
        let (outcomes, message) = match outcomes {
            Ok(o) => o,
            Err(message) => return Err(OptimizeError::Baseline(message)),
        };
        let mut baseline = Vec::with_capacity(outcomes.len());
        for (k, (status, measures)) in outcomes.iter().enumerate() {
            let Some(m) = measures else {
                return Err(OptimizeError::Baseline(format!(
                    "the simulation {} at operating point {k} {}",
                    status.map_or("failed", Status::as_str),
                    plan.operating_point_json(k)
                )));
            };
            for o in &plan.objectives {
                let v = m.to_array()[o.index];
                if !(v.is_finite() && v > 0.0) {
                    return Err(OptimizeError::Baseline(format!(
                        "objective `{}` is {v}{} at operating point {k} {}; it cannot normalise the objective (choose another measure)",
                        o.measure,
                        if o.unit == "-" { String::new() } else { format!(" {}", o.unit) },
                        plan.operating_point_json(k)
                    )));
                }
            }
            baseline.push(*m);
        }
        if let Some(message) = message {
            let hint = if outcomes.iter().any(|(s, _)| *s == Some(Status::NotSettled)) {
                "; it cannot normalise the objectives (raise simulation.max_settle_periods or \
                 simulation.steady_tol)"
            } else {
                ""
            };
            return Err(OptimizeError::Baseline(format!("{message}{hint}")));
        }
        problem.baseline = baseline;
        problem.baseline_evaluation = problem.score(outcomes, None);
        Ok(problem)
    }

    /// Simulates every design at every operating point in one batch. Per design: the outcome
    /// at each operating point and a failure message (`Err` if its parameter set is invalid).
    fn simulate(&mut self, designs: &[Vec<f64>]) -> Result<Vec<DesignOutcome>, OptimizeError> {
        let n_ops = self.plan.operating_points.len();
        let mut sets = Vec::with_capacity(designs.len() * n_ops);
        let mut invalid: Vec<Option<String>> = vec![None; designs.len()];
        for (c, design) in designs.iter().enumerate() {
            let candidate_sets: Vec<Params> = (0..n_ops)
                .map(|k| self.plan.parameter_set(design, k))
                .collect();
            match candidate_sets
                .iter()
                .enumerate()
                .find_map(|(k, p)| p.validate().err().map(|e| (k, e)))
            {
                Some((k, e)) => invalid[c] = Some(format!("operating point {k}: {e}")),
                None => sets.extend(candidate_sets),
            }
        }
        let outcomes = if sets.is_empty() {
            Vec::new()
        } else {
            simulate_batch(&sets, &self.options)
                .map_err(|(index, source)| OptimizeError::Simulation { index, source })?
        };
        self.simulations += sets.len();
        let mut next = outcomes.into_iter();
        Ok(invalid
            .into_iter()
            .map(|message| match message {
                Some(m) => Err(m),
                None => {
                    let sims: Vec<SetOutcome> = next.by_ref().take(n_ops).collect();
                    let message = failure_message(&sims, &self.plan.base);
                    let per_op: Vec<PointOutcome> =
                        sims.iter().map(|o| (Some(o.status), o.measures)).collect();
                    Ok((per_op, message))
                }
            })
            .collect())
    }

    /// The relative objectives and fitness of one candidate's outcomes.
    fn score(&self, outcomes: Vec<PointOutcome>, message: Option<String>) -> Evaluation {
        let n = self.plan.objectives.len();
        let failed = |status, outcomes, message| Evaluation {
            status,
            outcomes,
            relative: vec![f64::INFINITY; n],
            fitness: f64::INFINITY,
            message: Some(message),
        };
        if let Some(message) = message {
            // diverged anywhere is the worse failure; else not settled somewhere
            let status = if outcomes.iter().any(|(s, _)| *s == Some(Status::NotSettled))
                && !outcomes.iter().any(|(s, _)| *s == Some(Status::Diverged))
            {
                CandidateStatus::NotSettled
            } else {
                CandidateStatus::Diverged
            };
            return failed(status, outcomes, message);
        }
        let mut relative = Vec::with_capacity(n);
        for o in &self.plan.objectives {
            let ratios: Vec<f64> = outcomes
                .iter()
                .zip(&self.baseline)
                .map(|((_, m), b)| {
                    m.map_or(f64::NAN, |m| m.to_array()[o.index] / b.to_array()[o.index])
                })
                .collect();
            let j = match self.plan.combine {
                Combine::Mean => ratios.iter().sum::<f64>() / ratios.len() as f64,
                Combine::Worst => ratios.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            };
            if !j.is_finite() || ratios.iter().any(|r| !r.is_finite()) {
                return failed(
                    CandidateStatus::Diverged,
                    outcomes,
                    format!("measure `{}` is not finite", o.measure),
                );
            }
            relative.push(j);
        }
        let fitness = relative
            .iter()
            .zip(&self.plan.objectives)
            .map(|(j, o)| j * o.normalised_weight)
            .sum();
        Evaluation {
            status: CandidateStatus::Ok,
            outcomes,
            relative,
            fitness,
            message: None,
        }
    }

    /// The evaluation of a design already evaluated (every design handed out by the
    /// optimisers was).
    pub fn evaluation(&self, design: &[f64]) -> Option<&Evaluation> {
        self.evaluations.get(&design_key(design))
    }

    /// The baseline design's evaluation (fitness 1, every J 1).
    pub fn baseline_evaluation(&self) -> &Evaluation {
        &self.baseline_evaluation
    }
}

impl Problem for DrivelineProblem<'_> {
    type Error = OptimizeError;

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.plan
            .variables
            .iter()
            .map(|v| (v.lower, v.upper))
            .collect()
    }

    fn n_objectives(&self) -> usize {
        self.plan.n_objectives()
    }

    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, OptimizeError> {
        let results = self.simulate(candidates)?;
        let mut objectives = Vec::with_capacity(candidates.len());
        for (design, result) in candidates.iter().zip(results) {
            let evaluation = match result {
                Ok((outcomes, message)) => self.score(outcomes, message),
                Err(message) => Evaluation {
                    status: CandidateStatus::Invalid,
                    outcomes: vec![(None, None); self.plan.operating_points.len()],
                    relative: vec![f64::INFINITY; self.plan.objectives.len()],
                    fitness: f64::INFINITY,
                    message: Some(message),
                },
            };
            if let Some(message) = &evaluation.message {
                self.failures.push(Failure {
                    generation: self.generation,
                    variables: design.clone(),
                    status: evaluation.status,
                    message: message.clone(),
                });
            }
            objectives.push(match self.plan.optimiser {
                Optimiser::Paper(_) => vec![evaluation.fitness],
                Optimiser::Nsga2(_) => evaluation.relative.clone(),
            });
            self.evaluations.insert(design_key(design), evaluation);
        }
        self.generation += 1;
        Ok(objectives)
    }
}

// ---------------------------------------------------------------------------------------------
// Parquet tables
// ---------------------------------------------------------------------------------------------

/// The values of one column.
enum ColumnData {
    /// Unsigned integers.
    U64(Vec<u64>),
    /// Floats; `None` is null.
    F64(Vec<Option<f64>>),
    /// Strings.
    Str(Vec<String>),
}

/// One column: name, unit, values.
struct Column {
    name: String,
    unit: String,
    data: ColumnData,
}

/// Writes `columns` as one Parquet file, each column's unit in its Arrow field metadata, through
/// `<path>.partial` renamed when complete.
fn write_table(
    path: &Path,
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
        fields.push(
            Field::new(&c.name, data_type, nullable)
                .with_metadata(HashMap::from([("unit".to_string(), c.unit)])),
        );
        arrays.push(array);
    }
    let schema = Arc::new(
        Schema::new(fields).with_metadata(
            metadata
                .iter()
                .cloned()
                .collect::<HashMap<String, String>>(),
        ),
    );
    let batch = RecordBatch::try_new(schema.clone(), arrays)?;
    let partial = crate::dataset::write::partial_path(path);
    let file =
        File::create(&partial).with_context(|| format!("cannot create {}", partial.display()))?;
    let props = crate::dataset::write::writer_properties(metadata, None);
    let written = (|| -> anyhow::Result<()> {
        let mut writer = ArrowWriter::try_new(file, schema, Some(props))?;
        writer.write(&batch)?;
        writer.close()?;
        Ok(())
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&partial);
        return Err(e.context(format!("cannot write {}", partial.display())));
    }
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), path.display()))?;
    Ok(())
}

/// One row of `generations.parquet` or `pareto.parquet`.
struct Row<'e> {
    generation: u64,
    candidate: u64,
    variables: &'e [f64],
    evaluation: &'e Evaluation,
    rank_crowding: Option<(u64, f64)>,
    origin: &'static str,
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
fn candidate_columns(plan: &Plan, rows: &[Row], index_columns: &[&str]) -> Vec<Column> {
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

// ---------------------------------------------------------------------------------------------
// The command
// ---------------------------------------------------------------------------------------------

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
    /// Candidates with a point whose integration diverged.
    pub diverged: usize,
    /// Candidates the model's validation refused.
    pub invalid: usize,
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
    /// Wall time of the run [s].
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
    /// The files written (`generations.parquet`, `pareto.parquet` for NSGA-II, `best.json`).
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
}

/// Refuses an output path that is a file, or a non-empty folder without `--force`.
fn check_output_dir(out: &Path, force: bool) -> anyhow::Result<()> {
    if !out.exists() {
        return Ok(());
    }
    anyhow::ensure!(
        out.is_dir(),
        "output path {} exists and is not a directory",
        out.display()
    );
    let non_empty = std::fs::read_dir(out)
        .with_context(|| format!("cannot read output directory {}", out.display()))?
        .next()
        .is_some();
    anyhow::ensure!(
        !non_empty || force,
        "output directory {} is not empty: choose another with --out DIR, or pass --force to replace the files of an earlier run",
        out.display()
    );
    Ok(())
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
    let result = ga.run_with_observer(problem, |g: &PaperGeneration| {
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
    let result = ga.run_with_observer(problem, |g: &Nsga2Generation| {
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
    check_output_dir(&out, opts.force)?;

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
    let summary = match &plan.optimiser {
        Optimiser::Paper(ga) => run_paper(ga, &mut problem, progress, start)?,
        Optimiser::Nsga2(ga) => run_nsga2(ga, &mut problem, progress, start)?,
    };
    let wall_time_s = start.elapsed().as_secs_f64();

    // Output.
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let config = plan.config_json();
    let metadata = vec![
        (
            "drivesweep.version".to_string(),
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
    write_table(
        &out.join("generations.parquet"),
        candidate_columns(&plan, &rows, &["generation", "candidate"]),
        &metadata,
    )?;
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
                candidate_columns(&plan, &rows, &["point"]),
                &metadata,
            )?;
        }
        None if pareto_path.exists() => std::fs::remove_file(&pareto_path)
            .with_context(|| format!("cannot remove stale {}", pareto_path.display()))?,
        None => {}
    }
    // figures and a report of the run these files replace
    crate::dataset::layout::remove_derived_outputs(&out)?;

    let converged_at = summary.best.as_ref().and_then(|(_, best)| {
        converged_generation(
            rows.iter().map(|r| (r.generation, r.evaluation.fitness)),
            best.fitness,
            plan.convergence_tolerance,
        )
    });
    let baseline_design = plan.baseline_design();
    let baseline = problem.baseline_evaluation();
    let best_json = summary
        .best
        .as_ref()
        .map_or(Value::Null, |(x, e)| design_json(&plan, x, e));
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
    let report = json!({
        "name": plan.name,
        "algorithm": plan.optimiser.algorithm().as_str(),
        "baseline": design_json(&plan, &baseline_design, baseline),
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
    });
    let best_path = out.join("best.json");
    let tmp = out.join("best.json.partial");
    std::fs::write(&tmp, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &best_path)
        .with_context(|| format!("cannot rename to {}", best_path.display()))?;

    let failed_of = |status: CandidateStatus| {
        problem
            .failures
            .iter()
            .filter(|f| f.status == status)
            .count()
    };
    let failures = FailureCounts {
        not_settled: failed_of(CandidateStatus::NotSettled),
        diverged: failed_of(CandidateStatus::Diverged),
        invalid: failed_of(CandidateStatus::Invalid),
    };
    let files = [
        Some("generations.parquet"),
        summary.pareto.as_ref().map(|_| "pareto.parquet"),
        Some("best.json"),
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
    use super::*;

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
            (plan.variables[1].lower, plan.variables[1].upper),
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
        assert_eq!(plan.variables[1].lower, 0.03);
        assert_eq!(plan.objectives[0].normalised_weight, 2.0 / 3.0);
        assert_eq!(plan.base.fluct_torque_nm, 4.0);
        let p = plan.parameter_set(&[0.11, 0.05], 1);
        assert_eq!(
            (p.torque_nm, p.speed_rpm, p.backlash_mm, p.settle_s),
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
            info: RunInfo {
                steady_error: Some(3.0e-4),
                settle_periods: Some(40),
                dt_used_s: 1e-5,
                set_steps: 41 * 4000,
            },
        };
        let unsettled = [sim(Status::NotSettled, Some(measures))];
        let message = failure_message(&unsettled, &plan.base).unwrap();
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
        let message = failure_message(&both, &plan.base).unwrap();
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
        assert!(failure_message(&[sim(Status::Ok, Some(measures))], &plan.base).is_none());
    }

    #[test]
    fn the_periodic_settings_are_simulation_keys() {
        let plan = parse(
            "simulation: {periodic_steady_state: true, steady_tol: 1.0e-7, max_settle_periods: 50, window_periods: 2}\n",
        )
        .unwrap();
        assert_eq!(
            (
                plan.base.periodic_steady_state,
                plan.base.steady_tol,
                plan.base.max_settle_periods,
                plan.base.window_periods
            ),
            (1.0, 1.0e-7, 50.0, 2.0)
        );
        let sim = &plan.config_json()["simulation"];
        assert_eq!(sim["periodic_steady_state"], true);
        assert_eq!(sim["max_settle_periods"], 50);
        let plan = parse("simulation: {periodic_steady_state: 0}\n").unwrap();
        assert_eq!(plan.base.periodic_steady_state, 0.0);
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
