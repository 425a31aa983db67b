//! Real-coded variation operators and the seeded random source.
//!
//! - Simulated binary crossover (SBX), Deb & Agrawal, *Complex Systems* 9 (1995) 115–148, in its
//!   bounded form from Deb's NSGA-II reference code (revision 1.1.6): each variable is crossed
//!   with probability 1/2, the spread factor is computed against the nearer bound so children
//!   stay inside, and the two children's values are swapped with probability 1/2.
//! - Polynomial mutation, Deb & Goyal, *Computer Science and Informatics* 26 (1996) 30–45, in the
//!   bounded form of the same reference code (the perturbation shrinks near a bound).
//!
//! Both take a distribution index `eta` (larger: children closer to their parents).

use rand_chacha::rand_core::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

/// The seeded random source of a run: ChaCha8 (rand_chacha), seeded with
/// `ChaCha8Rng::seed_from_u64`, so a seed gives the same stream on every platform.
#[derive(Debug, Clone)]
pub(crate) struct GaRng(ChaCha8Rng);

impl GaRng {
    /// A generator seeded from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `0..n` without modulo bias; `n` must be at least 1.
    pub fn below(&mut self, n: usize) -> usize {
        let n = n.max(1) as u64;
        // Reject the top partial block of the u64 range so every residue is equally likely.
        let limit = u64::MAX - (u64::MAX % n);
        loop {
            let x = self.0.next_u64();
            if x < limit {
                return (x % n) as usize;
            }
        }
    }

    /// A fair coin.
    pub fn coin(&mut self) -> bool {
        self.0.next_u64() >> 63 == 1
    }

    /// Two distinct indices in `0..n` (`n >= 2`).
    pub fn two_distinct(&mut self, n: usize) -> (usize, usize) {
        let a = self.below(n);
        let mut b = self.below(n - 1);
        if b >= a {
            b += 1;
        }
        (a, b)
    }
}

/// A candidate drawn uniformly within the bounds.
pub(crate) fn random_candidate(bounds: &[(f64, f64)], rng: &mut GaRng) -> Vec<f64> {
    bounds
        .iter()
        .map(|&(lo, hi)| (lo + rng.uniform() * (hi - lo)).clamp(lo, hi))
        .collect()
}

/// Bounded SBX of two parents into two children. With probability `1 - probability` the
/// children are copies of the parents.
pub(crate) fn sbx(
    parent1: &[f64],
    parent2: &[f64],
    bounds: &[(f64, f64)],
    eta: f64,
    probability: f64,
    rng: &mut GaRng,
) -> (Vec<f64>, Vec<f64>) {
    let mut child1 = parent1.to_vec();
    let mut child2 = parent2.to_vec();
    if rng.uniform() >= probability {
        return (child1, child2);
    }
    let exponent = 1.0 / (eta + 1.0);
    for (i, &(lo, hi)) in bounds.iter().enumerate() {
        if !rng.coin() {
            continue;
        }
        let (x1, x2) = (parent1[i], parent2[i]);
        if (x1 - x2).abs() <= 1e-14 {
            continue;
        }
        let (y1, y2) = if x1 < x2 { (x1, x2) } else { (x2, x1) };
        let u = rng.uniform();
        let spread = |beta: f64| -> f64 {
            let alpha = 2.0 - beta.powf(-(eta + 1.0));
            if u <= 1.0 / alpha {
                (u * alpha).powf(exponent)
            } else {
                (1.0 / (2.0 - u * alpha)).powf(exponent)
            }
        };
        let betaq_low = spread(1.0 + 2.0 * (y1 - lo) / (y2 - y1));
        let c1 = 0.5 * ((y1 + y2) - betaq_low * (y2 - y1));
        let betaq_high = spread(1.0 + 2.0 * (hi - y2) / (y2 - y1));
        let c2 = 0.5 * ((y1 + y2) + betaq_high * (y2 - y1));
        let (c1, c2) = (clamp_finite(c1, lo, hi), clamp_finite(c2, lo, hi));
        if rng.coin() {
            child1[i] = c2;
            child2[i] = c1;
        } else {
            child1[i] = c1;
            child2[i] = c2;
        }
    }
    (child1, child2)
}

