//! # drivesweep-sweep
//!
//! The engine library under both front ends (the `sweep` program and the Python package):
//! everything a sweep or an optimisation of the driveline does, with no argument parsing, no
//! terminal and no drawing. The rooms, in the order data passes through them:
//!
//! - [`study`]: study files read once — case files and `--set` overrides ([`study::case`]),
//!   sweep files ([`study::sweep_file`]), optimisation files ([`study::optimization_file`]),
//!   the simulation block every study shares ([`study::simulation`]) and the output folder's
//!   rules ([`study::output`]); names, line:column and closest-name suggestions.
//! - [`plan`]: a sweep file resolved into a validated [`plan::Plan`] and its design
//!   (factorial, Monte Carlo, Latin hypercube, Sobol).
//! - [`run`]: the plan's points through the batch integrator across rayon threads, streamed to
//!   the dataset; resume and shards; Slurm job arrays ([`run::slurm`]).
//! - [`optimize`]: the driveline problem on `drivesweep-ga` (the paper's GA, NSGA-II).
//! - [`simulate`]: one case through the scalar reference: its measures, its time series.
//! - [`batch`]: a batch given as named parameter columns, one set per row, through the batch
//!   integrator into one Arrow table with units (the Python package's `simulate_batch`).
//! - [`dataset`]: the folder layout, the one table writer every Parquet file goes through
//!   (units, metadata, atomic completion), the run's part files, the one reader.
//! - [`analysis`]: numbers from results — main effects, Sobol indices, spectra.
//! - [`bench`](mod@bench): the batch integrator's throughput against the scalar reference.
//! - [`progress`]: what long work tells its front end ([`progress::Progress`]).
//! - [`threads`]: the bound on worker threads ([`MAX_THREADS`]) every front end checks.
//!
//! study file → `study` → `plan` → `run` / `optimize` → `dataset` → `analysis` → (figures).
//!
//! The front ends call the engine at its root: the entry points below are re-exported here,
//! so the CLI, the figures and the Python package name no room deeper than one level.

// The docs are also the maintainers' map of the rooms, most of them private now (the front
// ends call the root API below): their links to private items resolve under
// `cargo doc --document-private-items`.
#![allow(rustdoc::private_intra_doc_links)]

mod analysis;
mod batch;
pub mod bench;
mod dataset;
pub mod optimize;
pub mod plan;
mod progress;
pub mod run;
pub mod simulate;
mod study;
mod threads;

pub use analysis::campbell::{
    attach_response, campbell, write_critical_speeds, Campbell, CriticalSpeed, ModeLine, OrderLine,
    Response, SpeedRange, DEFAULT_SPEEDS,
};
pub use analysis::main_effects::{
    aggregate_sweep, check_measure, sweep_variables, MainEffect, SweepAggregate, BINS,
};
pub use analysis::order_tracking::track;
pub use analysis::sobol::{sensitivity, MeasureSensitivity, SensitivityOptions, DEFAULT_RESAMPLES};
pub use analysis::spectrum::amplitude_spectrum;
pub use batch::{simulate_columns, MAX_BATCH_ROWS};
pub use dataset::layout::{
    detect, label, measure_unit, points_dir, refuse_flat_layout, ResultKind, GENERATIONS_FILE,
};
pub use dataset::read::{
    analysed_status, base_params, f64_col, fitness_history, for_each_dataset_batch, get,
    objective_rows, order_columns, read_json, read_sweep_yaml, read_timeseries, str_col,
    timeseries_params, u64_col, unsettled_words, OrderColumn,
};
pub use dataset::read::{completeness, Completeness};
pub use dataset::write::write_atomically;
pub use progress::{Progress, Silent};
pub use run::slurm;
pub use study::case;
pub use study::sweep_file::SweepFile;
pub use threads::{check_threads, threads_refused, MAX_THREADS};
