//! The resolved sweep plan (stage two of reading a sweep file): names known, values valid for
//! the model, dt stable at every variable's extremes, sizes computed — all before any
//! simulation. A plan generates any point from its index alone, so points are never
//! materialised as a whole grid and any slice of them (a chunk, a part, a shard) is the same
//! whoever computes it.

use std::path::{Path, PathBuf};

use drivesweep_model::params::{self, Kind};
use drivesweep_model::{Params, Period};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, LogNormal, Normal, Triangular};
use serde_json::{json, Value};

use crate::study::sweep_file::{Design, Distribution, Levels, SweepFile, SIMULATION_KEYS};

/// Points per part file unless the file says otherwise.
pub const DEFAULT_PART_POINTS: u64 = 100_000;

/// Periods a point is expected to take in the periodic mode, settling included, with a
/// one-period window: the quasi-Newton search of the model settles a typical point in about
/// seven (the real number depends on the damping; the dataset's `settle_periods` column
/// has it). Used only for estimates (`sweep plan`).
pub const EXPECTED_SETTLE_PERIODS: u64 = 7;

/// Draws allowed per truncated sample before the truncation is declared too narrow.
const MAX_REJECTIONS: u32 = 10_000;

/// What is wrong with a sweep, found before any simulation.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct PlanError {
    /// The sweep file.
    pub path: String,
    /// What is wrong, naming the field.
    pub message: String,
}

/// One varied parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Canonical parameter name.
    pub name: String,
    /// Its unit.
    pub unit: &'static str,
    /// Smallest value the design can give it.
    pub min: f64,
    /// Largest value the design can give it.
    pub max: f64,
    /// How it varies, in words (for `sweep plan`).
    pub law: String,
}

/// How points are generated from their index.
#[derive(Debug, Clone)]
enum Generator {
    /// Mixed radix over each variable's level list; the last variable varies fastest.
    Factorial(Vec<Vec<f64>>),
    /// Per-point ChaCha8 stream seeded from (seed, point index).
    MonteCarlo(Vec<Distribution>),
    /// Per-variable permutations of the strata, and per-point jitter from (seed, index).
    Lhs { perms: Vec<Vec<u32>>, n: u64 },
    /// Sobol points (index + 1, skipping the origin), optionally in Saltelli's arrangement.
    Sobol {
        directions: Vec<[u32; 32]>,
        saltelli: bool,
    },
}

/// A validated sweep, ready to run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Sweep name.
    pub name: String,
    /// Seed of the random designs.
    pub seed: u64,
    /// The base parameter set (defaults, then `base`, then `simulation`).
    pub base: Params,
    /// Varied parameters, in file order.
    pub variables: Vec<Variable>,
    /// Design kind: `full_factorial`, `monte_carlo`, `latin_hypercube` or `sobol`.
    pub design_kind: &'static str,
    /// Number of points.
    pub points: u64,
    /// Points per part file.
    pub part_points: u64,
    /// The size above which the design is refused unless forced.
    pub max_points: u64,
    /// Output folder.
    pub output_dir: PathBuf,
    /// The resolved configuration, as JSON (written to `sweep.yaml` and the file metadata).
    pub resolved: Value,
    /// Simulation keys the file sets that the run does not use (`settle_s`, `window_s` in the
    /// periodic mode).
    pub unused_keys: Vec<&'static str>,
    generator: Generator,
    /// Ranges (lo, hi) of the Sobol / Latin-hypercube variables.
    ranges: Vec<(f64, f64)>,
}

/// splitmix64: the per-point seeds of the random designs.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The random stream of point `i` of a sweep seeded `seed` (independent of chunking).
fn point_rng(seed: u64, i: u64, salt: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(mix(mix(seed ^ salt).wrapping_add(i)))
}

impl Plan {
    /// Resolves and validates a sweep file; `out` overrides `output.dir`.
    pub fn resolve(file: &SweepFile, path: &str, out: Option<&Path>) -> Result<Plan, PlanError> {
        let err = |message: String| PlanError {
            path: path.to_string(),
            message,
        };
        let mut base = Params::default();
        for (name, v) in &file.base.values {
            base.set(name, *v).map_err(|e| err(format!("base: {e}")))?;
        }
        for (name, v) in file.simulation.given() {
            let spec = params::lookup(name).expect("simulation parameter");
            spec.check(v)
                .map_err(|e| err(format!("simulation.{name}: {e}")))?;
            base.set(name, v).expect("checked");
        }
        base.validate()
            .map_err(|e| err(format!("the base parameter set: {e}")))?;
        // settle_s and window_s given but not used: say so (`sweep plan`, `sweep run`)
        let unused_keys: Vec<&'static str> = if base.periodic_steady_state != 0.0 {
            ["settle_s", "window_s"]
                .into_iter()
                .filter(|k| {
                    file.simulation.given().iter().any(|(n, _)| n == k)
                        || file.base.values.iter().any(|(n, _)| n == k)
                })
                .collect()
        } else {
            Vec::new()
        };

