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
//! - `latin_hypercube.rs`: Latin hypercube, strata keyed-shuffled and jittered per point;
//! - `sobol.rs`: the Sobol sequence (and Saltelli's arrangement), direct from the index;
//! - `cost.rs`: the RK4 steps of the design's slowest point against [`MAX_POINT_STEPS`].
//!
//! Nothing a plan does before it runs grows with the number of points: the checks that
//! would scan the points look at [`CHECKED_POINTS`] of them in [`Plan::resolve`], and the
//! scan of all of them is left to [`Plan::check_size`], which `sweep run` calls before it
//! simulates.

use std::path::{Path, PathBuf};

use drivesweep_model::error::shown;
use drivesweep_model::params::{self, Kind, ParamSpec, SIMULATION_NAMES};
use drivesweep_model::{Case, Order, OrderList, Params, Period, Simulation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};

use crate::study::case::{base_case, overrides_json, BaseError};
use crate::study::names::{at, locate_in, locate_key};
use crate::study::output::check_output_dir;
use crate::study::simulation::simulation_json;
pub use crate::study::simulation::Continuation;
use crate::study::sweep_file::{Design, Distribution, SweepFile};

mod cost;
mod factorial;
mod latin_hypercube;
mod monte_carlo;
#[cfg(test)]
mod quick;
mod sobol;

/// Points per part file unless the file says otherwise.
pub const DEFAULT_PART_POINTS: u64 = 100_000;

/// The largest design, refused above even with `--force` (10¹²): every point is a row of the
/// dataset (at least 100 bytes, so 100 TB), and point counts this large are typing mistakes.
pub const ABSOLUTE_MAX_POINTS: u64 = 1_000_000_000_000;

/// The points of a Monte Carlo design (and the levels of a full factorial's `fluct_order`)
/// that [`Plan::resolve`] checks against the model: all of them up to this many, else this
/// many spread evenly over the design (its first and last included); the rest are checked
/// by [`Plan::check_size`] before a run. Plans stay quick whatever their size.
pub const CHECKED_POINTS: u64 = 100_000;

/// The most RK4 steps one point may take (2⁵³, so step counts stay exact in `u64` sums and in
/// `f64`).
pub const MAX_STEPS_PER_POINT: u64 = 1 << 53;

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

pub use crate::study::variable::Variable;
pub use cost::{PointCost, MAX_POINT_STEPS};

/// How points are generated from their index.
#[derive(Debug, Clone)]
enum Generator {
    /// Mixed radix over each variable's level list; the last variable varies fastest.
    Factorial(Vec<factorial::LevelList>),
    /// Per-point ChaCha8 stream seeded from (seed, point index).
    MonteCarlo(Vec<Distribution>),
    /// Per-variable keyed permutations of the `n` strata and per-point jitter, each from
    /// (seed, index).
    Lhs { n: u64 },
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
    /// The base parameter set (the model's defaults, then `base`).
    pub base: Params,
    /// The simulation setting every point shares (the model's defaults, then a setting given
    /// in `base`, then `simulation`).
    pub simulation: Simulation,
    /// Varied parameters, in file order.
    pub variables: Vec<Variable>,
    /// The shaft orders every point measures (the file's `orders`, else the default list).
    pub orders: OrderList,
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
    /// The checks whose cost grows with the number of points (the scan of a Monte Carlo
    /// design's draws, a factorial's `fluct_order` levels) are left, in full, to
    /// [`Plan::check_size`]: the design has more than `max_points` points, or more than
    /// [`CHECKED_POINTS`] to scan ([`Plan::resolve`] checked a spread of them).
    deferred: bool,
    /// The expected cost of the slowest point (periodic mode), checked against
    /// [`MAX_POINT_STEPS`] unless forced; from the ranges [`Plan::resolve`] checked.
    pub slowest: Option<PointCost>,
    /// A continuation sweep's speed paths (`simulation.continuation`), `None` otherwise.
    pub continuation: Option<Paths>,
}

/// The speed paths of a continuation sweep (docs/model.md §7e): `speed_rpm` is the last
/// variable of a full factorial, so path k is the points `[k·len, (k+1)·len)` in rising speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Paths {
    /// How each path is followed.
    pub mode: Continuation,
    /// Speeds per path (the levels of `speed_rpm`).
    pub len: u64,
}

