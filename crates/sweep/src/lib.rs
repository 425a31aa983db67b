//! # drivesweep-sweep
//!
//! The engine library under both front ends (the `sweep` program and the Python package):
//! everything a sweep or an optimisation of the driveline does, with no argument parsing, no
//! terminal and no drawing. The rooms, in the order data passes through them:
//!
//! - [`study`]: study files read once — case files and `--set` overrides ([`study::case`]),
//!   sweep files ([`study::sweep_file`]); names, line:column and closest-name suggestions.
//! - [`plan`]: a sweep file resolved into a validated [`plan::Plan`] and its design
//!   (factorial, Monte Carlo, Latin hypercube, Sobol).
//! - [`run`]: the plan's points through the batch integrator across rayon threads, streamed to
//!   the dataset; resume and shards; Slurm job arrays ([`run::slurm`]).
//! - [`optimize`]: the driveline problem on `drivesweep-ga` (the paper's GA, NSGA-II).
//! - [`simulate`]: one case through the scalar reference: its measures, its time series.
//! - [`batch`]: a batch given as named parameter columns, one set per row, through the batch
//!   integrator into one Arrow table with units (the Python package's `simulate_batch`).
//! - [`dataset`]: the folder layout, the Parquet writer with units, the one reader.
//! - [`analysis`]: numbers from results — main effects, Sobol indices, spectra.
//! - [`bench`](mod@bench): the batch integrator's throughput against the scalar reference.
//! - [`progress`]: what long work tells its front end ([`progress::Progress`]).
//!
//! study file → `study` → `plan` → `run` / `optimize` → `dataset` → `analysis` → (figures).

pub mod analysis;
pub mod batch;
pub mod bench;
pub mod dataset;
pub mod optimize;
pub mod plan;
pub mod progress;
pub mod run;
pub mod simulate;
pub mod study;
