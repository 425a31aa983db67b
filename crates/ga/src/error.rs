//! The crate's error type.

/// Everything that can go wrong in this crate: a bad configuration or problem definition
/// (detected before the first evaluation), a problem that answers a batch with the wrong shape,
/// or a problem's own evaluation error. No function of this crate panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum GaError {
    /// The population is too small for the operators (pairs of parents, tournaments).
    #[error("population size {population} is too small: at least {minimum} is required")]
    PopulationTooSmall {
        /// The configured population size.
        population: usize,
        /// The smallest allowed population size.
        minimum: usize,
    },

    /// The problem has no design variables.
    #[error("the problem has no design variables")]
    NoVariables,

    /// A design variable's bounds are not finite with `lower < upper`.
    #[error(
        "bounds of design variable {index} are invalid: ({lower}, {upper}); \
         both must be finite with lower < upper"
    )]
    InvalidBounds {
        /// Index of the design variable.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },

    /// The problem declares zero objectives.
    #[error("the problem declares zero objectives")]
    NoObjectives,

    /// A configuration value is outside its allowed range.
    #[error("invalid {name} = {value}: allowed {allowed}")]
    InvalidParameter {
        /// Name of the configuration field.
        name: &'static str,
        /// The offending value, as written.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },

    /// The problem returned a different number of objective vectors than candidates it was given.
    #[error("the problem returned {found} objective vectors for a batch of {expected} candidates")]
    BatchSizeMismatch {
        /// Number of candidates in the batch.
        expected: usize,
        /// Number of objective vectors returned.
        found: usize,
    },

    /// An objective vector has the wrong number of components.
    #[error("objective vector {index} has {found} components, expected {expected}")]
    ObjectiveLength {
        /// Index of the vector in its batch or slice.
        index: usize,
        /// Expected number of objectives.
        expected: usize,
        /// Number of components found.
        found: usize,
    },

    /// The problem's own evaluation failed (not a failed candidate, which is a non-finite
    /// objective, but an error that stops the run, e.g. an I/O error).
    #[error("evaluation of generation {generation} failed")]
    Evaluation {
        /// Index of the generation whose batch failed (0 is the initial population).
        generation: usize,
        /// The problem's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}