/// Checks a `continuation` sweep: the periodic mode, a full factorial whose last variable is
/// `speed_rpm` with at least two rising levels. Returns the mode and the path length.
fn check_continuation(
    mode: Continuation,
    generator: &Generator,
    variables: &[Variable],
    simulation: &Simulation,
    text: &str,
) -> Result<(Continuation, u64), String> {
    let at_key = |m: String| at(m, locate_in(text, "simulation", "continuation"));
    if !simulation.periodic() {
        return Err(at_key(format!(
            "simulation.continuation: {}: continuation follows periodic orbits; it needs the \
             periodic mode (periodic_steady_state: true)",
            mode.as_str()
        )));
    }
    let Generator::Factorial(levels) = generator else {
        return Err(at_key(format!(
            "simulation.continuation: {}: continuation follows speed paths of a full_factorial \
             design (allowed: full_factorial with speed_rpm as its last variable)",
            mode.as_str()
        )));
    };
    let last = variables.len().checked_sub(1);
    if last.map(|k| variables[k].name()) != Some("speed_rpm") {
        return Err(at_key(format!(
            "simulation.continuation: {}: speed_rpm must be the last variable of the \
             full_factorial (it varies fastest, so each combination of the other variables is \
             one path of consecutive points); {}",
            mode.as_str(),
            if variables.iter().any(|v| v.name() == "speed_rpm") {
                "move it to the end of the design"
            } else {
                "the design does not vary speed_rpm"
            }
        )));
    }
    let speeds = &levels[levels.len() - 1];
    let len = speeds.len();
    let rising = speeds.rising();
    if len < 2 || !rising {
        return Err(at_key(format!(
            "simulation.continuation: {}: speed_rpm needs at least 2 levels in rising order \
             (it has {len}{})",
            mode.as_str(),
            if rising { "" } else { ", not rising" }
        )));
    }
    Ok((mode, len))
}

