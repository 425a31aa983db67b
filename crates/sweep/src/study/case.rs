//! A simulation case: the model's defaults, overridden by a YAML file of parameter names and
//! then by `--set NAME=VALUE` arguments.
//!
//! The case file is a flat mapping of canonical parameter names (see `sweep params`) to numbers
//! (or `true`/`false` for flags, `null` to leave an optional one absent):
//!
//! ```yaml
//! torque_nm: 80
//! speed_rpm: 2000
//! alpha2_deg: 1.0
//! mesh_damping_in_backlash: false
//! ```
//!
//! Unknown names and values out of range are errors that give the line and column and, for a
//! name, the closest known ones.

use std::fmt;
use std::path::Path;

use drivesweep_model::params::ParamSpec;
use drivesweep_model::params::{self, Kind};
use drivesweep_model::{Case, ModelError, OrderList};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;

use crate::study::names::with_location;
use crate::study::simulation::SimulationBlock;
use crate::study::{parse_yaml, read_text, FileKind};

/// What can be wrong with a case.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("cannot read case file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a valid case (YAML syntax, unknown name, value out of range).
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong and where (line and column).
        message: String,
    },
    /// A `--set` argument that is not NAME=VALUE with a known name and an allowed value.
    #[error("--set {arg}: {message}")]
    Set {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
}

/// Parameter values read from a case file, in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaseFile {
    /// (canonical name, value in the parameter's unit).
    pub values: Vec<(String, f64)>,
    /// The shaft orders to measure (`orders: [1, 2, mesh]`), when the file lists them.
    pub orders: Option<OrderList>,
}

/// A list of shaft orders as written in YAML: numbers (`2`, `1.5`) or names (`fluct`, `mesh`,
/// `2mesh`), read into an [`OrderList`] (the error says what an order may be).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrdersValue(pub OrderList);

impl<'de> Deserialize<'de> for OrdersValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Item {
            Number(f64),
            Text(String),
        }
        let items = Vec::<Item>::deserialize(d).map_err(|_| {
            de::Error::custom(
                "`orders` is a list of shaft orders, e.g. [1, 2, 4, fluct, mesh, 2mesh]",
            )
        })?;
        let texts: Vec<String> = items
            .into_iter()
            .map(|i| match i {
                Item::Number(v) => drivesweep_model::error::shown(v),
                Item::Text(t) => t,
            })
            .collect();
        OrderList::parse(&texts)
            .map(OrdersValue)
            .map_err(|e| de::Error::custom(format!("`orders`: {e}")))
    }
}

impl serde::Serialize for OrdersValue {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let texts: Vec<String> = self.0.orders().iter().map(|o| o.text()).collect();
        texts.serialize(s)
    }
}

/// One parameter value as written: a number, a boolean (flags) or null (optional absent,
/// NaN). A written `.nan` is kept apart from null, so it is refused rather than read as absent.
enum Value {
    Number(f64),
    Bool(bool),
    Null,
}

