//! The 0-1 test for chaos on a scalar time series: is a motion that does not settle regular
//! (periodic, quasi-periodic) or chaotic?
//!
//! The module also keeps the Poincaré sections of the periodic search, where period-n orbits
//! are recognised (docs/model.md §7c), and the weighted state norm the
//! search measures residuals in ([`weighted_norm`]).
//!
//! Gottwald and Melbourne's test in its modified form with the correlation method
//! (G. A. Gottwald, I. Melbourne, "On the implementation of the 0-1 test for chaos",
//! *SIAM J. Appl. Dyn. Syst.* 8 (2009) 129–145, §3). From samples φ(j), j = 1 … N (one
//! observable of the Poincaré samples, one per period), and a frequency c:
//!
//!   p_c(n) = Σ_{j=1}^{n} φ(j)·cos(j·c),        q_c(n) = Σ_{j=1}^{n} φ(j)·sin(j·c)
//!
//! The translation variables (p_c, q_c) stay bounded for regular motion and behave like a
//! Brownian motion for chaotic motion. Their mean-square displacement, for n = 1 … n_cut with
//! n_cut = N/3 (the paper's N/10 is for series of thousands of samples; see below),
//!
//!   M_c(n) = 1/(N − n) · Σ_{j=1}^{N−n} [p_c(j+n) − p_c(j)]² + [q_c(j+n) − q_c(j)]²,
//!
//! loses its oscillatory term V_osc = (Eφ)²·(1 − cos n·c)/(1 − cos c) (the modified
//! displacement D_c(n) = M_c(n) − V_osc): here the sample mean is removed from φ first, which
//! takes the mean's whole contribution out of M_c, its cross terms with the fluctuation too,
//! so D_c = M_c of the centred series. K_c is the correlation coefficient of the vectors
//! (1, 2, …, n_cut) and (D_c(1), …, D_c(n_cut)); K is the median of K_c over a fixed set of
//! 100 frequencies c evenly spread in (π/5, 4π/5) (the paper draws them at random there:
//! fixed ones make K reproducible; the median discards the few c resonant with a frequency
//! of the motion, where regular data too give K_c ≈ 1).
//!
//! K ≈ 0 means regular motion (bounded displacement: periodic or quasi-periodic), K ≈ 1
//! chaotic motion (displacement growing linearly in n). The solver reads K ≥ 0.5 as chaotic
//! and K ≤ 0.2 as regular; between them nothing is decided.
//!
//! **Why n_cut = N/3.** For regular motion D_c(n) oscillates in n at the distance of c from
//! the nearest frequency of the motion; it looks like growth, K_c ≈ 1, whenever that distance
//! is below about π/n_cut. The lag range, not N, therefore sets how close to a frequency c may
//! come, and a motion of period P (frequencies 2πm/P) or an invariant circle of small rotation
//! number leaves most c that close unless n_cut is a few times P. With the paper's N/10, a
//! series of the solver's 192 samples (19 lags) calls half of all period-2…16 cycles and a
//! quarter of random invariant circles chaotic (K up to 0.98; the test's own period-11
//! sequence 0.63, the circle ω = 0.1555 0.72); N/10 needs N ≈ 500–800 to separate them.
//! N/3 (64 lags at N = 192) separates the same families with no regular series above
//! K = 0.24, and changes nothing for chaotic ones (K ≥ 0.98 for Hénon, tent and logistic maps
//! at N = 128–256): their D_c(n) grows linearly at every lag, and M_c at lag N/3 is still a
//! mean over 2N/3 windows.

use std::f64::consts::PI;

use crate::driveline::{idx, State, N_DOF};

/// Fewest samples [`zero_one_k`] accepts: below 64 the lag range (21 lags at 64 samples) is
/// too short for the correlation to separate regular from chaotic motion.
pub const MIN_SAMPLES: usize = 64;

/// The lag range of the mean-square displacement is n = 1 … N/`LAG_RANGE_DIVISOR` (module
/// docs: why 3 and not the paper's 10).
pub const LAG_RANGE_DIVISOR: usize = 3;

/// Number of frequencies c whose K_c the median runs over.
pub const N_FREQUENCIES: usize = 100;

/// K at or above which the solver calls a motion chaotic \[-\].
pub const CHAOTIC_K: f64 = 0.5;

/// K at or below which the solver calls a motion regular \[-\].
pub const REGULAR_K: f64 = 0.2;

