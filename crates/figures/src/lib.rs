//! # drivesweep-figures
//!
//! Figures and the HTML report of drivesweep result folders; the only crate that draws
//! (plotters lives here and nowhere else). The numbers come from the engine library
//! (`drivesweep-sweep`: its dataset reader and its analysis); this crate only lays them out.
//!
//! - [`plot`]: the dispatch: what a folder holds (a simulation, a sweep dataset, an
//!   optimisation) and so which figures it gets, as PNG and SVG in `DIR/figures/`; it draws
//!   the time histories, main effects, scatter-matrix and optimisation figures itself and
//!   hands the order figures to [`orders`].
//! - [`campbell`]: the Campbell diagram of `sweep campbell`, `DIR/campbell.png` and `.svg`.
//! - [`orders`]: order cuts and order colormaps of a speed sweep and of a run-up (the run-up's
//!   Campbell diagram through [`campbell`]).
//! - [`sensitivity`]: the bar chart of Sobol indices, `DIR/sensitivity.png` and `.svg`.
//! - [`report`]: one self-contained HTML page, `DIR/report.html`, with the figures embedded.
//! - `style` (private): what every figure shares: [`figure!`], which draws a figure once per
//!   backend (PNG and SVG), the axis ranges and tick labels, the palette, the colour map.
//!
//! Imports point one way: report → plot → orders → campbell, and every drawing module →
//! style, which imports none of them.
//!
//! result folder → `drivesweep_sweep` (its reader and analysis) → [`plot`] → [`report`].

pub mod campbell;
pub mod orders;
pub mod plot;
pub mod report;
pub mod sensitivity;
mod style;
