//! # drivesweep
//!
//! The `sweep` command-line program's library: case files and `--set` overrides ([`case`]),
//! Parquet output with units ([`parquet_out`]), the subcommands ([`commands`]), sweep files
//! ([`config`]), resolved plans and their designs ([`plan`]), the sweep runner ([`run`]), Slurm
//! job arrays ([`slurm`]), optimisation ([`optimize`]), figures ([`plot`]), Sobol indices
//! ([`sensitivity`]) and HTML reports ([`report`]).

pub mod bench;
pub mod case;
pub mod commands;
pub mod config;
pub mod optimize;
pub mod parquet_out;
pub mod plan;
pub mod plot;
pub mod report;
pub mod run;
pub mod sensitivity;
pub mod slurm;
