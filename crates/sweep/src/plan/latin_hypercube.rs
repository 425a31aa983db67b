//! The Latin-hypercube design: each variable's range cut into `samples` equal strata, each
//! stratum used once. Variable `k` sends point `i` to stratum `π_k(i)`, where `π_k` is a keyed
//! pseudo-random permutation of `0..samples` ([`Shuffle`], a Feistel network keyed from the
//! seed and `k`), and point `i` is jittered within its strata by the stream of (seed, i). A
//! point is computed from its index alone: nothing is stored, whatever `samples`.

use rand::RngExt;

use crate::study::sweep_file::{RandomDesign, Range};

use super::{interval, mix, no_vars, point_rng, spec_of, Generator, Resolved, Variable};

/// Rounds of the Feistel network (six: each half is mixed three times by splitmix64, which
/// leaves no correlation the tests of the strata can see).
const ROUNDS: u64 = 6;

/// A keyed pseudo-random permutation of `0..n` (n ≥ 1): a balanced Feistel network on the
/// smallest even number of bits `2h` (h ≥ 1) that holds `n − 1`, its round function
/// splitmix64 of the right half and a round key; a value that falls outside `0..n` is
/// enciphered again (cycle walking) until it falls inside. The network is a bijection of
/// `0..2^(2h)`, so cycle walking is one of `0..n`; `2^(2h) < 4n`, so a point takes fewer than
/// four rounds of the network on average.
#[derive(Debug, Clone, Copy)]
pub(super) struct Shuffle {
    n: u64,
    half: u32,
    key: u64,
}

impl Shuffle {
    /// The permutation of `0..n` of variable `k` of a sweep seeded `seed`.
    pub(super) fn new(n: u64, seed: u64, k: u64) -> Self {
        debug_assert!(n >= 1);
        let bits = 64 - (n - 1).leading_zeros();
        Shuffle {
            n,
            half: bits.div_ceil(2).max(1),
            key: mix(mix(seed ^ 0x1A75).wrapping_add(k)),
        }
    }

    /// One pass of the Feistel network over `0..2^(2h)`.
    fn encipher(&self, x: u64) -> u64 {
        let mask = (1u64 << self.half) - 1;
        let (mut l, mut r) = (x >> self.half, x & mask);
        for round in 0..ROUNDS {
            let f = mix(r ^ mix(self.key.wrapping_add(round))) & mask;
            (l, r) = (r, l ^ f);
        }
        (l << self.half) | r
    }

    /// The stratum `π(i)` of point `i < n`.
    pub(super) fn apply(&self, i: u64) -> u64 {
        let mut x = self.encipher(i);
        while x >= self.n {
            x = self.encipher(x);
        }
        x
    }
}

/// The Latin-hypercube design's generator, variables, size and ranges. It holds no memory per
/// point: `samples` is bounded only by the points a sweep may have.
pub(super) fn resolve(lhs: &RandomDesign<Range>) -> Result<Resolved, String> {
    if lhs.variables.0.is_empty() {
        return Err(no_vars("latin_hypercube.variables"));
    }
    let n = lhs.samples;
    if n == 0 {
        return Err(format!(
            "design.latin_hypercube.samples: 0 not allowed (allowed: 1 to {})",
            super::ABSOLUTE_MAX_POINTS
        ));
    }
    let mut variables = Vec::new();
    let mut ranges = Vec::new();
    for (name, r) in &lhs.variables.0 {
        interval("latin_hypercube variable", name, r.min, r.max)?;
        variables.push(Variable {
            spec: spec_of(name)?,
            min: r.min,
            max: r.max,
            law: "Latin hypercube strata".into(),
        });
        ranges.push((r.min, r.max));
    }
    Ok((
        "latin_hypercube",
        Generator::Lhs { n },
        variables,
        n,
        ranges,
    ))
}