        let (design_kind, generator, variables, points, ranges) =
            Self::design(file).map_err(err)?;
        for v in &variables {
            if SIMULATION_KEYS.contains(&v.name.as_str()) {
                return Err(err(format!(
                    "design variable `{}`: the simulation setting cannot vary within a sweep \
                     (every point shares one {}); set it under `simulation`",
                    v.name,
                    SIMULATION_KEYS.join(", ")
                )));
            }
            let spec = params::lookup(&v.name).map_err(|e| err(e.to_string()))?;
            if spec.kind == Kind::Flag || spec.kind == Kind::Integer {
                for x in [v.min, v.max] {
                    if x.fract() != 0.0 {
                        return Err(err(format!(
                            "design variable `{}` takes whole values ({}), but its design reaches {x}",
                            v.name,
                            spec.allowed()
                        )));
                    }
                }
            }
            // Unbounded ends of Monte Carlo laws are checked on the points drawn
            // (`check_extremes`).
            for x in [v.min, v.max].into_iter().filter(|x| x.is_finite()) {
                spec.check(x).map_err(|e| {
                    err(format!(
                        "design variable `{}` reaches {x}, outside what the model allows: {e}",
                        v.name
                    ))
                })?;
            }
        }
        if base.periodic_steady_state != 0.0 {
            check_periods(&base, &variables, &generator).map_err(err)?;
        }
        let max_points = file
            .limits
            .max_points
            .unwrap_or(crate::study::sweep_file::DEFAULT_MAX_POINTS);
        let part_points = file.output.part_points.unwrap_or(DEFAULT_PART_POINTS);
        if part_points == 0 {
            return Err(err(
                "output.part_points: must be at least 1 (allowed: 1 or more)".into(),
            ));
        }
        let output_dir = match (out, &file.output.dir) {
            (Some(o), _) => o.to_path_buf(),
            (None, Some(d)) => PathBuf::from(d),
            (None, None) => PathBuf::from("results").join(&file.name),
        };
        let mut plan = Plan {
            name: file.name.clone(),
            seed: file.seed,
            base,
            variables,
            design_kind,
            points,
            part_points,
            max_points,
            output_dir,
            resolved: Value::Null,
            unused_keys,
            generator,
            ranges,
        };
        plan.check_extremes().map_err(err)?;
        plan.resolved = plan.resolved_json(file, max_points);
        Ok(plan)
    }

    /// The design's generator, variables, size and ranges.
    #[allow(clippy::type_complexity)]
    fn design(
        file: &SweepFile,
    ) -> Result<(&'static str, Generator, Vec<Variable>, u64, Vec<(f64, f64)>), String> {
        let unit = |n: &str| params::spec(n).map(|s| s.unit).unwrap_or("");
        let interval = |what: &str, name: &str, lo: f64, hi: f64| -> Result<(), String> {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "{what} `{name}`: min ({lo}) must be finite and below max ({hi})"
                ));
            }
            Ok(())
        };
        let no_vars = |what: &str| format!("design.{what}: at least one variable is required");
        match &file.design {
            Design::FullFactorial(vars) => {
                if vars.0.is_empty() {
                    return Err(no_vars("full_factorial"));
                }
                let mut levels = Vec::new();
                let mut variables = Vec::new();
                let mut points: u64 = 1;
                for (name, l) in &vars.0 {
                    let vals = factorial_levels(name, l)?;
                    points = points.checked_mul(vals.len() as u64).ok_or_else(|| {
                        "design.full_factorial: the number of points overflows 2^64".to_string()
                    })?;
                    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    variables.push(Variable {
                        name: name.clone(),
                        unit: unit(name),
                        min: lo,
                        max: hi,
                        law: format!("{} levels", vals.len()),
                    });
                    levels.push(vals);
                }
                Ok((
                    "full_factorial",
                    Generator::Factorial(levels),
                    variables,
                    points,
                    Vec::new(),
                ))
            }
            Design::MonteCarlo(mc) => {
                if mc.variables.0.is_empty() {
                    return Err(no_vars("monte_carlo.variables"));
                }
                if mc.samples == 0 {
                    return Err("design.monte_carlo.samples: must be at least 1".into());
                }
                let mut variables = Vec::new();
                let mut laws = Vec::new();
                for (name, d) in &mc.variables.0 {
                    let (lo, hi, law) = support(name, d)?;
                    variables.push(Variable {
                        name: name.clone(),
                        unit: unit(name),
                        min: lo,
                        max: hi,
                        law,
                    });
                    laws.push(*d);
                }
                Ok((
                    "monte_carlo",
                    Generator::MonteCarlo(laws),
                    variables,
                    mc.samples,
                    Vec::new(),
                ))
            }
            Design::LatinHypercube(lhs) => {
                if lhs.variables.0.is_empty() {
                    return Err(no_vars("latin_hypercube.variables"));
                }
                let n = lhs.samples;
                if n == 0 || n > u32::MAX as u64 {
                    return Err(format!(
                        "design.latin_hypercube.samples: {n} not allowed (1 to {})",
                        u32::MAX
                    ));
                }
                let mut variables = Vec::new();
                let mut ranges = Vec::new();
                let mut perms = Vec::new();
                for (k, (name, r)) in lhs.variables.0.iter().enumerate() {
                    interval("latin_hypercube variable", name, r.min, r.max)?;
                    variables.push(Variable {
                        name: name.clone(),
                        unit: unit(name),
                        min: r.min,
                        max: r.max,
                        law: "Latin hypercube strata".into(),
                    });
                    ranges.push((r.min, r.max));
                    // Fisher–Yates with the sweep's seed, one stream per variable.
                    let mut rng = point_rng(file.seed, k as u64, 0x1A75);
                    let mut p: Vec<u32> = (0..n as u32).collect();
                    for i in (1..p.len()).rev() {
                        let j = rng.random_range(0..=i);
                        p.swap(i, j);
                    }
                    perms.push(p);
                }
                Ok((
                    "latin_hypercube",
                    Generator::Lhs { perms, n },
                    variables,
                    n,
                    ranges,
                ))
            }
            Design::Sobol(s) => {
                if s.variables.0.is_empty() {
                    return Err(no_vars("sobol.variables"));
                }
                let d = s.variables.0.len();
                if s.samples == 0 || s.samples >= (1u64 << 31) {
                    return Err(format!(
                        "design.sobol.samples: {} not allowed (1 to 2^31 − 1)",
                        s.samples
                    ));
                }
                let dims = if s.saltelli { 2 * d } else { d };
                let directions = sobol_directions(dims)?;
                let mut variables = Vec::new();
                let mut ranges = Vec::new();
                for (name, r) in &s.variables.0 {
                    interval("sobol variable", name, r.min, r.max)?;
                    variables.push(Variable {
                        name: name.clone(),
                        unit: unit(name),
                        min: r.min,
                        max: r.max,
                        law: if s.saltelli {
                            "Sobol (Saltelli)".into()
                        } else {
                            "Sobol".into()
                        },
                    });
                    ranges.push((r.min, r.max));
                }
                let points = if s.saltelli {
                    s.samples * (d as u64 + 2)
                } else {
                    s.samples
                };
                Ok((
                    "sobol",
                    Generator::Sobol {
                        directions,
                        saltelli: s.saltelli,
                    },
                    variables,
                    points,
                    ranges,
                ))
            }
        }
    }

    /// The refusal limit: `Err` with the size when the design has more than
    /// [`Plan::max_points`] points and `force` is not set.
    pub fn check_size(&self, force: bool) -> Result<(), String> {
        let max_points = self.max_points;
        if self.points > max_points && !force {
            return Err(format!(
                "the design has {} points, more than the limit of {} (limits.max_points); \
                 raise the limit or pass --force",
                self.points, max_points
            ));
        }
        Ok(())
    }

    /// The values of the varied parameters at point `i` (in [`Plan::variables`] order).
    pub fn point(&self, i: u64) -> Vec<f64> {
        debug_assert!(i < self.points);
        match &self.generator {
            Generator::Factorial(levels) => {
                let mut rest = i;
                let mut out = vec![0.0; levels.len()];
                for (k, l) in levels.iter().enumerate().rev() {
                    let n = l.len() as u64;
                    out[k] = l[(rest % n) as usize];
                    rest /= n;
                }
                out
            }
            Generator::MonteCarlo(laws) => {
                let mut rng = point_rng(self.seed, i, 0x3C);
                laws.iter().map(|d| draw(d, &mut rng)).collect()
            }
            Generator::Lhs { perms, n } => {
                let mut rng = point_rng(self.seed, i, 0x1A76);
                perms
                    .iter()
                    .zip(&self.ranges)
                    .map(|(p, &(lo, hi))| {
                        let u: f64 = rng.random();
                        let s = (p[i as usize] as f64 + u) / *n as f64;
                        lo + (hi - lo) * s
                    })
                    .collect()
            }
            Generator::Sobol {
                directions,
                saltelli,
            } => {
                let d = self.ranges.len();
                let (j, kind) = if *saltelli {
                    (i / (d as u64 + 2), (i % (d as u64 + 2)) as usize)
                } else {
                    (i, 0)
                };
                let u = sobol_point(directions, j + 1);
                let scale = |k: usize, x: f64| {
                    let (lo, hi) = self.ranges[k];
                    lo + (hi - lo) * x
                };
                (0..d)
                    .map(|k| {
                        let from_b = match kind {
                            0 => false,
                            1 => true,
                            m => m - 2 == k,
                        };
                        scale(k, if from_b && *saltelli { u[d + k] } else { u[k] })
                    })
                    .collect()
            }
        }
    }

    /// The parameter set of point `i`.
    pub fn params_at(&self, i: u64) -> Params {
        let mut p = self.base;
        for (v, x) in self.variables.iter().zip(self.point(i)) {
            p.set(&v.name, x).expect("variable names checked");
        }
        p
    }

    /// Number of part files.
    pub fn parts(&self) -> u64 {
        self.points.div_ceil(self.part_points)
    }

    /// Point range `[start, end)` of part `k`.
    pub fn part_range(&self, k: u64) -> (u64, u64) {
        let start = k * self.part_points;
        (start, (start + self.part_points).min(self.points))
    }

    /// Parts `[first, end)` of shard `i` of `n` (contiguous, as even as possible).
    pub fn shard_parts(&self, i: u64, n: u64) -> (u64, u64) {
        let parts = self.parts();
        (i * parts / n, (i + 1) * parts / n)
    }

    /// File name of part `k`: `part-00000-of-00012.parquet`.
    pub fn part_name(&self, k: u64) -> String {
        let width = 5.max(self.parts().to_string().len());
        format!(
            "part-{k:0width$}-of-{:0width$}.parquet",
            self.parts(),
            width = width
        )
    }

    /// Whether the points are measured on the periodic steady state (else the fixed mode).
    pub fn periodic(&self) -> bool {
        self.base.periodic_steady_state != 0.0
    }

    /// The period of the base parameter set (periodic mode; `None` in the fixed mode). Points
    /// that vary `speed_rpm` or `fluct_order` have periods of their own.
    pub fn base_period(&self) -> Option<Period> {
        if self.periodic() {
            Period::of(&self.base).ok()
        } else {
            None
        }
    }

    /// RK4 steps per point: exact in the fixed mode, (settle + window)/dt; in the periodic
    /// mode an estimate at the base speed, ([`EXPECTED_SETTLE_PERIODS`] (at most
    /// `max_settle_periods`) + `window_periods`) periods of ceil(T_p/dt) steps.
    pub fn steps_per_point(&self) -> u64 {
        match self.base_period() {
            Some(period) => {
                let settle = EXPECTED_SETTLE_PERIODS.min(self.base.max_settle_periods as u64);
                (settle + self.base.window_periods as u64) * period.steps
            }
            None if self.periodic() => 0,
            None => self.base.settle_steps() + self.base.window_steps(),
        }
    }

    /// Checks the model's validation (ranges, geometry, RK4 stability) at every corner of the
    /// variables' ranges (at each variable's extremes with the others at their base value
    /// when there are more than 10 variables). Monte Carlo variables of unbounded laws are
    /// checked at the extremes of the points actually drawn.
    fn check_extremes(&mut self) -> Result<(), String> {
        if matches!(self.generator, Generator::MonteCarlo(_)) {
            // Scan the points drawn (cheap next to simulating them) for each variable's
            // extremes, so the corner check covers what the run will meet.
            let d = self.variables.len();
            let mut lo = vec![f64::INFINITY; d];
            let mut hi = vec![f64::NEG_INFINITY; d];
            for i in 0..self.points {
                for (k, x) in self.point(i).into_iter().enumerate() {
                    lo[k] = lo[k].min(x);
                    hi[k] = hi[k].max(x);
                }
            }
            for (k, v) in self.variables.iter_mut().enumerate() {
                if !v.min.is_finite() || !v.max.is_finite() {
                    v.min = lo[k];
                    v.max = hi[k];
                }
                for x in [lo[k], hi[k]] {
                    params::lookup(&v.name)
                        .expect("known")
                        .check(x)
                        .map_err(|e| format!("design variable `{}` draws {x}: {e}", v.name))?;
                }
            }
        }
        let d = self.variables.len();
        let corners: Vec<Vec<f64>> = if d <= 10 {
            (0..1u32 << d)
                .map(|mask| {
                    (0..d)
                        .map(|k| {
                            if mask >> k & 1 == 1 {
                                self.variables[k].max
                            } else {
                                self.variables[k].min
                            }
                        })
                        .collect()
                })
                .collect()
        } else {
            let basev: Vec<f64> = self
                .variables
                .iter()
                .map(|v| self.base.get(&v.name).expect("known"))
                .collect();
            let mut c = Vec::new();
            for k in 0..d {
                for x in [self.variables[k].min, self.variables[k].max] {
                    let mut p = basev.clone();
                    p[k] = x;
                    c.push(p);
                }
            }
            c
        };
        for corner in corners {
            let mut p = self.base;
            for (v, x) in self.variables.iter().zip(&corner) {
                p.set(&v.name, *x).expect("known");
            }
            if let Err(e) = p.validate() {
                let at: Vec<String> = self
                    .variables
                    .iter()
                    .zip(&corner)
                    .map(|(v, x)| format!("{} = {x}", v.name))
                    .collect();
                return Err(format!(
                    "the design reaches an invalid parameter set at {}: {e}",
                    at.join(", ")
                ));
            }
        }
        Ok(())
    }

    /// The resolved configuration as JSON.
    fn resolved_json(&self, file: &SweepFile, max_points: u64) -> Value {
        let mut base = serde_json::Map::new();
        for (n, v) in &file.base.values {
            base.insert(n.clone(), json!(v));
        }
        json!({
            "name": self.name,
            "seed": self.seed,
            "engine_version": env!("CARGO_PKG_VERSION"),
            "base": base,
            "simulation": {
                "dt_s": self.base.dt_s,
                "settle_s": self.base.settle_s,
                "window_s": self.base.window_s,
                "periodic_steady_state": self.periodic(),
                "steady_tol": self.base.steady_tol,
                "max_settle_periods": self.base.max_settle_periods as u64,
                "window_periods": self.base.window_periods as u64,
            },
            "design": serde_json::to_value(&file.design).unwrap_or(Value::Null),
            "design_kind": self.design_kind,
            "points": self.points,
            "variables": self.variables.iter().map(|v| json!({
                "name": v.name, "unit": v.unit, "min": v.min, "max": v.max, "law": v.law,
            })).collect::<Vec<_>>(),
            "output": {
                "dir": self.output_dir.display().to_string(),
                "part_points": self.part_points,
                "parts": self.parts(),
            },
            "limits": {"max_points": max_points},
        })
    }
}