/// The 0-1 test for chaos (Gottwald & Melbourne 2009, modified test, correlation method) on
/// the series `samples`, one sample per period of the forcing (Poincaré samples), taken on
/// the motion's attractor (transient discarded).
///
/// Returns K \[-\], the median over 100 fixed frequencies c in (π/5, 4π/5) of the
/// correlation between the lag n = 1 … N/3 and the mean-square displacement D_c(n) of the
/// translation variables (module docs). K is about 0 for regular motion (periodic,
/// quasi-periodic) and about 1 for chaotic motion, within [−1, 1] in any case; the solver
/// reads K ≥ [`CHAOTIC_K`] (0.5) as chaotic and K ≤ [`REGULAR_K`] (0.2) as regular.
///
/// `None` when the test cannot say: fewer than [`MIN_SAMPLES`] (64) samples, a sample that
/// is not finite, or a constant series (a fixed point: every sample within 1e-12·max|sample|
/// of the mean). The cost is O(N²/3) per frequency: about 1 M multiply-adds
/// for the 100 frequencies at N = 192, a millisecond.
pub fn zero_one_k(samples: &[f64]) -> Option<f64> {
    let n_samples = samples.len();
    if n_samples < MIN_SAMPLES || samples.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let mean = samples.iter().sum::<f64>() / n_samples as f64;
    let scale = samples.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let spread = samples.iter().fold(0.0_f64, |m, x| m.max((x - mean).abs()));
    if spread <= 1e-12 * scale || spread == 0.0 {
        return None;
    }
    // Centred and scaled to order one (K does not depend on the scale).
    let phi: Vec<f64> = samples.iter().map(|x| (x - mean) / spread).collect();
    let n_cut = n_samples / LAG_RANGE_DIVISOR;

    let mut p = vec![0.0; n_samples + 1];
    let mut q = vec![0.0; n_samples + 1];
    let mut displacement = vec![0.0; n_cut];
    let mut k_values = Vec::with_capacity(N_FREQUENCIES);
    for i in 0..N_FREQUENCIES {
        let c = frequency(i);
        translation_variables(&phi, c, &mut p, &mut q);
        for (lag, d) in (1..=n_cut).zip(displacement.iter_mut()) {
            *d = mean_square_displacement(&p, &q, lag);
        }
        if let Some(k_c) = lag_correlation(&displacement) {
            k_values.push(k_c);
        }
    }
    median(&mut k_values)
}

/// The i-th of the [`N_FREQUENCIES`] fixed frequencies c \[rad per sample\]: the midpoints
/// of 100 equal parts of (π/5, 4π/5).
fn frequency(i: usize) -> f64 {
    let (lo, hi) = (PI / 5.0, 4.0 * PI / 5.0);
    lo + (i as f64 + 0.5) * (hi - lo) / N_FREQUENCIES as f64
}

/// Fills p\[n\], q\[n\] (n = 0 … N, p\[0\] = q\[0\] = 0) with the translation variables of
/// `phi` at frequency `c`. The angle j·c is formed afresh for every j, so no rounding builds
/// up along the series.
fn translation_variables(phi: &[f64], c: f64, p: &mut [f64], q: &mut [f64]) {
    let (mut sum_p, mut sum_q) = (0.0, 0.0);
    p[0] = 0.0;
    q[0] = 0.0;
    for (j, &x) in phi.iter().enumerate() {
        let (s, co) = ((j + 1) as f64 * c).sin_cos();
        sum_p += x * co;
        sum_q += x * s;
        p[j + 1] = sum_p;
        q[j + 1] = sum_q;
    }
}

/// M_c(lag) of the centred series: the mean over j = 1 … N − lag of the squared distance
/// the translation variables move in `lag` steps.
fn mean_square_displacement(p: &[f64], q: &[f64], lag: usize) -> f64 {
    let n = p.len() - 1;
    let count = n - lag;
    let sum: f64 = (1..=count)
        .map(|j| {
            let dp = p[j + lag] - p[j];
            let dq = q[j + lag] - q[j];
            dp * dp + dq * dq
        })
        .sum();
    sum / count as f64
}

