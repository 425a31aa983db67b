//! The `simulation:` block of a study file, and the resolved setting as a study's
//! configuration records it.
//!
//! The names are the model's ([`SIMULATION_NAMES`], the tail of [`PARAMS`]): the block is read
//! against them, so a setting added to the model is accepted here with nothing to retype, and
//! an unknown key is refused as serde refuses an unknown field (`unknown field `x`, expected
//! one of `dt_s`, …`, with its line and column).

use std::fmt;

use drivesweep_model::params::{Kind, ParamSpec, SIMULATION_NAMES};
use drivesweep_model::{Simulation, PARAMS};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// The simulation setting's entries of [`PARAMS`], in their order.
pub(crate) fn specs() -> &'static [ParamSpec] {
    &PARAMS[PARAMS.len() - SIMULATION_NAMES.len()..]
}

/// The `simulation` block as written: the value of each setting the file gives (`None` where
/// it gives none, or gives `~`), in the order of [`SIMULATION_NAMES`]. Each value overrides
/// the model's default of that name (see `sweep params`); it is checked against the setting's
/// range when the study is resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationBlock {
    values: Vec<Option<f64>>,
    /// `continuation:` (a sweep's speed paths, [`Continuation`]), if given.
    pub continuation: Option<Continuation>,
}

impl Default for SimulationBlock {
    fn default() -> Self {
        Self {
            values: vec![None; SIMULATION_NAMES.len()],
            continuation: None,
        }
    }
}

/// How a full-factorial sweep that varies `speed_rpm` follows its speed paths (docs/model.md
/// §7e): each combination of the other variables is one path, each speed started from its
/// neighbour's orbit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    /// Speeds in rising order, the lowest from the initial condition (§7).
    Up,
    /// Speeds in falling order, the highest from the initial condition.
    Down,
    /// Up, then down again from the top speed's orbit, as a rig run-up and run-down: every
    /// point twice, once per `branch`.
    UpDown,
}

impl Continuation {
    /// `"up"`, `"down"` or `"up_down"`, as written in a study file.
    pub fn as_str(self) -> &'static str {
        match self {
            Continuation::Up => "up",
            Continuation::Down => "down",
            Continuation::UpDown => "up_down",
        }
    }
}

/// Every key the block accepts: the model's settings, then `continuation`.
fn block_keys() -> &'static [&'static str] {
    static KEYS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| {
        let mut keys = SIMULATION_NAMES.to_vec();
        keys.push("continuation");
        keys
    })
}

impl SimulationBlock {
    /// Every given setting as (its description, value), in the order of [`SIMULATION_NAMES`].
    pub fn given(&self) -> Vec<(&'static ParamSpec, f64)> {
        specs()
            .iter()
            .zip(&self.values)
            .filter_map(|(s, v)| v.map(|v| (s, v)))
            .collect()
    }

    /// Whether the block gives the setting called `name`.
    pub fn gives(&self, name: &str) -> bool {
        self.given().iter().any(|(s, _)| s.name == name)
    }

    /// The value given for `name`, if any.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.given()
            .into_iter()
            .find(|(s, _)| s.name == name)
            .map(|(_, v)| v)
    }
}

/// A key of the block: the index of a setting in [`SIMULATION_NAMES`], or
/// `SIMULATION_NAMES.len()` for `continuation`.
struct Key(usize);

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Key;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("field identifier")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Key, E> {
                block_keys()
                    .iter()
                    .position(|n| *n == v)
                    .map(Key)
                    .ok_or_else(|| E::unknown_field(v, block_keys()))
            }
        }
        d.deserialize_identifier(V)
    }
}

