//! The Latin-hypercube design: each variable's range cut into `samples` equal strata, each
//! stratum used once. Each variable has a permutation of the strata shuffled once from the
//! seed; point `i` takes stratum `perm[i]` of each variable, jittered within it by the
//! stream of (seed, i).

use rand::RngExt;

use crate::study::sweep_file::{RandomDesign, Range};

use super::{interval, no_vars, point_rng, unit, Generator, Resolved, Variable};

/// The Latin-hypercube design's generator, variables, size and ranges (the strata
/// permutations drawn with the sweep's `seed`).
pub(super) fn resolve(lhs: &RandomDesign<Range>, seed: u64) -> Result<Resolved, String> {
    if lhs.variables.0.is_empty() {
        return Err(no_vars("latin_hypercube.variables"));
    }
    let n = lhs.samples;
    if n == 0 || n > u32::MAX as u64 {
        return Err(format!(
            "design.latin_hypercube.samples: {n} not allowed (1 to {})",
            u32::MAX
        ));
    }
    let mut variables = Vec::new();
    let mut ranges = Vec::new();
    let mut perms = Vec::new();
    for (k, (name, r)) in lhs.variables.0.iter().enumerate() {
        interval("latin_hypercube variable", name, r.min, r.max)?;
        variables.push(Variable {
            name: name.clone(),
            unit: unit(name),
            min: r.min,
            max: r.max,
            law: "Latin hypercube strata".into(),
        });
        ranges.push((r.min, r.max));
        // Fisher–Yates with the sweep's seed, one stream per variable.
        let mut rng = point_rng(seed, k as u64, 0x1A75);
        let mut p: Vec<u32> = (0..n as u32).collect();
        for i in (1..p.len()).rev() {
            let j = rng.random_range(0..=i);
            p.swap(i, j);
        }
        perms.push(p);
    }
    Ok((
        "latin_hypercube",
        Generator::Lhs { perms, n },
        variables,
        n,
        ranges,
    ))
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
}
