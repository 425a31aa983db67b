//! # drivesweep-model
//!
//! The coupled torsional–planar vibration model of an automobile driveline — a two-piece
//! propeller shaft with three Cardan joints and an intermediate support, driving a hypoid main
//! reducer — after Liu et al., *Machines* 2022, 10, 428, as closed by `docs/model.md`.
//!
//! - [`Params`] / [`PARAMS`]: every named quantity with its unit, default, range and source.
//! - [`Derived`], [`rhs`], [`initial_state`]: the physics, written once over [`Real`].
//! - [`rk4_step`], [`simulate`]: classical RK4 and the scalar reference simulation.
//! - [`MeasureAccumulator`], [`Measures`]: the section-10 response measures, streamed.
//! - [`modes()`]: linearised natural frequencies and the RK4 stability bound.

pub mod batch;
#[cfg(feature = "bench-kernels")]
#[doc(hidden)]
pub mod bench_support;
pub mod driveline;
pub mod error;
pub mod integrate;
pub mod lanes;
pub mod measures;
pub mod modes;
pub mod params;
pub mod real;
pub mod steady;
mod validate;

pub use driveline::{initial_state, mechanical_energy, rhs, Aux, Derived, State, N_DOF, N_STATE};
pub use error::ModelError;
pub use integrate::{rk4_step, simulate, simulate_observed, Outcome, RunInfo, Sample};
pub use measures::{MeasureAccumulator, Measures, Status, MEASURE_NAMES, MEASURE_UNITS};
pub use modes::{modes, Modes};
pub use params::{Kind, ParamSpec, Params, PARAMS};
pub use real::Real;
pub use steady::{Period, SteadyOptions};

/// The engine's version, recorded in every output file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
