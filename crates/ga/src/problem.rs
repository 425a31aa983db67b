//! The [`Problem`] trait: what an optimiser needs to know about the thing it optimises.

use crate::GaError;

/// A bounded, batch-evaluated minimisation problem.
///
/// The optimisers hand over a whole generation at once, so an implementation can run the batch
/// as one vectorised (SIMD) or parallel computation. All objectives are minimised. The problem
/// is assumed deterministic: a candidate carried unchanged into the next generation (an elite)
/// is not evaluated again.
///
/// A candidate that fails or is infeasible (a diverged simulation, a violated constraint) is
/// data, not an error: give it a non-finite objective (`f64::NAN` or `f64::INFINITY`) and it
/// ranks below every candidate with finite objectives. Return `Err` only for failures that
/// should stop the whole run.
pub trait Problem {
    /// The problem's own error type, wrapped in [`GaError::Evaluation`] by the optimisers.
    /// Use [`std::convert::Infallible`] if evaluation cannot fail.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Bounds `(lower, upper)` of each design variable, in the variables' units; each must be
    /// finite with `lower < upper`. Read once at the start of a run.
    fn bounds(&self) -> Vec<(f64, f64)>;

    /// Number of objectives (at least 1), all minimised. Read once at the start of a run.
    fn n_objectives(&self) -> usize;

    /// Objective vectors of a batch of candidates, in the order given: one vector of
    /// [`n_objectives`](Problem::n_objectives) values per candidate. Each candidate holds one
    /// value per design variable, within [`bounds`](Problem::bounds).
    fn evaluate(&mut self, candidates: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, Self::Error>;
}

/// Validated problem shape, read once at the start of a run.
#[derive(Debug, Clone)]
pub(crate) struct Shape {
    /// Bounds of each design variable.
    pub bounds: Vec<(f64, f64)>,
    /// Number of objectives.
    pub n_objectives: usize,
}

impl Shape {
    /// Reads and checks the problem's bounds and number of objectives.
    pub fn of<P: Problem + ?Sized>(problem: &P) -> Result<Self, GaError> {
        let bounds = problem.bounds();
        if bounds.is_empty() {
            return Err(GaError::NoVariables);
        }
        for (index, &(lower, upper)) in bounds.iter().enumerate() {
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(GaError::InvalidBounds {
                    index,
                    lower,
                    upper,
                });
            }
        }
        let n_objectives = problem.n_objectives();
        if n_objectives == 0 {
            return Err(GaError::NoObjectives);
        }
        Ok(Self {
            bounds,
            n_objectives,
        })
    }

    /// Evaluates a batch and checks the shape of the answer.
    pub fn evaluate<P: Problem + ?Sized>(
        &self,
        problem: &mut P,
        candidates: &[Vec<f64>],
        generation: usize,
    ) -> Result<Vec<Vec<f64>>, GaError> {
        if candidates.is_empty() {
            return Ok(Vec::new());
        }
        let objectives = problem
            .evaluate(candidates)
            .map_err(|e| GaError::Evaluation {
                generation,
                source: Box::new(e),
            })?;
        if objectives.len() != candidates.len() {
            return Err(GaError::BatchSizeMismatch {
                expected: candidates.len(),
                found: objectives.len(),
            });
        }
        if let Some((index, v)) = objectives
            .iter()
            .enumerate()
            .find(|(_, v)| v.len() != self.n_objectives)
        {
            return Err(GaError::ObjectiveLength {
                index,
                expected: self.n_objectives,
                found: v.len(),
            });
        }
        Ok(objectives)
    }
}
