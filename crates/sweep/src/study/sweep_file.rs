//! The sweep file as written: `sweep run grid.yaml`.
//!
//! ```yaml
//! name: small
//! seed: 7
//! base: {torque_nm: 50, speed_rpm: 1500}
//! simulation: {dt_s: 1.0e-5, steady_tol: 1.0e-6}   # periodic steady state (the default)
//! design:
//!   full_factorial:
//!     flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}
//!     backlash_mm: {values: [0.1, 0.2]}
//! output: {dir: results/small}
//! ```
//!
//! This module reads the file exactly as written (stage one): every key known, every value of
//! the right shape. Unknown keys are errors with line, column and the closest valid key.
//! [`crate::plan`] then resolves it into a validated plan (stage two).

use std::fmt;
use std::marker::PhantomData;
use std::path::Path;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};

use drivesweep_model::params::SIMULATION_NAMES;

use crate::study::case::{CaseFile, OrdersValue};
use crate::study::names::{at, check_folder_name, closest, locate_key, with_location};
use crate::study::numbers::{parameter_range, Numbers};
use crate::study::simulation::SimulationBlock;
use crate::study::{parse_yaml, read_text, FileKind};

/// Default refusal limit on the number of points of a design.
pub(crate) const DEFAULT_MAX_POINTS: u64 = 100_000_000;

/// A sweep file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name of the sweep; the default output folder is `results/<name>/`.
    pub name: String,
    /// Seed of every random design (Monte Carlo, Latin hypercube).
    #[serde(default)]
    pub seed: u64,
    /// Parameter overrides of the model's defaults, by canonical name.
    #[serde(default)]
    pub base: CaseFile,
    /// Time step and how the measured orbit is reached, shared by every point.
    #[serde(default)]
    pub simulation: SimulationBlock,
    /// The shaft orders whose amplitudes every point reports (`orders: [1, 2, mesh]`; default
    /// 1, 2, 4, fluct, mesh, 2mesh).
    #[serde(default)]
    pub orders: Option<OrdersValue>,
    /// How the points are chosen (`design: {full_factorial: ...}`; enums as single-key maps).
    #[serde(with = "serde_norway::with::singleton_map_recursive")]
    pub design: Design,
    /// Where and how results are written.
    #[serde(default)]
    pub output: Output,
    /// Size limits.
    #[serde(default)]
    pub limits: Limits,
    /// The file's text as parsed (empty when built otherwise), to locate keys in the errors of
    /// later stages.
    #[serde(skip)]
    pub text: String,
}

/// Output options.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output folder (default `results/<name>`); `--out` overrides it.
    pub dir: Option<String>,
    /// Points per part file (default [`crate::plan::DEFAULT_PART_POINTS`]).
    pub part_points: Option<u64>,
}

/// Size limits.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// A design with more points is refused unless `--force` (default 10⁸).
    pub max_points: Option<u64>,
}

/// The design: exactly one kind.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Design {
    /// Every combination of each variable's levels.
    FullFactorial(Ordered<Levels>),
    /// Independent random draws from each variable's distribution.
    MonteCarlo(RandomDesign<Distribution>),
    /// A Latin hypercube over bounded variables.
    LatinHypercube(RandomDesign<Range>),
    /// The Sobol low-discrepancy sequence over bounded variables.
    Sobol(SobolDesign),
}

/// The levels of one full-factorial variable: `{min, max, levels}` (evenly spaced, inclusive)
/// or `{values: [...]}`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Levels {
    /// Lowest level.
    pub min: Option<f64>,
    /// Highest level.
    pub max: Option<f64>,
    /// Number of evenly spaced levels, min and max included.
    pub levels: Option<u64>,
    /// Explicit levels.
    pub values: Option<Vec<f64>>,
}

/// A sampled design: the number of samples and each variable's law.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RandomDesign<V> {
    /// Number of points.
    pub samples: u64,
    /// Variables in order.
    pub variables: Ordered<V>,
}

/// A Sobol design.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SobolDesign {
    /// Number of base samples N.
    pub samples: u64,
    /// Variables in order, each `{min, max}`.
    pub variables: Ordered<Range>,
    /// Saltelli's scheme for Sobol indices: N·(d + 2) points (matrices A, B and the d mixes).
    #[serde(default)]
    pub saltelli: bool,
}

/// A closed interval `{min, max}` in the parameter's unit.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

