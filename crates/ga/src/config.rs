//! Checks shared by the optimisers' configurations.

use crate::GaError;

/// Smallest population any optimiser accepts.
pub const MIN_POPULATION: usize = 4;

pub(crate) fn check_population(population: usize) -> Result<(), GaError> {
    if population < MIN_POPULATION {
        return Err(GaError::PopulationTooSmall {
            population,
            minimum: MIN_POPULATION,
        });
    }
    Ok(())
}

pub(crate) fn check_probability(name: &'static str, value: f64) -> Result<(), GaError> {
    if !(0.0..=1.0).contains(&value) {
        return Err(GaError::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: "a probability in [0, 1]",
        });
    }
    Ok(())
}

pub(crate) fn check_eta(name: &'static str, value: f64) -> Result<(), GaError> {
    if !(value.is_finite() && value >= 0.0) {
        return Err(GaError::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: "a finite distribution index >= 0",
        });
    }
    Ok(())
}

pub(crate) fn check_at_least_one(name: &'static str, value: usize) -> Result<(), GaError> {
    if value == 0 {
        return Err(GaError::InvalidParameter {
            name,
            value: value.to_string(),
            allowed: "at least 1",
        });
    }
    Ok(())
}

/// Per-variable mutation probability: the configured one, or `1 / n_variables`.
pub(crate) fn mutation_probability(
    configured: Option<f64>,
    n_variables: usize,
) -> Result<f64, GaError> {
    match configured {
        Some(p) => {
            check_probability("mutation_probability", p)?;
            Ok(p)
        }
        None => Ok(1.0 / n_variables as f64),
    }
}