/// The indices `0..n` when `n ≤ k`, else `k` of them spread evenly over `0..n`, the first and
/// the last included (`k ≥ 2`).
fn spread(n: u64, k: u64) -> impl Iterator<Item = u64> {
    let (count, last) = if n <= k { (n, 0) } else { (k, n - 1) };
    (0..count).map(move |j| {
        if n <= k {
            j
        } else {
            (u128::from(j) * u128::from(last) / u128::from(count - 1)) as u64
        }
    })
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

/// The parameter called `n` (a design's names are checked when the file is read).
fn spec_of(n: &str) -> Result<&'static ParamSpec, String> {
    params::lookup(n).map_err(|e| e.to_string())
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
        // `continuation` is the sweep's own (how its points are chained), not a setting of
        // the model's
        let mut block = file.simulation.clone();
        let continuation = block.continuation.take();
        let case = base_case(&file.base.values, &block, |_| Ok(())).map_err(|e| {
            err(match e {
                BaseError::Refused(m) => m,
                BaseError::Base(e) => format!("base: {e}"),
                BaseError::Simulation(spec, e) => format!("simulation.{}: {e}", spec.name),
            })
        })?;
        case.validate()
            .map_err(|e| err(format!("the base parameter set: {e}")))?;
        let Case {
            params: base,
            simulation,
        } = case;
        // settle_s and window_s given but not used: say so (`sweep plan`, `sweep run`)
        let unused_keys: Vec<&'static str> = if simulation.periodic() {
            ["settle_s", "window_s"]
                .into_iter()
                .filter(|k| {
                    file.simulation.gives(k) || file.base.values.iter().any(|(n, _)| n == k)
                })
                .collect()
        } else {
            Vec::new()
        };

        let (design_kind, generator, variables, points, ranges) =
            Self::design(file).map_err(err)?;
        if points > ABSOLUTE_MAX_POINTS {
            return Err(err(format!(
                "design.{design_kind}: {points} points, more than the {ABSOLUTE_MAX_POINTS} a sweep \
                 may have even with --force (allowed: 1 to {ABSOLUTE_MAX_POINTS} points)"
            )));
        }
        check_variables(file, &variables, design_kind).map_err(err)?;
        let max_points = file
            .limits
            .max_points
            .unwrap_or(crate::study::sweep_file::DEFAULT_MAX_POINTS);
        let part_points = file.output.part_points.unwrap_or(DEFAULT_PART_POINTS);
        if part_points == 0 {
            return Err(err(at(
                "output.part_points: must be at least 1 (allowed: 1 or more)".into(),
                locate_in(&file.text, "output", "part_points"),
            )));
        }
        let paths = match continuation {
            Some(c) => Some(
                check_continuation(c, &generator, &variables, &simulation, &file.text)
                    .map_err(err)?,
            ),
            None => None,
        };
        // a part holds whole speed paths
        let part_points = paths.map_or(part_points, |(_, len)| part_points.div_ceil(len) * len);
        let output_dir = output_dir(file, out).map_err(err)?;
        check_steps(&base, &simulation, &file.text).map_err(err)?;
        if base.runup_rate_rpm_per_s > 0.0
            || variables.iter().any(|v| v.name().starts_with("runup_"))
        {
            return Err(err(
                "runup_rate_rpm_per_s: a run-up is one transient of `sweep simulate` (a case file \
                 with periodic_steady_state: false); a sweep measures each speed on its periodic \
                 steady state instead (vary speed_rpm)"
                    .into(),
            ));
        }
        if file.base.orders.is_some() {
            return Err(err(at(
                "base.orders: `orders` belongs at the top level of a sweep file (allowed in \
                 `base`: parameter names, see `sweep params`)"
                    .into(),
                locate_in(&file.text, "base", "orders"),
            )));
        }
        let orders = sweep_orders(file.orders.map(|o| o.0), &base, &variables).map_err(err)?;
        let mut plan = Plan {
            name: file.name.clone(),
            seed: file.seed,
            base,
            simulation,
            variables,
            orders,
            design_kind,
            points,
            part_points,
            max_points,
            output_dir,
            resolved: Value::Null,
            unused_keys,
            generator,
            ranges,
            deferred: points > max_points,
            slowest: None,
            continuation: paths.map(|(c, len)| Paths { mode: c, len }),
        };
        let ranges = if plan.deferred {
            // Only what does not grow with the points: the corners at the finite ends.
            let ranges = plan.finite_ranges();
            plan.check_extremes(&ranges).map_err(err)?;
            ranges
        } else {
            // the draws or levels checked here, a spread of them when there are too many
            let ranges = plan.check_proportional(false).map_err(err)?;
            for (v, (lo, hi)) in plan.variables.iter_mut().zip(ranges.iter().copied()) {
                v.min = lo;
                v.max = hi;
            }
            plan.check_extremes(&ranges).map_err(err)?;
            plan.deferred = plan.to_scan() > CHECKED_POINTS;
            ranges
        };
        plan.slowest = cost::slowest(&plan, &ranges);
        plan.resolved = plan.resolved_json(file, max_points);
        Ok(plan)
    }

    /// The design's generator, variables, size and ranges.
    fn design(file: &SweepFile) -> Result<Resolved, String> {
        match &file.design {
            Design::FullFactorial(vars) => factorial::resolve(vars),
            Design::MonteCarlo(mc) => monte_carlo::resolve(mc),
            Design::LatinHypercube(lhs) => latin_hypercube::resolve(lhs),
            Design::Sobol(s) => sobol::resolve(s),
        }
    }

    /// The refusal limits, from the plan's sizes alone (no point is looked at, so `sweep
    /// plan` is quick whatever the design): `Err` when `force` is not set and the design has
    /// more than [`Plan::max_points`] points, or its slowest point is expected to take more
    /// than [`MAX_POINT_STEPS`] RK4 steps ([`PointCost::check`]).
    pub fn check_limits(&self, force: bool) -> Result<(), String> {
        self.check_count(force)?;
        self.slowest.map_or(Ok(()), |c| c.check(force))
    }

    /// The point-count limit alone: `Err` with the size when the design has more than
    /// [`Plan::max_points`] points and `force` is not set.
    pub fn check_count(&self, force: bool) -> Result<(), String> {
        let max_points = self.max_points;
        if self.points > max_points && !force {
            return Err(format!(
                "the design has {} points, more than the limit of {} (limits.max_points); \
                 raise the limit or pass --force (at most {ABSOLUTE_MAX_POINTS} even forced)",
                self.points, max_points
            ));
        }
        Ok(())
    }

    /// What a run checks before its first point: [`Plan::check_limits`], then the checks
    /// whose cost grows with the design's size (scanning all of a Monte Carlo design's draws,
    /// a factorial's `fluct_order` levels), which [`Plan::resolve`] left for here (it checked
    /// [`CHECKED_POINTS`] of them) so that resolving or refusing a design never costs more
    /// than its sizes; the slowest point's cost is checked again on the ranges scanned. Costs
    /// 0.1–0.4 µs a point when it scans (10 s for 10⁸ Monte Carlo points on the development
    /// machine, 43 s on the one of the issue).
    pub fn check_size(&self, force: bool) -> Result<(), String> {
        self.check_limits(force)?;
        if self.deferred {
            let ranges = self.check_proportional(true)?;
            self.check_extremes(&ranges)?;
            if let Some(c) = cost::slowest(self, &ranges) {
                c.check(force)?;
            }
        }
        Ok(())
    }

    /// The points or levels [`Plan::check_proportional`] looks at in full: a Monte Carlo
    /// design's points, a periodic factorial's `fluct_order` levels, else none.
    fn to_scan(&self) -> u64 {
        match &self.generator {
            Generator::MonteCarlo(_) => self.points,
            Generator::Factorial(levels) if self.periodic() => self
                .variables
                .iter()
                .position(|v| v.name() == "fluct_order")
                .map_or(0, |k| levels[k].len()),
            _ => 0,
        }
    }

    /// The values of the varied parameters at point `i` (in [`Plan::variables`] order).
    pub fn point(&self, i: u64) -> Vec<f64> {
        debug_assert!(i < self.points);
        #[cfg(test)]
        quick::POINTS_MADE.with(|n| n.set(n.get() + 1));
        match &self.generator {
            Generator::Factorial(levels) => factorial::point(levels, i),
            Generator::MonteCarlo(laws) => monte_carlo::point(laws, self.seed, i),
            Generator::Lhs { n } => latin_hypercube::point(*n, &self.ranges, self.seed, i),
            Generator::Sobol {
                directions,
                saltelli,
            } => sobol::point(directions, *saltelli, &self.ranges, i),
        }
    }

    /// The parameter set of point `i`.
    pub fn params_at(&self, i: u64) -> Params {
        self.params_of(&self.point(i))
    }

    /// The parameter set whose variables take `values` (a [`Plan::point`]), through each
    /// variable's parameter resolved once by [`Plan::resolve`]. A value the parameter does not
    /// allow (which a checked plan does not produce) is set as it is, so that the model's
    /// validation of the set refuses it (status `invalid`) instead of a panic here.
    pub fn params_of(&self, values: &[f64]) -> Params {
        let mut case = Case {
            params: self.base,
            simulation: self.simulation,
        };
        for (v, x) in self.variables.iter().zip(values) {
            v.spec.set_unchecked(&mut case, *x);
        }
        case.params
    }

    /// Number of part files.
    pub fn parts(&self) -> u64 {
        self.points.div_ceil(self.part_points)
    }

    /// Point range `[start, end)` of part `k` (empty beyond the last part).
    pub fn part_range(&self, k: u64) -> (u64, u64) {
        let start = k.saturating_mul(self.part_points).min(self.points);
        (
            start,
            start.saturating_add(self.part_points).min(self.points),
        )
    }

    /// Parts `[first, end)` of shard `i` of `n` (contiguous, as even as possible).
    pub fn shard_parts(&self, i: u64, n: u64) -> (u64, u64) {
        let parts = u128::from(self.parts());
        let (i, n) = (u128::from(i), u128::from(n.max(1)));
        let at = |k: u128| u64::try_from(k * parts / n).unwrap_or(u64::MAX);
        (at(i), at(i + 1))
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
        self.simulation.periodic()
    }

    /// The period of the base parameter set (periodic mode; `None` in the fixed mode). Points
    /// that vary `speed_rpm` or `fluct_order` have periods of their own.
    pub fn base_period(&self) -> Option<Period> {
        if self.periodic() {
            Period::of(&self.base, self.simulation.dt_s).ok()
        } else {
            None
        }
    }

    /// RK4 steps per point: exact in the fixed mode, (settle + window)/dt; in the periodic
    /// mode an estimate at the base speed, ([`EXPECTED_SETTLE_PERIODS`] (at most
    /// `max_settle_periods`) + `window_periods`) periods of ceil(T_p/dt) steps.
    /// [`Plan::resolve`] refuses a setting whose count does not fit [`MAX_STEPS_PER_POINT`],
    /// so this never overflows.
    pub fn steps_per_point(&self) -> u64 {
        match self.base_period() {
            Some(period) => {
                let settle = EXPECTED_SETTLE_PERIODS.min(self.simulation.max_settle_periods as u64);
                settle
                    .saturating_add(self.simulation.window_periods as u64)
                    .saturating_mul(period.steps)
            }
            None if self.periodic() => 0,
            None => fixed_steps(&self.simulation).map_or(u64::MAX, |(s, w)| s + w),
        }
    }

    /// The ranges of the variables with each infinite end (an unbounded Monte Carlo law
    /// before its draws are scanned) replaced by the base value.
    fn finite_ranges(&self) -> Vec<(f64, f64)> {
        self.variables
            .iter()
            .map(|v| {
                let base = self.base.get(v.name()).unwrap_or(f64::NAN);
                let pick = |x: f64| if x.is_finite() { x } else { base };
                (pick(v.min), pick(v.max))
            })
            .collect()
    }

    /// The checks whose cost grows with the size of the design: every `fluct_order` level of a
    /// factorial in the periodic mode, and the scan of a Monte Carlo design's draws (each
    /// variable's drawn extremes checked against the parameter); all of them when `all`, else
    /// at most [`CHECKED_POINTS`] spread over the design. Returns the variables' ranges, the
    /// drawn extremes standing for the infinite ends of unbounded laws.
    fn check_proportional(&self, all: bool) -> Result<Vec<(f64, f64)>, String> {
        let most = if all { u64::MAX } else { CHECKED_POINTS };
        if self.periodic() {
            check_periods(
                &self.base,
                self.simulation.dt_s,
                &self.variables,
                &self.generator,
                most,
            )?;
        }
        let mut ranges: Vec<(f64, f64)> = self.variables.iter().map(|v| (v.min, v.max)).collect();
        if matches!(self.generator, Generator::MonteCarlo(_)) {
            // Scan the points drawn (cheap next to simulating them) for each variable's
            // extremes, so the corner check covers what the run will meet.
            let d = self.variables.len();
            let mut lo = vec![f64::INFINITY; d];
            let mut hi = vec![f64::NEG_INFINITY; d];
            for i in spread(self.points, most) {
                for (k, x) in self.point(i).into_iter().enumerate() {
                    lo[k] = lo[k].min(x);
                    hi[k] = hi[k].max(x);
                }
            }
            for (k, v) in self.variables.iter().enumerate() {
                if !v.min.is_finite() || !v.max.is_finite() {
                    ranges[k] = (lo[k], hi[k]);
                }
                for x in [lo[k], hi[k]] {
                    params::lookup(v.name())
                        .and_then(|spec| spec.check(x))
                        .map_err(|e| {
                            format!("design variable `{}` draws {}: {e}", v.name(), shown(x))
                        })?;
                }
            }
        }
        Ok(ranges)
    }

    /// Checks the model's validation (ranges, geometry, RK4 stability) at every corner of the
    /// variables' `ranges` (at each variable's extremes with the others at their base value
    /// when there are more than 10 variables).
    fn check_extremes(&self, ranges: &[(f64, f64)]) -> Result<(), String> {
        let d = self.variables.len();
        let corners: Vec<Vec<f64>> = if d <= 10 {
            (0..1u32 << d)
                .map(|mask| {
                    (0..d)
                        .map(|k| {
                            if mask >> k & 1 == 1 {
                                ranges[k].1
                            } else {
                                ranges[k].0
                            }
                        })
                        .collect()
                })
                .collect()
        } else {
            let basev: Vec<f64> = self
                .variables
                .iter()
                .map(|v| self.base.get(v.name()).unwrap_or(f64::NAN))
                .collect();
            let mut c = Vec::new();
            for (k, &(lo, hi)) in ranges.iter().enumerate().take(d) {
                for x in [lo, hi] {
                    let mut p = basev.clone();
                    p[k] = x;
                    c.push(p);
                }
            }
            c
        };
        for corner in corners {
            let mut p = self.base;
            let set = self
                .variables
                .iter()
                .zip(&corner)
                .try_for_each(|(v, x)| p.set(v.name(), *x));
            if let Err(e) = set.and_then(|()| p.validate(&self.simulation)) {
                let at: Vec<String> = self
                    .variables
                    .iter()
                    .zip(&corner)
                    .map(|(v, x)| format!("{} = {x}", v.name()))
                    .collect();
                return Err(format!(
                    "the design reaches an invalid parameter set at {}: {e}",
                    at.join(", ")
                ));
            }
        }
        Ok(())
    }

    /// Each order of [`Plan::orders`] as a multiple of the shaft speed when it is the same at
    /// every point (a number, or `fluct`/`mesh` while `fluct_order`/`pinion_teeth` are not
    /// varied), `None` otherwise.
    pub fn order_values(&self) -> Vec<Option<f64>> {
        let varied = |name: &str| self.variables.iter().any(|v| v.name() == name);
        self.orders
            .orders()
            .iter()
            .map(|o| match o {
                Order::Fluct if varied("fluct_order") => None,
                Order::Mesh(_) if varied("pinion_teeth") => None,
                o => Some(o.value_of(self.base.fluct_order, self.base.pinion_teeth)),
            })
            .collect()
    }

    /// The resolved configuration as JSON.
    fn resolved_json(&self, file: &SweepFile, max_points: u64) -> Value {
        let mut sim = simulation_json(&self.simulation);
        if let (Some(p), Some(map)) = (self.continuation, sim.as_object_mut()) {
            map.insert("continuation".into(), json!(p.mode.as_str()));
        }
        json!({
            "name": self.name,
            "seed": self.seed,
            "engine_version": env!("CARGO_PKG_VERSION"),
            "base": overrides_json(&file.base.values),
            "simulation": sim,
            "orders": self.orders.orders().iter().map(|o| o.text()).collect::<Vec<_>>(),
            "design": serde_json::to_value(&file.design).unwrap_or(Value::Null),
            "design_kind": self.design_kind,
            "points": self.points,
            "variables": self.variables.iter().map(|v| {
                let mut m = v.json();
                m.insert("law".into(), json!(v.law));
                Value::Object(m)
            }).collect::<Vec<_>>(),
            "output": {
                "dir": self.output_dir.display().to_string(),
                "part_points": self.part_points,
                "parts": self.parts(),
            },
            "limits": {"max_points": max_points},
        })
    }
}

