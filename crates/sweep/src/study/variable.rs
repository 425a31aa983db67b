//! A design variable of a study, sweep or optimisation alike: a physical parameter of the
//! model, resolved once from its name, and the range the study gives it.

use drivesweep_model::params::ParamSpec;
use serde_json::{json, Map, Value};

/// One varied parameter: the values a study gives it lie in [`Variable::min`, `Variable::max`]
/// in the parameter's unit.
#[derive(Debug, Clone)]
pub struct Variable {
    /// The parameter (a physical one: the simulation setting is never a design variable).
    pub spec: &'static ParamSpec,
    /// Smallest value the study can give it.
    pub min: f64,
    /// Largest value the study can give it.
    pub max: f64,
    /// How it varies, in words (`3 levels`, `uniform`, `Sobol (Saltelli)`, …; `sweep plan`
    /// prints it).
    pub law: String,
}

impl Variable {
    /// Canonical parameter name.
    pub fn name(&self) -> &'static str {
        self.spec.name
    }

    /// The parameter's unit.
    pub fn unit(&self) -> &'static str {
        self.spec.unit
    }

    /// The variable as a study's resolved configuration records it: `name`, `unit`, `min`,
    /// `max` (a sweep adds its `law`, an optimisation the `baseline` value).
    pub fn json(&self) -> Map<String, Value> {
        let mut m = Map::new();
        m.insert("name".into(), json!(self.name()));
        m.insert("unit".into(), json!(self.unit()));
        m.insert("min".into(), json!(self.min));
        m.insert("max".into(), json!(self.max));
        m
    }
}

impl PartialEq for Variable {
    fn eq(&self, other: &Self) -> bool {
        self.spec.name == other.spec.name
            && self.min == other.min
            && self.max == other.max
            && self.law == other.law
    }
}
