//! The optimisation file resolved into a validated [`Plan`]: variables, objectives, operating
//! points and the optimiser, every name and bound checked before any simulation.

use std::path::Path;

use drivesweep_ga::{GaError, MutationParents, Nsga2, PaperGa, Problem};
use drivesweep_model::params::{self, Kind, ParamSpec, SIMULATION_NAMES};
use drivesweep_model::{Case, Params, Simulation, MEASURE_NAMES, MEASURE_UNITS};
use serde_json::{json, Map, Value};

use super::{OptimizeError, DEFAULT_OBJECTIVES, DEFAULT_VARIABLES};
use crate::study::case::{base_case, overrides_json, BaseError};
use crate::study::names::check_folder_name;
use crate::study::names::{at, locate_in, locate_key, with_location};
use crate::study::numbers::Numbers;
use crate::study::optimization_file::{
    is_blank_yaml, suggest_known, Algorithm, Combine, NamedMap, RawConfig, RawMutationParents,
};
use crate::study::simulation::simulation_json;
use crate::study::{check_text, parse_yaml, read_text, FileKind};

/// The most candidates a run may evaluate, population × generations (10⁷): every generation
/// is kept in memory for `generations.parquet` (about 200 bytes a candidate, so 2 GB).
pub const MAX_CANDIDATES: u64 = 10_000_000;

/// A design variable (the study's one type): a real-valued model parameter and the interval
/// [min, max] the optimiser searches.
pub use crate::study::variable::Variable;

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
    /// The base parameter set (the model's defaults, then `base`): the baseline design.
    pub base: Params,
    /// The simulation setting every candidate at every operating point shares.
    pub simulation: Simulation,
    /// The `base` overrides as written.
    pub base_overrides: Vec<(String, f64)>,
    /// Operating points (at least one).
    pub operating_points: Vec<OperatingPoint>,
}

/// Parameter overrides as written: (name, value in the parameter's unit).
type Overrides = Vec<(String, f64)>;

/// The base parameter set (the model's defaults, then `base`: physical parameters only) with
/// the `base` overrides as written, and the simulation setting (the model's, then `simulation`).
fn resolve_base(raw: &RawConfig, text: &str) -> Result<(Params, Overrides, Simulation), String> {
    let base_overrides = raw.base.clone().unwrap_or_default().values;
    let no_setting = |n: &str| {
        if SIMULATION_NAMES.contains(&n) {
            return Err(at(
                format!("base.{n}: set the simulation under `simulation`, not `base`"),
                locate_in(text, "base", n),
            ));
        }
        Ok(())
    };
    let block = raw.simulation.clone().unwrap_or_default();
    let case = base_case(&base_overrides, &block, no_setting).map_err(|e| match e {
        BaseError::Refused(m) => m,
        BaseError::Base(e) => format!("base: {e}"),
        BaseError::Simulation(spec, e) => at(
            format!("simulation.{}: {e}", spec.name),
            locate_in(text, "simulation", spec.name),
        ),
    })?;
    Ok((case.params, base_overrides, case.simulation))
}

/// The operating points (at least one; none of them sets the simulation) and the section that
/// names them (`operating_point` or `operating_points`).
fn resolve_operating_points(
    raw: &RawConfig,
    text: &str,
) -> Result<(Vec<OperatingPoint>, &'static str), String> {
    let operating_points: Vec<OperatingPoint> = match (&raw.operating_point, &raw.operating_points)
    {
        (Some(_), Some(_)) => {
            return Err(at(
                "operating_point and operating_points: give one of them, not both".to_string(),
                locate_key(text, "operating_point"),
            ))
        }
        (Some(op), None) => vec![OperatingPoint {
            overrides: op.values.clone(),
        }],
        (None, Some(ops)) if ops.is_empty() => {
            return Err(at(
                "operating_points: the list is empty".to_string(),
                locate_key(text, "operating_points"),
            ))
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
            if SIMULATION_NAMES.contains(&n.as_str()) {
                return Err(at(
                    format!(
                        "{op_section}[{k}].{n}: every operating point shares one simulation; set it under `simulation`"
                    ),
                    locate_in(text, op_section, n),
                ));
            }
        }
    }
    Ok((operating_points, op_section))
}

