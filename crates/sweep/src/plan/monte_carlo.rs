//! The Monte Carlo design: independent draws from each variable's law. Point `i` is drawn
//! from its own ChaCha8 stream seeded from (seed, i), so a point depends on its index and
//! the seed alone, never on which chunk or shard computes it.

use drivesweep_model::error::shown;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, LogNormal, Normal, Triangular};

use crate::study::sweep_file::{Distribution, RandomDesign};

use super::{no_vars, point_rng, spec_of, Generator, Resolved, Variable};

/// Draws allowed per truncated sample before the truncation is declared too narrow.
const MAX_REJECTIONS: u32 = 10_000;

/// The Monte Carlo design's generator, variables and size.
pub(super) fn resolve(mc: &RandomDesign<Distribution>) -> Result<Resolved, String> {
    if mc.variables.0.is_empty() {
        return Err(no_vars("monte_carlo.variables"));
    }
    if mc.samples == 0 {
        return Err("design.monte_carlo.samples: must be at least 1".into());
    }
    let mut variables = Vec::new();
    let mut laws = Vec::new();
    for (name, d) in &mc.variables.0 {
        let (lo, hi, law) = support(name, d)?;
        variables.push(Variable {
            spec: spec_of(name)?,
            min: lo,
            max: hi,
            law,
        });
        laws.push(*d);
    }
    Ok((
        "monte_carlo",
        Generator::MonteCarlo(laws),
        variables,
        mc.samples,
        Vec::new(),
    ))
}

/// The values at point `i`: one draw of each law from the stream of (seed, i).
pub(super) fn point(laws: &[Distribution], seed: u64, i: u64) -> Vec<f64> {
    let mut rng = point_rng(seed, i, 0x3C);
    laws.iter().map(|d| draw(d, &mut rng)).collect()
}

/// The support [lo, hi] of a Monte Carlo law (±inf when unbounded) and a description.
fn support(name: &str, d: &Distribution) -> Result<(f64, f64, String), String> {
    let bad = |m: String| Err(format!("monte_carlo variable `{name}`: {m}"));
    match *d {
        Distribution::Uniform(r) => {
            if !(r.min.is_finite() && r.max.is_finite() && r.min < r.max) {
                return bad(format!(
                    "uniform min ({}) must be finite and below max ({})",
                    shown(r.min),
                    shown(r.max)
                ));
            }
            Ok((
                r.min,
                r.max,
                format!("uniform [{}, {}]", shown(r.min), shown(r.max)),
            ))
        }
        Distribution::Normal(n) | Distribution::TruncatedNormal(n) => {
            if !(n.mean.is_finite() && n.sd.is_finite() && n.sd > 0.0) {
                return bad(format!(
                    "normal needs a finite mean and sd > 0 (got mean {}, sd {})",
                    shown(n.mean),
                    shown(n.sd)
                ));
            }
            if matches!(d, Distribution::TruncatedNormal(_)) && (n.min.is_none() || n.max.is_none())
            {
                return bad("truncated_normal needs both min and max".into());
            }
            let (lo, hi) = (
                n.min.unwrap_or(f64::NEG_INFINITY),
                n.max.unwrap_or(f64::INFINITY),
            );
            truncation_ok(name, lo, hi, n.mean - 5.0 * n.sd, n.mean + 5.0 * n.sd)?;
            Ok((
                lo,
                hi,
                format!(
                    "normal(mean {}, sd {}) on [{}, {}]",
                    shown(n.mean),
                    shown(n.sd),
                    shown(lo),
                    shown(hi)
                ),
            ))
        }
        Distribution::Lognormal(l) => {
            if !(l.mu.is_finite() && l.sigma.is_finite() && l.sigma > 0.0) {
                return bad(format!(
                    "lognormal needs a finite mu and sigma > 0 (got mu {}, sigma {})",
                    shown(l.mu),
                    shown(l.sigma)
                ));
            }
            // an untruncated lower end is unbounded, like a normal's: every draw is above 0,
            // and the drawn extremes are what the model's ranges are checked on
            let (lo, hi) = (
                l.min.unwrap_or(f64::NEG_INFINITY),
                l.max.unwrap_or(f64::INFINITY),
            );
            truncation_ok(
                name,
                lo,
                hi,
                (l.mu - 5.0 * l.sigma).exp(),
                (l.mu + 5.0 * l.sigma).exp(),
            )?;
            Ok((
                lo,
                hi,
                format!(
                    "lognormal(mu {}, sigma {}) on [{}, {}]",
                    shown(l.mu),
                    shown(l.sigma),
                    shown(l.min.unwrap_or(0.0)),
                    shown(hi)
                ),
            ))
        }
        Distribution::Triangular(t) => {
            let ordered = t.min.is_finite() && t.max.is_finite() && t.min < t.max;
            if !(ordered && (t.min..=t.max).contains(&t.mode)) {
                return bad(format!(
                    "triangular needs min < max and min ≤ mode ≤ max (got {}, {}, {})",
                    shown(t.min),
                    shown(t.mode),
                    shown(t.max)
                ));
            }
            Ok((
                t.min,
                t.max,
                format!(
                    "triangular [{}, {}] mode {}",
                    shown(t.min),
                    shown(t.max),
                    shown(t.mode)
                ),
            ))
        }
    }
}