/// Checks the design's variables against the model: none of the simulation setting, whole
/// values only in a full factorial (and whole at both ends), and both ends within each
/// parameter's allowed range (an unbounded Monte Carlo law is checked on its draws later).
fn check_variables(
    file: &SweepFile,
    variables: &[Variable],
    design_kind: &str,
) -> Result<(), String> {
    for v in variables {
        if SIMULATION_NAMES.contains(&v.name()) {
            return Err(format!(
                "design variable `{}`: the simulation setting cannot vary within a sweep \
                 (every point shares one {}); set it under `simulation`",
                v.name(),
                SIMULATION_NAMES.join(", ")
            ));
        }
        let spec = params::lookup(v.name()).map_err(|e| e.to_string())?;
        let whole = spec.kind == Kind::Flag || spec.kind == Kind::Integer;
        if whole && design_kind != "full_factorial" {
            return Err(at(
                format!(
                    "design variable `{}` takes whole values ({}), but a {design_kind} design \
                     draws continuous values; vary it in a full_factorial design \
                     (`values: [...]`, or `{{min, max, levels}}` with whole levels)",
                    v.name(),
                    spec.allowed()
                ),
                locate_in(&file.text, "design", v.name()),
            ));
        }
        if whole {
            for x in [v.min, v.max] {
                if x.fract() != 0.0 {
                    return Err(format!(
                        "design variable `{}` takes whole values ({}), but its design reaches {}",
                        v.name(),
                        spec.allowed(),
                        shown(x)
                    ));
                }
            }
        }
        // Unbounded ends of Monte Carlo laws are checked on the points drawn
        // (`check_extremes`).
        for x in [v.min, v.max].into_iter().filter(|x| x.is_finite()) {
            spec.check(x).map_err(|e| {
                format!(
                    "design variable `{}` reaches {}, outside what the model allows: {e}",
                    v.name(),
                    shown(x)
                )
            })?;
        }
    }
    Ok(())
}

