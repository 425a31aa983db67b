//! Validation of a whole parameter set, above [`crate::params`]: the checks that involve
//! several parameters, the common period of the periodic mode ([`crate::steady::Period`]) and
//! the RK4 stability bound of the linearised modes ([`crate::modes()`]). `params` itself knows
//! only each quantity's own range, so the path of the crate's modules has no circle:
//! `params` ← `driveline` ← `modes`, `steady` ← `validate`. A set is valid only with the
//! simulation setting it is solved with ([`Simulation`]): the period, the step counts and the
//! stability bound all involve dt.

use crate::error::ModelError;
use crate::params::{
    Case, Params, Simulation, MAX_NOMINAL_PHASE_RAD, MAX_STATIC_TWIST_RAD, MAX_STEPS_PER_POINT,
    MIN_LEVER_MM, PARAMS,
};

/// The error of a value outside what the model allows, in words.
fn invalid(name: &str, value: f64, allowed: String) -> ModelError {
    ModelError::InvalidParameter {
        name: name.to_string(),
        value,
        allowed,
    }
}

impl Params {
    /// Checks every parameter's own range, then the checks that involve several of them:
    /// support span at least [`MIN_LEVER_MM`] from both joints of the intermediate shaft,
    /// |E| below R_ε, β2 below β1_ref, d below D, Σ|a_i| below 1, static shaft twists at most
    /// [`MAX_STATIC_TWIST_RAD`], in the periodic mode a common period (speed above 0, a ripple
    /// order with n_e·q whole for q ≤ 4) and at most [`MAX_STEPS_PER_POINT`] steps, in the
    /// fixed mode settle and window whole multiples of dt, at most [`MAX_STEPS_PER_POINT`]
    /// steps and a final mesh phase at most [`MAX_NOMINAL_PHASE_RAD`], then a finite modal
    /// analysis and dt within its RK4 stability bound.
    pub fn validate(&self, sim: &Simulation) -> Result<(), ModelError> {
        self.validate_without_stability(sim)?;
        // an overflowed analysis (a non-finite frequency or bound) is an error of `modes`
        let modes = crate::modes::modes(self)?;
        let (bound_s, index) = modes.stability_bound_s();
        if sim.dt_s > bound_s {
            return Err(ModelError::UnstableStep {
                dt_s: sim.dt_s,
                bound_s,
                mode_index: index + 1,
                frequency_hz: modes.frequencies_hz[index],
                mode_description: modes.describe(index),
            });
        }
        Ok(())
    }

    /// A run-up (docs/model.md §4b) is a transient of the fixed mode whose window covers the
    /// ramp, from a start speed below its end speed.
    fn check_runup(&self, sim: &Simulation) -> Result<(), ModelError> {
        if sim.periodic_steady_state != 0.0 {
            return Err(invalid(
                "runup_rate_rpm_per_s",
                self.runup_rate_rpm_per_s,
                "0 in the periodic mode: a run-up is a transient, so set \
                 periodic_steady_state: false (the fixed mode, settle_s then window_s)"
                    .into(),
            ));
        }
        if self.runup_end_rpm <= self.runup_start_rpm {
            return Err(invalid(
                "runup_end_rpm",
                self.runup_end_rpm,
                format!(
                    "above runup_start_rpm = {} rpm (a run-up rises)",
                    self.runup_start_rpm
                ),
            ));
        }
        let ramp_s = (self.runup_end_rpm - self.runup_start_rpm) / self.runup_rate_rpm_per_s;
        if sim.window_s < ramp_s * (1.0 - 1e-12) {
            return Err(invalid(
                "window_s",
                sim.window_s,
                format!(
                    "at least the ramp's duration (runup_end_rpm − runup_start_rpm)/runup_rate_rpm_per_s \
                     = {ramp_s} s in a run-up: the window records the whole ramp"
                ),
            ));
        }
        Ok(())
    }