/// The distribution of a Monte Carlo variable (in the parameter's unit).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on [min, max].
    Uniform(Range),
    /// Normal; with `min` and/or `max` it is truncated to them (by rejection).
    Normal(NormalLaw),
    /// Normal truncated to [min, max] (both required).
    TruncatedNormal(NormalLaw),
    /// Log-normal: ln X is normal with mean `mu` and standard deviation `sigma`; optional
    /// truncation to [min, max].
    Lognormal(LognormalLaw),
    /// Triangular on [min, max] with the given mode.
    Triangular(TriangularLaw),
}

/// Parameters of a (truncated) normal law.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NormalLaw {
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub sd: f64,
    /// Lower truncation.
    pub min: Option<f64>,
    /// Upper truncation.
    pub max: Option<f64>,
}

/// Parameters of a log-normal law.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LognormalLaw {
    /// Mean of ln X.
    pub mu: f64,
    /// Standard deviation of ln X.
    pub sigma: f64,
    /// Lower truncation.
    pub min: Option<f64>,
    /// Upper truncation.
    pub max: Option<f64>,
}

/// Parameters of a triangular law.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TriangularLaw {
    /// Lower end.
    pub min: f64,
    /// Most likely value.
    pub mode: f64,
    /// Upper end.
    pub max: f64,
}

/// A mapping read in file order (variables keep the order they are written in).
#[derive(Debug, Clone, PartialEq)]
pub struct Ordered<V>(pub Vec<(String, V)>);

impl<V: Serialize> Serialize for Ordered<V> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, x) in &self.0 {
            m.serialize_entry(k, x)?;
        }
        m.end()
    }
}

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Vis<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Vis<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of parameter names to their settings")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered<V>, A::Error> {
                let mut out: Vec<(String, V)> = Vec::new();
                while let Some(name) = map.next_key::<String>()? {
                    if drivesweep_model::params::spec(&name).is_none() {
                        let e = drivesweep_model::params::lookup(&name).unwrap_err();
                        return Err(de::Error::custom(e.to_string()));
                    }
                    if out.iter().any(|(n, _)| *n == name) {
                        return Err(de::Error::custom(format!("variable `{name}` given twice")));
                    }
                    let v = map.next_value()?;
                    out.push((name, v));
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(Vis(PhantomData))
    }
}

/// Every key a sweep file may contain besides [`SIMULATION_NAMES`], for "did you mean"
/// suggestions.
const KNOWN_KEYS: &[&str] = &[
    "name",
    "seed",
    "base",
    "simulation",
    "design",
    "output",
    "limits",
    "full_factorial",
    "monte_carlo",
    "latin_hypercube",
    "sobol",
    "samples",
    "variables",
    "saltelli",
    "min",
    "max",
    "levels",
    "values",
    "uniform",
    "normal",
    "truncated_normal",
    "lognormal",
    "triangular",
    "mean",
    "sd",
    "mu",
    "sigma",
    "mode",
    "dir",
    "part_points",
    "max_points",
];

/// A sweep file that cannot be read or is not valid as written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ConfigError {
    /// The file.
    pub path: String,
    /// What is wrong, where (line and column) and, for a key, the closest valid one.
    pub message: String,
}

impl SweepFile {
    /// Parses a sweep file from YAML text; `path` names it in errors. The text is checked
    /// first (size and nesting, [`crate::study::check_text`]); after parsing, the name must be
    /// one plain folder name and every number finite.
    pub fn parse(text: &str, path: &str) -> Result<Self, ConfigError> {
        let fail = |message: String| ConfigError {
            path: path.to_string(),
            message,
        };
        let mut file: SweepFile =
            parse_yaml(text, FileKind::Sweep, |m| explain(text, m)).map_err(fail)?;
        check_folder_name(&file.name).map_err(|m| fail(at(m, locate_key(text, "name"))))?;
        file.check_numbers(text).map_err(fail)?;
        file.text = text.to_string();
        Ok(file)
    }

