//! Criterion benchmark of the eigenvalues of one 31×31 non-symmetric monodromy matrix, the
//! work the Floquet multipliers of every orbit add per point (docs/model.md §7b,
//! "Stability"): faer's `Mat::eigenvalues` (heap, dynamic size) against nalgebra's
//! `SMatrix<f64, 31, 31>::complex_eigenvalues` (stack, Schur decomposition, fixed size).
//!
//! The matrices are real ones of the default point: `orbit`, the engine's forward-difference
//! monodromy at the period-1 orbit the batch finds (`floquet::monodromy` at
//! `SetOutcome::orbit`), and `averaged`, M̃ = exp(Ā·T_p), the averaged-Jacobian monodromy the
//! steady-state search is preconditioned with (`steady::averaged_jacobian`, `steady::expm`).
//! Before timing, both solvers' eigenvalues are checked to agree to 1e-9 (matched one to
//! one). The orbit's matrix is timed as S⁻¹·M·S ([`scaled`]): as the engine hands it over,
//! with entries from about 1e-6 to 1e7 (mixed units), neither solver balances it, and each
//! is 5e-9 from the eigenvalues of the scaled matrix (on which they agree to 2e-14), so the
//! two agree only to 6e-9 there.
//!
//! Run: `cargo bench -p drivesweep-model --bench eigen`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use drivesweep_model::batch::{simulate_batch, BatchOptions};
use drivesweep_model::floquet::monodromy;
use drivesweep_model::steady::{averaged_jacobian, expm};
use drivesweep_model::{initial_state, Derived, Params, Period, Simulation, N_STATE};
use faer::Mat;
use nalgebra::SMatrix;

/// The 31×31 matrix type on the stack.
type Stack = SMatrix<f64, N_STATE, N_STATE>;

/// The default point's monodromies: at its orbit (scaled, see [`scaled`]), and the averaged
/// exp(Ā·T_p) as it is.
fn monodromies() -> [(&'static str, Mat<f64>); 2] {
    let p = Params::default();
    let sim = Simulation::default();
    let d = Derived::new(&p);
    let period = Period::of(&p, sim.dt_s).expect("the default set has a period");
    let outcome = simulate_batch(&[p], &sim, &BatchOptions::default()).expect("valid")[0];
    let orbit = outcome.orbit.expect("the default point reaches its orbit");
    let a = averaged_jacobian(&d, &period, &initial_state(&d));
    [
        ("orbit", scaled(&monodromy(&d, &period, &orbit))),
        ("averaged", expm(&(&a * faer::Scale(period.period_s)))),
    ]
}

/// S⁻¹·M·S, S = diag of the state values' typical sizes (the engine's weighted norm: angles
/// and η 1e-6 rad, translations 1e-9 m, angular rates 1e-3 rad/s, translation rates
/// 1e-6 m/s): the same eigenvalues, entries of one scale.
fn scaled(m: &Mat<f64>) -> Mat<f64> {
    let typical = |i: usize| match i {
        0..=6 | 30 => 1e-6,
        7..=14 => 1e-9,
        15..=21 => 1e-3,
        _ => 1e-6,
    };
    Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| m[(i, j)] * typical(j) / typical(i))
}

/// (re, im) of faer's eigenvalues.
fn faer_eigenvalues(m: &Mat<f64>) -> Vec<(f64, f64)> {
    m.eigenvalues()
        .expect("faer's eigenvalues")
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// (re, im) of nalgebra's eigenvalues.
fn nalgebra_eigenvalues(m: &Stack) -> Vec<(f64, f64)> {
    m.complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// The largest distance between two sets of eigenvalues matched one to one (greedily, the
/// closest remaining pair first).
fn set_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    assert_eq!(a.len(), b.len());
    let (mut used_a, mut used_b) = (vec![false; a.len()], vec![false; b.len()]);
    let mut worst = 0.0f64;
    for _ in 0..a.len() {
        let mut best = (0, 0, f64::INFINITY);
        for i in (0..a.len()).filter(|&i| !used_a[i]) {
            for j in (0..b.len()).filter(|&j| !used_b[j]) {
                let d = (a[i].0 - b[j].0).hypot(a[i].1 - b[j].1);
                if d < best.2 {
                    best = (i, j, d);
                }
            }
        }
        used_a[best.0] = true;
        used_b[best.1] = true;
        worst = worst.max(best.2);
    }
    worst
}

fn eigenvalues(c: &mut Criterion) {
    let mut group = c.benchmark_group("eigenvalues_31");
    for (name, m) in monodromies() {
        let stack = Stack::from_fn(|i, j| m[(i, j)]);
        let (f, n) = (faer_eigenvalues(&m), nalgebra_eigenvalues(&stack));
        let gap = set_distance(&f, &n);
        let largest = f.iter().map(|z| z.0.hypot(z.1)).fold(0.0, f64::max);
        eprintln!("eigen {name}: faer and nalgebra agree to {gap:.1e} (largest |μ| {largest:.6})");
        assert!(
            gap <= 1e-9,
            "{name}: faer and nalgebra disagree by {gap:e} on the same matrix"
        );
        group.bench_function(format!("faer/{name}"), |b| {
            b.iter(|| black_box(&m).eigenvalues().expect("faer's eigenvalues"))
        });
        group.bench_function(format!("nalgebra_stack/{name}"), |b| {
            b.iter(|| black_box(&stack).complex_eigenvalues())
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    targets = eigenvalues
}
criterion_main!(benches);
