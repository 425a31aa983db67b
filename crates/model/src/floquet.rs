//! Floquet multipliers of a periodic orbit (docs/model.md §7d): the eigenvalues of the
//! monodromy matrix of the one-period map, and what they say about the orbit's stability.
//!
//! The map P integrates one period T_p and removes the rigid rotation ([`Period::unwind`]);
//! its monodromy matrix M = ∂P/∂x at an orbit point x* = P(x*) is taken by central finite
//! differences, two passes per state value (`probe_step`), in the batch lanes by the
//! steady-state solver and on one thread by [`monodromy`] (the same arithmetic); the Newton
//! steps of the solver use forward differences (one pass a column). The mesh force
//! is continuous across tooth separation (docs/model.md §5), so P is differentiable there and
//! the differences need no jump terms. η + θ1 is conserved, so one multiplier is exactly 1
//! whatever the orbit: the one nearest 1 is set aside ([`floquet_of`]).

use faer::Mat;

use crate::driveline::{Derived, State, N_STATE};
use crate::period::Period;
use crate::rk4::{rk4_step_f64, Driveline};

/// A periodic orbit is stable when its largest multiplier (the neutral one aside) is below 1
/// by more than this, unstable when above 1 by more; the forward-difference monodromy is
/// accurate to about 1e-7 on the leading multiplier \[-\].
pub const UNSTABLE_MARGIN: f64 = 1e-5;

/// A leading multiplier counts as a complex pair when its imaginary part exceeds this share of
/// its modulus \[-\] (the eigensolver returns real multipliers with an imaginary part of 0 or
/// of rounding size).
const COMPLEX_SHARE: f64 = 1e-7;

/// Finite-difference perturbation of each state value for the Jacobian of the right-hand
/// side, in its own unit: angles \[rad\], translations \[m\], rates, η \[rad\].
pub(crate) fn perturbation(i: usize) -> f64 {
    match i {
        0..=6 => 1e-7,
        7..=14 => 1e-10,
        15..=21 => 1e-5,
        22..=29 => 1e-7,
        _ => 1e-7,
    }
}

/// Finite-difference step of each state value for the monodromy of the one-period map:
/// angles and η 1e-7 rad, translations 1e-10 m, angular rates 1e-4 rad/s, translation rates
/// 1e-6 m/s — a rate step matched to its angle's through the driveline's modes (ω ≈ 1e3 rad/s
/// for the shafts, 1e4 for the bearings), large enough that the period's rounding (a few 1e-13
/// rad on angles that turn 2π a period) stays below 1e-8 of a column.
pub(crate) fn probe_step(i: usize) -> f64 {
    match i {
        0..=6 => 1e-7,
        7..=14 => 1e-10,
        15..=21 => 1e-4,
        22..=29 => 1e-6,
        _ => 1e-7,
    }
}

/// How the leading Floquet multiplier μ (the largest |μ|, the neutral one aside) sits, and so
/// which way it leaves the unit circle when a parameter moves the orbit to instability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FloquetKind {
    /// μ real and positive: it leaves through +1, a fold (saddle-node: the branch turns back,
    /// the response jumps).
    Fold,
    /// μ real and negative: it leaves through −1, a period doubling (a period-2 orbit appears).
    PeriodDoubling,
    /// μ one of a complex pair: it leaves as a pair, a Neimark–Sacker bifurcation (an invariant
    /// torus: quasi-periodic motion appears).
    NeimarkSacker,
}

impl FloquetKind {
    /// `"fold"`, `"period_doubling"` or `"neimark_sacker"`, as written in output.
    pub fn as_str(self) -> &'static str {
        match self {
            FloquetKind::Fold => "fold",
            FloquetKind::PeriodDoubling => "period_doubling",
            FloquetKind::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// The stability of a periodic orbit from its Floquet multipliers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floquet {
    /// Largest modulus |μ| of the multipliers, the neutral one of η + θ1 aside \[-\]: below 1
    /// the orbit is stable, above 1 unstable.
    pub max_abs: f64,
    /// The character of the leading multiplier.
    pub kind: FloquetKind,
}

impl Floquet {
    /// Whether the orbit is unstable: max_abs above 1 by more than [`UNSTABLE_MARGIN`].
    pub fn unstable(&self) -> bool {
        self.max_abs >= 1.0 + UNSTABLE_MARGIN
    }

    /// Whether the orbit is stable: max_abs below 1 by more than [`UNSTABLE_MARGIN`].
    pub fn stable(&self) -> bool {
        self.max_abs <= 1.0 - UNSTABLE_MARGIN
    }
}

/// The eigenvalues (re, im) of a monodromy matrix `m`, the one nearest 1 (the neutral
/// multiplier of the conserved η + θ1) removed; `None` when they cannot be computed or are
/// not finite.
pub fn multipliers(m: &Mat<f64>) -> Option<Vec<(f64, f64)>> {
    let values = m.eigenvalues().ok()?;
    let mut values: Vec<(f64, f64)> = values.iter().map(|v| (v.re, v.im)).collect();
    if values
        .iter()
        .any(|(re, im)| !re.is_finite() || !im.is_finite())
    {
        return None;
    }
    let neutral = values
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let da = (a.1 .0 - 1.0).hypot(a.1 .1);
            let db = (b.1 .0 - 1.0).hypot(b.1 .1);
            da.total_cmp(&db)
        })?
        .0;
    values.remove(neutral);
    Some(values)
}

