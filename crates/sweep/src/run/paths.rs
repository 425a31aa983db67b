//! The speed paths of a continuation sweep (docs/model.md §7e): each combination of the other
//! variables is one path of consecutive points in rising speed, and each speed's search starts
//! from its neighbour's orbit ([`continued_start`]), so that a path stays on the branch it
//! follows, as a rig's run-up and run-down do. The paths of a chunk advance together, one
//! batch call per speed step, so their points fill the SIMD lanes and the threads.

use drivesweep_model::batch::{simulate_validated_from, BatchOptions, SetOutcome, Setting};
use drivesweep_model::continuation::continued_start;
use drivesweep_model::floquet::FloquetKind;
use drivesweep_model::joints::joint_check;
use drivesweep_model::{Derived, Params, State, MEASURE_NAMES};

use super::Row;
use crate::plan::{Continuation, Paths, Plan};

/// A neighbour's measure changing by more than this factor (either way) flags a jump \[-\].
pub const JUMP_FACTOR: f64 = 1.25;

/// The measures a jump is read from: the amplitudes of the response.
pub const JUMP_MEASURES: [&str; 4] = [
    "reducer_torsion_deg",
    "mesh_force_amp_n",
    "dte_rms_m",
    "pinion_speed_fluct_rpm",
];

/// The contact-loss fraction changing by more than this between neighbours (teeth that begin
/// or stop rattling) flags a jump \[-\].
pub const JUMP_CONTACT_LOSS: f64 = 0.1;

/// A fold multiplier (real, positive) within this of +1 flags a jump: the branch is about to
/// turn back \[-\].
pub const FOLD_NEAR: f64 = 0.01;

/// The branch a row was followed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Branch {
    /// Rising speed.
    Up,
    /// Falling speed.
    Down,
}

impl Branch {
    /// `"up"` or `"down"`, the `branch` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Branch::Up => "up",
            Branch::Down => "down",
        }
    }
}

impl Branch {
    /// The speed indices `0..len` in the order this branch follows them.
    fn order(self, len: usize) -> Vec<usize> {
        match self {
            Branch::Up => (0..len).collect(),
            Branch::Down => (0..len).rev().collect(),
        }
    }
}

/// The branches a mode follows, in order.
fn branches(mode: Continuation) -> &'static [Branch] {
    match mode {
        Continuation::Up => &[Branch::Up],
        Continuation::Down => &[Branch::Down],
        Continuation::UpDown => &[Branch::Up, Branch::Down],
    }
}

/// The point ids of the rows of points `[a, b)` (whole paths) in the order they are written:
/// each path's branches in turn, each branch's points in the order it follows them.
pub fn row_points(paths: Paths, a: u64, b: u64) -> Vec<u64> {
    let mut ids = Vec::new();
    let mut start = a;
    while start < b {
        let end = (start + paths.len).min(b);
        for branch in branches(paths.mode) {
            match branch {
                Branch::Up => ids.extend(start..end),
                Branch::Down => ids.extend((start..end).rev()),
            }
        }
        start = end;
    }
    ids
}

/// Whether the step from `before` to `now` on a path is a jump: an amplitude measure changing
/// by more than [`JUMP_FACTOR`], the contact-loss fraction by more than [`JUMP_CONTACT_LOSS`],
/// or a fold multiplier within [`FOLD_NEAR`] of +1 at `now`. The reason, or `None`.
pub fn jump(before: &SetOutcome, now: &SetOutcome) -> Option<String> {
    if let Some(f) = now.info.floquet {
        if f.kind == FloquetKind::Fold && (f.max_abs - 1.0).abs() <= FOLD_NEAR {
            return Some(format!("fold multiplier {:.4} near +1", f.max_abs));
        }
    }
    let (Some(m0), Some(m1)) = (before.measures, now.measures) else {
        return None;
    };
    let (m0, m1) = (m0.to_array(), m1.to_array());
    let at = |name: &str| MEASURE_NAMES.iter().position(|n| *n == name).unwrap_or(0);
    for name in JUMP_MEASURES {
        let (x, y) = (m0[at(name)].abs(), m1[at(name)].abs());
        let ratio = x.max(y) / x.min(y);
        if x.max(y) > 0.0 && ratio > JUMP_FACTOR {
            return Some(format!("{name} {x:.4e} → {y:.4e}"));
        }
    }
    let loss = at("contact_loss_frac");
    if (m1[loss] - m0[loss]).abs() > JUMP_CONTACT_LOSS {
        return Some(format!(
            "contact_loss_frac {:.3} → {:.3}",
            m0[loss], m1[loss]
        ));
    }
    None
}

