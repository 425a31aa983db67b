//! Errors of the model crate.

use thiserror::Error;

/// What can go wrong when a parameter set is built, validated or integrated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A parameter name that the model does not know.
    #[error("unknown parameter `{name}`{}", suggest(.suggestions))]
    UnknownParameter {
        /// The name as given.
        name: String,
        /// The closest known names, best first.
        suggestions: Vec<String>,
    },
    /// A simulation setting asked of a physical parameter set, or the other way round.
    #[error(
        "`{name}` is {}",
        if *.simulation {
            "a simulation setting, not a physical parameter (set it on the case's Simulation)"
        } else {
            "a physical parameter, not a simulation setting (set it on the case's Params)"
        }
    )]
    WrongKind {
        /// Canonical name.
        name: String,
        /// Whether it is a simulation setting.
        simulation: bool,
    },
    /// A parameter value outside what the model allows.
    #[error("parameter `{name}` = {} is not allowed: {allowed}", shown(*.value))]
    InvalidParameter {
        /// Canonical parameter name.
        name: String,
        /// The value given, in the parameter's own unit.
        value: f64,
        /// What is allowed, in words.
        allowed: String,
    },
    /// The time step exceeds the RK4 stability bound of the stiffest linearised mode.
    #[error(
        "parameter `dt_s` = {dt_s:e} s exceeds the RK4 stability bound {bound_s:e} s \
         (2.78/ω_max) set by mode {mode_index} at {frequency_hz:.1} Hz ({mode_description}); \
         choose dt_s ≤ {bound_s:e}"
    )]
    UnstableStep {
        /// Requested time step \[s\].
        dt_s: f64,
        /// Largest stable step, 2.78/ω_max \[s\].
        bound_s: f64,
        /// Index of the stiffest mode, counted from 1 in ascending frequency.
        mode_index: usize,
        /// Its natural frequency \[Hz\].
        frequency_hz: f64,
        /// The degrees of freedom that dominate it.
        mode_description: String,
    },
    /// A linear-algebra failure in the modal analysis.
    #[error("modal analysis failed: {0}")]
    Modes(String),
}

fn suggest(s: &[String]) -> String {
    if s.is_empty() {
        String::new()
    } else {
        format!(
            "; did you mean {}?",
            s.iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// A number as a message shows it: the shortest text that reads back as the same `f64`, in
/// exponent form (`1e300`, `5e-324`) when plain decimals would take more than 16 digits, so
/// that no message spells out the 301 digits of 1e300.
pub fn shown(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_shown_short_and_read_back_exactly() {
        for (v, text) in [
            (1e300, "1e300"),
            (5e-324, "5e-324"),
            (-2.5e20, "-2.5e20"),
            (1500.0, "1500"),
            (0.0125, "0.0125"),
            (0.0, "0"),
            (123456789012345.0, "123456789012345"),
            (f64::NAN, "NaN"),
        ] {
            let t = shown(v);
            assert_eq!(t, text);
            if v.is_finite() {
                assert_eq!(t.parse::<f64>().unwrap(), v);
            }
        }
        let e = ModelError::InvalidParameter {
            name: "torque_nm".into(),
            value: 1e300,
            allowed: "a number in [0, 1e4]".into(),
        };
        assert_eq!(
            e.to_string(),
            "parameter `torque_nm` = 1e300 is not allowed: a number in [0, 1e4]"
        );
    }
}
