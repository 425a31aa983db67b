//! Study files, read once for every command: case files and `--set` overrides
//! ([`case`]), sweep files ([`sweep_file`]). Every reader reports the field's path, its line
//! and column, and the closest known names.

pub mod case;
pub mod sweep_file;