/// In the periodic mode every point needs a common period: a design varying `fluct_order`
/// must list orders that have one (a full factorial's levels, each checked); a random design
/// over a range of orders would almost never draw one.
fn check_periods(
    base: &Params,
    variables: &[Variable],
    generator: &Generator,
) -> Result<(), String> {
    let Some(k) = variables.iter().position(|v| v.name == "fluct_order") else {
        return Ok(());
    };
    let Generator::Factorial(levels) = generator else {
        return Err(
            "design variable `fluct_order`: in the periodic mode every point needs a common period \
             (an order n_e with n_e·q whole for q = 1, 2, 3 or 4), which a random draw from a range \
             almost never has; list the orders as full_factorial `values`, or set \
             `simulation: {periodic_steady_state: false}` for the fixed mode"
                .to_string(),
        );
    };
    for &x in &levels[k] {
        let mut p = *base;
        p.fluct_order = x;
        Period::of(&p).map_err(|e| format!("design variable `fluct_order` reaches {x}: {e}"))?;
    }
    Ok(())
}

/// The level list of a full-factorial variable.
fn factorial_levels(name: &str, l: &Levels) -> Result<Vec<f64>, String> {
    match (l.values.as_ref(), l.min, l.max, l.levels) {
        (Some(v), None, None, None) => {
            if v.is_empty() {
                return Err(format!(
                    "full_factorial variable `{name}`: `values` is empty"
                ));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(format!(
                    "full_factorial variable `{name}`: value {x} is not finite"
                ));
            }
            Ok(v.clone())
        }
        (None, Some(lo), Some(hi), Some(n)) => {
            if n == 0 {
                return Err(format!(
                    "full_factorial variable `{name}`: levels must be at least 1"
                ));
            }
            if n == 1 {
                if lo != hi {
                    return Err(format!(
                        "full_factorial variable `{name}`: one level needs min = max"
                    ));
                }
                return Ok(vec![lo]);
            }
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "full_factorial variable `{name}`: min ({lo}) must be finite and below max ({hi})"
                ));
            }
            let last = (n - 1) as f64;
            Ok((0..n)
                .map(|k| {
                    if k == n - 1 {
                        hi
                    } else {
                        lo + (hi - lo) * (k as f64 / last)
                    }
                })
                .collect())
        }
        _ => Err(format!(
            "full_factorial variable `{name}`: give either {{min, max, levels}} or {{values: [...]}}"
        )),
    }
}

