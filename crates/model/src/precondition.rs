//! The preconditioner of the steady-state search (docs/model.md §7b): the monodromy matrix
//! M̃ = exp(Ā·T_p) of the driveline linearised about its rigid rotation (Ā the Jacobian of
//! [`rhs`] averaged over one period), and (I − M̃)⁻¹ with the conservation of η + θ1 in the
//! row of η; and the search's start by harmonic balance ([`harmonic`]), from an Ā of fewer
//! phases.

pub mod harmonic;

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;

use crate::driveline::{idx, rhs, Derived, State, N_STATE};
use crate::driveline::{pack_sets, rigid_rotation_rates};
use crate::floquet::perturbation;
use crate::lanes::{F64x, Lanes, SimdWidth};
use crate::period::Period;

/// Phase samples per period for the averaged Jacobian of a search that starts at the initial
/// condition of §7 (where the harmonic-balance start does not hold).
const JACOBIAN_SAMPLES: usize = 32;

/// Phase samples per shaft revolution for the averaged Jacobian of a search with a
/// harmonic-balance start (8·q a period). They average every harmonic of the Jacobian below
/// order 8 exactly (the Cardan orders 2, 4, 6, the mesh order 10 and its sidebands); 8, 16,
/// 32, 64 and 200 phases give the same contraction of the search to four digits at the
/// defaults and at shaft damping 0.005 (the spectrum of I − (I − M̃)⁻¹·(I − M) against the
/// true monodromy M; `examples/periods_study.rs`, `MONO=1`), at a quarter of the cost.
const START_JACOBIAN_SAMPLES_PER_REVOLUTION: usize = 8;

/// Ā: the Jacobian ∂f/∂y of [`rhs`], averaged over one period along the rigid rotation from `y0`
/// (the initial condition), by forward differences.
pub fn averaged_jacobian(d: &Derived<f64>, period: &Period, y0: &State<f64>) -> Mat<f64> {
    averaged_jacobian_of(d, period, y0, JACOBIAN_SAMPLES)
}

/// [`averaged_jacobian`] over `samples` phases: the 31 perturbed right-hand sides of a phase
/// evaluated four at a time in the lanes of the batch kernels where the CPU has AVX2 and FMA
/// (the lanes compute the scalar values bit for bit, so Ā is the same on every path).
fn averaged_jacobian_of(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    samples: usize,
) -> Mat<f64> {
    #[cfg(target_arch = "x86_64")]
    if SimdWidth::detect_hardware() != SimdWidth::Scalar {
        // SAFETY: the CPU has avx2 and fma (what `detect_hardware` requires of any lanes), the
        // features `jacobian_avx2` enables and `F64x<4>` needs.
        return unsafe { jacobian_avx2(d, period, y0, samples) };
    }
    jacobian::<F64x<1>>(d, period, y0, samples)
}

/// [`jacobian`] on four lanes, compiled for AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn jacobian_avx2(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    samples: usize,
) -> Mat<f64> {
    jacobian::<F64x<4>>(d, period, y0, samples)
}

/// The body of [`averaged_jacobian_of`], the right-hand side on `V`: lane l of group g
/// perturbs state value g·LANES + l.
#[inline(always)]
fn jacobian<V: Lanes>(
    d: &Derived<f64>,
    period: &Period,
    y0: &State<f64>,
    samples: usize,
) -> Mat<f64> {
    use idx::*;
    let lanes: Derived<V> = pack_sets(&[*d]);
    let rate = rigid_rotation_rates(d);
    let mut a = Mat::<f64>::zeros(N_STATE, N_STATE);
    let (mut f0, mut f1) = ([V::splat(0.0); N_STATE], [V::splat(0.0); N_STATE]);
    let weight = 1.0 / samples as f64;
    for j in 0..samples {
        let t = period.period_s * j as f64 * weight;
        let mut y = *y0;
        for i in [THETA1, THETA3, THETA5, THETA_P, THETA_G, THETA_L, THETA_R] {
            y[i] += rate[i] * t;
        }
        let base: State<V> = std::array::from_fn(|i| V::splat(y[i]));
        rhs(&lanes, V::splat(t), &base, &mut f0);
        for group in (0..N_STATE).step_by(V::LANES) {
            let mut yp = base;
            for l in 0..V::LANES {
                if let Some(v) = yp.get_mut(group + l) {
                    v.set_lane(l, y[group + l] + perturbation(group + l));
                }
            }
            rhs(&lanes, V::splat(t), &yp, &mut f1);
            for l in 0..V::LANES.min(N_STATE - group) {
                let col = group + l;
                let h = perturbation(col);
                for row in 0..N_STATE {
                    a[(row, col)] += (f1[row].lane(l) - f0[row].lane(0)) / h * weight;
                }
            }
        }
    }
    a
}

