//! The subcommands, one file each: their options (clap) and what they print. The work is
//! the engine library's (`drivesweep-sweep`) and, for figures, `drivesweep-figures`.

pub mod bench;
pub mod campbell;
pub mod explore;
pub mod modes;
pub mod optimize;
pub mod params;
pub mod plan;
pub mod plot;
pub mod report;
pub mod run;
pub mod sensitivity;
pub mod simulate;
pub mod slurm;
