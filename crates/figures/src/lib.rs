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
//! - [`paths`]: the speed paths of a sweep (rows grouped by `path` or by the other variables'
//!   levels, and by `branch`), read once for the three figures below, and their shared markers.
//! - [`branches`]: the response curve of a speed sweep (a measure against speed per branch,
//!   stable solid, unstable dashed, jumps and non-periodic points marked).
//! - [`bifurcation`]: the Poincaré bifurcation diagram (`poincare_dtheta_p_rad_s` against speed).
//! - [`stability`]: the instability chart (`floquet_max_abs` over speed and one other variable,
//!   the boundary |μ|max = 1).
//! - [`sensitivity`]: the bar chart of Sobol indices, `DIR/sensitivity.png` and `.svg`.
//! - [`report`]: one self-contained HTML page, `DIR/report.html`, with the figures embedded;
//!   for a sweep it writes the interactive `DIR/explore.html` beside it and links it (the page
//!   and the best-design selection both use are `drivesweep-explore`'s, which the Python
//!   package uses too).
//! - `style` (private): what every figure shares: [`figure!`], which draws a figure once per
//!   backend (PNG and SVG), the axis ranges and tick labels, the palette, the colour map.
//!
//! Imports point one way: report → plot → orders → campbell; plot → branches, bifurcation,
//! stability → paths; and every drawing module → style, which imports none of them.
//!
//! result folder → `drivesweep_sweep` (its reader and analysis) → [`plot`] → [`report`]
//! (→ `drivesweep_explore`).

pub mod bifurcation;
pub mod branches;
pub mod campbell;
pub mod orders;
pub mod paths;
pub mod plot;
pub mod report;
pub mod sensitivity;
pub mod stability;
mod style;