/// exp(A) by scaling and squaring with a Taylor polynomial (Moler & Van Loan, method 3):
/// A/2^s has 1-norm below 1/8, where 18 terms leave an error far below rounding.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    expm_taylor(a, 18)
}

/// exp(A) by [`expm`]'s scaling and squaring with `terms` Taylor terms.
fn expm_taylor(a: &Mat<f64>, terms: usize) -> Mat<f64> {
    let n = a.nrows();
    let norm = (0..n)
        .map(|j| (0..n).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    if !norm.is_finite() {
        // no exponential to take (and the squaring count below would saturate): a NaN
        // preconditioner makes the point diverge, identically on every path
        return Mat::<f64>::from_fn(n, n, |_, _| f64::NAN);
    }
    // at most log2(f64::MAX/0.125) ≈ 1027 squarings
    let s = if norm > 0.125 {
        (norm / 0.125).log2().ceil() as i32
    } else {
        0
    };
    let scaled = a * faer::Scale(0.5f64.powi(s));
    let mut result = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=terms {
        term = &term * &scaled * faer::Scale(1.0 / k as f64);
        result += &term;
    }
    for _ in 0..s {
        result = &result * &result;
    }
    result
}

/// Taylor terms of [`expm_balanced`]: with ‖A/2^s‖₁ ≤ 1/8 the first term left out is below
/// 0.125¹¹/11! = 2.9e-18 of ‖exp(A)‖.
const BALANCED_TERMS: usize = 10;

/// exp(A) with A first balanced: D⁻¹·A·D, D diagonal with powers of two (Parlett & Reinsch
/// 1969, "Balancing a matrix for calculation of eigenvalues and eigenvectors", Numer. Math.
/// 13), whose rows and columns then have like 1-norms, so fewer squarings reach
/// ‖·/2^s‖₁ ≤ 1/8 (15 instead of 30 for the driveline's Ā·T_p at the defaults, whose rate
/// rows are 1e8 times its angle rows), and `BALANCED_TERMS` (10) Taylor terms;
/// exp(A) = D·exp(D⁻¹·A·D)·D⁻¹, the scalings exact.
pub fn expm_balanced(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0f64; n];
    for _ in 0..32 {
        let mut changed = false;
        for i in 0..n {
            let col: f64 = (0..n).filter(|&j| j != i).map(|j| b[(j, i)].abs()).sum();
            let row: f64 = (0..n).filter(|&j| j != i).map(|j| b[(i, j)].abs()).sum();
            if col == 0.0 || row == 0.0 || !(col + row).is_finite() {
                continue;
            }
            let (mut c, mut r, mut f) = (col, row, 1.0);
            while c < r / 2.0 {
                (c, r, f) = (c * 2.0, r / 2.0, f * 2.0);
            }
            while c >= r * 2.0 {
                (c, r, f) = (c / 2.0, r * 2.0, f / 2.0);
            }
            if c + r < 0.95 * (col + row) {
                changed = true;
                d[i] *= f;
                for j in 0..n {
                    b[(j, i)] *= f;
                    b[(i, j)] /= f;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let e = expm_taylor(&b, BALANCED_TERMS);
    Mat::from_fn(n, n, |i, j| e[(i, j)] * d[i] / d[j])
}

/// The preconditioner of the quasi-Newton steps: (I − M̃)⁻¹ with the row of η replaced by the
/// conservation of η + θ1.
#[derive(Debug, Clone)]
pub struct Preconditioner {
    inv: Box<[[f64; N_STATE]; N_STATE]>,
}

impl Preconditioner {
    /// Builds the preconditioner of one parameter set from its linearisation.
    pub fn new(d: &Derived<f64>, period: &Period, y0: &State<f64>) -> Self {
        let a = averaged_jacobian(d, period, y0);
        Self::of_jacobian(&a, period)
    }

    /// The preconditioner of the averaged Jacobian `a`: (I − exp(a·T_p))⁻¹, η row replaced.
    pub fn of_jacobian(a: &Mat<f64>, period: &Period) -> Self {
        let m = expm(&(a * faer::Scale(period.period_s)));
        Self::of_monodromy(&m)
    }

    /// The preconditioner and the harmonic-balance start of the search ([`harmonic`]), both
    /// from the averaged Jacobian of 8 phases a revolution; where that start does not hold
    /// (`None`), the preconditioner of [`Preconditioner::new`] (32 phases), so that such a
    /// search takes its former path bit for bit.
    pub fn with_start(
        d: &Derived<f64>,
        period: &Period,
        y0: &State<f64>,
    ) -> (Self, Option<State<f64>>) {
        let samples = START_JACOBIAN_SAMPLES_PER_REVOLUTION * period.revolutions as usize;
        let a = averaged_jacobian_of(d, period, y0, samples);
        match harmonic::harmonic_start(d, period, y0, &a) {
            Some(start) => {
                let m = expm_balanced(&(&a * faer::Scale(period.period_s)));
                (Self::of_monodromy(&m), Some(start))
            }
            None => (Self::new(d, period, y0), None),
        }
    }

    /// (I − M)⁻¹ of a monodromy matrix `m` (N_STATE × N_STATE), with the row of η replaced
    /// by the conservation of η + θ1.
    pub fn of_monodromy(m: &Mat<f64>) -> Self {
        let mut b = Mat::<f64>::from_fn(N_STATE, N_STATE, |i, j| {
            f64::from(u8::from(i == j)) - m[(i, j)]
        });
        for j in 0..N_STATE {
            b[(idx::ETA, j)] = 0.0;
        }
        b[(idx::ETA, idx::ETA)] = 1.0;
        b[(idx::ETA, idx::THETA1)] = 1.0;
        let inv = b.partial_piv_lu().inverse();
        let mut out = Box::new([[0.0; N_STATE]; N_STATE]);
        for (i, row) in out.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = inv[(i, j)];
            }
        }
        Self { inv: out }
    }

    /// The step s = (I − M̃)⁻¹·r' for the residual r = P(x) − x, r' being r with the
    /// conservation row set to 0 (η + θ1 unchanged).
    pub fn step(&self, r: &State<f64>) -> State<f64> {
        let mut r = *r;
        r[idx::ETA] = 0.0;
        std::array::from_fn(|i| {
            let row = &self.inv[i];
            let mut s = 0.0;
            for j in 0..N_STATE {
                s += row[j] * r[j];
            }
            s
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{initial_state, Case};

    /// The balanced exponential of the driveline's Ā·T_p is the plain one within the plain
    /// one's error, at the defaults and at corners of the main job's span and damping. (Against
    /// a 40-digit mpmath exponential of the defaults' Ā·T_p the plain one is off by 2.7e-8 in
    /// this measure, its 30 squarings, and the balanced one by 2.4e-12.)
    #[test]
    fn balanced_exponential_equals_the_plain_one() {
        for (span, damping) in [(80.0, 0.04), (40.0, 0.005), (120.0, 0.075)] {
            let mut case = Case::default();
            case.set("support_span_mm", span).unwrap();
            case.set("shaft_damping_ratio", damping).unwrap();
            let d = Derived::new(&case.params);
            let period = Period::of(&case.params, case.simulation.dt_s).unwrap();
            let a =
                averaged_jacobian(&d, &period, &initial_state(&d)) * faer::Scale(period.period_s);
            let (plain, balanced) = (expm(&a), expm_balanced(&a));
            let n = N_STATE;
            // entrywise against the size of the entry's row and column, whose units differ by
            // up to 1e8 (angles against rates)
            let row = |i: usize| (0..n).map(|j| plain[(i, j)].abs()).fold(0.0, f64::max);
            let col = |j: usize| (0..n).map(|i| plain[(i, j)].abs()).fold(0.0, f64::max);
            for i in 0..n {
                for j in 0..n {
                    let scale = (row(i) * col(j)).sqrt();
                    let err = (plain[(i, j)] - balanced[(i, j)]).abs();
                    assert!(
                        err <= 1e-7 * scale,
                        "({i}, {j}): {} against {}",
                        balanced[(i, j)],
                        plain[(i, j)]
                    );
                }
            }
        }
    }
}