/// Deserializes an optional flag written as `true`/`false` or a number (checked later against
/// the parameter's range, so `0.5` is refused with the parameter's name).
pub(crate) fn optional_flag<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    struct V;
    impl Visitor<'_> for V {
        type Value = Option<f64>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("true/false or 0/1")
        }
        fn visit_bool<E: de::Error>(self, v: bool) -> Result<Option<f64>, E> {
            Ok(Some(f64::from(u8::from(v))))
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<Option<f64>, E> {
            Ok(Some(v))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Option<f64>, E> {
            Ok(Some(v as f64))
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Option<f64>, E> {
            Ok(Some(v as f64))
        }
        fn visit_unit<E: de::Error>(self) -> Result<Option<f64>, E> {
            Ok(None)
        }
        fn visit_none<E: de::Error>(self) -> Result<Option<f64>, E> {
            Ok(None)
        }
    }
    d.deserialize_any(V)
}

/// A flag's value: `true`/`false` or a number ([`optional_flag`]).
struct Flag(Option<f64>);

impl<'de> Deserialize<'de> for Flag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        optional_flag(d).map(Flag)
    }
}

impl<'de> Deserialize<'de> for SimulationBlock {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SimulationBlock;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("struct Simulation")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SimulationBlock, A::Error> {
                let mut block = SimulationBlock::default();
                let mut seen = vec![false; block_keys().len()];
                while let Some(Key(k)) = map.next_key()? {
                    if std::mem::replace(&mut seen[k], true) {
                        return Err(de::Error::duplicate_field(block_keys()[k]));
                    }
                    if k == SIMULATION_NAMES.len() {
                        block.continuation = map.next_value()?;
                        continue;
                    }
                    block.values[k] = if specs()[k].kind == Kind::Flag {
                        map.next_value::<Flag>()?.0
                    } else {
                        map.next_value::<Option<f64>>()?
                    };
                }
                Ok(block)
            }
        }
        d.deserialize_struct("Simulation", block_keys(), V)
    }
}

impl Serialize for SimulationBlock {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.values.len()))?;
        for (spec, v) in specs().iter().zip(&self.values) {
            map.serialize_entry(spec.name, v)?;
        }
        if let Some(c) = self.continuation {
            map.serialize_entry("continuation", c.as_str())?;
        }
        map.end()
    }
}

/// The resolved setting as a study's configuration records it (`sweep.yaml`, `best.json`):
/// every setting by name, a flag as `true`/`false`, a count as a whole number, a time in
/// seconds.
pub(crate) fn simulation_json(sim: &Simulation) -> Value {
    let case = drivesweep_model::Case {
        simulation: *sim,
        ..Default::default()
    };
    let mut map = serde_json::Map::new();
    for spec in specs() {
        let v = spec.get(&case);
        let value = match spec.kind {
            Kind::Flag => json!(v != 0.0),
            Kind::Integer => json!(v as u64),
            Kind::Real | Kind::Optional => json!(v),
        };
        map.insert(spec.name.to_string(), value);
    }
    Value::Object(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_block_reads_every_setting_by_the_models_names() {
        let b: SimulationBlock = serde_norway::from_str(
            "dt_s: 2.0e-5\nperiodic_steady_state: false\nwindow_periods: 3\nsteady_tol: ~\n",
        )
        .unwrap();
        let given: Vec<_> = b.given().iter().map(|(s, v)| (s.name, *v)).collect();
        assert_eq!(
            given,
            [
                ("dt_s", 2.0e-5),
                ("periodic_steady_state", 0.0),
                ("window_periods", 3.0)
            ]
        );
        assert!(b.gives("dt_s") && !b.gives("steady_tol"));
        let e = serde_norway::from_str::<SimulationBlock>("dt: 1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("unknown field `dt`, expected one of `dt_s`, `settle_s`"),
            "{e}"
        );
        let e = serde_norway::from_str::<SimulationBlock>("dt_s: 1\ndt_s: 2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("duplicate field `dt_s`"), "{e}");
    }

    #[test]
    fn the_resolved_setting_names_every_setting_in_its_form() {
        let v = simulation_json(&Simulation::default());
        let keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
        let mut names: Vec<_> = SIMULATION_NAMES.iter().map(|s| s.to_string()).collect();
        names.sort();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(sorted, names);
        assert_eq!(v["periodic_steady_state"], json!(true));
        assert_eq!(v["max_settle_periods"], json!(2000));
        assert_eq!(v["dt_s"], json!(1.0e-5));
    }
}
