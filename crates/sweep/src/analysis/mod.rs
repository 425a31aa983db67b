//! Numbers from results, no drawing: the Campbell diagram and critical speeds of a case
//! ([`campbell`]), main effects, two-way means and the scatter subsample of
//! a sweep ([`main_effects`]), Sobol indices of a Saltelli sweep ([`sobol`]), amplitude spectra
//! ([`spectrum`]), computed order tracking of a run-up ([`order_tracking`]).

pub(crate) mod campbell;
pub(crate) mod main_effects;
pub(crate) mod order_tracking;
pub(crate) mod sobol;
pub(crate) mod spectrum;