    /// [`Params::validate`] without the stability bound (which needs a modal analysis).
    pub fn validate_without_stability(&self, sim: &Simulation) -> Result<(), ModelError> {
        let case = Case {
            params: *self,
            simulation: *sim,
        };
        for spec in PARAMS {
            spec.check(spec.get(&case))?;
        }
        if self.support_span_mm > self.intermediate_shaft_length_mm - MIN_LEVER_MM {
            return Err(invalid(
                "support_span_mm",
                self.support_span_mm,
                format!(
                    "[{MIN_LEVER_MM}, {}] mm: at least {MIN_LEVER_MM} mm from joint 2 and from \
                     joint 1 along the intermediate shaft `intermediate_shaft_length_mm` = {} mm \
                     (the levers L1 = l1 − s and L2 = s of Eq. 7)",
                    self.intermediate_shaft_length_mm - MIN_LEVER_MM,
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
        self.check_static_twist()?;
        if self.runup_rate_rpm_per_s > 0.0 {
            self.check_runup(sim)?;
        }
        if sim.periodic_steady_state != 0.0 {
            // the periodic mode needs a common period; settle_s and window_s are not used
            return self.check_periodic(sim);
        }
        self.check_fixed(sim)
    }

    /// The periodic mode's checks: a common period, and at most [`MAX_STEPS_PER_POINT`] steps
    /// over max_settle_periods + window_periods + 1 periods.
    fn check_periodic(&self, sim: &Simulation) -> Result<(), ModelError> {
        // the periodic mode needs a common period; settle_s and window_s are not used
        let period = crate::steady::Period::of(self, sim.dt_s)?;
        let periods = sim.max_settle_periods + sim.window_periods + 1.0;
        let steps = period.steps as f64 * periods;
        if steps > MAX_STEPS_PER_POINT {
            let allowed =
                (MAX_STEPS_PER_POINT / period.steps as f64).floor() - sim.window_periods - 1.0;
            if allowed < 1.0 {
                return Err(invalid(
                    "speed_rpm",
                    self.speed_rpm,
                    format!(
                        "a speed whose period T_p = {:e} s spans fewer steps of dt_s = {:e} s \
                         ({} now) than {MAX_STEPS_PER_POINT:e}/(window_periods + 2) RK4 steps",
                        period.period_s, sim.dt_s, period.steps
                    ),
                ));
            }
            return Err(invalid(
                "max_settle_periods",
                sim.max_settle_periods,
                format!(
                    "at most {allowed} here: {} steps per period (T_p = {:e} s at dt_s = {:e} s) \
                     times (max_settle_periods + window_periods + 1) must not exceed \
                     {MAX_STEPS_PER_POINT:e} RK4 steps per point",
                    period.steps, period.period_s, sim.dt_s
                ),
            ));
        }
        Ok(())
    }

    /// The fixed mode's checks: settle_s and window_s whole multiples of dt_s, at most
    /// [`MAX_STEPS_PER_POINT`] steps, and a final mesh phase at most [`MAX_NOMINAL_PHASE_RAD`].
    fn check_fixed(&self, sim: &Simulation) -> Result<(), ModelError> {
        for (name, value) in [("settle_s", sim.settle_s), ("window_s", sim.window_s)] {
            let n = value / sim.dt_s;
            if n > MAX_STEPS_PER_POINT {
                return Err(invalid(
                    name,
                    value,
                    format!(
                        "at most {:e} s: {MAX_STEPS_PER_POINT:e} steps of dt_s = {:e} s \
                         ({name}/dt_s = {n:e})",
                        MAX_STEPS_PER_POINT * sim.dt_s,
                        sim.dt_s
                    ),
                ));
            }
            if (n - n.round()).abs() > 1e-6 * n.max(1.0) {
                return Err(invalid(
                    name,
                    value,
                    format!(
                        "a whole multiple of dt_s = {:e} s ({name}/dt_s = {n})",
                        sim.dt_s
                    ),
                ));
            }
        }
        let total = (sim.settle_s + sim.window_s) / sim.dt_s;
        if total > MAX_STEPS_PER_POINT {
            return Err(invalid(
                "settle_s",
                sim.settle_s,
                format!(
                    "settle_s + window_s at most {:e} s: {MAX_STEPS_PER_POINT:e} RK4 steps of \
                     dt_s = {:e} s per point",
                    MAX_STEPS_PER_POINT * sim.dt_s,
                    sim.dt_s
                ),
            ));
        }
        // The fixed mode's angles grow as Ω·t: the fastest phase the run evaluates sin/cos of
        // (the mesh phase N1·Ω·t, the motor ripple n_e·Ω·t) must stay well inside the range
        // where the batch's kernels match libm (MAX_ANGLE_RAD).
        let rate = self.pinion_teeth.max(self.fluct_order).max(1.0)
            * self.speed_rpm
            * std::f64::consts::TAU
            / 60.0;
        let end_s = sim.settle_s + sim.window_s;
        if rate * end_s > MAX_NOMINAL_PHASE_RAD {
            return Err(invalid(
                "settle_s",
                sim.settle_s,
                format!(
                    "settle_s + window_s at most {:e} s at {} rpm: the mesh phase N1·Ω·t (or the \
                     ripple phase n_e·Ω·t) must stay below {MAX_NOMINAL_PHASE_RAD:e} rad",
                    MAX_NOMINAL_PHASE_RAD / rate,
                    self.speed_rpm
                ),
            ));
        }
        Ok(())
    }

    /// Refuses a shaft that the mean torque would twist by more than [`MAX_STATIC_TWIST_RAD`]:
    /// |T0|/k1, |T0|/k2, |T0|/k3 and |T_b|/k4, |T_b|/k5 (T_b = T0·i/2), the preloads of the
    /// initial condition (docs/model.md §7).
    fn check_static_twist(&self) -> Result<(), ModelError> {
        let d = crate::driveline::Derived::new(self);
        let t0 = self.torque_nm.abs();
        let tb = d.brake_torque.abs();
        let shafts = [
            ("k1_nm_per_rad", d.k1, t0),
            ("k2_nm_per_rad", d.k2, t0),
            ("k3_nm_per_rad", d.k3, t0),
            ("k4_nm_per_rad", d.k4, tb),
            ("k5_nm_per_rad", d.k5, tb),
        ];
        for (name, k, torque) in shafts {
            if torque / k > MAX_STATIC_TWIST_RAD {
                let from_geometry = self.stiffness_from_geometry != 0.0
                    && matches!(name, "k1_nm_per_rad" | "k2_nm_per_rad");
                return Err(ModelError::InvalidParameter {
                    name: name.to_string(),
                    value: k,
                    allowed: format!(
                        "≥ {:e} N·m/rad at torque_nm = {} N·m{}: a static twist |T|/k of at \
                         most {MAX_STATIC_TWIST_RAD} rad (it would be {:e} rad; a steel shaft \
                         yields long before)",
                        torque / MAX_STATIC_TWIST_RAD,
                        self.torque_nm,
                        if from_geometry {
                            " (k from the tube geometry, Eq. 2)"
                        } else {
                            ""
                        },
                        torque / k
                    ),
                });
            }
        }
        Ok(())
    }
}