/// A truncation [lo, hi] must be ordered and meet the bulk [b_lo, b_hi] of the law, or
/// rejection sampling would almost never accept.
fn truncation_ok(name: &str, lo: f64, hi: f64, b_lo: f64, b_hi: f64) -> Result<(), String> {
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return Err(format!(
            "monte_carlo variable `{name}`: truncation min ({lo}) must be below max ({hi})"
        ));
    }
    if hi < b_lo || lo > b_hi {
        return Err(format!(
            "monte_carlo variable `{name}`: truncation [{lo}, {hi}] lies outside the bulk of the law ([{b_lo:.4e}, {b_hi:.4e}], ±5 sd)"
        ));
    }
    Ok(())
}

/// One draw of a law (truncation by rejection).
fn draw(d: &Distribution, rng: &mut ChaCha8Rng) -> f64 {
    let truncated =
        |lo: f64, hi: f64, sample: &mut dyn FnMut(&mut ChaCha8Rng) -> f64, rng: &mut ChaCha8Rng| {
            for _ in 0..MAX_REJECTIONS {
                let x = sample(rng);
                if x >= lo && x <= hi {
                    return x;
                }
            }
            // Unreachable for a truncation that meets the bulk of the law; clamp as a last resort.
            sample(rng).clamp(lo, hi)
        };
    match *d {
        Distribution::Uniform(r) => r.min + (r.max - r.min) * rng.random::<f64>(),
        Distribution::Normal(n) | Distribution::TruncatedNormal(n) => {
            let law = Normal::new(n.mean, n.sd).expect("checked");
            let (lo, hi) = (
                n.min.unwrap_or(f64::NEG_INFINITY),
                n.max.unwrap_or(f64::INFINITY),
            );
            truncated(lo, hi, &mut |r| law.sample(r), rng)
        }
        Distribution::Lognormal(l) => {
            let law = LogNormal::new(l.mu, l.sigma).expect("checked");
            let (lo, hi) = (l.min.unwrap_or(0.0), l.max.unwrap_or(f64::INFINITY));
            truncated(lo, hi, &mut |r| law.sample(r), rng)
        }
        Distribution::Triangular(t) => Triangular::new(t.min, t.max, t.mode)
            .expect("checked")
            .sample(rng),
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{plan, HEAD};

    #[test]
    fn monte_carlo_is_reproducible_bounded_and_seed_dependent() {
        let text = format!(
            "{HEAD}design:\n  monte_carlo:\n    samples: 2000\n    variables:\n      flywheel_inertia_kgm2: {{uniform: {{min: 0.1, max: 0.3}}}}\n      mesh_damping_ratio: {{normal: {{mean: 0.1, sd: 0.02, min: 0.03, max: 0.17}}}}\n      torque_nm: {{triangular: {{min: 20, mode: 50, max: 60}}}}\n      support_mass_kg: {{lognormal: {{mu: 0.0, sigma: 0.1}}}}\n"
        );
        let a = plan(&text).unwrap();
        let b = plan(&text).unwrap();
        let c = plan(&text.replace("seed: 7", "seed: 8")).unwrap();
        let mut mean = [0.0; 4];
        for i in 0..a.points {
            let x = a.point(i);
            assert_eq!(x, b.point(i));
            assert_ne!(x, c.point(i));
            assert!((0.1..=0.3).contains(&x[0]));
            assert!((0.03..=0.17).contains(&x[1]));
            assert!((20.0..=60.0).contains(&x[2]));
            assert!(x[3] > 0.0);
            for k in 0..4 {
                mean[k] += x[k] / a.points as f64;
            }
        }
        // Means against the laws' (standard errors ≈ 1.3e-3, 4.5e-4, 0.19, 2.2e-3).
        assert!((mean[0] - 0.2).abs() < 0.006, "{mean:?}");
        assert!((mean[1] - 0.1).abs() < 0.002, "{mean:?}");
        assert!((mean[2] - 130.0 / 3.0).abs() < 0.8, "{mean:?}");
        assert!((mean[3] - (0.005f64).exp()).abs() < 0.01, "{mean:?}");
    }
}