/// The Floquet verdict of a monodromy matrix `m`: its largest multiplier modulus (the
/// neutral one aside) and that multiplier's kind; `None` when the eigenvalues cannot be
/// computed.
pub fn floquet_of(m: &Mat<f64>) -> Option<Floquet> {
    let values = multipliers(m)?;
    let &(re, im) = values
        .iter()
        .max_by(|a, b| a.0.hypot(a.1).total_cmp(&b.0.hypot(b.1)))?;
    let max_abs = re.hypot(im);
    let kind = if im.abs() > COMPLEX_SHARE * max_abs {
        FloquetKind::NeimarkSacker
    } else if re >= 0.0 {
        FloquetKind::Fold
    } else {
        FloquetKind::PeriodDoubling
    };
    Some(Floquet { max_abs, kind })
}

/// One period of the map P from `x` (t from 0, rigid rotation removed at the end), by the
/// scalar RK4 with `period`'s step: what a batch lane computes for the same start.
pub fn one_period(d: &Derived<f64>, period: &Period, x: &State<f64>) -> State<f64> {
    let sys = Driveline(d);
    let mut y = *x;
    let mut k1 = [0.0; N_STATE];
    for k in 0..period.steps {
        let t = k as f64 * period.dt_s;
        rk4_step_f64(&sys, t, period.dt_s, &mut y, &mut k1);
    }
    period.unwind(&mut y);
    y
}

/// The monodromy matrix ∂Pⁿ/∂x of `n` periods about `x` (N_STATE × N_STATE, column j the
/// response to state value j), by central differences of [`one_period`] with the probe steps
/// (`probe_step`): the matrix of the batch solver's stability verdict at the same orbit.
pub fn monodromy_of(d: &Derived<f64>, period: &Period, x: &State<f64>, n: usize) -> Mat<f64> {
    let map = |start: &State<f64>| {
        let mut y = *start;
        for _ in 0..n {
            y = one_period(d, period, &y);
        }
        y
    };
    let mut m = Mat::<f64>::zeros(N_STATE, N_STATE);
    for j in 0..N_STATE {
        let h = probe_step(j);
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += h;
        xm[j] -= h;
        let (plus, minus) = (map(&xp), map(&xm));
        for i in 0..N_STATE {
            m[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    m
}

/// [`monodromy_of`] one period: the monodromy of a period-1 orbit's verdict.
pub fn monodromy(d: &Derived<f64>, period: &Period, x: &State<f64>) -> Mat<f64> {
    monodromy_of(d, period, x, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonal monodromy with the neutral 1 and the given other multipliers.
    fn diagonal(others: &[f64]) -> Mat<f64> {
        let n = others.len() + 1;
        Mat::<f64>::from_fn(n, n, |i, j| match (i, j) {
            (0, 0) => 1.0,
            (i, j) if i == j => others[i - 1],
            _ => 0.0,
        })
    }

    #[test]
    fn the_neutral_multiplier_is_set_aside_and_the_kind_follows_the_leader() {
        let f = floquet_of(&diagonal(&[0.5, -0.9, 0.2])).unwrap();
        assert!((f.max_abs - 0.9).abs() < 1e-14);
        assert_eq!(f.kind, FloquetKind::PeriodDoubling);
        assert!(f.stable() && !f.unstable());
        let f = floquet_of(&diagonal(&[1.2, -0.9])).unwrap();
        assert!((f.max_abs - 1.2).abs() < 1e-14);
        assert_eq!(f.kind, FloquetKind::Fold);
        assert!(f.unstable());
    }

    #[test]
    fn a_rotation_block_is_a_neimark_sacker_pair() {
        // r·[[cos a, −sin a], [sin a, cos a]] has the pair r·e^{±ia}
        let (r, a) = (1.05_f64, 0.7_f64);
        let m = Mat::<f64>::from_fn(3, 3, |i, j| match (i, j) {
            (0, 0) => 1.0,
            (1, 1) | (2, 2) => r * a.cos(),
            (1, 2) => -r * a.sin(),
            (2, 1) => r * a.sin(),
            _ => 0.0,
        });
        let f = floquet_of(&m).unwrap();
        assert!((f.max_abs - r).abs() < 1e-13);
        assert_eq!(f.kind, FloquetKind::NeimarkSacker);
    }

    #[test]
    fn non_finite_monodromies_have_no_verdict() {
        let mut m = diagonal(&[0.5]);
        m[(1, 1)] = f64::NAN;
        assert!(floquet_of(&m).is_none());
    }
}