/// The correlation coefficient of (1, 2, …, n) with `values` (n = its length); `None` when
/// `values` is constant, where it is undefined.
fn lag_correlation(values: &[f64]) -> Option<f64> {
    let n = values.len() as f64;
    let mean_lag = (n + 1.0) / 2.0;
    let mean_value = values.iter().sum::<f64>() / n;
    let (mut cov, mut var_lag, mut var_value) = (0.0, 0.0, 0.0);
    for (i, &v) in values.iter().enumerate() {
        let dl = (i + 1) as f64 - mean_lag;
        let dv = v - mean_value;
        cov += dl * dv;
        var_lag += dl * dl;
        var_value += dv * dv;
    }
    let k = cov / (var_lag * var_value).sqrt();
    k.is_finite().then_some(k)
}

/// The median of `values` (the mean of the middle two for an even count); `None` if empty.
fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let mid = values.len() / 2;
    Some(if values.len() % 2 == 1 {
        values[mid]
    } else {
        0.5 * (values[mid - 1] + values[mid])
    })
}

// ---------------------------------------------------------------------------------------------
// Poincaré sections of the periodic search: period-n orbits (docs/model.md §7c)
// ---------------------------------------------------------------------------------------------

/// Largest period multiple n of a subharmonic orbit the solver looks for \[shaft periods T_p\].
pub const MAX_PERIOD_MULTIPLE: usize = 16;

/// A period-n orbit is recognised when ‖x_k − x_(k−n)‖ is at most this fraction of the
/// orbit's spread max_m ‖x_k − x_(k−m)‖, at two successive sections \[-\].
pub const PERIOD_MATCH: f64 = 1e-3;

/// Most Poincaré samples a point reports ([`Poincare`]).
pub const MAX_POINCARE: usize = 32;

/// A point's Poincaré samples: θP' − Ω, the pinion speed less the rigid shaft speed, at the
/// start of each shaft period of its final motion \[rad/s\] — 1 for a period-1 orbit, n for a
/// period-n orbit, up to [`MAX_POINCARE`] (the latest) for motion that does not repeat; none
/// in the fixed mode and for a point that diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poincare {
    len: u8,
    values: [f64; MAX_POINCARE],
}

impl Default for Poincare {
    fn default() -> Self {
        Self {
            len: 0,
            values: [0.0; MAX_POINCARE],
        }
    }
}

impl Poincare {
    /// The latest [`MAX_POINCARE`] (at most) of `samples` \[rad/s\].
    pub fn of(samples: &[f64]) -> Self {
        let tail = &samples[samples.len().saturating_sub(MAX_POINCARE)..];
        let mut p = Self::default();
        p.values[..tail.len()].copy_from_slice(tail);
        p.len = tail.len() as u8;
        p
    }

    /// The samples, oldest first \[rad/s\].
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..usize::from(self.len)]
    }
}

/// The Poincaré sections of the plain search: the last states at whole periods, for the
/// period-n test, and one observable per period for the 0-1 test.
#[derive(Debug, Clone, Default)]
pub(crate) struct Sections {
    /// The last 2·MAX_PERIOD_MULTIPLE + 1 section states, oldest first.
    states: std::collections::VecDeque<State<f64>>,
    /// θP' at each plain section \[rad/s\].
    pub(crate) observable: Vec<f64>,
}

impl Sections {
    pub(crate) fn push(&mut self, y: &State<f64>) {
        if self.states.len() == 2 * MAX_PERIOD_MULTIPLE + 1 {
            self.states.pop_front();
        }
        self.states.push_back(*y);
        self.observable.push(y[idx::THETA_P + N_DOF]);
    }

    /// ‖x_(k−lag) − x_(k−lag−m)‖ for m = 1 … MAX_PERIOD_MULTIPLE (index m − 1), k the latest.
    fn distances(&self, lag: usize) -> Option<[f64; MAX_PERIOD_MULTIPLE]> {
        let len = self.states.len();
        if len < MAX_PERIOD_MULTIPLE + 1 + lag {
            return None;
        }
        let k = len - 1 - lag;
        Some(std::array::from_fn(|i| {
            let (a, b) = (&self.states[k], &self.states[k - i - 1]);
            weighted_norm(&std::array::from_fn(|j| a[j] - b[j]))
        }))
    }

    /// The smallest divisor m of `n` whose sections repeat as closely as those n apart (to 10×
    /// or to rounding level): the period of an orbit settled in windows of n periods.
    pub(crate) fn exact_period(&self, n: usize) -> usize {
        let Some(now) = self.distances(0) else {
            return n;
        };
        let level = (10.0 * now[n - 1]).max(RESIDUAL_FLOOR);
        (1..n)
            .find(|&m| n.is_multiple_of(m) && now[m - 1] <= level)
            .unwrap_or(n)
    }

