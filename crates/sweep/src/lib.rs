//! # drivesweep
//!
//! The `sweep` command-line program's library: case files and `--set` overrides ([`case`]),
//! Parquet output with units ([`parquet_out`]), and the subcommands ([`commands`]).

pub mod bench;
pub mod case;
pub mod commands;
pub mod parquet_out;