/// The values at point `i` of `n`: stratum `π_k(i)` of each variable `k`'s range (the
/// [`Shuffle`] of (seed, k)), jittered within the stratum by the stream of (seed, i).
pub(super) fn point(n: u64, ranges: &[(f64, f64)], seed: u64, i: u64) -> Vec<f64> {
    let mut rng = point_rng(seed, i, 0x1A76);
    ranges
        .iter()
        .enumerate()
        .map(|(k, &(lo, hi))| {
            let u: f64 = rng.random();
            let stratum = Shuffle::new(n, seed, k as u64).apply(i);
            let s = (stratum as f64 + u) / n as f64;
            // within [lo, hi] whatever the rounding of the last stratum
            (lo + (hi - lo) * s).clamp(lo, hi)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::tests::{plan, HEAD};
    use super::Shuffle;
    use rayon::prelude::*;

    fn strata(n: u64, seed: u64, k: u64) -> Vec<u64> {
        let s = Shuffle::new(n, seed, k);
        (0..n).map(|i| s.apply(i)).collect()
    }

    #[test]
    fn each_shuffle_is_a_permutation_of_the_strata() {
        for n in [1, 2, 3, 4, 5, 7, 8, 9, 16, 17, 255, 256, 1000, 4097, 65_537] {
            for (seed, k) in [(0, 0), (7, 0), (7, 1), (u64::MAX, 3)] {
                let mut p = strata(n, seed, k);
                p.sort_unstable();
                assert!(p.iter().copied().eq(0..n), "n {n} seed {seed} k {k}");
            }
        }
        // seeded and keyed per variable: different seeds, different variables, different orders
        assert_ne!(strata(1000, 7, 0), strata(1000, 8, 0));
        assert_ne!(strata(1000, 7, 0), strata(1000, 7, 1));
        assert_eq!(strata(1000, 7, 1), strata(1000, 7, 1));
    }

    /// Spearman's rank correlation of two permutations of 0..n.
    fn rank_correlation(a: &[u64], b: &[u64]) -> f64 {
        let n = a.len() as f64;
        let d2: f64 = a
            .iter()
            .zip(b)
            .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
            .sum();
        1.0 - 6.0 * d2 / (n * (n * n - 1.0))
    }

    #[test]
    fn shuffles_are_uncorrelated_with_the_index_and_with_each_other() {
        // for independent uniform permutations the rank correlation has sd 1/sqrt(n - 1)
        // (0.01 here): 5 sd bounds
        let n = 10_000u64;
        let index: Vec<u64> = (0..n).collect();
        for seed in [1, 7, 42] {
            let a = strata(n, seed, 0);
            let b = strata(n, seed, 1);
            for (x, y) in [(&a, &index), (&b, &index), (&a, &b)] {
                let r = rank_correlation(x, y);
                assert!(r.abs() < 0.05, "seed {seed}: {r}");
            }
            // a 10 × 10 table of (index decile, stratum decile): each cell expects 100; the
            // chi-square of 81 degrees of freedom has mean 81, sd 12.7; 150 is over 5 sd
            let mut cells = [[0.0f64; 10]; 10];
            for (i, &s) in a.iter().enumerate() {
                cells[i * 10 / n as usize][(s * 10 / n) as usize] += 1.0;
            }
            let chi2: f64 = cells
                .iter()
                .flatten()
                .map(|c| (c - 100.0).powi(2) / 100.0)
                .sum();
            assert!(chi2 < 150.0, "seed {seed}: chi2 {chi2}");
            // neighbours are not kept together: the mean gap between consecutive points'
            // strata is n/3 for a uniform permutation
            let gap: f64 = a
                .windows(2)
                .map(|w| w[0].abs_diff(w[1]) as f64)
                .sum::<f64>()
                / (n - 1) as f64;
            assert!(
                (gap / (n as f64 / 3.0) - 1.0).abs() < 0.05,
                "seed {seed}: gap {gap}"
            );
        }
    }

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let p = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 50\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        for (k, (lo, hi)) in [(0.1, 0.3), (0.1, 0.2)].into_iter().enumerate() {
            let mut strata: Vec<usize> = (0..50)
                .map(|i| {
                    let x = p.point(i)[k];
                    assert!((lo..=hi).contains(&x), "{x}");
                    (((x - lo) / (hi - lo)) * 50.0).floor() as usize
                })
                .collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
    }

    #[test]
    fn the_design_is_the_same_whatever_the_threads() {
        let p = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 3000\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        let on = |threads: usize| -> Vec<Vec<f64>> {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| (0..p.points).into_par_iter().map(|i| p.point(i)).collect())
        };
        let one = on(1);
        assert_eq!(one, on(3));
        // and the same in any order of the points
        assert_eq!(one[2999], p.point(2999));
        assert_eq!(one[0], p.point(0));
    }

    #[test]
    fn sample_counts_up_to_the_point_limit_hold_no_memory() {
        // Regression: `samples: 1000000000` aborted on a 4 GB allocation of permutations,
        // 5e8 took 2 GB. Now a point is drawn from its index: a sweep at the largest size any
        // sweep may have resolves, and its last point is in its last strata's bounds.
        let text = |n: u64| {
            format!(
                "{HEAD}design:\n  latin_hypercube:\n    samples: {n}\n    variables:\n      backlash_mm: {{min: 0.1, max: 0.2}}\n      torque_nm: {{min: 10, max: 200}}\n"
            )
        };
        let n = super::super::ABSOLUTE_MAX_POINTS;
        let p = plan(&text(n)).unwrap();
        assert!(p
            .check_size(false)
            .unwrap_err()
            .contains("1000000000000 points"));
        for i in [0, 1, n / 2, n - 1] {
            let x = p.point(i);
            assert!(
                (0.1..=0.2).contains(&x[0]) && (10.0..=200.0).contains(&x[1]),
                "{x:?}"
            );
        }
        let e = plan(&text(n + 1)).unwrap_err().to_string();
        assert!(e.contains("1 to 1000000000000 points"), "{e}");
        let e = plan(&text(0)).unwrap_err().to_string();
        assert!(
            e.contains("design.latin_hypercube.samples: 0 not allowed"),
            "{e}"
        );
    }

    #[test]
    fn whole_number_parameters_are_refused_naming_the_designs_that_take_them() {
        // Regression: `pinion_teeth: {min: 9, max: 11}` panicked in plan.
        let e = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 10\n    variables:\n      pinion_teeth: {{min: 9, max: 11}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("pinion_teeth") && e.contains("whole") && e.contains("full_factorial"),
            "{e}"
        );
    }
}
