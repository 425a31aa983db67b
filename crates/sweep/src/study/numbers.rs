//! The one number check of every study file: each number the file gives is gathered with the
//! path of its field, before any of them reaches arithmetic, and the first that is not finite
//! (`.nan`, `.inf`) is refused naming the field, what it allows and where it is written.
//!
//! Locations are looked up only for the number refused, so a file listing 10⁵ factorial
//! levels is checked in one pass.

use crate::study::names::{at, locate_in, locate_key};
use crate::study::simulation::SimulationBlock;

/// Where a number is written: a top-level key, or a key inside a section (the closest
/// `section:` above it).
#[derive(Debug, Clone)]
enum Place {
    Top(&'static str),
    In(String, &'static str),
}

/// One number of a file.
#[derive(Debug, Clone)]
struct Number {
    field: String,
    place: Place,
    value: f64,
    /// What the field allows besides being finite, as `; …` (or empty).
    allowed: String,
}

/// The numbers of a study file, in the order they are reported.
#[derive(Debug, Clone, Default)]
pub(crate) struct Numbers {
    list: Vec<Number>,
}

impl Numbers {
    /// No numbers yet.
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// A number at the top level, its field the key itself.
    pub(crate) fn top(&mut self, key: &'static str, value: Option<f64>) {
        if let Some(value) = value {
            self.list.push(Number {
                field: key.to_string(),
                place: Place::Top(key),
                value,
                allowed: String::new(),
            });
        }
    }

    /// A number of field `field`, written as `key` inside `section`; `allowed` says what the
    /// field allows besides being finite (`; …`, or empty).
    pub(crate) fn within(
        &mut self,
        field: String,
        section: &str,
        key: &'static str,
        value: f64,
        allowed: String,
    ) {
        self.list.push(Number {
            field,
            place: Place::In(section.to_string(), key),
            value,
            allowed,
        });
    }

    /// The settings of a `simulation:` block, as `simulation.<name>`; with `ranges`, each names
    /// its setting's allowed range.
    pub(crate) fn simulation(&mut self, block: &SimulationBlock, ranges: bool) {
        for (spec, v) in block.given() {
            let allowed = if ranges {
                parameter_range(spec.name)
            } else {
                String::new()
            };
            self.within(
                format!("simulation.{}", spec.name),
                "simulation",
                spec.name,
                v,
                allowed,
            );
        }
    }

    /// `Err` naming the first number that is not finite, with its line and column in `text`.
    pub(crate) fn check(self, text: &str) -> Result<(), String> {
        let Some(n) = self.list.into_iter().find(|n| !n.value.is_finite()) else {
            return Ok(());
        };
        let location = match &n.place {
            Place::Top(key) => locate_key(text, key),
            Place::In(section, key) => locate_in(text, section, key),
        };
        Err(at(
            format!(
                "{}: {} is not allowed (allowed: a finite number{})",
                n.field, n.value, n.allowed
            ),
            location,
        ))
    }
}

/// `; `name` allows …` for a model parameter or setting, empty for any other name.
pub(crate) fn parameter_range(name: &str) -> String {
    drivesweep_model::params::spec(name).map_or(String::new(), |s| {
        format!("; `{name}` allows {}", s.allowed())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_non_finite_number_is_refused_where_it_is_written() {
        let text = "population: 4\noperators:\n  crossover_eta: .nan\n  mutation_eta: .inf\n";
        let mut n = Numbers::new();
        n.top("stall_tolerance", Some(0.1));
        n.within(
            "operators.crossover_eta".into(),
            "operators",
            "crossover_eta",
            f64::NAN,
            String::new(),
        );
        n.within(
            "operators.mutation_eta".into(),
            "operators",
            "mutation_eta",
            f64::INFINITY,
            String::new(),
        );
        let e = n.check(text).unwrap_err();
        assert_eq!(
            e,
            "operators.crossover_eta: NaN is not allowed (allowed: a finite number) \
             (at line 3 column 3)"
        );
        let mut n = Numbers::new();
        n.top("stall_tolerance", Some(0.1));
        n.top("convergence_tolerance", None);
        assert!(n.check(text).is_ok());
    }

    #[test]
    fn a_setting_names_its_range_when_asked() {
        let block: SimulationBlock = serde_norway::from_str("dt_s: .inf\n").unwrap();
        let text = "simulation:\n  dt_s: .inf\n";
        let mut n = Numbers::new();
        n.simulation(&block, true);
        let e = n.check(text).unwrap_err();
        assert!(
            e.starts_with(
                "simulation.dt_s: inf is not allowed (allowed: a finite number; `dt_s` allows"
            ) && e.ends_with("(at line 2 column 3)"),
            "{e}"
        );
    }
}
