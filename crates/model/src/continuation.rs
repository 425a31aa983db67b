//! Continuation of an orbit from one parameter set to a neighbouring one (docs/model.md §7e):
//! the start of a point's steady-state search taken from its neighbour's orbit instead of
//! the initial condition of §7, so that a speed path stays on the branch it follows.

use crate::driveline::{initial_state, Derived, State, N_DOF};

/// The start for the set `to` continued from the state `orbit` of the neighbouring set `from`
/// (both at t = 0, rigid rotation removed): the rates scaled by Ω_to/Ω_from (the Cardan
/// joints' speed ratios are proportional to the shaft speed), every other value (angles,
/// translations, η) moved by the change of the static preload between the two sets' initial
/// conditions (§7). For `from` = `to` it returns `orbit` unchanged.
pub fn continued_start(orbit: &State<f64>, from: &Derived<f64>, to: &Derived<f64>) -> State<f64> {
    let (a, b) = (initial_state(from), initial_state(to));
    let ratio = to.omega / from.omega;
    std::array::from_fn(|i| {
        if (N_DOF..2 * N_DOF).contains(&i) {
            orbit[i] * ratio
        } else {
            orbit[i] + (b[i] - a[i])
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driveline::N_STATE;
    use crate::params::Params;

    #[test]
    fn a_rigid_rotation_continues_into_the_other_sets_initial_condition() {
        let mut p = Params::default();
        let from = Derived::new(&p);
        p.speed_rpm *= 1.3;
        p.torque_nm *= 0.7;
        let to = Derived::new(&p);
        let y = continued_start(&initial_state(&from), &from, &to);
        let want = initial_state(&to);
        for i in 0..N_STATE {
            assert!(
                (y[i] - want[i]).abs() <= 1e-12 * want[i].abs().max(1e-9),
                "state {i}: {} against {}",
                y[i],
                want[i]
            );
        }
        let same = continued_start(&want, &to, &to);
        assert_eq!(same, want);
    }
}
