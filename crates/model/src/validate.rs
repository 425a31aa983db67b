//! Validation of a whole parameter set, above [`crate::params`]: the checks that involve
//! several parameters, the common period of the periodic mode ([`crate::steady::Period`]) and
//! the RK4 stability bound of the linearised modes ([`crate::modes()`]). `params` itself knows
//! only each quantity's own range, so the path of the crate's modules has no circle:
//! `params` ← `driveline` ← `modes`, `steady` ← `validate`.

use crate::error::ModelError;
use crate::params::{Params, PARAMS};

impl Params {
    /// Checks every parameter's own range, then the checks that involve several of them:
    /// support span below l1, |E| below R_ε, β2 below β1_ref, d below D, Σ|a_i| below 1,
    /// in the periodic mode a common period (speed above 0, a ripple order with n_e·q whole
    /// for q ≤ 4), in the fixed mode settle and window whole multiples of dt, and dt within
    /// the RK4 stability bound.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.validate_without_stability()?;
        let modes = crate::modes::modes(self)?;
        let (bound_s, index) = modes.stability_bound_s();
        if self.dt_s > bound_s {
            return Err(ModelError::UnstableStep {
                dt_s: self.dt_s,
                bound_s,
                mode_index: index + 1,
                frequency_hz: modes.frequencies_hz[index],
                mode_description: modes.describe(index),
            });
        }
        Ok(())
    }

    /// [`Params::validate`] without the stability bound (which needs a modal analysis).
    pub fn validate_without_stability(&self) -> Result<(), ModelError> {
        for spec in PARAMS {
            spec.check((spec.get)(self))?;
        }
        let invalid = |name: &str, value: f64, allowed: String| ModelError::InvalidParameter {
            name: name.to_string(),
            value,
            allowed,
        };
        if self.support_span_mm >= self.intermediate_shaft_length_mm {
            return Err(invalid(
                "support_span_mm",
                self.support_span_mm,
                format!(
                    "(0, {}) mm: below the intermediate shaft length `intermediate_shaft_length_mm`",
                    self.intermediate_shaft_length_mm
                ),
            ));
        }
        if self.tube_inner_diameter_mm >= self.tube_outer_diameter_mm {
            return Err(invalid(
                "tube_inner_diameter_mm",
                self.tube_inner_diameter_mm,
                format!(
                    "[0, {}) mm: below `tube_outer_diameter_mm`",
                    self.tube_outer_diameter_mm
                ),
            ));
        }
        if self.gear_spiral_deg >= self.pinion_spiral_ref_deg {
            return Err(invalid(
                "gear_spiral_deg",
                self.gear_spiral_deg,
                format!(
                    "[0, {}) °: below `pinion_spiral_ref_deg` (the offset angle β1_ref − β2 must be positive)",
                    self.pinion_spiral_ref_deg
                ),
            ));
        }
        let r_eps = self.offset_radius_mm();
        if self.axis_offset_mm.abs() >= r_eps {
            return Err(invalid(
                "axis_offset_mm",
                self.axis_offset_mm,
                format!("(−{r_eps:.3}, {r_eps:.3}) mm: |E| below R_ε = E_ref/sin(β1_ref − β2)"),
            ));
        }
        let beta1 = self.gear_spiral_deg + (self.axis_offset_mm / r_eps).asin().to_degrees();
        if !(0.0..90.0).contains(&beta1) {
            return Err(invalid(
                "axis_offset_mm",
                self.axis_offset_mm,
                format!("an offset giving a pinion spiral angle β1 = β2 + ε in [0, 90) ° (it gives {beta1:.3} °)"),
            ));
        }
        let ripple: f64 = self.mesh_ripple_amps().iter().map(|a| a.abs()).sum();
        if ripple >= 1.0 {
            return Err(invalid(
                "mesh_ripple_amp_1",
                self.mesh_ripple_amp_1,
                format!("amplitudes with Σ a_i < 1 so the mesh stiffness stays positive (Σ a_i = {ripple})"),
            ));
        }
        if self.periodic_steady_state != 0.0 {
            // the periodic mode needs a common period; settle_s and window_s are not used
            crate::steady::Period::of(self)?;
            return Ok(());
        }
        for (name, value) in [("settle_s", self.settle_s), ("window_s", self.window_s)] {
            let n = value / self.dt_s;
            if (n - n.round()).abs() > 1e-6 * n.max(1.0) {
                return Err(invalid(
                    name,
                    value,
                    format!(
                        "a whole multiple of dt_s = {:e} s ({name}/dt_s = {n})",
                        self.dt_s
                    ),
                ));
            }
        }
        Ok(())
    }
}
