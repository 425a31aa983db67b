//! # drivesweep-explore
//!
//! The interactive page of a sweep dataset, `DIR/explore.html` ([`page`]), and the
//! best-design selection ([`best`]) that the page highlights and `report.html` tabulates (one
//! code for both). The page works offline: its JavaScript (the crate's own, in
//! `assets/explore.js`, no library) and the rows travel inside it. No drawing library
//! (plotters) here, so that the Python package, a front end that may not depend on the
//! figures, writes the same page through the same code.
//!
//! Imports point one way: page → best → the engine (`drivesweep_sweep`).

pub mod best;
pub mod page;

pub use page::{explore, explore_rows, Explored, MAX_ROWS, TABLE_CAP};
