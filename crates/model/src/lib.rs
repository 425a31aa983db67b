//! # drivesweep-model
//!
//! The coupled torsional–planar vibration model of an automobile driveline — a two-piece
//! propeller shaft with three Cardan joints and an intermediate support, driving a hypoid main
//! reducer — after Liu et al., *Machines* 2022, 10, 428, as closed by `docs/model.md`.
//!
//! The rooms, in the order a parameter set passes through them:
//!
//! - [`params`]: every named quantity ([`Params`], [`PARAMS`]) with its unit, default, range and
//!   source; `validate` (a private room above `params`, `steady` and `modes`) checks a whole
//!   set: cross-parameter limits, the common period, the RK4 stability bound.
//! - [`driveline`]: the physics, written once over [`Real`] ([`real`]): [`Derived`] quantities,
//!   [`rhs`], [`initial_state`].
//! - [`integrate`]: classical RK4 and the scalar reference simulation ([`simulate`]).
//! - [`steady`]: the periodic steady state ([`Period`], the quasi-Newton settling).
//! - [`measures`]: the section-10 response measures, streamed ([`MeasureAccumulator`]).
//! - [`batch`]: the same run for many sets at once in SIMD lanes ([`lanes`]; `unsafe` lives
//!   only in these two, each block with its `SAFETY` reason), across rayon threads.
//! - [`modes()`]: linearised natural frequencies and the RK4 stability bound.
//!
//! `Params` → `validate` → `Derived` → `rhs` stepped by `integrate` (one set) or `batch` (many),
//! settled by `steady` → `Measures`.

pub mod batch;
#[doc(hidden)]
pub mod bench_support;
pub mod driveline;
pub mod error;
pub mod integrate;
pub mod joints;
pub mod lanes;
pub mod measures;
pub mod modes;
pub mod orders;
pub mod params;
pub mod real;
pub mod steady;
mod validate;

pub use driveline::{initial_state, mechanical_energy, rhs, Aux, Derived, State, N_DOF, N_STATE};
pub use error::ModelError;
pub use integrate::{rk4_step, simulate, simulate_observed, Outcome, RunInfo, Sample};
pub use measures::{MeasureAccumulator, Measures, Status, MEASURE_NAMES, MEASURE_UNITS};
pub use modes::{modes, Modes};
pub use orders::{Order, OrderAmplitudes, OrderList};
pub use params::{Kind, ParamSpec, Params, PARAMS};
pub use real::Real;
pub use steady::{Period, SteadyOptions};

/// The engine's version, recorded in every output file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
