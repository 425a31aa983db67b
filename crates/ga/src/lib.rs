//! Real-coded genetic algorithms for bounded, batch-evaluated problems, independent of the
//! driveline physics.
//!
//! - [`Problem`]: bounds, number of objectives, and `evaluate` of a whole batch of candidates
//!   (one generation at a time, so the caller can run it as one SIMD batch). A non-finite
//!   objective marks a failed candidate, which ranks worst.
//! - [`PaperGa`]: the single-objective elitist GA of Liu et al. (Machines 2022, 10, 428,
//!   Fig. 9): the best passed on, the worst mutated, the rest recombined by crossover; stops at
//!   a generation limit or when the best stalls. Result: [`PaperGaResult`].
//! - [`Nsga2`]: NSGA-II (Deb et al. 2002) for several objectives. Result: [`Nsga2Result`]
//!   with the final Pareto front.
//! - Pareto helpers: [`non_dominated_sort`], [`crowding_distance`], [`hypervolume_2d`].
//! - [`test_problems`]: sphere, Rastrigin, ZDT1.
//!
//! Operators: bounded SBX crossover and bounded polynomial mutation (Deb's reference forms).
//! Randomness: one ChaCha8 stream per run seeded from the configuration's `seed`, no threads:
//! the same seed gives bitwise the same run. Every run accepts an observer called once per
//! generation (`run_with_observer`).
//!
//! ```
//! use drivesweep_ga::{test_problems::Sphere, PaperGa};
//!
//! let mut sphere = Sphere { dimension: 4, bound: 5.0 };
//! let result = PaperGa { max_generations: 50, ..PaperGa::default() }.run(&mut sphere)?;
//! assert!(result.best_fitness < 1.0);
//! assert!(result.best.variables.iter().all(|x| x.abs() <= 5.0));
//! # Ok::<(), drivesweep_ga::GaError>(())
//! ```

mod config;
mod error;
mod nsga2;
mod operators;
mod paper;
mod pareto;
mod problem;
pub mod test_problems;

pub use config::MIN_POPULATION;
pub use error::GaError;
pub use nsga2::{Nsga2, Nsga2Generation, Nsga2Result, ParetoPoint, RankedCandidate};
pub use paper::{
    Candidate, MutationParents, Origin, PaperGa, PaperGaResult, PaperGeneration, StopReason,
};
pub use pareto::{crowding_distance, hypervolume_2d, non_dominated_sort};
pub use problem::Problem;
