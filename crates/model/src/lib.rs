//! # drivesweep-model
//!
//! The coupled torsional–planar vibration model of an automobile driveline — a two-piece
//! propeller shaft with three Cardan joints and an intermediate support, driving a hypoid main
//! reducer — after Liu et al., *Machines* 2022, 10, 428, as closed by `docs/model.md`.
//!
//! The rooms, in the order a case passes through them:
//!
//! - [`params`]: every named quantity with its unit, default, range and source ([`PARAMS`]):
//!   the physics of one driveline ([`Params`]) and how it is solved, the simulation setting
//!   ([`Simulation`]: time step, periodic steady state or fixed windows), side by side in a
//!   [`Case`], which alone sets either by name. `validate` (a private room above `params`,
//!   `steady` and `modes`) checks a parameter set with its setting: cross-parameter limits,
//!   the common period, the step counts, the RK4 stability bound.
//! - [`driveline`]: the physics, written once over [`Real`] ([`real`]): [`Derived`] quantities,
//!   [`rhs`], [`initial_state`].
//! - [`rk4`]: classical RK4 over any [`rk4::OdeSystem`], the driveline as one (and its run-up),
//!   and the one divergence test of every run.
//! - [`steady`]: the periodic steady state ([`Period`], the quasi-Newton settling, [`RunInfo`]).
//! - [`measures`]: the section-10 response measures, streamed ([`MeasureAccumulator`]);
//!   [`orders`]: the order amplitudes of the window.
//! - [`integrate`]: the scalar reference simulation of one case ([`simulate`]).
//! - [`batch`]: the same run for many sets at once in SIMD lanes ([`lanes`]; `unsafe` lives
//!   only in these two, each block with its `SAFETY` reason), across rayon threads.
//! - [`modes()`]: linearised natural frequencies and the RK4 stability bound.
//!
//! `Params` + `Simulation` → `validate` → `Derived` → `rhs` stepped by `rk4` in `integrate`
//! (one set) or `batch` (many), settled by `steady` → `Measures`. References between the rooms
//! point one way: no two refer to each other, directly or through others
//! (`tests/check_rooms.py`).

pub mod batch;
#[doc(hidden)]
pub mod bench_support;
pub mod continuation;
pub mod driveline;
pub mod error;
pub mod floquet;
pub mod integrate;
pub mod joints;
pub mod lanes;
pub mod measures;
pub mod modes;
pub mod motion;
pub mod orders;
pub mod params;
pub mod period;
pub mod phases;
pub mod precondition;
pub mod real;
pub mod rk4;
pub mod steady;
mod validate;

pub use driveline::{initial_state, mechanical_energy, rhs, Aux, Derived, State, N_DOF, N_STATE};
pub use error::ModelError;
pub use integrate::{simulate, simulate_observed, Outcome, Sample};
pub use measures::{MeasureAccumulator, Measures, Status, MEASURE_NAMES, MEASURE_UNITS};
pub use modes::{modes, Modes};
pub use orders::{Order, OrderAmplitudes, OrderList};
pub use params::{Case, Kind, ParamSpec, Params, Simulation, PARAMS};
pub use real::Real;
pub use rk4::rk4_step;
pub use steady::{Period, RunInfo, SteadyOptions};

/// The engine's version, recorded in every output file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