/// The design variables: real-valued physical parameters not set by an operating point, each
/// with finite bounds inside its allowed range (the paper's design range when none is given).
fn resolve_variables(
    raw: &RawConfig,
    text: &str,
    operating_points: &[OperatingPoint],
) -> Result<Vec<Variable>, String> {
    let raw_variables: Vec<(&'static ParamSpec, Option<[f64; 2]>)> = match &raw.variables {
        Some(NamedMap(v)) if !v.is_empty() => v.iter().map(|(n, b)| (n.0, *b)).collect(),
        Some(_) => {
            return Err(at(
                "variables: no design variable given".to_string(),
                locate_key(text, "variables"),
            ))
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
        if spec.is_simulation() {
            return Err(at(
                format!(
                    "variables.{n}: the simulation setting cannot be a design variable (one setting per batch)"
                ),
                here(),
            ));
        }
        if matches!(spec.kind, Kind::Flag | Kind::Integer) {
            return Err(at(
                format!(
                    "variables.{n}: only real-valued parameters can be design variables (`{n}` is {})",
                    if spec.kind == Kind::Flag { "a flag" } else { "a whole number" }
                ),
                here(),
            ));
        }
        if let Some(k) = operating_points
            .iter()
            .position(|op| op.overrides.iter().any(|(o, _)| o == n))
        {
            return Err(at(
                format!(
                    "variables.{n}: also set by operating point {k}; a design variable cannot vary with the operating point"
                ),
                here(),
            ));
        }
        let [lower, upper] = match bounds.or(spec.design_range.map(|(a, b)| [a, b])) {
            Some(b) => b,
            None => {
                return Err(at(
                    format!(
                        "variables.{n}: the paper gives no design range for `{n}`; give [min, max] in {}",
                        spec.unit
                    ),
                    here(),
                ))
            }
        };
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(at(
                format!("variables.{n}: bounds [{lower}, {upper}] must be finite with min < max"),
                here(),
            ));
        }
        for (which, v) in [("lower", lower), ("upper", upper)] {
            if spec.check(v).is_err() {
                return Err(at(
                    format!(
                        "variables.{n}: {which} bound {v} {} is outside the parameter's allowed range {}",
                        spec.unit,
                        spec.allowed()
                    ),
                    here(),
                ));
            }
        }
        variables.push(Variable {
            spec,
            min: lower,
            max: upper,
            law: "searched by the optimiser".into(),
        });
    }
    Ok(variables)
}

