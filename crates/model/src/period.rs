//! The common period of a parameter set's orbit (docs/model.md §7b) and the one-period map's
//! rigid rotation.

use crate::driveline::{idx, State};
use crate::error::ModelError;
use crate::params::Params;

/// Whole multiples of the shaft period tried for the common period, in order.
pub const PERIOD_MULTIPLES: [u32; 4] = [1, 2, 3, 4];

/// The period of a parameter set's orbit and the step that divides it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    /// q: shaft revolutions per period.
    pub revolutions: u32,
    /// T_p = q·60/speed_rpm \[s\].
    pub period_s: f64,
    /// RK4 steps per period, ceil(T_p/dt_s).
    pub steps: u64,
    /// The step used, T_p/steps \[s\] (≤ dt_s).
    pub dt_s: f64,
    /// Rigid rotation of θ1, θ3, θ5, θP over one period, Ω·T_p = 2π·q \[rad\].
    pub shaft_turn_rad: f64,
    /// Rigid rotation of θG, θL, θR over one period, Ω·(N1/N2)·T_p \[rad\].
    pub gear_turn_rad: f64,
}

impl Period {
    /// The period of `p` stepped at most `dt_s` \[s\] at a time (docs/model.md §7b), or an
    /// error naming the parameter that has none.
    pub fn of(p: &Params, dt_s: f64) -> Result<Self, ModelError> {
        if p.speed_rpm <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "speed_rpm".into(),
                value: p.speed_rpm,
                allowed: "> 0 rpm in the periodic mode (a shaft at rest has no period; \
                          set periodic_steady_state: false for the fixed mode)"
                    .into(),
            });
        }
        let q = PERIOD_MULTIPLES
            .iter()
            .copied()
            .find(|&q| {
                let n = p.fluct_order * f64::from(q);
                (n - n.round()).abs() <= 1e-9 * n.max(1.0)
            })
            .ok_or_else(|| ModelError::InvalidParameter {
                name: "fluct_order".into(),
                value: p.fluct_order,
                allowed: "in the periodic mode, an order n_e with n_e·q a whole number for \
                          q = 1, 2, 3 or 4 (e.g. 2, 1.5, 4/3, 0.25), so that the response has \
                          a common period; set periodic_steady_state: false for the fixed mode"
                    .into(),
            })?;
        let period_s = f64::from(q) * 60.0 / p.speed_rpm;
        // ceil, forgiving the rounding of a period that is a whole number of dt_s
        let ratio = period_s / dt_s;
        let steps = ((ratio * (1.0 - 1e-12)).ceil() as u64).max(1);
        let shaft_turn_rad = std::f64::consts::TAU * f64::from(q);
        Ok(Self {
            revolutions: q,
            period_s,
            steps,
            dt_s: period_s / steps as f64,
            shaft_turn_rad,
            gear_turn_rad: shaft_turn_rad * p.pinion_teeth / p.gear_teeth,
        })
    }

    /// Removes one period's rigid rotation from the state at the period's end.
    #[inline]
    pub fn unwind(&self, y: &mut State<f64>) {
        use idx::*;
        for i in [THETA1, THETA3, THETA5, THETA_P] {
            y[i] -= self.shaft_turn_rad;
        }
        for i in [THETA_G, THETA_L, THETA_R] {
            y[i] -= self.gear_turn_rad;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Simulation;

    #[test]
    fn period_of_orders() {
        let mut p = Params::default();
        let dt = Simulation::default().dt_s;
        let t = Period::of(&p, dt).unwrap();
        assert_eq!((t.revolutions, t.steps), (1, 4000));
        assert!((t.period_s - 0.04).abs() < 1e-15);
        p.fluct_order = 1.5;
        assert_eq!(Period::of(&p, dt).unwrap().revolutions, 2);
        p.fluct_order = 0.3;
        assert!(Period::of(&p, dt).is_err());
        p.fluct_order = 2.0;
        p.speed_rpm = 1234.5;
        let t = Period::of(&p, dt).unwrap();
        assert!(t.dt_s <= dt && t.dt_s * (t.steps as f64) - t.period_s < 1e-15);
        assert!(t.period_s / (t.steps - 1) as f64 > dt);
    }
}