/// The output folder: `--out` (`out`), else the file's `output.dir`, else `results/<name>`;
/// a given one must pass [`check_output_dir`].
fn output_dir(file: &SweepFile, out: Option<&Path>) -> Result<PathBuf, String> {
    let dir = match (out, &file.output.dir) {
        (Some(o), _) => {
            check_output_dir(o).map_err(|m| format!("--out {}: {m}", o.display()))?;
            o.to_path_buf()
        }
        (None, Some(d)) => {
            let dir = PathBuf::from(d);
            check_output_dir(&dir).map_err(|m| {
                at(
                    format!("output.dir: `{d}`: {m}"),
                    locate_in(&file.text, "output", "dir"),
                )
            })?;
            dir
        }
        (None, None) => PathBuf::from("results").join(&file.name),
    };
    Ok(dir)
}

/// The orders every point of a sweep measures: those the file lists, or the default list
/// without `fluct` when some point has no ripple (`fluct_order` 0 in `base`, or the lower end
/// of a `fluct_order` design variable), since order 0 is no order; an error when the file lists
/// `fluct` and some point has no ripple ([`OrderList::for_case`]).
fn sweep_orders(
    given: Option<OrderList>,
    base: &Params,
    variables: &[Variable],
) -> Result<OrderList, String> {
    let varied = variables.iter().find(|v| v.name() == "fluct_order");
    let lowest = varied.map_or(base.fluct_order, |v| v.min);
    OrderList::for_case(given, if lowest <= 0.0 { 0.0 } else { lowest }).map_err(|e| {
        if varied.is_some() {
            format!(
                "orders: {e} (the design variable `fluct_order` reaches {})",
                shown(lowest)
            )
        } else {
            format!("orders: {e}")
        }
    })
}

