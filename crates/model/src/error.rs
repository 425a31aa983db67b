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
    #[error("parameter `{name}` = {value} is not allowed: {allowed}")]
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