impl<'de> Deserialize<'de> for Value {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Value;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, true/false, or null")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
                Ok(Value::Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Value, E> {
                Ok(Value::Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Value, E> {
                Ok(Value::Number(v as f64))
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Value, E> {
                Ok(Value::Bool(v))
            }
            fn visit_unit<E: de::Error>(self) -> Result<Value, E> {
                Ok(Value::Null)
            }
            fn visit_none<E: de::Error>(self) -> Result<Value, E> {
                Ok(Value::Null)
            }
        }
        d.deserialize_any(V)
    }
}

/// Checks one named value, for use inside a deserializer (so the error carries a location).
pub fn check_named<E: de::Error>(name: &str, value: f64) -> Result<f64, E> {
    let spec = params::lookup(name).map_err(|e| E::custom(e.to_string()))?;
    if value.is_nan() && spec.kind != Kind::Optional {
        return Err(E::custom(format!(
            "parameter `{name}` cannot be null: allowed {}",
            spec.allowed()
        )));
    }
    spec.check(value).map_err(|e| E::custom(e.to_string()))?;
    Ok(value)
}

impl<'de> Deserialize<'de> for CaseFile {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = CaseFile;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of parameter names to values (see `sweep params`)")
            }
            fn visit_unit<E: de::Error>(self) -> Result<CaseFile, E> {
                Ok(CaseFile::default())
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<CaseFile, A::Error> {
                let mut values: Vec<(String, f64)> = Vec::new();
                let mut orders = None;
                while let Some(name) = map.next_key::<String>()? {
                    if name == "orders" {
                        if orders.is_some() {
                            return Err(de::Error::custom("`orders` given twice"));
                        }
                        orders = Some(map.next_value::<OrdersValue>()?.0);
                        continue;
                    }
                    if params::spec(&name).is_none() {
                        // Report the unknown name before reading its value, at its position.
                        let e = params::lookup(&name).unwrap_err();
                        return Err(de::Error::custom(e.to_string()));
                    }
                    if values.iter().any(|(n, _)| *n == name) {
                        return Err(de::Error::custom(format!("parameter `{name}` given twice")));
                    }
                    let v = match map.next_value()? {
                        Value::Null => f64::NAN,
                        Value::Number(v) if !v.is_finite() => {
                            let allowed =
                                params::spec(&name).map_or(String::new(), |s| s.allowed());
                            return Err(de::Error::custom(format!(
                                "parameter `{name}`: {v} is not allowed: a finite number ({allowed})"
                            )));
                        }
                        Value::Number(v) => v,
                        Value::Bool(b) => flag_value(&name, b).map_err(de::Error::custom)?,
                    };
                    let v = check_named(&name, v)?;
                    values.push((name, v));
                }
                Ok(CaseFile { values, orders })
            }
        }
        d.deserialize_any(V)
    }
}

impl CaseFile {
    /// Parses a case from YAML text; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, CaseError> {
        let fail = |message: String| CaseError::Parse {
            path: path.to_string(),
            message,
        };
        parse_yaml(text, FileKind::Case, |m| with_location(text, m)).map_err(fail)
    }

    /// Reads and parses a case file.
    pub fn read(path: &Path) -> Result<Self, CaseError> {
        let name = path.display().to_string();
        let text = read_text(path).map_err(|source| CaseError::Read {
            path: name.clone(),
            source,
        })?;
        Self::parse(&text, &name)
    }
}

/// A boolean written for parameter `name`: 1 or 0 for a switch ([`Kind::Flag`]); for any
/// other parameter an error saying what it allows, since a real quantity is never `true`.
pub fn flag_value(name: &str, value: bool) -> Result<f64, String> {
    let spec = params::lookup(name).map_err(|e| e.to_string())?;
    if spec.kind == Kind::Flag {
        return Ok(f64::from(u8::from(value)));
    }
    Err(format!(
        "parameter `{name}` is a number, not `{value}` (true/false are for the switches \
         such as `floquet`): allowed {}",
        spec.allowed()
    ))
}

/// Parses `NAME=VALUE` (VALUE a number, `true`/`false` for a switch, or `none` for the
/// optional parameter) into a checked pair.
pub fn parse_set(arg: &str) -> Result<(String, f64), CaseError> {
    let err = |message: String| CaseError::Set {
        arg: arg.to_string(),
        message,
    };
    let (name, value) = arg
        .split_once('=')
        .ok_or_else(|| err("expected NAME=VALUE".to_string()))?;
    let (name, value) = (name.trim(), value.trim());
    let spec = params::lookup(name).map_err(|e| err(e.to_string()))?;
    let v = match value {
        // any case: `True` is how Python prints a YAML flag
        _ if value.eq_ignore_ascii_case("true") => flag_value(name, true).map_err(err)?,
        _ if value.eq_ignore_ascii_case("false") => flag_value(name, false).map_err(err)?,
        "none" | "null" if spec.kind == Kind::Optional => f64::NAN,
        _ => match value.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                return Err(err(format!(
                    "`{value}` is not a finite number (parameter `{name}`: allowed {})",
                    spec.allowed()
                )))
            }
        },
    };
    spec.check(v).map_err(|e| err(e.to_string()))?;
    Ok((name.to_string(), v))
}