/// The objectives with their weights (> 0, normalised to sum 1); the defaults when none.
fn resolve_objectives(raw: &RawConfig, text: &str) -> Result<Vec<Objective>, String> {
    let raw_objectives: Vec<(usize, f64)> = match &raw.objectives {
        Some(NamedMap(o)) if !o.is_empty() => {
            let mut list = Vec::with_capacity(o.len());
            for (m, w) in o {
                let w = w.unwrap_or(1.0);
                if !(w.is_finite() && w > 0.0) {
                    return Err(at(
                        format!("objectives.{m}: weight {w} is not allowed: a finite number > 0"),
                        locate_in(text, "objectives", &m.to_string()),
                    ));
                }
                list.push((m.0, w));
            }
            list
        }
        Some(_) => {
            return Err(at(
                "objectives: no objective given".to_string(),
                locate_key(text, "objectives"),
            ))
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
    Ok(objectives)
}

/// The optimiser and its settings: the file's, else the defaults of `drivesweep-ga` (the paper
/// GA's mutated count scaled to the population); paper-only keys refused for NSGA-II.
fn resolve_optimiser(raw: &RawConfig, text: &str) -> Result<Optimiser, String> {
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
                .min(population.saturating_sub(elite_count.saturating_add(2)));
            Optimiser::Paper(PaperGa {
                population,
                max_generations: raw.generations.unwrap_or(d.max_generations),
                stall_generations: raw.stall_generations.unwrap_or(d.stall_generations),
                stall_tolerance: raw.stall_tolerance.unwrap_or(d.stall_tolerance),
                elite_count,
                mutated_count: ops.mutated_count.unwrap_or(mutated_default),
                crossover_eta: ops.crossover_eta.unwrap_or(d.crossover_eta),
                crossover_probability: ops.crossover_probability.unwrap_or(d.crossover_probability),
                mutation_parents: match ops.mutation_parents {
                    None => d.mutation_parents,
                    Some(RawMutationParents::Tournament) => MutationParents::Tournament,
                    Some(RawMutationParents::Worst) => MutationParents::Worst,
                },
                mutation_eta: ops.mutation_eta.unwrap_or(d.mutation_eta),
                mutation_probability: ops.mutation_probability.unwrap_or(d.mutation_probability),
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
                return Err(at(
                    format!(
                        "{}{key}: applies to `algorithm: paper` only (NSGA-II runs all `generations`)",
                        section.map_or(String::new(), |s| format!("{s}."))
                    ),
                    location,
                ));
            }
            let d = Nsga2::default();
            Optimiser::Nsga2(Nsga2 {
                population: raw.population.unwrap_or(d.population),
                max_generations: raw.generations.unwrap_or(d.max_generations),
                crossover_eta: ops.crossover_eta.unwrap_or(d.crossover_eta),
                crossover_probability: ops.crossover_probability.unwrap_or(d.crossover_probability),
                mutation_eta: ops.mutation_eta.unwrap_or(d.mutation_eta),
                mutation_probability: ops.mutation_probability.unwrap_or(d.mutation_probability),
                seed: raw.seed.unwrap_or(d.seed),
            })
        }
    };
    Ok(optimiser)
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

/// Every number of the file is finite: `Err` names the first that is not (its key, what is
/// allowed, its line and column), before any of them reaches arithmetic.
fn check_numbers(raw: &RawConfig, text: &str) -> Result<(), String> {
    let ops = raw.operators.clone().unwrap_or_default();
    let mut numbers = Numbers::new();
    numbers.top("stall_tolerance", raw.stall_tolerance);
    numbers.top("convergence_tolerance", raw.convergence_tolerance);
    let operators = [
        ("crossover_eta", ops.crossover_eta),
        ("crossover_probability", ops.crossover_probability),
        ("mutation_eta", ops.mutation_eta),
        ("mutation_probability", ops.mutation_probability.flatten()),
    ];
    for (key, v) in operators {
        if let Some(v) = v {
            numbers.within(
                format!("operators.{key}"),
                "operators",
                key,
                v,
                String::new(),
            );
        }
    }
    numbers.simulation(&raw.simulation.clone().unwrap_or_default(), false);
    for (n, bounds) in raw.variables.iter().flat_map(|v| v.0.iter()) {
        for v in bounds.iter().flatten() {
            let name = n.0.name;
            numbers.within(
                format!("variables.{name}"),
                "variables",
                name,
                *v,
                String::new(),
            );
        }
    }
    for (m, w) in raw.objectives.iter().flat_map(|o| o.0.iter()) {
        if let Some(w) = w {
            let name = MEASURE_NAMES[m.0];
            numbers.within(
                format!("objectives.{name}"),
                "objectives",
                name,
                *w,
                String::new(),
            );
        }
    }
    numbers.check(text)
}

impl Plan {
    /// Reads and resolves a configuration file (at most [`crate::study::MAX_FILE_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, OptimizeError> {
        let name = path.display().to_string();
        let text = read_text(path).map_err(|source| OptimizeError::Read {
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
        let fail = |message: String| OptimizeError::Config {
            path: path.to_string(),
            message,
        };
        let raw: RawConfig = if is_blank_yaml(text) {
            check_text(text).map_err(fail)?;
            RawConfig::default()
        } else {
            parse_yaml(text, FileKind::Optimization, |m| {
                with_location(text, &suggest_known(m))
            })
            .map_err(fail)?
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
        if let Err(m) = check_folder_name(&name) {
            let m = if raw.name.is_none() {
                format!("{m}; the default is the file's name: give `name:`")
            } else {
                m
            };
            return Err(fail(at(m, locate_key(text, "name"))));
        }
        check_numbers(&raw, text).map_err(&fail)?;

        let (base, base_overrides, simulation) = resolve_base(&raw, text).map_err(&fail)?;
        let (operating_points, op_section) = resolve_operating_points(&raw, text).map_err(&fail)?;
        let variables = resolve_variables(&raw, text, &operating_points).map_err(&fail)?;
        let objectives = resolve_objectives(&raw, text).map_err(&fail)?;
        let optimiser = resolve_optimiser(&raw, text).map_err(&fail)?;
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
            simulation,
            base_overrides,
            operating_points,
        };
        plan.check_sizes(text).map_err(&fail)?;
        plan.check_optimiser(text).map_err(&fail)?;
        plan.check_designs(text, op_section).map_err(&fail)?;
        Ok(plan)
    }

    /// The sizes of the run, from the settings alone, before the probe of
    /// [`Plan::check_optimiser`] allocates anything proportional to them: population ×
    /// generations at most [`MAX_CANDIDATES`] (checked arithmetic), the elite and mutated
    /// counts at most the population.
    fn check_sizes(&self, text: &str) -> Result<(), String> {
        let (population, generations) = match &self.optimiser {
            Optimiser::Paper(ga) => (ga.population, ga.max_generations),
            Optimiser::Nsga2(ga) => (ga.population, ga.max_generations),
        };
        let candidates = (population as u64).checked_mul(generations as u64);
        if candidates.is_none_or(|c| c > MAX_CANDIDATES) {
            let (key, value) = if population >= generations {
                ("population", population)
            } else {
                ("generations", generations)
            };
            return Err(at(
                format!(
                    "{key}: {value} is not allowed: population × generations ({population} × \
                     {generations}) must be at most {MAX_CANDIDATES} candidates (each generation \
                     is kept in memory for generations.parquet)"
                ),
                locate_key(text, key),
            ));
        }
        if let Optimiser::Paper(ga) = &self.optimiser {
            for (key, value) in [
                ("elite_count", ga.elite_count),
                ("mutated_count", ga.mutated_count),
            ] {
                if value > population {
                    return Err(at(
                        format!(
                            "operators.{key}: {value} is not allowed (allowed: 0 to the population, {population})"
                        ),
                        locate_in(text, "operators", key),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the optimiser's settings by running it on a probe that stops at the first
    /// evaluation (every setting is checked before it).
    fn check_optimiser(&self, text: &str) -> Result<(), String> {
        let mut probe = ConfigProbe {
            bounds: self.variables.iter().map(|v| (v.min, v.max)).collect(),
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
            if let Err(e) = self.parameter_set(&baseline, k).validate(&self.simulation) {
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
            for (which, bound) in [("lower", v.min), ("upper", v.max)] {
                let mut design = baseline.clone();
                design[j] = bound;
                trials.push((Some(j), which, design));
            }
        }
        trials.push((
            None,
            "lower",
            self.variables.iter().map(|v| v.min).collect(),
        ));
        trials.push((
            None,
            "upper",
            self.variables.iter().map(|v| v.max).collect(),
        ));
        for (j, which, design) in &trials {
            for k in 0..self.operating_points.len() {
                let Err(e) = self.parameter_set(design, k).validate(&self.simulation) else {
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
                        let value = if *which == "lower" { v.min } else { v.max };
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
        self.variables.iter().map(|v| self.value_of(v)).collect()
    }

    /// The base parameter set's value of variable `v`.
    fn value_of(&self, v: &Variable) -> f64 {
        v.spec.get(&self.base_case())
    }

    /// The base parameter set with the simulation setting.
    fn base_case(&self) -> Case {
        Case {
            params: self.base,
            simulation: self.simulation,
        }
    }

    /// The parameter set of `design` (one value per variable) at operating point `k`: the
    /// base, then the operating point's overrides, then the design variables.
    pub fn parameter_set(&self, design: &[f64], k: usize) -> Params {
        let mut case = self.base_case();
        for (n, v) in &self.operating_points[k].overrides {
            let spec = params::spec(n).expect("checked while parsing");
            spec.set_unchecked(&mut case, *v);
        }
        for (v, &x) in self.variables.iter().zip(design) {
            v.spec.set_unchecked(&mut case, x);
        }
        case.params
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
                        let mut m = v.json();
                        m.insert("baseline".into(), json!(self.value_of(v)));
                        Value::Object(m)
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
        out.insert("base".into(), overrides_json(&self.base_overrides));
        out.insert("simulation".into(), simulation_json(&self.simulation));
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Plan, String> {
        Plan::parse(text, "g.yaml", "g").map_err(|e| e.to_string())
    }

    const HEAD: &str = "name: g\nalgorithm: paper\nseed: 1\n";

    #[test]
    fn population_times_generations_is_bounded_before_anything_is_allocated() {
        // Regression: a huge population or generation count reached the GA's allocations.
        for (key, v) in [
            ("population", "1000000000000"),
            ("generations", "1000000000000"),
            ("population", "18446744073709551615"),
        ] {
            let e = parse(&format!("{HEAD}{key}: {v}\n")).unwrap_err();
            assert!(
                e.contains(&format!("{key}: {v} is not allowed"))
                    && e.contains("at most 10000000")
                    && e.contains("line 4"),
                "{e}"
            );
        }
        let e = parse(&format!(
            "{HEAD}population: 10\noperators: {{elite_count: 18446744073709551615}}\n"
        ))
        .unwrap_err();
        assert!(
            e.contains("operators.elite_count") && e.contains("line 5"),
            "{e}"
        );
    }

    #[test]
    fn the_name_is_one_plain_folder_name() {
        for bad in ["\"/\"", "\"../../x\"", "..", "\"\""] {
            let e = parse(&format!("name: {bad}\n")).unwrap_err();
            assert!(
                e.contains("not a folder name") && e.contains("line 1"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn non_finite_numbers_are_refused_naming_the_key() {
        let e = parse(&format!("{HEAD}stall_tolerance: .inf\n")).unwrap_err();
        assert!(
            e.contains("stall_tolerance: inf") && e.contains("line 4"),
            "{e}"
        );
        let e = parse(&format!(
            "{HEAD}operators:\n  crossover_probability: .nan\n"
        ))
        .unwrap_err();
        assert!(
            e.contains("operators.crossover_probability: NaN") && e.contains("line 5"),
            "{e}"
        );
        let e = parse(&format!("{HEAD}variables:\n  backlash_mm: [.inf, 0.2]\n")).unwrap_err();
        assert!(
            e.contains("variables.backlash_mm: inf") && e.contains("line 5"),
            "{e}"
        );
    }

    #[test]
    fn empty_names_are_refused_without_hanging() {
        let e = parse(&format!("{HEAD}variables:\n  \"\": [0.1, 0.2]\n")).unwrap_err();
        assert!(
            e.contains("unknown parameter ``") && e.contains("line 5"),
            "{e}"
        );
        let e = parse(&format!("{HEAD}objectives:\n  \"\": 1\n")).unwrap_err();
        assert!(e.contains("unknown objective measure ``"), "{e}");
    }

    #[test]
    fn syntax_errors_and_files_of_another_kind_are_named() {
        let e = parse(&format!("{HEAD}operators: {{elite_count: 1\n")).unwrap_err();
        assert!(
            e.contains("`{` opened at line 4 column 12 is never closed"),
            "{e}"
        );
        let e = parse(&format!("{HEAD}extra: {}\n", "{".repeat(50_000))).unwrap_err();
        assert!(e.contains("deeper than 64") && e.contains("line 4"), "{e}");
        let e = parse("name: s\ndesign:\n  sobol: {samples: 8}\n").unwrap_err();
        assert!(
            e.contains("sweep file") && e.contains("sweep run FILE"),
            "{e}"
        );
        let e = parse("torque_nm: 50\nspeed_rpm: 1500\n").unwrap_err();
        assert!(
            e.contains("case file") && e.contains("sweep simulate FILE"),
            "{e}"
        );
    }
}