    /// The smallest n ≥ 2 whose sections repeat (see [`PERIOD_MATCH`]) at the last two
    /// sections, if any.
    pub(crate) fn period_multiple(&self) -> Option<usize> {
        let now = self.distances(0)?;
        let before = self.distances(1)?;
        let spread = now.iter().chain(&before).copied().fold(0.0, f64::max);
        if spread.is_nan() || spread <= 0.0 {
            return None;
        }
        // n = 1 is the ordinary orbit, settled by the windows' own estimate
        if now[0] <= PERIOD_MATCH * spread {
            return None;
        }
        (2..=MAX_PERIOD_MULTIPLE).find(|&n| {
            now[n - 1] <= PERIOD_MATCH * spread && before[n - 1] <= PERIOD_MATCH * spread
        })
    }
}

/// Weighted norm of a residual or step at the level of the integration's rounding (about
/// 1e-10 rad, 1e-13 m): below it a step need not shrink further \[-\].
pub const RESIDUAL_FLOOR: f64 = 1e-4;

/// The norm of a state difference with each value scaled by a typical amplitude of its kind:
/// angles 1e-6 rad, translations 1e-9 m, angular rates 1e-3 rad/s, translation rates 1e-6 m/s.
pub fn weighted_norm(r: &State<f64>) -> f64 {
    r.iter()
        .enumerate()
        .map(|(i, v)| {
            let scale = match i {
                0..=6 | 30 => 1e-6,
                7..=14 => 1e-9,
                15..=21 => 1e-3,
                _ => 1e-6,
            };
            (v / scale) * (v / scale)
        })
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The logistic map x ← r·x·(1 − x), `n` samples after 200 discarded.
    fn logistic(r: f64, x0: f64, n: usize) -> Vec<f64> {
        let mut x = x0;
        for _ in 0..200 {
            x = r * x * (1.0 - x);
        }
        (0..n)
            .map(|_| {
                x = r * x * (1.0 - x);
                x
            })
            .collect()
    }

    /// The Hénon map (a = 1.4, b = 0.3), its x, `n` samples after 200 discarded.
    fn henon(x0: f64, y0: f64, n: usize) -> Vec<f64> {
        let (mut x, mut y) = (x0, y0);
        let mut step = || {
            let x_new = 1.0 - 1.4 * x * x + y;
            y = 0.3 * x;
            x = x_new;
            x
        };
        for _ in 0..200 {
            step();
        }
        (0..n).map(|_| step()).collect()
    }

    /// A period-`period` sequence: the values of one period from a fixed irregular pattern.
    fn periodic(period: usize, n: usize, seed: f64) -> Vec<f64> {
        let cycle: Vec<f64> = (0..period)
            .map(|i| ((i as f64 + 1.0) * (1.7 + seed)).sin() * 3.0 + (i as f64).sqrt())
            .collect();
        (0..n).map(|k| cycle[k % period]).collect()
    }

    /// A quasi-periodic sequence on an invariant circle with rotation number ω.
    fn quasi_periodic(omega: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let a = 2.0 * PI * omega * k as f64;
                a.cos() + 0.3 * (2.0 * a + 1.0).cos()
            })
            .collect()
    }

    /// A spiral decaying onto a fixed point: x_k = r^k·cos(w·k).
    fn spiral(r: f64, w: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| r.powi(k as i32) * (w * k as f64).cos())
            .collect()
    }

    const N: usize = 192;

    #[test]
    fn logistic_map_at_r_4_is_chaotic() {
        let k = zero_one_k(&logistic(4.0, 0.3, N)).unwrap();
        assert!(k > 0.8, "K = {k}");
    }

    #[test]
    fn henon_map_is_chaotic() {
        let k = zero_one_k(&henon(0.1, 0.1, N)).unwrap();
        assert!(k > 0.8, "K = {k}");
    }

    #[test]
    fn periodic_sequences_are_regular() {
        for period in [3, 11] {
            let k = zero_one_k(&periodic(period, N, 0.0)).unwrap();
            assert!(k < REGULAR_K, "period {period}: K = {k}");
        }
    }

    #[test]
    fn quasi_periodic_sequences_are_regular() {
        for omega in [0.1555, (5.0_f64.sqrt() - 1.0) / 2.0] {
            let k = zero_one_k(&quasi_periodic(omega, N)).unwrap();
            assert!(k < REGULAR_K, "omega {omega}: K = {k}");
        }
    }

    #[test]
    fn slowly_decaying_spiral_is_regular() {
        let k = zero_one_k(&spiral(0.966, 0.5, N)).unwrap();
        assert!(k < REGULAR_K, "K = {k}");
    }

    /// A xorshift64 generator: the families below are the same on every run.
    struct Xorshift(u64);

    impl Xorshift {
        /// A uniform number in [0, 1).
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Counts of K ≥ CHAOTIC_K and K ≤ REGULAR_K over `series`.
    fn verdicts(series: impl Iterator<Item = Vec<f64>>) -> (usize, usize) {
        series.fold((0, 0), |(chaotic, regular), x| {
            let k = zero_one_k(&x).unwrap();
            (
                chaotic + usize::from(k >= CHAOTIC_K),
                regular + usize::from(k <= REGULAR_K),
            )
        })
    }

    /// Families of 100 random members at the solver's N = 192: chaotic maps all K ≥ 0.5,
    /// random period-2…16 cycles and invariant circles never K ≥ 0.5; the circles all and the
    /// cycles at least 80 % (87 here; the rest undecided) K ≤ 0.2. With the paper's lag range
    /// N/10 half the cycles and a quarter of the circles read chaotic.
    #[test]
    fn families_separate_at_192_samples() {
        let mut rng = Xorshift(0x9E37_79B9_7F4A_7C15);
        let henon_runs: Vec<_> = (0..100)
            .map(|_| henon(0.2 * rng.uniform(), 0.2 * rng.uniform(), N))
            .collect();
        assert_eq!(verdicts(henon_runs.into_iter()), (100, 0));
        let tent_runs: Vec<_> = (0..100)
            .map(|_| {
                let mut x = 0.1 + 0.8 * rng.uniform();
                (0..N + 100)
                    .map(|_| {
                        x = 1.99 * x.min(1.0 - x);
                        x
                    })
                    .skip(100)
                    .collect()
            })
            .collect();
        assert_eq!(verdicts(tent_runs.into_iter()), (100, 0));
        let cycles: Vec<Vec<f64>> = (0..100)
            .map(|_| {
                let period = 2 + (15.0 * rng.uniform()) as usize;
                let cycle: Vec<f64> = (0..period).map(|_| rng.uniform()).collect();
                (0..N).map(|k| cycle[k % period]).collect()
            })
            .collect();
        let (chaotic, regular) = verdicts(cycles.into_iter());
        assert!(
            chaotic == 0 && regular >= 80,
            "cycles: {chaotic} chaotic, {regular} regular"
        );
        let circles: Vec<Vec<f64>> = (0..100)
            .map(|_| {
                let omega = 0.02 + 0.46 * rng.uniform();
                let (phase, a2) = (6.3 * rng.uniform(), rng.uniform());
                (0..N)
                    .map(|k| {
                        let a = 2.0 * PI * omega * k as f64 + phase;
                        a.cos() + a2 * (2.0 * a + 1.0).cos() + 0.2 * a2 * (3.0 * a).sin()
                    })
                    .collect()
            })
            .collect();
        assert_eq!(verdicts(circles.into_iter()), (0, 100));
    }

    #[test]
    fn too_few_or_constant_samples_give_none() {
        assert_eq!(zero_one_k(&logistic(4.0, 0.3, MIN_SAMPLES - 1)), None);
        assert!(zero_one_k(&logistic(4.0, 0.3, MIN_SAMPLES)).is_some());
        assert_eq!(zero_one_k(&[2.5; N]), None);
        assert_eq!(zero_one_k(&[0.0; N]), None);
        let mut with_nan = logistic(4.0, 0.3, N);
        with_nan[7] = f64::NAN;
        assert_eq!(zero_one_k(&with_nan), None);
    }

    #[test]
    fn k_is_independent_of_offset_and_scale() {
        let x = henon(0.1, 0.1, N);
        let y: Vec<f64> = x.iter().map(|v| 1e3 + 1e-2 * v).collect();
        let (kx, ky) = (zero_one_k(&x).unwrap(), zero_one_k(&y).unwrap());
        assert!((kx - ky).abs() < 1e-6, "{kx} vs {ky}");
    }
}