/// The support [lo, hi] of a Monte Carlo law (±inf when unbounded) and a description.
fn support(name: &str, d: &Distribution) -> Result<(f64, f64, String), String> {
    let bad = |m: String| Err(format!("monte_carlo variable `{name}`: {m}"));
    match *d {
        Distribution::Uniform(r) => {
            if !(r.min.is_finite() && r.max.is_finite() && r.min < r.max) {
                return bad(format!(
                    "uniform min ({}) must be finite and below max ({})",
                    r.min, r.max
                ));
            }
            Ok((r.min, r.max, format!("uniform [{}, {}]", r.min, r.max)))
        }
        Distribution::Normal(n) | Distribution::TruncatedNormal(n) => {
            if !(n.mean.is_finite() && n.sd.is_finite() && n.sd > 0.0) {
                return bad(format!(
                    "normal needs a finite mean and sd > 0 (got mean {}, sd {})",
                    n.mean, n.sd
                ));
            }
            if matches!(d, Distribution::TruncatedNormal(_)) && (n.min.is_none() || n.max.is_none())
            {
                return bad("truncated_normal needs both min and max".into());
            }
            let (lo, hi) = (
                n.min.unwrap_or(f64::NEG_INFINITY),
                n.max.unwrap_or(f64::INFINITY),
            );
            truncation_ok(name, lo, hi, n.mean - 5.0 * n.sd, n.mean + 5.0 * n.sd)?;
            Ok((
                lo,
                hi,
                format!("normal(mean {}, sd {}) on [{lo}, {hi}]", n.mean, n.sd),
            ))
        }
        Distribution::Lognormal(l) => {
            if !(l.mu.is_finite() && l.sigma.is_finite() && l.sigma > 0.0) {
                return bad(format!(
                    "lognormal needs a finite mu and sigma > 0 (got mu {}, sigma {})",
                    l.mu, l.sigma
                ));
            }
            let (lo, hi) = (
                l.min.unwrap_or(f64::MIN_POSITIVE),
                l.max.unwrap_or(f64::INFINITY),
            );
            truncation_ok(
                name,
                lo,
                hi,
                (l.mu - 5.0 * l.sigma).exp(),
                (l.mu + 5.0 * l.sigma).exp(),
            )?;
            Ok((
                lo,
                hi,
                format!("lognormal(mu {}, sigma {}) on [{lo}, {hi}]", l.mu, l.sigma),
            ))
        }
        Distribution::Triangular(t) => {
            let ordered = t.min.is_finite() && t.max.is_finite() && t.min < t.max;
            if !(ordered && (t.min..=t.max).contains(&t.mode)) {
                return bad(format!(
                    "triangular needs min < max and min ≤ mode ≤ max (got {}, {}, {})",
                    t.min, t.mode, t.max
                ));
            }
            Ok((
                t.min,
                t.max,
                format!("triangular [{}, {}] mode {}", t.min, t.max, t.mode),
            ))
        }
    }
}

