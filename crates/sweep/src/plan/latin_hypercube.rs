//! The Latin-hypercube design: each variable's range cut into `samples` equal strata, each
//! stratum used once. Each variable has a permutation of the strata shuffled once from the
//! seed; point `i` takes stratum `perm[i]` of each variable, jittered within it by the
//! stream of (seed, i).

use std::sync::{Arc, OnceLock};

use rand::RngExt;

use crate::study::sweep_file::{RandomDesign, Range};

use super::{
    interval, no_vars, point_rng, spec_of, Generator, Resolved, Variable, MAX_DESIGN_BYTES,
};

/// The strata permutations, one per variable, drawn on first use: resolving a plan (and
/// refusing it for its size) never allocates them.
pub(super) type Strata = Arc<OnceLock<Vec<Vec<u32>>>>;

/// The Latin-hypercube design's generator, variables, size and ranges. Its memory, the
/// strata permutations (4 bytes × samples × variables), is checked against
/// [`MAX_DESIGN_BYTES`] here, from the sizes alone; the permutations are drawn with the
/// sweep's `seed` on first use ([`strata`]).
pub(super) fn resolve(lhs: &RandomDesign<Range>) -> Result<Resolved, String> {
    if lhs.variables.0.is_empty() {
        return Err(no_vars("latin_hypercube.variables"));
    }
    let n = lhs.samples;
    let d = lhs.variables.0.len() as u64;
    let cap = (MAX_DESIGN_BYTES / 4 / d).min(u32::MAX as u64);
    if n == 0 || n > cap {
        return Err(format!(
            "design.latin_hypercube.samples: {n} not allowed (allowed: 1 to {cap} with {d} \
             variable{}: the strata permutations take 4 bytes × samples × variables, at most \
             {} GiB, even with --force)",
            if d == 1 { "" } else { "s" },
            MAX_DESIGN_BYTES >> 30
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
        Generator::Lhs {
            perms: Strata::default(),
            n,
        },
        variables,
        n,
        ranges,
    ))
}

/// The strata permutations of `d` variables over `n` strata (Fisher–Yates with the sweep's
/// seed, one stream per variable), drawn once.
pub(super) fn strata(perms: &Strata, n: u64, d: usize, seed: u64) -> &[Vec<u32>] {
    perms.get_or_init(|| {
        (0..d)
            .map(|k| {
                let mut rng = point_rng(seed, k as u64, 0x1A75);
                // n ≤ u32::MAX, checked in `resolve`
                let mut p: Vec<u32> = (0..n as u32).collect();
                for i in (1..p.len()).rev() {
                    let j = rng.random_range(0..=i);
                    p.swap(i, j);
                }
                p
            })
            .collect()
    })
}

/// The values at point `i` of `n`: stratum `perms[k][i]` of each variable's range, jittered
/// within the stratum by the stream of (seed, i).
pub(super) fn point(
    perms: &[Vec<u32>],
    n: u64,
    ranges: &[(f64, f64)],
    seed: u64,
    i: u64,
) -> Vec<f64> {
    let mut rng = point_rng(seed, i, 0x1A76);
    perms
        .iter()
        .zip(ranges)
        .map(|(p, &(lo, hi))| {
            let u: f64 = rng.random();
            let s = (p[i as usize] as f64 + u) / n as f64;
            lo + (hi - lo) * s
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::tests::{plan, HEAD};

    #[test]
    fn latin_hypercube_fills_every_stratum_once() {
        let p = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 50\n    variables:\n      flywheel_inertia_kgm2: {{min: 0.1, max: 0.3}}\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        for (k, (lo, hi)) in [(0.1, 0.3), (0.1, 0.2)].into_iter().enumerate() {
            let mut strata: Vec<usize> = (0..50)
                .map(|i| (((p.point(i)[k] - lo) / (hi - lo)) * 50.0).floor() as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..50).collect::<Vec<_>>());
        }
    }

    #[test]
    fn sample_counts_beyond_memory_are_refused_before_allocating() {
        // Regression: `samples: 4000000000` allocated 16 GB of permutations.
        let e = plan(&format!(
            "{HEAD}design:\n  latin_hypercube:\n    samples: 4000000000\n    variables:\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("latin_hypercube.samples: 4000000000") && e.contains("1 to 1073741824"),
            "{e}"
        );
        // Within memory but over the point limit: sized, refused unforced, nothing drawn.
        let p = plan(&format!(
            "{HEAD}limits: {{max_points: 1000}}\ndesign:\n  latin_hypercube:\n    samples: 200000000\n    variables:\n      backlash_mm: {{min: 0.1, max: 0.2}}\n"
        ))
        .unwrap();
        assert!(p
            .check_size(false)
            .unwrap_err()
            .contains("200000000 points"));
        let super::super::Generator::Lhs { perms, .. } = &p.generator else {
            panic!("lhs")
        };
        assert!(perms.get().is_none());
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