/// In the periodic mode every point needs a common period: a design varying `fluct_order`
/// must list orders that have one (a full factorial's levels, each checked, or `most` of them
/// spread over the list); a random design over a range of orders would almost never draw one.
fn check_periods(
    base: &Params,
    dt_s: f64,
    variables: &[Variable],
    generator: &Generator,
    most: u64,
) -> Result<(), String> {
    let Some(k) = variables.iter().position(|v| v.name() == "fluct_order") else {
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
    for x in spread(levels[k].len(), most).map(|j| levels[k].get(j)) {
        let mut p = *base;
        p.fluct_order = x;
        Period::of(&p, dt_s)
            .map_err(|e| format!("design variable `fluct_order` reaches {}: {e}", shown(x)))?;
    }
    Ok(())
}

/// Settling and window steps of the fixed mode, `None` when they do not fit
/// [`MAX_STEPS_PER_POINT`] together (the model's counts, computed with checked conversion).
fn fixed_steps(sim: &Simulation) -> Option<(u64, u64)> {
    let count = |t: f64| {
        let n = (t / sim.dt_s).round();
        (n.is_finite() && n >= 0.0 && n <= MAX_STEPS_PER_POINT as f64).then_some(n as u64)
    };
    let (s, w) = (count(sim.settle_s)?, count(sim.window_s)?);
    (s.checked_add(w)? <= MAX_STEPS_PER_POINT).then_some((s, w))
}

/// The RK4 steps a point may take must fit [`MAX_STEPS_PER_POINT`]: in the fixed mode
/// (settle_s + window_s) / dt_s, in the periodic mode (max_settle_periods + window_periods)
/// periods of the base speed. `text` (the sweep file) locates the key.
fn check_steps(base: &Params, sim: &Simulation, text: &str) -> Result<(), String> {
    let max = MAX_STEPS_PER_POINT;
    if !sim.periodic() {
        if fixed_steps(sim).is_some() {
            return Ok(());
        }
        let key = if sim.settle_s >= sim.window_s {
            "settle_s"
        } else {
            "window_s"
        };
        let value = if key == "settle_s" {
            sim.settle_s
        } else {
            sim.window_s
        };
        return Err(at(
            format!(
                "simulation.{key}: {value} s is {:e} RK4 steps at dt_s = {:e} s, more than the \
                 {max} (2^53) a point may take (allowed: settle_s + window_s ≤ {:e} s at this dt_s)",
                (value / sim.dt_s).round(),
                sim.dt_s,
                max as f64 * sim.dt_s
            ),
            locate_in(text, "simulation", key).or_else(|| locate_key(text, key)),
        ));
    }
    let Ok(period) = Period::of(base, sim.dt_s) else {
        // the period's own error is reported by the checks of the designs' points
        return Ok(());
    };
    let periods = sim.max_settle_periods + sim.window_periods;
    let steps = periods * period.steps as f64;
    if steps.is_finite() && steps <= max as f64 {
        return Ok(());
    }
    let key = if sim.max_settle_periods >= sim.window_periods {
        "max_settle_periods"
    } else {
        "window_periods"
    };
    Err(at(
        format!(
            "simulation.{key}: {periods} periods of {} RK4 steps is more than the {max} (2^53) a \
             point may take (allowed: max_settle_periods + window_periods ≤ {} at this dt_s and speed)",
            period.steps,
            max / period.steps.max(1)
        ),
        locate_in(text, "simulation", key).or_else(|| locate_key(text, key)),
    ))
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

    #[test]
    fn monte_carlo_sizes_are_refused_before_drawing() {
        // Regression: `samples: 1000000000000` hung `plan` scanning its draws.
        let mc = |samples: u64| {
            format!(
                "{HEAD}design:\n  monte_carlo:\n    samples: {samples}\n    variables:\n      mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.02}}}}\n"
            )
        };
        let start = std::time::Instant::now();
        let e = plan(&mc(2_000_000_000_000)).unwrap_err().to_string();
        assert!(
            e.contains("2000000000000 points") && e.contains("1 to 1000000000000 points"),
            "{e}"
        );
        let p = plan(&mc(1_000_000_000_000)).unwrap();
        assert!(p
            .check_size(false)
            .unwrap_err()
            .contains("limits.max_points"));
        assert!(start.elapsed().as_secs_f64() < 2.0);
        // Within the limit the draws are scanned as before.
        let p = plan(&mc(1000)).unwrap();
        assert!(p.variables[0].min.is_finite() && p.check_size(false).is_ok());
        // A forced design over the limit gets the scan in `check_size`.
        let mut text = mc(1000);
        text.push_str("limits: {max_points: 10}\n");
        let p = plan(&text).unwrap();
        assert!(p.deferred && p.check_size(true).is_ok());
        let bad = text.replace("mean: 0.1, sd: 0.02", "mean: 0.01, sd: 0.02");
        let p = plan(&bad).unwrap();
        assert!(p.check_size(true).unwrap_err().contains("draws"));
        assert!(plan(&bad.replace("limits: {max_points: 10}\n", "")).is_err());
    }

    #[test]
    fn whole_number_monte_carlo_variables_are_refused() {
        let e = plan(&format!(
            "{HEAD}design:\n  monte_carlo:\n    samples: 10\n    variables:\n      pinion_teeth: {{uniform: {{min: 9, max: 11}}}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("pinion_teeth") && e.contains("full_factorial") && e.contains("line 8"),
            "{e}"
        );
    }

    #[test]
    fn step_counts_that_do_not_fit_are_refused() {
        // Regression: `settle_s: 1.0e30` was shown as "99 RK4 steps" (the model's own range
        // check now refuses it first; the plan's check stands on its own).
        let text = "name: t\nsimulation: {dt_s: 1.0e-5, settle_s: 1.0e30}\n";
        let p = Params::default();
        let mut sim = Simulation {
            periodic_steady_state: 0.0,
            ..Simulation::default()
        };
        sim.settle_s = 1.0e30;
        let e = check_steps(&p, &sim, text).unwrap_err();
        assert!(
            e.contains("simulation.settle_s") && e.contains("2^53") && e.contains("line 2"),
            "{e}"
        );
        assert_eq!(fixed_steps(&sim), None);
        sim.settle_s = 0.01;
        assert!(check_steps(&p, &sim, text).is_ok());
        assert_eq!(fixed_steps(&sim).map(|(s, _)| s), Some(1000));
    }

    #[test]
    fn the_output_folder_is_never_the_root_or_a_file() {
        let text = |dir: &str| {
            format!(
                "{HEAD}output: {{dir: \"{dir}\"}}\ndesign:\n  full_factorial:\n    backlash_mm: {{values: [0.1]}}\n"
            )
        };
        for root in ["/", "//", "/.", "/tmp/.."] {
            let e = plan(&text(root)).unwrap_err().to_string();
            assert!(
                e.contains("output.dir") && e.contains("filesystem root") && e.contains("line 4"),
                "{root}: {e}"
            );
        }
        let e = plan(&text("")).unwrap_err().to_string();
        assert!(e.contains("output.dir") && e.contains("empty"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a-file");
        std::fs::write(&file, "x").unwrap();
        let e = plan(&text(file.to_str().unwrap())).unwrap_err().to_string();
        assert!(e.contains("not a folder"), "{e}");
        let f = SweepFile::parse(&text("results/x"), "t.yaml").unwrap();
        let e = Plan::resolve(&f, "t.yaml", Some(Path::new("/")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--out /") && e.contains("filesystem root"),
            "{e}"
        );
        assert!(plan(&text(dir.path().to_str().unwrap())).is_ok());
    }

    #[test]
    fn part_ranges_and_shards_never_overflow() {
        let mut p = plan(&format!(
            "{HEAD}design:\n  full_factorial:\n    backlash_mm: {{min: 0.1, max: 0.2, levels: 10}}\n"
        ))
        .unwrap();
        p.part_points = u64::MAX;
        assert_eq!(p.parts(), 1);
        assert_eq!(p.part_range(0), (0, 10));
        assert_eq!(p.part_range(3), (10, 10));
        p.part_points = 1;
        assert_eq!(p.shard_parts(9, 10), (9, 10));
    }
}