/// A truncation [lo, hi] must be ordered and meet the bulk [b_lo, b_hi] of the law, or
/// rejection sampling would almost never accept.
fn truncation_ok(name: &str, lo: f64, hi: f64, b_lo: f64, b_hi: f64) -> Result<(), String> {
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return Err(format!(
            "monte_carlo variable `{name}`: truncation min ({lo}) must be below max ({hi})"
        ));
    }
    if hi < b_lo || lo > b_hi {
        return Err(format!(
            "monte_carlo variable `{name}`: truncation [{lo}, {hi}] lies outside the bulk of the law ([{b_lo:.4e}, {b_hi:.4e}], ±5 sd)"
        ));
    }
    Ok(())
}

/// One draw of a law (truncation by rejection).
fn draw(d: &Distribution, rng: &mut ChaCha8Rng) -> f64 {
    let truncated =
        |lo: f64, hi: f64, sample: &mut dyn FnMut(&mut ChaCha8Rng) -> f64, rng: &mut ChaCha8Rng| {
            for _ in 0..MAX_REJECTIONS {
                let x = sample(rng);
                if x >= lo && x <= hi {
                    return x;
                }
            }
            // Unreachable for a truncation that meets the bulk of the law; clamp as a last resort.
            sample(rng).clamp(lo, hi)
        };
    match *d {
        Distribution::Uniform(r) => r.min + (r.max - r.min) * rng.random::<f64>(),
        Distribution::Normal(n) | Distribution::TruncatedNormal(n) => {
            let law = Normal::new(n.mean, n.sd).expect("checked");
            let (lo, hi) = (
                n.min.unwrap_or(f64::NEG_INFINITY),
                n.max.unwrap_or(f64::INFINITY),
            );
            truncated(lo, hi, &mut |r| law.sample(r), rng)
        }
        Distribution::Lognormal(l) => {
            let law = LogNormal::new(l.mu, l.sigma).expect("checked");
            let (lo, hi) = (l.min.unwrap_or(0.0), l.max.unwrap_or(f64::INFINITY));
            truncated(lo, hi, &mut |r| law.sample(r), rng)
        }
        Distribution::Triangular(t) => Triangular::new(t.min, t.max, t.mode)
            .expect("checked")
            .sample(rng),
    }
}