/// Bounded polynomial mutation of one variable `x` in `[lo, hi]`.
pub(crate) fn mutate_variable(x: f64, lo: f64, hi: f64, eta: f64, rng: &mut GaRng) -> f64 {
    let range = hi - lo;
    let delta1 = (x - lo) / range;
    let delta2 = (hi - x) / range;
    let u = rng.uniform();
    let power = 1.0 / (eta + 1.0);
    let deltaq = if u < 0.5 {
        let xy = 1.0 - delta1;
        let val = 2.0 * u + (1.0 - 2.0 * u) * xy.powf(eta + 1.0);
        val.powf(power) - 1.0
    } else {
        let xy = 1.0 - delta2;
        let val = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * xy.powf(eta + 1.0);
        1.0 - val.powf(power)
    };
    clamp_finite(x + deltaq * range, lo, hi)
}

/// Polynomial mutation of a candidate: each variable mutated with `probability`. With
/// `at_least_one`, one variable drawn at random is mutated if the draws chose none.
pub(crate) fn polynomial_mutation(
    candidate: &mut [f64],
    bounds: &[(f64, f64)],
    eta: f64,
    probability: f64,
    at_least_one: bool,
    rng: &mut GaRng,
) {
    let mut mutated = false;
    for (x, &(lo, hi)) in candidate.iter_mut().zip(bounds) {
        if rng.uniform() < probability {
            *x = mutate_variable(*x, lo, hi, eta, rng);
            mutated = true;
        }
    }
    if at_least_one && !mutated {
        let i = rng.below(bounds.len());
        let (lo, hi) = bounds[i];
        candidate[i] = mutate_variable(candidate[i], lo, hi, eta, rng);
    }
}

/// `x` clamped to `[lo, hi]`; a non-finite `x` (not expected, but cheap to guard) becomes the
/// midpoint.
fn clamp_finite(x: f64, lo: f64, hi: f64) -> f64 {
    if x.is_finite() {
        x.clamp(lo, hi)
    } else {
        0.5 * (lo + hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_in_unit_interval_and_below_in_range() {
        let mut rng = GaRng::new(7);
        for _ in 0..10_000 {
            let u = rng.uniform();
            assert!((0.0..1.0).contains(&u));
            assert!(rng.below(3) < 3);
            let (a, b) = rng.two_distinct(2);
            assert_ne!(a, b);
        }
    }

    #[test]
    fn sbx_and_mutation_stay_within_bounds() {
        let bounds = [(-1.0, 1.0), (0.0, 1e-3), (10.0, 20.0)];
        let mut rng = GaRng::new(1);
        for _ in 0..5_000 {
            let p1 = random_candidate(&bounds, &mut rng);
            let p2 = random_candidate(&bounds, &mut rng);
            let (mut c1, c2) = sbx(&p1, &p2, &bounds, 2.0, 1.0, &mut rng);
            polynomial_mutation(&mut c1, &bounds, 5.0, 1.0, true, &mut rng);
            for c in [&c1, &c2] {
                for (x, &(lo, hi)) in c.iter().zip(&bounds) {
                    assert!(*x >= lo && *x <= hi, "{x} outside [{lo}, {hi}]");
                }
            }
        }
    }

    #[test]
    fn sbx_preserves_the_parents_mean_when_not_clamped() {
        // SBX is symmetric about the parents' midpoint: away from the bounds, c1 + c2 = p1 + p2.
        let bounds = [(-1e6, 1e6)];
        let mut rng = GaRng::new(3);
        for _ in 0..1_000 {
            let (c1, c2) = sbx(&[1.0], &[2.0], &bounds, 15.0, 1.0, &mut rng);
            assert!((c1[0] + c2[0] - 3.0).abs() < 1e-9);
        }
    }
}