/// A case (its parameter set and simulation setting): the model's defaults, then the file's
/// values, then the `--set` ones.
pub fn resolve(file: Option<&Path>, sets: &[String]) -> Result<Case, CaseError> {
    resolve_with_orders(file, sets).map(|(p, _)| p)
}

/// [`resolve`], and the orders the file lists ([`OrderList::default`] when it lists none).
pub fn resolve_with_orders(
    file: Option<&Path>,
    sets: &[String],
) -> Result<(Case, OrderList), CaseError> {
    resolve_with_defaults(file, sets, &[])
}

/// The defaults `sweep simulate` (and the Python package's `simulate`) put before a case file
/// and `--set`: the orbit's Floquet multipliers (docs/model.md §7d).
pub const SIMULATE_DEFAULTS: &[(&str, f64)] = &[("floquet", 1.0)];

/// [`resolve_with_orders`] from the model's defaults changed by `defaults` (name, value) first:
/// a command's own defaults, which the case file and `--set` override (`sweep simulate` takes
/// the Floquet multipliers unless told `floquet: false`).
pub fn resolve_with_defaults(
    file: Option<&Path>,
    sets: &[String],
    defaults: &[(&str, f64)],
) -> Result<(Case, OrderList), CaseError> {
    let mut p = Case::default();
    for (name, v) in defaults {
        p.set(name, *v).map_err(|e| CaseError::Set {
            arg: format!("{name}={v}"),
            message: e.to_string(),
        })?;
    }
    let mut orders = None;
    let mut shown_file = String::new();
    if let Some(path) = file {
        let shown = path.display().to_string();
        shown_file.clone_from(&shown);
        let case = CaseFile::read(path)?;
        orders = case.orders;
        for (name, v) in case.values {
            p.set(&name, v).map_err(|e| CaseError::Parse {
                path: shown.clone(),
                message: e.to_string(),
            })?;
        }
    }
    for arg in sets {
        let (name, v) = parse_set(arg)?;
        p.set(&name, v).map_err(|e| CaseError::Set {
            arg: arg.clone(),
            message: e.to_string(),
        })?;
    }
    let orders =
        OrderList::for_case(orders, p.params.fluct_order).map_err(|message| CaseError::Parse {
            path: shown_file,
            message: format!("`orders`: {message}"),
        })?;
    Ok((p, orders))
}

/// Parameter overrides as a study's resolved configuration records them (`base`): name →
/// value, in file order.
pub fn overrides_json(values: &[(String, f64)]) -> serde_json::Value {
    serde_json::Value::Object(
        values
            .iter()
            .map(|(n, v)| (n.clone(), serde_json::json!(v)))
            .collect(),
    )
}