/// Direction numbers v_k (k = 0…31, as 32-bit fractions) of the first `dims` Sobol
/// dimensions, from Joe & Kuo's new-joe-kuo-6 initialisation (the `sobol` crate's table).
fn sobol_directions(dims: usize) -> Result<Vec<[u32; 32]>, String> {
    use sobol::params::JoeKuoD6;
    use sobol::SobolParams;
    let params = JoeKuoD6::minimal();
    if dims > params.max_dims() {
        return Err(format!(
            "design.sobol: {dims} dimensions, more than the {} available",
            params.max_dims()
        ));
    }
    let mut out = Vec::with_capacity(dims);
    // Dimension 1: v_k = 2^(31−k) (the van der Corput sequence).
    out.push(std::array::from_fn(|k| 1u32 << (31 - k)));
    for d in 1..dims {
        // The table is indexed by one-based dimension.
        let p = params.get_dim(d + 1);
        let s = p.s();
        let mut v = [0u32; 32];
        for k in 0..32 {
            v[k] = if k < s {
                p.m(k) << (31 - k)
            } else {
                // v_k = v_{k−s} ⊕ (v_{k−s} >> s) ⊕ ⊕_{j=1}^{s−1} a_j·v_{k−j}
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for j in 1..s {
                    if p.coefficient(s - 1 - j) == 1 {
                        x ^= v[k - j];
                    }
                }
                x
            };
        }
        out.push(v);
    }
    Ok(out)
}

