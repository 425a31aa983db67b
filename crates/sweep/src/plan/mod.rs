//! The resolved sweep plan (stage two of reading a sweep file): names known, values valid for
//! the model, dt stable at every variable's extremes, sizes computed — all before any
//! simulation. A plan generates any point from its index alone, so points are never
//! materialised as a whole grid and any slice of them (a chunk, a part, a shard) is the same
//! whoever computes it.
//!
//! This file holds [`Plan`], its resolution from the sweep file and what the designs share
//! (the per-point random streams, the checks at the design's extremes). Each design has its
//! own file, with its validation (`resolve`) and its point generation (`point`):
//!
//! - `factorial.rs`: full factorial, mixed radix over the level lists;
//! - `monte_carlo.rs`: Monte Carlo, one random stream per point;
//! - `latin_hypercube.rs`: Latin hypercube, shuffled strata jittered per point;
//! - `sobol.rs`: the Sobol sequence (and Saltelli's arrangement), direct from the index.

use std::path::{Path, PathBuf};

use drivesweep_model::params::{self, Kind};
use drivesweep_model::{Params, Period};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

use crate::study::sweep_file::{Design, Distribution, SweepFile, SIMULATION_KEYS};

mod factorial;
mod latin_hypercube;
mod monte_carlo;
mod sobol;

/// Points per part file unless the file says otherwise.
pub const DEFAULT_PART_POINTS: u64 = 100_000;

/// Periods a point is expected to take in the periodic mode, settling included, with a
/// one-period window: the quasi-Newton search of the model settles a typical point in about
/// seven (the real number depends on the damping; the dataset's `settle_periods` column
/// has it). Used only for estimates (`sweep plan`).
pub const EXPECTED_SETTLE_PERIODS: u64 = 7;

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

/// What a design resolves to: its kind, generator, variables, number of points and the
/// ranges (lo, hi) of the Sobol / Latin-hypercube variables (empty for the others).
type Resolved = (&'static str, Generator, Vec<Variable>, u64, Vec<(f64, f64)>);

/// The unit of parameter `n` (empty when unknown).
fn unit(n: &str) -> &'static str {
    params::spec(n).map(|s| s.unit).unwrap_or("")
}

/// A design variable's range must be finite and ordered.
fn interval(what: &str, name: &str, lo: f64, hi: f64) -> Result<(), String> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(format!(
            "{what} `{name}`: min ({lo}) must be finite and below max ({hi})"
        ));
    }
    Ok(())
}

/// The error of a design without variables.
fn no_vars(what: &str) -> String {
    format!("design.{what}: at least one variable is required")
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
    fn design(file: &SweepFile) -> Result<Resolved, String> {
        match &file.design {
            Design::FullFactorial(vars) => factorial::resolve(vars),
            Design::MonteCarlo(mc) => monte_carlo::resolve(mc),
            Design::LatinHypercube(lhs) => latin_hypercube::resolve(lhs, file.seed),
            Design::Sobol(s) => sobol::resolve(s),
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
            Generator::Factorial(levels) => factorial::point(levels, i),
            Generator::MonteCarlo(laws) => monte_carlo::point(laws, self.seed, i),
            Generator::Lhs { perms, n } => {
                latin_hypercube::point(perms, *n, &self.ranges, self.seed, i)
            }
            Generator::Sobol {
                directions,
                saltelli,
            } => sobol::point(directions, *saltelli, &self.ranges, i),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Resolves a sweep file given as text (shared with the designs' tests).
    pub(super) fn plan(text: &str) -> Result<Plan, PlanError> {
        let f = SweepFile::parse(text, "t.yaml").unwrap();
        Plan::resolve(&f, "t.yaml", None)
    }

    /// The head of the test sweep files (shared with the designs' tests).
    pub(super) const HEAD: &str =
        "name: t\nseed: 7\nsimulation: {dt_s: 1.0e-5, settle_s: 0.01, window_s: 0.01}\n";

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