    /// Reads and parses a sweep file (at most [`crate::study::MAX_FILE_BYTES`]).
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let name = path.display().to_string();
        let text = read_text(path).map_err(|e| ConfigError {
            path: name.clone(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, &name)
    }

    /// Every number of the file is finite: `Err` names the first that is not (its key, what
    /// is allowed, its line and column), before any of them reaches arithmetic.
    fn check_numbers(&self, text: &str) -> Result<(), String> {
        let mut numbers = Numbers::new();
        numbers.simulation(&self.simulation, true);
        let mut var = |design: &str, name: &str, key: &'static str, v: f64, of_param: bool| {
            let allowed = if of_param {
                parameter_range(name)
            } else {
                String::new()
            };
            numbers.within(
                format!("design.{design}.{name}.{key}"),
                name,
                key,
                v,
                allowed,
            );
        };
        match &self.design {
            Design::FullFactorial(vars) => {
                for (name, l) in &vars.0 {
                    for (key, v) in [("min", l.min), ("max", l.max)] {
                        if let Some(v) = v {
                            var("full_factorial", name, key, v, true);
                        }
                    }
                    for &v in l.values.iter().flatten() {
                        var("full_factorial", name, "values", v, true);
                    }
                }
            }
            Design::LatinHypercube(RandomDesign { variables, .. })
            | Design::Sobol(SobolDesign { variables, .. }) => {
                let design = match self.design {
                    Design::Sobol(_) => "sobol",
                    _ => "latin_hypercube",
                };
                for (name, r) in &variables.0 {
                    var(design, name, "min", r.min, true);
                    var(design, name, "max", r.max, true);
                }
            }
            Design::MonteCarlo(mc) => {
                for (name, d) in &mc.variables.0 {
                    let given: Vec<(&'static str, Option<f64>, bool)> = match *d {
                        Distribution::Uniform(r) => {
                            vec![("min", Some(r.min), true), ("max", Some(r.max), true)]
                        }
                        Distribution::Normal(n) | Distribution::TruncatedNormal(n) => vec![
                            ("mean", Some(n.mean), true),
                            ("sd", Some(n.sd), false),
                            ("min", n.min, true),
                            ("max", n.max, true),
                        ],
                        Distribution::Lognormal(l) => vec![
                            ("mu", Some(l.mu), false),
                            ("sigma", Some(l.sigma), false),
                            ("min", l.min, true),
                            ("max", l.max, true),
                        ],
                        Distribution::Triangular(t) => vec![
                            ("min", Some(t.min), true),
                            ("mode", Some(t.mode), true),
                            ("max", Some(t.max), true),
                        ],
                    };
                    for (key, v, of_param) in given {
                        if let Some(v) = v {
                            var("monte_carlo.variables", name, key, v, of_param);
                        }
                    }
                }
            }
        }
        numbers.check(text)
    }
}

