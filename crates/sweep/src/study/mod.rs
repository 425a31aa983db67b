//! Study files, read once for every command: case files and `--set` overrides
//! ([`case`]), sweep files ([`sweep_file`]); optimisation files are read by
//! [`crate::optimize`] on the same helpers. Every reader reports the field's path, its line and
//! column, and the closest known name, all through [`names`].

pub mod case;
pub mod names;
pub mod optimization_file;
pub mod sweep_file;