/// Why a study's base case was refused (see [`base_case`]).
#[derive(Debug)]
pub enum BaseError {
    /// The study's own rule refused a `base` key (its message, located).
    Refused(String),
    /// A `base` value the model refuses (unknown name, out of range).
    Base(ModelError),
    /// A `simulation` value outside its setting's range.
    Simulation(&'static ParamSpec, ModelError),
}

/// The base case of a study, resolved the one way every study does: the model's defaults,
/// then each `base` override in file order (after `allow`, the study's own rule for the key,
/// e.g. an optimisation's base holds no simulation setting), then each setting of the
/// `simulation` block, every value checked against its range. The checks that involve several
/// values are the caller's (`Case::validate`, at each operating point of an optimisation).
pub fn base_case(
    base: &[(String, f64)],
    simulation: &SimulationBlock,
    allow: impl Fn(&str) -> Result<(), String>,
) -> Result<Case, BaseError> {
    if let Some(c) = simulation.continuation {
        return Err(BaseError::Refused(format!(
            "simulation.continuation: {}: continuation follows the speed paths of a sweep \
             (`sweep run` of a full factorial varying speed_rpm); it has no meaning here",
            c.as_str()
        )));
    }
    let mut case = Case::default();
    for (name, v) in base {
        allow(name).map_err(BaseError::Refused)?;
        case.set(name, *v).map_err(BaseError::Base)?;
    }
    for (spec, v) in simulation.given() {
        spec.check(v).map_err(|e| BaseError::Simulation(spec, e))?;
        spec.set_unchecked(&mut case, v);
    }
    Ok(case)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_file_values_and_flags() {
        let c = CaseFile::parse(
            "torque_nm: 80\nmesh_damping_in_backlash: false\nshaft_damping_ratio: 0.05\n",
            "t.yaml",
        )
        .unwrap();
        assert_eq!(
            c.values,
            vec![
                ("torque_nm".to_string(), 80.0),
                ("mesh_damping_in_backlash".to_string(), 0.0),
                ("shaft_damping_ratio".to_string(), 0.05)
            ]
        );
    }

    #[test]
    fn unknown_name_has_location_and_suggestion() {
        let e = CaseFile::parse("torque_nm: 80\nflywheel_inertia: 0.2\n", "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("flywheel_inertia_kgm2"), "{e}");
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn out_of_range_value_has_location() {
        let e = CaseFile::parse("alpha1_deg: 45\n", "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("alpha1_deg") && e.contains("line 1"), "{e}");
    }

    #[test]
    fn set_arguments() {
        assert_eq!(parse_set("torque_nm=12.5").unwrap().1, 12.5);
        assert_eq!(parse_set("stiffness_from_geometry=true").unwrap().1, 1.0);
        assert!(parse_set("torque_nm").is_err());
        assert!(parse_set("torque=1")
            .unwrap_err()
            .to_string()
            .contains("torque_nm"));
        assert!(parse_set("backlash_mm=-1").is_err());
        assert!(parse_set("backlash_mm=abc").is_err());
        for bad in ["torque_nm=inf", "torque_nm=NaN", "shaft_damping_ratio=nan"] {
            assert!(parse_set(bad).is_err(), "{bad}");
        }
    }

    /// A boolean is a switch's value only: `torque_nm: true` is not 1 N·m.
    #[test]
    fn booleans_are_refused_for_real_and_whole_parameters() {
        for bad in [
            "torque_nm=true",
            "governor_bandwidth_hz=false",
            "pinion_teeth=True",
            "shaft_damping_ratio=false",
        ] {
            let e = parse_set(bad).unwrap_err().to_string();
            assert!(
                e.contains("is a number, not") && e.contains("allowed"),
                "{e}"
            );
        }
        assert_eq!(parse_set("floquet=FALSE").unwrap().1, 0.0);
        for text in ["torque_nm: true\n", "governor_bandwidth_hz: false\n"] {
            let e = CaseFile::parse(text, "t.yaml").unwrap_err().to_string();
            assert!(
                e.contains("is a number, not") && e.contains("line 1"),
                "{text}: {e}"
            );
        }
        let c = CaseFile::parse("floquet: true\ntorque_nm: 1\n", "t.yaml").unwrap();
        assert_eq!(c.values[0].1, 1.0);
    }

    #[test]
    fn an_empty_name_is_an_unknown_name_with_its_location() {
        // Regression: locating the empty name spun forever.
        let e = CaseFile::parse("torque_nm: 80\n\"\": 50\n", "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown parameter ``") && e.contains("line 2"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_numbers_are_refused_naming_the_key() {
        for v in [".inf", "-.inf", ".nan", ".NaN"] {
            let e = CaseFile::parse(&format!("torque_nm: 80\nbacklash_mm: {v}\n"), "t.yaml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("`backlash_mm`") && e.contains("finite") && e.contains("line 2"),
                "{v}: {e}"
            );
        }
    }

    #[test]
    fn a_sweep_or_optimisation_file_is_named_for_what_it_is() {
        let e = CaseFile::parse("name: g\nalgorithm: paper\n", "g.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep optimize FILE"), "{e}");
        let e = CaseFile::parse("name: s\ndesign: {sobol: {}}\n", "s.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep run FILE"), "{e}");
        let e = CaseFile::parse("torque_nm: {a: 1\n", "t.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("never closed") && e.contains("line 1"), "{e}");
    }
}