/// The Sobol point of index `j` (j ≥ 1; j = 0 is the origin), from the Gray code of j:
/// x = ⊕ over the set bits k of gray(j) of v_k.
fn sobol_point(directions: &[[u32; 32]], j: u64) -> Vec<f64> {
    let g = j ^ (j >> 1);
    directions
        .iter()
        .map(|v| {
            let mut x = 0u32;
            for (k, vk) in v.iter().enumerate() {
                if (g >> k) & 1 == 1 {
                    x ^= vk;
                }
            }
            x as f64 / 4_294_967_296.0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, PlanError> {
        let f = SweepFile::parse(text, "t.yaml").unwrap();
        Plan::resolve(&f, "t.yaml", None)
    }

    const HEAD: &str =
        "name: t\nseed: 7\nsimulation: {dt_s: 1.0e-5, settle_s: 0.01, window_s: 0.01}\n";

    #[test]
    fn factorial_points_are_mixed_radix_last_fastest() {
        let p = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    flywheel_inertia_kgm2: {{min: 0.1, max: 0.3, levels: 3}}\n    backlash_mm: {{values: [0.1, 0.2]}}\n"
        ))
        .unwrap();
        assert_eq!(p.points, 6);
        let pts: Vec<Vec<f64>> = (0..6).map(|i| p.point(i)).collect();
        assert_eq!(pts[0], vec![0.1, 0.1]);
        assert_eq!(pts[1], vec![0.1, 0.2]);
        assert_eq!(pts[2], vec![0.2, 0.1]);
        assert_eq!(pts[5], vec![0.3, 0.2]);
        // Every combination exactly once.
        let mut seen = pts.clone();
        seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
        seen.dedup();
        assert_eq!(seen.len(), 6);
    }

    #[test]
    fn monte_carlo_is_reproducible_bounded_and_seed_dependent() {
        let text = format!(
            "{HEAD}design:\n  monte_carlo:\n    samples: 2000\n    variables:\n      flywheel_inertia_kgm2: {{uniform: {{min: 0.1, max: 0.3}}}}\n      mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.02, min: 0.03, max: 0.17}}}}\n      torque_nm: {{triangular: {{min: 20, mode: 50, max: 60}}}}\n      support_mass_kg: {{lognormal: {{mu: 0.0, sigma: 0.1}}}}\n"
        );
        let a = plan(&text).unwrap();
        let b = plan(&text).unwrap();
        let c = plan(&text.replace("seed: 7", "seed: 8")).unwrap();
        let mut mean = [0.0; 4];
        for i in 0..a.points {
            let x = a.point(i);
            assert_eq!(x, b.point(i));
            assert_ne!(x, c.point(i));
            assert!((0.1..=0.3).contains(&x[0]));
            assert!((0.03..=0.17).contains(&x[1]));
            assert!((20.0..=60.0).contains(&x[2]));
            assert!(x[3] > 0.0);
            for k in 0..4 {
                mean[k] += x[k] / a.points as f64;
            }
        }
        // Means against the laws' (standard errors ≈ 1.3e-3, 4.5e-4, 0.19, 2.2e-3).
        assert!((mean[0] - 0.2).abs() < 0.006, "{mean:?}");
        assert!((mean[1] - 0.1).abs() < 0.002, "{mean:?}");
        assert!((mean[2] - 130.0 / 3.0).abs() < 0.8, "{mean:?}");
        assert!((mean[3] - (0.005f64).exp()).abs() < 0.01, "{mean:?}");
    }

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let p = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 50\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        for (k, (lo, hi)) in [(0.1, 0.3), (0.1, 0.2)].into_iter().enumerate() {
            let mut strata: Vec<usize> = (0..50)
                .map(|i| (((p.point(i)[k] - lo) / (hi - lo)) * 50.0).floor() as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
    }

    #[test]
    fn sobol_matches_the_known_first_points() {
        // The first points of the 2-D Sobol sequence (origin skipped): (0.5, 0.5),
        // (0.75, 0.25), (0.25, 0.75), (0.375, 0.375), (0.875, 0.875).
        let dirs = sobol_directions(2).unwrap();
        let want = [
            [0.5, 0.5],
            [0.75, 0.25],
            [0.25, 0.75],
            [0.375, 0.375],
            [0.875, 0.875],
        ];
        for (j, w) in want.iter().enumerate() {
            assert_eq!(
                sobol_point(&dirs, j as u64 + 1),
                w.to_vec(),
                "point {}",
                j + 1
            );
        }
        // Every 2^m points of one dimension fill the 2^m dyadic intervals once.
        let dirs = sobol_directions(6).unwrap();
        for d in 0..6 {
            let mut cells: Vec<usize> = (0..64u64)
                .map(|j| (sobol_point(&dirs, j)[d] * 64.0) as usize)
                .collect();
            cells.sort();
            assert_eq!(cells, (0..64).collect::<Vec<_>>(), "dimension {d}");
        }
    }

    #[test]
    fn sobol_random_access_equals_the_gray_code_iteration() {
        // The `sobol` crate's iterator (Antonov–Saleev recursion) against our direct form.
        use sobol::params::JoeKuoD6;
        let params = JoeKuoD6::minimal();
        let dims = 12;
        let dirs = sobol_directions(dims).unwrap();
        for (j, x) in sobol::Sobol::<f64>::new(dims, &params)
            .take(5000)
            .enumerate()
        {
            let ours = sobol_point(&dirs, j as u64);
            for d in 0..dims {
                assert!(
                    (ours[d] - x[d]).abs() < 1e-9,
                    "point {j} dim {d}: {} vs {}",
                    ours[d],
                    x[d]
                );
            }
        }
    }

    #[test]
    fn saltelli_arrangement() {
        let p = plan(&format!(
            "{HEAD}design:\n  sobol:\n    samples: 8\n    saltelli: true\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        assert_eq!(p.points, 8 * 4);
        for j in 0..8 {
            let a = p.point(4 * j);
            let b = p.point(4 * j + 1);
            let ab0 = p.point(4 * j + 2);
            let ab1 = p.point(4 * j + 3);
            assert_eq!(ab0, vec![b[0], a[1]]);
            assert_eq!(ab1, vec![a[0], b[1]]);
        }
    }

    #[test]
    fn errors_name_the_field() {
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: -0.1, max: 0.2, levels: 3}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("backlash_mm") && e.contains("-0.1"), "{e}");
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, levels: 3}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("backlash_mm") && e.contains("min, max, levels"),
            "{e}"
        );
        // An unstable corner: a mesh far stiffer than the default at the default dt.
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    mesh_stiffness_n_per_m: {{values: [2.0e8, 1.0e12]}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("mesh_stiffness_n_per_m = 1000000000000"), "{e}");
        let e = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    dt_s: {{values: [1.0e-5, 2.0e-5]}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("simulation"), "{e}");
    }

    #[test]
    fn size_limit_and_parts() {
        let p = plan(&format!(
            "{HEAD}output: {{part_points: 4}}\ndesign:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 10}}\n"
        ))
        .unwrap();
        assert_eq!(p.parts(), 3);
        assert_eq!(p.part_range(2), (8, 10));
        assert_eq!(p.part_name(1), "part-00001-of-00003.parquet");
        let mut p = p;
        p.max_points = 5;
        assert!(p.check_size(false).unwrap_err().contains("10 points"));
        assert!(p.check_size(true).is_ok());
        // Shards partition the parts.
        let mut all = Vec::new();
        for i in 0..2 {
            let (a, b) = p.shard_parts(i, 2);
            all.extend(a..b);
        }
        assert_eq!(all, vec![0, 1, 2]);
    }
}
