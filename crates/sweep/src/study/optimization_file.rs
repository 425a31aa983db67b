//! The optimisation file as written ([`RawConfig`], serde), before it is resolved into an
//! [`crate::optimize::Plan`]: typed names of parameters and measures that fail with the
//! closest known name, and serde's messages rewritten to suggest the allowed key.

use std::fmt;

use drivesweep_model::params::{self, ParamSpec};
use drivesweep_model::MEASURE_NAMES;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;

use crate::study::case::CaseFile;
use crate::study::names::closest;

/// Which optimiser runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// The single-objective elitist GA of the paper's Fig. 9 ([`PaperGa`](drivesweep_ga::PaperGa)) on the fitness.
    Paper,
    /// NSGA-II ([`Nsga2`](drivesweep_ga::Nsga2)) on the vector of relative objectives.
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
    /// [`MutationParents::Tournament`](drivesweep_ga::MutationParents::Tournament).
    Tournament,
    /// [`MutationParents::Worst`](drivesweep_ga::MutationParents::Worst).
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
pub type RawSimulation = crate::study::simulation::SimulationBlock;

/// `operators` as written: the optimisers' tuning knobs (see [`PaperGa`](drivesweep_ga::PaperGa) and [`Nsga2`](drivesweep_ga::Nsga2)).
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
pub(crate) fn suggest_known(message: &str) -> String {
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
pub(crate) fn is_blank_yaml(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .all(|l| l.is_empty() || l.starts_with('#') || l == "---")
}