/// A row of a path and, for a jump, its reason.
pub(super) struct PathRow {
    pub row: Row,
    pub jump_reason: Option<String>,
}

/// Simulates the points `[a, b)` of a continuation sweep (whole paths) and returns their rows
/// in the order of [`row_points`].
pub(super) fn simulate_paths(plan: &Plan, paths: Paths, a: u64, b: u64) -> Vec<PathRow> {
    let len = paths.len as usize;
    let built = super::build_points(plan, a, b);
    let n_paths = built.len().div_ceil(len);
    let setting = Setting::of(&plan.simulation);
    let options = BatchOptions {
        orders: plan.orders,
        ..BatchOptions::default()
    };
    // per branch, per path, per speed index: the outcome (None: invalid)
    let mut results: Vec<Vec<Vec<Option<SetOutcome>>>> = Vec::new();
    // the orbit each path carries on with, and the set it belongs to
    let mut carry: Vec<Option<(State<f64>, Params)>> = vec![None; n_paths];
    for &branch in branches(paths.mode) {
        let order = branch.order(len);
        if paths.mode == Continuation::Down {
            carry.iter_mut().for_each(|c| *c = None);
        }
        let mut outs = vec![vec![None; len]; n_paths];
        for &k in &order {
            // the wave: speed index k of every path
            let wave: Vec<(usize, usize)> = (0..n_paths)
                .map(|p| (p, p * len + k))
                .filter(|&(_, i)| i < built.len() && built[i].2)
                .collect();
            let sets: Vec<Params> = wave.iter().map(|&(_, i)| built[i].1).collect();
            let starts: Vec<Option<State<f64>>> = wave
                .iter()
                .map(|&(p, i)| {
                    carry[p].map(|(orbit, from)| {
                        continued_start(&orbit, &Derived::new(&from), &Derived::new(&built[i].1))
                    })
                })
                .collect();
            let got = simulate_validated_from(&sets, &starts, &setting, &options);
            for (&(p, i), o) in wave.iter().zip(got) {
                if let Some(orbit) = o.orbit {
                    carry[p] = Some((orbit, built[i].1));
                }
                outs[p][k] = Some(o);
            }
        }
        results.push(outs);
    }
    let mut rows = Vec::with_capacity(built.len() * results.len());
    for p in 0..n_paths {
        for (bi, &branch) in branches(paths.mode).iter().enumerate() {
            let order = branch.order(len);
            let mut before: Option<SetOutcome> = None;
            for k in order {
                let i = p * len + k;
                if i >= built.len() {
                    continue;
                }
                let (values, params, ok) = &built[i];
                let outcome = results[bi][p][k];
                let reason = match (before, outcome) {
                    (Some(b0), Some(o)) => jump(&b0, &o),
                    _ => None,
                };
                if outcome.is_some() {
                    before = outcome;
                }
                let id = a + i as u64;
                rows.push(PathRow {
                    row: Row {
                        id,
                        values: values.clone(),
                        outcome,
                        joints: ok.then(|| joint_check(params).measures()),
                        branch: Some(branch),
                        path: Some(id / paths.len),
                        jump: Some(reason.is_some()),
                    },
                    jump_reason: reason,
                });
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_follow_each_path_up_then_down() {
        let paths = Paths {
            mode: Continuation::UpDown,
            len: 3,
        };
        assert_eq!(
            row_points(paths, 3, 9),
            [3, 4, 5, 5, 4, 3, 6, 7, 8, 8, 7, 6]
        );
        let down = Paths {
            mode: Continuation::Down,
            len: 2,
        };
        assert_eq!(row_points(down, 0, 4), [1, 0, 3, 2]);
    }
}