/// Adds the closest valid key to an "unknown field" or "unknown variant" message, and a line
/// and column when the message has none.
fn explain(text: &str, message: &str) -> String {
    let mut msg = message.to_string();
    for prefix in ["unknown field `", "unknown variant `"] {
        if let Some(rest) = message.split(prefix).nth(1) {
            let key = rest.split('`').next().unwrap_or("");
            // The candidates serde lists ("expected one of `a`, `b`"), else every known key.
            let listed: Vec<&str> = rest
                .split("expected")
                .nth(1)
                .map(|e| e.split('`').skip(1).step_by(2).collect())
                .unwrap_or_default();
            let pool: Vec<&str> = if listed.is_empty() {
                KNOWN_KEYS.iter().chain(SIMULATION_NAMES).copied().collect()
            } else {
                listed
            };
            if let Some(best) = closest(key, pool) {
                msg.push_str(&format!("; did you mean `{best}`?"));
            }
            if !msg.contains(" line ") {
                if let Some((l, c)) = locate_key(text, key) {
                    msg.push_str(&format!(" (at line {l} column {c})"));
                }
            }
            return msg;
        }
    }
    // A name the registry does not know: point at the name itself (serde's position is that
    // of the enclosing mapping).
    if let Some(rest) = message.split("unknown parameter `").nth(1) {
        let key = rest.split('`').next().unwrap_or("");
        if let Some((l, c)) = locate_key(text, key) {
            let bare = message.split(" at line ").next().unwrap_or(message);
            return format!("{bare} (at line {l} column {c})");
        }
    }
    with_location(text, &msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "name: small
seed: 7
base: {torque_nm: 50, speed_rpm: 1500}
simulation: {dt_s: 1.0e-5, settle_s: 0.05, window_s: 0.05}
design:
  full_factorial:
    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}
    backlash_mm: {values: [0.1, 0.2]}
output: {dir: results/small}
";

    #[test]
    fn the_issue_example_reads_as_written() {
        let f = SweepFile::parse(SMALL, "small.yaml").unwrap();
        assert_eq!(f.name, "small");
        assert_eq!(f.seed, 7);
        assert_eq!(f.base.values.len(), 2);
        assert_eq!(f.simulation.value("window_s"), Some(0.05));
        let Design::FullFactorial(v) = &f.design else {
            panic!("full factorial expected")
        };
        assert_eq!(v.0[0].0, "flywheel_inertia_kgm2");
        assert_eq!(v.0[1].1.values, Some(vec![0.1, 0.2]));
        assert_eq!(f.output.dir.as_deref(), Some("results/small"));
    }

    #[test]
    fn monte_carlo_example_reads() {
        let text = SMALL.replace(
            "  full_factorial:
    flywheel_inertia_kgm2: {min: 0.1, max: 0.3, levels: 3}
    backlash_mm: {values: [0.1, 0.2]}
",
            "  monte_carlo:
    samples: 1000
    variables:
      flywheel_inertia_kgm2: {uniform: {min: 0.1, max: 0.3}}
      mesh_damping_ratio: {normal: {mean: 0.1, sd: 0.02, min: 0.03, max: 0.17}}
",
        );
        let f = SweepFile::parse(&text, "mc.yaml").unwrap();
        let Design::MonteCarlo(mc) = &f.design else {
            panic!("monte carlo expected")
        };
        assert_eq!(mc.samples, 1000);
        assert!(matches!(
            mc.variables.0[1].1,
            Distribution::Normal(NormalLaw { min: Some(_), .. })
        ));
    }

    #[test]
    fn unknown_key_names_line_column_and_closest() {
        let text = SMALL.replace("seed: 7", "sede: 7");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(e.contains("sede") && e.contains("`seed`"), "{e}");
        assert!(e.contains("line 2"), "{e}");
        let text = SMALL.replace("levels: 3", "level: 3");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(e.contains("`levels`") && e.contains("line 7"), "{e}");
        let text = SMALL.replace("full_factorial", "full_factorail");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(e.contains("`full_factorial`"), "{e}");
    }

    #[test]
    fn unknown_variable_suggests_a_parameter() {
        let text = SMALL.replace("backlash_mm: {values", "backlash: {values");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(e.contains("backlash_mm") && e.contains("line 8"), "{e}");
    }

    #[test]
    fn an_empty_variable_or_base_name_is_an_unknown_name_not_a_hang() {
        // Regression: `base: {"": 50}` spun forever locating the empty name.
        let text = SMALL.replace("base: {torque_nm: 50,", "base: {\"\": 50,");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("unknown parameter ``") && e.contains("line 3"),
            "{e}"
        );
        let text = SMALL.replace("backlash_mm: {values", "\"\": {values");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("unknown parameter ``") && e.contains("line 8"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_numbers_are_refused_with_key_range_and_location() {
        // Regression: `{min: .inf, max: .inf, levels: 1}` reached an `expect` in plan.
        let text = SMALL.replace(
            "backlash_mm: {values: [0.1, 0.2]}",
            "backlash_mm: {min: .inf, max: .inf, levels: 1}",
        );
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("design.full_factorial.backlash_mm.min: inf")
                && e.contains("finite")
                && e.contains("`backlash_mm` allows")
                && e.contains("line 8"),
            "{e}"
        );
        let text = SMALL.replace("[0.1, 0.2]", "[0.1, .nan]");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("backlash_mm.values: NaN") && e.contains("line 8"),
            "{e}"
        );
        let text = SMALL.replace("dt_s: 1.0e-5", "dt_s: .inf");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("simulation.dt_s: inf") && e.contains("line 4"),
            "{e}"
        );
        let mc = "name: m\ndesign:\n  monte_carlo:\n    samples: 4\n    variables:\n      torque_nm: {normal: {mean: 50, sd: .inf}}\n";
        let e = SweepFile::parse(mc, "m.yaml").unwrap_err().to_string();
        assert!(
            e.contains("torque_nm.sd: inf") && e.contains("line 6"),
            "{e}"
        );
    }

    #[test]
    fn the_name_is_one_plain_folder_name() {
        // Regression: `name: "/"` made the output folder `/`, `../../x` escaped `results/`.
        for bad in ["\"/\"", "\"../../x\"", "..", "\"a/b\"", "\"\""] {
            let text = SMALL.replace("name: small", &format!("name: {bad}"));
            let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
            assert!(
                e.contains("not a folder name") && e.contains("line 1"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn an_unclosed_brace_is_reported_as_such() {
        let text = format!("{SMALL}limits: {{max_points: 1000\n");
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(
            e.contains("`{` opened at line 10 column 9 is never closed"),
            "{e}"
        );
        let text = format!("{SMALL}extra: {}\n", "[".repeat(100_000));
        let e = SweepFile::parse(&text, "s.yaml").unwrap_err().to_string();
        assert!(e.contains("deeper than 64") && e.contains("line 10"), "{e}");
    }

    #[test]
    fn an_optimisation_or_case_file_is_named_for_what_it_is() {
        let e = SweepFile::parse("name: g\nalgorithm: paper\npopulation: 4\n", "g.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("optimisation file") && e.contains("sweep optimize FILE"),
            "{e}"
        );
        let e = SweepFile::parse("torque_nm: 50\nspeed_rpm: 1500\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("case file") && e.contains("sweep simulate FILE"),
            "{e}"
        );
    }
}
