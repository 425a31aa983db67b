//! Prints the initial state and the right-hand side there, for comparison with the
//! independent reference (`tools/reference/model.py --initial-rhs`).
use drivesweep_model::{initial_state, rhs, Derived, Params, N_STATE};
fn main() {
    let p = Params::default();
    let d = Derived::new(&p);
    let y = initial_state(&d);
    let mut dy = [0.0; N_STATE];
    rhs(&d, 0.0, &y, &mut dy);
    println!("{{\"state\": {:?}, \"derivative\": {:?}}}", y, dy);
}
